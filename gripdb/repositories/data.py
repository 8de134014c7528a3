"""Look-ups of measured data for the computation: a missing row is a clear error naming the
request field that pointed at it."""

from __future__ import annotations

from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from gripdb.catalog import curves
from gripdb.errors import InvalidInput
from gripdb.models import Ejector, EjectorCurvePoint, Gripper, HoldingFactor, LeakageRate


def _get(session: Session, model, row_id: int, field: str, what: str):
    row = session.get(model, row_id)
    if row is None:
        raise InvalidInput(f"{what} {row_id} does not exist",
                           errors=[{"field": field, "value": row_id, "problem": f"no such {what}"}])
    return row


def get_gripper(session: Session, gripper_id: int, *, field: str = "gripper_id") -> Gripper:
    return _get(session, Gripper, gripper_id, field, "gripper")


def get_gripper_by_diameter(session: Session, diameter_mm: float, *, field: str = "diameter_mm") -> Gripper:
    """The gripper of that diameter (the lowest id when several share it)."""
    row = session.execute(select(Gripper).where(Gripper.diameter_mm == diameter_mm)
                          .order_by(Gripper.id)).scalars().first()
    if row is None:
        have = sorted(set(session.execute(select(Gripper.diameter_mm)).scalars()))
        raise InvalidInput(f"no gripper of diameter {diameter_mm} mm; the table has {have}",
                           errors=[{"field": field, "value": diameter_mm, "problem": f"available: {have}"}])
    return row


def get_ejector(session: Session, ejector_id: int, *, field: str = "ejector_id") -> Ejector:
    return _get(session, Ejector, ejector_id, field, "ejector")


def list_ejectors(session: Session) -> list[Ejector]:
    return list(session.execute(select(Ejector).order_by(Ejector.id)).scalars())


def ejector_curve_points(session: Session, ejector_id: int, *, field: str = "ejector_id"
                         ) -> list[EjectorCurvePoint] | None:
    """The ejector's rows of ejector-curve-points in vacuum order, checked to be a whole curve
    (docs/model.md §8.1); None when it has none (the constant model).

    An incomplete or invalid curve (one still being built point by point) raises InvalidInput:
    one entry per broken rule, ``field`` the request field that named the ejector (value: its
    id), ``point`` the row of the table at fault (``{"field": "ejector-curve-points/<id>.<column>",
    "value", "problem", "limit"}``)."""
    points = curves.points_by_ejector(session, [ejector_id]).get(ejector_id)
    if not points:
        return None
    problems = curves.point_problems(points)
    if problems:
        first = problems[0]
        raise InvalidInput(
            f"ejector {ejector_id}'s curve cannot be used: {first['field']} {first.get('value')!r}: "
            f"{first['problem']}; complete it (PUT /v1/ejectors/{ejector_id}/curve) or remove it",
            errors=[{"field": field, "value": ejector_id, "problem": f"curve: {p['field']}: {p['problem']}",
                     **({"limit": p["limit"]} if "limit" in p else {}), "point": p} for p in problems])
    return points


def ejector_curve(session: Session, ejector_id: int, *, field: str = "ejector_id"
                  ) -> tuple[list[float], list[float]] | None:
    """(vacuum Δp_j mbar, suction flow Q_j Nl/min), both (J+1,) in vacuum order, of the ejector's
    curve, as ``gripdb.core.pneumatics.curve.validate_curve`` accepts it; None without a curve.
    Errors as :func:`ejector_curve_points`."""
    points = ejector_curve_points(session, ejector_id, field=field)
    if points is None:
        return None
    return [p.vacuum_mbar for p in points], [p.suction_flow_nl_min for p in points]


def ejector_snapshot(ejector: Ejector, points: list[EjectorCurvePoint] | None) -> dict[str, Any]:
    """An ejector as a computation sees it (JSON-able: the job snapshot's ``ejectors`` entry): its
    constant-model values, the valve rules (None: off) and ``curve`` [[Δp_j mbar, Q_j Nl/min], …]
    in vacuum order or None; ``points`` as :func:`ejector_curve_points` returns them (checked)."""
    return {"id": ejector.id, "name": ejector.name, "suction_flow_l_min": ejector.suction_flow_l_min,
            "air_consumption_l_min": ejector.air_consumption_l_min, "max_vacuum_mbar": ejector.max_vacuum_mbar,
            "switching_time_s": ejector.switching_time_s, "min_hysteresis_mbar": ejector.min_hysteresis_mbar,
            "max_switching_hz": ejector.max_switching_hz,
            "curve": None if points is None else [[p.vacuum_mbar, p.suction_flow_nl_min] for p in points]}


def find_leakage_rate(session: Session, gripper_id: int, roughness_rz_um: float, *,
                      field: str = "roughness_rz_um") -> LeakageRate:
    """The leakage row of the gripper whose range [rz_min_um, rz_max_um) holds the roughness.
    No extrapolation (docs/model.md §3): a roughness outside every range is an error."""
    row = session.execute(select(LeakageRate).where(LeakageRate.gripper_id == gripper_id,
                                                    LeakageRate.rz_min_um <= roughness_rz_um,
                                                    LeakageRate.rz_max_um > roughness_rz_um)).scalars().first()
    if row is None:
        ranges = [(r.rz_min_um, r.rz_max_um) for r in session.execute(
            select(LeakageRate).where(LeakageRate.gripper_id == gripper_id)
            .order_by(LeakageRate.rz_min_um)).scalars()]
        raise InvalidInput(
            f"no leakage rate of gripper {gripper_id} covers Rz {roughness_rz_um} µm; measured ranges: {ranges}",
            errors=[{"field": field, "value": roughness_rz_um, "problem": f"measured ranges (µm): {ranges}"}])
    return row


def get_holding_factor(session: Session, gripper_id: int, surface_class: str) -> HoldingFactor | None:
    """The nGOI row, or None: a class without a row is not graspable for that gripper (docs/model.md §1)."""
    return session.execute(select(HoldingFactor).where(HoldingFactor.gripper_id == gripper_id,
                                                       HoldingFactor.surface_class == surface_class)
                           ).scalars().first()


def holding_factors_by_class(session: Session, gripper_id: int) -> dict[str, HoldingFactor]:
    rows = session.execute(select(HoldingFactor).where(HoldingFactor.gripper_id == gripper_id)).scalars()
    return {r.surface_class: r for r in rows}

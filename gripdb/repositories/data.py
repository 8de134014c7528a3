"""Look-ups of measured data for the computation: a missing row is a clear error naming the
request field that pointed at it."""

from __future__ import annotations

from sqlalchemy import select
from sqlalchemy.orm import Session

from gripdb.errors import InvalidInput
from gripdb.models import Ejector, Gripper, HoldingFactor, LeakageRate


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

"""The synchronous calculators: air consumption at one operating point, holding force and load
distribution, and the grid of explicit configurations (docs/model.md §1–§5).

Each takes a request of :mod:`gripdb.calculation.requests` and a database session for the table
references (gripper, nGOI, leakage row, ejector), resolves them to the numbers of
:mod:`gripdb.calculation.model` and computes through it, as the dimensioning jobs do. Physically
impossible input raises :class:`InvalidInput` naming the request's field (nested paths such as
``configurations.2.ngoi``); a valid but infeasible operating point is an answer with
``feasible: false`` and its reason. Every number returned is finite: NaN (a quantity that does not
exist) becomes None deliberately, anything infinite is an error.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
from sqlalchemy.orm import Session

from gripdb.calculation import loads
from gripdb.calculation.model import (Configuration, Ejector, HoldingTask, Requirement, choose, default_distribution,
                                      cycle_at, ejector_from_values, evaluate, finite, hose_point, operation_of,
                                      per_year, savings_per_year_of, name_cup_fields, percent, reference_task,
                                      requirement, switching)
from gripdb.calculation.requests import (AirConsumptionRequest, ContactForcesRequest, CupSpec, GridConfiguration,
                                         GridPressureRange, GridRequest, HoldingForceRequest, InlineEjector,
                                         JawForceRequest)
from gripdb.core.pneumatics.curve import EjectorCurve
from gripdb.core.operation import Operation
from gripdb.core.pneumatics import hoses as hose_model
from gripdb.core.pneumatics.hoses import Hoses
from gripdb.catalog.schemas import suction_area_mm2
from gripdb.core import grip_forces, holding, pneumatics, volume
from gripdb.core.pneumatics import CycleGrid
from gripdb.errors import InvalidInput, invalid
from gripdb.models.data import Gripper
from gripdb.parameters import LEAK_REFERENCE_VOLUME_DEFAULT, MAX_AXIS_POINTS, MAX_SECTION_11_CUPS
from gripdb.repositories import data as repo

#: Bound of one grid request (all configurations incl. the reference × targets × minima).
MAX_GRID_CELLS = 100_000
_REASON_NAMES = np.array(pneumatics.REASONS, dtype=object)


@contextmanager
def fields_under(prefix: str) -> Iterator[None]:
    """Prefix the field names of InvalidInput raised inside (``mass_kg`` → ``load.mass_kg``)."""
    try:
        yield
    except InvalidInput as exc:
        for error in exc.errors:
            if "field" in error and prefix:
                error["field"] = prefix + str(error["field"])
        raise


def _below_ambient(field: str, value: float | None, ambient_mbar: float) -> None:
    """A vacuum of p_a or more is impossible (absolute pressure ≤ 0)."""
    if value is not None and value >= ambient_mbar:
        raise invalid(field, f"a vacuum of {value} mbar is not below ambient {ambient_mbar} mbar",
                      value=value, limit={"lt": ambient_mbar})


def _positions_3d(positions: list[list[float]]) -> np.ndarray:
    """(n, 2|3) lists → (n, 3) array, z = 0 where only (x, y) was given."""
    out = np.zeros((len(positions), 3))
    for i, p in enumerate(positions):
        out[i, : len(p)] = p
    return out


def _check_cups_apart(positions_xy: np.ndarray, areas_mm2: np.ndarray, field: Callable[[int], str]) -> None:
    """Refuse two cups that overlap in the grip plane: centres closer than the sum of their radii.

    positions_xy (n, 2) mm; areas_mm2 (n,) effective areas, whose radius √(A/π) is at most the
    cup's real one, so only true overlaps are refused (touching cups are allowed).
    ``field(i)`` names cup i's position in the request.
    """
    if len(positions_xy) < 2:
        return
    radius = np.sqrt(np.asarray(areas_mm2, float) / np.pi)
    distance = np.hypot(*(positions_xy[:, None, :] - positions_xy[None, :, :]).transpose(2, 0, 1))   # (n, n)
    needed = radius[:, None] + radius[None, :]
    overlap = np.triu(distance < needed * (1.0 - 1e-9), k=1)
    if overlap.any():
        i, j = (int(v) for v in np.argwhere(overlap)[0])
        raise invalid(field(j), f"cup {j} overlaps cup {i}: centres {distance[i, j]:.4g} mm apart, "
                                f"less than the {needed[i, j]:.4g} mm their radii need",
                      value=float(distance[i, j]), limit={"ge": float(needed[i, j])}, problem="cups overlap")


class _Tables:
    """The table rows one request refers to, each looked up once."""

    def __init__(self, session: Session) -> None:
        self.session = session
        self._grippers: dict[int, Gripper] = {}

    def gripper(self, gripper_id: int, field: str) -> Gripper:
        if gripper_id not in self._grippers:
            self._grippers[gripper_id] = repo.get_gripper(self.session, gripper_id, field=field)
        return self._grippers[gripper_id]

    def ngoi(self, gripper_id: int | None, surface_class: str, field: str) -> float:
        if gripper_id is None:
            raise invalid(field, "surface_class needs gripper_id (nGOI is stored per gripper)")
        row = repo.get_holding_factor(self.session, gripper_id, surface_class)
        if row is None:
            raise invalid(field, f"gripper {gripper_id} has no nGOI for surface class {surface_class!r}: "
                                 "not graspable there", value=surface_class, problem="no nGOI row")
        return float(row.ngoi)

    def ejector(self, prefix: str, ejector_id: int | None, inline: InlineEjector | None) -> Ejector:
        """The ejector of the table (``ejector_id``) or of the request's values (``inline``), one or
        the other (docs/model.md §4, §8); fields named under ``prefix``."""
        given = [] if inline is None else [n for n in _INLINE_EJECTOR_FIELDS if getattr(inline, n) is not None]
        if ejector_id is not None:
            if given:
                raise invalid(prefix + given[0], "give ejector_id or the ejector's values, not both")
            row = repo.get_ejector(self.session, ejector_id, field=prefix + "ejector_id")
            with fields_under(prefix):
                points = repo.ejector_curve(self.session, row.id)
            return ejector_from_values({
                "id": row.id, "name": row.name, "suction_flow_l_min": row.suction_flow_l_min,
                "air_consumption_l_min": row.air_consumption_l_min, "max_vacuum_mbar": row.max_vacuum_mbar,
                "curve": None if points is None else list(zip(*points)),
                "switching_time_s": row.switching_time_s, "min_hysteresis_mbar": row.min_hysteresis_mbar,
                "max_switching_hz": row.max_switching_hz})
        if inline is None or inline.air_consumption_l_min is None:
            raise invalid(prefix + "air_consumption_l_min", "air_consumption_l_min is required unless ejector_id "
                                                            "is given", problem="missing")
        if inline.suction_flow_l_min is not None and inline.ejector_curve is not None:
            raise invalid(prefix + "ejector_curve", "give suction_flow_l_min (constant model) or ejector_curve, "
                                                    "not both")
        curve = None
        if inline.ejector_curve is not None:
            if inline.max_vacuum_mbar is not None:
                raise invalid(prefix + "max_vacuum_mbar", "the curve's last point is the ejector's maximum vacuum: "
                                                          "give max_vacuum_mbar or ejector_curve, not both")
            with fields_under(prefix):
                curve = EjectorCurve(np.array([p.vacuum_mbar for p in inline.ejector_curve]),
                                     np.array([p.suction_flow_nl_min for p in inline.ejector_curve]))
        elif inline.suction_flow_l_min is None:
            raise invalid(prefix + "suction_flow_l_min", "suction_flow_l_min or ejector_curve is required unless "
                                                         "ejector_id is given", problem="missing")
        elif inline.max_vacuum_mbar is None:
            raise invalid(prefix + "max_vacuum_mbar", "a vacuum ejector has a maximum vacuum: give max_vacuum_mbar "
                                                      "with suction_flow_l_min (or its ejector_curve)",
                          problem="missing")
        return Ejector(inline.suction_flow_l_min, inline.air_consumption_l_min, inline.max_vacuum_mbar, curve=curve,
                       switching_time_s=inline.switching_time_s or 0.0,
                       min_hysteresis_mbar=inline.min_hysteresis_mbar or 0.0,
                       max_switching_hz=inline.max_switching_hz)


#: The request fields that describe an ejector inline (excluded by ``ejector_id``).
_INLINE_EJECTOR_FIELDS = ("suction_flow_l_min", "ejector_curve", "air_consumption_l_min", "max_vacuum_mbar",
                          "switching_time_s", "min_hysteresis_mbar", "max_switching_hz")


def gripper_area_mm2(row: Gripper) -> float:
    """A table gripper's suction area by the tables' own rule (effective area, else π d²/4)."""
    return suction_area_mm2(row.diameter_mm, row.effective_area_mm2)


# --------------------------------------------------------------------------------------------
# Air consumption at one operating point
# --------------------------------------------------------------------------------------------

def air_consumption(body: AirConsumptionRequest, session: Session) -> dict[str, Any]:
    """The cycle of Eqs. 4–10 at one point: the fields of :class:`pneumatics.CycleResult`
    (``energy_wh`` only when e_air was given)."""
    if body.leak_rate_mbar_s is not None:
        for name in ("gripper_id", "roughness_rz_um"):
            if getattr(body, name) is not None:
                raise invalid(name, "give leak_rate_mbar_s or gripper_id + roughness_rz_um, not both")
        leak_rate, reference_volume = body.leak_rate_mbar_s, body.leak_reference_volume_cm3
    else:
        if body.gripper_id is None or body.roughness_rz_um is None:
            name = "gripper_id" if body.gripper_id is None else "roughness_rz_um"
            raise invalid(name, f"{name} is required unless leak_rate_mbar_s is given", problem="missing")
        if "leak_reference_volume_cm3" in body.model_fields_set:
            raise invalid("leak_reference_volume_cm3", "the leakage row carries its own reference volume")
        repo.get_gripper(session, body.gripper_id)
        row = repo.find_leakage_rate(session, body.gripper_id, body.roughness_rz_um)
        leak_rate, reference_volume = row.leak_rate_mbar_s, row.reference_volume_cm3
    _below_ambient("target_mbar", body.target_mbar, body.ambient_mbar)
    _below_ambient("max_vacuum_mbar", body.max_vacuum_mbar, body.ambient_mbar)
    ejector = _Tables(session).ejector("", body.ejector_id, body)
    system_leak = pneumatics.system_leak_rate_mbar_s(
        leak_rate, body.dead_volume_cm3, cup_count=body.cup_count, reference_volume_cm3=reference_volume,
        scaling=body.leak_scaling)
    hoses = None
    if body.hoses is not None:
        if len(body.hoses) != body.cup_count:
            raise invalid("hoses", f"one hose per cup: {body.cup_count} cups, {len(body.hoses)} hoses",
                          value=len(body.hoses), limit={"length": body.cup_count})
        hoses = Hoses(np.array([h.inner_diameter_mm for h in body.hoses]), np.array([h.length_mm for h in body.hoses]))
    # the cycle sees numbers only: areas and nGOI play no part in it
    config = Configuration(areas_mm2=np.ones(body.cup_count), ngoi=np.ones(body.cup_count), positions_mm=None,
                           dead_volume_cm3=body.dead_volume_cm3, system_leak_rate_mbar_s=system_leak, hoses=hoses)
    result = cycle_at(config, ejector, target_mbar=body.target_mbar, minimum_mbar=body.minimum_mbar,
                      process_time_s=body.process_time_s, ambient_mbar=body.ambient_mbar,
                      evacuation_factor=body.evacuation_factor,
                      air_specific_energy_kwh_per_m3=body.air_specific_energy_kwh_per_m3)
    operation = operation_of(body.operation)
    fields = dataclasses.asdict(result) | {
        "ejector": ejector.describe(), "switching_frequency_hz": switching(result)["switching_frequency_hz"],
        **hose_point(config, ejector, target_mbar=body.target_mbar, ambient_mbar=body.ambient_mbar,
                     evacuation_factor=body.evacuation_factor),
        "per_year": per_year(result.air_consumption_l, operation),
        "savings_per_year": savings_per_year_of(result.air_consumption_l, operation, reference_air_per_cycle_l=None,
                                                continuous_air_per_cycle_l=result.continuous_air_consumption_l)}
    if body.air_specific_energy_kwh_per_m3 is None:
        del fields["energy_wh"]            # only when asked
    for name, value in fields.items():
        if isinstance(value, float):
            finite(name, value)
    return fields


# --------------------------------------------------------------------------------------------
# Holding force
# --------------------------------------------------------------------------------------------

def _cup_table(tables: _Tables, cups: list[CupSpec]) -> tuple[np.ndarray, np.ndarray]:
    """Per-cup (area mm², nGOI) of the request's cups."""
    areas, ngois = [], []
    for i, cup in enumerate(cups):
        prefix = f"cups.{i}."
        if (cup.diameter_mm is None) == (cup.gripper_id is None):
            raise invalid(prefix + "diameter_mm", "give each cup diameter_mm or gripper_id (exactly one)")
        if cup.gripper_id is not None:
            areas.append(gripper_area_mm2(tables.gripper(cup.gripper_id, prefix + "gripper_id")))
        else:
            areas.append(float(holding.cup_area_mm2(cup.diameter_mm)))
        if cup.ngoi is not None and cup.surface_class is not None:
            raise invalid(prefix + "ngoi", "give ngoi or surface_class, not both")
        if cup.surface_class is not None:
            ngois.append(tables.ngoi(cup.gripper_id, cup.surface_class, prefix + "surface_class"))
        else:
            ngois.append(1.0 if cup.ngoi is None else cup.ngoi)
    return np.array(areas), np.array(ngois)


def _center_of_mass_3d(center_of_mass_mm: list[float] | None) -> tuple[float, float, float]:
    """(3,) the request's centre of mass, mm, z = 0 (in the grip plane) where only (x, y) was given."""
    c = [0.0, 0.0, 0.0]
    for i, v in enumerate(center_of_mass_mm or []):
        c[i] = float(v)
    return c[0], c[1], c[2]


def holding_force(body: HoldingForceRequest, session: Session) -> dict[str, Any]:
    """Required force, its share per cup and the required vacuum: docs/model.md §11 with every
    cup's position (falling off and slipping, the worst direction of a lateral acceleration), §1's
    sum rule without positions."""
    force, resultant, load_model = loads.required_force_n(body, body.mass_kg)
    areas, ngois = _cup_table(_Tables(session), body.cups)
    given = [c.position_mm is not None for c in body.cups]
    distribution = default_distribution("load", body.distribution, all(given))
    if distribution == "rigid" and not all(given):
        missing = given.index(False)
        raise invalid(f"cups.{missing}.position_mm", "the rigid distribution needs every cup's position",
                      problem="missing")
    if distribution != "rigid" and any(given) and body.distribution is None:
        missing = given.index(False)
        raise invalid(f"cups.{missing}.position_mm", "give every cup a position (rigid distribution) or none (sum)",
                      problem="missing")
    placed = [i for i, g in enumerate(given) if g]
    placed_xy = _positions_3d([body.cups[i].position_mm for i in placed])[:, :2]
    _check_cups_apart(placed_xy, areas[placed], lambda j: f"cups.{placed[j]}.position_mm")
    config = Configuration(areas_mm2=areas, ngoi=ngois, positions_mm=placed_xy if distribution == "rigid" else None,
                           dead_volume_cm3=math.nan, system_leak_rate_mbar_s=math.nan)
    load_point = (0.0, 0.0) if body.center_of_mass_mm is None else tuple(body.center_of_mass_mm[:2])
    reading = loads.read_load(body, body.mass_kg)
    if distribution == "rigid" and reading.in_plane and len(body.cups) > MAX_SECTION_11_CUPS:
        raise invalid("cups", f"{len(body.cups)} cups under an in-plane load: falling off and slipping are solved for "
                              f"at most {MAX_SECTION_11_CUPS} cups here (docs/model.md §11); give distribution 'sum' "
                              "for one force through 1/μ", value=len(body.cups), limit={"le": MAX_SECTION_11_CUPS})
    task = HoldingTask(mode="load", required_force_n=force, distribution=distribution, load_point_mm=load_point,
                       load=reading, center_of_mass_mm=_center_of_mass_3d(body.center_of_mass_mm))
    try:
        need = requirement(config, task)
    except InvalidInput as exc:
        raise name_cup_fields(exc) from None
    share, answer = need.share, need.holding

    warnings = []
    if distribution == "sum" and body.center_of_mass_mm is not None:
        warnings.append("center_of_mass_mm is not used by the sum distribution (every cup carries the load in "
                        "proportion to nGOI·A): give every cup a position for the rigid distribution")
    if distribution == "sum" and reading.in_plane:
        warnings.append("without the cups' positions the in-plane load is folded into one force through 1/μ "
                        "(Eq. 1); give every cup a position to check falling off and slipping per cup "
                        "(docs/model.md §11)")
    if share.pushed.any():
        warnings.append(f"cups {np.flatnonzero(share.pushed).tolist()} are pressed onto the part, not pulled: "
                        "the load point lies outside their support")
    unbalanced = finite("unbalanced_moment_nmm", share.unbalanced_moment_nmm)   # 0 unless it tilts
    if share.tilts:
        warnings.append(f"{unbalanced:.4g} N·mm of the load moment cannot be carried by the cups' normal forces "
                        "(collinear or single cups with the load point off their line): the part would tilt")
    elif answer is not None and answer.infeasible is not None:
        warnings.append(answer.infeasible)
    if share.required_vacuum_mbar >= body.ambient_mbar:
        warnings.append(f"the required vacuum {share.required_vacuum_mbar:.1f} mbar is not below ambient "
                        f"{body.ambient_mbar} mbar: these cups cannot hold the part")
    held = answer is not None and answer.infeasible is None
    cups = []
    for i, (a, g, f, v, p) in enumerate(zip(areas, ngois, share.cup_forces_n, share.cup_required_vacuum_mbar,
                                            share.pushed)):
        cup = {"area_mm2": finite("area_mm2", a), "ngoi": float(g), "force_n": finite("force_n", f),
               "required_vacuum_mbar": finite("required_vacuum_mbar", v), "pushed": bool(p),
               "normal_load_n": finite("normal_load_n", f), "pressing_force_n": None, "friction_force_n": None}
        if held:
            assert answer is not None
            cup["pressing_force_n"] = finite("pressing_force_n", answer.pressing_force_n[i])
            cup["friction_force_n"] = [finite("friction_force_n", t) for t in answer.friction_force_n[i]]
        cups.append(cup)
    vacuum_force = float(np.sum(ngois * areas)) * share.required_vacuum_mbar * holding.MBAR_MM2_TO_N
    return {"resultant_force_n": finite("resultant_force_n", resultant),
            "required_force_n": finite("required_force_n", force), "load_model": load_model,
            "distribution": distribution,
            "required_vacuum_mbar": finite("required_vacuum_mbar", share.required_vacuum_mbar),
            "vacuum_force_n": finite("vacuum_force_n", vacuum_force),
            "governing_cup": share.governing_cup, "unbalanced_moment_nmm": unbalanced,
            "holdable": bool(share.required_vacuum_mbar < body.ambient_mbar and not need.tilts),
            "safety_falling_off": reading.safety_falling_off, "safety_sliding": reading.safety_sliding,
            "friction_coefficient": reading.friction_coefficient,
            **need.describe_holding(), "warnings": warnings, "cups": cups}


# --------------------------------------------------------------------------------------------
# Jaws and contacts
# --------------------------------------------------------------------------------------------

def jaw_force(body: JawForceRequest) -> dict[str, Any]:
    """Seed 000 Eq. 2 (docs/model.md §11): the gripping force of two jaws, or why none holds."""
    resultant = body.mass_kg * abs(body.gravity_m_s2 + body.acceleration_m_s2)
    if not resultant > 0.0:
        raise invalid("acceleration_m_s2", "the acceleration cancels gravity: there is no load to hold",
                      value=body.acceleration_m_s2, problem="g + a = 0")
    force = grip_forces.jaw_gripping_force_n(resultant, safety_factor=body.safety_factor,
                                             friction_coefficient=body.friction_coefficient,
                                             jaw_angle_deg=body.jaw_angle_deg)
    alpha = math.radians(body.jaw_angle_deg)
    margin = body.friction_coefficient * math.cos(alpha) - math.sin(alpha)
    holdable = math.isfinite(force)
    return {"resultant_force_n": finite("resultant_force_n", resultant),
            "gripping_force_n": finite("gripping_force_n", force) if holdable else None,
            "friction_margin": margin, "holdable": holdable,
            "reason": None if holdable else (
                f"μ·cos α = {body.friction_coefficient * math.cos(alpha):.4g} is not above sin α = "
                f"{math.sin(alpha):.4g}: the jaws' faces are too steep for this friction, the part slides out "
                "however hard they press")}


def contact_forces(body: ContactForcesRequest) -> dict[str, Any]:
    """The least gripping force of one drive holding the load through the contacts (docs/model.md
    §11, seed 003), every contact's force and which binds."""
    points = np.array([_center_of_mass_3d(c.position_mm) for c in body.contacts])
    normals = np.array([c.normal for c in body.contacts], dtype=float)
    for i, n in enumerate(normals):
        if not np.linalg.norm(n) > 1e-9:
            raise invalid(f"contacts.{i}.normal", "a contact normal must not be zero", value=n.tolist(),
                          problem="zero vector")
    wrench = grip_forces.load_wrench(body.mass_kg, body.acceleration_vector_m_s2, body.gravity_vector_m_s2,
                                     _center_of_mass_3d(body.center_of_mass_mm))
    if not np.any(wrench.force_n != 0.0):
        raise invalid("acceleration_vector_m_s2", "the acceleration equals gravity: there is no load to hold",
                      value=body.acceleration_vector_m_s2, problem="a − g = 0")
    answer = grip_forces.contact_forces(points, normals, [c.friction_coefficient for c in body.contacts], wrench,
                                        safety_factor=body.safety_factor)
    holdable = answer.infeasible is None
    unit = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    contacts = []
    for i in range(len(body.contacts)):
        if not holdable:
            contacts.append({"force_n": None, "normal_force_n": None, "tangential_force_n": None,
                             "friction_utilisation": None})
            continue
        f = answer.contact_force_n[i]
        tangential = f - answer.gripping_force_n * unit[i]
        contacts.append({"force_n": [finite("force_n", v) for v in f],
                         "normal_force_n": finite("normal_force_n", answer.gripping_force_n),
                         "tangential_force_n": finite("tangential_force_n", float(np.linalg.norm(tangential))),
                         "friction_utilisation": finite("friction_utilisation", answer.friction_utilisation[i])})
    return {"gripping_force_n": finite("gripping_force_n", answer.gripping_force_n) if holdable else None,
            "holdable": holdable, "reason": answer.infeasible, "binding_contact": answer.binding_contact,
            "load_force_n": [float(v) for v in wrench.force_n], "load_moment_nmm": [float(v) for v in wrench.moment_nmm],
            "contacts": contacts}


# --------------------------------------------------------------------------------------------
# The grid of explicit configurations
# --------------------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class _Row:
    """One configuration of the request, resolved: its index (-1 = the reference), name, numbers
    and ejector."""

    index: int
    name: str | None
    config: Configuration
    ejector: Ejector
    positions_mm: np.ndarray | None          # (n, 3) as given, for the dead volume


def _per_cup(value: Any, n: int, field: str) -> list[Any]:
    values = value if isinstance(value, list) else [value] * n
    if len(values) != n:
        raise invalid(field, f"{field} needs one value per cup ({n}) or a single value", value=len(values),
                      limit={"length": n})
    return values


def _distributor(body: GridRequest) -> np.ndarray:
    """(3,) where the hoses meet, mm: the request's centre of mass, else the positions' origin."""
    distributor = np.zeros(3)
    if body.center_of_mass_mm is not None:
        distributor[: len(body.center_of_mass_mm)] = body.center_of_mass_mm
    return distributor


def _resolve_configuration(spec: GridConfiguration, index: int, prefix: str, body: GridRequest,
                           tables: _Tables, default_ejector: Callable[[], Ejector]) -> _Row:
    gripper = tables.gripper(spec.gripper_id, prefix + "gripper_id") if spec.gripper_id is not None else None
    if (gripper is None) == (spec.diameter_mm is None):
        raise invalid(prefix + "gripper_id", "give gripper_id or diameter_mm (exactly one)")
    # cup count: explicit, or the number of positions; both must agree
    if spec.positions_mm is not None:
        n = len(spec.positions_mm)
        if spec.cup_count is not None and spec.cup_count != n:
            raise invalid(prefix + "cup_count", f"cup_count {spec.cup_count} but {n} positions",
                          value=spec.cup_count, limit={"equal": n})
    elif spec.cup_count is not None:
        n = spec.cup_count
    else:
        raise invalid(prefix + "cup_count", "give cup_count or positions_mm", problem="missing")
    area = gripper_area_mm2(gripper) if gripper is not None else float(holding.cup_area_mm2(spec.diameter_mm))

    if spec.ngoi is not None and spec.surface_class is not None:
        raise invalid(prefix + "ngoi", "give ngoi or surface_class, not both")
    if spec.surface_class is not None:
        classes = _per_cup(spec.surface_class, n, prefix + "surface_class")
        ngoi = [tables.ngoi(spec.gripper_id, c, prefix + "surface_class") for c in classes]
    else:
        ngoi = _per_cup(1.0 if spec.ngoi is None else spec.ngoi, n, prefix + "ngoi")

    positions = None if spec.positions_mm is None else _positions_3d(spec.positions_mm)
    if positions is not None:
        _check_cups_apart(positions[:, :2], np.full(n, area), lambda j: f"{prefix}positions_mm.{j}")
    # dead volume: explicit wins (positions may still serve the load distribution)
    if spec.dead_volume_cm3 is not None:
        dead_volume = spec.dead_volume_cm3
    elif positions is not None:
        cup_volume = (gripper.internal_volume_cm3 if gripper is not None and spec.cup_internal_volume_cm3 is None
                      else spec.cup_internal_volume_cm3)
        if cup_volume is None:
            raise invalid(prefix + "cup_internal_volume_cm3", "the dead volume from positions needs the cups' "
                                                              "internal volume (or a gripper_id)", problem="missing")
        with fields_under(prefix):
            dead_volume = volume.dead_volume_cm3(
                positions, cup_volume, distributor_position_mm=_distributor(body),
                hose_inner_diameter_mm=body.hose_inner_diameter_mm, extra_hose_length_mm=body.extra_hose_length_mm,
                distributor_volume_cm3=body.distributor_volume_cm3, fitting_volume_cm3=body.fitting_volume_cm3)
    else:
        raise invalid(prefix + "dead_volume_cm3", "give dead_volume_cm3 or positions_mm", problem="missing")

    # leak rate per cup: explicit wins over the table
    if spec.leak_rate_mbar_s is not None:
        leak = spec.leak_rate_mbar_s
        reference_volume = spec.leak_reference_volume_cm3 or LEAK_REFERENCE_VOLUME_DEFAULT
    elif gripper is not None:
        if spec.leak_reference_volume_cm3 is not None:
            raise invalid(prefix + "leak_reference_volume_cm3", "the leakage row carries its own reference volume; "
                          "give leak_reference_volume_cm3 only with leak_rate_mbar_s")
        if body.roughness_rz_um is None:
            raise invalid("roughness_rz_um", "the leak rate of a table gripper needs the part's roughness_rz_um",
                          problem="missing")
        row = repo.find_leakage_rate(tables.session, gripper.id, body.roughness_rz_um)
        leak, reference_volume = row.leak_rate_mbar_s, row.reference_volume_cm3
    else:
        raise invalid(prefix + "leak_rate_mbar_s", "a configuration without gripper_id needs leak_rate_mbar_s",
                      problem="missing")
    with fields_under(prefix):
        system_leak = pneumatics.system_leak_rate_mbar_s(leak, dead_volume, cup_count=n,
                                                         reference_volume_cm3=reference_volume,
                                                         scaling=body.leak_scaling)
    ejector = tables.ejector(prefix, spec.ejector_id, None) if spec.ejector_id is not None else default_ejector()
    hoses = None
    if body.hose_resistance:
        if positions is None:
            raise invalid(prefix + "positions_mm", "hose_resistance lays each cup's hose from its position: give "
                                                   "positions_mm", problem="missing")
        with fields_under(prefix):
            hoses = hose_model.hoses_from_layout(positions, body.hose_inner_diameter_mm,
                                                 distributor_position_mm=_distributor(body),
                                                 extra_hose_length_mm=body.extra_hose_length_mm)
    config = Configuration(areas_mm2=np.full(n, area), ngoi=np.array(ngoi, float),
                           positions_mm=None if positions is None else positions[:, :2],
                           dead_volume_cm3=float(dead_volume), system_leak_rate_mbar_s=float(system_leak),
                           hoses=hoses, hose_inner_diameter_mm=body.hose_inner_diameter_mm if hoses else None)
    return _Row(index=index, name=spec.name, config=config, ejector=ejector, positions_mm=positions)


def _axis(body: GridRequest, name: str) -> np.ndarray:
    r: GridPressureRange = getattr(body, name)
    with fields_under(name + "."):
        points = pneumatics.pressure_axis_points(r.start, r.stop, r.step)
        if points > MAX_AXIS_POINTS:
            raise invalid("step", f"{name} has {points} points, more than {MAX_AXIS_POINTS}",
                          value=r.step, limit={"max_points": MAX_AXIS_POINTS})
    _below_ambient(name + ".stop", r.stop, body.ambient_mbar)
    if name == "target_mbar" and r.start <= 0:
        raise invalid(name + ".start", "a target vacuum must be positive", value=r.start, limit={"gt": 0})
    return pneumatics.pressure_axis_mbar(r.start, r.stop, r.step)


@dataclasses.dataclass(frozen=True)
class GridAnswer:
    """The grid calculator's answer: the request's resolved rows (candidates, then the reference
    when given), their requirements, the evaluated grid and the choice."""

    rows: list[_Row]
    requirements: list[Requirement]
    grid: CycleGrid
    candidates: int
    reference_row: int | None
    required_force_n: float
    best: pneumatics.BestCell | None
    reference_best: pneumatics.BestCell | None
    savings_vs_reference_percent: float | None
    savings_vs_continuous_percent: float | None
    air_specific_energy_kwh_per_m3: float | None
    process_time_s: float
    ambient_mbar: float
    evacuation_factor: float
    operation: Operation | None = None

    def cell(self, best: pneumatics.BestCell | None) -> dict[str, Any] | None:
        """A best cell as the answer names it (configuration index -1 = the reference)."""
        if best is None:
            return None
        row = self.rows[best.configuration]
        energy = (None if self.air_specific_energy_kwh_per_m3 is None
                  else best.air_consumption_l * self.air_specific_energy_kwh_per_m3)
        valves = switching(cycle_at(row.config, row.ejector, target_mbar=best.target_mbar,
                                    minimum_mbar=best.minimum_mbar, process_time_s=self.process_time_s,
                                    ambient_mbar=self.ambient_mbar, evacuation_factor=self.evacuation_factor))
        return {"configuration": row.index, "name": row.name, "target_mbar": best.target_mbar,
                "minimum_mbar": best.minimum_mbar,
                "air_consumption_l": finite("air_consumption_l", best.air_consumption_l),
                "ejector_on_time_s": finite("ejector_on_time_s", best.ejector_on_time_s),
                "continuous_air_consumption_l": finite("continuous_air_consumption_l",
                                                       best.continuous_air_consumption_l),
                "energy_wh": finite("energy_wh", energy), "pulses": valves["pulses"],
                "switching_frequency_hz": valves["switching_frequency_hz"],
                "per_year": per_year(best.air_consumption_l, self.operation),
                "savings_per_year": savings_per_year_of(
                    best.air_consumption_l, self.operation,
                    reference_air_per_cycle_l=None if self.reference_best is None or best is self.reference_best
                    else self.reference_best.air_consumption_l,
                    continuous_air_per_cycle_l=best.continuous_air_consumption_l)}

    def configuration(self, i: int) -> dict[str, Any]:
        """Row i's numbers and its [target][minimum] arrays (None where infeasible or undefined)."""
        row, need, grid = self.rows[i], self.requirements[i], self.grid
        feasible = grid.feasible[i]
        return {
            "index": row.index, "name": row.name, "cup_count": row.config.cup_count,
            "dead_volume_cm3": finite("dead_volume_cm3", row.config.dead_volume_cm3),
            "system_leak_rate_mbar_s": finite("system_leak_rate_mbar_s", row.config.system_leak_rate_mbar_s),
            "required_minimum_mbar": finite("required_minimum_mbar", need.required_minimum_mbar),
            "oversizing_factor": finite("oversizing_factor", need.oversizing_factor),
            "distribution": need.distribution,
            "unbalanced_moment_nmm": finite("unbalanced_moment_nmm", need.share.unbalanced_moment_nmm),
            "pushed_cups": np.flatnonzero(need.share.pushed).tolist(),
            **{k: v for k, v in row.ejector.describe().items() if k not in ("ejector_id", "ejector_name")},
            "ejector_id": row.ejector.id,
            "reachable_vacuum_mbar": finite("reachable_vacuum_mbar", grid.reachable_vacuum_mbar[i]),
            "pulses": nullable_grid("pulses", grid.pulses[i], np.ones_like(feasible)),
            "continuous_air_consumption_l": finite("continuous_air_consumption_l",
                                                   grid.continuous_air_consumption_l[i]),
            "air_consumption_l": nullable_grid("air_consumption_l", grid.air_consumption_l[i], feasible),
            "ejector_on_time_s": nullable_grid("ejector_on_time_s", grid.ejector_on_time_s[i], np.ones_like(feasible)),
            "feasible": feasible.tolist(), "reason": _REASON_NAMES[grid.reason[i]].tolist(),
            "best": self.cell(pneumatics.best_cell(grid, [i])),
        }


def nullable_grid(name: str, values: np.ndarray, keep: np.ndarray) -> list[list[float | None]]:
    """(T, M) floats → nested lists, None where ``keep`` is False or the value is NaN (the core's
    "does not exist"). An infinity would be an overflow: refused, never turned into None."""
    if np.isinf(values).any():
        raise invalid(name, f"the inputs make {name} overflow", problem="not finite")
    out = values.astype(object)
    out[~(keep & ~np.isnan(values))] = None
    return out.tolist()


def grid(body: GridRequest, session: Session) -> GridAnswer:
    """Air consumption of explicit configurations over a (Δp, Δp_min) grid, and the best cell."""
    if (body.reference is None) == (body.load is None):
        raise invalid("reference", "give reference (reference mode) or load (load mode), exactly one")
    if body.reference is not None and body.reference_index is not None:
        raise invalid("reference_index", "reference_index is for load mode; reference mode has its own reference")
    if body.reference_index is not None and body.reference_index >= len(body.configurations):
        raise invalid("reference_index", "no such configuration", value=body.reference_index,
                      limit={"lt": len(body.configurations)})
    target, minimum = _axis(body, "target_mbar"), _axis(body, "minimum_mbar")
    _below_ambient("max_vacuum_mbar", body.max_vacuum_mbar, body.ambient_mbar)
    if body.reference is not None:
        _below_ambient("reference.target_mbar", body.reference.target_mbar, body.ambient_mbar)
    k = len(body.configurations) + (body.reference is not None)
    cells = k * target.size * minimum.size
    if cells > MAX_GRID_CELLS:
        raise invalid("target_mbar", f"{k} configurations × {target.size} targets × {minimum.size} minima = "
                                     f"{cells} cells, more than {MAX_GRID_CELLS}", value=cells,
                      limit={"max_cells": MAX_GRID_CELLS})

    tables = _Tables(session)
    request_ejector: list[Ejector] = []

    def default_ejector() -> Ejector:
        if not request_ejector:     # resolved once, and only if some configuration needs it
            request_ejector.append(tables.ejector("", body.ejector_id, body))
        return request_ejector[0]

    rows = [_resolve_configuration(c, i, f"configurations.{i}.", body, tables, default_ejector)
            for i, c in enumerate(body.configurations)]
    load_point = (0.0, 0.0) if body.center_of_mass_mm is None else tuple(body.center_of_mass_mm[:2])
    if body.reference is not None:
        reference = _resolve_configuration(body.reference.configuration, -1, "reference.configuration.", body,
                                           tables, default_ejector)
        rows.append(reference)
        task = reference_task(reference.config, body.reference.target_mbar, distribution=body.distribution,
                              load_point_mm=load_point)
    else:
        assert body.load is not None
        with fields_under("load."):
            force, _, _ = loads.required_force_n(body.load, body.load.mass_kg)
        with fields_under("load."):
            reading = loads.read_load(body.load, body.load.mass_kg)
        task = HoldingTask(mode="load", required_force_n=force, distribution=body.distribution,
                           load_point_mm=load_point, load=reading,
                           center_of_mass_mm=_center_of_mass_3d(body.center_of_mass_mm))

    requirements = []
    for row in rows:
        prefix = "reference.configuration." if row.index < 0 else f"configurations.{row.index}."
        with fields_under(prefix):      # the core's cup_index stays beside configurations.N.ngoi
            requirements.append(requirement(row.config, task))

    evaluated = evaluate([(r.config, r.ejector, need) for r, need in zip(rows, requirements)],
                         target_mbar=target, minimum_mbar=minimum, process_time_s=body.process_time_s,
                         ambient_mbar=body.ambient_mbar, evacuation_factor=body.evacuation_factor)
    candidates = len(body.configurations)
    reference_row = candidates if body.reference is not None else body.reference_index
    choice = choose(evaluated, candidates=range(candidates),
                    references=[] if reference_row is None else [reference_row])
    return GridAnswer(rows=rows, requirements=requirements, grid=evaluated, candidates=candidates,
                      reference_row=candidates if body.reference is not None else None,
                      required_force_n=float(finite("required_force_n", task.required_force_n)),
                      best=choice.best, reference_best=choice.reference_best,
                      savings_vs_reference_percent=finite("savings_vs_reference_percent",
                                                          percent(choice.savings_vs_reference)),
                      savings_vs_continuous_percent=finite("savings_vs_continuous_percent",
                                                           percent(choice.savings_vs_continuous)),
                      air_specific_energy_kwh_per_m3=body.air_specific_energy_kwh_per_m3,
                      process_time_s=body.process_time_s, ambient_mbar=body.ambient_mbar,
                      evacuation_factor=body.evacuation_factor, operation=operation_of(body.operation))

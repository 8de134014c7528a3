"""Synchronous pneumatic calculators: air consumption at one operating point, holding force and
load distribution, and the dimensioning grid (MODEL.md §1–§5).

The routes are thin: they resolve table references (gripper, leakage row, ejector, nGOI) through
``gripdb.repositories.data``, call the numeric core and shape the answer. Physically impossible
input is a 422 problem naming the field (the core's :class:`InvalidInput` carries the field; the
router prefixes nested paths such as ``configurations.2.ngoi``); a valid but infeasible operating
point is a 200 with ``feasible: false`` and the reason. Every number returned is finite: NaN
(a quantity that does not exist) becomes ``null`` deliberately, anything infinite is an error.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
from fastapi import APIRouter, Response
from sqlalchemy.orm import Session

from gripdb.core import holding, pneumatics, volume
from gripdb import loads
from gripdb.errors import InvalidInput
from gripdb.repositories import data as repo
from service.calculation_schemas import (AirConsumptionRequest, AirConsumptionResponse, CupLoad, CupSpec,
                                         GridCell, GridConfiguration, GridConfigurationResult, GridRequest,
                                         GridResponse, HoldingForceRequest, HoldingForceResponse, CalculatorLoad)
from service.deps import SessionDep
from service.problems import problem_responses

router = APIRouter(prefix="/v1/calculations", tags=["calculations"])

#: Bounds of one grid request (all configurations incl. the reference × targets × minima).
MAX_GRID_CELLS = 100_000
MAX_AXIS_POINTS = 2001
_REASON_NAMES = np.array(pneumatics.REASONS, dtype=object)


# --------------------------------------------------------------------------------------------
# Small helpers
# --------------------------------------------------------------------------------------------

def _invalid(field: str, detail: str, **entry: Any) -> InvalidInput:
    return InvalidInput(detail, errors=[{"field": field, **(entry or {"problem": detail})}])


@contextmanager
def _fields_under(prefix: str) -> Iterator[None]:
    """Prefix the field names of InvalidInput raised inside (``mass_kg`` → ``load.mass_kg``)."""
    try:
        yield
    except InvalidInput as exc:
        for error in exc.errors:
            if "field" in error and prefix:
                error["field"] = prefix + str(error["field"])
        raise


def _percent(name: str, fraction: float | None) -> float | None:
    """A saving given as a fraction (``pneumatics.GridChoice``) in percent, None for None."""
    return None if fraction is None else _finite(name, 100.0 * fraction)


def _finite(name: str, value: float | None) -> float | None:
    """A finite float, None for None; an overflow is refused rather than serialised as null."""
    if value is None:
        return None
    value = float(value)
    if not math.isfinite(value):
        raise _invalid(name, f"the inputs make {name} overflow", problem="not finite")
    return value


def _nullable_grid(name: str, values: np.ndarray, keep: np.ndarray) -> list[list[float | None]]:
    """(T, M) floats → nested lists, None where ``keep`` is False or the value is NaN (the core's
    "does not exist"). An infinity would be an overflow: refused, never turned into null."""
    if np.isinf(values).any():
        raise _invalid(name, f"the inputs make {name} overflow", problem="not finite")
    out = values.astype(object)
    out[~(keep & ~np.isnan(values))] = None
    return out.tolist()


def _ejector(session: Session, prefix: str, ejector_id: int | None, suction_flow_l_min: float | None,
             air_consumption_l_min: float | None, max_vacuum_mbar: float | None) -> tuple[float, float, float | None]:
    """(S l/min, C_EJ l/min, max vacuum mbar or None) from the ejector table or explicit values."""
    if ejector_id is not None:
        explicit = [n for n, v in (("suction_flow_l_min", suction_flow_l_min),
                                   ("air_consumption_l_min", air_consumption_l_min),
                                   ("max_vacuum_mbar", max_vacuum_mbar)) if v is not None]
        if explicit:
            raise _invalid(prefix + explicit[0], "give ejector_id or the ejector's values, not both")
        row = repo.get_ejector(session, ejector_id, field=prefix + "ejector_id")
        return row.suction_flow_l_min, row.air_consumption_l_min, row.max_vacuum_mbar
    for name, value in (("suction_flow_l_min", suction_flow_l_min), ("air_consumption_l_min", air_consumption_l_min)):
        if value is None:
            raise _invalid(prefix + name, f"{name} is required unless ejector_id is given", problem="missing")
    return suction_flow_l_min, air_consumption_l_min, max_vacuum_mbar


def _required_force(spec: CalculatorLoad) -> tuple[float, float, str]:
    """(F_req N, F_res N, load model) of a load spec (MODEL.md §1)."""
    return loads.required_force_n(spec, spec.mass_kg)


class _Grippers:
    """Gripper rows of one request, looked up once each."""

    def __init__(self, session: Session) -> None:
        self.session = session
        self._rows: dict[int, Any] = {}

    def get(self, gripper_id: int, field: str):
        if gripper_id not in self._rows:
            self._rows[gripper_id] = repo.get_gripper(self.session, gripper_id, field=field)
        return self._rows[gripper_id]

    @staticmethod
    def area_mm2(row) -> float:
        # The stored effective area wins over the nominal π d²/4 (MODEL.md §1).
        return float(row.effective_area_mm2) if row.effective_area_mm2 else float(holding.cup_area_mm2(row.diameter_mm))

    def ngoi(self, gripper_id: int | None, surface_class: str, field: str) -> float:
        if gripper_id is None:
            raise _invalid(field, "surface_class needs gripper_id (nGOI is stored per gripper)")
        row = repo.get_holding_factor(self.session, gripper_id, surface_class)
        if row is None:
            raise _invalid(field, f"gripper {gripper_id} has no nGOI for surface class {surface_class!r}: "
                                  "not graspable there", value=surface_class, problem="no nGOI row")
        return float(row.ngoi)


def _positions_3d(positions: list[list[float]]) -> np.ndarray:
    """(n, 2|3) lists → (n, 3) array, z = 0 where only (x, y) was given."""
    out = np.zeros((len(positions), 3))
    for i, p in enumerate(positions):
        out[i, : len(p)] = p
    return out


def _check_cups_apart(positions_xy: np.ndarray, areas_mm2: np.ndarray, field) -> None:
    """422 when two cups overlap in the grip plane: centres closer than the sum of their radii.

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
        raise _invalid(field(j), f"cup {j} overlaps cup {i}: centres {distance[i, j]:.4g} mm apart, "
                                 f"less than the {needed[i, j]:.4g} mm their radii need",
                       value=float(distance[i, j]), limit={"ge": float(needed[i, j])}, problem="cups overlap")


def _below_ambient(field: str, value: float | None, ambient_mbar: float) -> None:
    """A vacuum of p_a or more is impossible (absolute pressure ≤ 0): 422 naming the field."""
    if value is not None and value >= ambient_mbar:
        raise _invalid(field, f"a vacuum of {value} mbar is not below ambient {ambient_mbar} mbar",
                       value=value, limit={"lt": ambient_mbar})


# --------------------------------------------------------------------------------------------
# POST /air-consumption
# --------------------------------------------------------------------------------------------

@router.post("/air-consumption", operation_id="calculate_air_consumption", response_model=AirConsumptionResponse,
             response_model_exclude_unset=True, responses=problem_responses(422),
             summary="Compressed air of one configuration at one operating point (paper Eqs. 4–10)")
def calculate_air_consumption(body: AirConsumptionRequest, session: SessionDep) -> AirConsumptionResponse:
    if body.leak_rate_mbar_s is not None:
        for name in ("gripper_id", "roughness_rz_um"):
            if getattr(body, name) is not None:
                raise _invalid(name, "give leak_rate_mbar_s or gripper_id + roughness_rz_um, not both")
        leak_rate, reference_volume = body.leak_rate_mbar_s, body.leak_reference_volume_cm3
    else:
        for name in ("gripper_id", "roughness_rz_um"):
            if getattr(body, name) is None:
                raise _invalid(name, f"{name} is required unless leak_rate_mbar_s is given", problem="missing")
        if "leak_reference_volume_cm3" in body.model_fields_set:
            raise _invalid("leak_reference_volume_cm3", "the leakage row carries its own reference volume")
        repo.get_gripper(session, body.gripper_id)
        row = repo.find_leakage_rate(session, body.gripper_id, body.roughness_rz_um)
        leak_rate, reference_volume = row.leak_rate_mbar_s, row.reference_volume_cm3
    _below_ambient("max_vacuum_mbar", body.max_vacuum_mbar, body.ambient_mbar)
    suction, consumption, max_vacuum = _ejector(session, "", body.ejector_id, body.suction_flow_l_min,
                                                body.air_consumption_l_min, body.max_vacuum_mbar)

    system_leak = pneumatics.system_leak_rate_mbar_s(
        leak_rate, body.dead_volume_cm3, cup_count=body.cup_count, reference_volume_cm3=reference_volume,
        scaling=body.leak_scaling)
    result = pneumatics.evaluate_cycle(
        dead_volume_cm3=body.dead_volume_cm3, system_leak_rate_mbar_s=system_leak,
        suction_flow_l_min=suction, air_consumption_l_min=consumption, target_mbar=body.target_mbar,
        minimum_mbar=body.minimum_mbar, process_time_s=body.process_time_s, ambient_mbar=body.ambient_mbar,
        evacuation_factor=body.evacuation_factor,
        max_vacuum_mbar=math.inf if max_vacuum is None else max_vacuum,
        air_specific_energy_kwh_per_m3=body.air_specific_energy_kwh_per_m3)
    fields = dataclasses.asdict(result)
    if body.air_specific_energy_kwh_per_m3 is None:
        del fields["energy_wh"]            # only when asked (response_model_exclude_unset)
    for name, value in fields.items():
        if isinstance(value, float):
            _finite(name, value)
    return AirConsumptionResponse(**fields)


# --------------------------------------------------------------------------------------------
# POST /holding-force
# --------------------------------------------------------------------------------------------

def _cup_table(grippers: _Grippers, cups: list[CupSpec]) -> tuple[np.ndarray, np.ndarray]:
    """Per-cup (area mm², nGOI) of the request's cups."""
    areas, ngois = [], []
    for i, cup in enumerate(cups):
        prefix = f"cups.{i}."
        if (cup.diameter_mm is None) == (cup.gripper_id is None):
            raise _invalid(prefix + "diameter_mm", "give each cup diameter_mm or gripper_id (exactly one)")
        if cup.gripper_id is not None:
            areas.append(grippers.area_mm2(grippers.get(cup.gripper_id, prefix + "gripper_id")))
        else:
            areas.append(float(holding.cup_area_mm2(cup.diameter_mm)))
        if cup.ngoi is not None and cup.surface_class is not None:
            raise _invalid(prefix + "ngoi", "give ngoi or surface_class, not both")
        if cup.surface_class is not None:
            ngois.append(grippers.ngoi(cup.gripper_id, cup.surface_class, prefix + "surface_class"))
        else:
            ngois.append(1.0 if cup.ngoi is None else cup.ngoi)
    return np.array(areas), np.array(ngois)


@router.post("/holding-force", operation_id="calculate_holding_force", response_model=HoldingForceResponse,
             responses=problem_responses(422),
             summary="Required force, its distribution over the cups and the required vacuum (MODEL.md §1)")
def calculate_holding_force(body: HoldingForceRequest, session: SessionDep) -> HoldingForceResponse:
    force, resultant, load_model = _required_force(body)
    areas, ngois = _cup_table(_Grippers(session), body.cups)
    given = [c.position_mm is not None for c in body.cups]
    distribution = body.distribution or ("rigid" if all(given) else "sum")
    if distribution == "rigid" and not all(given):
        missing = given.index(False)
        raise _invalid(f"cups.{missing}.position_mm", "the rigid distribution needs every cup's position",
                       problem="missing")
    if distribution != "rigid" and any(given) and body.distribution is None:
        missing = given.index(False)
        raise _invalid(f"cups.{missing}.position_mm", "give every cup a position (rigid distribution) or none (sum)",
                       problem="missing")
    placed = [i for i, g in enumerate(given) if g]
    placed_xy = _positions_3d([body.cups[i].position_mm for i in placed])[:, :2]
    _check_cups_apart(placed_xy, areas[placed], lambda j: f"cups.{placed[j]}.position_mm")
    positions = placed_xy if distribution == "rigid" else None      # rigid: every cup is placed
    load_point = (0.0, 0.0) if body.center_of_mass_mm is None else tuple(body.center_of_mass_mm[:2])
    try:
        share = holding.load_share(force, areas, ngois, distribution=distribution, positions_mm=positions,
                                   load_point_mm=load_point)
    except InvalidInput as exc:
        for error in exc.errors:        # the core names the cup by index: name the request's field
            if error.get("field") == "ngoi" and "cup_index" in error:
                error["field"] = f"cups.{error.pop('cup_index')}.ngoi"
        raise

    warnings = []
    if distribution == "sum" and body.center_of_mass_mm is not None:
        warnings.append("center_of_mass_mm is not used by the sum distribution (every cup carries the load in "
                        "proportion to nGOI·A): give every cup a position for the rigid distribution")
    if share.pushed.any():
        warnings.append(f"cups {np.flatnonzero(share.pushed).tolist()} are pressed onto the part, not pulled: "
                        "the load point lies outside their support")
    unbalanced = _finite("unbalanced_moment_nmm", share.unbalanced_moment_nmm)   # 0 unless it tilts
    if share.tilts:
        warnings.append(f"{unbalanced:.4g} N·mm of the load moment cannot be carried by the cups' normal forces "
                        "(collinear or single cups with the load point off their line): the part would tilt")
    if share.required_vacuum_mbar >= body.ambient_mbar:
        warnings.append(f"the required vacuum {share.required_vacuum_mbar:.1f} mbar is not below ambient "
                        f"{body.ambient_mbar} mbar: these cups cannot hold the part")
    cups = [CupLoad(area_mm2=_finite("area_mm2", a), ngoi=g, force_n=_finite("force_n", f),
                    required_vacuum_mbar=_finite("required_vacuum_mbar", v), pushed=bool(p))
            for a, g, f, v, p in zip(areas, ngois, share.cup_forces_n, share.cup_required_vacuum_mbar, share.pushed)]
    return HoldingForceResponse(
        resultant_force_n=_finite("resultant_force_n", resultant), required_force_n=_finite("required_force_n", force),
        load_model=load_model, distribution=distribution,
        required_vacuum_mbar=_finite("required_vacuum_mbar", share.required_vacuum_mbar),
        governing_cup=share.governing_cup, unbalanced_moment_nmm=unbalanced,
        holdable=bool(share.required_vacuum_mbar < body.ambient_mbar and not share.tilts),
        warnings=warnings, cups=cups)


# --------------------------------------------------------------------------------------------
# POST /grid
# --------------------------------------------------------------------------------------------

@dataclasses.dataclass
class _Config:
    """A configuration resolved to numbers."""

    index: int
    name: str | None
    cup_count: int
    areas_mm2: np.ndarray
    ngoi: np.ndarray
    positions_mm: np.ndarray | None          # (n, 3)
    dead_volume_cm3: float
    system_leak_rate_mbar_s: float
    suction_flow_l_min: float
    air_consumption_l_min: float
    max_vacuum_mbar: float | None


@dataclasses.dataclass(frozen=True)
class _Requirement:
    """What one configuration must hold: its load share, the rule that shared it, the
    oversizing factor k (reference mode, else None) and Δp_req, mbar (the force balance's, also
    where the layout tilts: the grid holds a tilting layout at no Δp_min, from ``share.tilts``)."""

    share: holding.LoadShare
    distribution: str
    oversizing_factor: float | None
    required_minimum_mbar: float


def _per_cup(value, n: int, field: str) -> list:
    values = value if isinstance(value, list) else [value] * n
    if len(values) != n:
        raise _invalid(field, f"{field} needs one value per cup ({n}) or a single value", value=len(values),
                       limit={"length": n})
    return values


def _resolve_configuration(spec: GridConfiguration, index: int, prefix: str, body: GridRequest,
                           grippers: _Grippers, default_ejector) -> _Config:
    session = grippers.session
    gripper = grippers.get(spec.gripper_id, prefix + "gripper_id") if spec.gripper_id is not None else None
    if (gripper is None) == (spec.diameter_mm is None):
        raise _invalid(prefix + "gripper_id", "give gripper_id or diameter_mm (exactly one)")
    # cup count: explicit, or the number of positions; both must agree
    if spec.positions_mm is not None:
        n = len(spec.positions_mm)
        if spec.cup_count is not None and spec.cup_count != n:
            raise _invalid(prefix + "cup_count", f"cup_count {spec.cup_count} but {n} positions",
                           value=spec.cup_count, limit={"equal": n})
    elif spec.cup_count is not None:
        n = spec.cup_count
    else:
        raise _invalid(prefix + "cup_count", "give cup_count or positions_mm", problem="missing")
    area = grippers.area_mm2(gripper) if gripper is not None else float(holding.cup_area_mm2(spec.diameter_mm))

    # nGOI per cup
    if spec.ngoi is not None and spec.surface_class is not None:
        raise _invalid(prefix + "ngoi", "give ngoi or surface_class, not both")
    if spec.surface_class is not None:
        classes = _per_cup(spec.surface_class, n, prefix + "surface_class")
        ngoi = [grippers.ngoi(spec.gripper_id, c, prefix + "surface_class") for c in classes]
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
            raise _invalid(prefix + "cup_internal_volume_cm3", "the dead volume from positions needs the cups' "
                                                               "internal volume (or a gripper_id)", problem="missing")
        distributor = np.zeros(3)
        if body.center_of_mass_mm is not None:
            distributor[: len(body.center_of_mass_mm)] = body.center_of_mass_mm
        with _fields_under(prefix):
            dead_volume = volume.dead_volume_cm3(
                positions, cup_volume, distributor_position_mm=distributor,
                hose_inner_diameter_mm=body.hose_inner_diameter_mm, extra_hose_length_mm=body.extra_hose_length_mm,
                distributor_volume_cm3=body.distributor_volume_cm3, fitting_volume_cm3=body.fitting_volume_cm3)
    else:
        raise _invalid(prefix + "dead_volume_cm3", "give dead_volume_cm3 or positions_mm", problem="missing")

    # leak rate per cup: explicit wins over the table
    if spec.leak_rate_mbar_s is not None:
        leak, reference_volume = spec.leak_rate_mbar_s, spec.leak_reference_volume_cm3 or 85.0
    elif gripper is not None:
        if spec.leak_reference_volume_cm3 is not None:
            raise _invalid(prefix + "leak_reference_volume_cm3", "the leakage row carries its own reference volume; "
                           "give leak_reference_volume_cm3 only with leak_rate_mbar_s")
        if body.roughness_rz_um is None:
            raise _invalid("roughness_rz_um", "the leak rate of a table gripper needs the part's roughness_rz_um",
                           problem="missing")
        row = repo.find_leakage_rate(session, gripper.id, body.roughness_rz_um)
        leak, reference_volume = row.leak_rate_mbar_s, row.reference_volume_cm3
    else:
        raise _invalid(prefix + "leak_rate_mbar_s", "a configuration without gripper_id needs leak_rate_mbar_s",
                       problem="missing")
    with _fields_under(prefix):
        system_leak = pneumatics.system_leak_rate_mbar_s(leak, dead_volume, cup_count=n,
                                                         reference_volume_cm3=reference_volume,
                                                         scaling=body.leak_scaling)
    if spec.ejector_id is not None:
        ejector = _ejector(session, prefix, spec.ejector_id, None, None, None)
    else:
        ejector = default_ejector()
    return _Config(index=index, name=spec.name, cup_count=n, areas_mm2=np.full(n, area), ngoi=np.array(ngoi, float),
                   positions_mm=positions, dead_volume_cm3=float(dead_volume), system_leak_rate_mbar_s=float(system_leak),
                   suction_flow_l_min=ejector[0], air_consumption_l_min=ejector[1], max_vacuum_mbar=ejector[2])


def _axis(body: GridRequest, name: str) -> np.ndarray:
    r = getattr(body, name)
    with _fields_under(name + "."):
        points = pneumatics.pressure_axis_points(r.start, r.stop, r.step)
        if points > MAX_AXIS_POINTS:
            raise _invalid("step", f"{name} has {points} points, more than {MAX_AXIS_POINTS}",
                           value=r.step, limit={"max_points": MAX_AXIS_POINTS})
    _below_ambient(name + ".stop", r.stop, body.ambient_mbar)
    if name == "target_mbar" and r.start <= 0:
        raise _invalid(name + ".start", "a target vacuum must be positive", value=r.start, limit={"gt": 0})
    return pneumatics.pressure_axis_mbar(r.start, r.stop, r.step)


def _cell(grid: pneumatics.CycleGrid, best: pneumatics.BestCell | None, configs: list[_Config],
          energy_kwh_per_m3: float | None) -> GridCell | None:
    if best is None:
        return None
    config = configs[best.configuration]
    energy = None if energy_kwh_per_m3 is None else best.air_consumption_l * energy_kwh_per_m3
    return GridCell(configuration=config.index, name=config.name, target_mbar=best.target_mbar,
                    minimum_mbar=best.minimum_mbar, air_consumption_l=_finite("air_consumption_l", best.air_consumption_l),
                    ejector_on_time_s=_finite("ejector_on_time_s", best.ejector_on_time_s),
                    continuous_air_consumption_l=_finite("continuous_air_consumption_l",
                                                         best.continuous_air_consumption_l),
                    energy_wh=_finite("energy_wh", energy))


@router.post("/grid", operation_id="calculate_grid", response_model=GridResponse, responses=problem_responses(422),
             summary="Air consumption of explicit configurations over a (Δp, Δp_min) grid, and the best cell")
def calculate_grid(body: GridRequest, session: SessionDep) -> Response:
    if (body.reference is None) == (body.load is None):
        raise _invalid("reference", "give reference (reference mode) or load (load mode), exactly one")
    if body.reference is not None and body.reference_index is not None:
        raise _invalid("reference_index", "reference_index is for load mode; reference mode has its own reference")
    if body.reference_index is not None and body.reference_index >= len(body.configurations):
        raise _invalid("reference_index", "no such configuration", value=body.reference_index,
                       limit={"lt": len(body.configurations)})
    target, minimum = _axis(body, "target_mbar"), _axis(body, "minimum_mbar")
    _below_ambient("max_vacuum_mbar", body.max_vacuum_mbar, body.ambient_mbar)
    if body.reference is not None:
        _below_ambient("reference.target_mbar", body.reference.target_mbar, body.ambient_mbar)
    k = len(body.configurations) + (body.reference is not None)
    cells = k * target.size * minimum.size
    if cells > MAX_GRID_CELLS:
        raise _invalid("target_mbar", f"{k} configurations × {target.size} targets × {minimum.size} minima = "
                                      f"{cells} cells, more than {MAX_GRID_CELLS}", value=cells,
                       limit={"max_cells": MAX_GRID_CELLS})

    grippers = _Grippers(session)
    request_ejector: list = []

    def default_ejector():
        if not request_ejector:     # resolved once, and only if some configuration needs it
            request_ejector.append(_ejector(session, "", body.ejector_id, body.suction_flow_l_min,
                                            body.air_consumption_l_min, body.max_vacuum_mbar))
        return request_ejector[0]

    configs = [_resolve_configuration(c, i, f"configurations.{i}.", body, grippers, default_ejector)
               for i, c in enumerate(body.configurations)]
    reference = None
    if body.reference is not None:
        reference = _resolve_configuration(body.reference.configuration, -1, "reference.configuration.", body,
                                           grippers, default_ejector)

    # --- what must be held, and each configuration's Δp_req -----------------------------------
    if body.reference is not None:
        required_force = holding.reference_required_force_n(body.reference.target_mbar, reference.ngoi,
                                                            reference.areas_mm2)
        if not (math.isfinite(required_force) and required_force > 0):
            # the reference's nGOI·A·Δp_ref underflowed (or overflowed): it is the reference's
            # fault, not the first configuration's, which load_share below would have named
            raise _invalid("reference.configuration", f"the reference holds {required_force!r} N at "
                           f"{body.reference.target_mbar:g} mbar: its cups' nGOI·area is too small or too large",
                           value=required_force, problem="reference force not positive and finite")
    else:
        with _fields_under("load."):
            required_force, _, _ = _required_force(body.load)
    load_point = np.zeros(2) if body.center_of_mass_mm is None else np.array(body.center_of_mass_mm[:2])
    evaluated = configs + ([reference] if reference is not None else [])
    requirements = []
    for c in evaluated:
        prefix = "reference.configuration." if c.index < 0 else f"configurations.{c.index}."
        distribution = body.distribution or ("sum" if body.reference is not None or c.positions_mm is None else "rigid")
        if distribution == "rigid" and c.positions_mm is None:
            raise _invalid(prefix + "positions_mm", "the rigid distribution needs the cup positions", problem="missing")
        with _fields_under(prefix):
            share = holding.load_share(required_force, c.areas_mm2, c.ngoi, distribution=distribution,
                                       positions_mm=None if c.positions_mm is None else c.positions_mm[:, :2],
                                       load_point_mm=load_point)
        k_over = None
        required_mbar = share.required_vacuum_mbar
        if body.reference is not None:
            k_over = holding.oversizing_factor(c.ngoi, c.areas_mm2, reference.ngoi, reference.areas_mm2)
            if distribution == "sum":
                # Δp_req = Δp_ref / k (MODEL.md §1), as a job computes it: the round trip through
                # F_req gave 600.0000000000001 mbar for a copy of a 600 mbar reference, and
                # its own (Δp, 600) cells were "below_required_minimum"
                required_mbar = float(holding.reference_required_vacuum_mbar(body.reference.target_mbar, k_over))
        requirements.append(_Requirement(share, distribution, k_over, required_mbar))

    # --- the grid ---------------------------------------------------------------------------
    def column(attr):
        return np.array([getattr(c, attr) for c in evaluated], dtype=float)

    max_vacuum = np.array([math.inf if c.max_vacuum_mbar is None else c.max_vacuum_mbar for c in evaluated])
    grid = pneumatics.evaluate_grid(
        dead_volume_cm3=column("dead_volume_cm3"), system_leak_rate_mbar_s=column("system_leak_rate_mbar_s"),
        suction_flow_l_min=column("suction_flow_l_min"), air_consumption_l_min=column("air_consumption_l_min"),
        target_mbar=target, minimum_mbar=minimum, process_time_s=body.process_time_s, max_vacuum_mbar=max_vacuum,
        # a layout that tilts holds at no Δp_min: every cell "below_required_minimum"
        required_minimum_mbar=np.array([math.inf if r.share.tilts else r.required_minimum_mbar
                                        for r in requirements]),
        ambient_mbar=body.ambient_mbar, evacuation_factor=body.evacuation_factor)
    reference_row = len(configs) if reference is not None else body.reference_index
    candidates = list(range(len(configs)))
    choice = pneumatics.choose_best(grid, reference_configuration=reference_row, candidate_configurations=candidates)

    def result(row: int) -> GridConfigurationResult:
        c, need = evaluated[row], requirements[row]
        share = need.share
        feasible = grid.feasible[row]
        # Built without re-validation (model_construct): every number was checked finite above
        # and the arrays come from the core as Python floats/bools/strings; validating ~10⁵
        # cells twice (here and as response_model) cost more than the whole computation.
        return GridConfigurationResult.model_construct(
            index=c.index, name=c.name, cup_count=c.cup_count, dead_volume_cm3=_finite("dead_volume_cm3", c.dead_volume_cm3),
            system_leak_rate_mbar_s=_finite("system_leak_rate_mbar_s", c.system_leak_rate_mbar_s),
            required_minimum_mbar=_finite("required_minimum_mbar", need.required_minimum_mbar),
            oversizing_factor=_finite("oversizing_factor", need.oversizing_factor), distribution=need.distribution,
            unbalanced_moment_nmm=_finite("unbalanced_moment_nmm", share.unbalanced_moment_nmm),
            pushed_cups=np.flatnonzero(share.pushed).tolist(),
            suction_flow_l_min=c.suction_flow_l_min, air_consumption_l_min=c.air_consumption_l_min,
            max_vacuum_mbar=c.max_vacuum_mbar,
            continuous_air_consumption_l=_finite("continuous_air_consumption_l",
                                                 grid.continuous_air_consumption_l[row]),
            air_consumption_l=_nullable_grid("air_consumption_l", grid.air_consumption_l[row], feasible),
            ejector_on_time_s=_nullable_grid("ejector_on_time_s", grid.ejector_on_time_s[row], np.ones_like(feasible)),
            feasible=feasible.tolist(), reason=_REASON_NAMES[grid.reason[row]].tolist(),
            best=_cell(grid, pneumatics.best_cell(grid, [row]), evaluated, body.air_specific_energy_kwh_per_m3))

    response = GridResponse.model_construct(
        target_mbar=target.tolist(), minimum_mbar=minimum.tolist(), required_force_n=_finite("required_force_n",
                                                                                             required_force),
        configurations=[result(i) for i in range(len(configs))],
        reference=result(len(configs)) if reference is not None else None,
        best=_cell(grid, choice.best, evaluated, body.air_specific_energy_kwh_per_m3),
        reference_best=_cell(grid, choice.reference_best, evaluated, body.air_specific_energy_kwh_per_m3),
        # percent, as a job's savings (the fraction here was read as percent, 0.17 for 17 %)
        savings_vs_reference_percent=_percent("savings_vs_reference_percent", choice.savings_vs_reference),
        savings_vs_continuous_percent=_percent("savings_vs_continuous_percent", choice.savings_vs_continuous))
    # A Response is passed through as is; response_model above still documents the schema.
    return Response(content=GridResponse.__pydantic_serializer__.to_json(response), media_type="application/json")

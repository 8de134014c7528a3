"""The dimensioning computation as pure functions (no database, no HTTP): what a Dask task runs.

- :func:`analyse` — mesh (npz bytes) → part geometry (docs/model.md §6.1–6.5), once per job;
- :func:`place_configuration` — one (n, gripper): placement by the GA over the segmentation
  variants (§6.7–6.8), dead volume (§2), system leak rate (§3), robustness samples (§6.9);
- :func:`assemble` — all configurations × ejectors × (Δp, Δp_min): the requirement (§1), the
  grid (§4–5), the choice and the savings.

Everything returned is JSON-able (floats finite or None), so it is stored as it is.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from gripdb import parameters as P
from gripdb.calculation import loads
from gripdb.calculation.model import (Configuration, Ejector, HoldingTask, Requirement, axis_edge_warnings, choose,
                                      cycle_at, ejector_from_values, evaluate, hose_point, operation_of, per_year,
                                      percent, reference_task, requirement, robust_requirement, robustness,
                                      savings_per_year_of, switching)
from gripdb.core import grip_forces, holding, pneumatics, volume
from gripdb.core.pneumatics import hoses as hose_model
from gripdb.core.geometry import pipeline
from gripdb.core.geometry.params import GeometryParams
from gripdb.core.placement import place_cups, placement_robustness
from gripdb.core.placement.raster import RasterLookup
from gripdb.core.types import SURFACE_CLASSES
from gripdb.errors import invalid


def _f(value) -> float | None:
    """A finite float or None (JSON has no NaN/Inf)."""
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def analyse(mesh_npz: bytes, geometry_params: dict[str, Any]):
    """(npz bytes of vertices/faces, GeometryParams as dict) → PartGeometry."""
    from gripdb.parts.service import mesh_from_npz

    vertices, faces = mesh_from_npz(mesh_npz)
    return pipeline.analyse_part(vertices, faces, GeometryParams.from_dict(geometry_params))


def place_configuration(geometry, spec: dict[str, Any]) -> dict[str, Any]:
    """Place ``spec["cup_count"]`` cups of ``spec["gripper"]`` on the part and derive V and L_sys.

    spec keys: cup_count, gripper {id, diameter_mm, area_mm2, internal_volume_cm3, ngoi_by_class,
    leak_rate_mbar_s, leak_reference_volume_cm3}, ga {population, generations, stall_generations,
    weights, clearance_mm, r_max_mm}, hose {...}, seed, variants, leak_scaling, robustness_samples,
    placement_tolerance_mm.
    """
    gripper = spec["gripper"]
    n = int(spec["cup_count"])
    d = float(gripper["diameter_mm"])
    ga = spec["ga"]
    samples = int(spec.get("robustness_samples", 0))
    # a perturbed cup is judged on the graspable area eroded by d/2 only (§6.9); its classes are
    # a superset of the GA's, so one classification serves both grids
    footprint = pipeline.footprint_grid(geometry, d, gripper["ngoi_by_class"]) if samples else None
    grid = pipeline.placement_grid(geometry, d, gripper["ngoi_by_class"],
                                   class_map=None if footprint is None else footprint.surface_class)
    variants = pipeline.segment_part(geometry, grid, n, int(spec["variants"]))
    initial = np.stack([v.grasp_points_mm for v in variants])              # (V, N, 2)
    r_max = ga.get("r_max_mm") or np.stack([v.r_max_mm for v in variants])  # (V, N)
    placement = place_cups(grid, initial, r_max, clearance_mm=ga["clearance_mm"],
                           weights=tuple(ga["weights"]), population=ga["population"],
                           generations=ga["generations"], stall_generations=ga["stall_generations"],
                           seed=int(spec["seed"]))
    cups_xy = np.asarray(placement.cups_xy_mm, dtype=float)
    area = float(gripper["area_mm2"])
    result: dict[str, Any] = {
        "cup_count": n, "gripper_id": gripper["id"], "diameter_mm": d,
        "feasible": bool(placement.feasible), "reason": placement.reason,
        "placement": placement_summary(geometry, placement),
        # what an unplaceable reference design still holds (nominal_reference): A0 and its nGOI on a plane
        "area_mm2": area, "plane_ngoi": gripper["ngoi_by_class"].get("plane"),
    }
    if not placement.feasible:
        return result
    hose = spec["hose"]
    dead_volume, leak = laid_volume_and_leak(
        cups_xy, hose, float(hose["inner_diameter_mm"]), cup_internal_volume_cm3=gripper["internal_volume_cm3"],
        leak_rate_mbar_s=float(gripper["leak_rate_mbar_s"]),
        leak_reference_volume_cm3=gripper["leak_reference_volume_cm3"], leak_scaling=spec["leak_scaling"])
    ngoi = np.asarray(placement.ngoi, dtype=float)
    robustness = None
    if footprint is not None:
        captured: dict[str, np.ndarray] = {}

        def capture(positions, ngoi_samples):
            # keep the perturbed layouts: holding is judged later, once Δp_min is chosen
            captured["positions"], captured["ngoi"] = positions, ngoi_samples
            return np.ones(positions.shape[0], dtype=bool)

        lookup = RasterLookup.from_grid(footprint)
        robust = placement_robustness(lookup, cups_xy, tolerance_mm=float(spec["placement_tolerance_mm"]),
                                      samples=samples, holds=capture, seed=int(spec["seed"]))
        # Δp_req of each perturbed layout per newton of F_req under the rigid distribution (it is
        # linear in F_req, which is known only when the answer is assembled); None where it tilts.
        rigid_per_n = holding.rigid_required_vacuum_mbar(1.0, area, captured["ngoi"], captured["positions"])
        robustness = {"samples": samples, "tolerance_mm": float(spec["placement_tolerance_mm"]),
                      "feasible_share": robust.feasible_share,
                      "sample_feasible": lookup.is_feasible(captured["positions"]).all(axis=1).tolist(),
                      "sample_capacity_mm2": (captured["ngoi"] * area).sum(axis=-1).tolist(),
                      "sample_rigid_mbar_per_n": [_f(v) for v in rigid_per_n],
                      # the layouts themselves, for a load in the grip plane (§11: an LP per layout, once
                      # the load is known); 0.1 µm is far below the placement tolerance
                      "sample_positions_mm": np.round(captured["positions"], 4).tolist(),
                      "sample_ngoi": np.asarray(captured["ngoi"], dtype=float).tolist()}
    result.update({
        "center_of_mass_depth_mm": center_of_mass_depth_mm(geometry, cups_xy),
        "dead_volume_cm3": dead_volume,
        "system_leak_rate_mbar_s": leak,
        # what the dead volume and leak rate of another hose size are computed from (§2, §3, §9.3)
        "cup_internal_volume_cm3": float(gripper["internal_volume_cm3"]),
        "leak_rate_mbar_s": float(gripper["leak_rate_mbar_s"]),
        "leak_reference_volume_cm3": float(gripper["leak_reference_volume_cm3"]),
        "capacity_mm2": float(np.sum(ngoi * area)),
        "area_mm2": area,
        "robustness_samples": robustness,
    })
    if spec.get("section_11") and robustness:
        # the job's load is known: the perturbed layouts' §11 LPs here, on this worker
        result["robustness_samples"] = section_11_samples_of(result, spec["section_11"])
    return result


def section_11_samples_of(config: dict[str, Any], key: dict[str, Any]) -> dict[str, Any] | None:
    """A placed configuration's robustness samples with their §11 Δp_req for the load of ``key``
    (:func:`section_11_key`), as :func:`assemble` would compute them (:func:`with_section_11_samples`)."""
    own_task = configuration_task(load_task(key["load"], key["mass_kg"]), config)
    need = requirement(placed_configuration(config), own_task)
    return with_section_11_samples(config.get("robustness_samples"), config, own_task, need, key=key)


def center_of_mass_depth_mm(geometry: pipeline.PartGeometry, cups_xy_mm: np.ndarray) -> float:
    """h of docs/model.md §11: how far the part's centre of mass (the grip frame's origin) lies below
    the grip plane, mm — the mean height of the surface under the cups in the grip frame (z towards
    the gripper), so a lateral load peels by h·F_xy. The caller's centre of mass, when the part has
    one, is the frame's origin and so counts here."""
    points, _ = pipeline.to_original(geometry, cups_xy_mm)
    return float(np.mean(geometry.frame.to_frame(points)[:, 2]))


def placement_summary(geometry: pipeline.PartGeometry, placement: Any) -> dict[str, Any]:
    """The placement as returned by the API (docs/model.md §6.10)."""
    cups_xy = np.asarray(placement.cups_xy_mm, dtype=float)
    cups = []
    if len(cups_xy):
        points, normals = pipeline.to_original(geometry, cups_xy)
        for i in range(len(cups_xy)):
            code = int(placement.surface_class[i])
            cups.append({
                "frame_xy_mm": [float(cups_xy[i, 0]), float(cups_xy[i, 1])],
                "position_mm": [float(v) for v in points[i]],
                "normal": [float(v) for v in normals[i]],
                "surface_class": SURFACE_CLASSES[code] if code >= 0 else None,
                "ngoi": float(placement.ngoi[i]),
            })
    return {"cups": cups, "f1": _f(placement.f1), "f2": _f(placement.f2), "f3": _f(placement.f3),
            "fitness": _f(placement.fitness), "feasible": bool(placement.feasible), "reason": placement.reason,
            "variant": int(placement.variant), "evaluations": int(placement.evaluations),
            "generations": int(placement.generations), "diameter_mm": float(placement.diameter_mm),
            "clearance_mm": float(placement.clearance_mm)}


# ---------------------------------------------------------------------------------------------
# assembling the answer
# ---------------------------------------------------------------------------------------------

def required_force_n(load: dict[str, Any], mass_kg: float) -> float:
    """F_req of the job's ``load`` (docs/model.md §1), as the calculators compute it."""
    return read_load(load, mass_kg).required_force_n


def read_load(load: dict[str, Any], mass_kg: float) -> loads.LoadReading:
    """The job's ``load`` read for docs/model.md §11, as the calculators read theirs."""
    from gripdb.jobs.schemas import LoadSpec

    return loads.read_load(LoadSpec.model_validate(load), mass_kg)


def load_task(load: dict[str, Any], mass_kg: float, *, reference: Configuration | None = None) -> HoldingTask:
    """The job's task in load mode: its ``load`` read with ``mass_kg`` (docs/model.md §1, §11)."""
    reading = read_load(load, mass_kg)
    return HoldingTask(mode="load", required_force_n=reading.required_force_n, reference=reference,
                       distribution=load.get("distribution"), load=reading)


def configuration_task(task: HoldingTask, config: dict[str, Any]) -> HoldingTask:
    """The job's task for one placed configuration: the load at the part's centre of mass, the
    grip frame's origin, h below the configuration's grip plane (docs/model.md §11; h = 0 for a
    placement stored before h was)."""
    depth = float(config.get("center_of_mass_depth_mm") or 0.0)
    return dataclasses.replace(task, center_of_mass_mm=(0.0, 0.0, -depth))


def section_11_key(load: dict[str, Any] | None, mass_kg: float | None) -> dict[str, Any] | None:
    """What a perturbed layout's §11 Δp_req depends on besides the placement: the job's ``load``
    as requested and the mass it is read with (None without a load)."""
    return None if not load else {"load": load, "mass_kg": mass_kg}


def with_section_11_samples(samples: dict[str, Any] | None, config: dict[str, Any], task: HoldingTask,
                            need: Requirement, *, key: dict[str, Any] | None = None) -> dict[str, Any] | None:
    """The placement's robustness samples with each perturbed layout's own §11 Δp_req
    (``sample_section_11_mbar``), where the load lies in the grip plane so that §1's rigid rule
    per newton no longer gives it (docs/model.md §6.9, §11). Unchanged otherwise, or when the
    samples carry no layouts (stored before §11), or when the placement task computed them already
    for the same :func:`section_11_key` ``key`` (``sample_section_11_key``)."""
    load = task.load
    if (not samples or load is None or need.holding is None or not load.in_plane
            or "sample_positions_mm" not in samples):
        return samples
    if key is not None and "sample_section_11_mbar" in samples and samples.get("sample_section_11_key") == key:
        return samples
    # a layout with a cup off its feasible centres holds nowhere anyway (§6.9): nGOI 0 skips its LP
    feasible = np.asarray(samples["sample_feasible"], dtype=bool)[:, None]
    required = grip_forces.layouts_required_vacuum_mbar(
        np.asarray(samples["sample_positions_mm"], dtype=float), float(config["area_mm2"]),
        np.where(feasible, np.asarray(samples["sample_ngoi"], dtype=float), 0.0), load.wrenches(task.center_of_mass_mm),
        safety_falling_off=load.safety_falling_off, safety_sliding=load.safety_sliding,
        friction_coefficient=load.friction_coefficient)
    return samples | {"sample_section_11_mbar": [_f(v) for v in required],
                      **({} if key is None else {"sample_section_11_key": key})}


#: nGOI of a reference cup whose surface is unknown (its design could not be placed) when its
#: gripper has no ``plane`` row: nGOI is the force on a geometry over the rated force, which vendors
#: measure on a plane
NOMINAL_NGOI = 1.0


def nominal_reference(reference: dict[str, Any]) -> Configuration | None:
    """The reference design that could not be placed on the part, as what it holds nominally: its
    n0 cups of area A0 on a plane surface (the gripper's ``plane`` nGOI, else :data:`NOMINAL_NGOI`),
    positions unknown (docs/model.md §1, reference mode). None for a task result stored before
    the area was kept with an unplaceable placement."""
    if reference.get("area_mm2") is None:
        return None
    n = int(reference["cup_count"])
    ngoi = reference.get("plane_ngoi")
    return Configuration(areas_mm2=np.full(n, float(reference["area_mm2"])),
                         ngoi=np.full(n, NOMINAL_NGOI if ngoi is None else float(ngoi)), positions_mm=None,
                         dead_volume_cm3=math.nan, system_leak_rate_mbar_s=math.nan)


def placed_configuration(config: dict[str, Any]) -> Configuration:
    """A placed configuration (:func:`place_configuration`'s result) as the calculation's numbers."""
    cups = config["placement"]["cups"]
    return Configuration(areas_mm2=np.full(len(cups), float(config["area_mm2"])),
                         ngoi=np.array([c["ngoi"] for c in cups], dtype=float),
                         positions_mm=np.array([c["frame_xy_mm"] for c in cups], dtype=float).reshape(-1, 2),
                         dead_volume_cm3=float(config["dead_volume_cm3"]),
                         system_leak_rate_mbar_s=float(config["system_leak_rate_mbar_s"]))


#: Where a job's hoses meet, in the grip frame (mm): its origin, for the dead volume (§2) and the
#: hoses' resistance (§9) alike.
DISTRIBUTOR_XY_MM = (0.0, 0.0)


def laid_volume_and_leak(cups_xy_mm: np.ndarray, hose: dict[str, Any], inner_diameter_mm: float, *,
                         cup_internal_volume_cm3: float, leak_rate_mbar_s: float, leak_reference_volume_cm3: float,
                         leak_scaling: str) -> tuple[float, float]:
    """(V, L_sys) of placed cups (n, 2) mm whose hoses of ``inner_diameter_mm`` run to
    :data:`DISTRIBUTOR_XY_MM` (docs/model.md §2, §3): the dead volume in cm³ and the system leak
    rate in mbar/s of n cups of ``leak_rate_mbar_s`` each, measured at ``leak_reference_volume_cm3``.
    ``hose``: the request's hose spec (extra length, distributor and fitting volumes)."""
    dead_volume = float(volume.dead_volume_cm3(
        cups_xy_mm, cup_internal_volume_cm3, distributor_position_mm=DISTRIBUTOR_XY_MM,
        hose_inner_diameter_mm=inner_diameter_mm, extra_hose_length_mm=hose["extra_length_mm"],
        distributor_volume_cm3=hose["distributor_volume_cm3"], fitting_volume_cm3=hose["fitting_volume_cm3"]))
    leak = float(pneumatics.system_leak_rate_mbar_s(
        float(leak_rate_mbar_s), dead_volume, cup_count=len(cups_xy_mm),
        reference_volume_cm3=leak_reference_volume_cm3, scaling=leak_scaling))
    return dead_volume, leak


def hose_sizes(request: dict[str, Any], role: str) -> list[float]:
    """The hose inner diameters (mm) a configuration is evaluated with (docs/model.md §9.3): the
    request's ``hose_inner_diameters_mm`` for candidates, else (and always for the reference design,
    which has its hose) ``hose.inner_diameter_mm``."""
    sizes = request.get("hose_inner_diameters_mm")
    if sizes and role == "candidate":
        return [float(d) for d in sizes]
    return [float(request["hose"]["inner_diameter_mm"])] if "hose" in request else [math.nan]


def hosed_configuration(config: dict[str, Any], request: dict[str, Any], inner_diameter_mm: float) -> Configuration:
    """A placed configuration with its hoses of one size (docs/model.md §2, §9): each cup's hose from
    its placed position to the distributor (at the grip frame's origin, as the dead volume lays it),
    the dead volume and the system leak rate for that size, and the hoses' resistance. A request
    without ``hose`` (every stored job request has one) leaves the placed configuration as it is."""
    placed = placed_configuration(config)
    if "hose" not in request:       # a request that lays no hoses (hand-made ones): none, no resistance
        return placed
    hose = request["hose"]
    assert placed.positions_mm is not None
    if inner_diameter_mm == float(hose["inner_diameter_mm"]):     # the size the placement task laid
        dead_volume, leak = placed.dead_volume_cm3, placed.system_leak_rate_mbar_s
    else:
        dead_volume, leak = laid_volume_and_leak(
            placed.positions_mm, hose, inner_diameter_mm, cup_internal_volume_cm3=config["cup_internal_volume_cm3"],
            leak_rate_mbar_s=config["leak_rate_mbar_s"], leak_reference_volume_cm3=config["leak_reference_volume_cm3"],
            leak_scaling=request.get("leak_scaling", "inverse"))
    hoses = None
    if hose.get("resistance", True):        # off: the volume only, the paper's model
        hoses = hose_model.hoses_from_layout(placed.positions_mm, inner_diameter_mm,
                                             distributor_position_mm=DISTRIBUTOR_XY_MM,
                                             extra_hose_length_mm=hose["extra_length_mm"])
    return dataclasses.replace(placed, dead_volume_cm3=dead_volume, system_leak_rate_mbar_s=leak, hoses=hoses,
                               hose_inner_diameter_mm=inner_diameter_mm)


def holding_outcome(need: Requirement, config: dict[str, Any]) -> dict[str, Any]:
    """What binds for one configuration in load mode (docs/model.md §11), as the result shows it."""
    return need.describe_holding() | {"center_of_mass_depth_mm": _f(config.get("center_of_mass_depth_mm"))}


def _no_answer(mode: str, configurations: list[dict[str, Any]], warnings: list[str],
               force: float | None) -> dict[str, Any]:
    return {"mode": mode, "best": None, "configurations": configurations, "reference": None,
            "savings": {"vs_reference_percent": None, "vs_continuous_percent": None},
            "warnings": warnings, "required_force_n": _f(force)}


def _robustness_warnings(rows: list[tuple[str, dict[str, Any], dict[str, Any], Requirement]],
                         entries: list[dict[str, Any]], min_robustness: float) -> list[str]:
    """What the robust requirement (docs/model.md §6.9) could not do, once per configuration: no
    samples to judge by, or too few perturbed layouts holding at any vacuum."""
    if min_robustness <= 0:
        return []
    unsampled, unreachable = [], []
    for (role, config, _, need), entry in zip(rows, entries):
        name = f"{role} {config['cup_count']} × {config['diameter_mm']:g} mm"
        block = entry["robustness"]
        if block is None:
            unsampled.append(name)
        elif need.robust_minimum_mbar is not None and not math.isfinite(need.robust_minimum_mbar):
            unreachable.append(f"{name} ({100 * block['share_at_any_vacuum']:.1f} %)")
    out = []
    if unsampled:
        out.append(f"{', '.join(dict.fromkeys(unsampled))}: not sampled (robustness_samples = 0), so judged by "
                   f"the nominal layout alone; min_robustness = {min_robustness:g} is not applied")
    if unreachable:
        out.append(f"{', '.join(dict.fromkeys(unreachable))}: fewer than the {100 * min_robustness:g} % of the "
                   "perturbed layouts asked (min_robustness) hold at any vacuum (the share that does in brackets), so "
                   "no cell of it is feasible")
    return out


def assemble(request: dict[str, Any], ejectors: list[dict[str, Any]], configs: list[dict[str, Any]],
             reference: dict[str, Any] | None, *, mass_kg: float | None) -> dict[str, Any]:
    """The job's answer from the placed configurations (docs/model.md §5), through
    :mod:`gripdb.calculation.model` as the calculators compute theirs.

    configs : results of :func:`place_configuration` for every (n, gripper) candidate
    reference : the same for the reference configuration, or None (load mode without reference)
    ejectors : the snapshot's [{id, name, suction_flow_l_min, air_consumption_l_min, max_vacuum_mbar, curve,
    switching_time_s, min_hysteresis_mbar, max_switching_hz}] (:func:`ejector_from_values`; a snapshot
    from before the curves has no curve and no valve rules: the constant model of §4)
    """
    load = request.get("load")
    ref_spec = request.get("reference")
    mode = "load" if load else "reference"
    placed_reference = placed_configuration(reference) if reference and reference.get("feasible") else None
    warnings = []
    unplaced_reference = []      # the reference design as an entry that could not be placed
    if reference is not None and not reference.get("feasible"):
        unplaced_reference = [{"role": "reference", "cup_count": reference["cup_count"],
                               "gripper_id": reference["gripper_id"], "diameter_mm": reference["diameter_mm"],
                               "ejector_id": None, "feasible": False, "reason": reference.get("reason"),
                               "placement": reference["placement"]}]
        name = f"the reference design {reference['cup_count']} × {reference['diameter_mm']:g} mm"
        reason = reference.get("reason") or "not placeable"
        if mode == "reference":
            # it still says what must be held: its cups' nominal force (docs/model.md §1); the
            # candidates are ranked by air, and saved against continuous suction only
            placed_reference = nominal_reference(reference)
            if placed_reference is None:
                return _no_answer(mode, [], [f"{name} could not be placed: {reason}"], None)
            force = holding.reference_required_force_n(ref_spec["target_mbar"], placed_reference.ngoi,
                                                       placed_reference.areas_mm2)
            warnings.append(f"{name} could not be placed on this part ({reason}): F_req = {force:.4g} N is what its "
                            f"{reference['cup_count']} cups hold on a plane surface (nGOI "
                            f"{float(placed_reference.ngoi[0]):g}) at Δp_ref = {ref_spec['target_mbar']:g} mbar; "
                            "savings are against continuous suction only")
        else:
            warnings.append(f"{name} could not be placed on this part ({reason}): no savings against it")
    if load:
        if mass_kg is None:
            raise invalid("load.mass_kg", "load mode needs load.mass_kg or the part's mass_kg", problem="missing")
        task = load_task(load, mass_kg, reference=placed_reference)
    else:
        task = reference_task(placed_reference, ref_spec["target_mbar"])

    grid_spec = request["pressure_grid"]
    targets = pneumatics.pressure_axis_mbar(**grid_spec["target_mbar"])
    minima = pneumatics.pressure_axis_mbar(**grid_spec["minimum_mbar"])
    all_configs = [("candidate", c) for c in configs] + ([("reference", reference)] if reference else [])
    # a stored request from before min_robustness existed is judged by today's default
    min_robustness = float(request.get("min_robustness", P.MIN_ROBUSTNESS_DEFAULT))
    rigid_force = task.required_force_n if task.mode == "load" else None
    rows: list[tuple[str, dict[str, Any], dict[str, Any], Requirement]] = []
    numbers: list[tuple[Configuration, Ejector, Requirement]] = []
    row_samples: list[dict[str, Any] | None] = []
    out_configs = []
    for role, config in all_configs:
        if not config.get("feasible"):
            if role == "candidate":
                out_configs.append({"cup_count": config["cup_count"], "gripper_id": config["gripper_id"],
                                    "diameter_mm": config["diameter_mm"], "ejector_id": None, "feasible": False,
                                    "reason": config.get("reason"), "placement": config["placement"]})
            continue
        placed = placed_configuration(config)
        own_task = configuration_task(task, config)
        need = requirement(placed, own_task)
        samples = with_section_11_samples(config.get("robustness_samples"), config, own_task, need,
                                          key=section_11_key(load, mass_kg))
        # the grid's Δp_req: the perturbed layouts' at the min_robustness quantile (§6.9)
        need = robust_requirement(need, samples, float(config["capacity_mm2"]),
                                  min_robustness, rigid_force_n=rigid_force if need.distribution == "rigid" else None)
        if need.tilts:
            infeasible = None if need.holding is None else need.holding.infeasible
            warnings.append(f"{role} {config['cup_count']} × gripper {config['gripper_id']}: " + (
                f"the cups cannot carry {need.share.unbalanced_moment_nmm:.4g} N·mm of the load's moment about the "
                "centre of mass (cups on a line, or one cup, beside it): the part tilts" if infeasible is None
                else infeasible) + "; no cell is feasible")
        for inner_diameter_mm in hose_sizes(request, role):          # §9.3: the hose a dimension too
            hosed = hosed_configuration(config, request, inner_diameter_mm)
            for ej in ejectors:
                rows.append((role, config, ej, need))
                numbers.append((hosed, ejector_from_values(ej), need))
                row_samples.append(samples)
    if not rows:
        answer = _no_answer(mode, out_configs, warnings + ["no configuration could be placed"], task.required_force_n)
        return answer | {"reference_configurations": unplaced_reference}
    grid = evaluate(numbers, target_mbar=targets, minimum_mbar=minima, process_time_s=request["process_time_s"],
                    ambient_mbar=request["ambient_mbar"], evacuation_factor=request["evacuation_factor"])
    choice = choose(grid, candidates=[i for i, r in enumerate(rows) if r[0] == "candidate"],
                    references=[i for i, r in enumerate(rows) if r[0] == "reference"])
    reasons = pneumatics.REASONS
    operation = operation_of(request.get("operation"))
    reference_air = None if choice.reference_best is None else choice.reference_best.air_consumption_l
    entries = []
    for i, (role, config, ej, need) in enumerate(rows):
        air = grid.air_consumption_l[i]
        feasible = grid.feasible[i]
        entry = {
            "role": role, "cup_count": config["cup_count"], "gripper_id": config["gripper_id"],
            "diameter_mm": config["diameter_mm"], "ejector_id": ej["id"], "feasible": True,
            "oversizing_factor": _f(need.oversizing_factor), "required_minimum_mbar": _f(need.required_minimum_mbar),
            "unbalanced_moment_nmm": float(need.share.unbalanced_moment_nmm),
            "hose_inner_diameter_mm": numbers[i][0].hose_inner_diameter_mm,
            "dead_volume_cm3": numbers[i][0].dead_volume_cm3,
            "system_leak_rate_mbar_s": numbers[i][0].system_leak_rate_mbar_s,
            "placement": config["placement"],
            "ejector_model": numbers[i][1].model,
            "reachable_vacuum_mbar": _f(grid.reachable_vacuum_mbar[i]),
            "continuous_air_consumption_l": _f(grid.continuous_air_consumption_l[i]),
            "grid": {
                "target_mbar": [float(t) for t in targets], "minimum_mbar": [float(m) for m in minima],
                "air_consumption_l": [[_f(v) if f else None for v, f in zip(ra, rf)] for ra, rf in zip(air, feasible)],
                "ejector_on_time_s": [[_f(v) if f else None for v, f in zip(ra, rf)]
                                      for ra, rf in zip(grid.ejector_on_time_s[i], feasible)],
                "feasible": feasible.tolist(),
                "reason": [[reasons[int(c)] for c in row] for row in grid.reason[i]],
            },
        }
        cell = pneumatics.best_cell(grid, [i])
        entry["best_cell"] = None if cell is None else {"target_mbar": cell.target_mbar, "minimum_mbar": cell.minimum_mbar,
                                                        "air_consumption_l": cell.air_consumption_l,
                                                        "ejector_on_time_s": cell.ejector_on_time_s}
        entry["holding"] = holding_outcome(need, config) if mode == "load" else None
        entry["robustness"] = robustness(
            row_samples[i], float(config["capacity_mm2"]), need,
            None if cell is None else cell.minimum_mbar,
            rigid_force_n=rigid_force if need.distribution == "rigid" else None, min_robustness=min_robustness)
        if operation is not None:       # §10 at the configuration's own best cell
            best_air = None if cell is None else cell.air_consumption_l
            entry["per_year"] = per_year(best_air, operation)
            entry["savings_per_year"] = savings_per_year_of(
                best_air, operation, reference_air_per_cycle_l=reference_air,
                continuous_air_per_cycle_l=_f(grid.continuous_air_consumption_l[i]))
        entries.append(entry)

    def describe(cell: pneumatics.BestCell | None) -> dict[str, Any] | None:
        if cell is None:
            return None
        _, config, ej, need = rows[cell.configuration]
        placed, ejector, _ = numbers[cell.configuration]
        valves = switching(cycle_at(placed, ejector, target_mbar=cell.target_mbar, minimum_mbar=cell.minimum_mbar,
                                    process_time_s=request["process_time_s"], ambient_mbar=request["ambient_mbar"],
                                    evacuation_factor=request["evacuation_factor"]))
        return {"cup_count": config["cup_count"], "gripper_id": config["gripper_id"],
                "diameter_mm": config["diameter_mm"], "ejector_id": ej["id"], "ejector_name": ej["name"],
                "ejector_model": ejector.model,
                "target_mbar": cell.target_mbar, "minimum_mbar": cell.minimum_mbar,
                "hysteresis_mbar": cell.target_mbar - cell.minimum_mbar,
                "pulses": valves["pulses"], "switching_frequency_hz": valves["switching_frequency_hz"],
                "reevacuation_time_s": valves["reevacuation_time_s"],
                "evacuation_time_s": valves["evacuation_time_s"],
                "reachable_vacuum_mbar": valves["reachable_vacuum_mbar"],
                "air_consumption_l": cell.air_consumption_l, "ejector_on_time_s": cell.ejector_on_time_s,
                "continuous_air_consumption_l": cell.continuous_air_consumption_l,
                "required_minimum_mbar": _f(need.required_minimum_mbar), "oversizing_factor": _f(need.oversizing_factor),
                "hose_inner_diameter_mm": placed.hose_inner_diameter_mm,
                **hose_point(placed, ejector, target_mbar=cell.target_mbar, ambient_mbar=request["ambient_mbar"],
                             evacuation_factor=request["evacuation_factor"]),
                "per_year": per_year(cell.air_consumption_l, operation),
                "savings_per_year": savings_per_year_of(
                    cell.air_consumption_l, operation, reference_air_per_cycle_l=reference_air,
                    continuous_air_per_cycle_l=cell.continuous_air_consumption_l),
                "robustness": entries[cell.configuration]["robustness"],
                "holding": entries[cell.configuration]["holding"]}

    warnings += _robustness_warnings(rows, entries, min_robustness)
    if choice.best is None:
        warnings.append("no feasible cell: no configuration holds the part within the pressure grid")
    else:
        _, _, ej, need = rows[choice.best.configuration]
        # the highest vacuum this ejector reaches on this configuration: its maximum, or lower, where
        # suction and leak balance (docs/model.md §8.3)
        warnings += axis_edge_warnings(choice.best, targets_mbar=targets, minima_mbar=minima,
                                       required_minimum_mbar=need.grid_minimum_mbar,
                                       max_vacuum_mbar=float(grid.reachable_vacuum_mbar[choice.best.configuration]),
                                       ambient_mbar=request["ambient_mbar"])
    return {
        "mode": mode, "required_force_n": _f(task.required_force_n),
        "best": describe(choice.best), "reference": describe(choice.reference_best),
        "configurations": [e for e in entries if e["role"] == "candidate"] + out_configs,
        "reference_configurations": [e for e in entries if e["role"] == "reference"] + unplaced_reference,
        "savings": {"vs_reference_percent": percent(choice.savings_vs_reference),
                    "vs_continuous_percent": percent(choice.savings_vs_continuous)},
        "warnings": warnings,
    }

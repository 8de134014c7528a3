"""Reference computations whose outputs are recorded per declared computation version.

``tests/test_computation_version.py`` recomputes them and compares with
``tests/data/computation_reference.json``: outputs that change while :data:`gripdb.provenance.
GEOMETRY_VERSION` / :data:`MODEL_VERSION` stay the same fail the test (a change of the numbers
that would not make stored results stale). After a deliberate change, bump the version in
gripdb/provenance.py and record the outputs anew::

    .venv/bin/python -m tests.computation_reference

These are change detectors, not correctness tests: correctness is tested against hand-derived
numbers elsewhere. The part is a plate with an off-centre hole, moved by an irrational-looking rigid
motion so that no vertex lies on a raster line (the outputs must not hinge on rounding ties).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from gripdb import provenance
from gripdb.calculation.model import Configuration, Ejector, HoldingTask, evaluate, requirement
from gripdb.core import pneumatics
from gripdb.core.geometry import pipeline
from gripdb.core.geometry.params import GeometryParams
from gripdb.jobs import compute

RECORD = Path(__file__).parent / "data" / "computation_reference.json"

GRIPPER = {"id": 1, "name": "ref 30", "diameter_mm": 30.0, "area_mm2": math.pi * 15.0 ** 2,
           "internal_volume_cm3": 2.5, "ngoi_by_class": {"plane": 0.9}, "leak_rate_mbar_s": 2.0,
           "leak_reference_volume_cm3": 85.0}
EJECTORS = [{"id": 1, "name": "small", "suction_flow_l_min": 30.0, "air_consumption_l_min": 60.0,
             "max_vacuum_mbar": 850.0},
            {"id": 2, "name": "large", "suction_flow_l_min": 90.0, "air_consumption_l_min": 150.0,
             "max_vacuum_mbar": 900.0}]


def _plate_mesh() -> tuple[np.ndarray, np.ndarray]:
    from tests.core.geometry.meshes import moved, plate_with_hole

    vertices, faces = plate_with_hole()
    return moved(vertices)[0], faces


def _spec(cup_count: int) -> dict[str, Any]:
    return {"cup_count": cup_count, "gripper": GRIPPER, "seed": 3, "variants": 2, "leak_scaling": "inverse",
            "ga": {"population": 16, "generations": 12, "stall_generations": 12, "weights": [1.0, 1.0, 1.0],
                   "clearance_mm": 5.0, "r_max_mm": None},
            "hose": {"inner_diameter_mm": 6.0, "extra_length_mm": 100.0, "distributor_volume_cm3": 40.0,
                     "fitting_volume_cm3": 0.0},
            "robustness_samples": 24, "placement_tolerance_mm": 2.0}


def geometry_outputs() -> dict[str, Any]:
    vertices, faces = _plate_mesh()
    geometry = pipeline.analyse_part(vertices, faces, GeometryParams(pitch_mm=4.0, mass_points=2000))
    grid = pipeline.placement_grid(geometry, GRIPPER["diameter_mm"], GRIPPER["ngoi_by_class"])
    summary = geometry.summary()
    return _plain({"frame_origin_mm": geometry.frame.origin_mm, "frame_axes": geometry.frame.axes,
                   "grip_side": geometry.grip_side, "surface_area_mm2": geometry.surface_area_mm2,
                   "center_of_mass_mm": geometry.center_of_mass_mm,
                   "projected_area_mm2": summary["projected_area_mm2"],
                   "graspable_area_mm2": summary["graspable_area_mm2"],
                   "surface_classes_mm2": pipeline.surface_class_areas(geometry, GRIPPER["diameter_mm"]),
                   "feasible_centres": int(np.count_nonzero(grid.feasible)),
                   "large_part": _large_part_outputs()})


def _large_part_outputs() -> dict[str, Any]:
    """A 6 m × 4.5 m plate at the default pitch: its raster would exceed the pipeline's pixel cap,
    so the pitch actually used (and what follows from it) records the cap."""
    from tests.meshes import plate

    mesh = plate(6000.0, 4500.0, 500.0)
    vertices, _, _ = _moved(np.asarray(mesh.vertices, dtype=float))
    geometry = pipeline.analyse_part(vertices, np.asarray(mesh.faces), GeometryParams(mass_points=2000))
    return {"pitch_mm": geometry.pitch_mm, "graspable_area_mm2": geometry.summary()["graspable_area_mm2"]}


def _moved(vertices: np.ndarray) -> tuple[np.ndarray, Any, Any]:
    from tests.core.geometry.meshes import moved

    return moved(vertices)


def model_outputs() -> dict[str, Any]:
    vertices, faces = _plate_mesh()
    geometry = pipeline.analyse_part(vertices, faces, GeometryParams(pitch_mm=4.0, mass_points=2000))
    placed = [compute.place_configuration(geometry, _spec(n)) for n in (3, 4)]
    request = {"pressure_grid": {"target_mbar": {"start": 400.0, "stop": 800.0, "step": 50.0},
                                 "minimum_mbar": {"start": 200.0, "stop": 750.0, "step": 50.0}},
               "process_time_s": 3.0, "ambient_mbar": 1013.25, "evacuation_factor": 1.3}
    by_reference = compute.assemble({**request, "reference": {"cup_count": 3, "target_mbar": 600.0}, "load": None},
                                    EJECTORS, placed[1:], placed[0], mass_kg=None)
    by_load = compute.assemble({**request, "reference": None,
                                "load": {"mass_kg": 4.0, "acceleration_m_s2": 10.0, "load_case": "I",
                                         "safety_factor": 2.0}},
                               EJECTORS, placed, None, mass_kg=4.0)
    # a load in the grip plane (docs/model.md §11): load case II peels and slips, perturbed layouts by their LP
    by_lateral_load = compute.assemble({**request, "reference": None,
                                        "load": {"mass_kg": 4.0, "acceleration_m_s2": 10.0, "load_case": "II",
                                                 "safety_factor": 2.0, "friction_coefficient": 0.6}},
                                       EJECTORS, placed, None, mass_kg=4.0)
    # the hoses' resistance and two hose sizes (docs/model.md §9), with the year of §10
    with_hoses = compute.assemble({**request, "reference": None, "hose": _spec(3)["hose"],
                                   "hose_inner_diameters_mm": [4.0, 8.0],
                                   "operation": {"cycles_per_hour": 100.0, "hours_per_year": 2000.0, "grippers": 1,
                                                 "air_specific_energy_kwh_per_m3": 0.11, "price_per_kwh": 0.3,
                                                 "currency": "EUR", "co2_kg_per_kwh": None},
                                   "load": {"mass_kg": 4.0, "acceleration_m_s2": 10.0, "load_case": "I",
                                            "safety_factor": 2.0}},
                                  EJECTORS, placed, None, mass_kg=4.0)
    # one explicit configuration through the calculation model, as the grid calculator computes it
    config = Configuration(areas_mm2=np.full(4, 706.858), ngoi=np.array([1.0, 0.9, 0.8, 1.0]),
                           positions_mm=np.array([[-60.0, -40.0], [55.0, -35.0], [50.0, 45.0], [-65.0, 30.0]]),
                           dead_volume_cm3=120.0, system_leak_rate_mbar_s=4.0)
    need = requirement(config, HoldingTask(mode="load", required_force_n=150.0, load_point_mm=(3.0, -2.0)))
    grid = evaluate([(config, Ejector(40.0, 80.0, 880.0), need)], target_mbar=np.arange(300.0, 851.0, 25.0),
                    minimum_mbar=np.arange(100.0, 826.0, 25.0), process_time_s=4.0, ambient_mbar=1013.25,
                    evacuation_factor=1.3)
    cycle = pneumatics.evaluate_cycle(dead_volume_cm3=120.0, system_leak_rate_mbar_s=4.0, suction_flow_l_min=40.0,
                                      air_consumption_l_min=80.0, target_mbar=700.0, minimum_mbar=450.0,
                                      process_time_s=4.0)
    # the same configuration with an ejector curve and the valve rules (docs/model.md §8)
    curved = Ejector(None, 80.0, None, curve=pneumatics.EjectorCurve(np.array([0.0, 200.0, 500.0, 820.0]),
                                                                     np.array([40.0, 26.0, 11.0, 0.0])),
                     switching_time_s=0.01, min_hysteresis_mbar=30.0, max_switching_hz=2.0)
    curve_grid = evaluate([(config, curved, need)], target_mbar=np.arange(300.0, 851.0, 25.0),
                          minimum_mbar=np.arange(100.0, 826.0, 25.0), process_time_s=4.0, ambient_mbar=1013.25,
                          evacuation_factor=1.3)
    return _plain({"reference_mode": _answer(by_reference), "load_mode": _answer(by_load),
                   "lateral_load_mode": _answer(by_lateral_load),
                   "with_hoses": _answer(with_hoses) | {"per_year": with_hoses["best"]["per_year"]},
                   "explicit": {"required_minimum_mbar": need.required_minimum_mbar,
                                "air_consumption_l": grid.air_consumption_l, "reason": grid.reason},
                   "explicit_curve": {"air_consumption_l": curve_grid.air_consumption_l, "reason": curve_grid.reason,
                                      "reachable_vacuum_mbar": curve_grid.reachable_vacuum_mbar},
                   "cycle": cycle.__dict__})


def _answer(result: dict[str, Any]) -> dict[str, Any]:
    """A job answer without what is bulky and derived (the per-cell grids are summarised)."""
    configurations = []
    for entry in result["configurations"] + result.get("reference_configurations", []):
        grid = entry.get("grid") or {}
        configurations.append({key: entry.get(key) for key in (
            "cup_count", "ejector_id", "feasible", "oversizing_factor", "required_minimum_mbar", "dead_volume_cm3",
            "system_leak_rate_mbar_s", "best_cell", "robustness", "holding")} | {
            "cups": [c["frame_xy_mm"] for c in entry["placement"]["cups"]],
            "air_consumption_l": grid.get("air_consumption_l"), "reason": grid.get("reason")})
    return {"best": result["best"], "reference": result["reference"], "savings": result["savings"],
            "required_force_n": result["required_force_n"], "configurations": configurations}


def _plain(value: Any) -> Any:
    """JSON-able: arrays to lists, NaN to None."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, (np.floating, float)):
        return None if math.isnan(value) else float(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def outputs() -> dict[str, Any]:
    return {"geometry_version": provenance.GEOMETRY_VERSION, "model_version": provenance.MODEL_VERSION,
            "geometry": geometry_outputs(), "model": model_outputs()}


if __name__ == "__main__":
    RECORD.parent.mkdir(parents=True, exist_ok=True)
    RECORD.write_text(json.dumps(outputs(), indent=1, sort_keys=True) + "\n")
    print(f"recorded {RECORD}")

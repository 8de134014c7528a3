"""Holding under a general load (issue 15, docs/model.md §11): what the LP costs, same run.

    python -m bench.bench_holding [--rounds 2] [--repeat 30] [--json]

1. **Calculator per layout**: :func:`gripdb.core.grip_forces.cup_holding_worst` (what
   ``POST /v1/calculations/holding-force`` runs with every cup's position) on a ring of n cups
   (4, 8, 12, 24, 100) with the centre of mass 50 mm deep and off-centre, for one in-plane load
   (load case II) and for a lateral acceleration searched over the 16 directions; median of
   ``--repeat`` calls. Goal: ≤ 5 ms for 12 cups and 16 directions.
2. **A job in load mode against the same job today**: the README's example job on the example
   door (n ∈ {3, 4, 5}, d ∈ {30, 40, 50} mm, 8 segmentation variants, 200 robustness samples, 4
   ejectors, 51 × 70 cells), in process: the placements (the GA, the same seed for both) and the
   assembly of the answer by §11 against the assembly by today's rule (§1's rigid distribution of
   F_req: ``HoldingTask.load`` left out, perturbed layouts by the rigid rule per newton). Loads:
   case I (vertical: no LP), case II (in-plane along x: one LP per layout and perturbed layout) and
   a lateral 10 m/s² (the 16 directions). In load mode each placement task also computes its
   perturbed layouts' §11 Δp_req on its worker (``compute.section_11_samples_of``, what
   ``service.task_spec``'s ``section_11`` asks), timed per task here, and the assembly takes them.
   Reported serial (placements one after another) and as a 2-worker job would see it (placements
   with their LPs on two workers, longest first; the assembly on the coordinator).
   Goal: ≤ 1.2× today's job.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import statistics
import time

import numpy as np

from bench.bench_grid import machine
from gripdb.core import grip_forces
from gripdb.core.geometry import pipeline
from gripdb.core.geometry.example_part import build_car_door
from gripdb.core.geometry.params import GeometryParams
from gripdb.jobs import compute

G0 = 9.81


def ring(n: int, radius_mm: float = 150.0) -> np.ndarray:
    angle = 2 * np.pi * np.arange(n) / n
    return np.column_stack([radius_mm * np.cos(angle), 0.6 * radius_mm * np.sin(angle)])


def time_calculator(repeat: int) -> list[dict]:
    rows = []
    com = [12.0, -7.0, -50.0]
    for n in (4, 8, 12, 24, 100):
        xy = ring(n, 40.0 * n if n > 24 else 150.0)
        area = np.full(n, math.pi * 40.0 ** 2 / 4)
        for label, wrenches in (
                ("one in-plane load (case II)", [grip_forces.load_wrench(8.0, [5.0, 0, 0], [0, 0, -G0], com)]),
                ("lateral, 16 directions", grip_forces.lateral_wrenches(8.0, [0, 0, 0], [0, 0, -G0], com, 10.0))):
            def call():
                return grip_forces.cup_holding_worst(xy, area, 1.0, wrenches, safety_falling_off=1.5,
                                                     safety_sliding=2.0, friction_coefficient=0.5)
            call()
            times = []
            for _ in range(repeat):
                t0 = time.perf_counter()
                call()
                times.append(time.perf_counter() - t0)
            rows.append({"cups": n, "load": label, "median_ms": 1e3 * statistics.median(times),
                         "min_ms": 1e3 * min(times), "binding": call()[1].binding})
    return rows


GRIPPERS = {d: {"id": i, "name": f"d{d}", "diameter_mm": float(d), "area_mm2": math.pi * d * d / 4,
                "internal_volume_cm3": 0.05 * d, "leak_rate_mbar_s": 2.0, "leak_reference_volume_cm3": 85.0,
                "ngoi_by_class": {"plane": 1.0, "gable": 0.6, "convex_dome": 0.9, "concave_dome": 0.85,
                                  "convex_arc": 0.9, "concave_arc": 0.85}}
            for i, d in enumerate((30, 40, 50), start=1)}
EJECTORS = [{"id": i, "name": f"e{i}", "suction_flow_l_min": s, "air_consumption_l_min": c, "max_vacuum_mbar": 850.0}
            for i, (s, c) in enumerate(((20.0, 45.0), (40.0, 80.0), (60.0, 120.0), (90.0, 160.0)), start=1)]
LOADS = {"case I": {"mass_kg": 4.0, "acceleration_m_s2": 10.0, "load_case": "I", "safety_factor": 1.5},
         "case II": {"mass_kg": 4.0, "acceleration_m_s2": 10.0, "load_case": "II", "safety_factor": 1.5},
         "lateral 10 m/s²": {"mass_kg": 4.0, "lateral_acceleration_m_s2": 10.0, "safety_factor": 1.5}}


def _spec(n: int, d: int) -> dict:
    return {"cup_count": n, "gripper": GRIPPERS[d], "seed": 1, "variants": 8, "leak_scaling": "inverse",
            "ga": {"population": 40, "generations": 60, "stall_generations": 15, "weights": [1.0, 1.0, 1.0],
                   "clearance_mm": 5.0, "r_max_mm": None},
            "hose": {"inner_diameter_mm": 6.0, "extra_length_mm": 100.0, "distributor_volume_cm3": 40.0,
                     "fitting_volume_cm3": 0.0, "resistance": False},
            "robustness_samples": 200, "placement_tolerance_mm": 2.0}


def _request(load: dict) -> dict:
    return {"load": load, "reference": None, "min_robustness": 0.95,
            "pressure_grid": {"target_mbar": {"start": 300.0, "stop": 800.0, "step": 10.0},
                              "minimum_mbar": {"start": 100.0, "stop": 790.0, "step": 10.0}},
            "process_time_s": 2.0, "ambient_mbar": 1013.25, "evacuation_factor": 1.3}


def _assemble_today(request: dict, placed: list[dict]) -> dict:
    """The answer by today's rule: the task without the §11 load."""
    original = compute.configuration_task

    def without_load(task, config):
        return dataclasses.replace(original(task, config), load=None)

    compute.configuration_task = without_load
    try:
        return compute.assemble(request, EJECTORS, placed, None, mass_kg=request["load"]["mass_kg"])
    finally:
        compute.configuration_task = original


def time_job(rounds: int) -> list[dict]:
    vertices, faces = build_car_door()
    geometry = pipeline.analyse_part(vertices, faces, GeometryParams())
    rows = []
    for r in range(rounds):
        t0 = time.perf_counter()
        placed, task_s = [], []
        for n in (3, 4, 5):
            for d in (30, 40, 50):
                t = time.perf_counter()
                placed.append(compute.place_configuration(geometry, _spec(n, d)))
                task_s.append(time.perf_counter() - t)
        place_s = time.perf_counter() - t0
        # two workers: the longest-first schedule of the nine tasks
        workers = [0.0, 0.0]
        for t in sorted(task_s, reverse=True):
            workers[workers.index(min(workers))] += t
        parallel_s = max(workers)
        for label, load in LOADS.items():
            request = _request(load)
            # what each placement task adds on its worker in load mode (service.task_spec's
            # section_11: the perturbed layouts' §11 LPs), then the assembly on the coordinator
            key = compute.section_11_key(request["load"], load["mass_kg"])
            with_lp, lp_s = [], []
            for config in placed:
                t = time.perf_counter()
                with_lp.append(config | {"robustness_samples": compute.section_11_samples_of(config, key)}
                               if config.get("feasible") else config)
                lp_s.append(time.perf_counter() - t)
            t = time.perf_counter()
            new = compute.assemble(request, EJECTORS, with_lp, None, mass_kg=load["mass_kg"])
            new_s = time.perf_counter() - t
            new_workers = [0.0, 0.0]
            for t_task in sorted((a + b for a, b in zip(task_s, lp_s)), reverse=True):
                new_workers[new_workers.index(min(new_workers))] += t_task
            t = time.perf_counter()
            old = _assemble_today(request, placed)
            old_s = time.perf_counter() - t
            best = new["best"] or {}
            rows.append({"round": r, "load": label, "placements_s": place_s, "placements_2_workers_s": parallel_s,
                         "task_lp_s": sum(lp_s), "placements_lp_2_workers_s": max(new_workers),
                         "assemble_new_s": new_s, "assemble_today_s": old_s,
                         "ratio_serial": (place_s + sum(lp_s) + new_s) / (place_s + old_s),
                         "ratio_2_workers": (max(new_workers) + new_s) / (parallel_s + old_s),
                         "best_new": None if not best else f"{best['cup_count']} × {best['diameter_mm']:g} mm",
                         "binding": (best.get("holding") or {}).get("binding"),
                         "best_today": None if not old["best"] else
                         f"{old['best']['cup_count']} × {old['best']['diameter_mm']:g} mm"})
    return rows


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--repeat", type=int, default=30)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--skip-job", action="store_true")
    args = parser.parse_args(argv)
    load = os.getloadavg()
    out = {"machine": machine(), "load_average_at_start": load, "calculator": time_calculator(args.repeat)}
    if not args.skip_job:
        out["job"] = time_job(args.rounds)
    out["load_average_at_end"] = os.getloadavg()
    if args.json:
        print(json.dumps(out, indent=1))
        return out
    print(f"machine: {out['machine']}; load average at start {load[0]:.2f}, at end {out['load_average_at_end'][0]:.2f}")
    print(f"\n{'cups':>5}  {'load':<30}{'median ms':>10}{'min ms':>9}  binding")
    for row in out["calculator"]:
        print(f"{row['cups']:>5}  {row['load']:<30}{row['median_ms']:>10.2f}{row['min_ms']:>9.2f}  {row['binding']}")
    if "job" in out:
        print(f"\n{'round':>5}  {'load':<17}{'placements s':>13}{'2 workers s':>12}{'tasks LP s':>11}"
              f"{'+LP 2 workers s':>16}{'assemble §11 s':>15}"
              f"{'today s':>9}{'× serial':>9}{'× 2 workers':>12}  best (§11 / today), binding")
        for row in out["job"]:
            print(f"{row['round']:>5}  {row['load']:<17}{row['placements_s']:>13.2f}{row['placements_2_workers_s']:>12.2f}"
                  f"{row['task_lp_s']:>11.2f}{row['placements_lp_2_workers_s']:>16.2f}"
                  f"{row['assemble_new_s']:>15.2f}{row['assemble_today_s']:>9.2f}{row['ratio_serial']:>9.3f}"
                  f"{row['ratio_2_workers']:>12.3f}  {row['best_new']} / {row['best_today']}, {row['binding']}")
    return out


if __name__ == "__main__":
    main()

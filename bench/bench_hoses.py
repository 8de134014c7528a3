"""Hoses as a design variable (issue 14, docs/model.md §9): what they cost, same run.

    python -m bench.bench_hoses [--rounds 2] [--grid-rounds 7] [--json]

1. **Jobs**: the README's example job on the example door (n ∈ {3, 4, 5}, d ∈ {30, 40, 50} mm,
   every default ejector, Δp 300–800 and Δp_min 100–790 mbar in 10 mbar steps) with one hose size
   (``hose_inner_diameters_mm: [6]``) and with three (``[4, 6, 8]``), through ``gripdb serve``
   (SQLite + a 2-worker LocalCluster), interleaved in rounds, wall time POST → succeeded. The
   placements are the same for every size (the GA is not run again per hose), so three sizes add
   only the effective curves and three times the grid. Goal: ≤ 1.3× the one-size job.
2. **Grid**: 100 configurations of 3–6 cups on hoses of 4–8 mm and 0.3–2 m on the Pneumax-shaped
   ejector curves of bench.bench_curve_grid, 100 × 100 (Δp, Δp_min) cells: the grid through the
   hoses (building the effective curves included: what a job pays) against the same grid on the
   ejectors' own curves. Goal: ≥ 0.5× its cells per second.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time

import numpy as np

from bench.bench_curve_grid import curves_for
from bench.bench_dimensioning import _call, _wait
from bench.bench_grid import machine, make_problem
from bench.server import clean_env, serve
from gripdb.core import pneumatics as pn
from gripdb.core.pneumatics import hoses as hose_model


def grid_problem(seed: int = 11) -> tuple[dict, list, list]:
    problem = make_problem(100, 100, 100)
    curves = curves_for(problem)
    rng = np.random.default_rng(seed)
    hoses = [hose_model.Hoses(np.full(n, rng.choice([4.0, 6.0, 8.0])), rng.uniform(300.0, 2000.0, n))
             for n in rng.integers(3, 7, len(curves))]
    return problem, curves, hoses


def time_grid(rounds: int) -> dict:
    problem, curves, hoses = grid_problem()
    q = problem["system_leak_rate_mbar_s"] * problem["dead_volume_cm3"] / pn.NORMAL_PRESSURE_MBAR
    top = float(problem["target_mbar"].max())

    def plain():
        return pn.evaluate_grid(**problem, ejector_curves=curves)

    def build():
        return hose_model.effective_curves(curves, hoses, problem["ambient_mbar"], leak_ncm3_s=q,
                                           max_target_mbar=top)

    built = build()

    def through_hoses():
        return pn.evaluate_grid(**problem, ejector_curves=build())

    def on_tables():
        return pn.evaluate_grid(**problem, ejector_curves=built)

    plain(), through_hoses(), on_tables()                        # warm-up
    methods = {"curves": plain, "hoses": through_hoses, "tables": on_tables}
    times: dict[str, list[float]] = {name: [] for name in methods}
    for _ in range(rounds):
        for name, fn in methods.items():
            start = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - start)
    def rate_ratio(name: str) -> float:
        return statistics.median(c / h for c, h in zip(times["curves"], times[name]))
    return {"cells": 1_000_000, "curves_s": statistics.median(times["curves"]),
            "hoses_s": statistics.median(times["hoses"]), "tables_s": statistics.median(times["tables"]),
            "rate_ratio": rate_ratio("hoses"), "tables_rate_ratio": rate_ratio("tables"),
            "points_median": float(np.median([c.vacuum_mbar.size for c in built])),
            "points_max": int(max(c.vacuum_mbar.size for c in built))}


def time_jobs(rounds: int) -> dict:
    with tempfile.TemporaryDirectory(prefix="gripdb-bench-") as data_dir, \
            serve(data_dir, env=clean_env(GRIPDB_DASK_WORKERS="2"), log_level="warning") as server:
        base, key = server.url, server.api_key()
        part = _call(base, "GET", "/v1/parts")["items"][0]
        body = {"part_id": part["id"], "cup_counts": [3, 4, 5], "diameters_mm": [30.0, 40.0, 50.0],
                "reference": {"cup_count": 3, "diameter_mm": 30.0, "target_mbar": 600.0}}
        times: dict[str, list[float]] = {"one": [], "three": []}
        best = {}
        for _ in range(rounds):
            for name, sizes in (("one", [6.0]), ("three", [4.0, 6.0, 8.0])):
                start = time.perf_counter()
                job = _call(base, "POST", "/v1/dimensionings", {**body, "hose_inner_diameters_mm": sizes}, key)
                done = _wait(base, job["id"])
                times[name].append(time.perf_counter() - start)
                assert done["status"] == "succeeded", done["error"]
                best[name] = done["result"]["best"]
        ratio = statistics.median(t / o for o, t in zip(times["one"], times["three"]))
        return {"one_s": statistics.median(times["one"]), "three_s": statistics.median(times["three"]),
                "ratio": ratio, "best_hose_mm": {k: v and v["hose_inner_diameter_mm"] for k, v in best.items()}}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--grid-rounds", type=int, default=7)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    grid = time_grid(args.grid_rounds)
    jobs = time_jobs(args.rounds)
    print(f"machine: {machine()}; load average {os.getloadavg()[0]:.2f}")
    print(f"{'measurement':62s} {'median':>10s} {'ratio':>8s} {'goal':>8s}")
    print(f"{'grid on the ejectors own curves, 1 M cells':62s} {grid['curves_s']:>9.3f}s")
    print(f"{'grid through the hoses (effective curves built), 1 M cells':62s} {grid['hoses_s']:>9.3f}s"
          f" {grid['rate_ratio']:>7.2f}× {'≥ 0.5×':>8s}")
    print(f"{'  of which the grid on the built tables':62s} {grid['tables_s']:>9.3f}s"
          f" {grid['tables_rate_ratio']:>7.2f}×")
    print(f"effective curves: {grid['points_median']:.0f} points median, {grid['points_max']} max")
    print(f"{'example job, one hose size':62s} {jobs['one_s']:>9.1f}s")
    print(f"{'example job, three hose sizes':62s} {jobs['three_s']:>9.1f}s {jobs['ratio']:>7.2f}× {'≤ 1.3×':>8s}")
    print(f"best hose: {jobs['best_hose_mm']}")
    met = grid["rate_ratio"] >= 0.5 and jobs["ratio"] <= 1.3
    print(f"goals: {'met' if met else 'NOT met'}")
    result = {"grid": grid, "jobs": jobs, "goal_met": met}
    if args.json:
        print(json.dumps(result, indent=2))
    return result


if __name__ == "__main__":
    main()

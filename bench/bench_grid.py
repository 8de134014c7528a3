"""Pneumatic grid benchmark: the vectorised evaluator against a scalar Python loop, same run.

    python -m bench.bench_grid [--configs 100] [--targets 100] [--minima 100] [--repeat 15]
                               [--loop-cells 50000] [--json]

Both evaluate paper Eqs. 4–10 on the same cells (random but seeded configurations on a
100 × 100 (Δp, Δp_min) grid; the loop on a seeded sample of 50 000 of them, since it is too
slow for all). The loop calls the core's scalar kernel ``_cycle_point`` once per cell, which is the arithmetic the scalar API path runs; the public ``evaluate_cycle`` (with
validation and a result object per call) is timed as well for scale. Before timing, the loop's
results are checked against the grid's on the looped cells, so the two really compute the same thing.
Goal (issue 3): ≥ 10 M cells/s for the grid and ≥ 100× the loop.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import subprocess
import time

import numpy as np

from gripdb.core import pneumatics as pn

AMBIENT_MBAR = 1013.25


def make_problem(configs: int, targets: int, minima: int, seed: int = 3) -> dict:
    """Seeded configurations spanning the paper's range (3–6 cups of d 30–60 mm, leaky to tight)."""
    rng = np.random.default_rng(seed)
    return dict(
        dead_volume_cm3=rng.uniform(80.0, 600.0, configs),
        system_leak_rate_mbar_s=rng.uniform(0.0, 150.0, configs),
        suction_flow_l_min=rng.uniform(20.0, 200.0, configs),
        air_consumption_l_min=rng.uniform(40.0, 400.0, configs),
        process_time_s=rng.uniform(2.0, 30.0, configs),
        max_vacuum_mbar=rng.uniform(700.0, 900.0, configs),
        required_minimum_mbar=rng.uniform(100.0, 500.0, configs),
        target_mbar=np.linspace(100.0, 900.0, targets),
        minimum_mbar=np.linspace(50.0, 850.0, minima),
        ambient_mbar=AMBIENT_MBAR,
        evacuation_factor=pn.DEFAULT_EVACUATION_FACTOR,
    )


def _loop_cells(problem: dict, cells: int, seed: int = 5) -> list[tuple[int, int, int]]:
    """A seeded sample of the grid's cells, spread over all configurations (the loop is too slow
    for all of them; a sample keeps the grid's mix of cells with and without a cycle)."""
    k, t, m = problem["dead_volume_cm3"].size, problem["target_mbar"].size, problem["minimum_mbar"].size
    flat = np.sort(np.random.default_rng(seed).choice(k * t * m, size=min(cells, k * t * m), replace=False))
    return [tuple(int(v) for v in np.unravel_index(i, (k, t, m))) for i in flat]


def run_loop(problem: dict, cells: list[tuple[int, int, int]]) -> list:
    """The scalar kernel once per cell, plain Python (unit conversion hoisted, as the API does)."""
    p = problem
    volume_l = (p["dead_volume_cm3"] / pn.CM3_PER_L).tolist()
    leak = p["system_leak_rate_mbar_s"].tolist()
    suction_l_s = (p["suction_flow_l_min"] / pn.S_PER_MIN).tolist()
    consumption_l_s = (p["air_consumption_l_min"] / pn.S_PER_MIN).tolist()
    process, max_vac = p["process_time_s"].tolist(), p["max_vacuum_mbar"].tolist()
    required = p["required_minimum_mbar"].tolist()
    target, minimum = p["target_mbar"].tolist(), p["minimum_mbar"].tolist()
    pa, kev = p["ambient_mbar"], p["evacuation_factor"]
    out = []
    for c, t, m in cells:
        code, _, _, _, _, _, _, t_on = pn._cycle_point(volume_l[c], leak[c], suction_l_s[c], target[t],
                                                       minimum[m], process[c], pa, kev, max_vac[c], required[c])
        out.append((code, None if t_on is None else consumption_l_s[c] * t_on))
    return out


def run_public_loop(problem: dict, cells: list[tuple[int, int, int]]) -> None:
    p = problem
    for c, t, m in cells:
        pn.evaluate_cycle(dead_volume_cm3=float(p["dead_volume_cm3"][c]),
                          system_leak_rate_mbar_s=float(p["system_leak_rate_mbar_s"][c]),
                          suction_flow_l_min=float(p["suction_flow_l_min"][c]),
                          air_consumption_l_min=float(p["air_consumption_l_min"][c]),
                          target_mbar=float(p["target_mbar"][t]), minimum_mbar=float(p["minimum_mbar"][m]),
                          process_time_s=float(p["process_time_s"][c]), ambient_mbar=p["ambient_mbar"],
                          max_vacuum_mbar=float(p["max_vacuum_mbar"][c]),
                          required_minimum_mbar=float(p["required_minimum_mbar"][c]))


def check_agreement(grid: pn.CycleGrid, loop: list, cells: list[tuple[int, int, int]]) -> None:
    for (c, t, m), (code, air_l) in zip(cells, loop):
        assert grid.reason[c, t, m] == code, (c, t, m)
        if air_l is None:
            assert math.isnan(grid.air_consumption_l[c, t, m])
        else:
            assert math.isclose(grid.air_consumption_l[c, t, m], air_l, rel_tol=1e-9, abs_tol=1e-12)


def _best_of(repeat: int, fn) -> tuple[float, list[float]]:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times), times


def machine() -> dict:
    info = {"nproc": os.cpu_count(), "python": platform.python_version(), "numpy": np.__version__}
    try:
        lscpu = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        for line in lscpu.splitlines():
            key, _, value = line.partition(":")
            if key.strip() in ("Model name", "CPU(s)", "L2 cache", "L3 cache"):
                info[key.strip()] = value.strip()
    except (OSError, subprocess.CalledProcessError):
        pass
    return info


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--configs", type=int, default=100)
    parser.add_argument("--targets", type=int, default=100)
    parser.add_argument("--minima", type=int, default=100)
    parser.add_argument("--repeat", type=int, default=15)
    parser.add_argument("--loop-cells", type=int, default=50_000)
    parser.add_argument("--json", action="store_true", help="print the figures as JSON too")
    args = parser.parse_args(argv)

    problem = make_problem(args.configs, args.targets, args.minima)
    cells_total = args.configs * args.targets * args.minima
    loop_cells = _loop_cells(problem, args.loop_cells)

    grid = pn.evaluate_grid(**problem)                        # warm-up, and the reference for the check
    check_agreement(grid, run_loop(problem, loop_cells[:2000]), loop_cells[:2000])

    grid_s, grid_all = _best_of(args.repeat, lambda: pn.evaluate_grid(**problem))
    threads = os.cpu_count() or 1
    threaded_s, _ = _best_of(args.repeat, lambda: pn.evaluate_grid(**problem, workers=threads))
    loop_s, _ = _best_of(max(3, args.repeat // 2), lambda: run_loop(problem, loop_cells))
    public_cells = loop_cells[: max(1, len(loop_cells) // 5)]
    public_s, _ = _best_of(1, lambda: run_public_loop(problem, public_cells))
    best_s, _ = _best_of(args.repeat, lambda: pn.choose_best(grid))

    rate_grid = cells_total / grid_s
    rate_threaded = cells_total / threaded_s
    rate_loop = len(loop_cells) / loop_s
    rate_public = len(public_cells) / public_s
    rows = [
        ("vectorised grid (evaluate_grid)", cells_total, grid_s, rate_grid, rate_grid / rate_loop),
        (f"vectorised grid, workers={threads}", cells_total, threaded_s, rate_threaded, rate_threaded / rate_loop),
        ("scalar loop (_cycle_point per cell)", len(loop_cells), loop_s, rate_loop, 1.0),
        ("scalar loop (evaluate_cycle per cell)", len(public_cells), public_s, rate_public, rate_public / rate_loop),
    ]
    info = machine()
    print(f"Pneumatic grid: {args.configs} configurations × {args.targets} targets × {args.minima} minima"
          f" = {cells_total:,} cells; feasible {int(grid.feasible.sum()):,}")
    print(f"machine: {info}")
    print(f"{'method':40s} {'cells':>10s} {'best s':>10s} {'cells/s':>14s} {'× loop':>8s}")
    for name, cells, secs, rate, ratio in rows:
        print(f"{name:40s} {cells:>10,d} {secs:>10.4f} {rate:>14,.0f} {ratio:>8.1f}")
    print(f"grid runs (s): {', '.join(f'{t:.4f}' for t in grid_all)}; median {statistics.median(grid_all):.4f}")
    print(f"choose_best on the grid: {best_s * 1e3:.2f} ms")
    goal = rate_grid >= 10e6 and rate_grid / rate_loop >= 100
    print(f"goal (≥ 10 M cells/s and ≥ 100× the loop, one thread): {'met' if goal else 'NOT met'}"
          f" ({rate_grid / 1e6:.1f} M cells/s, {rate_grid / rate_loop:.0f}×;"
          f" {threads} threads: {rate_threaded / rate_loop:.0f}×)")
    result = {"cells": cells_total, "grid_cells_per_s": rate_grid, "grid_threaded_cells_per_s": rate_threaded,
              "loop_cells_per_s": rate_loop,
              "public_loop_cells_per_s": rate_public, "ratio": rate_grid / rate_loop,
              "choose_best_ms": best_s * 1e3, "machine": info, "goal_met": goal}
    if args.json:
        print(json.dumps(result, indent=2))
    return result


if __name__ == "__main__":
    main()

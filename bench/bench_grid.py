"""Pneumatic grid benchmark: the vectorised evaluator against a scalar Python loop, same run.

    python -m bench.bench_grid [--configs 100] [--targets 100] [--minima 100] [--rounds 15]
                               [--loop-cells 50000] [--json]

Both evaluate paper Eqs. 4–10 on the same cells (random but seeded configurations on a
100 × 100 (Δp, Δp_min) grid; the loop on a seeded sample of 50 000 of them, since it is too
slow for all). The loop calls the core's scalar kernel ``_cycle_point`` once per cell, the
arithmetic the scalar API path runs; like for like, the default grid (reason, t_on, C) is
divided by the loop computing those (``details=False``) and the grid with ``cycle_details=True``
by the loop computing Δt, y and z too. The public ``evaluate_cycle`` (with validation and a
result object per call) is timed as well for scale. Before timing, the loop's results are
checked against the grid's on the looped cells, so the two really compute the same thing.
Goal (issue 3): ≥ 10 M cells/s for the grid and ≥ 100× the loop.

The machine is shared and noisy, so the methods are timed in interleaved rounds (one run of
each per round, ``--rounds`` rounds) and the figures are medians over the rounds; the ratio is
the median of the per-round ratios (grid and loop measured seconds apart). The grid is timed as
the callers use it (``evaluate_grid`` with its defaults: outputs from the buffer pool, which
recycles the memory of grids nobody holds any more, x, y, z not computed), with
``buffers=None`` (every output array fresh from the operating system, which must zero it: what
the first grid in a process pays), with ``out=`` (the previous round's arrays passed back), with
two threads and with x, y, z written.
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


def run_loop(problem: dict, cells: list[tuple[int, int, int]], details: bool = False) -> list:
    """The scalar kernel once per cell, plain Python (unit conversion hoisted, as the API does).

    ``details=False``: reason, t_on and C only, what the grid computes by default (like for like);
    ``details=True``: Δt, y and z as well, what the grid computes with ``cycle_details=True``."""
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
        code, _, _, _, _, _, _, t_on, _ = pn.cycle_point(volume_l[c], leak[c], suction_l_s[c], target[t],
                                                       minimum[m], process[c], pa, kev, max_vac[c], required[c],
                                                       details)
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


def _timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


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
    parser.add_argument("--rounds", type=int, default=15)
    parser.add_argument("--loop-cells", type=int, default=50_000)
    parser.add_argument("--json", action="store_true", help="print the figures as JSON too")
    args = parser.parse_args(argv)

    problem = make_problem(args.configs, args.targets, args.minima)
    cells_total = args.configs * args.targets * args.minima
    loop_cells = _loop_cells(problem, args.loop_cells)

    grid = pn.evaluate_grid(**problem)                        # warm-up, and the reference for the check
    check_agreement(grid, run_loop(problem, loop_cells[:2000]), loop_cells[:2000])
    check_agreement(grid, run_loop(problem, loop_cells[:2000], details=True), loop_cells[:2000])
    threads = os.cpu_count() or 1
    reused = [pn.evaluate_grid(**problem)]

    def grid_reused():
        reused[0] = pn.evaluate_grid(**problem, out=reused[0])

    methods = {
        "grid": lambda: pn.evaluate_grid(**problem),
        "grid_fresh": lambda: pn.evaluate_grid(**problem, buffers=None),
        "grid_out": grid_reused,
        "grid_threads": lambda: pn.evaluate_grid(**problem, workers=threads),
        "grid_details": lambda: pn.evaluate_grid(**problem, cycle_details=True),
        "loop": lambda: run_loop(problem, loop_cells),
        "loop_details": lambda: run_loop(problem, loop_cells, details=True),
    }
    # Each grid against the loop that computes the same outputs.
    baseline = {name: "loop_details" if name == "grid_details" else "loop" for name in methods}
    baseline["loop_details"] = "loop_details"
    times = {name: [] for name in methods}
    for _ in range(args.rounds):                              # interleaved: load shifts hit all alike
        for name, fn in methods.items():
            times[name].append(_timed(fn))
    check_agreement(reused[0], run_loop(problem, loop_cells[:2000]), loop_cells[:2000])
    public_cells = loop_cells[: max(1, len(loop_cells) // 5)]
    public_s = _timed(lambda: run_public_loop(problem, public_cells))
    best_s = statistics.median(_timed(lambda: pn.choose_best(grid)) for _ in range(args.rounds))

    counts = {name: cells_total for name in methods} | {"loop": len(loop_cells), "loop_details": len(loop_cells)}
    rate = {name: counts[name] / statistics.median(ts) for name, ts in times.items()}
    # per-round ratio against its loop of the same round, then the median
    ratio = {name: statistics.median((counts[name] / g) / (counts[baseline[name]] / lp)
                                     for g, lp in zip(times[name], times[baseline[name]])) for name in methods}
    rate_public = len(public_cells) / public_s
    labels = {"grid": "vectorised grid (evaluate_grid)", "grid_fresh": "vectorised grid, buffers=None (fresh memory)",
              "grid_out": "vectorised grid, out= reused",
              "grid_threads": f"vectorised grid, workers={threads}",
              "grid_details": "vectorised grid, cycle_details=True (÷ loop with x, y, z)",
              "loop": "scalar loop (_cycle_point: reason, t_on, C)",
              "loop_details": "scalar loop (_cycle_point: also Δt, y, z)"}
    info = machine()
    print(f"Pneumatic grid: {args.configs} configurations × {args.targets} targets × {args.minima} minima"
          f" = {cells_total:,} cells; feasible {int(grid.feasible.sum()):,}")
    print(f"machine: {info}; load average {os.getloadavg()[0]:.2f}")
    print(f"{args.rounds} interleaved rounds; medians")
    print(f"{'method':56s} {'cells':>10s} {'median s':>10s} {'min s':>9s} {'cells/s':>14s} {'× loop':>8s}")
    for name in methods:
        print(f"{labels[name]:56s} {counts[name]:>10,d} {statistics.median(times[name]):>10.4f}"
              f" {min(times[name]):>9.4f} {rate[name]:>14,.0f} {ratio[name]:>8.1f}")
    print(f"{'scalar loop (evaluate_cycle per cell)':56s} {len(public_cells):>10,d} {public_s:>10.4f} {'':>9s}"
          f" {rate_public:>14,.0f} {rate_public / rate['loop']:>8.3f}")
    print(f"choose_best on the grid: {best_s * 1e3:.2f} ms")
    pool = pn.GRID_BUFFERS
    print(f"buffer pool: {pool.reused} buffers reused, {pool.allocated} allocated, {pool.unpooled} unpooled,"
          f" {pool.bytes_held / 2**20:.1f} MiB held")
    goal = rate["grid"] >= 10e6 and ratio["grid"] >= 100
    print(f"goal (≥ 10 M cells/s and ≥ 100× the loop, one thread, as called): {'met' if goal else 'NOT met'}"
          f" ({rate['grid'] / 1e6:.1f} M cells/s, {ratio['grid']:.0f}×; fresh memory every call:"
          f" {ratio['grid_fresh']:.0f}×; out=: {ratio['grid_out']:.0f}×; {threads} threads: {ratio['grid_threads']:.0f}×)")
    result = {"cells": cells_total, "rounds": args.rounds, "cells_per_s": rate, "ratio_vs_loop": ratio,
              "public_loop_cells_per_s": rate_public, "choose_best_ms": best_s * 1e3, "machine": info,
              "load_average": os.getloadavg(), "goal_met": goal}
    if args.json:
        print(json.dumps(result, indent=2))
    return result


if __name__ == "__main__":
    main()

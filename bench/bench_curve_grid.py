"""Grid with ejector curves and valve rules (docs/model.md §8) against the constant grid and a
scalar loop of the same model, same run.

    python -m bench.bench_curve_grid [--configs 100] [--targets 100] [--minima 100] [--rounds 11]
                                     [--loop-cells 20000] [--json]

The problem is bench.bench_grid's (seeded configurations on a 100 × 100 (Δp, Δp_min) grid). The
curve grid gives every configuration its own characteristic — the Pneumax shape of docs/model.md
§8.1 (9 points) scaled to the configuration's suction flow and cut at its maximum vacuum — and the
valve rules t_sw = 10 ms, h_min = 10 mbar, f_max = 2 Hz (§8.4): the leak is in the integral, t_E and
t_R come from F(Δp) tabulated per configuration, N_p and the switching rule per cell. Three
methods, interleaved in rounds, medians:

- ``constant``: today's grid (Eqs. 4–10, rules off), the baseline of the first ratio;
- ``curve``: the same cells with curves and valve rules;
- ``loop``: plain Python per cell of the same model (the closed-form §8.3 integral over the
  curve's segments for F(Δp) and F(Δp_min), then the core's scalar ``cycle_point``), on a seeded
  sample of cells: the baseline of the second ratio. Its results are checked against the curve
  grid's on the sample before timing.

Goal (issue 13): the curve grid ≥ 0.5× the constant grid's cells per second and ≥ 50× the loop.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import time

import numpy as np

from bench.bench_grid import _loop_cells, machine, make_problem
from gripdb.core import pneumatics as pn
from gripdb.core.pneumatics import curve as cv

#: The Pneumax table of docs/model.md §8.1: Nl/s at 0, 10, …, 80 % vacuum (of 1013.25 mbar).
PNEUMAX_NL_S = (10.9, 5.7, 3.8, 2.5, 1.4, 1.1, 0.8, 0.48, 0.0)
SWITCHING_TIME_S, MIN_HYSTERESIS_MBAR, MAX_SWITCHING_HZ = 0.010, 10.0, 2.0


def curves_for(problem: dict) -> list[cv.EjectorCurve]:
    """Per configuration the Pneumax shape scaled to its suction flow (Q_0 = S) and to its maximum
    vacuum (the shape's 80 % point moved to Δp_max)."""
    shape = np.array(PNEUMAX_NL_S) / PNEUMAX_NL_S[0]
    fractions = np.arange(len(PNEUMAX_NL_S)) / (len(PNEUMAX_NL_S) - 1)
    return [cv.EjectorCurve(fractions * top, shape * s)
            for s, top in zip(problem["suction_flow_l_min"], problem["max_vacuum_mbar"])]


def _cumulative_s(vac: list[float], flow_ncm3_s: list[float], scale: float, leak: float, dp: float) -> float:
    """F(Δp) = (V/p_n)·∫_0^Δp dΔp/(Q − q), plain Python over the segments (closed form, §8.3)."""
    total = 0.0
    for j in range(len(vac) - 1):
        a, b = vac[j], min(dp, vac[j + 1])
        if b <= a:
            break
        g_a = flow_ncm3_s[j] - leak
        g_b = g_a + (flow_ncm3_s[j + 1] - flow_ncm3_s[j]) * (b - a) / (vac[j + 1] - a)
        if g_b <= 0.0 or g_a <= 0.0:
            return math.inf
        total += (b - a) / g_a if g_a == g_b else (b - a) * math.log(g_b / g_a) / (g_b - g_a)
    return scale * total


def run_loop(problem: dict, curves: list[cv.EjectorCurve], cells: list[tuple[int, int, int]]) -> list:
    p = problem
    volume_cm3 = p["dead_volume_cm3"].tolist()
    leak = p["system_leak_rate_mbar_s"].tolist()
    consumption_l_s = (p["air_consumption_l_min"] / pn.S_PER_MIN).tolist()
    process, required = p["process_time_s"].tolist(), p["required_minimum_mbar"].tolist()
    target, minimum = p["target_mbar"].tolist(), p["minimum_mbar"].tolist()
    pa, kev = p["ambient_mbar"], p["evacuation_factor"]
    vac = [c.vacuum_mbar.tolist() for c in curves]
    flow = [(c.suction_flow_nl_min * pn.CM3_PER_L / pn.S_PER_MIN).tolist() for c in curves]
    reach = [float(cv.reachable_vacuum_mbar(c, q * v / cv.NORMAL_PRESSURE_MBAR))
             for c, q, v in zip(curves, leak, volume_cm3)]
    out = []
    for c, t, m in cells:
        scale, q = volume_cm3[c] / cv.NORMAL_PRESSURE_MBAR, leak[c] * volume_cm3[c] / cv.NORMAL_PRESSURE_MBAR
        f_t = _cumulative_s(vac[c], flow[c], scale, q, target[t]) if target[t] < reach[c] else math.inf
        f_m = _cumulative_s(vac[c], flow[c], scale, q, minimum[m]) if minimum[m] < reach[c] else math.inf
        code, _, _, _, _, _, _, t_on, _ = pn.cycle_point(
            volume_cm3[c] / pn.CM3_PER_L, leak[c], math.nan, target[t], minimum[m], process[c], pa, kev,
            vac[c][-1], required[c], False, cumulative_s=(f_t, f_m), reachable_mbar=reach[c],
            switching_time_s=SWITCHING_TIME_S, min_hysteresis_mbar=MIN_HYSTERESIS_MBAR,
            max_switching_hz=MAX_SWITCHING_HZ)
        out.append((code, None if t_on is None else consumption_l_s[c] * t_on))
    return out


def check_agreement(grid: pn.CycleGrid, loop: list, cells: list[tuple[int, int, int]]) -> None:
    for (c, t, m), (code, air_l) in zip(cells, loop):
        assert grid.reason[c, t, m] == code, (c, t, m, grid.reason[c, t, m], code)
        if air_l is None:
            assert math.isnan(grid.air_consumption_l[c, t, m]), (c, t, m)
        else:
            assert math.isclose(grid.air_consumption_l[c, t, m], air_l, rel_tol=1e-9, abs_tol=1e-12), (c, t, m)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--configs", type=int, default=100)
    parser.add_argument("--targets", type=int, default=100)
    parser.add_argument("--minima", type=int, default=100)
    parser.add_argument("--rounds", type=int, default=11)
    parser.add_argument("--loop-cells", type=int, default=20_000)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)

    problem = make_problem(args.configs, args.targets, args.minima)
    curves = curves_for(problem)
    valves = dict(ejector_curves=curves, switching_time_s=SWITCHING_TIME_S, min_hysteresis_mbar=MIN_HYSTERESIS_MBAR,
                  max_switching_hz=MAX_SWITCHING_HZ)
    cells_total = args.configs * args.targets * args.minima
    sample = _loop_cells(problem, args.loop_cells)
    curve_grid = pn.evaluate_grid(**problem, **valves)
    check_agreement(curve_grid, run_loop(problem, curves, sample[:3000]), sample[:3000])
    methods = {"constant": lambda: pn.evaluate_grid(**problem),
               "curve": lambda: pn.evaluate_grid(**problem, **valves),
               "loop": lambda: run_loop(problem, curves, sample)}
    times: dict[str, list[float]] = {name: [] for name in methods}
    for _ in range(args.rounds):
        for name, fn in methods.items():
            start = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - start)
    counts = {"constant": cells_total, "curve": cells_total, "loop": len(sample)}
    rate = {name: counts[name] / statistics.median(ts) for name, ts in times.items()}
    per_round = list(zip(times["constant"], times["curve"], times["loop"]))
    vs_constant = statistics.median((cells_total / cu) / (cells_total / co) for co, cu, _ in per_round)
    vs_loop = statistics.median((cells_total / cu) / (len(sample) / lp) for _, cu, lp in per_round)
    reasons = {pn.REASONS[r]: int(n) for r, n in zip(*np.unique(curve_grid.reason, return_counts=True))}
    info = machine()
    print(f"Curve grid: {args.configs} configurations × {args.targets} × {args.minima} = {cells_total:,} cells;"
          f" feasible {int(curve_grid.feasible.sum()):,} (constant model: {int(pn.evaluate_grid(**problem).feasible.sum()):,})")
    print(f"reasons: {reasons}")
    print(f"machine: {info}; load average {os.getloadavg()[0]:.2f}; {args.rounds} interleaved rounds, medians")
    print(f"{'method':58s} {'cells':>10s} {'median s':>10s} {'cells/s':>14s}")
    labels = {"constant": "constant grid (Eqs. 4–10, rules off)",
              "curve": "curve grid (§8.3 with leak, t_sw, h_min, f_max)",
              "loop": "scalar loop, same model (closed-form segments + cycle_point)"}
    for name in methods:
        print(f"{labels[name]:58s} {counts[name]:>10,d} {statistics.median(times[name]):>10.4f} {rate[name]:>14,.0f}")
    goal = vs_constant >= 0.5 and vs_loop >= 50
    print(f"curve grid ÷ constant grid: {vs_constant:.2f}×; ÷ loop: {vs_loop:.0f}× (median of per-round ratios)")
    print(f"goal (≥ 0.5× the constant grid, ≥ 50× the loop): {'met' if goal else 'NOT met'}")
    result = {"cells": cells_total, "cells_per_s": rate, "vs_constant": vs_constant, "vs_loop": vs_loop,
              "reasons": reasons, "machine": info, "goal_met": goal}
    if args.json:
        print(json.dumps(result, indent=2))
    return result


if __name__ == "__main__":
    main()

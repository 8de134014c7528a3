"""Benchmark: gripdb's own placement GA against pymoo's GA on the same problems.

    python -m bench.bench_ga [--seeds 10] [--counts 3,4,...,12] [--diameter-mm 40]

For n = 3 … 12 cups on one panel-like grid (the car-door example part when
``gripdb.core.geometry`` provides it, else a synthetic door raster with a window cut-out,
holes and a few surface classes), both engines get the same ``PlacementProblem`` (same fitness,
constraints and repair), the same initial population and the same evaluation budget
(population × (generations + 1)); pymoo runs a vectorised ``Problem`` (``elementwise=False``), a
``Repair`` calling our repair and ``eliminate_duplicates=False``. Our GA is timed twice: with the
full budget (no early stop) and with its default stall stop. Printed: median wall time and median
best fitness over the seeds per n, feasible runs, and the speed ratio.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from gripdb.core.placement import PlacementProblem, initial_population, minimize_ga
from gripdb.core.types import PlacementGrid, RasterFrame

POPULATION = 80
GENERATIONS = 150
STALL = 30


# ---------------------------------------------------------------------------- problems
def synthetic_door(diameter_mm: float, pitch_mm: float = 2.0):
    """A door-like panel seen from the grip side: 1000 × 800 mm, a window cut-out in the upper
    part, a handle recess, speaker and service holes, a convex character line (arc) and a gable
    crease. Returns ``(grid, mass_xy_mm (M, 2))``; nGOI values are illustrative."""
    from scipy import ndimage

    w_mm, h_mm = 1000.0, 800.0
    W, H = int(w_mm / pitch_mm) + 1, int(h_mm / pitch_mm) + 1
    x = np.arange(W) * pitch_mm - w_mm / 2
    y = np.arange(H) * pitch_mm - h_mm / 2
    xx, yy = np.meshgrid(x, y)
    panel = np.ones((H, W), bool)
    # Window: trapezoid in the upper ~40 %.
    window = (yy > 170) & (yy < 370) & (xx > -380 + (yy - 170) * 0.6) & (xx < 420)
    speaker = np.hypot(xx + 300, yy + 220) < 80
    handle = (np.abs(xx - 330) < 70) & (np.abs(yy + 10) < 25)
    service = (np.hypot(xx - 50, yy + 150) < 30) | (np.hypot(xx + 50, yy + 300) < 20)
    panel &= ~(window | speaker | handle | service)
    cls = np.zeros((H, W), np.int8)                      # plane
    cls[np.abs(yy + 40) < 25] = 4                        # convex arc: character line
    cls[np.abs(xx + 470) < 15] = 1                       # gable: crease along the hinge side
    cls[np.hypot(xx - 250, yy + 250) < 90] = 3           # concave dome: a door-pocket bulge
    cls[~panel] = -1
    ngoi_by_class = {0: 0.95, 1: 0.55, 3: 0.75, 4: 0.85}
    ngoi = np.zeros((H, W))
    for c, v in ngoi_by_class.items():
        ngoi[cls == c] = v
    margin_mm = 5.0
    graspable = panel & (cls >= 0)
    dist = ndimage.distance_transform_edt(np.pad(graspable, 1)) [1:-1, 1:-1] * pitch_mm
    feasible = dist > diameter_mm / 2 + 2.0 + margin_mm
    mass = np.stack([xx[panel], yy[panel]], axis=-1)
    com = mass.mean(axis=0)
    frame = RasterFrame(origin_mm=(float(x[0]), float(y[0])), pitch_mm=pitch_mm, shape=(H, W))
    grid = PlacementGrid(frame=frame, feasible=feasible, ngoi=ngoi, surface_class=cls,
                         diameter_mm=diameter_mm, center_of_mass_xy_mm=(float(com[0]), float(com[1])))
    return grid, mass


def segment(grid: PlacementGrid, mass_xy_mm: np.ndarray, n_cups: int, n_variants: int = 1,
            r_max_factor: float = 0.5):
    """A plain rendering of MODEL.md §6.7 for the benchmark: equal-count polar sectors about the
    centre of mass (a central disc first when the centre of mass is feasible). Returns
    ``(P_I (V, N, 2), r_max (V, N))`` with r_max = ``r_max_factor`` × the radius of a disc of
    segment area (MODEL.md's default factor: 0.5)."""
    from gripdb.core.placement import RasterLookup

    com = np.asarray(grid.center_of_mass_xy_mm)
    rel = mass_xy_mm - com
    m = len(mass_xy_mm)
    per = m // n_cups
    seg_area = per * grid.frame.pitch_mm ** 2
    r_max = r_max_factor * np.sqrt(seg_area / np.pi)
    central = bool(RasterLookup.from_grid(grid).is_feasible(com))
    out = []
    for v in range(n_variants):
        alpha = v * 2 * np.pi / (n_cups * n_variants)
        pts = []
        idx = np.arange(m)
        if central and n_cups > 1:
            r = np.hypot(rel[:, 0], rel[:, 1])
            disc = np.argsort(r, kind="stable")[:per]
            pts.append(com)
            idx = np.setdiff1d(idx, disc)
        k = n_cups - len(pts)
        ang = np.mod(np.arctan2(rel[idx, 1], rel[idx, 0]) - alpha, 2 * np.pi)
        order = idx[np.argsort(ang, kind="stable")]
        for part in np.array_split(order, k):
            pts.append(mass_xy_mm[part].mean(axis=0))
        out.append(np.array(pts))
    return np.array(out), np.full((n_variants, n_cups), r_max)


def door_problems(diameter_mm: float, counts):
    """(source name, {n: (grid, P_I (N, 2), r_max (N,))}) for variant 0 of each count."""
    try:  # the example part of the geometry pipeline, when it exists
        from gripdb.core.geometry import example_part  # type: ignore
        from gripdb.core.geometry.pipeline import placement_grid  # type: ignore
    except Exception:
        example_part = None
    if example_part is not None:
        try:
            return _example_part_problems(example_part, placement_grid, diameter_mm, counts)
        except Exception as exc:  # pragma: no cover - depends on another module's API
            print(f"(example part unusable: {exc!r}; using the synthetic door)")
    grid, mass = synthetic_door(diameter_mm)
    from gripdb.core.placement import RasterLookup

    lookup = RasterLookup.from_grid(grid)
    probs = {}
    for n in counts:
        # With MODEL's default r_max (half the segment-disc radius) the sector centroids next to
        # the window have no feasible centre within reach from n = 7 on, and an impossible
        # problem benchmarks nothing: use the full segment-disc radius, and the first of four
        # variants in which every cup can reach the feasible set.
        p_i, r_max = segment(grid, mass, n, n_variants=4, r_max_factor=1.0)
        ok = [PlacementProblem(grid, p_i[v], r_max[v], lookup=lookup).has_admissible.all()
              for v in range(len(p_i))]
        v = ok.index(True) if any(ok) else 0
        probs[n] = (grid, p_i[v], r_max[v])
    return ("synthetic door raster 1000 × 800 mm at 2 mm pitch (window cut-out, 5 holes, "
            "4 surface classes); r_max = segment-disc radius"), probs


def _example_part_problems(example_part, placement_grid, diameter_mm, counts):  # pragma: no cover
    """Adapter to the geometry helper's API; its exact shape is not known here, so this tries
    the documented call ``placement_grid(part, diameter_mm, n_cups)`` returning
    ``(grid, initial_points (V, N, 2), r_max (V, N) or (N,))``."""
    part = example_part() if callable(example_part) else example_part
    probs = {}
    for n in counts:
        out = placement_grid(part, diameter_mm=diameter_mm, n_cups=n)
        grid, p_i, r_max = out[0], np.asarray(out[1]), np.asarray(out[2])
        p_i = p_i[0] if p_i.ndim == 3 else p_i
        r_max = r_max[0] if r_max.ndim == 2 else r_max
        probs[n] = (grid, p_i, r_max)
    return "gripdb.core.geometry example part", probs


# ---------------------------------------------------------------------------- engines
def run_own(problem, x0, seed, stall):
    t = time.perf_counter()
    res = minimize_ga(problem, population=POPULATION, generations=GENERATIONS,
                      stall_generations=stall, rng=np.random.default_rng(seed), x0=x0)
    return time.perf_counter() - t, res.fitness, res.feasible, res.evaluations


def run_pymoo(problem, x0, seed):
    from pymoo.algorithms.soo.nonconvex.ga import GA
    from pymoo.core.problem import Problem
    from pymoo.core.repair import Repair
    from pymoo.optimize import minimize

    n = problem.n_cups
    lo = (problem.initial_points_mm - problem.r_max_mm[:, None]).ravel()
    hi = (problem.initial_points_mm + problem.r_max_mm[:, None]).ravel()

    class PmProblem(Problem):
        def __init__(self):
            super().__init__(n_var=2 * n, n_obj=1, n_ieq_constr=1, xl=lo, xu=hi, elementwise=False)

        def _evaluate(self, X, out, *args, **kwargs):
            ev = problem.evaluate(X.reshape(-1, n, 2))
            out["F"] = ev.fitness
            out["G"] = ev.violation   # >= 0, 0 feasible: pymoo's G <= 0 convention

    class PmRepair(Repair):
        def _do(self, _problem, X, **kwargs):
            return problem.repair(X.reshape(-1, n, 2)).reshape(len(X), -1)

    algo = GA(pop_size=POPULATION, sampling=x0.reshape(POPULATION, -1), repair=PmRepair(),
              eliminate_duplicates=False)
    t = time.perf_counter()
    # pymoo counts the initial population as generation 1: n_gen = G + 1 gives the same
    # population × (G + 1) evaluations as our GA with G generations.
    res = minimize(PmProblem(), algo, ("n_gen", GENERATIONS + 1), seed=seed, verbose=False)
    dt = time.perf_counter() - t
    x = res.X if res.X is not None else res.pop[0].X  # res.X is None when nothing is feasible
    ev = problem.evaluate(np.asarray(x).reshape(1, n, 2))
    return dt, float(ev.fitness[0]), bool(ev.violation[0] == 0), int(res.algorithm.evaluator.n_eval)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--counts", default=",".join(str(n) for n in range(3, 13)))
    ap.add_argument("--diameter-mm", type=float, default=40.0)
    args = ap.parse_args(argv)
    counts = [int(c) for c in args.counts.split(",")]
    source, probs = door_problems(args.diameter_mm, counts)
    print(f"problems: {source}; d = {args.diameter_mm:g} mm, clearance 5 mm, "
          f"population {POPULATION}, generations {GENERATIONS}, {args.seeds} seeds")
    print(f"budget: {POPULATION * (GENERATIONS + 1)} evaluations per run; own GA (stall) stops "
          f"after {STALL} generations without improvement")
    hdr = ("| n | own full: time s | fitness | feas | own stall: time s | fitness | evals | feas "
           "| pymoo: time s | fitness | feas | speed-up full | speed-up stall |")
    print(hdr)
    print("|" + "---|" * (hdr.count("|") - 1))
    for n in counts:
        grid, p_i, r_max = probs[n]
        problem = PlacementProblem(grid, p_i, r_max)
        rows = {"full": [], "stall": [], "pymoo": []}
        for s in range(args.seeds):
            x0 = initial_population(problem, POPULATION, np.random.default_rng(1000 + s))
            rows["full"].append(run_own(problem, x0, s, None))
            rows["stall"].append(run_own(problem, x0, s, STALL))
            rows["pymoo"].append(run_pymoo(problem, x0, s))
        med = {k: (statistics.median(r[0] for r in v), statistics.median(r[1] for r in v),
                   sum(r[2] for r in v), statistics.median(r[3] for r in v)) for k, v in rows.items()}
        f, st, pm = med["full"], med["stall"], med["pymoo"]
        k = args.seeds
        print(f"| {n} | {f[0]:.3f} | {f[1]:.4f} | {f[2]}/{k} | {st[0]:.3f} | {st[1]:.4f} | "
              f"{st[3]:.0f} | {st[2]}/{k} | {pm[0]:.3f} | {pm[1]:.4f} | {pm[2]}/{k} | "
              f"{pm[0] / f[0]:.1f}× | {pm[0] / st[0]:.1f}× |")


if __name__ == "__main__":
    main()

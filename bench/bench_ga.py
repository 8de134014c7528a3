"""Benchmark: gripdb's own placement GA against pymoo's GA on the same problems.

    python -m bench.bench_ga [--seeds 10] [--counts 3,4,...,12] [--diameter-mm 40] [--synthetic]

For n = 3 … 12 cups on one panel-like grid (the car-door example part of
``gripdb.core.geometry.example_part`` through the geometry pipeline, else a synthetic door raster
with a window cut-out, holes and a few surface classes), both engines get the same ``PlacementProblem`` (same fitness,
constraints and repair), the same initial population and the same evaluation budget
(population × (generations + 1)); pymoo runs a vectorised ``Problem`` (``elementwise=False``), a
``Repair`` calling our repair and ``eliminate_duplicates=False``. Our GA is timed twice: with the
full budget (no early stop) and with its default stall stop. Printed: median wall time and median
best fitness over the seeds per n, feasible runs, and the speed ratio; then ``place_cups`` end to
end as the service calls it (default r_max, four variants).

The problems use r_max = ``R_MAX_FACTOR`` × MODEL's default and, per n, the first variant in which
every cup can reach the feasible set, so every benchmarked problem has a feasible answer.
``--synthetic`` forces the synthetic door even when the example part exists.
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
    """A plain rendering of docs/model.md §6.7 for the benchmark: equal-count polar sectors about the
    centre of mass (a central disc first when the centre of mass is feasible). Returns
    ``(P_I (V, N, 2), r_max (V, N))`` with r_max = ``r_max_factor`` × the radius of a disc of
    segment area (docs/model.md's default factor: 0.5)."""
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


#: r_max used by the benchmark, as a multiple of docs/model.md's default (half the radius of a disc
#: of the segment's area). With the default, the sector centroids next to the window have no
#: feasible centre within reach for several n, and an impossible problem benchmarks nothing.
R_MAX_FACTOR = 2.0
VARIANTS = 4


def _reachable(problems_by_variant):
    """Index of the first variant in which every cup can reach the feasible set (else 0)."""
    ok = [p.has_admissible.all() for p in problems_by_variant]  # every cup has a repair target
    return ok.index(True) if any(ok) else 0


def door_problems(diameter_mm: float, counts, synthetic: bool = False):
    """(description, {n: (grid, P_I (N, 2), r_max (N,))}): per n, the first of four segmentation
    variants in which every cup can reach the feasible set, r_max = ``R_MAX_FACTOR`` × default."""
    if not synthetic:
        try:  # the car-door example part of the geometry pipeline, when it exists
            return _example_part_problems(diameter_mm, counts)
        except ImportError as exc:
            print(f"(no example part: {exc}; using the synthetic door)")
    grid, mass = synthetic_door(diameter_mm)
    from gripdb.core.placement import RasterLookup

    lookup = RasterLookup.from_grid(grid)
    probs = {}
    for n in counts:
        p_i, r_max = segment(grid, mass, n, n_variants=VARIANTS, r_max_factor=0.5 * R_MAX_FACTOR)
        v = _reachable([PlacementProblem(grid, p_i[k], r_max[k], lookup=lookup)
                        for k in range(len(p_i))])
        probs[n] = (grid, p_i[v], r_max[v])
    return ("synthetic door raster 1000 × 800 mm at 2 mm pitch (window cut-out, 5 holes, "
            "4 surface classes)"), probs


def _example_part_problems(diameter_mm, counts):
    """The example car door through the geometry pipeline (mesh -> PCA frame -> raster ->
    placement grid with the default, illustrative nGOI -> segmentation)."""
    from gripdb.catalog.defaults import NGOI
    from gripdb.core.geometry import pipeline
    from gripdb.core.geometry.example_part import build_car_door
    from gripdb.core.placement import RasterLookup

    vertices, faces = build_car_door()
    geometry = pipeline.analyse_part(vertices, faces)
    grid = pipeline.placement_grid(geometry, diameter_mm, NGOI)
    lookup = RasterLookup.from_grid(grid)
    probs = {}
    for n in counts:
        segs = pipeline.segment_part(geometry, grid, n, n_variants=VARIANTS)
        p_i = [s.grasp_points_mm for s in segs]
        r_max = [R_MAX_FACTOR * s.r_max_mm for s in segs]
        v = _reachable([PlacementProblem(grid, p_i[k], r_max[k], lookup=lookup)
                        for k in range(len(segs))])
        probs[n] = (grid, p_i[v], r_max[v])
    H, W = grid.frame.shape
    return (f"gripdb.core.geometry.example_part car door ({W} × {H} px at "
            f"{grid.frame.pitch_mm:g} mm, default illustrative nGOI)"), probs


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

        def _evaluate(self, X, out, *args, **kwargs):  # noqa: ARG002 - pymoo's signature
            ev = problem.evaluate(X.reshape(-1, n, 2))
            out["F"] = ev.fitness
            out["G"] = ev.violation   # >= 0, 0 feasible: pymoo's G <= 0 convention

    class PmRepair(Repair):
        def _do(self, _problem, X, **kwargs):  # noqa: ARG002 - pymoo's signature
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
    ap.add_argument("--synthetic", action="store_true", help="use the synthetic door raster")
    args = ap.parse_args(argv)
    counts = [int(c) for c in args.counts.split(",")]
    source, probs = door_problems(args.diameter_mm, counts, synthetic=args.synthetic)
    print(f"problems: {source}; r_max = {R_MAX_FACTOR:g} × default; "
          f"d = {args.diameter_mm:g} mm, clearance 5 mm, "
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
    if not args.synthetic:
        end_to_end(args.diameter_mm, counts, min(args.seeds, 5))


def end_to_end(diameter_mm: float, counts, seeds: int) -> None:
    """place_cups as the service calls it: the example part (if present), MODEL's default r_max,
    four variants, default GA settings; median wall time per call and per variant run."""
    try:
        from gripdb.catalog.defaults import NGOI
        from gripdb.core.geometry import pipeline
        from gripdb.core.geometry.example_part import build_car_door
    except ImportError:
        return
    from gripdb.core.placement import RasterLookup, place_cups

    geometry = pipeline.analyse_part(*build_car_door())
    grid = pipeline.placement_grid(geometry, diameter_mm, NGOI)
    lookup = RasterLookup.from_grid(grid)
    print(f"\nplace_cups end to end (example door, default r_max, {VARIANTS} variants, defaults "
          f"population/generations/stall; variants proved impossible are skipped):")
    print("| n | time per call s | GA runs | time per run s | feasible | fitness | reason |")
    print("|---|---|---|---|---|---|---|")
    for n in counts:
        segs = pipeline.segment_part(geometry, grid, n, n_variants=VARIANTS)
        p_i = np.stack([s.grasp_points_mm for s in segs])
        r_max = np.stack([s.r_max_mm for s in segs])
        times = []
        for s in range(seeds):
            t = time.perf_counter()
            res = place_cups(grid, p_i, r_max, seed=s, lookup=lookup)
            times.append(time.perf_counter() - t)
        runs = sum(v is not None for v in res.variants)
        med = statistics.median(times)
        per_run = f"{med / runs:.3f}" if runs else "–"
        reason = (res.reason or "")[:60]
        print(f"| {n} | {med:.3f} | {runs} | {per_run} | {res.feasible} | {res.fitness:.4f} | {reason} |")


if __name__ == "__main__":
    main()

"""Benchmark: the geometry pipeline (docs/model.md §6.1–§6.7) on synthetic scanned sheets.

    python -m bench.bench_geometry [--sizes 10000,100000,1000000,2000000] [--diameter-mm 40]

Each sheet is what a 3D scan of a 1000 × 800 mm body panel looks like: a triangle soup
(binary STL, no shared vertices), vertex positions jittered and the grid spacing varying by
a factor of 3 across the part (uneven triangulation), random diagonals, 0.05 mm of noise on the
surface, a dome-like bulge, two cut-outs, and an arbitrary orientation in space.

For every size a fresh child process (spawn) parses the STL bytes (``load_mesh``), runs
``analyse_part``, ``placement_grid`` for one diameter with an nGOI for every class and
``segment_part`` (N = 4, P = 8), and reports the wall time of each stage and its peak resident
memory (``ru_maxrss``, which includes the interpreter, numpy/scipy/shapely/skimage and the
file's bytes; the baseline after imports and a warm-up on a two-triangle sheet is printed too).
The STL files are generated in a separate child first, so generating them does not count.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import platform
import tempfile
import time

import numpy as np

SIZES = (10_000, 100_000, 1_000_000, 2_000_000)


def scanned_sheet_stl(n_faces: int, seed: int = 0) -> bytes:
    """Binary STL of a synthetic scanned sheet with about ``n_faces`` triangles."""
    rng = np.random.default_rng(seed)
    aspect = 800.0 / 1000.0
    nx = int(round(np.sqrt(n_faces / 2 / aspect))) + 1
    ny = int(round((nx - 1) * aspect)) + 1
    u = np.linspace(0, 1, nx)
    v = np.linspace(0, 1, ny)
    # uneven: cells 3× denser in some places than in others (u + a·sin keeps it monotone)
    u = u + 0.12 * np.sin(2 * np.pi * u)
    v = v + 0.10 * np.sin(2 * np.pi * v)
    X, Y = np.meshgrid(1000.0 * u, 800.0 * v, indexing="ij")
    cell = 1000.0 / (nx - 1)
    X[1:-1, 1:-1] += rng.uniform(-0.25, 0.25, (nx - 2, ny - 2)) * cell
    Y[1:-1, 1:-1] += rng.uniform(-0.25, 0.25, (nx - 2, ny - 2)) * cell
    Z = (-((X - 500) ** 2) / (2 * 3000.0) - ((Y - 400) ** 2) / (2 * 6000.0)
         + 15.0 * np.exp(-((X - 300) ** 2 + (Y - 300) ** 2) / (2 * 80.0**2))
         + rng.normal(0.0, 0.05, X.shape))
    idx = np.arange(nx * ny).reshape(nx, ny)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    flip = rng.random(a.shape) < 0.5                        # random diagonal per quad
    t1 = np.where(flip[:, None], np.stack([a, b, d], 1), np.stack([a, b, c], 1))
    t2 = np.where(flip[:, None], np.stack([b, c, d], 1), np.stack([a, c, d], 1))
    faces = np.concatenate([t1, t2])
    pts = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
    cen = pts[faces].mean(axis=1)
    holes = (np.hypot(cen[:, 0] - 700, cen[:, 1] - 550) < 60) | (np.hypot(cen[:, 0] - 250, cen[:, 1] - 620) < 25)
    faces = faces[~holes]
    # an arbitrary placement in space
    ang = np.radians([23.0, -41.0, 67.0])
    cx, cy, cz = np.cos(ang)
    sx, sy, sz = np.sin(ang)
    rot = (np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]]) @ np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
           @ np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]]))
    pts = pts @ rot.T + np.array([1500.0, -700.0, 900.0])
    rec = np.zeros(len(faces), dtype=[("n", "<f4", (3,)), ("v", "<f4", (3, 3)), ("a", "<u2")])
    rec["v"] = pts[faces]
    return b"synthetic scanned sheet".ljust(80, b" ") + np.uint32(len(faces)).tobytes() + rec.tobytes()


def _write(path: str, n_faces: int) -> None:
    with open(path, "wb") as f:
        f.write(scanned_sheet_stl(n_faces))


def _rss_mb() -> float:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0   # KiB on Linux


def _run(path: str, diameter_mm: float, queue) -> None:
    from gripdb.core.geometry import analyse_part, load_mesh, placement_grid, segment_part
    from gripdb.core.types import SURFACE_CLASSES

    # warm-up on a two-triangle sheet: the lazy imports (skimage, scipy.fft plans) are not timed
    sq = np.array([[0, 0, 0], [100, 0, 0], [100, 80, 0], [0, 80, 0]], float)
    g0 = analyse_part(sq, np.array([[0, 1, 2], [0, 2, 3]]))
    segment_part(g0, placement_grid(g0, 10.0, {"plane": 1.0}), 2)
    out = {"baseline_mb": _rss_mb()}
    t0 = time.perf_counter()
    with open(path, "rb") as f:
        data = f.read()
    vertices, faces = load_mesh(data, "stl", "mm", max_faces=4_000_000)
    del data
    t1 = time.perf_counter()
    geometry = analyse_part(vertices, faces)
    del vertices, faces
    t2 = time.perf_counter()
    grid = placement_grid(geometry, diameter_mm, {name: 0.9 for name in SURFACE_CLASSES})
    t3 = time.perf_counter()
    segment_part(geometry, grid, n_segments=4, n_variants=8)
    t4 = time.perf_counter()
    out.update(parse_s=t1 - t0, analyse_s=t2 - t1, grid_s=t3 - t2, segment_s=t4 - t3, total_s=t4 - t0,
               peak_mb=_rss_mb(), faces=geometry.n_faces, raster=geometry.raster.shape,
               pitch=geometry.pitch_mm, graspable_m2=geometry.graspable_area_mm2 / 1e6,
               area_m2=geometry.surface_area_mm2 / 1e6)
    queue.put(out)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default=",".join(map(str, SIZES)))
    ap.add_argument("--diameter-mm", type=float, default=40.0)
    args = ap.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",")]
    ctx = multiprocessing.get_context("spawn")
    print(f"machine: {os.cpu_count()} cores, {platform.machine()}, Python {platform.python_version()}, "
          f"{platform.platform()}")
    print(f"pipeline: load_mesh (binary STL) + analyse_part + placement_grid (d = {args.diameter_mm:g} mm) "
          "+ segment_part (N = 4, P = 8), one fresh process per size\n")
    header = (f"{'faces':>9} {'file MB':>8} {'parse s':>8} {'analyse s':>9} {'grid s':>7} {'segment s':>9} "
              f"{'total s':>8} {'peak MB':>8} {'base MB':>8} {'raster':>10} {'area m2':>8} {'grasp m2':>8}")
    print(header)
    print("-" * len(header))
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            path = os.path.join(tmp, f"sheet_{n}.stl")
            gen = ctx.Process(target=_write, args=(path, n))
            gen.start()
            gen.join()
            q = ctx.Queue()
            proc = ctx.Process(target=_run, args=(path, args.diameter_mm, q))
            proc.start()
            r = q.get()
            proc.join()
            size_mb = os.path.getsize(path) / 1e6
            raster = f"{r['raster'][0]}x{r['raster'][1]}"
            print(f"{r['faces']:>9} {size_mb:>8.1f} {r['parse_s']:>8.2f} {r['analyse_s']:>9.2f} {r['grid_s']:>7.2f} "
                  f"{r['segment_s']:>9.2f} {r['total_s']:>8.2f} {r['peak_mb']:>8.0f} {r['baseline_mb']:>8.0f} "
                  f"{raster:>10} {r['area_m2']:>8.3f} {r['graspable_m2']:>8.3f}", flush=True)
            os.remove(path)


if __name__ == "__main__":
    main()

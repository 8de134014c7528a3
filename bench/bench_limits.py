"""Benchmark: what the synchronous compute limits of the API cost on the example part.

    python -m bench.bench_limits [--counts 4,12,24] [--pixels 200000,500000,1000000,2000000]

The car-door example part (``gripdb.core.geometry.example_part``, about 1000 × 800 mm) is
analysed once at the default parameters; then, on that geometry with a 40 mm cup and nGOI 1 on
every class:

1. ``place_cups`` as ``POST /v1/parts/{id}/placements`` runs it (four variants, population 80)
   with the stall stop disabled, so every generation runs: wall time per 1000 fitness
   evaluations, population × (generations + 1) × variants, per cup count n. The synchronous
   budget of ``service.limits.MAX_SYNC_GA_EVALUATIONS`` is the count that costs about 2 s at
   the slowest n.
2. The segmentation of ``POST …/segmentation`` at its largest request (32 variants).
3. The pipeline, the diameter's surface-class areas, the PNG preview and the pickled geometry
   (what one geometry-cache row stores) against the raster size (pitch chosen so H·W is near each
   pixel count): what ``GeometryParams.max_raster_pixels`` bounds.
"""

from __future__ import annotations

import argparse
import io
import pickle
import time

import numpy as np

DIAMETER_MM = 40.0
POPULATION = 80
VARIANTS = 4
GENERATIONS = 60


def _example_mesh() -> tuple[np.ndarray, np.ndarray]:
    import trimesh

    from gripdb.core.geometry.example_part import example_part_stl_bytes

    mesh = trimesh.load(io.BytesIO(example_part_stl_bytes()), file_type="stl", process=False)
    return np.asarray(mesh.vertices, float), np.asarray(mesh.faces)


def _timed(fn):
    start = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - start


def bench_ga(geometry, counts: list[int]) -> None:
    from gripdb.core.geometry import pipeline
    from gripdb.core.placement.place import place_cups

    classes = ("plane", "gable", "convex_dome", "concave_dome", "convex_arc", "concave_arc")
    grid = pipeline.placement_grid(geometry, DIAMETER_MM, {c: 1.0 for c in classes})
    print(f"\nGA, {POPULATION} × ({GENERATIONS} + 1) × {VARIANTS} variants, no stall stop, d = {DIAMETER_MM:g} mm")
    print(f"{'n':>4} {'evaluations':>12} {'wall s':>8} {'ms / 1000 eval':>15} {'eval in 2 s':>12}")
    for i, n in enumerate([counts[0], *counts]):
        variants = pipeline.segment_part(geometry, grid, n, VARIANTS)
        initial = np.stack([v.grasp_points_mm for v in variants])
        r_max = np.stack([v.r_max_mm for v in variants])
        _, wall = _timed(lambda: place_cups(grid, initial, r_max, population=POPULATION, generations=GENERATIONS,
                                            stall_generations=GENERATIONS, seed=0))
        if i == 0:          # the first run pays one-off set-up (imports, lookups): not timed
            continue
        evaluations = POPULATION * (GENERATIONS + 1) * VARIANTS
        print(f"{n:>4} {evaluations:>12} {wall:>8.2f} {1000 * wall / evaluations * 1000:>15.3f} "
              f"{int(2.0 * evaluations / wall):>12}")


def bench_segmentation(geometry) -> None:
    from gripdb.core.geometry import pipeline

    grid = pipeline.placement_grid(geometry, DIAMETER_MM, {"plane": 1.0})
    print("\nsegmentation (POST …/segmentation), 32 variants")
    print(f"{'n':>4} {'wall s':>8}")
    for n in (4, 24):
        _, wall = _timed(lambda: pipeline.segment_part(geometry, grid, n, 32))
        print(f"{n:>4} {wall:>8.2f}")


def bench_raster(vertices, faces, pixel_counts: list[int]) -> None:
    from gripdb.core.geometry import pipeline, preview
    from gripdb.core.geometry.params import GeometryParams

    print("\nraster size: pipeline, surface-class areas (d = 40 mm) and PNG preview")
    print(f"{'pixels':>9} {'pitch mm':>9} {'H×W':>11} {'analyse s':>10} {'areas s':>8} {'png s':>7} {'cached MB':>10}")
    base = pipeline.analyse_part(vertices, faces, GeometryParams())
    h0, w0 = base.view.raster.shape
    for pixels in pixel_counts:
        # pitch scales with sqrt(pixels): H·W ≈ h0·w0·(2 / pitch)²
        pitch = round(2.0 * float(np.sqrt(h0 * w0 / pixels)), 3)
        params = GeometryParams(pitch_mm=pitch, max_raster_pixels=int(1.1 * max(pixels, h0 * w0)))
        geometry, analyse_s = _timed(lambda: pipeline.analyse_part(vertices, faces, params))
        _, areas_s = _timed(lambda: pipeline.surface_class_areas(geometry, DIAMETER_MM))
        _, png_s = _timed(lambda: preview.render_preview_png(geometry, diameter_mm=DIAMETER_MM))
        cached_mb = len(pickle.dumps(geometry, protocol=pickle.HIGHEST_PROTOCOL)) / 1e6   # the cache row's bytes
        h, w = geometry.view.raster.shape
        print(f"{h * w:>9} {geometry.pitch_mm:>9.3f} {f'{h}×{w}':>11} {analyse_s:>10.2f} {areas_s:>8.2f} {png_s:>7.2f} "
              f"{cached_mb:>10.1f}")


def main(argv: list[str] | None = None) -> None:
    from gripdb.core.geometry import pipeline
    from gripdb.core.geometry.params import GeometryParams

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--counts", default="4,12,24")
    parser.add_argument("--pixels", default="200000,500000,1000000,2000000")
    args = parser.parse_args(argv)
    vertices, faces = _example_mesh()
    geometry = pipeline.analyse_part(vertices, faces, GeometryParams())
    bench_ga(geometry, [int(c) for c in args.counts.split(",")])
    bench_segmentation(geometry)
    bench_raster(vertices, faces, [int(p) for p in args.pixels.split(",")])


if __name__ == "__main__":
    main()

"""Raster masks -> polygons with holes (docs/model.md §6.4), GeoJSON-able.

Contours of the mask at level 0.5 (skimage marching squares) run half-way between covered and
uncovered pixel centres, i.e. on the boundary the raster resolves (±pitch/2). Rings are nested
by containment (a ring's first vertex inside k larger rings → depth k): even depth is an outer
boundary, odd depth a hole of its innermost container.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
import shapely
from shapely.geometry import MultiPolygon, Polygon, mapping

from gripdb.core.types import RasterFrame


def mask_to_polygons(mask: npt.ArrayLike, raster: RasterFrame, *, simplify_mm: float = 0.0,
                     min_ring_area_mm2: float = 0.0) -> MultiPolygon:
    """Polygons (frame mm) of the True region of ``mask`` (H, W) bool.

    Rings smaller than ``max(min_ring_area_mm2, 1.5 pixels)`` are dropped (single-pixel specks and
    pin-holes); ``simplify_mm`` > 0 simplifies with topology preserved.
    """
    from skimage import measure

    mask = np.asarray(mask, dtype=bool)
    if not mask.any():
        return MultiPolygon()
    p = raster.pitch_mm
    ox, oy = raster.origin_mm
    padded = np.pad(mask, 1).astype(np.float32)  # contours of a mask touching the border close too
    contours = measure.find_contours(padded, 0.5)  # type: ignore[no-untyped-call]  # skimage: no annotations
    rings = []
    for c in contours:
        if len(c) < 4:
            continue
        xy = np.column_stack([ox + (c[:, 1] - 1) * p, oy + (c[:, 0] - 1) * p])
        poly = Polygon(xy)
        if not poly.is_valid:  # rare self-touching ring: keep its largest clean part
            fixed = poly.buffer(0)
            parts = [g for g in getattr(fixed, "geoms", [fixed]) if isinstance(g, Polygon) and not g.is_empty]
            if not parts:
                continue
            poly = max(parts, key=lambda g: g.area)
        rings.append(Polygon(poly.exterior))
    min_area = max(float(min_ring_area_mm2), 1.5 * p * p)
    rings = [r for r in rings if r.area >= min_area]
    if not rings:
        return MultiPolygon()
    rings.sort(key=lambda r: -r.area)
    probes = shapely.points([np.asarray(r.exterior.coords[0]) for r in rings])
    tree = shapely.STRtree(rings)
    pt_idx, ring_idx = tree.query(probes, predicate="within")
    containers: list[list[int]] = [[] for _ in rings]
    for pi, ri in zip(pt_idx, ring_idx):
        if pi != ri:
            containers[pi].append(int(ri))
    depth = [len(c) for c in containers]
    shells: dict[int, list[Any]] = {}
    for i, d in enumerate(depth):
        if d % 2 == 0:
            shells[i] = []
    for i, d in enumerate(depth):
        if d % 2 == 1:
            # innermost container = the smallest (rings are sorted by decreasing area)
            parent = max(containers[i])
            if parent in shells:
                shells[parent].append(rings[i].exterior.coords)
    polys = [Polygon(rings[i].exterior.coords, holes) for i, holes in shells.items()]
    if simplify_mm > 0:
        polys = [pl.simplify(simplify_mm, preserve_topology=True) for pl in polys]
    polys = [pl for pl in polys if isinstance(pl, Polygon) and not pl.is_empty]
    return MultiPolygon(polys)


def polygons_to_geojson(geom: MultiPolygon, properties: dict[str, Any] | None = None) -> dict[str, Any]:
    """A GeoJSON Feature (frame coordinates, mm) of a (multi)polygon."""
    return {"type": "Feature", "geometry": mapping(geom), "properties": dict(properties or {})}


def ring_counts(geom: MultiPolygon) -> tuple[int, int]:
    """(number of outer boundaries, number of holes) of a MultiPolygon."""
    polys = list(getattr(geom, "geoms", [geom])) if not geom.is_empty else []
    return len(polys), sum(len(pl.interiors) for pl in polys)

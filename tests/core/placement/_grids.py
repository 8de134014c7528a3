"""Test grids built directly as arrays (no geometry pipeline): rectangular plates with round
holes and regions of different surface class / nGOI, and an independent geometric check of a
placement."""

from __future__ import annotations

import numpy as np

from gripdb.core.types import PlacementGrid, RasterFrame


def plate_grid(
    width_mm: float = 400.0,
    height_mm: float = 300.0,
    *,
    pitch_mm: float = 1.0,
    diameter_mm: float = 30.0,
    holes: tuple = (),
    ngoi: float = 0.9,
    regions: tuple = (),
    center_of_mass_xy_mm: tuple[float, float] | None = None,
) -> PlacementGrid:
    """A plate [0, width] × [0, height] mm; ``holes`` = ((cx, cy, r_mm), ...).

    Feasible centres: at least d/2 from the plate edge and from every hole rim (computed
    analytically per pixel centre). ``regions`` = ((x_min_mm, class_code, ngoi), ...): from
    ``x_min_mm`` rightwards the surface has that class and nGOI (later entries override).
    """
    W = int(round(width_mm / pitch_mm)) + 1
    H = int(round(height_mm / pitch_mm)) + 1
    x = np.arange(W) * pitch_mm
    y = np.arange(H) * pitch_mm
    xx, yy = np.meshgrid(x, y)
    r = diameter_mm / 2
    feasible = (xx >= r) & (xx <= width_mm - r) & (yy >= r) & (yy <= height_mm - r)
    material = np.ones((H, W), bool)
    for cx, cy, rh in holes:
        dist = np.hypot(xx - cx, yy - cy)
        feasible &= dist >= rh + r
        material &= dist >= rh
    cls = np.zeros((H, W), np.int8)
    ng = np.full((H, W), float(ngoi))
    for x_min, code, value in regions:
        sel = xx >= x_min
        cls[sel] = code
        ng[sel] = value
    cls[~material] = -1
    ng[~material] = 0.0
    if center_of_mass_xy_mm is None:
        center_of_mass_xy_mm = (width_mm / 2, height_mm / 2)
    frame = RasterFrame(origin_mm=(0.0, 0.0), pitch_mm=pitch_mm, shape=(H, W))
    return PlacementGrid(frame=frame, feasible=feasible, ngoi=ng, surface_class=cls,
                         diameter_mm=diameter_mm, center_of_mass_xy_mm=center_of_mass_xy_mm)


def raster_feasible(grid: PlacementGrid, xy_mm: np.ndarray) -> np.ndarray:
    """(N, 2) -> (N,) bool through the lead's ``RasterFrame.to_index`` plus an explicit
    off-raster test (to_index clips), not through the code under test."""
    xy = np.asarray(xy_mm, float)
    ij = grid.frame.to_index(xy)
    back = grid.frame.to_xy(ij)
    on_raster = np.all(np.abs(back - xy) <= grid.frame.pitch_mm / 2 + 1e-9, axis=-1)
    return on_raster & grid.feasible[ij[:, 0], ij[:, 1]]


def geometric_violations(xy_mm, p_i, r_max, *, width_mm, height_mm, holes, diameter_mm,
                         clearance_mm, pitch_mm) -> list[str]:
    """Independent, analytic check of a placement on a ``plate_grid`` plate: every cup disc on
    the plate and off every hole (tolerance: half a pixel diagonal, the raster's resolution),
    confinement, no overlap. Returns the list of violations (empty = all good)."""
    xy = np.asarray(xy_mm, float)
    tol = pitch_mm * np.sqrt(2) / 2 + 1e-9
    r = diameter_mm / 2
    out = []
    for c, (x, y) in enumerate(xy):
        if not (r - tol <= x <= width_mm - r + tol and r - tol <= y <= height_mm - r + tol):
            out.append(f"cup {c} over the plate edge")
        for cx, cy, rh in holes:
            if np.hypot(x - cx, y - cy) < rh + r - tol:
                out.append(f"cup {c} over a hole")
        if np.hypot(*(xy[c] - p_i[c])) > np.broadcast_to(r_max, (len(xy),))[c] + 1e-6:
            out.append(f"cup {c} beyond r_max")
    for a in range(len(xy)):
        for b in range(a + 1, len(xy)):
            if np.hypot(*(xy[a] - xy[b])) < diameter_mm + clearance_mm - 1e-6:
                out.append(f"cups {a},{b} overlap")
    return out

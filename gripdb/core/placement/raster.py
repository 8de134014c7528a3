"""Vectorised look-ups into a :class:`~gripdb.core.types.PlacementGrid` (docs/model.md §6.5–§6.8).

Every constraint of the placement problem is a raster look-up, so they share one convention:
a frame point ``xy`` (mm) belongs to the pixel whose centre is nearest
(``j = rint((x - x0) / pitch)``, ``i = rint((y - y0) / pitch)``, as
:meth:`RasterFrame.to_index`), and a point whose nearest pixel lies **outside** the raster is
infeasible, has nGOI 0 and surface class -1 (``RasterFrame.to_index`` clips instead, which
would silently let a point far off the part borrow the value of an edge pixel).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from gripdb.core.types import UNGRASPABLE, PlacementGrid, RasterFrame
from gripdb.core.errors import InvalidInput


@dataclass(frozen=True)
class RasterLookup:
    """A placement grid plus the precomputed nearest-feasible-pixel map.

    Attributes
    ----------
    frame : RasterFrame
    feasible : (H, W) bool
    ngoi : (H, W) float
    surface_class : (H, W) int8
    distance_to_feasible_mm : (H, W) float
        Euclidean distance from each pixel centre to the nearest feasible pixel centre, 0 on
        feasible pixels; when no pixel is feasible, the raster's diagonal plus one pitch
        everywhere (longer than any distance on the raster, and finite).
    nearest_feasible_flat : (H, W) int64
        Flat index (``i * W + j``) of that nearest feasible pixel; -1 when none exists.
    """

    frame: RasterFrame
    feasible: npt.NDArray[np.bool_]
    ngoi: npt.NDArray[np.float64]
    surface_class: npt.NDArray[np.int8]
    distance_to_feasible_mm: npt.NDArray[np.float64]
    nearest_feasible_flat: npt.NDArray[np.int64]

    @classmethod
    def from_grid(cls, grid: PlacementGrid) -> "RasterLookup":
        """Validate ``grid`` and build the look-up (one Euclidean distance transform, O(H·W))."""
        shape = tuple(int(s) for s in grid.frame.shape)
        feasible = np.asarray(grid.feasible, dtype=bool)
        ngoi = np.asarray(grid.ngoi, dtype=float)
        surface_class = np.asarray(grid.surface_class, dtype=np.int8)
        for name, arr in (("feasible", feasible), ("ngoi", ngoi), ("surface_class", surface_class)):
            if arr.shape != shape:
                raise InvalidInput(f"placement grid: {name} has shape {arr.shape}, frame says {shape}")
        if not (np.isfinite(grid.frame.pitch_mm) and grid.frame.pitch_mm > 0):
            raise InvalidInput("placement grid: pitch_mm must be a positive number")
        if not np.all(np.isfinite(ngoi)) or np.any(ngoi < 0):
            raise InvalidInput("placement grid: ngoi must be finite and >= 0")
        H, W = shape
        if feasible.any():
            # EDT of the *infeasible* mask measures, for every pixel, the distance to the
            # nearest zero of its input, i.e. to the nearest feasible pixel; the indices give
            # that pixel, so the repair is a table look-up (microseconds for a population).
            dist_px, (ii, jj) = ndimage.distance_transform_edt(~feasible, return_indices=True)
            nearest = (ii.astype(np.int64) * W + jj).astype(np.int64)
            dist_mm = dist_px * float(grid.frame.pitch_mm)
        else:
            # No feasible pixel: a distance longer than any on the raster (its diagonal plus a
            # pixel) rather than inf, so violations stay finite, as ``evaluate`` promises (an
            # inf came out of a property test with a plate a hole left no centre on).
            nearest = np.full(shape, -1, dtype=np.int64)
            dist_mm = np.full(shape, (np.hypot(H, W) + 1.0) * float(grid.frame.pitch_mm))
        return cls(grid.frame, feasible, ngoi, surface_class, dist_mm, nearest)

    # ------------------------------------------------------------------ indexing
    @property
    def pitch_mm(self) -> float:
        return float(self.frame.pitch_mm)

    def pixel_index(self, xy_mm: npt.ArrayLike
                    ) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], npt.NDArray[np.bool_]]:
        """(..., 2) mm -> ``(i, j, inside)``; ``i, j`` (...) int64 clipped to the raster,
        ``inside`` (...) bool, False where the unclipped nearest pixel is off the raster
        (or the point is not finite)."""
        xy = np.asarray(xy_mm, dtype=float)
        x0, y0 = self.frame.origin_mm
        p = self.pitch_mm
        H, W = self.frame.shape
        j = np.rint((xy[..., 0] - x0) / p)
        i = np.rint((xy[..., 1] - y0) / p)
        inside = (i >= 0) & (i < H) & (j >= 0) & (j < W)  # NaN compares False -> outside
        # fmin/fmax skip NaN, so a non-finite point lands on a valid (clipped) pixel instead of
        # an undefined integer; it is flagged outside anyway.
        i = np.fmax(np.fmin(i, H - 1), 0).astype(np.int64)
        j = np.fmax(np.fmin(j, W - 1), 0).astype(np.int64)
        return i, j, inside

    def locate(self, xy_mm: npt.ArrayLike) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.bool_]]:
        """(..., 2) mm -> ``(flat, inside)``: flat index of the (clipped) nearest pixel and
        whether the point is on the raster. The look-ups below and the optimiser's evaluation
        gather everything from this one index."""
        i, j, inside = self.pixel_index(xy_mm)
        return i * self.frame.shape[1] + j, inside

    def flat_to_xy(self, flat: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """(...) flat pixel index -> (..., 2) mm of the pixel centre."""
        W = self.frame.shape[1]
        flat = np.asarray(flat)
        return self.frame.to_xy(np.stack([flat // W, flat % W], axis=-1))

    # ------------------------------------------------------------------ look-ups
    def is_feasible(self, xy_mm: npt.ArrayLike) -> npt.NDArray[np.bool_]:
        """(..., 2) mm -> (...) bool: the point is an admissible cup centre (§6.5)."""
        flat, inside = self.locate(xy_mm)
        return inside & self.feasible.ravel()[flat]

    def ngoi_at(self, xy_mm: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """(..., 2) mm -> (...) float nGOI of the pixel, 0 off the raster."""
        flat, inside = self.locate(xy_mm)
        return np.where(inside, self.ngoi.ravel()[flat], 0.0)

    def surface_class_at(self, xy_mm: npt.ArrayLike) -> npt.NDArray[np.int8]:
        """(..., 2) mm -> (...) int8 surface-class code, -1 (ungraspable) off the raster."""
        flat, inside = self.locate(xy_mm)
        return np.where(inside, self.surface_class.ravel()[flat], UNGRASPABLE).astype(np.int8)

    def area_violation_mm(self, xy_mm: npt.ArrayLike, flat: npt.NDArray[np.int64] | None = None,
                          inside: npt.NDArray[np.bool_] | None = None) -> npt.NDArray[np.float64]:
        """(..., 2) mm -> (...) mm: 0 for a feasible point, else a distance to the feasible set.

        Off the raster: distance to the clipped edge pixel plus that pixel's distance to the
        feasible set (an upper bound, enough to rank infeasible points by how far off they are).
        ``flat, inside`` from :meth:`locate` may be passed to skip recomputing them.
        """
        xy = np.asarray(xy_mm, dtype=float)
        if flat is None or inside is None:
            flat, inside = self.locate(xy)
        dist = self.distance_to_feasible_mm.ravel()[flat]   # 0 on feasible pixels
        if inside.all():
            return dist
        edge = self.flat_to_xy(flat)
        off = np.where(inside, 0.0, np.hypot(xy[..., 0] - edge[..., 0], xy[..., 1] - edge[..., 1]))
        # An off-raster point is infeasible even when its clipped pixel is feasible (dist 0).
        return np.where(inside, dist, dist + np.maximum(off, self.pitch_mm / 2))

    def nearest_feasible_xy(self, xy_mm: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """(..., 2) mm -> (..., 2) mm: the point itself if feasible, else the centre of the
        nearest feasible pixel (of the clipped pixel when off the raster). Unchanged when the
        raster has no feasible pixel at all."""
        xy = np.asarray(xy_mm, dtype=float)
        flat, inside = self.locate(xy)
        ok = inside & self.feasible.ravel()[flat]
        near = self.nearest_feasible_flat.ravel()[flat]
        snapped = np.where((near >= 0)[..., None], self.flat_to_xy(np.maximum(near, 0)), xy)
        return np.where(ok[..., None], xy, snapped)

    def feasible_area_mm2(self) -> float:
        """Area of the feasible centre set (pixel count × pitch²)."""
        return float(self.feasible.sum()) * self.pitch_mm ** 2

    def dilated_feasible_area_mm2(self, radius_mm: float) -> float:
        """Upper bound of the area of the feasible set dilated by ``radius_mm``.

        Disjoint discs of radius ``radius_mm`` centred in the feasible set all lie in this
        dilation, so ``N · π · radius²`` above it proves that N of them cannot fit. A centre may
        sit anywhere in a feasible pixel's square (up to pitch/√2 from its centre), and counting
        pixels discretises the area, so the pixel centres are counted out to ``radius + pitch``:
        generous, so that the check never rejects a problem that has a solution.
        """
        if not self.feasible.any():
            return 0.0
        p = self.pitch_mm
        reach_mm = radius_mm + p
        pad = int(np.ceil(reach_mm / p)) + 1
        padded = np.pad(self.feasible, pad, constant_values=False)
        dist_mm = ndimage.distance_transform_edt(~padded) * p
        return float(np.count_nonzero(dist_mm <= reach_mm)) * p * p

"""Plain data passed between the geometry pipeline and the placement optimiser.

Raster convention (used by every module of the core): a raster ``R`` of shape ``(H, W)`` has
pixel ``R[i, j]`` centred at frame coordinates ``x = origin_mm[0] + j * pitch_mm``,
``y = origin_mm[1] + i * pitch_mm`` (PCA frame of the part, mm, origin at the centre of mass,
z = grip direction).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

#: The surface-class vocabulary of docs/model.md §1, in code order. Code -1 = ungraspable.
SURFACE_CLASSES: tuple[str, ...] = (
    "plane", "gable", "convex_dome", "concave_dome", "convex_arc", "concave_arc",
)
UNGRASPABLE = -1


@dataclass(frozen=True)
class RasterFrame:
    """Where a raster sits in the PCA frame."""

    origin_mm: tuple[float, float]
    pitch_mm: float
    shape: tuple[int, int]

    def to_index(self, xy_mm: npt.ArrayLike) -> npt.NDArray[np.int64]:
        """(..., 2) frame mm -> (..., 2) integer (i, j), nearest pixel, clipped to the raster."""
        xy = np.asarray(xy_mm, dtype=float)
        j = np.rint((xy[..., 0] - self.origin_mm[0]) / self.pitch_mm).astype(np.int64)
        i = np.rint((xy[..., 1] - self.origin_mm[1]) / self.pitch_mm).astype(np.int64)
        # no out=: a single point gives 0-d arrays, which clip cannot write into
        i = np.clip(i, 0, self.shape[0] - 1)
        j = np.clip(j, 0, self.shape[1] - 1)
        return np.stack([i, j], axis=-1)

    def to_xy(self, ij: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """(..., 2) integer (i, j) -> (..., 2) frame mm of the pixel centres."""
        ij = np.asarray(ij)
        x = self.origin_mm[0] + ij[..., 1] * self.pitch_mm
        y = self.origin_mm[1] + ij[..., 0] * self.pitch_mm
        return np.stack([x, y], axis=-1)


@dataclass(frozen=True)
class PlacementGrid:
    """What the placement optimiser needs to know about a part for one cup diameter.

    feasible : (H, W) bool   pixel centre is an admissible cup centre for this diameter:
                             inside the graspable area eroded by d/2 + tolerance (docs/model.md §6.5)
                             AND on a graspable surface class with an nGOI row (nGOI > 0)
    ngoi     : (H, W) float  nGOI of this gripper on the surface class under a cup centred
                             there (0 where ungraspable or no nGOI row exists)
    surface_class : (H, W) int8  code into ``SURFACE_CLASSES``; -1 ungraspable
    """

    frame: RasterFrame
    feasible: npt.NDArray[np.bool_]
    ngoi: npt.NDArray[np.float64]
    surface_class: npt.NDArray[np.int8]
    diameter_mm: float
    center_of_mass_xy_mm: tuple[float, float] = (0.0, 0.0)
    extra: dict[str, Any] = field(default_factory=dict)

"""The part's PCA frame (docs/model.md §6.3).

Origin at the centre of mass, axes the principal axes of the mass distribution, z the axis of
least variance (the sheet normal). Eigenvectors carry no sign, so the signs are fixed by
moments of the part itself, which a rotated and translated copy shares:

* **z**: the part bulges towards +z: the sign that makes E[z·(x² + y²)] < 0 (points far from
  the axis lie lower, as on a dome or arc seen from outside, or a gable's ridge). If that
  moment vanishes (flat or symmetric parts): positive skew, E[z³] > 0.
* **x** (largest variance): positive skew, E[x³] > 0; if it vanishes, E[x·y²] > 0.
* **y** = z × x (right-handed).

Each moment counts as vanishing below 1e-9 of the part's size cubed (numerical noise of a
rotated copy is ~1e-14). Where every rule vanishes (a part symmetric under the flip) the
largest component of the axis, in original coordinates, is made positive: deterministic, but
then a rotated copy may come out mirrored. That only happens when the mirror image is the same
part, so frame-invariant answers (areas, classes, counts) do not change.

The grip frame: for grip side ``-z`` the frame is turned 180° about x, axes (x, −y, −z), so
z always points from the part towards the gripper and stays right-handed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import numpy.typing as npt

from gripdb.core.geometry.mass import third_moment

_VANISH = 1e-9


@dataclass(frozen=True, eq=False)
class Frame:
    """A right-handed orthonormal frame in original coordinates.

    origin_mm : (3,) float   frame origin (the centre of mass) in original coordinates
    axes : (3, 3) float      rows = the frame's x, y, z unit vectors in original coordinates
    """

    origin_mm: npt.NDArray[np.float64]
    axes: npt.NDArray[np.float64]

    def to_frame(self, points_mm: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """(..., 3) original -> (..., 3) frame coordinates: R (p - o)."""
        frame_mm: npt.NDArray[np.float64] = (np.asarray(points_mm, dtype=float) - self.origin_mm) @ self.axes.T
        return frame_mm

    def to_original(self, points_frame_mm: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """(..., 3) frame -> (..., 3) original coordinates: o + Rᵀ q."""
        original_mm: npt.NDArray[np.float64] = np.asarray(points_frame_mm, dtype=float) @ self.axes + self.origin_mm
        return original_mm

    def vectors_to_original(self, vectors: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """(..., 3) frame directions -> original directions (no translation)."""
        directions: npt.NDArray[np.float64] = np.asarray(vectors, dtype=float) @ self.axes
        return directions

    def flipped(self) -> "Frame":
        """The same origin turned 180° about x: axes (x, −y, −z) (grip side −z)."""
        return Frame(self.origin_mm.copy(), self.axes * np.array([[1.0], [-1.0], [-1.0]]))


def principal_axes(covariance: npt.ArrayLike) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Eigen-decomposition ordered by decreasing variance.

    Returns (variances (3,), axes (3, 3) rows e1, e2, e3 with e3 the least variance), signs
    not yet fixed.
    """
    values, vectors = np.linalg.eigh(np.asarray(covariance, dtype=float))
    order = np.argsort(values)[::-1]
    return values[order], vectors[:, order].T.copy()


def fix_signs(axes: npt.NDArray[np.float64], moment: Callable[[int, int, int], float], size_mm: float
              ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Apply the sign rules of the module docstring.

    axes : (3, 3) rows e1, e2, e3 (any signs); ``moment(i, j, k)`` returns the mean of the
    product of the centred coordinates along ``axes[i]``, ``axes[j]``, ``axes[k]``.
    Returns (fixed axes (3, 3), signs (3,) with fixed = signs[:, None] * axes).
    """
    tol = _VANISH * max(size_mm, 1e-300) ** 3

    def decide(candidates: list[float], axis: npt.NDArray[np.float64]) -> float:
        for value in candidates:
            if abs(value) > tol:
                return 1.0 if value > 0 else -1.0
        k = int(np.argmax(np.abs(axis)))
        return 1.0 if axis[k] > 0 else -1.0

    # z: -E[z (x² + y²)] > 0, else E[z³] > 0
    s3 = decide([-(moment(2, 0, 0) + moment(2, 1, 1)), moment(2, 2, 2)], axes[2])
    # x: E[x³] > 0, else E[x y²] > 0
    s1 = decide([moment(0, 0, 0), moment(0, 1, 1)], axes[0])
    e1, e3 = s1 * axes[0], s3 * axes[2]
    e2 = np.cross(e3, e1)
    e2 /= np.linalg.norm(e2)
    s2 = 1.0 if float(e2 @ axes[1]) > 0 else -1.0
    return np.stack([e1, e2, e3]), np.array([s1, s2, s3])


def pca_frame_from_triangles(tri: npt.NDArray[np.float64], areas: npt.NDArray[np.float64],
                             centroid: npt.NDArray[np.float64], covariance: npt.NDArray[np.float64],
                             origin_mm: npt.ArrayLike | None = None
                             ) -> tuple[Frame, npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """PCA frame of a uniform-thickness sheet given as triangles (docs/model.md §6.3).

    tri (F, 3, 3) mm, areas (F,), centroid (3,), covariance (3, 3) from
    :func:`~gripdb.core.geometry.mass.surface_moments`. The sign moments are exact triangle
    integrals. ``origin_mm`` overrides the origin (caller's centre of mass).
    Returns (frame, variances (3,) mm² in decreasing order, the triangles in frame coordinates
    (F, 3, 3): the projection the moments need is the one the rasteriser needs).
    """
    variances, axes = principal_axes(covariance)
    q = (tri - centroid) @ axes.T                       # (F, 3, 3) coordinates along e1, e2, e3
    w = areas / areas.sum()
    coords = [np.ascontiguousarray(q[..., i]) for i in range(3)]   # (F, 3) each, contiguous

    def moment(i: int, j: int, k: int) -> float:
        return third_moment(coords[i], coords[j], coords[k], w)

    axes, signs = fix_signs(axes, moment, float(np.sqrt(max(variances[0], 0.0))))
    q *= signs
    origin = centroid if origin_mm is None else np.asarray(origin_mm, dtype=float)
    shift = (centroid - origin) @ axes.T
    if np.any(shift != 0):
        q += shift
    return Frame(np.asarray(origin, dtype=float).copy(), axes), variances, q


def pca_frame_from_points(points: npt.NDArray[np.float64], origin_mm: npt.ArrayLike | None = None
                          ) -> tuple[Frame, npt.NDArray[np.float64]]:
    """PCA frame of equal-mass points (the paper's vertex model): (K, 3) mm.
    Returns (frame, variances (3,) mm² in decreasing order)."""
    centroid = points.mean(axis=0)
    rel = points - centroid
    cov = rel.T @ rel / len(points)
    variances, axes = principal_axes(cov)
    q = rel @ axes.T

    def moment(i: int, j: int, k: int) -> float:
        return float(np.mean(q[:, i] * q[:, j] * q[:, k]))

    axes, _ = fix_signs(axes, moment, float(np.sqrt(max(variances[0], 0.0))))
    origin = centroid if origin_mm is None else np.asarray(origin_mm, dtype=float)
    return Frame(np.asarray(origin, dtype=float).copy(), axes), variances

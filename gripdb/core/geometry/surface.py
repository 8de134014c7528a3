"""What a cup can touch, seen from one grip side (docs/model.md §6.4–§6.5).

From the z-buffer of one side: the height map, per-pixel normals (of the face hit at the pixel
centre, smoothed against scan noise), then the exclusions of the graspable area:

* uncovered pixels (outside the outline, holes),
* tilt: normal more than ``tilt_limit_deg`` from the grip direction (steep flanks),
* steps: a height jump between 4-neighbours that the surface slope does not explain (walls),
* sharp creases: lines across which the normal turns by more than the gable range (or a
  valley in the gable range, unless ``valley_is_gable``).

Crease detection compares the normals at ±``crease_probe_mm`` across every pixel in 4
directions; the band where the turn reaches the gable range is thinned to a one-pixel line
(skimage ``skeletonize``). Gable-range ridges stay graspable and are kept as ``gable_line``
for the classifier (§6.6).

The boundary distance of every pixel, ``edt(graspable) · pitch − pitch / 2`` (the boundary
lies half a pixel beyond the last graspable pixel centre; for the outline and holes computed on
a supersampled coverage raster, see :func:`edge_distance`), gives the graspable area
(``>= edge_margin_mm``) and the feasible centres of any diameter
(``>= edge_margin_mm + d/2 + tolerance_zone_mm``) with one distance transform.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TypeVar

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from gripdb.core.geometry.params import GeometryParams
from gripdb.core.geometry.raster import ZBuffer
from gripdb.core.types import RasterFrame

#: reason codes of :attr:`SideView.exclusion`
GRASPABLE, UNCOVERED, TILTED, STEP, SHARP_CREASE = 0, 1, 2, 3, 4
_TIE_MM = 1e-4
EXCLUSION_NAMES = {GRASPABLE: "graspable", UNCOVERED: "uncovered", TILTED: "tilted",
                   STEP: "step", SHARP_CREASE: "sharp_crease"}
_ScalarT = TypeVar("_ScalarT", bound=np.generic)


@dataclass(frozen=True, eq=False)
class SideView:
    """The part seen from one grip side, in the grip frame (z towards the gripper).

    raster : RasterFrame
    height_mm : (H, W) float32     surface height (towards the gripper), NaN where uncovered
    normal : (H, W, 3) float32     unit surface normal pointing towards the gripper (frame), 0 uncovered
    exclusion : (H, W) uint8       0 graspable before the margin, else the reason code
                                   (1 uncovered, 2 tilted, 3 step, 4 sharp crease)
    boundary_distance_mm : (H, W) float32   distance of the pixel centre to the nearest
                                   boundary of the graspable surface, 0 outside it
    gable_line : (H, W) bool       one-pixel crease lines of the gable range (ridges)
    crease_angle_deg : float       largest normal turn found on a gable line (0 when none)
    """

    raster: RasterFrame
    height_mm: npt.NDArray[np.float32]
    normal: npt.NDArray[np.float32]
    exclusion: npt.NDArray[np.uint8]
    boundary_distance_mm: npt.NDArray[np.float32]
    gable_line: npt.NDArray[np.bool_]
    crease_angle_deg: float

    @property
    def covered(self) -> npt.NDArray[np.bool_]:
        covered: npt.NDArray[np.bool_] = self.exclusion != UNCOVERED
        return covered

    def graspable(self, edge_margin_mm: float) -> npt.NDArray[np.bool_]:
        """(H, W) bool graspable area: more than ``edge_margin_mm`` from every boundary."""
        return self.within(edge_margin_mm)

    def feasible(self, clearance_mm: float) -> npt.NDArray[np.bool_]:
        """(H, W) bool centres whose disc of radius ``clearance_mm`` (= margin + d/2 + tol)
        lies in the graspable surface."""
        return self.within(clearance_mm)

    def within(self, clearance_mm: float) -> npt.NDArray[np.bool_]:
        """(H, W) bool pixels farther than ``clearance_mm`` from every boundary.

        Ties go out: a boundary along a raster axis gives distances on a half-pixel grid, so a
        clearance of an odd number of half pixels (5 mm at 2 mm pitch) is met exactly by a whole
        row of pixels whose true distance is half a pixel either side; admitting them would
        claim half a pixel along the whole edge that may not be there."""
        far: npt.NDArray[np.bool_] = self.boundary_distance_mm > clearance_mm + _TIE_MM
        return far


def side_view(zbuf: ZBuffer, face_normals: npt.NDArray[np.float64], raster: RasterFrame, side: str,
              params: GeometryParams, edge_distance_mm: npt.NDArray[np.float64] | None = None) -> SideView:
    """Build the :class:`SideView` of grip side ``"+z"`` or ``"-z"`` (docs/model.md §6.4–§6.5).

    zbuf : the two-sided z-buffer in the PCA frame; face_normals : (F, 3) unit face normals in
    the PCA frame (any winding); raster : the PCA-frame raster of ``zbuf``. For ``-z`` the
    result is expressed in the flipped frame (x, −y, −z): rows reversed, origin moved.
    edge_distance_mm : (H, W) distance of each pixel centre to the outline/holes, PCA-frame
    orientation, from a supersampled coverage (:func:`edge_distance`); None: from this raster.
    """
    if side == "+z":
        z = zbuf.z_top
        face = zbuf.face_top
        frame = raster
        n = face_normals[np.maximum(face, 0)]
        n = n * np.where(n[..., 2:3] < 0, -1.0, 1.0)           # towards +z
    else:
        z = -zbuf.z_bottom[::-1]
        face = zbuf.face_bottom[::-1]
        h, _ = raster.shape
        frame = RasterFrame(origin_mm=(raster.origin_mm[0], -(raster.origin_mm[1] + (h - 1) * raster.pitch_mm)),
                            pitch_mm=raster.pitch_mm, shape=raster.shape)
        n = face_normals[np.maximum(face, 0)]
        n = n * np.where(n[..., 2:3] > 0, -1.0, 1.0)           # towards -z in the PCA frame
        n = n * np.array([1.0, -1.0, -1.0])                     # into the flipped frame
    covered = face >= 0
    n = np.where(covered[..., None], n, 0.0)
    p = frame.pitch_mm

    # --- normals: normalised Gaussian smoothing over covered pixels only
    sigma_px = params.normal_smoothing_mm / p
    if sigma_px >= 0.3:
        wgt = ndimage.gaussian_filter(covered.astype(np.float64), sigma_px, mode="constant")
        n = np.stack([ndimage.gaussian_filter(n[..., k], sigma_px, mode="constant") for k in range(3)], axis=-1)
        with np.errstate(invalid="ignore", divide="ignore"):
            n = n / np.where(wgt > 0, wgt, 1.0)[..., None]
        norm = np.linalg.norm(n, axis=-1, keepdims=True)
        n = np.where(covered[..., None] & (norm > 0), n / np.where(norm > 0, norm, 1.0), 0.0)

    tilt_ok = n[..., 2] >= np.cos(np.radians(params.tilt_limit_deg))

    # --- steps: a neighbour height jump the surface slope does not explain. The slope at each
    # pixel comes from its normal (dh/dx = -n_x / n_z); walls parallel to z are never hit by a
    # pixel-centre ray, so a wall shows up as a jump between two gently sloped pixels.
    nz = np.maximum(n[..., 2], 0.05)
    slope = (-n[..., 0] / nz, -n[..., 1] / nz)              # dh/dx, dh/dy
    step = np.zeros_like(covered)
    for axis, sl in ((1, slope[0]), (0, slope[1])):
        a_list = [slice(None), slice(None)]
        b_list = [slice(None), slice(None)]
        a_list[axis] = slice(1, None)
        b_list[axis] = slice(None, -1)
        a, b = tuple(a_list), tuple(b_list)
        both = covered[a] & covered[b]
        predicted = 0.5 * (sl[a] + sl[b]) * p
        jump = both & (np.abs(np.where(both, z[a] - z[b] - predicted, 0.0)) > params.step_tolerance_mm)
        step[a] |= jump
        step[b] |= jump

    # --- creases
    angle, ridge = _crease_angle(n, z, covered, p, params.crease_probe_mm)
    lo, hi = params.gable_range_deg
    band = covered & (angle >= lo)
    if band.any():
        from skimage.morphology import skeletonize

        line = skeletonize(band)  # type: ignore[no-untyped-call]  # skimage carries no annotations
    else:
        line = band
    gable_kind = ridge | params.valley_is_gable
    gable_line = line & (angle <= hi) & gable_kind
    sharp_line = line & ~gable_line
    # a gable is two graspable flanks meeting: a 'ridge' whose probes reach a step or a steep
    # flank is the edge of that wall (already excluded), not a gable a cup could straddle
    walls = step | ~tilt_ok
    if gable_line.any() and walls.any():
        k = max(1, int(round(params.crease_probe_mm / p)))
        near_wall = ndimage.binary_dilation(walls & covered, structure=np.ones((3, 3), bool), iterations=k)
        gable_line &= ~near_wall
    crease_deg = float(angle[gable_line].max()) if gable_line.any() else 0.0

    exclusion = np.full(covered.shape, GRASPABLE, dtype=np.uint8)
    exclusion[~tilt_ok] = TILTED
    exclusion[step] = STEP
    exclusion[sharp_line] = SHARP_CREASE
    exclusion[~covered] = UNCOVERED
    base = exclusion == GRASPABLE
    if edge_distance_mm is None:
        dist = ndimage.distance_transform_edt(base) * p - 0.5 * p
    else:
        edge = edge_distance_mm if side == "+z" else edge_distance_mm[::-1]
        inner = covered & ~base                 # tilted, steps, sharp creases
        if inner.any():
            dist = np.minimum(edge, ndimage.distance_transform_edt(~inner) * p - 0.5 * p)
        else:
            dist = edge
    bd = np.where(base, np.maximum(dist, 0.0), 0.0).astype(np.float32)

    height = np.where(covered, z, np.nan).astype(np.float32)
    return SideView(frame, height, n.astype(np.float32), exclusion, bd, gable_line, crease_deg)


def edge_distance(tri: npt.NDArray[np.float64], raster: RasterFrame, factor: int) -> npt.NDArray[np.float64]:
    """(H, W) float distance (mm) of each pixel centre of ``raster`` to the part's projected
    outline and holes, resolved on a raster ``factor`` × finer (coverage only).

    The boundary distance of a raster is quantised to whole pixels: along an edge parallel to
    a raster axis every pixel of a row gets the same value, half a pixel off the truth either
    way, and a margin of an odd number of half pixels ties with the whole row. Coverage at
    pitch/factor shrinks that to pitch/(2·factor). 0 outside the part.
    """
    from gripdb.core.geometry.raster import coverage, supersampled

    fine = supersampled(raster, factor)
    cov = coverage(tri, fine)
    pf = fine.pitch_mm
    d = ndimage.distance_transform_edt(cov) * pf - 0.5 * pf
    return np.where(cov, np.maximum(d, 0.0), 0.0)[::factor, ::factor]


def _shift(a: npt.NDArray[_ScalarT], di: int, dj: int, fill: float | bool) -> npt.NDArray[_ScalarT]:
    """b[i, j] = a[i + di, j + dj], ``fill`` where that falls off the raster."""
    out = np.full_like(a, fill)
    h, w = a.shape[:2]
    src_i = slice(max(di, 0), h + min(di, 0))
    dst_i = slice(max(-di, 0), h + min(-di, 0))
    src_j = slice(max(dj, 0), w + min(dj, 0))
    dst_j = slice(max(-dj, 0), w + min(-dj, 0))
    out[dst_i, dst_j] = a[src_i, src_j]
    return out


def _crease_angle(n: npt.NDArray[np.float64], z: npt.NDArray[np.float64], covered: npt.NDArray[np.bool_], pitch: float,
                  probe_mm: float
                  ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_]]:
    """Largest normal turn (degrees) across each pixel and whether it is a ridge.

    For 4 directions o (x, y, both diagonals), at distance ≈ ``probe_mm``: the angle between
    n(p + o) and n(p − o); the ridge flag is h(p + o) + h(p − o) − 2 h(p) < 0 (the surface
    bends away from the gripper) in the direction of the largest turn.
    """
    k = max(1, int(round(probe_mm / pitch)))
    kd = max(1, int(round(probe_mm / pitch / np.sqrt(2.0))))
    zf = np.where(covered, z, 0.0)
    best = np.zeros(covered.shape)
    ridge = np.zeros(covered.shape, dtype=bool)
    for di, dj in ((0, k), (k, 0), (kd, kd), (kd, -kd)):
        n_plus = _shift(n, di, dj, 0.0)
        n_minus = _shift(n, -di, -dj, 0.0)
        ok = covered & _shift(covered, di, dj, False) & _shift(covered, -di, -dj, False)
        cos = np.clip((n_plus * n_minus).sum(-1), -1.0, 1.0)
        ang = np.where(ok, np.degrees(np.arccos(cos)), 0.0)
        second = _shift(zf, di, dj, 0.0) + _shift(zf, -di, -dj, 0.0) - 2.0 * zf
        better = ang > best
        best = np.where(better, ang, best)
        ridge = np.where(better, second < 0, ridge)
    return best, ridge

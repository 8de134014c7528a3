"""Surface class under a cup footprint (docs/model.md §6.6).

At every pixel c a quadric h = a s² + b s t + c t² + d s + e t + f (s, t = offsets / r) is fitted
by least squares to the height map over the footprint disc of radius r = d/2, using only
pixels that carry surface. The normal equations are sums over the disc of monomials times the
mask (and times h, h²): correlations of three images with 22 monomial-weighted disc kernels,
done by FFT, so a whole raster costs milliseconds at any radius (docs/engineering.md; trimesh's
curvature measures loop in Python per point).

Principal curvatures from the shape operator of the fitted surface at the centre, signed
positive when the surface is convex as seen from the gripper (it bulges towards +z). Then:

* both |κ| <= threshold                         -> ``plane``
* one above                                     -> ``convex_arc`` / ``concave_arc`` (its sign)
* both above, same sign                         -> ``convex_dome`` / ``concave_dome``
* both above, opposite signs (saddle)           -> -1
* fit residual (RMS) above ``fit_residual_max_mm`` or too little footprint coverage -> -1
* a gable crease line within ``gable_reach · r`` of the centre -> ``gable`` (overrides the fit,
  whose residual across a crease is large by nature)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy import fft as sfft
from scipy import ndimage

from gripdb.core.geometry.params import GeometryParams
from gripdb.core.types import SURFACE_CLASSES, UNGRASPABLE

CLASS_CODE = {name: k for k, name in enumerate(SURFACE_CLASSES)}

# exponents (of s, t) of the fitted basis a s², b s t, c t², d s, e t, f
_BASIS = ((2, 0), (1, 1), (0, 2), (1, 0), (0, 1), (0, 0))
_MONO4 = tuple((i, k - i) for k in range(5) for i in range(k, -1, -1))       # 15 monomials, degree <= 4


@dataclass(frozen=True, eq=False)
class QuadricFit:
    """Per-pixel quadric fit over a disc footprint (arrays (H, W), NaN where not fitted).

    hxx, hxy, hyy : second derivatives of the fitted height at the centre (1/mm)
    hx, hy        : slopes at the centre
    rms_mm        : RMS residual over the footprint's surface pixels
    coverage      : share of the footprint's pixels that carry surface (0..1)
    """

    hxx: npt.NDArray[np.float64]
    hxy: npt.NDArray[np.float64]
    hyy: npt.NDArray[np.float64]
    hx: npt.NDArray[np.float64]
    hy: npt.NDArray[np.float64]
    rms_mm: npt.NDArray[np.float64]
    coverage: npt.NDArray[np.float64]

    def principal_curvatures(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(κ1, κ2), κ1 >= κ2, 1/mm, positive = convex as seen from the gripper.

        Eigenvalues of the shape operator I⁻¹·II of the graph h(x, y): exact for a tilted
        patch, not just the Hessian.
        """
        hx, hy = self.hx, self.hy
        w2 = 1.0 + hx * hx + hy * hy
        wn = np.sqrt(w2)
        # I = [[1+hx², hx hy], [hx hy, 1+hy²]], det I = w2; I⁻¹ = adj(I) / w2
        e, f_, g = self.hxx / wn, self.hxy / wn, self.hyy / wn
        s11 = ((1 + hy * hy) * e - hx * hy * f_) / w2
        s12 = ((1 + hy * hy) * f_ - hx * hy * g) / w2
        s21 = (-hx * hy * e + (1 + hx * hx) * f_) / w2
        s22 = (-hx * hy * f_ + (1 + hx * hx) * g) / w2
        tr = s11 + s22
        det = s11 * s22 - s12 * s21
        disc = np.sqrt(np.maximum(0.25 * tr * tr - det, 0.0))
        k_a, k_b = 0.5 * tr + disc, 0.5 * tr - disc
        # convex seen from +z = the height has a maximum = negative second derivatives
        return -k_b, -k_a


def fit_quadric(height_mm: npt.NDArray[np.floating[Any]], valid: npt.NDArray[np.bool_], pitch_mm: float,
                radius_mm: float, where: npt.NDArray[np.bool_] | None = None) -> QuadricFit:
    """Least-squares quadric over the disc of ``radius_mm`` around every pixel (docs/model.md §6.6).

    height_mm : (H, W) heights (NaN allowed where ``valid`` is False); valid : (H, W) bool;
    where : (H, W) bool pixels to solve at (default every valid pixel). The 22 correlations
    run on the whole raster by FFT; the 6×6 solves only at ``where``.
    """
    h_img = np.where(valid, np.nan_to_num(height_mm.astype(np.float64)), 0.0)
    wmask = valid.astype(np.float64)
    ref = float(h_img[valid].mean()) if valid.any() else 0.0
    h_img = np.where(valid, h_img - ref, 0.0)          # centred: less cancellation in Σh²
    shape = valid.shape
    r_px = max(float(radius_mm) / float(pitch_mm), 1.0)
    rk = int(np.floor(r_px))
    # n_disc: the whole footprint's pixel count (coverage is the share of it on the surface),
    # counted row by row: the disc itself may be far larger than the raster
    rows = np.arange(-rk, rk + 1, dtype=np.float64)
    n_disc = float((2 * np.floor(np.sqrt(np.maximum(r_px * r_px + 1e-9 - rows * rows, 0.0))) + 1).sum())
    # The kernels are cropped to the offsets that can reach a raster pixel from one (|Δi| < H,
    # |Δj| < W): the correlations are unchanged, and a footprint far larger than the part (a
    # 2 m cup on a 0.25 mm raster: a 16 000² kernel) no longer allocates gigabytes per kernel.
    rk_i, rk_j = min(rk, shape[0] - 1), min(rk, shape[1] - 1)
    di, dj = np.mgrid[-rk_i:rk_i + 1, -rk_j:rk_j + 1].astype(np.float64)
    disc = (di * di + dj * dj) <= r_px * r_px + 1e-9
    s = dj / r_px                                       # x offset / r
    t = di / r_px                                       # y offset / r

    if where is None:
        where = valid
    out = {k: np.full(shape, np.nan) for k in ("hxx", "hxy", "hyy", "hx", "hy", "rms_mm")}
    coverage = np.zeros(shape)
    if not where.any():
        return QuadricFit(coverage=coverage, **out)

    def kernel(m: tuple[int, int]) -> npt.NDArray[np.float64]:
        """The disc kernel of monomial s^m0 t^m1, built when used (one at a time in memory)."""
        return np.where(disc, s ** m[0] * t ** m[1], 0.0)

    fft_shape = [sfft.next_fast_len(shape[0] + 2 * rk_i, real=True),
                 sfft.next_fast_len(shape[1] + 2 * rk_j, real=True)]

    def spectrum(img: npt.NDArray[np.float64]) -> npt.NDArray[np.complex128]:
        spec: npt.NDArray[np.complex128] = sfft.rfft2(img, s=fft_shape)
        return spec

    def correlate(img_spec: npt.NDArray[np.complex128], m: tuple[int, int]) -> npt.NDArray[np.float64]:
        full: npt.NDArray[np.float64] = sfft.irfft2(img_spec * spectrum(kernel(m)[::-1, ::-1]), s=fft_shape)
        return full[rk_i:rk_i + shape[0], rk_j:rk_j + shape[1]][where]

    W_spec = spectrum(wmask)
    H_spec = spectrum(wmask * h_img)
    moments = {m: correlate(W_spec, m) for m in _MONO4}
    rhs = np.stack([correlate(H_spec, b) for b in _BASIS], axis=-1)
    hh = correlate(spectrum(wmask * h_img * h_img), (0, 0))

    n = len(hh)
    count = moments[(0, 0)]
    cov = np.clip(count / n_disc, 0.0, 1.0)
    theta = np.empty((n, 6))
    chunk = 65536                                       # bounds the (n, 6, 6) normal matrices' memory
    for lo in range(0, n, chunk):
        hi = min(n, lo + chunk)
        A = np.empty((hi - lo, 6, 6))
        for a_i, (pa, qa) in enumerate(_BASIS):
            for b_i, (pb, qb) in enumerate(_BASIS):
                A[:, a_i, b_i] = moments[(pa + pb, qa + qb)][lo:hi]
        # a whisper of ridge regularisation keeps half-empty footprints solvable (their
        # coverage rules them out anyway)
        A += (1e-9 * np.maximum(count[lo:hi], 1.0))[:, None, None] * np.eye(6)
        theta[lo:hi] = np.linalg.solve(A, rhs[lo:hi, :, None])[..., 0]
    rss = hh - np.einsum("nk,nk->n", theta, rhs)
    rms = np.sqrt(np.maximum(rss, 0.0) / np.maximum(count, 1.0))

    r_mm = r_px * float(pitch_mm)
    vals = {
        "hxx": 2.0 * theta[:, 0] / r_mm**2,
        "hxy": theta[:, 1] / r_mm**2,
        "hyy": 2.0 * theta[:, 2] / r_mm**2,
        "hx": theta[:, 3] / r_mm,
        "hy": theta[:, 4] / r_mm,
        "rms_mm": rms,
    }
    for k, v in vals.items():
        out[k][where] = v
    coverage[where] = cov
    return QuadricFit(coverage=coverage, **out)


def classify_surface(height_mm: npt.NDArray[np.floating[Any]], valid: npt.NDArray[np.bool_],
                     gable_line: npt.NDArray[np.bool_], pitch_mm: float, diameter_mm: float, params: GeometryParams,
                     where: npt.NDArray[np.bool_] | None = None
                     ) -> npt.NDArray[np.int8]:
    """(H, W) int8 surface-class code (index into ``SURFACE_CLASSES``, -1 ungraspable) of a cup of
    ``diameter_mm`` centred at each pixel of ``where`` (-1 elsewhere). docs/model.md §6.6."""
    radius = 0.5 * float(diameter_mm)
    if where is None:
        where = valid
    where = where & valid
    out = np.full(valid.shape, UNGRASPABLE, dtype=np.int8)
    if not where.any():
        return out
    fit = fit_quadric(height_mm, valid, pitch_mm, radius, where=where)
    k1, k2 = fit.principal_curvatures()
    kt = params.curvature_threshold_per_mm
    c1 = np.abs(k1) > kt
    c2 = np.abs(k2) > kt
    ok = where & (fit.coverage >= params.min_footprint_coverage) & (fit.rms_mm <= params.fit_residual_max_mm)
    cls = np.full(valid.shape, UNGRASPABLE, dtype=np.int8)
    cls[ok & ~c1 & ~c2] = CLASS_CODE["plane"]
    one = ok & (c1 ^ c2)
    curved_k = np.where(c1, k1, k2)                       # the curved one, when only one is
    cls[one & (curved_k > 0)] = CLASS_CODE["convex_arc"]
    cls[one & (curved_k < 0)] = CLASS_CODE["concave_arc"]
    both = ok & c1 & c2
    cls[both & (k1 > 0) & (k2 > 0)] = CLASS_CODE["convex_dome"]
    cls[both & (k1 < 0) & (k2 < 0)] = CLASS_CODE["concave_dome"]
    # saddles (opposite signs) stay -1
    if gable_line.any():
        dist = ndimage.distance_transform_edt(~gable_line) * float(pitch_mm)
        cls[where & (dist <= params.gable_reach * radius)] = CLASS_CODE["gable"]
    out[where] = cls[where]
    return out

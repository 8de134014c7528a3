"""Projection of the part into height maps (docs/model.md §6.4).

A z-buffer of the triangles sampled at the pixel centres, vectorised numpy: every pixel centre
inside a triangle's projection is a candidate (pixel, z, face); the top of each pixel's
candidates is what a cup approaching from +z touches, the bottom what one from −z touches.
That is ray casting along z at every pixel centre, done in one pass for both sides. Memory is
bounded by processing the faces in chunks of at most ``chunk_candidates`` candidate pixels.
trimesh's ``projected()`` is not used (slow and wrong on scans, docs/engineering.md).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gripdb.core.types import RasterFrame

PAD_PX = 2  # empty pixels kept around the part so every contour closes and edges are boundaries
#: pixel centres sit at (k + LATTICE_OFFSET) · pitch from the frame origin. CAD parts are
#: dimensioned in round millimetres about a symmetric centre; a lattice through the origin would
#: put pixel centres exactly on their edges, where coverage is a coin toss (all of an edge's
#: pixels in, or all out: a bias of half a pixel along the whole edge). An irrational fraction
#: keeps round-number edges off the pixel centres for every pitch.
LATTICE_OFFSET = (2.0**0.5 - 1.0) / 2.0        # ≈ 0.207


def choose_raster(xy_min: npt.NDArray[np.float64], xy_max: npt.NDArray[np.float64], pitch_mm: float, max_pixels: int,
                  pad_px: int = PAD_PX) -> RasterFrame:
    """Raster covering the box [xy_min, xy_max] (frame mm) at ``pitch_mm`` or coarser.

    The pitch is raised (to 3 significant digits, upwards) until H·W <= ``max_pixels``. Pixel
    centres sit at (k + :data:`LATTICE_OFFSET`) · pitch.
    """
    pitch = float(pitch_mm)
    span = np.maximum(np.asarray(xy_max, float) - np.asarray(xy_min, float), 0.0)

    def first_last(lo: float, hi: float, p: float) -> tuple[int, int]:
        off = LATTICE_OFFSET * p
        return math.floor((lo - off) / p), math.floor((hi - off) / p) + 1

    for _ in range(64):
        kx0, kx1 = first_last(xy_min[0], xy_max[0], pitch)
        ky0, ky1 = first_last(xy_min[1], xy_max[1], pitch)
        w = kx1 - kx0 + 1 + 2 * pad_px
        h = ky1 - ky0 + 1 + 2 * pad_px
        if h * w <= max_pixels:
            break
        need = math.sqrt(float(span[0] + 2 * pad_px * pitch) * float(span[1] + 2 * pad_px * pitch) / max_pixels)
        pitch = _round_up(max(need, pitch * 1.01))
    off = LATTICE_OFFSET * pitch
    ox = (kx0 - pad_px) * pitch + off
    oy = (ky0 - pad_px) * pitch + off
    return RasterFrame(origin_mm=(float(ox), float(oy)), pitch_mm=pitch, shape=(h, w))


def _round_up(x: float) -> float:
    e = math.floor(math.log10(x)) - 2
    return math.ceil(x / 10.0**e) * 10.0**e


@dataclass(frozen=True)
class ZBuffer:
    """Both sides of a z-buffer over one raster (frame coordinates).

    z_top, z_bottom : (H, W) float64   highest / lowest surface z at each pixel centre, NaN if none
    face_top, face_bottom : (H, W) int64  the face hit there, -1 if none
    """

    z_top: npt.NDArray[np.float64]
    face_top: npt.NDArray[np.int64]
    z_bottom: npt.NDArray[np.float64]
    face_bottom: npt.NDArray[np.int64]

    @property
    def covered(self) -> npt.NDArray[np.bool_]:
        return self.face_top >= 0


def zbuffer(tri: npt.NDArray[np.float64], raster: RasterFrame, chunk_candidates: int = 1 << 20) -> ZBuffer:
    """Rasterise triangles (frame mm) by sampling at pixel centres.

    tri : (F, 3, 3) float64 corners in the frame; raster : the pixel grid.
    A pixel centre belongs to a triangle when its barycentric coordinates are all
    >= -1e-9 (shared edges are claimed by both sides, so no cracks). Triangles seen edge-on
    (zero projected area) are skipped: walls parallel to z appear as height steps.
    """
    h, w = raster.shape
    out_idx: list[npt.NDArray[np.int64]] = []
    out_z: list[npt.NDArray[np.float64]] = []
    out_f: list[npt.NDArray[np.int64]] = []
    for idx, z, f in _iter_candidates(tri, raster, chunk_candidates):
        out_idx.append(idx)
        out_z.append(z)
        out_f.append(f)
    z_top = np.full((h, w), np.nan)
    z_bot = np.full((h, w), np.nan)
    f_top = np.full((h, w), -1, dtype=np.int64)
    f_bot = np.full((h, w), -1, dtype=np.int64)
    if out_idx:
        idx = np.concatenate(out_idx)
        z = np.concatenate(out_z)
        f = np.concatenate(out_f)
        if len(idx):
            order = np.lexsort((z, idx))          # by pixel, then by height
            idx_s = idx[order]
            first = np.r_[0, np.flatnonzero(np.diff(idx_s)) + 1]
            last = np.r_[first[1:] - 1, len(idx_s) - 1]
            pix = idx_s[first]
            top, bot = order[last], order[first]
            z_top.ravel()[pix] = z[top]
            f_top.ravel()[pix] = f[top]
            z_bot.ravel()[pix] = z[bot]
            f_bot.ravel()[pix] = f[bot]
    return ZBuffer(z_top, f_top, z_bot, f_bot)


def coverage(tri: npt.NDArray[np.float64], raster: RasterFrame, chunk_candidates: int = 1 << 20
             ) -> npt.NDArray[np.bool_]:
    """(H, W) bool: pixel centres inside some triangle's projection (same test as :func:`zbuffer`)."""
    mask = np.zeros(raster.shape, dtype=bool)
    flat = mask.ravel()
    for idx, _, _ in _iter_candidates(tri, raster, chunk_candidates):
        flat[idx] = True
    return mask


def supersampled(raster: RasterFrame, factor: int) -> RasterFrame:
    """The raster at ``factor`` × the resolution whose every ``factor``-th pixel centre, in both
    directions, is a pixel centre of ``raster``: fine[i·f, j·f] = coarse[i, j]."""
    h, w = raster.shape
    return RasterFrame(origin_mm=raster.origin_mm, pitch_mm=raster.pitch_mm / factor,
                       shape=((h - 1) * factor + 1, (w - 1) * factor + 1))


def _iter_candidates(tri: npt.NDArray[np.float64], raster: RasterFrame, chunk_candidates: int
                     ) -> Iterator[tuple[npt.NDArray[np.int64], npt.NDArray[np.float64], npt.NDArray[np.int64]]]:
    """Yield (flat pixel index, z, face) of pixel centres inside triangles, chunk by chunk."""
    h, w = raster.shape
    ox, oy = raster.origin_mm
    p = raster.pitch_mm
    x = tri[:, :, 0]
    y = tri[:, :, 1]
    # corner-wise min/max (a reduction over an axis of length 3 is slow in numpy)
    xmin = np.minimum(np.minimum(x[:, 0], x[:, 1]), x[:, 2])
    xmax = np.maximum(np.maximum(x[:, 0], x[:, 1]), x[:, 2])
    ymin = np.minimum(np.minimum(y[:, 0], y[:, 1]), y[:, 2])
    ymax = np.maximum(np.maximum(y[:, 0], y[:, 1]), y[:, 2])
    # pixel-index ranges of each triangle's bounding box (centres inside it)
    j0 = np.ceil((xmin - ox) / p - 1e-9).astype(np.int64)
    j1 = np.floor((xmax - ox) / p + 1e-9).astype(np.int64)
    i0 = np.ceil((ymin - oy) / p - 1e-9).astype(np.int64)
    i1 = np.floor((ymax - oy) / p + 1e-9).astype(np.int64)
    np.clip(j0, 0, w, out=j0)
    np.clip(i0, 0, h, out=i0)
    np.clip(j1, -1, w - 1, out=j1)
    np.clip(i1, -1, h - 1, out=i1)
    nj = np.maximum(j1 - j0 + 1, 0)
    ni = np.maximum(i1 - i0 + 1, 0)
    count = nj * ni
    den = (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (x[:, 2] - x[:, 0]) * (y[:, 1] - y[:, 0])
    scale = np.maximum(xmax - xmin, ymax - ymin)
    keep = (count > 0) & (np.abs(den) > 1e-12 * scale * scale)
    faces = np.flatnonzero(keep)
    if not len(faces):
        return
    cum = np.cumsum(count[faces])
    # chunk boundaries: consecutive faces whose candidates add up to <= chunk_candidates
    cuts = np.searchsorted(cum, np.arange(chunk_candidates, cum[-1], chunk_candidates), side="right")
    # a face larger than a chunk makes repeated cuts: unique keeps every chunk non-empty
    starts = np.unique(np.r_[0, cuts, len(faces)])
    for a, b in zip(starts[:-1], starts[1:]):
        yield _candidates(faces[a:b], tri, i0, j0, ni, nj, den, ox, oy, p, w)


def _candidates(sel: npt.NDArray[np.int64], tri: npt.NDArray[np.float64], i0: npt.NDArray[np.int64],
                j0: npt.NDArray[np.int64], ni: npt.NDArray[np.int64], nj: npt.NDArray[np.int64],
                den: npt.NDArray[np.float64], ox: float, oy: float, p: float, w: int
                ) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """Pixel centres inside the triangles ``sel``: (flat pixel index, z, face) arrays.

    Barycentric coordinates and z are affine in the pixel centre (x, y), so each face gets
    its 9 coefficients once and every candidate costs a gather and three dot products.
    """
    t = tri[sel]
    x0, y0, z0 = t[:, 0, 0], t[:, 0, 1], t[:, 0, 2]
    dx1, dy1, dz1 = t[:, 1, 0] - x0, t[:, 1, 1] - y0, t[:, 1, 2] - z0
    dx2, dy2, dz2 = t[:, 2, 0] - x0, t[:, 2, 1] - y0, t[:, 2, 2] - z0
    d = den[sel]
    # l1 = a1 x + b1 y + c1, l2 = a2 x + b2 y + c2 (relative to the pixel-grid origin)
    x0r, y0r = x0 - ox, y0 - oy
    a1, b1 = dy2 / d, -dx2 / d
    c1 = -(a1 * x0r + b1 * y0r)
    a2, b2 = -dy1 / d, dx1 / d
    c2 = -(a2 * x0r + b2 * y0r)
    # z = z0 + l1 dz1 + l2 dz2
    az, bz = a1 * dz1 + a2 * dz2, b1 * dz1 + b2 * dz2
    cz = z0 + c1 * dz1 + c2 * dz2

    cnt = ni[sel] * nj[sel]
    total = int(cnt.sum())
    rep = np.repeat(np.arange(len(sel)), cnt)
    k = np.arange(total, dtype=np.int64) - (np.cumsum(cnt) - cnt)[rep]
    njr = nj[sel][rep]
    ii = i0[sel][rep] + k // njr
    jj = j0[sel][rep] + k % njr
    del k, njr
    px = jj * p
    py = ii * p
    eps = -1e-9
    l1 = a1[rep] * px + b1[rep] * py + c1[rep]
    l2 = a2[rep] * px + b2[rep] * py + c2[rep]
    inside = (l1 >= eps) & (l2 >= eps) & (l1 + l2 <= 1.0 - eps)
    del l1, l2
    r = rep[inside]
    z = az[r] * px[inside] + bz[r] * py[inside] + cz[r]
    return (ii[inside] * w + jj[inside]), z, sel[r]

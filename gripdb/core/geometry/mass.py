"""Mass model of a sheet part (docs/model.md §6.2).

Decision (docs/model.md): uniform sheet thickness, so mass ∝ surface area. The centre of mass and
the second moments are the *exact* area integrals over the triangles (independent of how the
surface is meshed); the mass points used by the segmentation are equal-mass surface samples
drawn with a seeded generator. The paper's variant (every distinct vertex one equal mass) is
``mass_model="vertices"``.

Moments over a triangle with vertices a, b, c use the Dirichlet(1, 1, 1) moments of the
barycentric coordinates: E[λi] = 1/3, E[λi²] = 1/6, E[λiλj] = 1/12, E[λi³] = 1/10,
E[λi²λj] = 1/30, E[λ1λ2λ3] = 1/60.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt


@dataclass(frozen=True)
class SurfaceMoments:
    """Area moments of a triangle mesh (original coordinates, mm).

    area_mm2 : float           total surface area
    centroid_mm : (3,) float   area centroid (= centre of mass at uniform thickness)
    covariance_mm2 : (3, 3)    central second moment / area, E[(p - c)(p - c)ᵀ]
    """

    area_mm2: float
    centroid_mm: npt.NDArray[np.float64]
    covariance_mm2: npt.NDArray[np.float64]


def triangle_areas(tri: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """(F, 3, 3) triangles -> (F,) areas."""
    areas: npt.NDArray[np.float64] = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]),
                                      axis=1)
    return areas


def surface_moments(tri: npt.NDArray[np.float64], areas: npt.NDArray[np.float64] | None = None) -> SurfaceMoments:
    """Exact area, centroid and central covariance of a triangle soup (docs/model.md §6.2).

    tri : (F, 3, 3) float64 triangle corners, mm. Uses E[p pᵀ] = (Σ vᵢvᵢᵀ + s sᵀ)/12 per triangle,
    s = a + b + c; computed about a reference point (the mean corner) for numerical stability.
    """
    if areas is None:
        areas = triangle_areas(tri)
    total = float(areas.sum())
    ref = tri[:, 0].mean(axis=0)
    t = tri - ref
    s = t[:, 0] + t[:, 1] + t[:, 2]                     # (F, 3) corner sums
    w = areas / total
    centroid_rel = (w @ s) / 3.0
    # Σ_f w_f Σ_k t_fk t_fkᵀ and Σ_f w_f s_f s_fᵀ as two (3 × n)·(n × 3) products
    flat = t.reshape(-1, 3)
    second = (flat.T @ (flat * np.repeat(w, 3)[:, None]) + s.T @ (s * w[:, None])) / 12.0
    cov = second - np.outer(centroid_rel, centroid_rel)
    cov = 0.5 * (cov + cov.T)
    return SurfaceMoments(total, centroid_rel + ref, cov)


def third_moment(tri_f: npt.NDArray[np.float64], tri_g: npt.NDArray[np.float64], tri_h: npt.NDArray[np.float64],
                 weights: npt.NDArray[np.float64]) -> float:
    """Exact area-weighted mean of f·g·h over triangles for linear f, g, h.

    tri_f, tri_g, tri_h : (F, 3) values of the three linear functions at the corners;
    weights : (F,) area shares summing to 1. Uses
    E[fgh] = (ΣfΣgΣh + Σ(fg)·Σh + Σ(gh)·Σf + Σ(fh)·Σg + 2Σ(fgh)) / 60 per triangle.
    """
    # a[:, 0] + a[:, 1] + a[:, 2]: faster than a.sum(1)
    def corner_sum(a: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        return a[:, 0] + a[:, 1] + a[:, 2]

    fg = tri_f * tri_g
    sf, sg, sh = corner_sum(tri_f), corner_sum(tri_g), corner_sum(tri_h)
    per = (sf * sg * sh + corner_sum(fg) * sh + corner_sum(tri_g * tri_h) * sf
           + corner_sum(tri_f * tri_h) * sg + 2.0 * corner_sum(fg * tri_h)) / 60.0
    return float(weights @ per)


def sample_surface(tri: npt.NDArray[np.float64], areas: npt.NDArray[np.float64], n_points: int, seed: int
                   ) -> npt.NDArray[np.float64]:
    """Equal-mass surface samples: (n_points, 3) float64 mm (docs/model.md §6.2).

    Stratified along the cumulative area (sample k falls in the slice [k, k+1)/n of the total
    area, at a seeded random position inside it), then uniform inside the chosen triangle.
    Deterministic for a given (mesh, n_points, seed); the same mesh rotated gives the same
    samples rotated.
    """
    rng = np.random.default_rng(seed)
    cum = np.cumsum(areas)
    total = cum[-1]
    u = (np.arange(n_points) + rng.random(n_points)) / n_points * total
    face = np.searchsorted(cum, u, side="right")
    np.clip(face, 0, len(areas) - 1, out=face)
    r1 = np.sqrt(rng.random(n_points))
    r2 = rng.random(n_points)
    a, b, c = tri[face, 0], tri[face, 1], tri[face, 2]
    points: npt.NDArray[np.float64] = (1.0 - r1)[:, None] * a + (r1 * (1.0 - r2))[:, None] * b + (r1 * r2)[:, None] * c
    return points


def distinct_vertices(vertices: npt.NDArray[np.float64], faces: npt.NDArray[np.int64]) -> npt.NDArray[np.float64]:
    """(K, 3) the distinct vertex positions used by faces (the paper's mass points).

    Triangle soups (STL) repeat each vertex once per adjacent face; coordinates are merged
    after rounding to 1e-6 of the part's extent, so each geometric vertex counts once.
    """
    used = vertices[np.unique(faces)]
    extent = float(np.ptp(used, axis=0).max()) or 1.0
    q = np.round(used / (extent * 1e-6)).astype(np.int64)
    _, first = np.unique(q, axis=0, return_index=True)
    return used[np.sort(first)]


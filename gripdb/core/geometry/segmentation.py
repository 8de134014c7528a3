"""Segmentation into N equal-mass groups and the initial grasp points (docs/model.md §6.7).

The mass points (equal masses, frame xy) are sorted by polar angle about the centre of mass,
counted from the start angle α, and cut into N groups of equal count; the initial grasp
points P_I are the groups' centroids. When the centre of mass is itself a feasible cup centre,
the first segment is the disc around it holding 1/N of the points (P_I,1 = the centre of mass)
and the remaining points are cut into N − 1 sectors.

Variants: start angles α_k = k · 2π / (S · P), k = 0..P−1, S the number of sectors (N, or N − 1
with the disc): turning the cut by a whole sector 2π/S repeats it, so the P variants spread
over one sector. (docs/model.md writes 2π/(N·P) for the sector-only case, S = N.)

r_max (the GA's confinement, docs/model.md §6.8): half the radius of a disc of the segment's area.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gripdb.core.errors import InvalidInput


@dataclass(frozen=True, eq=False)
class Segmentation:
    """One segmentation variant.

    start_angle_rad : float          α
    labels : (M,) int64              segment of each mass point, 0..N−1 (the disc, when used, is 0)
    grasp_points_mm : (N, 2) float   initial grasp points P_I (frame xy, mm)
    counts : (N,) int64              mass points per segment (equal to ±1)
    areas_mm2 : (N,) float           surface area per segment (total area · count / M)
    r_max_mm : (N,) float            0.5 · sqrt(area / π)
    disc_radius_mm : float | None    radius of the centre disc segment, None without it
    """

    start_angle_rad: float
    labels: npt.NDArray[np.int64]
    grasp_points_mm: npt.NDArray[np.float64]
    counts: npt.NDArray[np.int64]
    areas_mm2: npt.NDArray[np.float64]
    r_max_mm: npt.NDArray[np.float64]
    disc_radius_mm: float | None

    @property
    def n_segments(self) -> int:
        return int(len(self.grasp_points_mm))


def segment_mass_points(points_xy_mm: npt.ArrayLike, n_segments: int, *, start_angle_rad: float = 0.0,
                        center_xy_mm: tuple[float, float] = (0.0, 0.0), center_feasible: bool = False,
                        total_area_mm2: float | None = None) -> Segmentation:
    """Cut equal-mass points into ``n_segments`` groups (docs/model.md §6.7).

    points_xy_mm : (M, 2) frame xy of equal-mass points; center_xy_mm : the centre of mass;
    center_feasible : whether a cup may sit at the centre of mass (then segment 0 is the disc);
    total_area_mm2 : the part's area for ``areas_mm2`` (default: M, i.e. one unit per point).
    Ties in angle or radius are broken by point index (stable sort), so the result is
    deterministic.
    """
    pts = np.asarray(points_xy_mm, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise InvalidInput(f"mass points must have shape (M, 2), got {pts.shape}")
    m = len(pts)
    if not isinstance(n_segments, (int, np.integer)) or n_segments < 1:
        raise InvalidInput("n_segments must be a positive integer",
                           errors=[{"field": "n_segments", "value": repr(n_segments), "problem": "must be >= 1"}])
    n = int(n_segments)
    if m < n:
        raise InvalidInput(f"{m} mass points cannot form {n} segments",
                           errors=[{"field": "n_segments", "value": n, "limit": m}])
    c = np.asarray(center_xy_mm, dtype=np.float64).reshape(2)
    rel = pts - c
    labels = np.empty(m, dtype=np.int64)
    disc_radius: float | None = None
    rest = np.arange(m)
    first_label = 0
    if center_feasible:
        r = np.hypot(rel[:, 0], rel[:, 1])
        order = np.argsort(r, kind="stable")
        k = int(round(m / n))
        inner = order[:k]
        labels[inner] = 0
        disc_radius = float(r[order[k - 1]]) if k > 0 else 0.0
        rest = np.sort(order[k:])
        first_label = 1
    n_sectors = n - first_label
    if n_sectors > 0:
        ang = np.mod(np.arctan2(rel[rest, 1], rel[rest, 0]) - start_angle_rad, 2.0 * np.pi)
        order = rest[np.argsort(ang, kind="stable")]
        for s_i, chunk in enumerate(np.array_split(order, n_sectors)):
            labels[chunk] = first_label + s_i
    counts = np.bincount(labels, minlength=n).astype(np.int64)
    centroids = np.zeros((n, 2))
    np.add.at(centroids, labels, pts)
    centroids /= np.maximum(counts, 1)[:, None]
    if center_feasible:
        centroids[0] = c
    area_total = float(m if total_area_mm2 is None else total_area_mm2)
    areas = area_total * counts / m
    r_max = 0.5 * np.sqrt(areas / np.pi)
    return Segmentation(float(start_angle_rad), labels, centroids, counts, areas, r_max, disc_radius)


def variant_start_angles(n_segments: int, n_variants: int, center_feasible: bool) -> npt.NDArray[np.float64]:
    """(P,) start angles α_k = k · 2π / (S · P), S = sectors (N, or N − 1 with the centre disc)."""
    if not isinstance(n_variants, (int, np.integer)) or n_variants < 1:
        raise InvalidInput("n_variants must be a positive integer",
                           errors=[{"field": "n_variants", "value": repr(n_variants), "problem": "must be >= 1"}])
    sectors = max(int(n_segments) - (1 if center_feasible else 0), 1)
    return np.arange(int(n_variants)) * 2.0 * np.pi / (sectors * int(n_variants))


def segmentation_variants(points_xy_mm: npt.ArrayLike, n_segments: int, n_variants: int, *,
                          center_xy_mm: tuple[float, float] = (0.0, 0.0), center_feasible: bool = False,
                          total_area_mm2: float | None = None) -> list[Segmentation]:
    """The P segmentation variants of docs/model.md §6.7 (one per start angle)."""
    return [segment_mass_points(points_xy_mm, n_segments, start_angle_rad=float(a), center_xy_mm=center_xy_mm,
                                center_feasible=center_feasible, total_area_mm2=total_area_mm2)
            for a in variant_start_angles(n_segments, n_variants, center_feasible)]

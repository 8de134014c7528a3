"""Analytic test parts, meshed independently of the code under test.

Every builder returns (vertices (V, 3) float64 mm, faces (F, 3) int64) plus, where useful, the
analytic facts the tests compare against.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

PLATE_W, PLATE_H = 400.0, 300.0          # plate centred on the origin, z = 0
HOLE_R = 50.0
HOLE_C = (90.0, 40.0)                    # off-centre so the centre of mass is not trivial


def plate_facts(hole_c=HOLE_C) -> dict:
    """Area and centre of mass of the 400 × 300 plate minus the r = 50 hole, by hand:
    A = W·H − πr², c = −πr²·c_hole / A (the rectangle's own centroid is the origin)."""
    a_rect = PLATE_W * PLATE_H
    a_hole = np.pi * HOLE_R**2
    area = a_rect - a_hole
    com = np.array([-a_hole * hole_c[0] / area, -a_hole * hole_c[1] / area, 0.0])
    return {"area": area, "com": com, "perimeter": 2 * (PLATE_W + PLATE_H) + 2 * np.pi * HOLE_R}


def _ray_to_rectangle(c: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Where rays from c at angles theta leave the rectangle |x| <= W/2, |y| <= H/2."""
    d = np.column_stack([np.cos(theta), np.sin(theta)])
    with np.errstate(divide="ignore"):
        tx = np.where(d[:, 0] > 0, (PLATE_W / 2 - c[0]) / d[:, 0], (-PLATE_W / 2 - c[0]) / d[:, 0])
        ty = np.where(d[:, 1] > 0, (PLATE_H / 2 - c[1]) / d[:, 1], (-PLATE_H / 2 - c[1]) / d[:, 1])
    t = np.minimum(np.abs(tx), np.abs(ty))
    return c + t[:, None] * d


def plate_with_hole(uneven: bool = False, hole_c=HOLE_C) -> tuple[np.ndarray, np.ndarray]:
    """A flat plate with a round hole, meshed radially from the hole's centre.

    ``uneven``: angles crowded into one quadrant, radial rings in geometric progression, and the
    faces of the left half subdivided three times more (64 × the density): very uneven triangle
    sizes over the part.
    """
    c = np.asarray(hole_c, dtype=float)
    corners = np.array([[PLATE_W / 2, PLATE_H / 2], [-PLATE_W / 2, PLATE_H / 2],
                        [-PLATE_W / 2, -PLATE_H / 2], [PLATE_W / 2, -PLATE_H / 2]])
    corner_angles = np.mod(np.arctan2(corners[:, 1] - c[1], corners[:, 0] - c[0]), 2 * np.pi)
    if uneven:
        dense = np.linspace(0.0, np.pi / 2, 400, endpoint=False)
        sparse = np.linspace(np.pi / 2, 2 * np.pi, 240, endpoint=False)
        base = np.r_[dense, sparse]
        fr = np.geomspace(1.0, 41.0, 18) - 1.0
        fr = fr / fr[-1]
    else:
        base = np.linspace(0.0, 2 * np.pi, 360, endpoint=False)
        fr = np.linspace(0.0, 1.0, 25)
    theta = np.unique(np.r_[base, corner_angles])
    inner = c + HOLE_R * np.column_stack([np.cos(theta), np.sin(theta)])
    outer = _ray_to_rectangle(c, theta)
    n_t, n_r = len(theta), len(fr)
    pts = inner[None, :, :] + fr[:, None, None] * (outer - inner)[None, :, :]   # (n_r, n_t, 2)
    v = np.column_stack([pts.reshape(-1, 2), np.zeros(n_r * n_t)])
    idx = np.arange(n_r * n_t).reshape(n_r, n_t)
    a = idx[:-1, :]
    b = np.roll(idx[:-1, :], -1, axis=1)
    cc = np.roll(idx[1:, :], -1, axis=1)
    d = idx[1:, :]
    faces = np.concatenate([np.stack([a, b, cc], -1).reshape(-1, 3), np.stack([a, cc, d], -1).reshape(-1, 3)])
    if uneven:
        tri = v[faces]
        left = tri[:, :, 0].mean(1) < 0
        fine = tri[left]
        for _ in range(3):
            fine = _subdivide(fine)
        tri = np.concatenate([tri[~left], fine])
        v = tri.reshape(-1, 3)
        faces = np.arange(len(v)).reshape(-1, 3)
    return v, faces.astype(np.int64)


def _subdivide(tri: np.ndarray) -> np.ndarray:
    """Each triangle (n, 3, 3) -> 4 by edge midpoints."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    ab, bc, ca = (a + b) / 2, (b + c) / 2, (c + a) / 2
    return np.concatenate([np.stack(t, 1) for t in ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))])


def grid_faces(n_u: int, n_v: int) -> np.ndarray:
    """Two triangles per cell of an (n_u, n_v) vertex grid (row-major, u slow)."""
    idx = np.arange(n_u * n_v).reshape(n_u, n_v)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    return np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3),
                           np.stack([a, c, d], -1).reshape(-1, 3)]).astype(np.int64)


CYL_R = 125.0


def cylinder_sheet(radius: float = CYL_R, half_angle_deg: float = 50.0, length: float = 300.0):
    """Part of a cylinder of ``radius`` about the y axis, spanning ±half_angle around +z.

    The convex (outside) face looks towards +z (original coordinates)."""
    phi = np.linspace(-np.radians(half_angle_deg), np.radians(half_angle_deg), 121)
    y = np.linspace(-length / 2, length / 2, 101)
    P, Y = np.meshgrid(phi, y, indexing="ij")
    v = np.column_stack([radius * np.sin(P).ravel(), Y.ravel(), radius * np.cos(P).ravel()])
    return v, grid_faces(len(phi), len(y))


def spherical_cap(radius: float = CYL_R, half_angle_deg: float = 50.0, step: float = 2.5):
    """Cap of a sphere of ``radius`` about +z (centre at the origin), polar angle <= half_angle.

    Meshed as a square xy grid whose triangles lie inside the cap's projected disc; the convex
    face looks towards +z."""
    a = radius * np.sin(np.radians(half_angle_deg))
    g = np.arange(-a, a + step / 2, step)
    X, Y = np.meshgrid(g, g, indexing="ij")
    r2 = X**2 + Y**2
    Z = np.sqrt(np.maximum(radius**2 - r2, 0.0))
    v = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
    faces = grid_faces(len(g), len(g))
    inside = (r2.ravel()[faces] <= a * a).all(axis=1)
    return v, faces[inside]


GABLE_HALF_WIDTH = 150.0
GABLE_TILT_DEG = 22.5          # each flank: a 135° gable turns the normal by 45°
GABLE_ROUND = 5.0


def gable_profile(u: np.ndarray, tilt_deg: float = GABLE_TILT_DEG, round_mm: float = GABLE_ROUND) -> np.ndarray:
    """Height of a ridge at u = 0 with flanks falling at ``tilt_deg`` and a round of ``round_mm``."""
    t = np.radians(tilt_deg)
    z_line = -np.abs(u) * np.tan(t)
    zc = -round_mm / np.cos(t)                      # round's centre: tangent to both flanks
    inside = np.abs(u) < round_mm * np.sin(t)
    z_round = zc + np.sqrt(np.maximum(round_mm**2 - u**2, 0.0))
    return np.where(inside, z_round, z_line)


def gable_sheet(length: float = 400.0):
    """A 135° gable: ridge along y at x = 0, flanks to x = ±150, 5 mm round; ridge towards +z."""
    fine = np.linspace(-6.0, 6.0, 49)               # 0.25 mm across the round
    coarse = np.linspace(6.0, GABLE_HALF_WIDTH, 73)[1:]
    u = np.r_[-coarse[::-1], fine, coarse]
    y = np.linspace(-length / 2, length / 2, 101)
    U, Y = np.meshgrid(u, y, indexing="ij")
    v = np.column_stack([U.ravel(), Y.ravel(), gable_profile(U.ravel())])
    return v, grid_faces(len(u), len(y))


def rigid_motion(seed: int = 7, translation=(1234.5, -987.25, 432.125)):
    """A fixed 'arbitrary' rotation + translation: (R (3, 3), t (3,)); p' = R p + t."""
    rot = Rotation.random(random_state=seed).as_matrix()
    return rot, np.asarray(translation, dtype=float)


def moved(vertices: np.ndarray, seed: int = 7):
    rot, t = rigid_motion(seed)
    return vertices @ rot.T + t, rot, t


def binary_stl(vertices: np.ndarray, faces: np.ndarray, header: bytes = b"test") -> bytes:
    """A binary STL written by hand (80-byte header, count, 50-byte records)."""
    tri = vertices[faces].astype("<f4")
    rec = np.zeros(len(faces), dtype=[("n", "<f4", (3,)), ("v", "<f4", (3, 3)), ("a", "<u2")])
    rec["v"] = tri
    return header.ljust(80, b" ")[:80] + np.uint32(len(faces)).tobytes() + rec.tobytes()

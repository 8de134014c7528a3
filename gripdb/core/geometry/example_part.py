"""A car-door-like example part (illustrative, deterministic).

An outer skin of about 1000 × 800 mm, gently curved (radii 2500 mm and 8000 mm: a plane for
the classifier), with a window cut-out, four holes, a character line (a 70° flank, i.e. two
sharp creases and a steep band) and one region of every nGOI class of the paper (§2.2) at its
radii: convex and concave dome (sphere r 125 mm), convex and concave arc (cylinder r 125 mm),
and a 135° gable with a 5 mm round.

Door coordinates (u, v) mm: u along the door (0..1000), v up (0..800), w outwards. The mesh is
returned in vehicle-like coordinates (door plane roughly vertical, tilted 8° inboard and offset),
so the pipeline has to find the frame itself, as for a scan:
``X = u + 900``, ``(Y, Z) = rot_x(8°) · (−w − 780, v + 350)``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from shapely.geometry import MultiPolygon, Polygon

SPHERE_R = 125.0
CYLINDER_R = 125.0
FEATURE_BASE_R = 55.0       # projected radius of the domes
ARC_HALF_WIDTH = 50.0
GABLE_HALF_WIDTH = 60.0
GABLE_TILT_DEG = 22.5       # per flank: 180° − 135° = 45° between the flanks' normals
GABLE_ROUND = 5.0
CHARACTER_LINE_V = 440.0
CHARACTER_FLANK_DEG = 70.0
CHARACTER_DROP = 16.0

#: feature positions in door coordinates (u, v), mm (strips: u of the axis, v range)
FEATURES: dict[str, dict[str, Any]] = {
    "convex_dome": {"center": (130.0, 330.0)},
    "concave_dome": {"center": (130.0, 130.0)},
    "convex_arc": {"axis_u": 300.0, "v_range": (60.0, 400.0)},
    "concave_arc": {"axis_u": 450.0, "v_range": (60.0, 400.0)},
    "gable": {"axis_u": 640.0, "v_range": (60.0, 400.0)},
    "holes": {"centers_radii": ((900.0, 300.0, 15.0), (860.0, 120.0, 10.0), (780.0, 380.0, 8.0),
                                (560.0, 470.0, 12.0))},
}


def door_height(u: npt.NDArray[np.float64], v: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Outward height w(u, v) of the skin, mm (door coordinates)."""
    w = -((u - 500.0) ** 2) / (2 * 2500.0) - ((v - 400.0) ** 2) / (2 * 8000.0)
    cap0 = np.sqrt(SPHERE_R**2 - FEATURE_BASE_R**2)
    for name, sign in (("convex_dome", 1.0), ("concave_dome", -1.0)):
        cu, cv = FEATURES[name]["center"]
        rho2 = (u - cu) ** 2 + (v - cv) ** 2
        w = w + sign * np.where(rho2 < FEATURE_BASE_R**2, np.sqrt(np.maximum(SPHERE_R**2 - rho2, 0.0)) - cap0, 0.0)
    cyl0 = np.sqrt(CYLINDER_R**2 - ARC_HALF_WIDTH**2)
    for name, sign in (("convex_arc", 1.0), ("concave_arc", -1.0)):
        au = FEATURES[name]["axis_u"]
        v0, v1 = FEATURES[name]["v_range"]
        d = u - au
        inside = (np.abs(d) < ARC_HALF_WIDTH) & (v >= v0) & (v <= v1)
        w = w + sign * np.where(inside, np.sqrt(np.maximum(CYLINDER_R**2 - d * d, 0.0)) - cyl0, 0.0)
    g = FEATURES["gable"]
    d = u - g["axis_u"]
    v0, v1 = g["v_range"]
    inside = (np.abs(d) < GABLE_HALF_WIDTH) & (v >= v0) & (v <= v1)
    w = w + np.where(inside, _gable_profile(d) - _gable_profile(np.array(GABLE_HALF_WIDTH)), 0.0)
    # character line: the skin above it is set back along a 70° flank
    run = CHARACTER_DROP / np.tan(np.radians(CHARACTER_FLANK_DEG))
    height_mm: npt.NDArray[np.float64] = w - np.clip((v - CHARACTER_LINE_V) / run, 0.0, 1.0) * CHARACTER_DROP
    return height_mm


def _gable_profile(d: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    t = np.radians(GABLE_TILT_DEG)
    line = -np.abs(d) * np.tan(t)
    zc = -GABLE_ROUND / np.cos(t)
    round_ = zc + np.sqrt(np.maximum(GABLE_ROUND**2 - d * d, 0.0))
    profile: npt.NDArray[np.float64] = np.where(np.abs(d) < GABLE_ROUND * np.sin(t), round_, line)
    return profile


def door_domain() -> Polygon | MultiPolygon:
    """Shapely polygon of the skin in door coordinates: outline minus window and holes."""
    from shapely.geometry import Point, Polygon

    outline = Polygon([(0, 0), (1000, 0), (1000, 560), (930, 800), (120, 800), (0, 600)])
    outline = outline.buffer(-15, quad_segs=8).buffer(15, quad_segs=8)
    window = Polygon([(180, 500), (900, 500), (840, 740), (240, 740)]).buffer(-20, quad_segs=8).buffer(20, quad_segs=8)
    dom = outline.difference(window)
    for cu, cv, r in FEATURES["holes"]["centers_radii"]:
        dom = dom.difference(Point(cu, cv).buffer(r, quad_segs=16))
    return dom


def _grid_lines(lo: float, hi: float, step: float, refine: list[tuple[float, float, float]]
                ) -> npt.NDArray[np.float64]:
    """Grid coordinates from lo to hi at ``step`` plus refined bands (centre, half-width, step)."""
    xs: list[npt.NDArray[np.float64]] = [np.arange(lo, hi + step / 2, step)]
    for c, hw, st in refine:
        xs.append(np.arange(c - hw, c + hw + st / 2, st))
    x = np.unique(np.concatenate(xs).round(6))
    return x[(x >= lo) & (x <= hi)]


def door_local_mesh(grid_mm: float = 3.5) -> npt.NDArray[np.float64]:
    """Triangles (F, 3, 3) of the skin in door coordinates (u, v, w), counter-clockwise in (u, v)."""
    import shapely

    dom = door_domain()
    g = FEATURES["gable"]["axis_u"]
    run = CHARACTER_DROP / np.tan(np.radians(CHARACTER_FLANK_DEG))
    us = _grid_lines(0.0, 1000.0, grid_mm, [(g, 6.0, 0.5)])
    vs = _grid_lines(0.0, 800.0, grid_mm, [(CHARACTER_LINE_V + run / 2, run / 2 + 1.0, 0.5)])
    U, V = np.meshgrid(us, vs, indexing="ij")
    idx = np.arange(U.size).reshape(U.shape)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    pts = np.column_stack([U.ravel(), V.ravel()])
    tri2 = pts[faces]                                            # (F, 3, 2)
    polys = shapely.polygons(np.concatenate([tri2, tri2[:, :1]], axis=1))
    shapely.prepare(dom)
    inside = shapely.contains_properly(dom, polys)
    touches = ~inside & shapely.intersects(dom, polys)
    pieces = shapely.intersection(polys[touches], dom)
    cut = []
    for piece in pieces:
        for part in shapely.get_parts(shapely.constrained_delaunay_triangles(piece)):
            ring = np.asarray(part.exterior.coords)[:3]
            if abs(_signed_area(ring)) > 1e-6:
                cut.append(ring)
    tri2 = np.concatenate([tri2[inside], np.asarray(cut).reshape(-1, 3, 2)])
    flip = _signed_area_many(tri2) < 0
    tri2[flip] = tri2[flip][:, ::-1]
    w = door_height(tri2[..., 0], tri2[..., 1])
    return np.concatenate([tri2, w[..., None]], axis=-1)


def _signed_area(ring: npt.NDArray[np.float64]) -> float:
    (x0, y0), (x1, y1), (x2, y2) = ring
    return float(0.5 * ((x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)))


def _signed_area_many(tri2: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    x, y = tri2[..., 0], tri2[..., 1]
    return 0.5 * ((x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (x[:, 2] - x[:, 0]) * (y[:, 1] - y[:, 0]))


def door_to_vehicle(points_uvw: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Door coordinates (u, v, w) -> the vehicle-like coordinates the mesh is returned in."""
    p = np.asarray(points_uvw, dtype=float)
    x = p[..., 0] + 900.0
    y = -p[..., 2] - 780.0
    z = p[..., 1] + 350.0
    c, s = np.cos(np.radians(8.0)), np.sin(np.radians(8.0))
    return np.stack([x, c * y - s * z, s * y + c * z], axis=-1)


def build_car_door(grid_mm: float = 3.5) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """The example door as a triangle soup: vertices (3F, 3) float64 mm, faces (F, 3) int64.

    ``grid_mm`` is the meshing step (3.5 mm → ≈ 130 k faces); deterministic.
    """
    tri = door_to_vehicle(door_local_mesh(grid_mm))
    vertices = tri.reshape(-1, 3)
    faces = np.arange(len(vertices), dtype=np.int64).reshape(-1, 3)
    return vertices, faces


def example_part_stl_bytes(grid_mm: float = 3.5) -> bytes:
    """The example door as a binary STL (float32 coordinates, mm)."""
    vertices, faces = build_car_door(grid_mm)
    tri = vertices[faces].astype("<f4")
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)
    rec = np.zeros(len(faces), dtype=[("n", "<f4", (3,)), ("v", "<f4", (3, 3)), ("a", "<u2")])
    rec["n"] = n
    rec["v"] = tri
    header = b"gripdb example part: car door (illustrative), mm".ljust(80, b" ")
    return header + np.uint32(len(faces)).tobytes() + rec.tobytes()

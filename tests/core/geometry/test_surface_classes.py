"""Surface classes (docs/model.md §6.6) on analytic parts: cylinder r 125 (arcs), sphere r 125 (domes),
135° gable; each as meshed and after an arbitrary rotation + translation."""

from __future__ import annotations

import numpy as np
import pytest

from gripdb.core.geometry import (
    GeometryParams,
    analyse_part,
    feasible_centres,
    surface_class_areas,
    surface_class_map,
    to_original,
)
from gripdb.core.geometry.classify import CLASS_CODE, fit_quadric
from gripdb.core.types import UNGRASPABLE

from .meshes import CYL_R, cylinder_sheet, gable_sheet, moved, rigid_motion, spherical_cap

TILT = 30.0


# ------------------------------------------------------------------ the quadric fit by itself
def _raster(step=2.0, half=80.0):
    g = np.arange(-half, half + step / 2, step)
    x, y = np.meshgrid(g, g)            # rows = y, columns = x (the raster convention)
    return x, y


@pytest.mark.parametrize("radius", [30.0, 15.0])
def test_fit_recovers_sphere_cylinder_saddle_curvatures(radius):
    x, y = _raster()
    valid = np.ones_like(x, dtype=bool)
    c = (x.shape[0] // 2, x.shape[1] // 2)
    R = 125.0
    cases = {
        "sphere": (np.sqrt(R**2 - x**2 - y**2), (1 / R, 1 / R)),
        "bowl": (-np.sqrt(R**2 - x**2 - y**2), (-1 / R, -1 / R)),
        "cylinder": (np.sqrt(R**2 - x**2), (1 / R, 0.0)),
        "saddle": ((y**2 - x**2) / (2 * R), (1 / R, -1 / R)),
        "tilted plane": (0.3 * x - 0.2 * y + 7.0, (0.0, 0.0)),
    }
    for name, (h, (k1, k2)) in cases.items():
        fit = fit_quadric(h, valid, 2.0, radius)
        got = [a[c] for a in fit.principal_curvatures()]
        # sphere ≈ paraboloid over the footprint: the quartic term biases the fit by (r/R)² order
        np.testing.assert_allclose(got, [k1, k2], atol=0.02 / R, err_msg=name)
        assert fit.coverage[c] == pytest.approx(1.0)


def test_fit_on_a_tilted_cylinder_uses_the_shape_operator():
    """A cylinder of radius R seen 25° off its normal: the Hessian alone says 1/(R cos³25°),
    the shape operator 1/R."""
    x, y = _raster(1.0, 60.0)
    R, a = 125.0, np.radians(25.0)
    # points on the cylinder (about the y axis) around the angle a from the top
    x0 = R * np.sin(a)
    h = np.sqrt(np.maximum(R**2 - (x + x0) ** 2, 0.0))
    fit = fit_quadric(h, np.ones_like(h, bool), 1.0, 10.0)
    c = (x.shape[0] // 2, x.shape[1] // 2)
    k1, k2 = (k[c] for k in fit.principal_curvatures())
    assert k1 == pytest.approx(1 / R, rel=0.01)
    assert abs(k2) < 1e-6
    assert abs(fit.hxx[c]) == pytest.approx(1 / (R * np.cos(a) ** 3), rel=0.01)


def test_fit_matches_a_direct_least_squares():
    rng = np.random.default_rng(0)
    x, y = _raster(2.0, 40.0)
    h = 0.002 * x**2 - 0.001 * x * y + 0.003 * y**2 + 0.1 * x + 3 + rng.normal(0, 0.1, x.shape)
    valid = rng.random(x.shape) > 0.1
    radius = 12.0
    fit = fit_quadric(h, valid, 2.0, radius, where=np.ones_like(valid))
    for (i, j) in [(20, 20), (15, 27), (25, 12)]:
        u, v = x - x[i, j], y - y[i, j]
        sel = valid & (u**2 + v**2 <= radius**2 + 1e-9)
        A = np.column_stack([u[sel] ** 2, u[sel] * v[sel], v[sel] ** 2, u[sel], v[sel], np.ones(sel.sum())])
        coef, *_ = np.linalg.lstsq(A, h[sel], rcond=None)
        res = h[sel] - A @ coef
        assert fit.hxx[i, j] == pytest.approx(2 * coef[0], rel=1e-6, abs=1e-9)
        assert fit.hxy[i, j] == pytest.approx(coef[1], rel=1e-6, abs=1e-9)
        assert fit.hyy[i, j] == pytest.approx(2 * coef[2], rel=1e-6, abs=1e-9)
        assert fit.hx[i, j] == pytest.approx(coef[3], rel=1e-6)
        assert fit.rms_mm[i, j] == pytest.approx(np.sqrt(np.mean(res**2)), rel=1e-4)
        assert fit.coverage[i, j] == pytest.approx(sel.sum() / ((u**2 + v**2 <= radius**2 + 1e-9).sum()))


def _direct_fit(x, y, h, valid, i, j, radius):
    """hxx, hxy, hyy, hx, rms and the surface pixels of the least squares over the disc at (i, j)."""
    u, v = x - x[i, j], y - y[i, j]
    sel = valid & (u**2 + v**2 <= radius**2 + 1e-9)
    A = np.column_stack([u[sel] ** 2, u[sel] * v[sel], v[sel] ** 2, u[sel], v[sel], np.ones(sel.sum())])
    coef, *_ = np.linalg.lstsq(A, h[sel], rcond=None)
    res = h[sel] - A @ coef
    return 2 * coef[0], coef[1], 2 * coef[2], coef[3], np.sqrt(np.mean(res**2)), sel.sum()


@pytest.mark.parametrize("radius", [100.0, 1000.0])
def test_a_footprint_larger_than_the_raster_fits_as_directly_and_in_little_memory(radius):
    """Cups wider than the part (found by fuzzing: ``preview.png?diameter_mm=1999&pitch_mm=0.25``
    on a 120 × 80 mm plate grew the server by ≈ 100 MB/s, to 20 GB in one run: 15 disc kernels of
    8 000² pixels): the fit is the direct least squares over the surface pixels in the disc, the coverage
    their share of the whole disc, and the kernels are no larger than the raster allows."""
    import tracemalloc

    rng = np.random.default_rng(1)
    x, y = _raster(2.0, 40.0)                           # 41 × 41 pixels
    h = 0.002 * x**2 - 0.001 * x * y + 0.003 * y**2 + 0.1 * x + 3 + rng.normal(0, 0.1, x.shape)
    valid = rng.random(x.shape) > 0.1
    tracemalloc.start()
    fit = fit_quadric(h, valid, 2.0, radius, where=np.ones_like(valid))
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    # r = 1000 mm is 500 px: 15 uncropped kernels of 1001² float64 are 120 MB, cropped to 81² 0.8 MB
    assert peak < 16e6, peak
    r_px = int(radius / 2.0)
    di, dj = np.mgrid[-r_px:r_px + 1, -r_px:r_px + 1]
    whole_disc = int((di**2 + dj**2 <= r_px**2 + 1e-9).sum())
    # at 1000 mm the solver's ridge term (1e-9 · count, the same as uncropped) weighs on s⁴
    # moments of (40/500)⁴: the curvatures are 0.4 % off and the residual is not compared (such a
    # footprint covers 0.2 % of its disc and is ungraspable by coverage anyway)
    rel = 1e-5 if radius == 100.0 else 1e-2
    for (i, j) in [(20, 20), (0, 0), (40, 3)]:
        hxx, hxy, hyy, hx, rms, on_surface = _direct_fit(x, y, h, valid, i, j, radius)
        assert fit.hxx[i, j] == pytest.approx(hxx, rel=rel)
        assert fit.hyy[i, j] == pytest.approx(hyy, rel=rel)
        if radius == 100.0:
            assert fit.hxy[i, j] == pytest.approx(hxy, rel=rel)
            assert fit.hx[i, j] == pytest.approx(hx, rel=rel)
            assert fit.rms_mm[i, j] == pytest.approx(rms, rel=1e-3)
        assert fit.coverage[i, j] == pytest.approx(on_surface / whole_disc, rel=1e-12)


# ------------------------------------------------------------------------- parts: fixtures
def _analyse(builder, side, move):
    v, f = builder()
    rot, t = np.eye(3), np.zeros(3)
    if move:
        v, rot, t = moved(v)
    return analyse_part(v, f, GeometryParams(grip_side=side)), rot, t


@pytest.fixture(scope="module")
def cylinders():
    return {(s, m): _analyse(cylinder_sheet, s, m) for s in ("+z", "-z", "auto") for m in (False, True)}


@pytest.fixture(scope="module")
def caps():
    return {(s, m): _analyse(spherical_cap, s, m) for s in ("+z", "-z") for m in (False, True)}


@pytest.fixture(scope="module")
def gables():
    return {(s, m): _analyse(gable_sheet, s, m) for s in ("+z", "-z") for m in (False, True)}


def _outward(geometry, rot) -> float:
    """Dot product of the grip direction with the parts' outward (+Z of their own coordinates)."""
    return float((rot.T @ geometry.frame.axes[2])[2])


SIDES = [("+z", False), ("+z", True), ("-z", False), ("-z", True)]


# ------------------------------------------------------------------------------- cylinder
@pytest.mark.parametrize("key", SIDES)
@pytest.mark.parametrize("diameter", [30.0, 50.0])
def test_cylinder_is_an_arc_convex_from_outside(cylinders, key, diameter):
    g, rot, _ = cylinders[key]
    outside = _outward(g, rot) > 0.99
    inside = _outward(g, rot) < -0.99
    assert outside or inside
    areas = surface_class_areas(g, diameter)
    want = "convex_arc" if outside else "concave_arc"
    total = sum(areas.values())
    assert areas[want] == pytest.approx(total)
    # feasible = |x| <= R sin(tilt) - c, |y| <= L/2 - c  (c = margin + d/2 + tolerance)
    c = g.params.feasible_clearance_mm(diameter)
    w, length = 2 * (CYL_R * np.sin(np.radians(TILT)) - c), 300.0 - 2 * c
    assert abs(total - w * length) < (2 * (w + length)) * g.pitch_mm / 2


def test_cylinder_sign_rule_points_z_to_the_convex_side(cylinders):
    g, rot, _ = cylinders[("+z", False)]
    assert _outward(g, rot) > 0.99
    g, rot, _ = cylinders[("+z", True)]
    assert _outward(g, rot) > 0.99
    # 'auto' sees equal areas on both sides; the tie goes to +z, the convex side
    for moved_ in (False, True):
        g, rot, _ = cylinders[("auto", moved_)]
        assert g.grip_side == "+z" and _outward(g, rot) > 0.99


def test_cylinder_to_original_points_and_normals(cylinders):
    for key in SIDES:
        g, rot, t = cylinders[key]
        # frame x runs along the cylinder's axis (300 mm), y across (±96 mm)
        xy = np.array([[0.0, 0.0], [50.0, 20.0], [-100.0, -40.0]])
        pts, normals = to_original(g, xy)
        local = (pts - t) @ rot
        radius = np.hypot(local[:, 0], local[:, 2])
        np.testing.assert_allclose(radius, CYL_R, atol=0.05)       # on the surface (facets: 0.01 mm sag)
        radial = np.column_stack([local[:, 0], np.zeros(3), local[:, 2]]) / radius[:, None]
        sign = 1.0 if _outward(g, rot) > 0 else -1.0                # towards the gripper
        np.testing.assert_allclose(normals @ rot, sign * radial, atol=0.02)


def test_flat_threshold_is_a_parameter(cylinders):
    g, _, _ = cylinders[("+z", False)]
    stiff = g.params.replace(curvature_threshold_per_mm=1.5 / CYL_R)
    areas = surface_class_areas(g, 40.0, stiff)
    assert areas["plane"] > 0 and areas["convex_arc"] == 0


# ------------------------------------------------------------------------------------ cap
@pytest.mark.parametrize("key", SIDES)
@pytest.mark.parametrize("diameter", [30.0, 50.0])
def test_cap_is_a_dome_convex_from_outside(caps, key, diameter):
    g, rot, _ = caps[key]
    outside = _outward(g, rot) > 0.99
    assert outside == (key[0] == "+z")        # the sign rule: +z towards the bulge
    areas = surface_class_areas(g, diameter)
    want = "convex_dome" if outside else "concave_dome"
    total = sum(areas.values())
    assert areas[want] == pytest.approx(total)
    rho = CYL_R * np.sin(np.radians(TILT)) - g.params.feasible_clearance_mm(diameter)
    assert abs(total - np.pi * rho**2) < 2 * np.pi * rho * g.pitch_mm / 2


# ---------------------------------------------------------------------------------- gable
@pytest.mark.parametrize("move", [False, True])
@pytest.mark.parametrize("diameter", [30.0, 50.0])
def test_gable_along_the_crease_plane_away_from_it(gables, move, diameter):
    g, rot, t = gables[("+z", move)]
    assert _outward(g, rot) > 0.99                                # the ridge side
    assert g.view.crease_angle_deg == pytest.approx(45.0, abs=2.0)
    feas = feasible_centres(g, diameter)
    cls = surface_class_map(g, diameter)
    # distance of every pixel centre from the ridge (x = 0 of the part's own coordinates)
    xy = g.raster.to_xy(np.stack(np.indices(g.raster.shape), axis=-1))
    pts = g.frame.to_original(np.concatenate([xy, np.zeros(xy.shape[:-1] + (1,))], axis=-1))
    dist = np.abs(((pts - t) @ rot)[..., 0])
    r, p = diameter / 2, g.pitch_mm
    near, far = feas & (dist < r - p), feas & (dist > r + p)
    assert near.sum() > 0 and far.sum() > 0
    assert np.all(cls[near] == CLASS_CODE["gable"])
    assert np.all(cls[far] == CLASS_CODE["plane"])
    areas = surface_class_areas(g, diameter)
    # gable band 2r wide along the ridge's feasible length; the flanks' projected width is 2·150
    c = g.params.feasible_clearance_mm(diameter)
    length = 400.0 - 2 * c
    assert abs(areas["gable"] - 2 * r * length) < 2 * (2 * r + length) * p / 2
    assert abs(areas["gable"] + areas["plane"] - (300 - 2 * c) * length) < 2 * (300 + length) * p / 2


@pytest.mark.parametrize("move", [False, True])
def test_gable_from_the_valley_side_is_a_sharp_crease(gables, move):
    g, rot, _ = gables[("-z", move)]
    assert _outward(g, rot) < -0.99
    areas = surface_class_areas(g, 40.0)
    assert areas["gable"] == 0 and areas["plane"] > 0
    assert g.summary()["excluded_area_mm2"]["sharp_crease"] > 0
    # nothing feasible within margin + d/2 + tolerance of the valley line
    feas = feasible_centres(g, 40.0)
    xy = g.raster.to_xy(np.stack(np.indices(g.raster.shape), axis=-1))
    rot_, t_ = rigid_motion() if move else (np.eye(3), np.zeros(3))
    pts = g.frame.to_original(np.concatenate([xy, np.zeros(xy.shape[:-1] + (1,))], axis=-1))
    dist = np.abs(((pts - t_) @ rot_)[..., 0])
    assert dist[feas].min() > g.params.feasible_clearance_mm(40.0) - g.pitch_mm


def test_valley_can_be_declared_a_gable():
    v, f = gable_sheet()
    g = analyse_part(v, f, GeometryParams(grip_side="-z", valley_is_gable=True))
    assert surface_class_areas(g, 40.0)["gable"] > 0


def test_too_sharp_a_crease_is_excluded():
    """A 90° gable (normals turn 90°, beyond 45° ± 15°) is a boundary, not a gable; flanks at 45°
    are beyond the tilt limit anyway, so allow 50° for this test."""
    from .meshes import gable_profile, grid_faces

    u = np.unique(np.r_[np.linspace(-150, -6, 72), np.linspace(-6, 6, 49), np.linspace(6, 150, 72)])
    y = np.linspace(-200, 200, 101)
    U, Y = np.meshgrid(u, y, indexing="ij")
    v = np.column_stack([U.ravel(), Y.ravel(), gable_profile(U.ravel(), tilt_deg=45.0)])
    g = analyse_part(v, grid_faces(len(u), len(y)), GeometryParams(grip_side="+z", tilt_limit_deg=50.0))
    areas = surface_class_areas(g, 40.0)
    assert areas["gable"] == 0 and areas["plane"] > 0
    assert g.summary()["excluded_area_mm2"]["sharp_crease"] > 0


def test_class_areas_are_frame_invariant(cylinders, caps, gables):
    for table in (cylinders, caps, gables):
        for side in ("+z", "-z"):
            a = surface_class_areas(table[(side, False)][0], 40.0)
            b = surface_class_areas(table[(side, True)][0], 40.0)
            for name in a:
                assert b[name] == pytest.approx(a[name], rel=0.02, abs=100.0), (side, name)


def test_ungraspable_saddle():
    """A saddle z = (y² − x²)/(2·125) is neither plane, arc nor dome."""
    from .meshes import grid_faces

    g_ = np.linspace(-80, 80, 81)
    X, Y = np.meshgrid(g_, g_, indexing="ij")
    v = np.column_stack([X.ravel(), Y.ravel(), ((Y**2 - X**2) / 250.0).ravel()])
    g = analyse_part(v, grid_faces(81, 81), GeometryParams(grip_side="+z"))
    cls = surface_class_map(g, 30.0)
    feas = feasible_centres(g, 30.0)
    assert feas.sum() > 0
    assert np.all(cls[feas] == UNGRASPABLE)

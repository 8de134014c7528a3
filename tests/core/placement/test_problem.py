"""The placement problem: f1/f2/f3 and the constraint violation against hand-computed numbers,
the raster conventions, and the repair operator."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from gripdb.core.placement import PlacementProblem, RasterLookup
from gripdb.core.placement.problem import F3_NGOI_FLOOR
from gripdb.errors import InvalidInput

from ._grids import plate_grid

# A 300 × 300 mm plate, 1 mm pitch, d = 30 mm; nGOI 0.8 left of x = 50, 0.5 from x = 50 on.
P_I = np.array([[20.0, 20.0], [120.0, 20.0], [20.0, 120.0]])
R_MAX = np.array([10.0, 20.0, 30.0])


def tiny_grid():
    return plate_grid(300, 300, pitch_mm=1.0, diameter_mm=30.0, ngoi=0.8,
                      regions=((50.0, 4, 0.5),), center_of_mass_xy_mm=(160 / 3, 160 / 3))


def test_fitness_terms_match_hand_computation():
    problem = PlacementProblem(tiny_grid(), P_I, R_MAX, clearance_mm=5.0, weights=(1.0, 2.0, 3.0))
    # Move cup 1 by +10 mm in x (within its r_max of 20).
    P_M = P_I + np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 0.0]])
    ev = problem.evaluate(P_M[None])
    # Eq. 1: initial pair lengths 100, 100, 100·√2; moved 110, 100, √(110² + 100²).
    d_i = np.array([100.0, 100.0, 100.0 * np.sqrt(2)])
    d_m = np.array([110.0, 100.0, np.sqrt(110.0 ** 2 + 100.0 ** 2)])
    f1 = np.sum((d_i - d_m) ** 2) / np.sum(d_i ** 2)
    assert_allclose(f1, (100 + (141.42135623730951 - 148.66068747318505) ** 2) / 40000.0)
    # Eq. 2: mean of P_M = (56.667 - ..., ...); centre of mass (53.333, 53.333); mean r_max 20.
    mean_pm = np.array([(20 + 130 + 20) / 3, (20 + 20 + 120) / 3])
    f2 = np.hypot(*(mean_pm - [160 / 3, 160 / 3])) / 20.0
    assert_allclose(f2, (10 / 3) / 20)
    # Eq. 3: nGOI 0.8 (x = 20), 0.5 (x = 130), 0.8 (x = 20) -> 3 / 2.1.
    f3 = 3 / 2.1
    assert_allclose(ev.f1, [f1], rtol=1e-12)
    assert_allclose(ev.f2, [f2], rtol=1e-12)
    assert_allclose(ev.f3, [f3], rtol=1e-12)
    assert_allclose(ev.fitness, [f1 + 2 * f2 + 3 * f3], rtol=1e-12)
    assert ev.violation[0] == 0.0


def test_initial_points_have_zero_f1_and_violation_adds_up_in_mm():
    problem = PlacementProblem(tiny_grid(), P_I, R_MAX, clearance_mm=5.0)
    ev = problem.evaluate(P_I)
    assert ev.f1[0] == 0.0
    assert ev.violation[0] == 0.0
    # Cup 0 moved 15 mm (r_max 10: 5 mm over), and onto the plate edge region (x = 5 < d/2 = 15:
    # 10 mm from the nearest feasible pixel at x = 15).
    bad = P_I.copy()
    bad[0] = [5.0, 20.0]
    ev = problem.evaluate(bad)
    assert_allclose(ev.violation, [5.0 + 10.0], atol=1e-6)
    # Two cups 30 mm apart need d + clearance = 35 mm: 5 mm short (both points feasible, in r_max).
    p_i = np.array([[100.0, 100.0], [130.0, 100.0]])
    problem = PlacementProblem(tiny_grid(), p_i, 10.0, clearance_mm=5.0)
    assert_allclose(problem.evaluate(p_i).violation, [5.0], atol=1e-6)
    assert_allclose(problem.evaluate(p_i + [[-3.0, 0.0], [2.0, 0.0]]).violation, [0.0])


def test_no_ngoi_anywhere_is_finite_and_infeasible():
    grid = plate_grid(200, 200, ngoi=0.0)
    p_i = np.array([[60.0, 60.0], [140.0, 140.0]])
    ev = PlacementProblem(grid, p_i, 20.0).evaluate(p_i)
    assert np.isfinite(ev.f3[0]) and ev.f3[0] == pytest.approx(1 / F3_NGOI_FLOOR)
    assert ev.violation[0] >= 1.0
    assert np.all(np.isfinite(ev.fitness))


def test_off_raster_is_infeasible_even_next_to_a_feasible_edge_pixel():
    grid = plate_grid(100, 100, diameter_mm=2.0)
    grid.feasible[:, :] = True                      # every pixel feasible, edge included
    lookup = RasterLookup.from_grid(grid)
    pts = np.array([[50.0, 50.0], [100.4, 50.0], [100.6, 50.0], [-0.6, 50.0], [50.0, 1e6]])
    assert lookup.is_feasible(pts).tolist() == [True, True, False, False, False]
    assert lookup.ngoi_at(pts).tolist()[2:] == [0.0, 0.0, 0.0]
    assert lookup.surface_class_at(pts).tolist()[2:] == [-1, -1, -1]
    v = lookup.area_violation_mm(pts)
    assert v[0] == 0 and v[1] == 0 and np.all(v[2:] > 0)
    assert lookup.is_feasible(np.array([[np.nan, 3.0]])).tolist() == [False]


def test_repair_keeps_admissible_points_and_fixes_the_rest():
    grid = plate_grid(400, 300, holes=((200.0, 150.0, 25.0),), diameter_mm=30.0)
    p_i = np.array([[200.0, 150.0], [80.0, 80.0]])   # cup 0 on the hole centre
    problem = PlacementProblem(grid, p_i, np.array([60.0, 20.0]))
    lookup = problem.lookup
    X = np.array([
        [[210.0, 150.0], [85.0, 80.0]],    # cup 0 in the hole (repair), cup 1 admissible (keep)
        [[300.0, 150.0], [80.0, 200.0]],   # both beyond r_max (pull in; cup 0 lands feasible)
    ])
    R = problem.repair(X)
    assert_allclose(R[0, 1], X[0, 1])                             # untouched, not pixel-snapped
    for k in range(2):
        assert lookup.is_feasible(R[k]).all()
        assert np.all(np.hypot(*(R[k] - p_i).T) <= problem.r_max_mm + 1e-9)
    # Cup 0 from (210, 150): the nearest admissible pixel lies on the feasible circle of radius
    # 25 + 15 = 40 around the hole centre, i.e. near (240, 150).
    assert_allclose(R[0, 0], [240.0, 150.0], atol=1.0)
    # Beyond r_max: projected radially onto the disc: (260, 150) and (80, 100).
    assert_allclose(R[1, 0], [260.0, 150.0], atol=1e-6)
    assert_allclose(R[1, 1], [80.0, 100.0], atol=1e-6)
    assert problem.evaluate(R).violation.tolist() == [0.0, 0.0]


def test_repair_when_the_disc_misses_the_feasible_set():
    # Hole of radius 40 around cup 0, r_max 10: nothing feasible within reach. The cup goes to
    # the feasible pixel nearest to its initial point (hole rim + d/2 = 55 mm away).
    grid = plate_grid(400, 300, holes=((200.0, 150.0, 40.0),), diameter_mm=30.0)
    problem = PlacementProblem(grid, np.array([[200.0, 150.0]]), 10.0)
    assert problem.has_admissible.tolist() == [False]
    R = problem.repair(np.array([[[203.0, 150.0]]]))
    assert problem.lookup.is_feasible(R[0]).all()
    assert np.hypot(*(R[0, 0] - [200.0, 150.0])) == pytest.approx(55.0, abs=1.0)
    assert problem.evaluate(R).violation[0] == pytest.approx(45.0, abs=1.0)
    assert "r_max" in " ".join(problem.constraint_report(R[0]))


@pytest.mark.parametrize("bad", [
    dict(initial_points_mm=np.zeros((3,))),
    dict(initial_points_mm=np.zeros((2, 3))),
    dict(r_max_mm=-1.0),
    dict(r_max_mm=np.ones(5)),
    dict(weights=(1.0, 1.0)),
    dict(weights=(1.0, -1.0, 1.0)),
    dict(clearance_mm=-2.0),
])
def test_invalid_inputs_raise(bad):
    kwargs = dict(initial_points_mm=np.array([[50.0, 50.0], [150.0, 50.0]]), r_max_mm=10.0)
    kwargs.update(bad)
    p_i = kwargs.pop("initial_points_mm")
    r = kwargs.pop("r_max_mm")
    with pytest.raises(InvalidInput):
        PlacementProblem(plate_grid(200, 200), p_i, r, **kwargs)


def test_grid_shape_mismatch_raises():
    grid = plate_grid(100, 100)
    bad = type(grid)(frame=grid.frame, feasible=grid.feasible[:-1], ngoi=grid.ngoi,
                     surface_class=grid.surface_class, diameter_mm=30.0)
    with pytest.raises(InvalidInput):
        RasterLookup.from_grid(bad)

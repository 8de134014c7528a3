"""place_cups behaviour: stays put when it can, moves out of holes, follows nGOI when w3
dominates, is reproducible, and explains impossible problems."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from gripdb.core.placement import place_cups
from gripdb.core.placement.ga import minimize_ga
from gripdb.core.placement.problem import PlacementProblem

from ._grids import geometric_violations, plate_grid, raster_feasible

W_MM, H_MM = 400.0, 300.0
P_I4 = np.array([[100.0, 80.0], [300.0, 80.0], [300.0, 220.0], [100.0, 220.0]])
SMALL = dict(population=40, generations=60, stall_generations=20)


def test_flat_plate_cups_stay_at_feasible_initial_points():
    grid = plate_grid(W_MM, H_MM, ngoi=0.9)          # c_m = plate centre = mean of P_I4
    res = place_cups(grid, P_I4, 40.0, seed=3)
    assert res.feasible and res.reason is None
    assert np.all(np.hypot(*(res.cups_xy_mm - P_I4).T) <= 1.0)
    assert res.f1 == pytest.approx(0.0, abs=1e-6)
    assert res.f2 == pytest.approx(0.0, abs=1e-6)
    assert res.f3 == pytest.approx(1 / 0.9)
    assert res.fitness == pytest.approx(res.f1 + res.f2 + res.f3)
    assert res.surface_class.tolist() == [0, 0, 0, 0]
    assert res.surface_class_name == ("plane",) * 4
    assert_allclose(res.ngoi, 0.9)


def test_hole_over_an_initial_point_moves_that_cup_out_within_r_max():
    holes = ((300.0, 220.0, 20.0),)                   # over P_I4[2]
    grid = plate_grid(W_MM, H_MM, holes=holes, diameter_mm=30.0)
    r_max = 50.0
    res = place_cups(grid, P_I4, r_max, seed=0)
    assert res.feasible, res.reason
    moved = np.hypot(*(res.cups_xy_mm[2] - P_I4[2]))
    # Out of the hole: the cup rim must clear it, so >= 20 + 15 mm from its centre (pixel tol).
    assert moved >= 35.0 - 0.75
    assert moved <= r_max + 1e-9
    assert raster_feasible(grid, res.cups_xy_mm).all()
    assert geometric_violations(res.cups_xy_mm, P_I4, r_max, width_mm=W_MM, height_mm=H_MM,
                                holes=holes, diameter_mm=30.0, clearance_mm=5.0,
                                pitch_mm=1.0) == []
    # It goes no further than it must (the springs of Eq. 1 pull it back): close to the rim.
    assert moved <= 35.0 + 3.0


def test_w3_dominant_moves_cups_onto_the_higher_ngoi_class():
    # nGOI 0.5 (plane) left of x = 200, 1.0 (convex arc, code 4) from x = 200 on. All P_I on the
    # plane within r_max = 40 of the boundary.
    # The centre of mass is the mean of P_I, so staying put costs nothing in f1 and f2.
    grid = plate_grid(W_MM, H_MM, ngoi=0.5, regions=((200.0, 4, 1.0),),
                      center_of_mass_xy_mm=(175.0, 150.0))
    p_i = np.array([[175.0, 60.0], [175.0, 150.0], [175.0, 240.0]])
    res = place_cups(grid, p_i, 40.0, weights=(0.01, 0.01, 10.0), seed=1)
    assert res.feasible
    assert res.surface_class.tolist() == [4, 4, 4]
    assert_allclose(res.ngoi, 1.0)
    assert res.f3 == pytest.approx(1.0)
    # With w3 negligible the springs win and the cups stay on the plane.
    res0 = place_cups(grid, p_i, 40.0, weights=(1.0, 1.0, 1e-4), seed=1)
    assert res0.surface_class.tolist() == [0, 0, 0]


def hole_problem():
    holes = ((300.0, 220.0, 20.0), (100.0, 80.0, 15.0))
    return plate_grid(W_MM, H_MM, holes=holes, diameter_mm=30.0)


def test_same_seed_same_result():
    grid = hole_problem()
    a = place_cups(grid, P_I4, 50.0, seed=42, **SMALL)
    b = place_cups(grid, P_I4, 50.0, seed=42, **SMALL)
    assert_array_equal(a.cups_xy_mm, b.cups_xy_mm)
    assert a.fitness == b.fitness and a.evaluations == b.evaluations
    assert a.generations == b.generations


def test_different_seeds_can_differ_where_there_is_slack():
    grid = hole_problem()
    xs = [place_cups(grid, P_I4, 50.0, seed=s, **SMALL).cups_xy_mm for s in range(5)]
    assert any(not np.array_equal(xs[0], x) for x in xs[1:])


def test_variants_each_get_their_own_stream_and_the_best_is_kept():
    grid = hole_problem()
    # Variant 0 impossible: a cup inside a 45 mm hole with r_max 10. Variant 1 solvable.
    grid2 = plate_grid(W_MM, H_MM, holes=((300.0, 220.0, 45.0),), diameter_mm=30.0)
    v0 = P_I4.copy()
    v1 = P_I4.copy()
    v1[2] = [330.0, 160.0]                          # 67 mm from the hole centre: feasible
    res = place_cups(grid2, [v0, v1], 10.0, seed=7, **SMALL)
    assert res.variant == 1 and res.feasible
    assert res.variants[0] is None                  # proved impossible, not run
    assert res.evaluations == res.variants[1].evaluations
    # A variant's stream depends on its index only, not on how many variants there are.
    alone = place_cups(grid, [P_I4 + 1.0], 50.0, seed=7, **SMALL)
    first_of_two = place_cups(grid, [P_I4 + 1.0, P_I4], 50.0, seed=7, **SMALL)
    assert_array_equal(first_of_two.variants[0].x, alone.variants[0].x)


def test_no_feasible_centre_for_this_diameter():
    grid = plate_grid(100.0, 100.0, diameter_mm=120.0)
    assert not grid.feasible.any()
    res = place_cups(grid, np.array([[50.0, 50.0]]), 20.0)
    assert not res.feasible
    assert "no feasible centre for this diameter" in res.reason
    assert res.evaluations == 0
    assert np.all(np.isfinite([res.fitness, res.f1, res.f2, res.f3]))


def test_too_many_cups_for_the_feasible_area():
    grid = plate_grid(150.0, 150.0, diameter_mm=30.0)
    # Centres in a 120 × 120 mm square, 35 mm apart: the area bound (discs of radius 17.5 mm in
    # the square dilated by 17.5 mm + 1 pixel, about 157² mm²) rules out 30 cups, not 20.
    p_i = np.full((30, 2), 75.0) + np.random.default_rng(0).normal(size=(30, 2))
    res = place_cups(grid, p_i, 60.0)
    assert not res.feasible
    assert res.reason.startswith("too many cups for the feasible area")


def test_too_many_cups_check_does_not_reject_a_tight_but_solvable_row():
    # A 1-pixel-wide feasible strip: tiny feasible *area*, yet 5 cups fit in a row along it.
    grid = plate_grid(400.0, 30.0, diameter_mm=30.0)
    assert grid.feasible.sum() < 400
    p_i = np.column_stack([np.linspace(40, 360, 5), np.full(5, 15.0)])
    res = place_cups(grid, p_i, 20.0, **SMALL)
    assert res.feasible, res.reason


def test_initial_point_out_of_reach_of_the_feasible_set():
    grid = plate_grid(W_MM, H_MM, holes=((300.0, 220.0, 45.0),), diameter_mm=30.0)
    res = place_cups(grid, P_I4, 10.0)
    assert not res.feasible
    assert "no feasible centre within r_max of initial point(s) 2" in res.reason


def test_unavoidable_overlap_is_reported():
    grid = plate_grid(W_MM, H_MM, diameter_mm=30.0)
    p_i = np.array([[200.0, 150.0], [205.0, 150.0]])      # 5 mm apart, may move 5 mm each
    res = place_cups(grid, p_i, 5.0, **SMALL)
    assert not res.feasible
    assert "cups overlap" in res.reason
    assert res.violation > 0


def test_evaluation_budget_and_stall_stop():
    grid = plate_grid(W_MM, H_MM)
    problem = PlacementProblem(grid, P_I4, 40.0)
    full = minimize_ga(problem, population=30, generations=50, stall_generations=None,
                       rng=np.random.default_rng(0))
    assert full.generations == 50 and full.evaluations == 30 * 51
    early = minimize_ga(problem, population=30, generations=500, stall_generations=10,
                        niche_radius=0.0, rng=np.random.default_rng(0))
    # P_I is optimal here, so nothing ever improves on it: stops after exactly 10 generations.
    assert early.generations == 10 and early.evaluations == 30 * 11
    assert "no improvement" in early.message
    assert_allclose(early.x, P_I4)
    # With crowding (the default) the stall stop waits for the crowding phase to end: the first
    # niche_fraction · generations generations, here 250.
    niched = minimize_ga(problem, population=30, generations=500, stall_generations=10,
                         rng=np.random.default_rng(0))
    assert niched.generations == 250 + 10 and niched.evaluations == 30 * 261
    assert_allclose(niched.x, P_I4)


def test_crowding_is_deterministic_and_keeps_the_best():
    grid = plate_grid(W_MM, H_MM)
    problem = PlacementProblem(grid, P_I4 + 15.0, 40.0)
    a, b = (minimize_ga(problem, population=30, generations=40, rng=np.random.default_rng(7))
            for _ in range(2))
    assert_allclose(a.x, b.x)
    assert a.fitness == b.fitness
    # Elitism survives crowding: never worse than the start, and the generation cap holds.
    start = problem.evaluate(problem.repair(problem.initial_points_mm[None]))
    assert a.fitness <= float(start.fitness[0]) + 1e-12
    assert a.evaluations == 30 * (a.generations + 1)


def test_input_shapes():
    grid = plate_grid(W_MM, H_MM)
    from gripdb.errors import InvalidInput

    with pytest.raises(InvalidInput):
        place_cups(grid, [P_I4, P_I4[:3]], 40.0)
    with pytest.raises(InvalidInput):
        place_cups(grid, np.stack([P_I4, P_I4]), np.ones((3, 4)))
    res = place_cups(grid, np.stack([P_I4, P_I4]), np.full((2, 4), 40.0), **SMALL)
    assert res.cups_xy_mm.shape == (4, 2)


def test_r_max_zero_or_below_a_pixel_keeps_feasible_initial_points():
    # A disc smaller than a pixel holds no pixel centre; P_I itself is still admissible.
    grid = plate_grid(W_MM, H_MM, pitch_mm=2.0)
    p_i = P_I4 + 0.3                                   # off the pixel centres
    for r_max in (0.0, 0.4):
        res = place_cups(grid, p_i, r_max, **SMALL)
        assert res.feasible, res.reason
        assert np.all(np.hypot(*(res.cups_xy_mm - p_i).T) <= r_max + 1e-9)

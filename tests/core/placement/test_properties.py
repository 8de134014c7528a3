"""Property tests over random plates, holes and cup counts: whatever place_cups returns as
feasible satisfies every constraint (checked independently: raster via RasterFrame.to_index and
analytic geometry), anything else carries a reason, numbers are always finite, and a problem
whose initial points are already admissible always comes back feasible."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gripdb.core.placement import place_cups

from ._grids import geometric_violations, plate_grid, raster_feasible

GA = dict(population=24, generations=25, stall_generations=10)


@st.composite
def plates(draw):
    width = draw(st.floats(120.0, 400.0))
    height = draw(st.floats(120.0, 300.0))
    pitch = draw(st.sampled_from([2.0, 2.5, 4.0]))
    diameter = draw(st.sampled_from([10.0, 20.0, 30.0, 50.0]))
    n_holes = draw(st.integers(0, 3))
    holes = tuple(
        (draw(st.floats(0.0, width)), draw(st.floats(0.0, height)), draw(st.floats(5.0, 50.0)))
        for _ in range(n_holes)
    )
    n = draw(st.integers(1, 7))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    p_i = rng.uniform([0.0, 0.0], [width, height], size=(n, 2))
    r_max = draw(st.one_of(st.just(0.0), st.floats(0.0, 3.0), st.floats(0.0, 80.0)))
    clearance = draw(st.sampled_from([0.0, 5.0]))
    grid = plate_grid(width, height, pitch_mm=pitch, diameter_mm=diameter, holes=holes,
                      ngoi=draw(st.sampled_from([0.0, 0.7])) if n == 1 else 0.7,
                      regions=((width / 2, 4, 0.9),))
    return dict(grid=grid, width=width, height=height, pitch=pitch, diameter=diameter,
                holes=holes, p_i=p_i, r_max=r_max, clearance=clearance, seed=seed)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(plates())
def test_every_returned_placement_satisfies_every_constraint(case):
    res = place_cups(case["grid"], case["p_i"], case["r_max"], clearance_mm=case["clearance"],
                     seed=case["seed"] % 1000, **GA)
    n = len(case["p_i"])
    assert res.cups_xy_mm.shape == (n, 2)
    assert np.all(np.isfinite(res.cups_xy_mm))
    assert np.all(np.isfinite([res.fitness, res.f1, res.f2, res.f3, res.violation]))
    assert res.surface_class.shape == (n,) and res.ngoi.shape == (n,)
    if res.feasible:
        assert res.reason is None and res.violation == 0.0
        assert raster_feasible(case["grid"], res.cups_xy_mm).all()
        assert geometric_violations(
            res.cups_xy_mm, case["p_i"], case["r_max"], width_mm=case["width"],
            height_mm=case["height"], holes=case["holes"], diameter_mm=case["diameter"],
            clearance_mm=case["clearance"], pitch_mm=case["pitch"]) == []
        assert res.ngoi.sum() > 0
        assert np.all(res.surface_class >= 0)
    else:
        assert isinstance(res.reason, str) and res.reason
        assert res.violation > 0


@st.composite
def admissible_starts(draw):
    """Plates whose initial points are feasible, well apart, with slack to move."""
    case = draw(plates())
    grid = case["grid"]
    ii, jj = np.nonzero(grid.feasible)
    if ii.size == 0:
        return None
    rng = np.random.default_rng(case["seed"])
    spacing = case["diameter"] + case["clearance"]
    chosen = []
    for k in rng.permutation(ii.size)[:400]:
        xy = grid.frame.to_xy(np.array([ii[k], jj[k]]))
        if all(np.hypot(*(xy - c)) >= spacing + 1.0 for c in chosen):
            chosen.append(xy)
        if len(chosen) == len(case["p_i"]):
            break
    case["p_i"] = np.array(chosen)
    ij = grid.frame.to_index(case["p_i"])
    if grid.ngoi[ij[:, 0], ij[:, 1]].sum() <= 0:    # holds nothing: infeasible by definition
        return None
    return case


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(admissible_starts())
def test_admissible_initial_points_always_give_a_feasible_placement(case):
    if case is None:
        return
    res = place_cups(case["grid"], case["p_i"], case["r_max"], clearance_mm=case["clearance"],
                     seed=1, **GA)
    assert res.feasible, res.reason
    assert raster_feasible(case["grid"], res.cups_xy_mm).all()
    # Elitism: never worse than the start.
    from gripdb.core.placement import PlacementProblem

    start = PlacementProblem(case["grid"], case["p_i"], case["r_max"],
                             clearance_mm=case["clearance"]).evaluate(case["p_i"])
    assert res.fitness <= start.fitness[0] + 1e-12


def test_a_plate_without_any_feasible_centre_gives_finite_numbers_and_a_reason():
    # Found by the property test above: a hole that leaves no centre for a 50 mm cup on a
    # 120 mm plate made the area violation inf (the distance to an empty feasible set).
    grid = plate_grid(120.0, 120.0, pitch_mm=2.0, diameter_mm=50.0, holes=((28.0, 59.0, 50.0),), ngoi=0.7,
                      regions=((60.0, 4, 0.9),))
    assert not grid.feasible.any()
    p_i = np.array([[76.43540248, 32.37440565], [4.91682287, 1.98331626]])
    res = place_cups(grid, p_i, 0.0, clearance_mm=0.0, seed=0, **GA)
    assert not res.feasible and res.reason
    assert np.all(np.isfinite([res.fitness, res.f1, res.f2, res.f3, res.violation]))
    # the stand-in distance is longer than any on the raster: every cup's share exceeds it
    assert res.violation >= 2 * np.hypot(*grid.frame.shape) * 2.0

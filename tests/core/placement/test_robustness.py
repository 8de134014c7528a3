"""Robustness (docs/model.md §6.9) against the analytic Gaussian answer."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gripdb.core.placement import ngoi_sum_holds, placement_robustness

from ._grids import plate_grid


def phi(z: float) -> float:
    return 0.5 * (1.0 + math.erf(z / math.sqrt(2.0)))


def test_cups_far_from_every_edge_are_always_robust():
    grid = plate_grid(400, 300, pitch_mm=1.0)
    res = placement_robustness(grid, np.array([[100.0, 100.0], [300.0, 200.0]]), seed=0)
    assert res.share == 1.0 and res.feasible_share == 1.0 and res.holds_share is None
    assert res.cup_feasible_share.tolist() == [1.0, 1.0]
    assert res.samples == 1000 and res.tolerance_mm == 2.0


def test_cup_near_a_straight_edge_matches_the_normal_cdf():
    # d = 30 mm: pixel centres with x >= 15 are feasible, and the pixel at x = 15 (pitch 0.5)
    # takes every point with x >= 14.75. A cup at x = 17 is delta = 2.25 mm inside; with
    # sigma = 2 mm per axis it stays feasible with probability Phi(delta / sigma) = 0.870.
    grid = plate_grid(200, 200, pitch_mm=0.5, diameter_mm=30.0)
    p1 = phi(2.25 / 2.0)
    res = placement_robustness(grid, np.array([[17.0, 100.0]]), tolerance_mm=2.0,
                               samples=20000, seed=1)
    assert res.feasible_share == pytest.approx(p1, abs=0.01)    # 4 standard errors
    # Two such cups on opposite edges, independent errors: the shares multiply.
    two = placement_robustness(grid, np.array([[17.0, 100.0], [183.0, 100.0]]),
                               tolerance_mm=2.0, samples=20000, seed=2)
    assert two.feasible_share == pytest.approx(p1 ** 2, abs=0.015)
    # One rigid offset for both: moving left hurts one cup, moving right the other.
    rigid = placement_robustness(grid, np.array([[17.0, 100.0], [183.0, 100.0]]),
                                 tolerance_mm=2.0, samples=20000, seed=3, common_offset=True)
    assert rigid.feasible_share == pytest.approx(2 * p1 - 1, abs=0.015)


def test_holds_predicate_sees_the_perturbed_ngoi():
    # nGOI 0.5 left of x = 100, 1.0 right of it. One cup at x = 100.5 (just on the 1.0 side):
    # "holds" needs nGOI 1.0, i.e. the cup must not drift left by more than ~0.5 mm.
    grid = plate_grid(200, 200, pitch_mm=0.5, ngoi=0.5, regions=((100.0, 4, 1.0),))
    seen = {}

    def holds(positions, ngoi):
        seen["shapes"] = (positions.shape, ngoi.shape)
        return ngoi[:, 0] >= 1.0

    res = placement_robustness(grid, np.array([[100.5, 100.0]]), holds=holds,
                               samples=20000, seed=4)
    assert seen["shapes"] == ((20000, 1, 2), (20000, 1))
    assert res.feasible_share == 1.0
    # Pixel x >= 100 (centres at 100.0, 100.5, ...) maps points with x >= 99.75: drift > -0.75.
    assert res.holds_share == pytest.approx(phi(0.75 / 2.0), abs=0.02)
    assert res.share == res.holds_share
    # The same via the factory: area-weighted nGOI against a requirement.
    area = np.pi * 15.0 ** 2
    res2 = placement_robustness(grid, np.array([[100.5, 100.0]]),
                                holds=ngoi_sum_holds(required=area * 1.0, cup_weights=area),
                                samples=20000, seed=4)
    assert res2.holds_share == res.holds_share


def test_seeded_and_validated():
    grid = plate_grid(200, 200, pitch_mm=0.5)
    x = np.array([[16.0, 100.0]])
    a = placement_robustness(grid, x, samples=500, seed=9)
    b = placement_robustness(grid, x, samples=500, seed=9)
    assert a.share == b.share and np.array_equal(a.cup_feasible_share, b.cup_feasible_share)
    with pytest.raises(ValueError):
        placement_robustness(grid, x, samples=0)
    with pytest.raises(ValueError):
        placement_robustness(grid, x, tolerance_mm=-1.0)
    zero = placement_robustness(grid, x, tolerance_mm=0.0, samples=10)
    assert zero.share == 1.0

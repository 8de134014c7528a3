"""Holding force, required force and load distribution (docs/model.md §1) against hand-derived numbers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from gripdb.core import holding
from gripdb.errors import InvalidInput


# --- forces of a cup -----------------------------------------------------------------------

def test_cup_area_d60():
    # π · 60² / 4 = π · 900 = 2827.433 mm²
    assert_allclose(holding.cup_area_mm2(60.0), 2827.4334, rtol=1e-7)


def test_theoretical_force_600_mbar_d60_is_169_6_n():
    # docs/model.md §1 check: 600 mbar · 2827.433 mm² · 1e-4 N/(mbar·mm²) = 169.646 N
    force = holding.theoretical_force_n(600.0, holding.cup_area_mm2(60.0))
    assert round(float(force), 1) == 169.6
    assert_allclose(force, 169.64600, rtol=1e-6)


def test_achievable_force_scales_with_ngoi_and_broadcasts():
    # 0.8 · 500 mbar · 1000 mm² · 1e-4 = 40 N; 1.0 · ... = 50 N
    assert_allclose(holding.achievable_force_n(500.0, 1000.0, np.array([0.8, 1.0])), [40.0, 50.0])


# --- required force, load mode ---------------------------------------------------------------

def test_load_case_one_schmalz_example():
    # 61.33 kg · (9.81 + 5) m/s² · 1.5 = 61.33 · 14.81 · 1.5 = 908.2973 · 1.5 = 1362.446 N;
    # Schmalz's worked example quotes it rounded up as 1363 N.
    force = holding.required_force_load_case_n(61.33, load_case="I", acceleration_m_s2=5.0, safety_factor=1.5)
    assert_allclose(force, 1362.446, rtol=1e-6)
    assert abs(force - 1363.0) < 1.0


def test_load_cases_two_and_three():
    # II:  10 kg · (9.81 + 5/0.5) · 2 = 10 · 19.81 · 2 = 396.2 N
    assert_allclose(holding.required_force_load_case_n(10.0, load_case="II", acceleration_m_s2=5.0,
                                                       safety_factor=2.0, friction_coefficient=0.5), 396.2)
    # III: (10 / 0.5) · (9.81 + 5) · 2 = 20 · 14.81 · 2 = 592.4 N
    assert_allclose(holding.required_force_load_case_n(10.0, load_case="III", acceleration_m_s2=5.0,
                                                       safety_factor=2.0, friction_coefficient=0.5), 592.4)


def test_load_case_default_acceleration_is_emergency_stop():
    # 1 kg · (9.81 + 25) · 1.5 = 52.215 N
    assert_allclose(holding.required_force_load_case_n(1.0, load_case="I"), 52.215)


@pytest.mark.parametrize("kwargs, field", [
    ({"mass_kg": 0.0, "load_case": "I"}, "mass_kg"),
    ({"mass_kg": 1.0, "load_case": "I", "safety_factor": 0.9}, "safety_factor"),
    ({"mass_kg": 1.0, "load_case": "II", "friction_coefficient": 0.0}, "friction_coefficient"),
    ({"mass_kg": 1.0, "load_case": "IV"}, "load_case"),
])
def test_load_case_rejects_impossible_input(kwargs, field):
    with pytest.raises(InvalidInput) as err:
        holding.required_force_load_case_n(**kwargs)
    assert err.value.errors[0]["field"] == field


def test_general_equation_one():
    # F_res = 10 kg · |9.81 + 25| = 348.1 N
    # β = 0:  348.1 · 1.5                              = 522.15 N
    # β = 90: 348.1 · 2 / 0.5                          = 1392.4 N
    # β = 30: 348.1 · (1.5 · 0.8660254 + 2 · 0.5 / 0.5) = 348.1 · 3.2990381 = 1148.3952 N
    kw = dict(acceleration_m_s2=25.0, safety_falling_off=1.5, safety_sliding=2.0, friction_coefficient=0.5)
    assert_allclose(holding.required_force_general_n(10.0, load_angle_deg=0.0, **kw), 522.15)
    assert_allclose(holding.required_force_general_n(10.0, load_angle_deg=90.0, **kw), 1392.4)
    assert_allclose(holding.required_force_general_n(10.0, load_angle_deg=30.0, **kw), 1148.3952, rtol=1e-7)


def test_general_equation_uses_absolute_resultant():
    # a = −30 m/s² (accelerating downwards faster than g): F_res = 1 · |9.81 − 30| = 20.19 N
    assert_allclose(holding.required_force_general_n(1.0, acceleration_m_s2=-30.0, safety_falling_off=1.0),
                    20.19)


def test_general_equation_rejects_angle_out_of_range():
    with pytest.raises(InvalidInput) as err:
        holding.required_force_general_n(1.0, load_angle_deg=120.0)
    assert err.value.errors[0]["field"] == "load_angle_deg"


# --- reference mode ---------------------------------------------------------------------------

def test_oversizing_doubling_cup_count_gives_two():
    a30 = holding.cup_area_mm2(30.0)
    assert_allclose(holding.oversizing_factor(np.ones(6), a30, np.ones(3), a30), 2.0)


def test_oversizing_and_required_vacuum_by_hand():
    # reference 3 × d30, nGOI 1: Σ = 3 · 706.858 = 2120.575 mm²
    # candidate 3 × d50, nGOI 0.8: Σ = 3 · 0.8 · 1963.495 = 4712.389 mm²
    # k = 4712.389 / 2120.575 = 2.2222 (= 0.8 · 2500 / 900);  Δp_req = 600 / 2.2222 = 270 mbar
    k = holding.oversizing_factor(0.8 * np.ones(3), holding.cup_area_mm2(50.0),
                                  np.ones(3), holding.cup_area_mm2(30.0))
    assert_allclose(k, 0.8 * 2500.0 / 900.0)
    assert_allclose(holding.reference_required_vacuum_mbar(600.0, k), 270.0)
    # The reference itself holds F_req = 600 mbar · 2120.575 mm² · 1e-4 = 127.2345 N
    assert_allclose(holding.reference_required_force_n(600.0, np.ones(3), holding.cup_area_mm2(30.0)),
                    127.2345, rtol=1e-6)


# --- load distribution -----------------------------------------------------------------------

A40 = holding.cup_area_mm2(40.0)   # 1256.637 mm²
CORNERS = np.array([[100.0, 50.0], [-100.0, 50.0], [-100.0, -50.0], [100.0, -50.0]])


def test_sum_rule_by_hand():
    # 300 N on 4 cups d50 (1963.495 mm²) at nGOI 0.9: Σ nGOI·A = 7068.583 mm²
    # Δp_req = 300 · 1e4 / 7068.583 = 424.413 mbar
    share = holding.load_share(300.0, holding.cup_area_mm2(50.0) * np.ones(4), 0.9, distribution="sum")
    assert_allclose(share.required_vacuum_mbar, 424.413, rtol=1e-6)
    assert_allclose(share.cup_forces_n, 75.0)


def test_rigid_reduces_to_sum_rule_for_symmetric_identical_cups():
    rigid = holding.load_share(200.0, A40, 1.0, positions_mm=CORNERS, load_point_mm=(0.0, 0.0))
    total = holding.load_share(200.0, A40 * np.ones(4), 1.0, distribution="sum")
    assert_allclose(rigid.cup_forces_n, 50.0)
    assert_allclose(rigid.required_vacuum_mbar, total.required_vacuum_mbar)
    # 200 N · 1e4 / (4 · 1256.637 mm²) = 397.887 mbar
    assert_allclose(rigid.required_vacuum_mbar, 397.887, rtol=1e-6)
    assert rigid.unbalanced_moment_nmm == pytest.approx(0.0, abs=1e-9)
    assert not rigid.pushed.any()


def test_rigid_off_centre_load_by_hand():
    # Cups at (±100, ±50), identical area A; load 200 N at (25, 0).
    # Centroid (0, 0); J = A·diag(4·100², 4·50²) = A·diag(40000, 10000) mm².
    # α = F / 4A; β = J⁻¹·F·(25, 0) = F·(25 / 40000A, 0)
    # F_i = F·(1/4 + 25·x_i / 40000) = F·(0.25 ± 0.0625): right 62.5 N, left 37.5 N.
    # Moment check about x = 25: 2·62.5·75 − 2·37.5·125 = 9375 − 9375 = 0.
    # Δp_req = 62.5 N · 1e4 / 1256.637 mm² = 497.359 mbar (sum rule: 397.887 mbar, × 1.25)
    share = holding.load_share(200.0, A40, 1.0, positions_mm=CORNERS, load_point_mm=(25.0, 0.0))
    assert_allclose(share.cup_forces_n, [62.5, 37.5, 37.5, 62.5])
    assert_allclose(share.required_vacuum_mbar, 497.359, rtol=1e-6)
    assert share.governing_cup in (0, 3)
    assert not share.pushed.any()


def test_rigid_load_outside_the_layout_pushes_cups():
    # Load at (150, 0): F_i = F·(0.25 + 150·x_i/40000) = F·(0.25 ± 0.375)
    # right cups 0.625·F = 125 N, left cups −0.125·F = −25 N (pressed, not pulled).
    share = holding.load_share(200.0, A40, 1.0, positions_mm=CORNERS, load_point_mm=(150.0, 0.0))
    assert_allclose(share.cup_forces_n, [125.0, -25.0, -25.0, 125.0])
    assert share.pushed.tolist() == [False, True, True, False]
    # 125 · 1e4 / 1256.637 = 994.718 mbar
    assert_allclose(share.required_vacuum_mbar, 994.718, rtol=1e-6)


def test_rigid_unequal_areas_load_at_area_centroid_gives_uniform_vacuum():
    # d40 at x = 0, d60 at x = 100: area centroid x̄ = 2827.433·100 / 4084.070 = 69.231 mm.
    # Load there → F_i ∝ A_i → every cup at the sum-rule vacuum 300·1e4/4084.070 = 734.561 mbar.
    areas = holding.cup_area_mm2(np.array([40.0, 60.0]))
    xbar = areas[1] * 100.0 / areas.sum()
    assert_allclose(xbar, 69.2308, rtol=1e-5)
    share = holding.load_share(300.0, areas, 1.0, positions_mm=[[0.0, 0.0], [100.0, 0.0]],
                               load_point_mm=(xbar, 0.0))
    assert_allclose(share.cup_required_vacuum_mbar, 734.561, rtol=1e-6)


def test_rigid_two_cups_load_on_their_line():
    # Cups at x = ±100 (collinear: J has rank 1), load 200 N at x = 50 on the line.
    # F_i = F·(1/2 + 50·x_i/20000) = F·(0.5 ± 0.25) → 150 N, 50 N; nothing unbalanced.
    share = holding.load_share(200.0, A40, 1.0, positions_mm=[[100.0, 0.0], [-100.0, 0.0]],
                               load_point_mm=(50.0, 0.0))
    assert_allclose(share.cup_forces_n, [150.0, 50.0])
    assert share.unbalanced_moment_nmm == pytest.approx(0.0, abs=1e-9)


def test_rigid_two_cups_load_off_their_line_reports_unbalanced_moment():
    # Same cups, load at (0, 30): the line of cups cannot react a moment about itself.
    # Force balance still holds: 100 N each; unbalanced moment = 200 N · 30 mm = 6000 N·mm.
    share = holding.load_share(200.0, A40, 1.0, positions_mm=[[100.0, 0.0], [-100.0, 0.0]],
                               load_point_mm=(0.0, 30.0))
    assert_allclose(share.cup_forces_n, [100.0, 100.0])
    assert_allclose(share.unbalanced_moment_nmm, 6000.0)


def test_rigid_single_cup():
    # One cup takes everything; a 3-4-5 offset of the load gives 200 N · 5 mm = 1000 N·mm unbalanced.
    share = holding.load_share(200.0, A40, 0.5, positions_mm=[[3.0, 4.0, 7.0]], load_point_mm=(0.0, 0.0, 0.0))
    assert_allclose(share.cup_forces_n, [200.0])
    assert_allclose(share.unbalanced_moment_nmm, 1000.0)
    # 200 · 1e4 / (0.5 · 1256.637) = 3183.099 mbar: more than the atmosphere can give; reported as is.
    assert_allclose(share.required_vacuum_mbar, 3183.099, rtol=1e-6)


def test_rigid_needs_positions_and_positive_ngoi():
    with pytest.raises(InvalidInput) as err:
        holding.load_share(100.0, A40 * np.ones(3), 1.0, distribution="rigid")
    assert err.value.errors[0]["field"] == "positions_mm"
    with pytest.raises(InvalidInput) as err:
        holding.load_share(100.0, A40, [1.0, 0.0], positions_mm=[[0.0, 0.0], [1.0, 0.0]])
    assert err.value.errors[0]["field"] == "ngoi"


@settings(max_examples=200, deadline=None)
@given(
    points=st.lists(st.tuples(st.floats(-500, 500), st.floats(-500, 500)), min_size=3, max_size=12),
    diameters=st.lists(st.floats(10.0, 100.0), min_size=12, max_size=12),
    load=st.tuples(st.floats(-200, 200), st.floats(-200, 200)),
    force=st.floats(1.0, 1e4),
)
def test_rigid_balances_force_and_moments(points, diameters, load, force):
    xy = np.array(points)
    area = holding.cup_area_mm2(np.array(diameters[: len(points)]))
    forces, unbalanced = holding.rigid_load_distribution_n(force, area, xy, load)
    # Nearly collinear layouts carry shares far larger than F in both directions; rounding then
    # scales with Σ|F_i|, not with F.
    gross = np.abs(forces).sum()
    assert math.isclose(forces.sum(), force, rel_tol=1e-9, abs_tol=1e-9 * gross)
    # Moments about the load point: balanced up to the part the layout cannot carry.
    moment = ((xy - np.array(load)) * forces[:, None]).sum(axis=0)
    assert np.linalg.norm(moment) <= unbalanced + 1e-7 * gross * (1.0 + np.abs(xy).max() + np.abs(load).max())


# A real GA layout: three 40 mm cups almost on a line through the load point (the origin).
NEAR_LINE = np.array([[0.0, 0.0], [-0.4957011742096258, 88.60616597573305],
                      [0.49813969368483263, -88.61088695243217]])


def test_rigid_near_collinear_three_cups_is_solved_exactly():
    # The origin is 1.2 µm off the line through the outer cups (x at y = 0: −0.4957 + 0.5·0.9938
    # ≈ 0.0012 mm), so J has λ_2/λ_1 ≈ 6·10⁻¹¹ > 10⁻¹²: not singular. Three non-collinear points
    # fix the plane, and F = [F, 0, 0] satisfies ΣF = F and Σ F x = Σ F y = 0 (the load sits on
    # cup 0): that is the unique solution. Δp_req = F / A = 66.645 / 1256.637 mm² = 530.344 mbar.
    force, area = 66.645, math.pi * 40.0 ** 2 / 4
    forces, unbalanced = holding.rigid_load_distribution_n(force, area, NEAR_LINE, (0.0, 0.0))
    assert_allclose(forces, [force, 0.0, 0.0], atol=1e-9)
    assert unbalanced == 0.0
    assert_allclose(forces @ NEAR_LINE, [0.0, 0.0], atol=1e-9)
    share = holding.load_share(force, area, 1.0, positions_mm=NEAR_LINE, load_point_mm=(0.0, 0.0))
    assert_allclose(share.required_vacuum_mbar, 530.3440591, rtol=1e-8)
    # the criterion is scale- and translation-free: the same layout in metres·1000 and moved
    for scale, shift in ((1000.0, (0.0, 0.0)), (1.0, (1500.0, -2500.0))):
        moved, _ = holding.rigid_load_distribution_n(force, area, NEAR_LINE * scale + shift, np.array(shift))
        assert_allclose(moved, [force, 0.0, 0.0], atol=1e-7)


def test_rigid_exactly_collinear_three_cups_off_the_line():
    # Cups at y = −100, 0, 100 on x = 0 (rank 1), load 300 N at (10, 50): along the line
    # F_i = F·(1/3 + 50·y_i/20000) = 100 + 75·y_i/100 → 25, 100, 175 N; across it the cups have no
    # lever, so 300 N · 10 mm = 3000 N·mm is reported unbalanced.
    xy = [[0.0, -100.0], [0.0, 0.0], [0.0, 100.0]]
    forces, unbalanced = holding.rigid_load_distribution_n(300.0, A40, xy, (10.0, 50.0))
    assert_allclose(forces, [25.0, 100.0, 175.0], rtol=1e-12)
    assert_allclose(unbalanced, 3000.0, rtol=1e-12)
    # a layout 10⁻⁷ of its length wide counts as a line too (λ_2/λ_1 ≈ 10⁻¹⁴ ≤ 10⁻¹²)
    thin = [[0.0, -100.0], [1e-5, 0.0], [0.0, 100.0]]
    forces, unbalanced = holding.rigid_load_distribution_n(300.0, A40, thin, (10.0, 50.0))
    assert_allclose(forces, [25.0, 100.0, 175.0], rtol=1e-9)
    assert_allclose(unbalanced, 3000.0, rtol=1e-6)


def test_rigid_required_vacuum_of_many_layouts_by_hand():
    # Three cups of 1000 mm² on a circle of 100 mm about the load point share 120 N equally:
    # 40 N / (nGOI 1 · 1000 mm²) · 1e4 = 400 mbar. With the first cup on nGOI 0.5 it still
    # carries 40 N (the forces do not depend on nGOI) and needs 800 mbar. Two cups at (±100, 20)
    # leave 120 N · 20 mm unbalanced: no vacuum holds, inf. Two cups at (±100, 0) on the
    # load point: 60 N each, 600 mbar.
    angles = np.array([np.pi / 2, 7 * np.pi / 6, 11 * np.pi / 6])
    ring = 100.0 * np.column_stack([np.cos(angles), np.sin(angles)])
    layouts = np.stack([ring, ring])
    got = holding.rigid_required_vacuum_mbar(120.0, 1000.0, [[1.0, 1.0, 1.0], [0.5, 1.0, 1.0]], layouts)
    assert_allclose(got, [400.0, 800.0], rtol=1e-12)
    pairs = np.array([[[-100.0, 20.0], [100.0, 20.0]], [[-100.0, 0.0], [100.0, 0.0]]])
    got = holding.rigid_required_vacuum_mbar(120.0, 1000.0, 1.0, pairs)
    assert got[0] == math.inf
    assert_allclose(got[1], 600.0, rtol=1e-12)
    # a perturbed cup off the graspable surface (nGOI 0) that carries load: not held
    got = holding.rigid_required_vacuum_mbar(120.0, 1000.0, [[0.0, 1.0, 1.0]], ring[None])
    assert got[0] == math.inf


def test_rigid_rounding_level_moment_is_exactly_zero():
    # The load on the line of exactly collinear cups: whatever eigh leaves is rounding, not tilt.
    for load_x in (0.0, 37.0, -99.0):
        share = holding.load_share(200.0, A40, 1.0, positions_mm=[[100.0, 0.0], [-100.0, 0.0], [10.0, 0.0]],
                                   load_point_mm=(load_x, 0.0))
        assert share.unbalanced_moment_nmm == 0.0 and not share.tilts
    # the load point 2 µm off the line of two cups: 200 N · 2e-3 mm = 0.4 N·mm, twice the tolerance
    # F · 1 µm (holding.UNBALANCED_OFFSET_TOLERANCE_MM): the part tilts
    share = holding.load_share(200.0, A40, 1.0, positions_mm=[[100.0, 0.0], [-100.0, 0.0]], load_point_mm=(0.0, 2e-3))
    assert share.tilts and share.unbalanced_moment_nmm == pytest.approx(0.4, rel=1e-9)


def test_a_moment_below_the_load_tolerance_is_balanced():
    # 0.5 µm and 1e-7 mm off the line (200 N · 5e-4 mm = 0.1 N·mm, 2e-5 N·mm: the residue a GA
    # layout of two cups symmetric about the centre of mass left): below F · 1 µm, balanced; the
    # cups share the load equally, Δp_req = 100 N / (nGOI · A40) · 1e4 as on the line
    for offset_mm in (5e-4, 1e-7):
        share = holding.load_share(200.0, A40, 1.0, positions_mm=[[100.0, 0.0], [-100.0, 0.0]],
                                   load_point_mm=(0.0, offset_mm))
        assert share.unbalanced_moment_nmm == 0.0 and not share.tilts
        assert_allclose(share.cup_forces_n, [100.0, 100.0], rtol=1e-9)
        assert share.required_vacuum_mbar == pytest.approx(100.0 / A40 * 1e4, rel=1e-9)
    # the tolerance scales with the load: the same 0.5 µm offset under 2000 N is 1 N·mm, still balanced
    share = holding.load_share(2000.0, A40, 1.0, positions_mm=[[100.0, 0.0], [-100.0, 0.0]], load_point_mm=(0.0, 5e-4))
    assert not share.tilts
    # the batch form used for the perturbed layouts: finite below the tolerance, inf above
    pairs = np.array([[[-100.0, 5e-4], [100.0, 5e-4]], [[-100.0, 2e-3], [100.0, 2e-3]]])
    got = holding.rigid_required_vacuum_mbar(200.0, A40, 1.0, pairs)
    assert got[0] == pytest.approx(100.0 / A40 * 1e4, rel=1e-9) and got[1] == math.inf


@pytest.mark.parametrize("force, area, field", [
    (float("nan"), 1000.0, "required_force_n"),
    (0.0, 1000.0, "required_force_n"),
    (100.0, [1000.0, 0.0], "area_mm2"),
])
def test_rigid_distribution_rejects_impossible_input(force, area, field):
    with pytest.raises(InvalidInput) as err:
        holding.rigid_load_distribution_n(force, area, [[100.0, 0.0], [-100.0, 0.0]])
    assert err.value.errors[0]["field"] == field


def test_an_underflowing_ngoi_area_product_is_invalid_input():
    # nGOI 5e-324 on a 0.1 mm cup: each factor > 0, the product 0 mm², which divided F_req (a 500).
    area = math.pi * 0.1**2 / 4
    for distribution, positions in (("sum", None), ("rigid", [[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]])):
        with pytest.raises(InvalidInput) as exc:
            holding.load_share(10.0, area, [1.0, 5e-324, 1.0], distribution=distribution, positions_mm=positions)
        assert (exc.value.errors[0]["field"], exc.value.errors[0]["cup_index"]) == ("ngoi", 1)

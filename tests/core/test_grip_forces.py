"""Holding under a general load and jaws (docs/model.md §11) against hand-derived numbers, the
vendors' formulas and an independent computation: a brute-force search over Δp whose feasibility
test is a different LP (the friction polygon by its 16 facets instead of its vertices, the normal
loads by a direct 3 × 3 solve instead of the centroid/eigen form)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import linprog

from gripdb.core import grip_forces as G

G0 = 9.81
SQUARE = np.array([[50.0, 50.0], [-50.0, 50.0], [-50.0, -50.0], [50.0, -50.0]])


def _hold(xy, area, ngoi, wrench, s1=1.5, s2=1.5, mu=0.5):
    return G.cup_holding(xy, area, ngoi, wrench, safety_falling_off=s1, safety_sliding=s2, friction_coefficient=mu)


# --- presets reduce to Schmalz's load cases (cups around the centre of mass, h = 0) ------------

def test_case_one_schmalz_example_1363_n():
    # 61.33 kg · (9.81 + 5) · 1.5 = 1362.446 N (Schmalz: 1363 N); 4 cups of 1000 mm² = 0.4 N/mbar
    w = G.load_wrench(61.33, [0, 0, 5.0], [0, 0, -G0], [0, 0, 0])
    r = _hold(SQUARE, 1000.0, 1.0, w)
    assert_allclose(r.required_vacuum_mbar * 0.4, 61.33 * 14.81 * 1.5, rtol=1e-9)
    assert round(r.required_vacuum_mbar * 0.4) == 1362
    assert r.binding == "falling_off"
    assert_allclose(r.friction_force_n, 0.0)


def test_case_two_schmalz():
    # Σ V = S·m·(g + a/μ) = 1.5 · 61.33 · (9.81 + 10) = 1822.43 N, a along x (a polygon vertex: exact)
    w = G.load_wrench(61.33, [5.0, 0, 0], [0, 0, -G0], [0, 0, 0])
    r = _hold(SQUARE, 1000.0, 1.0, w)
    assert_allclose(r.required_vacuum_mbar * 0.4, 1.5 * 61.33 * (G0 + 5.0 / 0.5), rtol=1e-7)
    assert r.binding == "slipping"
    assert_allclose(r.friction_force_n.sum(axis=0), [1.5 * 61.33 * 5.0, 0.0], atol=1e-6)
    # each seal at the limit: |T_i| = μ N_i
    assert_allclose(np.hypot(*r.friction_force_n.T), 0.5 * r.pressing_force_n, rtol=1e-6)


def test_case_three_schmalz():
    # cup vertical: g and a in the plane; Σ V = (m/μ)·(g + a)·S = 61.33/0.5 · 14.81 · 1.5 = 2724.89 N
    w = G.load_wrench(61.33, [0, -5.0, 0], [0, G0, 0], [0, 0, 0])
    r = _hold(SQUARE, 1000.0, 1.0, w)
    assert_allclose(r.required_vacuum_mbar * 0.4, 61.33 / 0.5 * 14.81 * 1.5, rtol=1e-7)
    assert r.binding == "slipping"
    assert_allclose(r.normal_load_n, 0.0, atol=1e-9)


# --- hand-derived cases ----------------------------------------------------------------------

def test_two_cup_peel_by_hand():
    # cups at x = ±L, A = 2000 mm² (c = 0.2 N/mbar), m = 5 kg, lateral a = 8 m/s² along +x, centre of
    # mass h = 200 mm below: F = (40, 0, 49.05) N, M = c × F = (0, −h·m·a, 0) = (0, −8000, 0) N·mm.
    # Σ s = S1·m·g, Σ x·s = −S1·M_y: s_± = S1·(m g/2 ± h m a/(2L)); with S1 = 1.5, L = 60:
    # s_+ = 1.5·(24.525 + 66.667) = 136.79 N → Δp_fall = 683.94 mbar.
    # slipping alone: 2·c·Δp ≥ S2·m·a/μ + S1·m·g = 2·40/0.6 + 73.575 → Δp = 517.27 mbar. Peel binds.
    L, h, m, a = 60.0, 200.0, 5.0, 8.0
    xy = np.array([[-L, 0.0], [L, 0.0]])
    w = G.load_wrench(m, [a, 0, 0], [0, 0, -G0], [0, 0, -h])
    r = _hold(xy, 2000.0, 1.0, w, s1=1.5, s2=2.0, mu=0.6)
    s_plus = 1.5 * (m * G0 / 2 + h * m * a / (2 * L))
    assert_allclose(r.normal_load_n, [1.5 * (m * G0 / 2 - h * m * a / (2 * L)), s_plus], rtol=1e-9)
    assert_allclose(r.required_vacuum_mbar, s_plus / 0.2, rtol=1e-7)
    assert r.binding == "falling_off" and r.binding_cup == 1
    assert_allclose(r.pressing_force_n[1], 0.0, atol=1e-6)
    # the same without depth: the peel moment is gone and slipping binds at 517.27 mbar
    flat = _hold(xy, 2000.0, 1.0, G.load_wrench(m, [a, 0, 0], [0, 0, -G0], [0, 0, 0]), s1=1.5, s2=2.0, mu=0.6)
    assert_allclose(flat.required_vacuum_mbar, (2 * m * a / 0.6 + 1.5 * m * G0) / (2 * 0.2), rtol=1e-7)
    assert flat.binding == "slipping"


def test_pure_torsion_on_two_cups_side_by_side_slips():
    # cups at x = ±L, torque T about z and the weight: T_2y = −T_1y = S2·T/(2L) (y is a polygon
    # vertex: exact), N_i = c·Δp − S1·m g/2 ≥ |T_iy|/μ → Δp = (S1·m g/2 + S2·T/(2Lμ))/c.
    L, torque, m = 50.0, 2000.0, 2.0
    xy = np.array([[-L, 0.0], [L, 0.0]])
    w = G.Wrench(np.array([0.0, 0.0, m * G0]), np.array([0.0, 0.0, torque]))
    r = _hold(xy, 1000.0, 1.0, w, s1=1.5, s2=2.0, mu=0.5)
    assert_allclose(r.required_vacuum_mbar, (1.5 * m * G0 / 2 + 2.0 * torque / (2 * L * 0.5)) / 0.1, rtol=1e-7)
    assert r.binding == "slipping"
    assert_allclose(r.friction_force_n[:, 1], [-2.0 * torque / (2 * L), 2.0 * torque / (2 * L)], rtol=1e-6)


def test_torsion_from_an_offset_centre_of_mass_by_hand():
    # COM at (e, 0, 0) on the cups' line, lateral a along y: F = (0, m a, m g), M_z = e·m·a.
    # T_2y = S2 m a (1 + e/L)/2, s_2 = S1 m g (1 + e/L)/2 → Δp = (1 + e/L)(S1 m g + S2 m a/μ)/(2c).
    L, e, m, a = 80.0, 30.0, 4.0, 6.0
    xy = np.array([[-L, 0.0], [L, 0.0]])
    w = G.load_wrench(m, [0, a, 0], [0, 0, -G0], [e, 0, 0])
    r = _hold(xy, 1500.0, 1.0, w, s1=1.5, s2=2.0, mu=0.5)
    assert_allclose(r.required_vacuum_mbar, (1 + e / L) * (1.5 * m * G0 + 2.0 * m * a / 0.5) / (2 * 0.15), rtol=1e-7)
    assert r.binding == "slipping"


def test_cups_on_a_line_under_a_moment_about_it_are_infeasible():
    # the centre of mass beside the line of the cups (y = 0): the moment about x cannot be reacted
    xy = np.array([[-50.0, 0.0], [0.0, 0.0], [50.0, 0.0]])
    w = G.load_wrench(3.0, [0, 0, 0], [0, 0, -G0], [0, 20.0, 0])
    r = _hold(xy, 1000.0, 1.0, w)
    assert math.isinf(r.required_vacuum_mbar) and r.binding is None
    assert "tilts" in r.infeasible
    assert_allclose(r.unbalanced_moment_nmm, 1.5 * 3.0 * G0 * 20.0, rtol=1e-9)


def test_one_cup_under_torsion_is_infeasible():
    w = G.Wrench(np.array([0.0, 0.0, 10.0]), np.array([0.0, 0.0, 50.0]))
    r = _hold(np.array([[0.0, 0.0]]), 1000.0, 1.0, w)
    assert math.isinf(r.required_vacuum_mbar) and "torsion" in r.infeasible


# --- against an independent computation ----------------------------------------------------

def _shares_direct(xy, area, wrench, s1):
    """s_i = A_i(α + β_x x_i + β_y y_i) from the three balances of §11, solved as written."""
    rows = np.array([[area.sum(), (area * xy[:, 0]).sum(), (area * xy[:, 1]).sum()],
                     [(area * xy[:, 1]).sum(), (area * xy[:, 0] * xy[:, 1]).sum(), (area * xy[:, 1] ** 2).sum()],
                     [-(area * xy[:, 0]).sum(), -(area * xy[:, 0] ** 2).sum(), -(area * xy[:, 0] * xy[:, 1]).sum()]])
    rhs = s1 * np.array([wrench.force_n[2], wrench.moment_nmm[0], wrench.moment_nmm[1]])
    alpha, bx, by = np.linalg.solve(rows, rhs)
    return area * (alpha + bx * xy[:, 0] + by * xy[:, 1])


def _holds_at(dp, xy, capacity, shares, in_plane, torsion, mu):
    """Feasibility at a fixed Δp, by the polygon's 16 facets: u_k·T_i ≤ μ N_i cos(π/16)."""
    n = len(capacity)
    pressing = capacity * dp - shares
    if np.any(pressing < -1e-9):
        return False
    theta = (2 * np.arange(16) + 1) * np.pi / 16
    a_ub = np.zeros((16 * n, 2 * n))
    for i in range(n):
        a_ub[16 * i:16 * (i + 1), 2 * i] = np.cos(theta)
        a_ub[16 * i:16 * (i + 1), 2 * i + 1] = np.sin(theta)
    b_ub = np.repeat(mu * np.maximum(pressing, 0.0) * math.cos(math.pi / 16), 16)
    a_eq = np.zeros((3, 2 * n))
    a_eq[0, 0::2] = 1.0
    a_eq[1, 1::2] = 1.0
    a_eq[2, 0::2] = -xy[:, 1]
    a_eq[2, 1::2] = xy[:, 0]
    res = linprog(np.zeros(2 * n), A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=[in_plane[0], in_plane[1], torsion],
                  bounds=[(None, None)] * (2 * n), method="highs-ipm")
    return res.status == 0


def _brute_force_mbar(xy, area, ngoi, wrench, s1, s2, mu):
    capacity = ngoi * area * 1e-4
    shares = _shares_direct(xy, area, wrench, s1)
    in_plane, torsion = s2 * wrench.force_n[:2], s2 * wrench.moment_nmm[2]
    low, high = 0.0, 50.0
    while not _holds_at(high, xy, capacity, shares, in_plane, torsion, mu):       # scan up to a feasible Δp
        low, high = high, high * 1.5
    for _ in range(40):                                                           # then bisect
        mid = 0.5 * (low + high)
        low, high = (low, mid) if _holds_at(mid, xy, capacity, shares, in_plane, torsion, mu) else (mid, high)
    return high, shares


@pytest.mark.parametrize("seed", range(6))
def test_lp_matches_brute_force_search(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 7))             # three or more cups off a line carry any tilting moment
    xy = rng.uniform(-120, 120, (n, 2))
    area = rng.uniform(500, 3000, n)
    ngoi = rng.uniform(0.6, 1.0, n)
    com = np.array([rng.uniform(-20, 20), rng.uniform(-20, 20), rng.uniform(-150, 0)])
    acc = np.array([rng.uniform(-10, 10), rng.uniform(-10, 10), rng.uniform(0, 10)])
    w = G.load_wrench(rng.uniform(1, 20), acc, [0, 0, -G0], com)
    s1, s2, mu = 1.5, 2.0, float(rng.uniform(0.3, 0.8))
    r = G.cup_holding(xy, area, ngoi, w, safety_falling_off=s1, safety_sliding=s2, friction_coefficient=mu)
    assert r.infeasible is None
    expected, shares = _brute_force_mbar(xy, area, ngoi, w, s1, s2, mu)
    assert_allclose(r.normal_load_n, shares, rtol=1e-7, atol=1e-7 * np.abs(shares).max())
    assert_allclose(r.required_vacuum_mbar, expected, rtol=1e-5)
    # the answer's forces balance the load and stay in their polygons
    assert_allclose(r.friction_force_n.sum(axis=0), s2 * w.force_n[:2], atol=1e-5 * (1 + np.abs(w.force_n).max()))
    torsion = (xy[:, 0] * r.friction_force_n[:, 1] - xy[:, 1] * r.friction_force_n[:, 0]).sum()
    assert_allclose(torsion, s2 * w.moment_nmm[2], atol=1e-4 * (1 + abs(w.moment_nmm).max()))
    assert np.all(r.pressing_force_n >= -1e-6)
    assert np.all(np.hypot(*r.friction_force_n.T) <= mu * r.pressing_force_n * (1 + 1e-6) + 1e-6)


@pytest.mark.parametrize("seed", range(4))
def test_worst_direction_is_the_exhaustive_maximum(seed):
    # every direction solved alone (one LP each, no basis shared) against the search over all 16
    rng = np.random.default_rng(7 + seed)
    base = np.array([[60.0, 40.0], [-60.0, 40.0], [-60.0, -40.0], [60.0, -40.0], [0.0, 0.0]])
    xy = base + rng.normal(0.0, 4.0, base.shape)
    area = rng.uniform(800, 2000, 5)
    wrenches = G.lateral_wrenches(6.0, [0, 0, 2.0], [0, 0, -G0], [3.0, 2.0, -rng.uniform(0, 150)], 10.0)
    k, worst = G.cup_holding_worst(xy, area, 1.0, wrenches, safety_falling_off=1.5, safety_sliding=1.5,
                                   friction_coefficient=0.5)
    each = [_hold(xy, area, 1.0, w).required_vacuum_mbar for w in wrenches]
    assert_allclose(worst.required_vacuum_mbar, max(each), rtol=1e-9)
    assert each[k] == pytest.approx(max(each), rel=1e-9)
    # the worst direction's forces (from the one LP of all directions) carry its load in their polygons
    t, w = worst.friction_force_n, wrenches[k]
    assert_allclose(t.sum(axis=0), 1.5 * w.force_n[:2], atol=1e-6 * (1 + np.abs(w.force_n).max()))
    assert_allclose((xy[:, 0] * t[:, 1] - xy[:, 1] * t[:, 0]).sum(), 1.5 * w.moment_nmm[2],
                    atol=1e-5 * (1 + np.abs(w.moment_nmm).max()))
    assert np.all(np.hypot(*t.T) <= 0.5 * worst.pressing_force_n * (1 + 1e-6) + 1e-6)


def test_worst_direction_against_the_brute_force_search():
    rng = np.random.default_rng(3)
    xy = rng.uniform(-100, 100, (4, 2))
    area = rng.uniform(800, 2000, 4)
    wrenches = G.lateral_wrenches(5.0, [0, 0, 0], [0, 0, -G0], [5.0, -5.0, -60.0], 8.0)
    _, worst = G.cup_holding_worst(xy, area, 1.0, wrenches, safety_falling_off=1.5, safety_sliding=2.0,
                                   friction_coefficient=0.5)
    brute = max(_brute_force_mbar(xy, area, np.ones(4), w, 1.5, 2.0, 0.5)[0] for w in wrenches)
    assert_allclose(worst.required_vacuum_mbar, brute, rtol=1e-5)


def test_lateral_on_a_deep_centre_of_mass_raises_the_vacuum_by_the_peel_moment():
    # square of 4 cups (A = 1000 mm², c = 0.1 N/mbar), half-width 50 mm, Σ A x² = 1e7 mm⁴; a lateral
    # a in direction θ on a COM h deep: Σ s·p = S1·h·m·a·(cos θ, sin θ), so
    # s_i = S1·(m g/4 + h·m·a·(x_i cos θ + y_i sin θ)/1e4), largest at 45°: 50·√2 instead of 50.
    m, a, h = 4.0, 10.0, 150.0
    wrenches = G.lateral_wrenches(m, [0, 0, 0], [0, 0, -G0], [0, 0, -h], a)
    k, deep = G.cup_holding_worst(SQUARE, 1000.0, 1.0, wrenches, safety_falling_off=1.5, safety_sliding=1.5,
                                  friction_coefficient=0.5)
    _, flat = G.cup_holding_worst(SQUARE, 1000.0, 1.0, G.lateral_wrenches(m, [0, 0, 0], [0, 0, -G0], [0, 0, 0], a),
                                  safety_falling_off=1.5, safety_sliding=1.5, friction_coefficient=0.5)
    # h = 0: Schmalz's case II, Σ V = S·m·(g + a/μ) (every searched direction is a polygon vertex)
    assert_allclose(flat.required_vacuum_mbar * 0.4, 1.5 * m * (G0 + a / 0.5), rtol=1e-7)
    assert flat.binding == "slipping"
    diagonal = 1.5 * (m * G0 / 4 + h * m * a * 50.0 * math.sqrt(2) / 1e4) / 0.1      # 783.6 mbar
    assert deep.required_vacuum_mbar == pytest.approx(diagonal, rel=1e-9)
    assert deep.binding == "falling_off" and k % 4 == 2                               # 45°, 135°, …
    assert deep.required_vacuum_mbar > flat.required_vacuum_mbar


# --- jaws --------------------------------------------------------------------------------------

def test_equation_two_by_hand():
    # F_res = 2 kg · (9.81 + 5) = 29.62 N, S = 2, μ = 0.3:
    # α = 0: F_G = 2·29.62 / (2·0.3) = 98.733 N
    # α = 10°: 2·(0.3·cos 10° − sin 10°) = 2·(0.295442 − 0.173648) = 0.243588 → 243.197 N
    assert_allclose(G.jaw_gripping_force_n(29.62, safety_factor=2, friction_coefficient=0.3, jaw_angle_deg=0),
                    98.7333, rtol=1e-5)
    assert_allclose(G.jaw_gripping_force_n(29.62, safety_factor=2, friction_coefficient=0.3, jaw_angle_deg=10),
                    243.197, rtol=1e-5)
    # μ cos α ≤ sin α: 0.3·cos 20° = 0.2819 < sin 20° = 0.342: no grip by friction
    assert math.isinf(G.jaw_gripping_force_n(29.62, safety_factor=2, friction_coefficient=0.3, jaw_angle_deg=20))


def test_three_finger_grasp_of_a_cylinder_by_hand():
    # vertical cylinder r = 40 mm, fingers at 0°, 120°, 240° at the centre of mass's height, normals
    # radial inward; weight only. By symmetry each finger carries m g S/3 upward by friction, at most
    # μ F_G (vertical is a polygon vertex in each finger's tangent basis): F_G = S m g/(3 μ).
    m, s, mu, r = 3.0, 2.0, 0.4, 40.0
    phi = np.radians([0.0, 120.0, 240.0])
    points = np.column_stack([r * np.cos(phi), r * np.sin(phi), np.zeros(3)])
    normals = -points / r
    w = G.load_wrench(m, [0, 0, 0], [0, 0, -G0], [0, 0, 0])
    answer = G.contact_forces(points, normals, mu, w, safety_factor=s)
    assert_allclose(answer.gripping_force_n, s * m * G0 / (3 * mu), rtol=1e-7)            # 49.05 N
    assert_allclose(answer.contact_force_n[:, 2], s * m * G0 / 3, rtol=1e-6)
    assert_allclose(answer.contact_force_n[:, :2], answer.gripping_force_n * normals[:, :2], atol=1e-6)
    assert_allclose(answer.friction_utilisation, 1.0, rtol=1e-6)


def test_parallel_jaws_as_contacts_agree_with_equation_two():
    m, a, s, mu = 2.0, 5.0, 2.0, 0.3
    points = np.array([[30.0, 0, 0], [-30.0, 0, 0]])
    w = G.load_wrench(m, [0, 0, a], [0, 0, -G0], [0, 0, 0])
    answer = G.contact_forces(points, [[-1.0, 0, 0], [1.0, 0, 0]], mu, w, safety_factor=s)
    assert_allclose(answer.gripping_force_n, G.jaw_gripping_force_n(m * (G0 + a), safety_factor=s,
                                                                     friction_coefficient=mu, jaw_angle_deg=0),
                    rtol=1e-7)


def test_contacts_that_cannot_hold_say_so():
    # frictionless parallel jaws cannot carry the weight
    w = G.load_wrench(1.0, [0, 0, 0], [0, 0, -G0], [0, 0, 0])
    answer = G.contact_forces([[30.0, 0, 0], [-30.0, 0, 0]], [[-1.0, 0, 0], [1.0, 0, 0]], 0.0, w, safety_factor=1.5)
    assert math.isinf(answer.gripping_force_n) and answer.infeasible
    # nor one finger, whatever its friction
    one = G.contact_forces([[-30.0, 0, 0]], [[1.0, 0, 0]], 0.8, w, safety_factor=1.5)
    assert math.isinf(one.gripping_force_n) and one.infeasible


def test_tangent_basis_rule():
    t1, t2 = G.tangent_basis([-1.0, 0.0, 0.0])       # least aligned: y (first of y, z) → t1 = y × n = z
    assert_allclose(t1, [0, 0, 1])
    assert_allclose(t2, [0, 1, 0])


def test_many_layouts_at_once_agree_with_one_at_a_time():
    rng = np.random.default_rng(11)
    base = np.array([[60.0, 40.0], [-60.0, 40.0], [-60.0, -40.0], [60.0, -40.0], [0.0, 0.0]])
    layouts = base[None] + rng.normal(0.0, 3.0, (12, 5, 2))
    ngoi = rng.uniform(0.7, 1.0, (12, 5))
    ngoi[3, 2] = 0.0                                   # a cup off the graspable surface: holds nothing
    wrenches = G.lateral_wrenches(6.0, [0, 0, 3.0], [0, 0, -G0], [5.0, 0.0, -60.0], 9.0)
    out = G.layouts_required_vacuum_mbar(layouts, 1200.0, ngoi, wrenches, safety_falling_off=1.5,
                                         safety_sliding=2.0, friction_coefficient=0.5)
    for s in range(12):
        if s == 3:
            assert math.isinf(out[s])
            continue
        # each layout and direction alone: one LP each, no basis shared
        each = [G.cup_holding(layouts[s], 1200.0, ngoi[s], w, safety_falling_off=1.5, safety_sliding=2.0,
                              friction_coefficient=0.5).required_vacuum_mbar for w in wrenches]
        assert out[s] == pytest.approx(max(each), rel=1e-7)


def test_more_layouts_than_one_chunk():
    rng = np.random.default_rng(5)
    base = np.array([[80.0, 0.0], [-40.0, 70.0], [-40.0, -70.0]])
    layouts = base[None] + rng.normal(0.0, 2.0, (G._LAYOUT_CHUNK + 44, 3, 2))
    wrench = G.load_wrench(3.0, [6.0, 2.0, 0.0], [0, 0, -G0], [4.0, -3.0, -40.0])
    out = G.layouts_required_vacuum_mbar(layouts, 1000.0, 1.0, [wrench], safety_falling_off=1.5,
                                         safety_sliding=2.0, friction_coefficient=0.5)
    assert out.shape == (G._LAYOUT_CHUNK + 44,)
    for s in (0, G._LAYOUT_CHUNK - 1, G._LAYOUT_CHUNK, G._LAYOUT_CHUNK + 43):
        assert out[s] == pytest.approx(_hold(layouts[s], 1000.0, 1.0, wrench, s2=2.0).required_vacuum_mbar, rel=1e-7)

"""Ejector curve, leak throughput, evacuation with leak and valve rules (docs/model.md §8).

The references are independent of gripdb.core.pneumatics.curve: adaptive quadrature
(scipy.integrate.quad over np.interp of the points), Eq. 4 in its paper form, and numbers
derived by hand in the comments.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from gripdb.core.errors import InvalidInput
from gripdb.core.pneumatics import curve as cv

P_N = 1013.25                      # mbar, the normal litre's reference
EPS = np.finfo(float).eps


def random_case(rng: np.random.Generator) -> dict:
    """A random valid curve (2–12 points, some flat or nearly flat segments), V, q and an interval
    [Δp_1, Δp_2] below the reachable vacuum."""
    n = int(rng.integers(2, 13))
    vac = np.concatenate([[0.0], np.sort(rng.uniform(1.0, 950.0, n - 1))])
    vac[-1] = max(vac[-1], vac[-2] + 1.0) if n > 2 else vac[-1]
    q0 = rng.uniform(5.0, 500.0)                                    # Nl/min at 0 mbar
    drops = rng.uniform(0.0, 1.0, n - 1)
    drops[rng.random(n - 1) < 0.25] = 0.0                           # flat segments (b = 0)
    drops[rng.random(n - 1) < 0.15] = 1e-9                          # nearly flat (b → 0)
    flow = q0 * np.concatenate([[1.0], 1.0 - np.cumsum(drops) / (drops.sum() + rng.uniform(0.0, 1.0))])
    flow[-1] = 0.0
    flow = np.minimum.accumulate(flow)
    leak = 0.0 if rng.random() < 0.2 else rng.uniform(0.0, 0.9) * q0 * 1000.0 / 60.0   # Ncm³/s
    volume = rng.uniform(10.0, 5000.0)
    return dict(vac=vac, flow=flow, leak=leak, volume=volume)


def quad_time(vac, flow, volume, leak, lo, hi) -> float:
    """(V/p_n)·∫ dΔp/(Q(Δp) − q) by adaptive quadrature, breaking at the curve's points."""
    def integrand(dp: float) -> float:
        return 1.0 / (np.interp(dp, vac, flow) * 1000.0 / 60.0 - leak)
    inner = [float(p) for p in vac if lo < p < hi]
    value, _ = quad(integrand, lo, hi, points=inner or None, epsabs=0.0, epsrel=1e-12, limit=500)
    return volume / P_N * value


def reach_by_bisection(vac, flow, leak) -> float:
    g = lambda dp: np.interp(dp, vac, flow) * 1000.0 / 60.0 - leak   # noqa: E731
    lo, hi = 0.0, float(vac[-1])
    if g(0.0) <= 0.0:
        return 0.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if g(mid) > 0.0 else (lo, mid)
    return hi


# --- §8.3 against quadrature -------------------------------------------------------------------

def test_evacuation_time_matches_quadrature_on_random_curves():
    rng = np.random.default_rng(20261217)
    cases = [random_case(rng) for _ in range(80)]
    for c in cases:
        curve = cv.EjectorCurve(c["vac"], c["flow"])
        reach = cv.reachable_vacuum_mbar(curve, c["leak"])
        assert reach == pytest.approx(reach_by_bisection(c["vac"], c["flow"], c["leak"]), rel=1e-9, abs=1e-9)
        if reach <= 0.0:
            continue
        hi = reach * rng.uniform(0.05, 0.98)
        lo = hi * rng.uniform(0.0, 0.95)
        expected = quad_time(c["vac"], c["flow"], c["volume"], c["leak"], lo, hi)
        got = cv.evacuation_time_s(curve, c["volume"], c["leak"], lo, hi)
        assert got == pytest.approx(expected, rel=1e-6), c
        # the grid's forms on the same configuration
        f = cv.cumulative_time_s(curve, c["volume"], c["leak"], [lo, hi])
        assert f[0, 1] == pytest.approx(quad_time(c["vac"], c["flow"], c["volume"], c["leak"], 0.0, hi), rel=1e-6)
        t_r = cv.reevacuation_time_s(curve, c["volume"], c["leak"], [hi], [lo])
        assert t_r[0, 0, 0] == pytest.approx(expected, rel=1e-6)
        assert f[0, 1] - f[0, 0] == pytest.approx(expected, rel=1e-6)


def test_many_configurations_with_different_curves_at_once():
    rng = np.random.default_rng(7)
    cases = [random_case(rng) for _ in range(50)]
    curves = [cv.EjectorCurve(c["vac"], c["flow"]) for c in cases]
    volume = np.array([c["volume"] for c in cases])
    leak = np.array([c["leak"] for c in cases])
    axis = np.array([0.0, 50.0, 150.0, 300.0, 450.0, 600.0, 800.0, 940.0])
    minima = np.array([0.0, 120.0, 299.0, 599.5])
    stack = cv.stack_curves(curves)
    f = cv.cumulative_time_s(stack, volume, leak, axis)
    t_r = cv.reevacuation_time_s(stack, volume, leak, axis, minima)
    reach = cv.reachable_vacuum_mbar(stack, leak)
    assert f.shape == (50, 8) and t_r.shape == (50, 8, 4) and reach.shape == (50,)
    for k, c in enumerate(cases):
        assert reach[k] == pytest.approx(reach_by_bisection(c["vac"], c["flow"], c["leak"]), rel=1e-9, abs=1e-9)
        for t, dp in enumerate(axis):
            if dp >= reach[k]:
                assert f[k, t] == math.inf and np.all(t_r[k, t][minima <= dp] == math.inf)
                continue
            assert f[k, t] == pytest.approx(quad_time(c["vac"], c["flow"], c["volume"], c["leak"], 0.0, dp),
                                            rel=1e-6, abs=1e-300)
            for m, dp_min in enumerate(minima):
                if dp_min > dp:
                    assert math.isnan(t_r[k, t, m])
                else:
                    ref = quad_time(c["vac"], c["flow"], c["volume"], c["leak"], dp_min, dp) if dp_min < dp else 0.0
                    assert t_r[k, t, m] == pytest.approx(ref, rel=1e-6, abs=1e-300)
    # take(): the rows of a stack, as the grid picks each configuration's ejector
    picked = stack.take([3, 3, 0])
    assert np.array_equal(cv.cumulative_time_s(picked, volume[[3, 3, 0]], leak[[3, 3, 0]], axis), f[[3, 3, 0]])


def test_small_hysteresis_direct_form_and_the_cancellation_of_the_difference():
    # One segment, Q from 60 to 0 Nl/min over 0…900 mbar (1000 → 0 Ncm³/s), q = 0, V = 1013.25 cm³
    # (V/p_n = 1): g(Δp) = 1000·(900 − Δp)/900 and T(a → b) = 0.9·ln((900 − a)/(900 − b)).
    curve = cv.EjectorCurve([0.0, 900.0], [60.0, 0.0])
    for dp_min, h in ((600.0, 1e-6), (850.0, 1e-4), (100.0, 1e-3)):
        dp = dp_min + h
        expected = 0.9 * math.log1p((dp - dp_min) / (900.0 - dp))
        direct = cv.reevacuation_time_s(curve, P_N, 0.0, [dp], [dp_min])[0, 0, 0]
        assert direct == pytest.approx(expected, rel=1e-12)
        assert cv.evacuation_time_s(curve, P_N, 0.0, dp_min, dp) == pytest.approx(expected, rel=1e-12)
        f = cv.cumulative_time_s(curve, P_N, 0.0, [dp_min, dp])[0]
        # the difference is within the bound its docstring states: a few ε·F(Δp), absolute
        assert abs((f[1] - f[0]) - expected) <= 16 * EPS * f[1]
    # across a breakpoint (300 mbar) with a small hysteresis, the direct form stays exact:
    # Q = 1000 → 400 Ncm³/s on 0…300, 400 → 0 on 300…900, q = 0, V/p_n = 1.
    curve = cv.EjectorCurve([0.0, 300.0, 900.0], [60.0, 24.0, 0.0])
    a, b = 300.0 - 1e-5, 300.0 + 1e-5
    # g(a) = 400 + 600·1e-5/300, g(b) = 400·(600 − 1e-5)/600; on each side ln-form by hand
    expected = (300.0 / 600.0) * math.log1p(600.0 * 1e-5 / 300.0 / 400.0) \
        + (600.0 / 400.0) * math.log1p(1e-5 / (600.0 - 1e-5))
    assert cv.reevacuation_time_s(curve, P_N, 0.0, [b], [a])[0, 0, 0] == pytest.approx(expected, rel=1e-10)


# --- the constant model is Eq. 4 --------------------------------------------------------------

@pytest.mark.parametrize("ambient", [1013.25, 980.0])
def test_constant_curve_gives_eq4(ambient):
    s_l_min, kev, volume_cm3 = 45.0, 1.3, 750.0
    curve = cv.constant_curve(s_l_min, kev, ambient)
    assert curve.max_vacuum_mbar == ambient
    targets = np.array([1e-3, 1.0, 100.0, 400.0, 750.0, 900.0, ambient - 1.0])
    v_l, s_l_s = volume_cm3 / 1000.0, s_l_min / 60.0
    # Eq. 4, its logarithm as log1p(Δp/(p_a − Δp)): np.log of a ratio near 1 is itself off by ~1e-11
    eq4 = kev * v_l * np.log1p(targets / (ambient - targets)) / s_l_s
    got = cv.evacuation_time_s(curve, volume_cm3, 0.0, 0.0, targets)
    np.testing.assert_allclose(got, eq4, rtol=1e-12)
    np.testing.assert_allclose(cv.cumulative_time_s(curve, volume_cm3, 0.0, targets)[0], eq4, rtol=1e-12)
    # t_R of §4: k_ev·V·ln((p_a − Δp_min)/(p_a − Δp))/S
    minima = np.array([0.0, 50.0, 399.0])
    t_r = cv.reevacuation_time_s(curve, volume_cm3, 0.0, targets, minima)[0]
    paper = kev * v_l * np.log1p((targets[:, None] - minima[None, :]) / (ambient - targets[:, None])) / s_l_s
    ok = minima[None, :] < targets[:, None]
    np.testing.assert_allclose(t_r[ok], paper[ok], rtol=1e-12)


# --- vendor check of §8.1 ---------------------------------------------------------------------

def test_piab_type_curve_evacuates_one_litre_to_70_kpa_in_2_94_s():
    # 1.34/0.73/0.55/0.35/0.23/0.17/0.13/0.08 Nl/s at 0…70 kPa (0…700 mbar, 100 mbar steps),
    # ×60 → Nl/min. The data stop at 70 kPa with 0.08 Nl/s; a closing point (800 mbar, 0) makes it a
    # valid curve and does not touch [0, 700]. With q = 0, V = 1 l = 1000 cm³, each 100 mbar segment
    # takes (V/p_n)·100·ln(Q_j/Q_j+1)/(Q_j − Q_j+1), Q in Ncm³/s = 1000 × Nl/s:
    #   1.34→0.73  ln 1.83562 = 0.607380 / 0.61 = 0.995706
    #   0.73→0.55  ln 1.32727 = 0.283126 / 0.18 = 1.572924
    #   0.55→0.35  ln 1.57143 = 0.451985 / 0.20 = 2.259926
    #   0.35→0.23  ln 1.52174 = 0.419854 / 0.12 = 3.498782
    #   0.23→0.17  ln 1.35294 = 0.302281 / 0.06 = 5.038015
    #   0.17→0.13  ln 1.30769 = 0.268264 / 0.04 = 6.706600
    #   0.13→0.08  ln 1.62500 = 0.485508 / 0.05 = 9.710156
    #   Σ = 29.782107 (s per 1000 Nl/s… i.e. per Nl/s); × 100 mbar / 1013.25 mbar × 1 l → 2.939265 s
    nl_s = [1.34, 0.73, 0.55, 0.35, 0.23, 0.17, 0.13, 0.08, 0.0]
    curve = cv.EjectorCurve(np.arange(9) * 100.0, np.array(nl_s) * 60.0)
    t = cv.evacuation_time_s(curve, 1000.0, 0.0, 0.0, 700.0)
    assert abs(t - 2.939265) < 1e-3 * 2.939265
    assert abs(t - 2.94) < 1e-3 * 2.94          # the figure quoted in docs/model.md §8.1


# --- §8.2 -------------------------------------------------------------------------------------

def test_leak_throughput_is_the_inverse_scaling_as_a_flow():
    # two cups of 20 and 10 mbar/s measured with 85 cm³: q = 30·85/1013.25 = 2.516654 Ncm³/s
    assert cv.leak_throughput_ncm3_s([20.0, 10.0], 85.0) == pytest.approx(30.0 * 85.0 / 1013.25, rel=1e-15)
    q = cv.leak_throughput_ncm3_s(np.array([[20.0, 10.0], [5.0, 0.0]]), 85.0)
    np.testing.assert_allclose(q, [2550.0 / 1013.25, 425.0 / 1013.25], rtol=1e-15)
    # L_sys = q·p_n/V: in 600 cm³ the 30 mbar/s at 85 cm³ drain 30·85/600 = 4.25 mbar/s
    assert cv.leak_throughput_ncm3_s(30.0) * P_N / 600.0 == pytest.approx(4.25, rel=1e-14)
    with pytest.raises(InvalidInput):
        cv.leak_throughput_ncm3_s([-1.0])


# --- reachable vacuum by hand -----------------------------------------------------------------

# 60/30/12/0 Nl/min at 0/200/500/800 mbar = 1000/500/200/0 Ncm³/s
HAND_CURVE = cv.EjectorCurve([0.0, 200.0, 500.0, 800.0], [60.0, 30.0, 12.0, 0.0])


def test_reachable_vacuum_at_and_between_breakpoints():
    assert cv.reachable_vacuum_mbar(HAND_CURVE, 500.0) == 200.0          # q = Q_1 exactly: Δp_1
    assert cv.reachable_vacuum_mbar(HAND_CURVE, 200.0) == 500.0          # q = Q_2
    # q = 350 between Q_1 = 500 and Q_2 = 200: Q = 500 − (Δp − 200) → 350 at 350 mbar
    assert cv.reachable_vacuum_mbar(HAND_CURVE, 350.0) == pytest.approx(350.0, rel=1e-15)
    # q = 50 on the last segment: Q = 200·(800 − Δp)/300 = 50 → Δp = 725 mbar
    assert cv.reachable_vacuum_mbar(HAND_CURVE, 50.0) == pytest.approx(725.0, rel=1e-15)
    assert cv.reachable_vacuum_mbar(HAND_CURVE, 0.0) == 800.0            # Δp_max
    assert cv.reachable_vacuum_mbar(HAND_CURVE, 1000.0) == 0.0           # q = Q_0: nothing
    assert cv.reachable_vacuum_mbar(HAND_CURVE, 5000.0) == 0.0
    many = cv.reachable_vacuum_mbar(HAND_CURVE, np.array([500.0, 350.0, 0.0]))
    np.testing.assert_allclose(many, [200.0, 350.0, 800.0], rtol=1e-15)
    # a flat stretch at exactly q: the smallest Δp with Q ≤ q is its start
    flat = cv.EjectorCurve([0.0, 200.0, 500.0, 800.0], [60.0, 30.0, 30.0, 0.0])
    assert cv.reachable_vacuum_mbar(flat, 500.0) == 200.0


def test_targets_at_or_beyond_the_reachable_vacuum_are_never_reached():
    # q = 500 Ncm³/s → Δp_reach = 200 mbar. On [0, 200), g = 500 − 2.5·Δp; T(0 → 199) =
    # (V/p_n)·200/500·ln(500/2.5)... with V/p_n = 1: ∫ dΔp/(500 − 2.5Δp) = ln(500/(500 − 2.5·199))/2.5
    v = P_N
    assert cv.evacuation_time_s(HAND_CURVE, v, 500.0, 0.0, 199.0) == pytest.approx(math.log(500.0 / 2.5) / 2.5,
                                                                                 rel=1e-13)
    assert cv.evacuation_time_s(HAND_CURVE, v, 500.0, 0.0, 200.0) == math.inf
    assert cv.evacuation_time_s(HAND_CURVE, v, 500.0, 150.0, 600.0) == math.inf
    assert cv.evacuation_time_s(HAND_CURVE, v, 0.0, 0.0, 800.0) == math.inf          # Q(Δp_max) = 0
    assert cv.evacuation_time_s(HAND_CURVE, v, 0.0, 300.0, 300.0) == 0.0
    f = cv.cumulative_time_s(HAND_CURVE, v, 500.0, [199.0, 200.0, 700.0])[0]
    assert math.isfinite(f[0]) and f[1] == math.inf and f[2] == math.inf
    t_r = cv.reevacuation_time_s(HAND_CURVE, v, 500.0, [200.0, 700.0], [100.0])
    assert np.all(t_r == math.inf)
    with pytest.raises(InvalidInput) as err:
        cv.evacuation_time_s(HAND_CURVE, v, 0.0, 300.0, 200.0)
    assert err.value.errors[0]["field"] == "to_mbar"


# --- valves (§8.4) and reasons (§8.5) ---------------------------------------------------------

def test_pulses_and_on_time_with_switching():
    assert cv.pulse_count(3, 0.0) == 3 and cv.pulse_count(3, 0.2) == 4 and cv.pulse_count(3, 1e-300) == 4
    np.testing.assert_array_equal(cv.pulse_count([0, 2, 5], [0.0, 1.0, 0.0]), [0, 3, 5])
    # t_E = 0.5, t_R = 0.1, x = 3, z = 0.5, t_sw = 0.01: 0.5 + 3.5·0.1 + (1 + 4)·0.01 = 0.9 s
    assert cv.valve_on_time_s(0.5, 0.1, 3, 0.5, 0.01) == pytest.approx(0.9, rel=1e-15)
    # z = 0: N_p = x = 3 → 0.5 + 0.3 + 4·0.01 = 0.84 s; t_sw = 0 is Eq. 10's t_on
    assert cv.valve_on_time_s(0.5, 0.1, 3, 0.0, 0.01) == pytest.approx(0.84, rel=1e-15)
    assert cv.valve_on_time_s(0.5, 0.1, 3, 0.5, 0.0) == pytest.approx(0.85, rel=1e-15)
    with pytest.raises(InvalidInput):
        cv.valve_on_time_s(0.5, 0.1, 3, 0.5, -0.01)


def test_hysteresis_rule_at_its_boundary():
    assert cv.hysteresis_allowed(100.0, 90.0, 10.0)              # equal allowed
    assert not cv.hysteresis_allowed(100.0, 90.5, 10.0)          # just beyond
    assert cv.hysteresis_allowed(100.0, 89.5, 10.0)
    assert cv.hysteresis_allowed(100.0, 99.999, 0.0)             # 0 switches the rule off
    np.testing.assert_array_equal(cv.hysteresis_allowed(np.array([[100.0], [50.0]]), np.array([90.0, 95.0]), 10.0),
                                  [[True, False], [False, False]])


def test_switching_frequency_rule_at_its_boundary():
    assert cv.switching_allowed(0.3, 0.2, 2.0)                   # 1/0.5 s = 2 Hz: equal allowed
    assert not cv.switching_allowed(0.3, 0.199, 2.0)             # 2.004 Hz
    assert cv.switching_allowed(0.01, 0.001, None)               # None switches it off
    assert cv.switching_allowed(math.inf, 0.2, 2.0)              # no leak: never switches again
    np.testing.assert_array_equal(cv.switching_allowed([0.3, 0.3, math.nan], [0.2, 0.1, 0.2], 2.0),
                                  [True, False, False])
    with pytest.raises(InvalidInput):
        cv.switching_allowed(0.3, 0.2, 0.0)


def test_reason_precedence_is_the_order_of_model_8_5():
    assert cv.REASON_PRECEDENCE == ("minimum_not_below_target", "above_ejector_max", "leak_exceeds_suction",
                                    "hysteresis_below_minimum", "target_not_reached_in_process_time",
                                    "switching_too_frequent", "below_required_minimum")


# --- validation names the point --------------------------------------------------------------

@pytest.mark.parametrize(("vac", "flow", "field", "limit"), [
    ([5.0, 100.0, 200.0], [10.0, 5.0, 0.0], "ejector_curve.0.vacuum_mbar", {"eq": 0.0}),
    ([0.0, 100.0, 100.0, 200.0], [10.0, 5.0, 4.0, 0.0], "ejector_curve.2.vacuum_mbar", {"gt": 100.0}),
    ([0.0, 100.0, 90.0, 200.0], [10.0, 5.0, 4.0, 0.0], "ejector_curve.2.vacuum_mbar", {"gt": 100.0}),
    ([0.0, 100.0, 200.0, 300.0], [10.0, 5.0, 6.0, 0.0], "ejector_curve.2.suction_flow_nl_min", {"le": 5.0}),
    ([0.0, 100.0, 200.0], [10.0, -1.0, 0.0], "ejector_curve.1.suction_flow_nl_min", {"ge": 0.0}),
    ([0.0, 100.0, 200.0, 300.0], [10.0, 5.0, 4.0, 1.0], "ejector_curve.3.suction_flow_nl_min", {"eq": 0.0}),
    ([0.0, 100.0, 200.0], [0.0, 0.0, 0.0], "ejector_curve.0.suction_flow_nl_min", {"gt": 0.0}),
])
def test_validation_names_the_offending_point(vac, flow, field, limit):
    with pytest.raises(InvalidInput) as err:
        cv.EjectorCurve(np.array(vac), np.array(flow))
    first = err.value.errors[0]
    assert first["field"] == field and first["limit"] == limit and "problem" in first and "value" in first


def test_validation_of_shape_and_finiteness():
    with pytest.raises(InvalidInput) as err:
        cv.validate_curve([0.0], [0.0])
    assert err.value.errors[0] == {"field": "ejector_curve", "value": 1, "problem": "too few points",
                                   "limit": {"min_items": 2}}
    with pytest.raises(InvalidInput) as err:
        cv.validate_curve([0.0, 100.0, 200.0], [10.0, 0.0])
    assert err.value.errors[0]["field"] == "ejector_curve"
    for bad, field in ((([0.0, math.nan, 200.0], [10.0, 5.0, 0.0])), "ejector_curve.1.vacuum_mbar"), \
                      ((([0.0, 100.0, 200.0], [10.0, math.inf, 0.0])), "ejector_curve.1.suction_flow_nl_min"):
        with pytest.raises(InvalidInput) as err:
            cv.validate_curve(*bad)
        assert err.value.errors[0]["field"] == field and err.value.errors[0]["problem"] == "not finite"
    vac, flow = cv.validate_curve([0, 100, 200], [10, 5, 0])
    assert vac.dtype == float and flow.tolist() == [10.0, 5.0, 0.0]
    curve = cv.EjectorCurve(vac, flow)
    assert curve.max_vacuum_mbar == 200.0 and not curve.vacuum_mbar.flags.writeable

"""The cycle with ejector curves, leak equilibrium and valve rules (docs/model.md §8) against an
independent implementation, hand-derived numbers and the rules' boundaries.

The independent implementation below shares no code with gripdb.core.pneumatics: times by adaptive
quadrature (scipy.integrate.quad over np.interp of the curve's points), the leak equilibrium by
bisection, Eqs. 6–10 and §8.4 written out literally (Δt, y, z, then N_p = x + [z > 0]), and the
reason by walking §8.5's list in order.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from gripdb.core import pneumatics as pn
from gripdb.core.pneumatics import curve as cv
from gripdb.errors import InvalidInput

P_N = 1013.25                      # mbar, the normal litre's reference
HAND = dict(dead_volume_cm3=600.0, system_leak_rate_mbar_s=50.0, suction_flow_l_min=60.0,
            air_consumption_l_min=120.0, target_mbar=600.0, minimum_mbar=500.0, ambient_mbar=1000.0,
            evacuation_factor=1.3, process_time_s=5.0)


# --- the independent implementation ------------------------------------------------------------

def _quad_time(vac, flow, volume_cm3, leak_ncm3_s, lo, hi):
    """(V/p_n)·∫_lo^hi dΔp/(Q(Δp) − q), s, by adaptive quadrature breaking at the curve's points."""
    if hi <= lo:
        return 0.0
    inner = [float(p) for p in vac if lo < p < hi]
    value, _ = quad(lambda dp: 1.0 / (np.interp(dp, vac, flow) * 1000.0 / 60.0 - leak_ncm3_s), lo, hi,
                    points=inner or None, epsabs=0.0, epsrel=1e-13, limit=500)
    return volume_cm3 / P_N * value


def _reach_by_bisection(vac, flow, leak_ncm3_s):
    g = lambda dp: np.interp(dp, vac, flow) * 1000.0 / 60.0 - leak_ncm3_s   # noqa: E731
    if g(0.0) <= 0.0:
        return 0.0
    lo, hi = 0.0, float(vac[-1])
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if g(mid) > 0.0 else (lo, mid)
    return hi


def independent(case):
    """(reason, t_on, N_p) of one operating point by §4/§8 written out (None where undefined)."""
    v, leak, pa = case["dead_volume_cm3"], case["system_leak_rate_mbar_s"], case["ambient_mbar"]
    dp, dp_min, t_p = case["target_mbar"], case["minimum_mbar"], case["process_time_s"]
    q = leak * v / P_N                                                           # §8.2, Ncm³/s
    curve = case.get("ejector_curve")
    if curve is None:
        tau = case["evacuation_factor"] * (v / 1000.0) / (case["suction_flow_l_min"] / 60.0)
        # the equivalent curve Q = (S/k_ev)(p_a − Δp)/p_n of §8.1, its equilibrium by bisection
        eq_vac = np.array([0.0, pa])
        eq_flow = np.array([case["suction_flow_l_min"] / case["evacuation_factor"] * pa / P_N, 0.0])
        reach = _reach_by_bisection(eq_vac, eq_flow, q) if leak > 0 else pa
        t_e = tau * math.log(pa / (pa - dp))                                     # Eq. 4
        t_r = tau * math.log((pa - dp_min) / (pa - dp))
        max_vac = case.get("max_vacuum_mbar", math.inf)
    else:
        vac, flow = curve.vacuum_mbar, curve.suction_flow_nl_min
        reach = _reach_by_bisection(vac, flow, q)
        max_vac = min(case.get("max_vacuum_mbar", math.inf), float(vac[-1]))
        t_e = _quad_time(vac, flow, v, q, 0.0, dp) if dp < reach else math.inf
        t_r = _quad_time(vac, flow, v, q, dp_min, dp) if dp < reach else math.inf
    h_min, f_max = case.get("min_hysteresis_mbar", 0.0), case.get("max_switching_hz") or math.inf
    t_sw = case.get("switching_time_s", 0.0)
    defined = dp_min < dp and dp <= max_vac and dp < reach and t_p > t_e
    t_on = n_p = period = None
    if defined:
        if leak > 0:
            t_l = (dp - dp_min) / leak
            period = t_l + t_r
            x = math.floor((t_p - t_e) / period)                                 # Eq. 7
            dt = (t_p - t_e) - x * period
            z = 0.0 if dt < t_l else (dt - t_l) / t_r                            # Eqs. 8/9
            n_p = x + (1 if z > 0 else 0)                                        # §8.4
        else:
            x, z, n_p = 0, 0.0, 0
        t_on = t_e + (x + z) * t_r + (1 + n_p) * t_sw                           # Eq. 10 + §8.4
    rules = [("minimum_not_below_target", dp_min >= dp), ("above_ejector_max", dp > max_vac),
             ("leak_exceeds_suction", dp >= reach), ("hysteresis_below_minimum", dp - dp_min < h_min),
             ("target_not_reached_in_process_time", not t_p > t_e),
             ("switching_too_frequent", period is not None and 1.0 / period > f_max),
             ("below_required_minimum", dp_min < case.get("required_minimum_mbar", 0.0))]
    reason = next((name for name, failed in rules if failed), "ok")
    return reason, t_on, n_p


def random_curve(rng):
    n = int(rng.integers(2, 10))
    vac = np.concatenate([[0.0], np.sort(rng.uniform(20.0, 950.0, n - 1))])
    if n > 2:
        vac[-1] = max(vac[-1], vac[-2] + 5.0)
    drops = rng.uniform(0.0, 1.0, n - 1)
    drops[rng.random(n - 1) < 0.2] = 0.0                                         # flat segments
    flow = rng.uniform(10.0, 300.0) * np.concatenate([[1.0], 1.0 - np.cumsum(drops) / (drops.sum() + 0.3)])
    flow[-1] = 0.0
    return cv.EjectorCurve(vac, np.minimum.accumulate(flow))


def random_case(rng, with_curve):
    case = dict(dead_volume_cm3=rng.uniform(20.0, 3000.0),
                system_leak_rate_mbar_s=0.0 if rng.random() < 0.1 else float(np.exp(rng.uniform(-2.0, 6.0))),
                air_consumption_l_min=rng.uniform(10.0, 300.0), ambient_mbar=1013.25, evacuation_factor=1.3,
                process_time_s=rng.uniform(0.5, 30.0), switching_time_s=rng.choice([0.0, 0.01, 0.05]),
                min_hysteresis_mbar=rng.choice([0.0, 10.0, 40.0]),
                max_switching_hz=rng.choice([None, 2.0, 0.5]),
                required_minimum_mbar=rng.choice([0.0, rng.uniform(100.0, 500.0)]))
    if with_curve:
        case["ejector_curve"] = random_curve(rng)
        top = float(case["ejector_curve"].max_vacuum_mbar)
    else:
        case["suction_flow_l_min"] = rng.uniform(5.0, 300.0)
        case["max_vacuum_mbar"] = rng.uniform(500.0, 950.0)
        top = case["max_vacuum_mbar"]
    case["target_mbar"] = rng.uniform(0.05 * top, min(top * 1.05, 1000.0))
    case["minimum_mbar"] = case["target_mbar"] - rng.uniform(1.0, case["target_mbar"])
    return case


# --- the calculator's model against the independent one ------------------------------------------

@pytest.mark.parametrize("with_curve", [True, False])
def test_cycle_agrees_with_an_independent_implementation(with_curve):
    rng = np.random.default_rng(13 + with_curve)
    reasons = set()
    for _ in range(400):
        case = random_case(rng, with_curve)
        expected_reason, expected_t_on, expected_pulses = independent(case)
        got = pn.evaluate_cycle(**case)
        reasons.add(got.reason)
        assert got.reason == expected_reason, case
        if expected_t_on is None:
            assert got.ejector_on_time_s is None and got.air_consumption_l is None
            continue
        assert got.ejector_on_time_s == pytest.approx(expected_t_on, rel=1e-6), case
        assert got.air_consumption_l == pytest.approx(expected_t_on * case["air_consumption_l_min"] / 60.0, rel=1e-6)
        assert got.pulses == expected_pulses, case
    # the random cases reach every rule (else the comparison proves less than it seems)
    assert reasons >= {"ok", "leak_exceeds_suction", "hysteresis_below_minimum", "switching_too_frequent",
                       "below_required_minimum", "target_not_reached_in_process_time"}, reasons


def test_constant_model_with_the_rules_off_is_eqs_4_to_10():
    # The hand cycle of tests/core/test_pneumatics.py: t_E = 0.7147068 s, t_on = 1.0 s, C = 2.0 l;
    # the leak equilibrium p_a − L·τ = 1000 − 50·0.78 = 961 mbar is above the target.
    r = pn.evaluate_cycle(**HAND)
    assert r.feasible and r.pulses == 2 and r.reachable_vacuum_mbar == pytest.approx(961.0, rel=1e-12)
    assert r.ejector_on_time_s == pytest.approx(1.0, rel=1e-9) and r.air_consumption_l == pytest.approx(2.0, rel=1e-9)
    # the constant model given as its equivalent curve (§8.1) with no leak: Eq. 4 exactly
    curve = cv.constant_curve(60.0, 1.3, 1000.0)
    r = pn.evaluate_cycle(**{**HAND, "suction_flow_l_min": None, "ejector_curve": curve,
                             "system_leak_rate_mbar_s": 0.0})
    assert r.evacuation_time_s == pytest.approx(0.78 * math.log(1000.0 / 400.0), rel=1e-12)


def test_switching_time_adds_one_response_per_switch_on_by_hand():
    # t_P = 5 s: x = 1, z = 0.639 > 0 → N_p = 2; t_on = 1.0 + (1 + 2)·0.01 = 1.03 s, C = 2.06 l
    r = pn.evaluate_cycle(**HAND, switching_time_s=0.01)
    assert r.pulses == 2 and r.ejector_on_time_s == pytest.approx(1.03, rel=1e-9)
    assert r.air_consumption_l == pytest.approx(2.06, rel=1e-9)
    # t_P = 4 s: x = 1, z = 0 → N_p = 1; t_on = 0.8887588 + 2·0.01 = 0.9087588 s
    r = pn.evaluate_cycle(**{**HAND, "process_time_s": 4.0}, switching_time_s=0.01)
    assert r.pulses == 1 and r.ejector_on_time_s == pytest.approx(0.9087588, rel=1e-6)
    # no leak: the first evacuation only, one switch-on: t_E + t_sw
    r = pn.evaluate_cycle(**{**HAND, "system_leak_rate_mbar_s": 0.0}, switching_time_s=0.01)
    assert r.pulses == 0 and r.ejector_on_time_s == pytest.approx(0.7147068 + 0.01, rel=1e-6)


def test_hysteresis_rule_at_its_boundary():
    # Δp − Δp_min = 100 mbar: h_min = 100 allowed, a hair more is not; the cycle is still computed
    assert pn.evaluate_cycle(**HAND, min_hysteresis_mbar=100.0).feasible
    r = pn.evaluate_cycle(**HAND, min_hysteresis_mbar=100.000001)
    assert r.reason == "hysteresis_below_minimum" and r.air_consumption_l == pytest.approx(2.0, rel=1e-9)


def test_switching_frequency_rule_at_its_boundary():
    # period t_L + t_R = 2 + 0.1740520 s: f_max equal to 1/period is allowed, a hair less is not
    base = pn.evaluate_cycle(**HAND)
    f = 1.0 / (base.leak_phase_time_s + base.reevacuation_time_s)
    assert f == pytest.approx(1.0 / 2.1740520, rel=1e-6)
    assert pn.evaluate_cycle(**HAND, max_switching_hz=f).feasible
    assert pn.evaluate_cycle(**HAND, max_switching_hz=float(np.nextafter(f, 0.0))).reason == "switching_too_frequent"


def test_a_leak_larger_than_the_suction_is_infeasible_under_the_constant_model():
    # τ = 0.78 s: Δp_reach = 1000 − L·0.78; L = 600 mbar/s → 532 mbar < 600 (the target)
    r = pn.evaluate_cycle(**{**HAND, "system_leak_rate_mbar_s": 600.0})
    assert r.reason == "leak_exceeds_suction" and r.evacuation_time_s is None and r.air_consumption_l is None
    assert r.reachable_vacuum_mbar == pytest.approx(532.0, rel=1e-12)
    # at L = 512.8205 mbar/s the equilibrium is the target itself: still not reached (Δp ≥ Δp_reach)
    assert pn.evaluate_cycle(**{**HAND, "system_leak_rate_mbar_s": 400.0 / 0.78}).reason == "leak_exceeds_suction"
    assert pn.evaluate_cycle(**{**HAND, "system_leak_rate_mbar_s": 500.0}).reason != "leak_exceeds_suction"


def test_curve_or_suction_flow_one_of_them():
    curve = cv.constant_curve(60.0, 1.3, 1000.0)
    with pytest.raises(InvalidInput):
        pn.evaluate_cycle(**HAND, ejector_curve=curve)
    with pytest.raises(InvalidInput):
        pn.evaluate_cycle(**{**HAND, "suction_flow_l_min": None})


# --- the grid: the same model, cell by cell ------------------------------------------------------

def test_grid_with_curves_and_valves_equals_the_scalar_cell_by_cell():
    rng = np.random.default_rng(8)
    k = 9
    curves = [random_curve(rng) if i % 3 else None for i in range(k)]          # constant and curve mixed
    spec = dict(dead_volume_cm3=rng.uniform(50.0, 2000.0, k),
                system_leak_rate_mbar_s=np.concatenate([[3000.0, 0.0, 800.0, 0.0], np.exp(rng.uniform(-1.0, 5.5, k - 4))]),
                suction_flow_l_min=rng.uniform(10.0, 200.0, k), air_consumption_l_min=rng.uniform(20.0, 200.0, k),
                process_time_s=rng.uniform(1.0, 20.0, k), max_vacuum_mbar=rng.uniform(600.0, 950.0, k),
                required_minimum_mbar=rng.uniform(0.0, 300.0, k),
                switching_time_s=rng.choice([0.0, 0.01], k), min_hysteresis_mbar=rng.choice([0.0, 10.0, 30.0], k),
                max_switching_hz=rng.choice([math.inf, 2.0, 0.7], k))
    # leak-free with a curve and a switching time (1), and without (3): the kernel's special rows
    spec["switching_time_s"][[1, 3]] = 0.01
    spec["max_switching_hz"][1] = 2.0
    target = np.arange(50.0, 951.0, 25.0)
    minimum = np.arange(0.0, 900.0, 20.0)
    grid = pn.evaluate_grid(**spec, ejector_curves=curves, target_mbar=target, minimum_mbar=minimum,
                            block_cells=4096)
    seen = set()
    for c in range(k):
        one = {name: float(v[c]) for name, v in spec.items()}
        one["max_switching_hz"] = None if math.isinf(one["max_switching_hz"]) else one["max_switching_hz"]
        if curves[c] is not None:
            one.update(suction_flow_l_min=None, ejector_curve=curves[c])
        for t, dp in enumerate(target):
            for m, dp_min in enumerate(minimum):          # all cells, Δp_min ≥ Δp included
                r = pn.evaluate_cycle(**one, target_mbar=dp, minimum_mbar=dp_min)
                seen.add(r.reason)
                assert pn.REASONS[grid.reason[c, t, m]] == r.reason, (c, dp, dp_min)
                if r.air_consumption_l is None:
                    assert math.isnan(grid.air_consumption_l[c, t, m])
                else:
                    assert grid.air_consumption_l[c, t, m] == pytest.approx(r.air_consumption_l, rel=1e-12)
                    assert grid.pulses[c, t, m] == r.pulses
        assert grid.reachable_vacuum_mbar[c] == pytest.approx(
            pn.evaluate_cycle(**one, target_mbar=60.0, minimum_mbar=10.0).reachable_vacuum_mbar, rel=1e-12)
    assert seen >= {"ok", "minimum_not_below_target", "leak_exceeds_suction", "hysteresis_below_minimum", "switching_too_frequent",
                    "below_required_minimum", "above_ejector_max"}, seen


def test_grid_without_curves_and_rules_is_unchanged_bit_for_bit():
    spec = dict(dead_volume_cm3=[600.0, 60.0, 300.0], system_leak_rate_mbar_s=[50.0, 0.0, 5.0],
                suction_flow_l_min=60.0, air_consumption_l_min=120.0, target_mbar=np.arange(100.0, 901.0, 50.0),
                minimum_mbar=np.arange(0.0, 851.0, 50.0), process_time_s=3.0, ambient_mbar=1000.0)
    plain = pn.evaluate_grid(**spec)
    off = pn.evaluate_grid(**spec, ejector_curves=[None, None, None], switching_time_s=0.0,
                           min_hysteresis_mbar=0.0, max_switching_hz=math.inf)
    np.testing.assert_array_equal(plain.air_consumption_l, off.air_consumption_l)
    np.testing.assert_array_equal(plain.reason, off.reason)

"""The calculators with ejector curves, leak equilibrium and valve rules (issue 13, docs/model.md §8),
against hand-derived numbers, on SQLite and PostgreSQL.

The hand curve: one segment from 60 Nl/min (1000 Ncm³/s) at 0 mbar to 0 at 900 mbar. One cup with
L_ref = 100 mbar/s measured at V_ref = 1013.25 cm³ in V = 1013.25 cm³ (V/p_n = 1 cm³/mbar): the leak
passes q = L_ref·V_ref/p_n = 100 Ncm³/s and L_sys = 100 mbar/s. g(Δp) = Q − q = 900 − (10/9)·Δp
Ncm³/s, zero at Δp_reach = 810 mbar, and T(a → b) = ∫ dΔp/g = 0.9·ln(g(a)/g(b)) s:
    t_E = 0.9·ln(900/233.333) = 1.2149340 s;  t_R(500 → 600) = 0.9·ln(344.444/233.333) = 0.3505183 s
    t_L = 100/100 = 1 s;  t_P = 5 s: hold 3.7850660, period 1.3505183 → x = 2, Δt = 1.0840294 ≥ t_L →
    z = 0.2397289 > 0, N_p = 3;  t_on = t_P − (x + 1)·t_L + (1 + N_p)·t_sw = 2 + 4·0.01 = 2.04 s
    (Eq. 6 in the Eq. 9 branch); C_EJ = 120 l/min = 2 l/s → C = 4.08 l; 1/(t_L + t_R) = 0.7404565 Hz.
"""

from __future__ import annotations

import math

import pytest

from tests.api.test_calculations import URL, problem_fields
from tests.conftest import WRITE

CURVE = [{"vacuum_mbar": 0.0, "suction_flow_nl_min": 60.0}, {"vacuum_mbar": 900.0, "suction_flow_nl_min": 0.0}]
HAND = dict(cup_count=1, dead_volume_cm3=1013.25, leak_rate_mbar_s=100.0, leak_reference_volume_cm3=1013.25,
            ejector_curve=CURVE, air_consumption_l_min=120.0, target_mbar=600.0, minimum_mbar=500.0,
            process_time_s=5.0, switching_time_s=0.01)


def air(client, **over):
    body = {k: v for k, v in {**HAND, **over}.items() if v is not None}
    return client.post(f"{URL}/air-consumption", json=body)


def test_curve_with_leak_and_switching_by_hand(client):
    resp = air(client)
    assert resp.status_code == 200, resp.text
    out = resp.json()
    assert out["feasible"] and out["reason"] == "ok"
    assert out["leak_throughput_ncm3_s"] == pytest.approx(100.0, rel=1e-12)
    assert out["reachable_vacuum_mbar"] == pytest.approx(810.0, rel=1e-12)
    assert out["evacuation_time_s"] == pytest.approx(0.9 * math.log(900.0 / (900.0 - 600.0 / 0.9)), rel=1e-9)
    assert out["reevacuation_time_s"] == pytest.approx(0.9 * math.log((900.0 - 500.0 / 0.9) / (900.0 - 600.0 / 0.9)),
                                                       rel=1e-9)
    assert out["full_cycles"] == 2 and out["pulses"] == 3
    assert out["ejector_on_time_s"] == pytest.approx(2.04, rel=1e-9)
    assert out["air_consumption_l"] == pytest.approx(4.08, rel=1e-9)
    assert out["switching_frequency_hz"] == pytest.approx(0.7404565, rel=1e-6)
    assert out["ejector"]["ejector_model"] == "curve" and out["ejector"]["max_vacuum_mbar"] == 900.0


def test_valve_rules_at_their_boundaries(client):
    assert air(client, min_hysteresis_mbar=100.0).json()["reason"] == "ok"             # equal allowed
    out = air(client, min_hysteresis_mbar=100.5).json()
    assert out["reason"] == "hysteresis_below_minimum" and out["air_consumption_l"] == pytest.approx(4.08, rel=1e-9)
    assert air(client, max_switching_hz=0.75).json()["reason"] == "ok"                 # 0.7405 Hz ≤ 0.75
    assert air(client, max_switching_hz=0.74).json()["reason"] == "switching_too_frequent"
    # 0 and null switch the rules off: the time of the pulses only remains
    off = air(client, switching_time_s=0.0, min_hysteresis_mbar=0.0, max_switching_hz=None).json()
    assert off["ejector_on_time_s"] == pytest.approx(2.0, rel=1e-9)


def test_targets_at_or_beyond_the_leak_equilibrium_are_not_reached(client):
    out = air(client, target_mbar=810.0, minimum_mbar=700.0).json()
    assert out["reason"] == "leak_exceeds_suction" and out["evacuation_time_s"] is None
    assert out["air_consumption_l"] is None
    # just below it the target is reached, slowly: g(809) = 1.11 Ncm³/s, t_E = 0.9·ln(900/1.11) = 6.03 s
    assert air(client, target_mbar=809.0, minimum_mbar=700.0, process_time_s=20.0).json()["reason"] == "ok"


def test_a_leak_larger_than_the_suction_is_infeasible_under_the_constant_model(client):
    # The case: 10 000 mbar/s per cup against 30 l/min. Four cups, V = 100 cm³, V_ref = 85:
    # L_sys = 4·10 000·85/100 = 34 000 mbar/s; τ = 1.3·0.1/0.5 = 0.26 s; Δp_reach = 1013.25 − 8840 < 0.
    out = air(client, ejector_curve=None, switching_time_s=None, suction_flow_l_min=30.0, max_vacuum_mbar=850.0,
               cup_count=4, dead_volume_cm3=100.0, leak_rate_mbar_s=10_000.0, leak_reference_volume_cm3=85.0,
               target_mbar=600.0, minimum_mbar=500.0).json()
    assert out["feasible"] is False and out["reason"] == "leak_exceeds_suction"
    assert out["ejector"]["ejector_model"] == "constant"


def test_ejector_inputs_are_checked(client):
    # a curve and a constant suction flow: one or the other
    assert problem_fields(air(client, suction_flow_l_min=60.0)) == ["ejector_curve"]
    # a constant ejector without a maximum vacuum does not exist
    assert problem_fields(air(client, ejector_curve=None, suction_flow_l_min=60.0)) == ["max_vacuum_mbar"]
    # a curve ends at its maximum: a second maximum beside it is refused
    assert problem_fields(air(client, max_vacuum_mbar=800.0)) == ["max_vacuum_mbar"]
    # an invalid curve names its point
    bad = CURVE[:1] + [{"vacuum_mbar": 400.0, "suction_flow_nl_min": 70.0}] + CURVE[1:]
    resp = air(client, ejector_curve=bad)
    assert problem_fields(resp) == ["ejector_curve.1.suction_flow_nl_min"]
    assert resp.json()["errors"][0]["limit"] == {"le": 60.0}
    no_end = [CURVE[0], {"vacuum_mbar": 900.0, "suction_flow_nl_min": 5.0}]
    assert problem_fields(air(client, ejector_curve=no_end)) == ["ejector_curve.1.suction_flow_nl_min"]
    # out of bounds, as the parameters say
    assert problem_fields(air(client, switching_time_s=-0.1)) == ["switching_time_s"]
    assert problem_fields(air(client, max_switching_hz=0.0)) == ["max_switching_hz"]


def test_grid_calculator_with_a_curve_and_valve_rules(client):
    body = {"configurations": [{"cup_count": 1, "diameter_mm": 50.0, "leak_rate_mbar_s": 100.0,
                                "leak_reference_volume_cm3": 1013.25, "dead_volume_cm3": 1013.25}],
            "load": {"mass_kg": 1.0, "acceleration_m_s2": 0.0}, "process_time_s": 5.0,
            "ejector_curve": CURVE, "air_consumption_l_min": 120.0, "switching_time_s": 0.01,
            "min_hysteresis_mbar": 50.0, "max_switching_hz": 0.75,
            "target_mbar": {"start": 500.0, "stop": 850.0, "step": 50.0},
            "minimum_mbar": {"start": 400.0, "stop": 800.0, "step": 50.0}}
    resp = client.post(f"{URL}/grid", json=body, headers=WRITE)
    assert resp.status_code == 200, resp.text
    out = resp.json()
    config = out["configurations"][0]
    assert config["ejector_model"] == "curve" and config["reachable_vacuum_mbar"] == pytest.approx(810.0, rel=1e-12)
    targets, minima = out["target_mbar"], out["minimum_mbar"]
    cell = config["reason"]
    t600, m500, m550 = targets.index(600.0), minima.index(500.0), minima.index(550.0)
    assert config["air_consumption_l"][t600][m500] == pytest.approx(4.08, rel=1e-9)       # the hand cell
    assert config["pulses"][t600][m500] == 3
    assert cell[t600][m550] != "hysteresis_below_minimum"                 # Δp − Δp_min = 50 = h_min: allowed
    assert [cell[targets.index(t)][0] for t in (800.0, 850.0)] == ["ok", "leak_exceeds_suction"]
    # every cell says the reason §8.5 gives it: recomputed here from the rules' inputs
    for ti, dp in enumerate(targets):
        for mi, dp_min in enumerate(minima):
            if dp_min >= dp:
                assert cell[ti][mi] == "minimum_not_below_target"
            elif dp >= 810.0:
                assert cell[ti][mi] == "leak_exceeds_suction"
            elif dp - dp_min < 50.0:
                assert cell[ti][mi] == "hysteresis_below_minimum"


def test_calculator_agrees_with_an_independent_implementation_on_random_cases(client):
    """The HTTP calculator against tests/core/test_ejector_model.py's independent §8 (quadrature,
    bisection, Eqs. 6–10 written out), to 1e-6 relative, on random curves, leaks and valve values."""
    import numpy as np

    from tests.core.test_ejector_model import independent, random_curve

    rng = np.random.default_rng(2026)
    checked = 0
    for _ in range(40):
        curve = random_curve(rng)
        top = float(curve.max_vacuum_mbar)
        target = float(rng.uniform(0.05 * top, 0.98 * top))
        body = dict(cup_count=int(rng.integers(1, 7)), dead_volume_cm3=float(rng.uniform(20.0, 3000.0)),
                    leak_rate_mbar_s=float(np.exp(rng.uniform(-2.0, 5.0))), leak_reference_volume_cm3=85.0,
                    ejector_curve=[{"vacuum_mbar": float(v), "suction_flow_nl_min": float(q)}
                                   for v, q in zip(curve.vacuum_mbar, curve.suction_flow_nl_min)],
                    air_consumption_l_min=float(rng.uniform(10.0, 300.0)), target_mbar=target,
                    minimum_mbar=target - float(rng.uniform(1.0, target)), process_time_s=float(rng.uniform(0.5, 30.0)),
                    switching_time_s=float(rng.choice([0.0, 0.01])), min_hysteresis_mbar=float(rng.choice([0.0, 20.0])))
        out = client.post(f"{URL}/air-consumption", json=body).json()
        # the system leak rate of §3's inverse rule: L_sys = n·L_ref·V_ref/V
        leak = body["cup_count"] * body["leak_rate_mbar_s"] * 85.0 / body["dead_volume_cm3"]
        case = dict(dead_volume_cm3=body["dead_volume_cm3"], system_leak_rate_mbar_s=leak, ejector_curve=curve,
                    air_consumption_l_min=body["air_consumption_l_min"], ambient_mbar=1013.25,
                    target_mbar=target, minimum_mbar=body["minimum_mbar"], process_time_s=body["process_time_s"],
                    switching_time_s=body["switching_time_s"], min_hysteresis_mbar=body["min_hysteresis_mbar"])
        reason, t_on, pulses = independent(case)
        assert out["reason"] == reason, (body, out)
        if t_on is not None:
            checked += 1
            assert out["ejector_on_time_s"] == pytest.approx(t_on, rel=1e-6)
            assert out["pulses"] == pulses
    assert checked >= 10


def test_the_default_curve_ejector_from_the_table(client):
    eid = client.get("/v1/ejectors", params={"name": "compact-1.5-curve"}).json()["items"][0]["id"]
    body = {k: v for k, v in HAND.items() if k not in ("ejector_curve", "air_consumption_l_min", "switching_time_s")}
    out = client.post(f"{URL}/air-consumption", json={**body, "ejector_id": eid}).json()
    assert out["ejector"]["ejector_model"] == "curve" and out["ejector"]["ejector_id"] == eid
    # 9 points, the Pneumax shape of docs/model.md §8.1 scaled to 60 Nl/min, ending at 80 % of 1013.25
    assert out["ejector"]["max_vacuum_mbar"] == pytest.approx(810.6)
    assert out["ejector"]["switching_time_s"] == 0.010 and out["ejector"]["max_switching_hz"] == 2.0
    # with an ejector_id every inline ejector value is refused
    assert problem_fields(client.post(f"{URL}/air-consumption", json={**HAND, "ejector_id": eid})) == [
        "ejector_curve"]


# --- hoses (issue 14, docs/model.md §9) and the year (§10) ---------------------------------------

RHO_N, MU_AIR = 1.204, 1.81e-5                          # kg/m³ at p_n, Pa·s (docs/model.md §8 notation)


def hose_flow_by_root(p_up_mbar, p_dn_mbar, d_mm, length_mm):
    """§9.1 as written, solved for the normal flow Q (Nl/min) by brentq: independent of gripdb."""
    from scipy.optimize import brentq

    area = math.pi * (d_mm / 1000.0) ** 2 / 4.0
    lhs = (p_up_mbar * 100.0) ** 2 - (p_dn_mbar * 100.0) ** 2

    def residual(q_nl_min):
        q = q_nl_min / 60_000.0                                              # m³/s (normal)
        re = RHO_N * q * (d_mm / 1000.0) / (area * MU_AIR)
        f = max(64.0 / re, 0.3164 * re ** -0.25)
        return f * (length_mm / d_mm) * RHO_N * 101_325.0 * (q / area) ** 2 - lhs

    return brentq(residual, 1e-9, 1e5, xtol=1e-12, rtol=1e-13)


def test_hoses_at_the_target_balance_the_ejector_by_an_independent_root(client):
    # four 2 m hoses of 4 mm on the hand curve at 600 mbar (four cups of 25 mbar/s: the hand's leak
    # q = 100 Ncm³/s): the distributor's vacuum is where the four hoses' flow from the gripper
    # (p = 413.25 mbar) equals the ejector's Q at the distributor
    hoses = [{"inner_diameter_mm": 4.0, "length_mm": 2000.0}] * 4
    out = air(client, cup_count=4, leak_rate_mbar_s=25.0, hoses=hoses).json()
    assert out["reason"] == "ok", out
    p_gripper, dist = 1013.25 - 600.0, out["distributor_vacuum_mbar"]
    ejector_q = 60.0 * (1.0 - dist / 900.0)                                  # the one-segment curve, Nl/min
    assert 4 * hose_flow_by_root(p_gripper, 1013.25 - dist, 4.0, 2000.0) == pytest.approx(ejector_q, rel=1e-6)
    assert out["effective_suction_flow_nl_min"] == pytest.approx(ejector_q, rel=1e-6)
    assert out["hose_pressure_loss_mbar"] == pytest.approx(dist - 600.0, rel=1e-9) and dist > 600.0
    # the hoses throttle: slower and more air than without them, at the same volume
    plain = air(client, cup_count=4, leak_rate_mbar_s=25.0).json()
    assert out["evacuation_time_s"] > plain["evacuation_time_s"]
    # very short hoses give the answer without hoses (docs/model.md §9: Q_eff → Q)
    short = air(client, cup_count=4, leak_rate_mbar_s=25.0,
                hoses=[{"inner_diameter_mm": 10.0, "length_mm": 1.0}] * 4).json()
    assert short["evacuation_time_s"] == pytest.approx(plain["evacuation_time_s"], rel=1e-3)
    assert short["hose_pressure_loss_mbar"] < 0.1


def test_a_thinner_hose_is_slower_at_equal_volume(client):
    answers = [air(client, hoses=[{"inner_diameter_mm": d, "length_mm": 1500.0}]).json() for d in (8.0, 6.0, 4.0, 2.0)]
    times = [a["evacuation_time_s"] for a in answers[:3]]
    assert times[0] < times[1] < times[2]
    # 1.5 m of 2 mm passes so little that the leak wins before the target: never reached
    assert answers[3]["reason"] == "leak_exceeds_suction" and answers[3]["reachable_vacuum_mbar"] < 600.0
    assert problem_fields(air(client, hoses=[{"inner_diameter_mm": 4.0, "length_mm": 1.0}] * 2)) == ["hoses"]


def test_operation_gives_the_year_by_hand(client):
    # C = 4.08 l per cycle; 120 cycles/h · 4000 h · 3 grippers = 1.44 M cycles → 5875.2 m³;
    # · 0.11 kWh/m³ = 646.272 kWh; · 0.25 EUR/kWh = 161.568 EUR; · 0.4 kg/kWh = 258.5088 kg.
    # Continuous suction: 2 l/s · 5 s = 10 l per cycle, saving 5.92 l → 8524.8 m³, 937.728 kWh.
    operation = {"cycles_per_hour": 120.0, "hours_per_year": 4000.0, "grippers": 3, "price_per_kwh": 0.25,
                 "currency": "EUR", "co2_kg_per_kwh": 0.4}
    out = air(client, operation=operation).json()
    year = out["per_year"]
    assert year["air_m3"] == pytest.approx(5875.2, rel=1e-9) and year["energy_kwh"] == pytest.approx(646.272, rel=1e-9)
    assert year["cost"] == pytest.approx(161.568, rel=1e-9) and year["currency"] == "EUR"
    assert year["co2_kg"] == pytest.approx(258.5088, rel=1e-9)
    saved = out["savings_per_year"]
    assert saved["vs_reference"] is None
    assert saved["vs_continuous"]["air_m3"] == pytest.approx(8524.8, rel=1e-9)
    assert saved["vs_continuous"]["energy_kwh"] == pytest.approx(937.728, rel=1e-9)
    # no price, no CO₂ factor: null, not a made-up default
    bare = air(client, operation={"cycles_per_hour": 120.0, "hours_per_year": 4000.0}).json()["per_year"]
    assert bare["cost"] is None and bare["co2_kg"] is None and bare["air_m3"] == pytest.approx(1958.4, rel=1e-9)
    assert problem_fields(air(client, operation={**operation, "currency": "euro"})) == ["operation.currency"]
    assert problem_fields(air(client, operation={**operation, "hours_per_year": 9000.0})) == [
        "operation.hours_per_year"]


def test_grid_calculator_counts_the_year_of_its_best_cell(client):
    body = {"configurations": [{"cup_count": 1, "diameter_mm": 50.0, "leak_rate_mbar_s": 100.0,
                                "leak_reference_volume_cm3": 1013.25, "dead_volume_cm3": 1013.25}],
            "load": {"mass_kg": 1.0, "acceleration_m_s2": 0.0}, "process_time_s": 5.0,
            "ejector_curve": CURVE, "air_consumption_l_min": 120.0,
            "target_mbar": {"start": 500.0, "stop": 700.0, "step": 100.0},
            "minimum_mbar": {"start": 400.0, "stop": 600.0, "step": 100.0},
            "operation": {"cycles_per_hour": 60.0, "hours_per_year": 1000.0, "price_per_kwh": 0.5, "currency": "CHF"}}
    out = client.post(f"{URL}/grid", json=body, headers=WRITE).json()
    best = out["best"]
    # 60 · 1000 = 60 000 cycles: C l a cycle → 60·C m³; · 0.11 kWh/m³; · 0.5 CHF/kWh
    air_m3 = 60.0 * best["air_consumption_l"]
    assert best["per_year"]["air_m3"] == pytest.approx(air_m3, rel=1e-12)
    assert best["per_year"]["cost"] == pytest.approx(air_m3 * 0.11 * 0.5, rel=1e-12)
    assert best["per_year"]["co2_kg"] is None and best["per_year"]["currency"] == "CHF"
    assert best["savings_per_year"]["vs_continuous"]["air_m3"] == pytest.approx(
        60.0 * (best["continuous_air_consumption_l"] - best["air_consumption_l"]), rel=1e-9)


def test_times_through_hoses_agree_with_quadrature_and_a_root_at_every_point(client):
    """Issue 14's check: t_E and t_R with hoses against adaptive quadrature of §8.3 whose Q_eff comes
    from a root of §9.2's flow balance (brentq on §9.1 as written) at every point, 1e-3 relative."""
    import numpy as np
    from scipy.integrate import quad
    from scipy.optimize import brentq

    rng = np.random.default_rng(14)
    pa, checked = 1013.25, 0
    for _ in range(6):
        n = int(rng.integers(1, 5))
        d = [float(rng.choice([3.0, 4.0, 6.0])) for _ in range(n)]
        length = [float(rng.uniform(200.0, 2500.0)) for _ in range(n)]
        volume = float(rng.uniform(100.0, 1500.0))
        leak = float(rng.uniform(0.5, 20.0))                                     # per cup, at V_ref = 85
        q = n * leak * 85.0 / P_N_NCM3                                           # Ncm³/s, §8.2

        def q_eff(dp):
            # the distributor vacuum t ≥ Δp where the hoses pass what the ejector sucks there
            def balance(t):
                supply = 60.0 * (1.0 - t / 900.0)
                passed = sum(hose_flow_by_root(pa - dp, pa - t, di, li) if t > dp else 0.0 for di, li in zip(d, length))
                return passed - supply
            t = brentq(balance, dp, 900.0, xtol=1e-10) if balance(dp) < 0 else dp
            return 60.0 * (1.0 - t / 900.0) * 1000.0 / 60.0                      # Ncm³/s

        def time(lo, hi):
            value, _ = quad(lambda dp: 1.0 / (q_eff(dp) - q), lo, hi, epsrel=1e-6, limit=200)
            return volume / P_N_NCM3 * value

        target = float(rng.uniform(300.0, 600.0))
        minimum = target - float(rng.uniform(20.0, 150.0))
        out = air(client, cup_count=n, dead_volume_cm3=volume, leak_rate_mbar_s=leak, leak_reference_volume_cm3=85.0,
                  target_mbar=target, minimum_mbar=minimum, process_time_s=30.0, switching_time_s=None,
                  hoses=[{"inner_diameter_mm": di, "length_mm": li} for di, li in zip(d, length)]).json()
        if out["evacuation_time_s"] is None:                    # the hoses keep the target out of reach
            assert out["reason"] == "leak_exceeds_suction"
            continue
        checked += 1
        assert out["evacuation_time_s"] == pytest.approx(time(0.0, target), rel=1e-3)
        assert out["reevacuation_time_s"] == pytest.approx(time(minimum, target), rel=1e-3)
    assert checked >= 4


P_N_NCM3 = 1013.25                    # mbar: V/p_n turns cm³ into Ncm³ per mbar

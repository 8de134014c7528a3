"""Leakage scaling and the cycle of paper Eqs. 4–10 (docs/model.md §3–§5) against hand-derived numbers.

The worked cycle used throughout ("the hand cycle"):
    V = 600 cm³ = 0.6 l, S = 60 l/min = 1 l/s, k_ev = 1.3     →  τ = k_ev·V/S = 0.78 s
    p_a = 1000 mbar, Δp = 600 mbar (p_e = 400), Δp_min = 500 mbar
    t_E = 0.78 · ln(1000/400) = 0.78 · 0.9162907 = 0.7147068 s                           (Eq. 4)
    t_R = 0.78 · ln(500/400)  = 0.78 · 0.2231436 = 0.1740520 s
    L_sys = 50 mbar/s  →  t_L = (600 − 500) / 50 = 2 s;  period t_L + t_R = 2.1740520 s
    C_EJ = 120 l/min = 2 l/s
In the Eq. 9 branch (y = 1) Eq. 6 gives t_on = t_P − (x + 1)·t_L, a second way to the same number.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from gripdb.core import pneumatics as pn
from gripdb.errors import InvalidInput

HAND = dict(dead_volume_cm3=600.0, system_leak_rate_mbar_s=50.0, suction_flow_l_min=60.0,
            air_consumption_l_min=120.0, target_mbar=600.0, minimum_mbar=500.0, ambient_mbar=1000.0,
            evacuation_factor=1.3)
T_E, T_R = 0.7147068, 0.1740520


def cycle(**over):
    return pn.evaluate_cycle(**{**HAND, "process_time_s": 5.0, **over})


# --- Eq. 4: Schmalz's worked example --------------------------------------------------------

def test_evacuation_time_schmalz_example():
    # V = 0.564 l, 1013 → 400 mbar absolute (Δp = 613 at p_a = 1013), S = 6.95 m³/h = 1.930556 l/s,
    # k = 1.3:  t = 0.564 · ln(1013/400) · 1.3 / 1.930556 = 0.564 · 0.9292070 · 1.3 / 1.930556
    #             = 0.6812945 / 1.930556 = 0.3529008 s  ("0.35 s")
    r = pn.evaluate_cycle(dead_volume_cm3=564.0, system_leak_rate_mbar_s=0.0,
                          suction_flow_l_min=6950.0 / 60.0, air_consumption_l_min=100.0,
                          target_mbar=613.0, minimum_mbar=500.0, process_time_s=10.0,
                          ambient_mbar=1013.0, evacuation_factor=1.3)
    assert round(r.evacuation_time_s, 2) == 0.35
    assert_allclose(r.evacuation_time_s, 0.3529008, rtol=1e-6)


# --- the cycle, each branch of Eqs. 8 and 9 --------------------------------------------------

def test_hand_cycle_eq9_branch():
    # t_P = 5 s: t_P − t_E = 4.2852932; / 2.1740520 = 1.971 → x = 1                        (Eq. 7)
    # Δt = 4.2852932 − 2.1740520 = 2.1112412 ≥ t_L = 2 → Eq. 9: y = 1,
    # z = (2.1112412 − 2) / 0.1740520 = 0.6391267
    # t_on = 0.7147068 + (1 + 0.6391267) · 0.1740520 = 1.0000000 s  (check: 5 − 2·2 = 1)
    # C = 2 l/s · 1.0 s = 2.0 l                                                              (Eq. 10)
    r = cycle(process_time_s=5.0)
    assert r.feasible and r.reason == "ok"
    assert_allclose([r.evacuation_time_s, r.reevacuation_time_s, r.leak_phase_time_s], [T_E, T_R, 2.0], rtol=1e-6)
    assert r.full_cycles == 1
    assert r.leak_fraction == 1.0
    assert_allclose(r.reevacuation_fraction, 0.6391267, rtol=1e-6)
    assert_allclose(r.ejector_on_time_s, 1.0, rtol=1e-9)
    assert_allclose(r.air_consumption_l, 2.0, rtol=1e-9)
    # continuous suction for the whole 5 s: 2 l/s · 5 s = 10 l
    assert_allclose(r.continuous_air_consumption_l, 10.0)


def test_hand_cycle_eq8_branch():
    # t_P = 4 s: t_P − t_E = 3.2852932; / 2.1740520 = 1.511 → x = 1
    # Δt = 3.2852932 − 2.1740520 = 1.1112412 < t_L = 2 → Eq. 8: y = 1.1112412/2 = 0.5556206, z = 0
    # t_on = t_E + 1 · t_R = 0.7147068 + 0.1740520 = 0.8887588 s;  C = 2 · 0.8887588 = 1.7775175 l
    r = cycle(process_time_s=4.0)
    assert r.full_cycles == 1
    assert_allclose(r.leak_fraction, 0.5556206, rtol=1e-6)
    assert r.reevacuation_fraction == 0.0
    assert_allclose(r.ejector_on_time_s, 0.8887588, rtol=1e-6)
    assert_allclose(r.air_consumption_l, 1.7775175, rtol=1e-6)


def test_hand_cycle_no_complete_cycle():
    # t_P = 2 s: t_P − t_E = 1.2852932 < period → x = 0, Eq. 8: y = 0.6426466, z = 0
    # C = C_E = 2 · 0.7147068 = 1.4294135 l                                                  (Eq. 5)
    r = cycle(process_time_s=2.0)
    assert (r.full_cycles, r.reevacuation_fraction) == (0, 0.0)
    assert_allclose(r.leak_fraction, 0.6426466, rtol=1e-6)
    assert_allclose(r.air_consumption_l, 1.4294135, rtol=1e-6)


def test_hand_cycle_several_cycles():
    # t_P = 10 s: 9.2852932 / 2.1740520 = 4.271 → x = 4; Δt = 9.2852932 − 8.6962079 = 0.5890853 < 2
    # y = 0.2945427, z = 0;  t_on = 0.7147068 + 4 · 0.1740520 = 1.4109147 s;  C = 2.8218293 l
    r = cycle(process_time_s=10.0)
    assert r.full_cycles == 4
    assert_allclose(r.leak_fraction, 0.2945427, rtol=1e-6)
    assert_allclose(r.air_consumption_l, 2.8218293, rtol=1e-6)


def test_energy():
    # C = 2.0 l = 0.002 m³ at 0.11 kWh/m³ = 0.00022 kWh = 0.22 Wh
    assert_allclose(cycle(air_specific_energy_kwh_per_m3=0.11).energy_wh, 0.22)
    assert cycle().energy_wh is None


# --- edge cases (docs/model.md §4) ------------------------------------------------------------------

def test_no_leak_means_evacuation_only():
    # L = 0: no re-evacuation, C = C_E = 2 · 0.7147068 = 1.4294135 l whatever t_P
    for t_p in (1.0, 5.0, 1000.0):
        r = cycle(system_leak_rate_mbar_s=0.0, process_time_s=t_p)
        assert r.feasible
        assert (r.full_cycles, r.leak_fraction, r.reevacuation_fraction) == (0, 0.0, 0.0)
        assert r.leak_phase_time_s is None
        assert_allclose(r.air_consumption_l, 1.4294135, rtol=1e-6)


def test_process_shorter_than_evacuation_is_infeasible():
    # t_P = 0.7 s ≤ t_E = 0.7147 s: the target is never reached
    r = cycle(process_time_s=0.7)
    assert not r.feasible and r.reason == "target_not_reached_in_process_time"
    assert_allclose(r.evacuation_time_s, T_E, rtol=1e-6)
    assert r.air_consumption_l is None and r.ejector_on_time_s is None
    # t_P = t_E exactly counts as "not reached" too (≤)
    assert cycle(process_time_s=0.78 * math.log(2.5)).reason == "target_not_reached_in_process_time"


def test_minimum_not_below_target():
    for minimum in (600.0, 650.0):
        r = cycle(minimum_mbar=minimum)
        assert not r.feasible and r.reason == "minimum_not_below_target"
        assert r.air_consumption_l is None
        assert_allclose(r.continuous_air_consumption_l, 10.0)


def test_above_ejector_max():
    r = cycle(max_vacuum_mbar=550.0)
    assert not r.feasible and r.reason == "above_ejector_max"
    assert r.evacuation_time_s is None and r.air_consumption_l is None
    assert cycle(max_vacuum_mbar=600.0).feasible          # at the maximum is still reachable


def test_below_required_minimum_is_computed_but_infeasible():
    r = cycle(required_minimum_mbar=520.0)
    assert not r.feasible and r.reason == "below_required_minimum"
    assert_allclose(r.air_consumption_l, 2.0, rtol=1e-9)
    assert cycle(required_minimum_mbar=500.0).feasible    # Δp_min = Δp_req is admissible


@pytest.mark.parametrize("over, field", [
    ({"target_mbar": 1000.0}, "target_mbar"),                # Δp = p_a: zero absolute pressure
    ({"target_mbar": 1200.0}, "target_mbar"),
    ({"target_mbar": 0.0}, "target_mbar"),
    ({"minimum_mbar": -1.0}, "minimum_mbar"),
    ({"dead_volume_cm3": -5.0}, "dead_volume_cm3"),
    ({"dead_volume_cm3": 0.0}, "dead_volume_cm3"),
    ({"suction_flow_l_min": 0.0}, "suction_flow_l_min"),
    ({"air_consumption_l_min": -1.0}, "air_consumption_l_min"),
    ({"system_leak_rate_mbar_s": -1.0}, "system_leak_rate_mbar_s"),
    ({"process_time_s": 0.0}, "process_time_s"),
    ({"process_time_s": float("inf")}, "process_time_s"),
    ({"ambient_mbar": float("nan")}, "ambient_mbar"),
    ({"evacuation_factor": 0.0}, "evacuation_factor"),
    # one operating point: arrays belong to evaluate_grid
    ({"target_mbar": [600.0, 700.0]}, "target_mbar"),
    ({"dead_volume_cm3": [200.0, 300.0]}, "dead_volume_cm3"),
    ({"ambient_mbar": [1013.25]}, "ambient_mbar"),
])
def test_impossible_input_raises_naming_the_field(over, field):
    with pytest.raises(InvalidInput) as err:
        cycle(**over)
    assert err.value.errors[0]["field"] == field


# --- leakage scaling (docs/model.md §3) ------------------------------------------------------------

def test_inverse_scaling():
    # 4 cups at 20 mbar/s measured with 85 cm³; system volume 680 cm³:
    # q = 4 · 20 · 85 = 6800 mbar·cm³/s;  L_sys = 6800 / 680 = 10 mbar/s
    assert_allclose(pn.system_leak_rate_mbar_s(20.0, 680.0, cup_count=4), 10.0)
    assert_allclose(pn.system_leak_rate_mbar_s(np.full(4, 20.0), 680.0), 10.0)


def test_linear_scaling():
    # Paper's literal reading: L_sys = 20 · (680 / 4) / 85 = 20 · 170 / 85 = 40 mbar/s
    assert_allclose(pn.system_leak_rate_mbar_s(20.0, 680.0, cup_count=4, scaling="linear"), 40.0)
    # At V/n = V_ref both readings agree: 20 · (340/4)/85 = 20 and 4 · 20 · 85 / 340 = 20
    assert_allclose(pn.system_leak_rate_mbar_s(20.0, 340.0, cup_count=4, scaling="linear"), 20.0)
    assert_allclose(pn.system_leak_rate_mbar_s(20.0, 340.0, cup_count=4, scaling="inverse"), 20.0)


def test_mixed_cups_scaling():
    # Rates 10, 20, 30, 40 at 85 cm³, V = 340 cm³:
    # inverse: (10+20+30+40) · 85 / 340 = 25;  linear: mean 25 · (340/4) / 85 = 25
    rates = np.array([10.0, 20.0, 30.0, 40.0])
    assert_allclose(pn.system_leak_rate_mbar_s(rates, 340.0), 25.0)
    assert_allclose(pn.system_leak_rate_mbar_s(rates, 340.0, scaling="linear"), 25.0)
    # and a different reference volume: 100 · 50 / 340 = 14.70588
    assert_allclose(pn.system_leak_rate_mbar_s(rates, 340.0, reference_volume_cm3=50.0), 14.705882, rtol=1e-6)


def test_scaling_vectorised_over_configurations():
    # (K=3,) cup counts and volumes: 2·10·85/170 = 10, 4·10·85/170 = 20, 4·10·85/340 = 10
    out = pn.system_leak_rate_mbar_s(10.0, np.array([170.0, 170.0, 340.0]), cup_count=np.array([2, 4, 4]))
    assert_allclose(out, [10.0, 20.0, 10.0])


def test_scaling_rejects_bad_input():
    with pytest.raises(InvalidInput):
        pn.system_leak_rate_mbar_s(10.0, -1.0, cup_count=1)
    with pytest.raises(InvalidInput) as err:
        pn.system_leak_rate_mbar_s(10.0, 100.0, cup_count=1, scaling="quadratic")
    assert err.value.errors[0]["field"] == "leak_scaling"
    # 2.5 cups: no such configuration
    with pytest.raises(InvalidInput) as err:
        pn.system_leak_rate_mbar_s(2.0, 300.0, cup_count=2.5)
    assert err.value.errors[0]["field"] == "cup_count" and err.value.errors[0]["value"] == 2.5


# --- the grid --------------------------------------------------------------------------------

def test_reason_table_is_the_precedence_of_model_8_5():
    # the strings are the API's; the order is the precedence of docs/model.md §8.5
    assert pn.REASONS == ("ok", "minimum_not_below_target", "above_ejector_max", "leak_exceeds_suction",
                          "hysteresis_below_minimum", "target_not_reached_in_process_time",
                          "switching_too_frequent", "below_required_minimum")


def test_pressure_axis():
    assert_allclose(pn.pressure_axis_mbar(100, 900, 100), np.arange(100, 901, 100))
    assert_allclose(pn.pressure_axis_mbar(0.0, 0.3, 0.1), [0.0, 0.1, 0.2, 0.3])   # 0.3/0.1 = 2.9999…
    assert_allclose(pn.pressure_axis_mbar(500, 500, 10), [500.0])
    with pytest.raises(InvalidInput):
        pn.pressure_axis_mbar(500, 400, 10)
    with pytest.raises(InvalidInput):
        pn.pressure_axis_mbar(100, 400, 0)


def test_grid_hand_cells_and_reasons():
    # Two configurations: the hand cycle (L = 50), and the same without leak; Δp_req = 450, 0.
    # Axes Δp ∈ {500, 600, 700}, Δp_min ∈ {400, 500, 600}; t_P = 5 s; ejector max 650 mbar
    # for the first configuration, unlimited for the second.
    g = pn.evaluate_grid(dead_volume_cm3=600.0, system_leak_rate_mbar_s=[50.0, 0.0], suction_flow_l_min=60.0,
                         air_consumption_l_min=120.0, target_mbar=[500.0, 600.0, 700.0],
                         minimum_mbar=[400.0, 500.0, 600.0], process_time_s=5.0, ambient_mbar=1000.0,
                         max_vacuum_mbar=[650.0, math.inf], required_minimum_mbar=[450.0, 0.0])
    assert g.shape == (2, 3, 3)
    ok, nb, mx, req = (pn.REASONS.index(r) for r in ("ok", "minimum_not_below_target", "above_ejector_max",
                                                     "below_required_minimum"))
    assert g.reason[0].tolist() == [[req, nb, nb], [req, ok, nb], [mx, mx, mx]]
    assert g.reason[1].tolist() == [[ok, nb, nb], [ok, ok, nb], [ok, ok, ok]]
    assert (g.feasible == (g.reason == 0)).all()
    # the hand cycle's cell (Δp 600, Δp_min 500): C = 2.0 l, t_on = 1.0 s
    assert_allclose(g.air_consumption_l[0, 1, 1], 2.0, rtol=1e-9)
    assert_allclose(g.ejector_on_time_s[0, 1, 1], 1.0, rtol=1e-9)
    assert_allclose([g.full_cycles[0, 1, 1], g.leak_fraction[0, 1, 1]], [1.0, 1.0])
    assert_allclose(g.reevacuation_fraction[0, 1, 1], 0.6391267, rtol=1e-6)
    # no leak: C = C_E = 2 · 0.78 · ln(1000/(1000 − Δp)), Δp = 700: 2 · 0.78 · 1.2039728 = 1.8781976 l
    assert_allclose(g.air_consumption_l[1, 2, :], 1.8781976, rtol=1e-6)
    # undefined cycles are NaN, computed-but-unsafe ones (reason 4) are numbers
    assert np.isnan(g.air_consumption_l[0][g.reason[0] == nb]).all()
    assert np.isnan(g.air_consumption_l[0, 2]).all()
    assert np.isfinite(g.air_consumption_l[0, 0, 0])
    assert np.isnan(g.evacuation_time_s[0, 2]) and np.isfinite(g.evacuation_time_s[1, 2])
    assert_allclose(g.continuous_air_consumption_l, [10.0, 10.0])


def test_grid_second_hand_cell():
    # Δp = 700, Δp_min = 500, L = 50, t_P = 5:
    # t_E = 0.78 · ln(1000/300) = 0.78 · 1.2039728 = 0.9390988;  t_R = 0.78 · ln(500/300) = 0.3984440
    # t_L = 200 / 50 = 4 s; 4.0609012 / 4.3984440 → x = 0; Δt = 4.0609012 ≥ 4 → Eq. 9, y = 1,
    # z = 0.0609012 / 0.3984440 = 0.1528476;  t_on = 5 − (0 + 1)·4 = 1.0 s;  C = 2.0 l
    g = pn.evaluate_grid(dead_volume_cm3=600.0, system_leak_rate_mbar_s=50.0, suction_flow_l_min=60.0,
                         air_consumption_l_min=120.0, target_mbar=[700.0], minimum_mbar=[500.0],
                         process_time_s=5.0, ambient_mbar=1000.0)
    assert_allclose(g.evacuation_time_s[0, 0], 0.9390988, rtol=1e-6)
    assert g.full_cycles[0, 0, 0] == 0 and g.leak_fraction[0, 0, 0] == 1.0
    assert_allclose(g.reevacuation_fraction[0, 0, 0], 0.1528476, rtol=1e-5)
    assert_allclose(g.air_consumption_l[0, 0, 0], 2.0, rtol=1e-9)


def test_grid_process_too_short_and_blocking_do_not_change_results():
    kw = dict(dead_volume_cm3=[600.0, 60.0], system_leak_rate_mbar_s=50.0, suction_flow_l_min=60.0,
              air_consumption_l_min=120.0, target_mbar=np.arange(100.0, 901.0, 50.0),
              minimum_mbar=np.arange(0.0, 851.0, 50.0), process_time_s=0.8, ambient_mbar=1000.0)
    whole = pn.evaluate_grid(**kw)
    # t_P = 0.8 s; t_E = 0.78 · ln(1000/(1000 − Δp)) > 0.8 ⇔ Δp > 1000·(1 − e^(−0.8/0.78)) = 641.4 mbar
    not_reached = whole.reason[0] == pn.REASONS.index("target_not_reached_in_process_time")
    assert (not_reached.any(axis=1) == (whole.target_mbar > 641.4)).all()
    # tiny blocks (one target row at a time) and two threads must give the same arrays
    for other in (pn.evaluate_grid(**kw, block_cells=1), pn.evaluate_grid(**kw, workers=2)):
        for name in ("air_consumption_l", "ejector_on_time_s", "full_cycles", "leak_fraction",
                     "reevacuation_fraction"):
            assert_allclose(getattr(other, name), getattr(whole, name), rtol=0, atol=0, equal_nan=True)
        assert (other.reason == whole.reason).all() and (other.feasible == whole.feasible).all()


def test_grid_unsorted_axes_match_sorted():
    # The work-skipping extents must not assume ascending axes: permuting the axes permutes the result.
    kw = dict(dead_volume_cm3=[600.0, 200.0], system_leak_rate_mbar_s=[50.0, 5.0], suction_flow_l_min=60.0,
              air_consumption_l_min=120.0, process_time_s=3.0, ambient_mbar=1000.0, max_vacuum_mbar=[700.0, 900.0],
              required_minimum_mbar=[300.0, 0.0])
    target, minimum = np.arange(100.0, 951.0, 50.0), np.arange(0.0, 901.0, 50.0)
    rng = np.random.default_rng(1)
    pt, pm = rng.permutation(target.size), rng.permutation(minimum.size)
    ordered = pn.evaluate_grid(target_mbar=target, minimum_mbar=minimum, **kw)
    shuffled = pn.evaluate_grid(target_mbar=target[pt], minimum_mbar=minimum[pm], **kw)
    assert_allclose(shuffled.air_consumption_l, ordered.air_consumption_l[:, pt][:, :, pm], equal_nan=True)
    assert (shuffled.reason == ordered.reason[:, pt][:, :, pm]).all()


def test_grid_configurations_in_any_order_match_the_scalar_cell_by_cell():
    # The blocks gather, per band of targets, the configurations that still have rows there,
    # grouped by how far they reach: with process times alternating short and long the members
    # of a block are not neighbours (index arrays, not slices). One is leak-free. Every cell must
    # still be the scalar evaluation of its point, and permuting the configurations permutes the grid.
    process = np.array([0.5, 6.0, 0.9, 4.0, 0.3, 8.0, 1.5])
    leak = np.array([50.0, 5.0, 0.0, 120.0, 20.0, 1.0, 60.0])
    volume = np.array([600.0, 200.0, 300.0, 90.0, 450.0, 150.0, 250.0])
    kw = dict(suction_flow_l_min=60.0, air_consumption_l_min=120.0, ambient_mbar=1000.0,
              target_mbar=np.arange(100.0, 951.0, 50.0), minimum_mbar=np.arange(0.0, 901.0, 50.0))
    grids = [pn.evaluate_grid(dead_volume_cm3=volume, system_leak_rate_mbar_s=leak, process_time_s=process,
                              block_cells=cells, **kw) for cells in (40, 400, 65_536)]
    for g in grids:
        for c in range(process.size):
            for i, target in enumerate(kw["target_mbar"]):
                for j, minimum in enumerate(kw["minimum_mbar"]):
                    point = pn.evaluate_cycle(dead_volume_cm3=volume[c], system_leak_rate_mbar_s=leak[c],
                                              suction_flow_l_min=60.0, air_consumption_l_min=120.0,
                                              target_mbar=target, minimum_mbar=minimum,
                                              process_time_s=process[c], ambient_mbar=1000.0)
                    assert pn.REASONS[g.reason[c, i, j]] == point.reason
                    if point.air_consumption_l is None:
                        assert np.isnan(g.air_consumption_l[c, i, j]) and np.isnan(g.ejector_on_time_s[c, i, j])
                    else:
                        assert_allclose(g.air_consumption_l[c, i, j], point.air_consumption_l, rtol=1e-12)
                        assert_allclose(g.ejector_on_time_s[c, i, j], point.ejector_on_time_s, rtol=1e-12)
                        assert g.full_cycles[c, i, j] == point.full_cycles
    order = np.random.default_rng(4).permutation(process.size)
    shuffled = pn.evaluate_grid(dead_volume_cm3=volume[order], system_leak_rate_mbar_s=leak[order],
                                process_time_s=process[order], block_cells=40, **kw)
    assert_allclose(shuffled.air_consumption_l, grids[0].air_consumption_l[order], rtol=0, atol=0, equal_nan=True)
    assert (shuffled.reason == grids[0].reason[order]).all()


def test_grid_rejects_target_at_or_above_ambient():
    with pytest.raises(InvalidInput) as err:
        pn.evaluate_grid(dead_volume_cm3=100.0, system_leak_rate_mbar_s=1.0, suction_flow_l_min=10.0,
                         air_consumption_l_min=10.0, target_mbar=[500.0, 1013.25], minimum_mbar=[100.0],
                         process_time_s=1.0)
    assert err.value.errors[0]["field"] == "target_mbar"


@pytest.mark.parametrize("over, field", [
    ({"target_mbar": []}, "target_mbar"),
    ({"minimum_mbar": []}, "minimum_mbar"),
    ({"dead_volume_cm3": []}, "dead_volume_cm3"),
])
def test_grid_rejects_empty_axes_and_no_configurations(over, field):
    args = dict(dead_volume_cm3=100.0, system_leak_rate_mbar_s=1.0, suction_flow_l_min=10.0,
                air_consumption_l_min=10.0, target_mbar=[500.0], minimum_mbar=[100.0], process_time_s=1.0)
    args.update(over)
    with pytest.raises(InvalidInput) as err:
        pn.evaluate_grid(**args)
    assert err.value.errors[0]["field"] == field


def test_grid_rejects_mismatched_configuration_lengths():
    with pytest.raises(InvalidInput):
        pn.evaluate_grid(dead_volume_cm3=[100.0, 200.0], system_leak_rate_mbar_s=[1.0, 2.0, 3.0],
                         suction_flow_l_min=10.0, air_consumption_l_min=10.0, target_mbar=[500.0],
                         minimum_mbar=[100.0], process_time_s=1.0)


# --- the choice --------------------------------------------------------------------------------

def _hand_grid(consumption, feasible, continuous):
    consumption = np.asarray(consumption, float)
    shape = consumption.shape
    return pn.CycleGrid(target_mbar=np.arange(shape[1]) * 100.0 + 300.0, minimum_mbar=np.arange(shape[2]) * 100.0,
                        air_consumption_l=consumption, ejector_on_time_s=consumption / 2.0,
                        full_cycles=np.zeros(shape), leak_fraction=np.zeros(shape),
                        reevacuation_fraction=np.zeros(shape), feasible=np.asarray(feasible),
                        reason=np.where(feasible, 0, 4).astype(np.int8),
                        evacuation_time_s=np.zeros(shape[:2]), continuous_air_consumption_l=np.asarray(continuous, float))


def test_choose_best_and_savings_by_hand():
    # Reference (config 0) best feasible = 0.76 l; candidates: config 1 best feasible 0.25 l (its
    # 0.1 l cell is infeasible), config 2 best 0.30 l. Savings vs reference 1 − 0.25/0.76 = 0.6710526
    # (the paper's "67 %"); vs continuous 1 − 0.25/5.0 = 0.95.
    c = [[[0.76, 0.9], [1.0, 1.2]], [[0.1, 0.25], [0.4, 0.5]], [[0.3, 0.35], [0.6, 0.7]]]
    f = [[[True, True], [True, True]], [[False, True], [True, True]], [[True, True], [True, True]]]
    grid = _hand_grid(c, f, [4.0, 5.0, 6.0])
    choice = pn.choose_best(grid, reference_configurations=[0])
    assert (choice.best.configuration, choice.best.target_index, choice.best.minimum_index) == (1, 0, 1)
    assert (choice.best.target_mbar, choice.best.minimum_mbar) == (300.0, 100.0)
    assert choice.reference_best.air_consumption_l == 0.76
    assert_allclose(choice.savings_vs_reference, 0.6710526, rtol=1e-6)
    assert_allclose(choice.savings_vs_continuous, 0.95)


def test_best_cell_none_when_nothing_is_feasible():
    grid = _hand_grid([[[1.0]]], [[[False]]], [1.0])
    assert pn.best_cell(grid) is None
    choice = pn.choose_best(grid)
    assert choice.best is None and choice.savings_vs_continuous is None


def test_best_cell_ties_go_to_the_first_cell():
    grid = _hand_grid([[[1.0, 1.0]], [[1.0, 2.0]]], np.ones((2, 1, 2), bool), [3.0, 3.0])
    best = pn.best_cell(grid)
    assert (best.configuration, best.target_index, best.minimum_index) == (0, 0, 0)


def test_savings_fraction():
    assert_allclose(pn.savings_fraction(0.25, 0.76), 0.6710526, rtol=1e-6)
    assert pn.savings_fraction(1.0, 0.0) is None


def test_grid_cycle_details_lazy_equal_eager_and_out_reuse():
    kw = dict(dead_volume_cm3=[600.0, 60.0, 200.0], system_leak_rate_mbar_s=[50.0, 0.0, 5.0], suction_flow_l_min=60.0,
              air_consumption_l_min=120.0, target_mbar=np.arange(100.0, 901.0, 50.0),
              minimum_mbar=np.arange(0.0, 851.0, 50.0), process_time_s=3.0, ambient_mbar=1000.0,
              required_minimum_mbar=[0.0, 300.0, 100.0])
    eager = pn.evaluate_grid(**kw, cycle_details=True)
    lazy = pn.evaluate_grid(**kw)
    for name in ("air_consumption_l", "ejector_on_time_s", "full_cycles", "leak_fraction", "reevacuation_fraction"):
        assert_allclose(getattr(lazy, name), getattr(eager, name), rtol=0, atol=0, equal_nan=True)
    assert lazy.full_cycles is lazy.full_cycles                       # computed once, then kept
    # the leak-free configuration: x = y = z = 0 and t_on = t_E where a cycle exists
    defined = np.isfinite(lazy.air_consumption_l[1])
    assert defined.any() and (lazy.full_cycles[1][defined] == 0).all() and (lazy.reevacuation_fraction[1][defined] == 0).all()
    with pytest.raises(AttributeError):
        lazy.feasible = None
    # out=: same numbers written into the earlier grid's arrays, none allocated for them
    previous = pn.evaluate_grid(**{**kw, "process_time_s": 9.0})
    arrays = previous.air_consumption_l, previous.reason
    again = pn.evaluate_grid(**kw, out=previous)
    assert again.air_consumption_l is arrays[0] and again.reason is arrays[1]
    assert_allclose(again.air_consumption_l, eager.air_consumption_l, rtol=0, atol=0, equal_nan=True)
    assert (again.reason == eager.reason).all() and (again.feasible == eager.feasible).all()
    with pytest.raises(InvalidInput):
        pn.evaluate_grid(**{**kw, "minimum_mbar": [0.0]}, out=again)


def test_grid_pickles_with_its_cycle_details():
    import pickle
    kw = dict(dead_volume_cm3=[600.0, 60.0], system_leak_rate_mbar_s=[50.0, 0.0], suction_flow_l_min=60.0,
              air_consumption_l_min=120.0, target_mbar=np.arange(100.0, 901.0, 100.0),
              minimum_mbar=np.arange(0.0, 851.0, 100.0), process_time_s=3.0, ambient_mbar=1000.0)
    grid = pn.evaluate_grid(**kw)
    again = pickle.loads(pickle.dumps(grid))
    for name in ("air_consumption_l", "ejector_on_time_s", "full_cycles", "leak_fraction", "reevacuation_fraction",
                 "evacuation_time_s", "continuous_air_consumption_l"):
        assert_allclose(getattr(again, name), getattr(grid, name), rtol=0, atol=0, equal_nan=True)
    assert (again.reason == grid.reason).all() and (again.feasible == grid.feasible).all()


def test_underflowing_inputs_are_invalid_input_not_arithmetic_errors():
    # Found by fuzzing: a step of 1e-310 mbar made the point count int(inf) (OverflowError), and
    # a suction flow of 5e-324 l/min, positive, became 0 l/s and divided the volume (ZeroDivisionError).
    with pytest.raises(InvalidInput) as exc:
        pn.pressure_axis_points(100.0, 900.0, 1e-310)
    assert exc.value.errors[0]["field"] == "step"
    assert pn.pressure_axis_points(100.0, 900.0, 800.0 / 2.0**52) == 2**52 + 1    # a huge count, but a count
    with pytest.raises(InvalidInput) as exc:
        pn.evaluate_cycle(dead_volume_cm3=100.0, system_leak_rate_mbar_s=1.0,
                          suction_flow_l_min=5e-324, air_consumption_l_min=10.0, target_mbar=600.0,
                          minimum_mbar=400.0, process_time_s=5.0)
    assert exc.value.errors[0]["field"] == "suction_flow_l_min"

"""Hoses that throttle (docs/model.md §9): one hose's flow, the effective ejector curve, limits.

The references are independent of gripdb.core.pneumatics.hoses' solution method:
- one hose: §9.1 exactly as written (f = max(64/Re, 0.3164·Re^-¼), Re from Q) solved for Q by
  scipy.optimize.brentq;
- the system: the distributor pressure by brentq on the flow balance Σ_i Q_i(p, p_e) = Q(p_a − p_e)
  at every point scipy.integrate.quad asks for, the hose flows Q_i from :func:`hose_flow_nl_min`
  (itself checked against brentq on §9.1 above), the curve by np.interp;
- the vendors' numbers of §9.1 and hand-derived values in the comments.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import quad
from scipy.optimize import brentq

from gripdb.core.errors import InvalidInput
from gripdb.core.pneumatics import curve as cv
from gripdb.core.pneumatics import hoses as hs

P_N = 1013.25                          # mbar
PA = 1013.25                           # ambient, mbar
RHO_N, MU = 1.204, 1.81e-5             # kg/m³, Pa·s (docs/model.md §8 common notation)
PIAB = cv.EjectorCurve(np.arange(8) * 100.0, np.array([1.34, 0.73, 0.55, 0.35, 0.23, 0.17, 0.13, 0.0]) * 60.0)


# --- references ------------------------------------------------------------------------------------

def flow_by_brentq(p_up_mbar: float, p_dn_mbar: float, d_mm: float, length_mm: float) -> float:
    """§9.1 as written, solved for Q (Nl/min) by brentq: f(Re)·(ℓ/d)·ρ_n·p_n·(Q/A)² = p_up² − p_dn²."""
    d, ell = d_mm * 1e-3, length_mm * 1e-3
    area = math.pi * d * d / 4.0
    lhs = (p_up_mbar - p_dn_mbar) * (p_up_mbar + p_dn_mbar) * 1e4     # p_up² − p_dn², Pa², no cancellation

    def residual(q_m3_s: float) -> float:
        re = RHO_N * q_m3_s * d / (area * MU)
        f = max(64.0 / re, 0.3164 * re ** -0.25)
        return f * (ell / d) * RHO_N * (P_N * 100.0) * (q_m3_s / area) ** 2 - lhs

    return brentq(residual, 1e-30, 100.0, xtol=1e-30, rtol=1e-15, maxiter=500) * 60000.0


def q_eff_by_brentq(curve: cv.EjectorCurve, d_mm: np.ndarray, length_mm: np.ndarray, dp: float) -> float:
    """Q_eff(Δp), Nl/min: p_e by brentq on Σ_i Q_i(p, p_e) − Q(p_a − p_e) over p_e ∈ [p_a − Δp_max, p]."""
    p = PA - dp
    vac, flow = curve.vacuum_mbar, curve.suction_flow_nl_min
    dp_max = float(vac[-1])
    if dp >= dp_max:
        return 0.0

    def balance(p_e: float) -> float:
        return float(np.sum(hs.hose_flow_nl_min(p, p_e, d_mm, length_mm))) - float(np.interp(PA - p_e, vac, flow))

    p_e = brentq(balance, PA - dp_max, p, xtol=1e-13, rtol=1e-15, maxiter=500)
    return float(np.interp(PA - p_e, vac, flow))


def kinks_by_brentq(curve: cv.EjectorCurve, d_mm: np.ndarray, length_mm: np.ndarray) -> list[float]:
    """The gripper vacuum Δp at which the distributor sits at each breakpoint Δp_j of the curve
    (Q_eff's kinks): p from brentq on Σ_i Q_i(p, p_a − Δp_j) = Q_j."""
    out = []
    for dp_j, q_j in zip(curve.vacuum_mbar[1:-1], curve.suction_flow_nl_min[1:-1]):
        p_e = PA - dp_j
        p = brentq(lambda p: float(np.sum(hs.hose_flow_nl_min(p, p_e, d_mm, length_mm))) - q_j, p_e, 1e6,
                   xtol=1e-13, rtol=1e-15, maxiter=500)
        if p < PA:
            out.append(PA - p)
    return out


def time_by_quadrature(curve, d_mm, length_mm, volume_cm3, leak_ncm3_s, lo, hi) -> float:
    """(V/p_n)·∫_lo^hi dΔp/(Q_eff(Δp) − q), s, by adaptive quadrature, Q_eff root-found at every point."""
    def integrand(dp: float) -> float:
        return 1.0 / (q_eff_by_brentq(curve, d_mm, length_mm, dp) * 1000.0 / 60.0 - leak_ncm3_s)
    inner = [v for v in kinks_by_brentq(curve, d_mm, length_mm) if lo < v < hi]
    value, _ = quad(integrand, lo, hi, points=inner or None, epsabs=0.0, epsrel=1e-7, limit=400)
    return volume_cm3 / P_N * value


def library_time(curve, volume_cm3, leak_ncm3_s, lo, hi) -> float:
    f = cv.cumulative_time_s(curve, volume_cm3, leak_ncm3_s, [hi, lo])[0]
    return float(f[0] - f[1])


def random_system(rng: np.random.Generator) -> dict:
    """A random layout (1–8 cups on a plate, distributor at the centre of mass), hose size, curve and leak."""
    n = int(rng.integers(1, 9))
    positions = rng.uniform([-300.0, -200.0], [300.0, 200.0], (n, 2))
    d = float(rng.choice([2.0, 4.0, 6.0, 8.0]))
    hoses = hs.hoses_from_layout(positions, d, extra_hose_length_mm=float(rng.uniform(0.0, 2000.0)))
    points = int(rng.integers(2, 10))
    dp_max = rng.uniform(500.0, 950.0)
    vac = np.concatenate([[0.0], np.sort(rng.uniform(0.0, dp_max, points - 2)), [dp_max]])
    vac = np.unique(vac)
    flow = np.sort(rng.uniform(0.0, 1.0, vac.size))[::-1] * rng.uniform(10.0, 400.0)
    flow[0] = max(flow[0], 1.0)
    flow[-1] = 0.0
    curve = cv.EjectorCurve(vac, flow)
    return dict(curve=curve, hoses=hoses, volume=rng.uniform(20.0, 3000.0),
                leak_fraction=0.0 if rng.random() < 0.3 else rng.uniform(0.0, 0.6))


# --- one hose (§9.1) --------------------------------------------------------------------------------

def test_transition_reynolds_number_by_hand():
    # 64/Re = 0.3164·Re^-¼  ⇔  Re^¾ = 64/0.3164 = 202.275  ⇔  Re = 202.275^(4/3) = 1187.38
    assert hs.TRANSITION_REYNOLDS == pytest.approx(1187.38, abs=0.01)


def test_vendor_checks_of_section_9_1():
    # 0.5 m of 6 mm at 30 Nl/min, 500 mbar absolute upstream: Re = 4ρ_nQ/(πdμ) = 7059 (Blasius),
    # f = 0.3164/7059^¼ = 0.03452, X = f·(ℓ/d)·ρ_n·p_n·(Q/A)² = 0.03452·83.33·121995·17.68² = 1.097e8 Pa²,
    # p_dn = √(5e4² − 1.097e8) = 48890 Pa: 11.1 mbar lost. At 116 Nl/min X grows by (116/30)^1.75 =
    # 10.66 to 1.170e9 Pa², p_dn = 36470 Pa: 135.3 mbar lost. (MODEL §9.1: "≈ 11", "≈ 135".)
    assert hs.hose_pressure_drop_mbar(30.0, 500.0, 6.0, 500.0) == pytest.approx(11.1, abs=0.05)
    assert hs.hose_pressure_drop_mbar(116.0, 500.0, 6.0, 500.0) == pytest.approx(135.3, abs=0.1)
    # and back: the flow through the hose at those pressures is the flow we started from
    for q in (30.0, 116.0):
        p_dn = 500.0 - hs.hose_pressure_drop_mbar(q, 500.0, 6.0, 500.0)
        assert hs.hose_flow_nl_min(500.0, p_dn, 6.0, 500.0) == pytest.approx(q, rel=1e-12)
        assert flow_by_brentq(500.0, p_dn, 6.0, 500.0) == pytest.approx(q, rel=1e-10)


def test_laminar_flow_is_hagen_poiseuille_by_hand():
    # 1 m of 2 mm from 1000 to 999 mbar absolute: X = (1e5² − 99900²) = 1.999e7 Pa², laminar
    # Q = π·d⁴·X/(256·μ·ℓ·p_n) = 1.00481e-3/(4.6336e-3·101325) = 1.00481e-3/469.50 = 2.1402e-6 m³/s
    # = 0.12841 Nl/min; Re = 4ρ_nQ/(πdμ) = 1.0307e-5/1.1373e-7 = 90.6 < 1187: laminar indeed.
    assert hs.hose_flow_nl_min(1000.0, 999.0, 2.0, 1000.0) == pytest.approx(0.12841, rel=1e-4)


def test_one_hose_against_brentq_on_section_9_1():
    rng = np.random.default_rng(91)
    for _ in range(300):
        p_up = rng.uniform(50.0, 1100.0)
        p_dn = p_up * rng.choice([rng.uniform(0.0, 1.0), 1.0 - 10.0 ** rng.uniform(-8.0, -1.0)])
        d = rng.uniform(0.5, 20.0)
        length = 10.0 ** rng.uniform(0.0, 5.0)
        ours = hs.hose_flow_nl_min(p_up, p_dn, d, length)
        assert ours == pytest.approx(flow_by_brentq(p_up, p_dn, d, length), rel=1e-9)
        # the inverse gives the pressure back
        drop = hs.hose_pressure_drop_mbar(ours, p_up, d, length)
        assert drop == pytest.approx(p_up - p_dn, rel=1e-8, abs=1e-9 * p_up)


def test_flow_is_signed_vectorised_and_zero_length_is_free():
    q = hs.hose_flow_nl_min([500.0, 400.0, 450.0], [400.0, 500.0, 450.0], 6.0, [1000.0])
    assert q[0] > 0.0 and q[1] == pytest.approx(-q[0], rel=1e-15) and q[2] == 0.0
    assert hs.hose_flow_nl_min(np.full((2, 3), 500.0), 400.0, 6.0, 0.0).shape == (2, 3)
    assert hs.hose_flow_nl_min(500.0, 400.0, 6.0, 0.0) == math.inf
    assert hs.hose_flow_nl_min(500.0, 500.0, 6.0, 0.0) == 0.0
    assert hs.hose_pressure_drop_mbar(50.0, 500.0, 6.0, 0.0) == 0.0
    # a flow the hose cannot pass even into a perfect vacuum has no downstream pressure
    q_max = hs.hose_flow_nl_min(100.0, 0.0, 2.0, 5000.0)
    assert math.isnan(hs.hose_pressure_drop_mbar(1.01 * q_max, 100.0, 2.0, 5000.0))
    assert hs.hose_pressure_drop_mbar(q_max, 100.0, 2.0, 5000.0) == pytest.approx(100.0, rel=1e-9)


@pytest.mark.parametrize("kwargs, field", [
    (dict(p_up_mbar_abs=-1.0), "p_up_mbar_abs"), (dict(inner_diameter_mm=0.0), "inner_diameter_mm"),
    (dict(length_mm=-5.0), "length_mm"), (dict(p_dn_mbar_abs=math.nan), "p_dn_mbar_abs")])
def test_one_hose_rejects_impossible_input(kwargs, field):
    args = dict(p_up_mbar_abs=500.0, p_dn_mbar_abs=400.0, inner_diameter_mm=6.0, length_mm=1000.0) | kwargs
    with pytest.raises(InvalidInput) as err:
        hs.hose_flow_nl_min(**args)
    assert err.value.errors[0]["field"] == field


# --- the set of hoses -------------------------------------------------------------------------------

def test_hoses_from_layout_lengths_by_hand():
    # cups at (300, 400) and (0, −100) from a distributor at the origin, 100 mm extra:
    # ℓ = 100 + 500 = 600 mm and 100 + 100 = 200 mm (docs/model.md §2)
    hoses = hs.hoses_from_layout([[300.0, 400.0], [0.0, -100.0]], 4.0)
    assert_allclose(hoses.length_mm, [600.0, 200.0])
    assert_allclose(hoses.inner_diameter_mm, [4.0, 4.0])
    assert hoses.count == 2 and not hoses.free


@pytest.mark.parametrize("d, length, field", [([], [], "hoses"), ([], 5.0, "hoses"),
                                               (6.0, [1.0, -1.0], "hoses.length_mm"),
                                               ([6.0, 0.0], 100.0, "hoses.inner_diameter_mm"),
                                               ([6.0, 4.0], [1.0, 2.0, 3.0], "hoses")])
def test_hoses_reject_impossible_sets(d, length, field):
    with pytest.raises(InvalidInput) as err:
        hs.Hoses(inner_diameter_mm=np.asarray(d), length_mm=np.asarray(length))
    assert err.value.errors[0]["field"] == field


def test_a_curve_beyond_ambient_is_refused():
    curve = cv.EjectorCurve(np.array([0.0, 950.0]), np.array([50.0, 0.0]))
    with pytest.raises(InvalidInput) as err:
        hs.effective_curve(curve, hs.Hoses(6.0, [500.0]), 900.0)
    assert err.value.errors[0]["field"] == "ejector_curve"


# --- the system (§9.2) ------------------------------------------------------------------------------

def test_operating_point_against_brentq_by_hand_case():
    # one 6 mm hose of 1 m on the Piab-type curve, gripper at 300 mbar vacuum
    hoses = hs.Hoses(6.0, [1000.0])
    point = hs.hose_operating_point(PIAB, hoses, PA, 300.0)
    q_ref = q_eff_by_brentq(PIAB, hoses.inner_diameter_mm, hoses.length_mm, 300.0)
    assert point.effective_suction_flow_nl_min == pytest.approx(q_ref, rel=1e-9)
    # consistency of the three: Q(Δp_e) on the curve, and the hose passes it with that loss
    dist = point.distributor_vacuum_mbar
    assert point.effective_suction_flow_nl_min == pytest.approx(np.interp(dist, PIAB.vacuum_mbar,
                                                                          PIAB.suction_flow_nl_min), rel=1e-12)
    assert point.hose_pressure_loss_mbar == pytest.approx(dist - 300.0, rel=1e-12)
    assert hs.hose_pressure_drop_mbar(q_ref, PA - 300.0, 6.0, 1000.0) == pytest.approx(
        point.hose_pressure_loss_mbar, rel=1e-7)
    assert 0.0 < point.hose_pressure_loss_mbar < 50.0


def test_operating_point_edges_and_shapes():
    hoses = hs.Hoses([4.0, 6.0], [800.0, 1200.0])
    points = hs.hose_operating_point(PIAB, hoses, PA, [[0.0, 700.0], [750.0, 350.0]])
    assert points.distributor_vacuum_mbar.shape == (2, 2)
    # at Δp_max the ejector sucks nothing: no flow, no loss
    assert points.distributor_vacuum_mbar[0, 1] == 700.0
    assert points.hose_pressure_loss_mbar[0, 1] == 0.0 and points.effective_suction_flow_nl_min[0, 1] == 0.0
    assert np.isnan(points.distributor_vacuum_mbar[1, 0])             # above the maximum vacuum
    for i, dp in ((0, 0.0), (1, 350.0)):
        q_ref = q_eff_by_brentq(PIAB, hoses.inner_diameter_mm, hoses.length_mm, dp)
        assert points.effective_suction_flow_nl_min[i, i] == pytest.approx(q_ref, rel=1e-9)
    free = hs.hose_operating_point(PIAB, hs.Hoses(6.0, [0.0, 500.0]), PA, 250.0)
    assert free.distributor_vacuum_mbar == 250.0 and free.hose_pressure_loss_mbar == 0.0
    assert free.effective_suction_flow_nl_min == pytest.approx(np.interp(250.0, PIAB.vacuum_mbar,
                                                                         PIAB.suction_flow_nl_min), rel=1e-15)


def test_effective_curve_is_a_curve_below_the_ejectors():
    hoses = hs.Hoses(4.0, [900.0, 1500.0, 600.0])
    eff = hs.effective_curve(PIAB, hoses, PA)
    assert eff.vacuum_mbar[0] == 0.0 and eff.max_vacuum_mbar == PIAB.max_vacuum_mbar
    assert eff.suction_flow_nl_min[-1] == 0.0
    assert np.all(eff.suction_flow_nl_min <= np.interp(eff.vacuum_mbar, PIAB.vacuum_mbar,
                                                       PIAB.suction_flow_nl_min))
    # every point of the table lies on the exact Q_eff (it is made of exact points)
    for dp, q in zip(eff.vacuum_mbar[::7], eff.suction_flow_nl_min[::7]):
        assert q == pytest.approx(q_eff_by_brentq(PIAB, hoses.inner_diameter_mm, hoses.length_mm, dp),
                                  rel=1e-8, abs=1e-12)
    assert hs.effective_curve(PIAB, hs.Hoses(6.0, [0.0, 500.0]), PA) is PIAB      # a zero-length hose: free


@pytest.mark.parametrize("seed", range(8))
def test_evacuation_times_with_hoses_against_quadrature(seed):
    """T(0 → Δp) and T(Δp_min → Δp) on the effective curve vs quad with a root-found p_e at every point."""
    rng = np.random.default_rng(1400 + seed)
    case = random_system(rng)
    curve, hoses, volume = case["curve"], case["hoses"], case["volume"]
    q0 = q_eff_by_brentq(curve, hoses.inner_diameter_mm, hoses.length_mm, 0.0)
    leak = case["leak_fraction"] * q0 * 1000.0 / 60.0                          # Ncm³/s
    eff = hs.effective_curve(curve, hoses, PA, leak_ncm3_s=leak)
    # the reachable vacuum of the exact Q_eff, by bisection on the reference
    lo, hi = 0.0, curve.max_vacuum_mbar
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        g = q_eff_by_brentq(curve, hoses.inner_diameter_mm, hoses.length_mm, mid) * 1000.0 / 60.0 - leak
        lo, hi = (mid, hi) if g > 0.0 else (lo, mid)
    reach = lo
    assert cv.reachable_vacuum_mbar(eff, leak) == pytest.approx(reach, rel=1e-6)
    target = rng.uniform(0.3, 0.97) * reach
    minimum = rng.uniform(0.2, 0.95) * target
    for a, b in ((0.0, target), (minimum, target)):
        ref = time_by_quadrature(curve, hoses.inner_diameter_mm, hoses.length_mm, volume, leak, a, b)
        assert library_time(eff, volume, leak, a, b) == pytest.approx(ref, rel=1e-3)


def test_constant_model_with_hoses_against_quadrature():
    # the constant model's equivalent curve (S = 200 l/min, k_ev = 1.3) through 2 × 3 m of 4 mm hose
    curve = cv.constant_curve(200.0, 1.3, PA)
    hoses = hs.Hoses(4.0, [3000.0, 3000.0])
    eff = hs.effective_curve(curve, hoses, PA, max_target_mbar=900.0)
    for a, b in ((0.0, 600.0), (500.0, 850.0), (0.0, 900.0)):
        ref = time_by_quadrature(curve, hoses.inner_diameter_mm, hoses.length_mm, 500.0, 0.0, a, b)
        assert library_time(eff, 500.0, 0.0, a, b) == pytest.approx(ref, rel=1e-3)


@pytest.mark.parametrize("hoses", [hs.Hoses(100.0, [500.0, 800.0]), hs.Hoses(6.0, [0.01, 0.02, 0.01])],
                         ids=["very wide", "very short"])
def test_wide_or_short_hoses_give_the_section_8_answer(hoses):
    for curve in (PIAB, cv.constant_curve(100.0, 1.3, PA)):
        eff = hs.effective_curve(curve, hoses, PA, max_target_mbar=690.0)
        for a, b in ((0.0, 650.0), (400.0, 690.0)):
            assert library_time(eff, 300.0, 5.0, a, b) == pytest.approx(library_time(curve, 300.0, 5.0, a, b),
                                                                        rel=1e-3)


def test_a_thinner_hose_is_slower_at_equal_volume():
    lengths = [700.0, 900.0, 1100.0, 1300.0]
    times = [library_time(hs.effective_curve(PIAB, hs.Hoses(d, lengths), PA), 200.0, 0.0, 0.0, 600.0)
             for d in (8.0, 6.0, 4.0, 2.0)]
    assert all(a < b for a, b in zip(times, times[1:]))
    # a longer hose likewise
    longer = [library_time(hs.effective_curve(PIAB, hs.Hoses(4.0, [x] * 4), PA), 200.0, 0.0, 0.0, 600.0)
              for x in (500.0, 2000.0, 8000.0)]
    assert all(a < b for a, b in zip(longer, longer[1:]))


def test_table_size_is_bounded_and_rtol_refines():
    hoses = hs.Hoses(4.0, [1000.0, 2500.0])
    coarse = hs.effective_curve(PIAB, hoses, PA, rtol=1e-2)
    fine = hs.effective_curve(PIAB, hoses, PA, rtol=1e-6)
    assert coarse.vacuum_mbar.size < fine.vacuum_mbar.size
    capped = hs.effective_curve(PIAB, hoses, PA, rtol=1e-9, max_points=40)
    assert capped.vacuum_mbar.size <= 40
    with pytest.raises(InvalidInput):
        hs.effective_curve(PIAB, hoses, PA, rtol=0.0)
    with pytest.raises(InvalidInput):
        hs.effective_curve(PIAB, hoses, PA, max_points=1)


def test_effective_curves_of_a_batch_are_those_of_one_at_a_time():
    rng = np.random.default_rng(77)
    cases = [random_system(rng) for _ in range(6)]
    curves = [c["curve"] for c in cases] + [cv.constant_curve(150.0, 1.3, PA), PIAB]
    hoses = [c["hoses"] for c in cases] + [hs.Hoses(4.0, [2500.0, 2600.0]), hs.Hoses(6.0, [0.0, 300.0])]
    leaks = rng.uniform(0.0, 50.0, len(curves))
    tops = [None] * 6 + [900.0, None]
    batch = hs.effective_curves(curves, hoses, PA, leak_ncm3_s=leaks,
                                max_target_mbar=[np.inf if x is None else x for x in tops])
    assert batch[-1] is PIAB                                                   # the free set of hoses
    for curve, hose, leak, top, got in zip(curves, hoses, leaks, tops, batch):
        alone = hs.effective_curve(curve, hose, PA, leak_ncm3_s=float(leak), max_target_mbar=top)
        assert_allclose(got.vacuum_mbar, alone.vacuum_mbar, rtol=1e-14, atol=0.0)
        assert_allclose(got.suction_flow_nl_min, alone.suction_flow_nl_min, rtol=1e-14, atol=0.0)
    with pytest.raises(InvalidInput):
        hs.effective_curves(curves, hoses[:-1], PA)


def test_grid_and_calculator_take_the_effective_curve_unchanged():
    # §8's machinery on Q_eff: the grid's t_E and the scalar cycle's t_E, t_R against quadrature
    from gripdb.core.pneumatics import evaluate_cycle, evaluate_grid

    hoses = hs.hoses_from_layout([[250.0, 150.0], [-250.0, 150.0], [-250.0, -150.0], [250.0, -150.0]], 4.0)
    volume, leak_rate = 150.0, 20.0                                    # cm³, mbar/s
    leak = leak_rate * volume / P_N                                    # q = L_sys·V/p_n, Ncm³/s (§8.2)
    eff = hs.effective_curve(PIAB, hoses, PA, leak_ncm3_s=leak)
    grid = evaluate_grid(dead_volume_cm3=volume, system_leak_rate_mbar_s=leak_rate, suction_flow_l_min=1.0,
                         air_consumption_l_min=100.0, target_mbar=[400.0, 600.0], minimum_mbar=[300.0],
                         process_time_s=10.0, ejector_curves=[eff])
    d, ell = hoses.inner_diameter_mm, hoses.length_mm
    for ti, target in enumerate((400.0, 600.0)):
        ref = time_by_quadrature(PIAB, d, ell, volume, leak, 0.0, target)
        assert grid.evacuation_time_s[0, ti] == pytest.approx(ref, rel=1e-3)
    cycle = evaluate_cycle(dead_volume_cm3=volume, system_leak_rate_mbar_s=leak_rate, air_consumption_l_min=100.0,
                           target_mbar=600.0, minimum_mbar=300.0, process_time_s=10.0, ejector_curve=eff)
    assert cycle.evacuation_time_s == pytest.approx(time_by_quadrature(PIAB, d, ell, volume, leak, 0.0, 600.0),
                                                    rel=1e-3)
    assert cycle.reevacuation_time_s == pytest.approx(time_by_quadrature(PIAB, d, ell, volume, leak, 300.0, 600.0),
                                                      rel=1e-3)


def test_many_hoses_across_both_regimes_lie_on_the_balance():
    # 30 hoses of 2–8 mm and 1 cm to 10 m: at every flow some are laminar and some Blasius, so
    # G⁻¹ crosses many of its pieces; each table point must still solve the balance (brentq)
    rng = np.random.default_rng(30)
    hoses = hs.Hoses(rng.choice([2.0, 4.0, 6.0, 8.0], 30), 10.0 ** rng.uniform(1.0, 4.0, 30))
    curve = cv.EjectorCurve(np.array([0.0, 200.0, 500.0, 850.0]), np.array([900.0, 600.0, 150.0, 0.0]))
    eff = hs.effective_curve(curve, hoses, PA)
    for dp, q in zip(eff.vacuum_mbar[::5], eff.suction_flow_nl_min[::5]):
        assert q == pytest.approx(q_eff_by_brentq(curve, hoses.inner_diameter_mm, hoses.length_mm, dp),
                                  rel=1e-9, abs=1e-12)
    point = hs.hose_operating_point(curve, hoses, PA, [0.0, 123.0, 640.0])
    for dp, q in zip((0.0, 123.0, 640.0), point.effective_suction_flow_nl_min):
        assert q == pytest.approx(q_eff_by_brentq(curve, hoses.inner_diameter_mm, hoses.length_mm, dp), rel=1e-9)

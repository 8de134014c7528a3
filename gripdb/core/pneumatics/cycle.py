"""The compressed-air cycle at one operating point (paper Eqs. 4–10, docs/model.md §4 and §8)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from gripdb.core.errors import InvalidInput
from gripdb.core.pneumatics.common import (CM3_PER_L, DEFAULT_AMBIENT_MBAR, DEFAULT_EVACUATION_FACTOR,
                                           MIN_LEAK_RATE_MBAR_S, PRESSURE_RESOLUTION_MBAR, REASON_ABOVE_EJECTOR_MAX,
                                           REASON_BELOW_REQUIRED_MINIMUM, REASON_HYSTERESIS_BELOW_MINIMUM,
                                           REASON_LEAK_EXCEEDS_SUCTION, REASON_MINIMUM_NOT_BELOW_TARGET,
                                           REASON_OK, REASON_SWITCHING_TOO_FREQUENT, REASON_TARGET_NOT_REACHED,
                                           REASONS, S_PER_MIN, UNDEFINED_CYCLE_REASONS, check_ambient_and_factor,
                                           check_pressures, limit, scalar, unresolvable)
from gripdb.core.pneumatics.curve import (NORMAL_PRESSURE_MBAR, EjectorCurve, cumulative_time_s,
                                          reachable_vacuum_mbar)

@dataclass(frozen=True)
class CycleResult:
    """Compressed-air use of one configuration at one operating point (paper Eqs. 4–10, §8).

    ``None`` marks a quantity that does not exist at this point (see the module's reason table).
    """

    system_leak_rate_mbar_s: float
    evacuation_time_s: float | None          # t_E, Eq. 4 / §8.3
    reevacuation_time_s: float | None        # t_R
    leak_phase_time_s: float | None          # t_L (None also when L_sys = 0: the phase never ends)
    full_cycles: int | None                  # x, Eq. 7
    leak_fraction: float | None              # y, Eqs. 8/9
    reevacuation_fraction: float | None      # z, Eqs. 8/9
    ejector_on_time_s: float | None          # t_on = t_E + (x + z)·t_R + (1 + N_p)·t_sw
    air_consumption_l: float | None          # C, Eq. 10, normal litres
    continuous_air_consumption_l: float      # baseline C_EJ·t_P (ejector never switched off)
    feasible: bool
    reason: str
    energy_wh: float | None = None           # C·e_air when e_air was given
    reachable_vacuum_mbar: float | None = None   # the highest vacuum reachable: min(Δp_reach of §8.3, Δp_max)
    pulses: int | None = None                # N_p, re-evacuation pulses in the holding time, §8.4
    leak_throughput_ncm3_s: float | None = None  # q = L_sys·V/p_n, §8.2


#: ``(code, t_E, t_R, t_L, x, y, z, t_on, N_p)`` of :func:`cycle_point`.
CyclePoint = tuple[int, float | None, float | None, float | None, int | None, float | None, float | None,
                   float | None, int | None]


def constant_reach_mbar(leak_rate_mbar_s: float, tau_s: float, ambient_mbar: float) -> float:
    """Δp_reach of the constant model (docs/model.md §8.3 with §8.1's equivalent curve), mbar.

    Q(Δp) = (S/k_ev)·(p_a − Δp)/p_n meets the leak q = L_sys·V/p_n where p_a − Δp = L_sys·τ,
    τ = k_ev·V/S (s): the evacuation's rate (p_a − Δp)/τ equals the leak's. p_a without a leak.
    """
    return ambient_mbar if leak_rate_mbar_s < MIN_LEAK_RATE_MBAR_S else ambient_mbar - leak_rate_mbar_s * tau_s


def cycle_point(dead_volume_l: float, leak_rate_mbar_s: float, suction_flow_l_s: float,
                target_mbar: float, minimum_mbar: float, process_time_s: float,
                ambient_mbar: float, evacuation_factor: float, max_vacuum_mbar: float,
                required_minimum_mbar: float, details: bool = True, *,
                cumulative_s: tuple[float, float] | None = None, reachable_mbar: float | None = None,
                switching_time_s: float = 0.0, min_hysteresis_mbar: float = 0.0,
                max_switching_hz: float = math.inf) -> CyclePoint:
    """The cycle at one point in plain Python floats (no validation, no unit conversion).

    Returns ``(code, t_E, t_R, t_L, x, y, z, t_on, N_p)``; undefined entries are ``None``. This is
    the reference the vectorised grid is tested against and the loop the benchmark times, so it
    does the same arithmetic in the same order as :func:`_grid_block`. ``details=False`` skips Δt,
    y and z (returned as None), as the grid does unless its x, y, z are asked for: the benchmark's
    like-for-like loop.

    The ejector (docs/model.md §8): ``cumulative_s`` None is the constant model of §4 — t_E and
    t_R in the paper's form from S (``suction_flow_l_s``) and k_ev, Δp_reach = p_a − L_sys·τ
    (:func:`constant_reach_mbar`). With a curve, ``cumulative_s`` = (F(Δp), F(Δp_min)), F the
    time to evacuate from 0 (§8.3, :func:`gripdb.core.pneumatics.curve.cumulative_time_s`,
    +inf from Δp_reach on) and ``reachable_mbar`` its Δp_reach: t_E = F(Δp), t_R = F(Δp) − F(Δp_min).
    Valves (§8.4): t_on gains (1 + N_p)·``switching_time_s``; a hysteresis below
    ``min_hysteresis_mbar`` or a pulse rate 1/(t_L + t_R) above ``max_switching_hz`` is
    inadmissible (0 and inf switch the rules off: Eqs. 4–10 exactly).
    """
    above_max = target_mbar > max_vacuum_mbar
    hysteresis_mbar = target_mbar - minimum_mbar
    absolute_mbar = ambient_mbar - target_mbar                          # p_e, absolute pressure
    if cumulative_s is None:
        tau_s = evacuation_factor * dead_volume_l / suction_flow_l_s   # time constant k_ev·V/S
        reach_mbar = constant_reach_mbar(leak_rate_mbar_s, tau_s, ambient_mbar)
        # ln(p_a/(p_a − Δp)) = log1p(Δp/(p_a − Δp)): no cancellation for small Δp.
        t_e = tau_s * math.log1p(target_mbar / absolute_mbar)          # Eq. 4
    else:
        reach_mbar = math.inf if reachable_mbar is None else reachable_mbar
        t_e = cumulative_s[0]                                          # §8.3, T(0 → Δp)
    leak_exceeds = target_mbar >= reach_mbar
    if hysteresis_mbar < PRESSURE_RESOLUTION_MBAR:
        code = REASON_MINIMUM_NOT_BELOW_TARGET
    elif above_max:
        code = REASON_ABOVE_EJECTOR_MAX
    elif leak_exceeds:
        code = REASON_LEAK_EXCEEDS_SUCTION
    elif hysteresis_mbar < min_hysteresis_mbar:
        code = REASON_HYSTERESIS_BELOW_MINIMUM
    else:
        code = REASON_OK
    hold_s = process_time_s - t_e
    if code == REASON_OK and not hold_s > 0.0:
        code = REASON_TARGET_NOT_REACHED
    if code in UNDEFINED_CYCLE_REASONS or not hold_s > 0.0:
        # No evacuation time exists above the ejector's maximum or the leak equilibrium.
        return code, None if (above_max or leak_exceeds) else t_e, None, None, None, None, None, None, None
    if cumulative_s is None:
        # ln((p_a − Δp_min)/(p_a − Δp)) = log1p((Δp − Δp_min)/(p_a − Δp)): stays > 0 for any
        # hysteresis > 0, where a difference of two logarithms of ~p_a can round to 0.
        t_r = tau_s * math.log1p(hysteresis_mbar / absolute_mbar)      # one re-evacuation
    else:
        t_r = cumulative_s[0] - cumulative_s[1]                        # §8.3, T(Δp_min → Δp)
    if t_r <= 0.0 or not math.isfinite(hold_s / t_r):
        raise unresolvable()
    t_l: float | None
    y: float | None
    z: float | None
    if leak_rate_mbar_s >= MIN_LEAK_RATE_MBAR_S:
        t_l = hysteresis_mbar * (1.0 / leak_rate_mbar_s)                # one leak phase
        period_s = t_l + t_r
        x = math.floor(hold_s / period_s)                               # Eq. 7
        if details:
            dt = hold_s - x * period_s
            # Eqs. 8/9 in one line each (y < 1 ⇔ z = 0). The clamps only matter when x is so
            # large (≳ 1e15 cycles) that Δt is lost to rounding; they keep y, z in [0, 1].
            y = min(max(dt / t_l, 0.0), 1.0)
            z = min(max(dt - t_l, 0.0) / t_r, 1.0)
        else:
            y = z = None
        # The ejector's re-evacuation time (x + z)·t_R of Eq. 10, without z: z·t_R = Δt − t_L where
        # positive (Eq. 9) and Δt = hold − x·(t_L + t_R) (Eq. 7) give x·t_R + z·t_R =
        # max(x·t_R, hold − (x + 1)·t_L). It is continuous where rounding moves x by one at a
        # whole number of cycles, and it is what the grid computes (two passes fewer).
        late_s, early_s = hold_s - (x + 1) * t_l, x * t_r
        reevacuating_s = max(early_s, late_s)
        pulses = x + (1 if late_s > early_s else 0)                     # N_p = x + [z > 0], §8.4
        if code == REASON_OK and 1.0 / period_s > max_switching_hz:
            code = REASON_SWITCHING_TOO_FREQUENT
    else:
        t_l, x, y, z = None, 0, 0.0, 0.0                                # no leak: hold forever
        reevacuating_s = 0.0
        pulses = 0
    t_on = t_e + reevacuating_s                                         # Eq. 10 / C_EJ
    t_on = t_on + (1 + pulses) * switching_time_s                       # §8.4: each switch-on
    if code == REASON_OK and minimum_mbar < required_minimum_mbar:
        code = REASON_BELOW_REQUIRED_MINIMUM
    return code, t_e, t_r, t_l, x, y, z, t_on, pulses


def evaluate_cycle(*, dead_volume_cm3: float, system_leak_rate_mbar_s: float,
                   suction_flow_l_min: float | None = None, air_consumption_l_min: float,
                   target_mbar: float, minimum_mbar: float, process_time_s: float,
                   ambient_mbar: float = DEFAULT_AMBIENT_MBAR,
                   evacuation_factor: float = DEFAULT_EVACUATION_FACTOR,
                   max_vacuum_mbar: float = math.inf, required_minimum_mbar: float = 0.0,
                   air_specific_energy_kwh_per_m3: float | None = None,
                   ejector_curve: EjectorCurve | None = None, switching_time_s: float = 0.0,
                   min_hysteresis_mbar: float = 0.0, max_switching_hz: float | None = None) -> CycleResult:
    """Air consumption of one configuration at one operating point (paper Eqs. 4–10, docs/model.md §8).

    dead_volume_cm3 : V, cm³ (> 0)
    system_leak_rate_mbar_s : L_sys, mbar/s (≥ 0), already scaled to V (:func:`system_leak_rate_mbar_s`)
    suction_flow_l_min : S, l/min (> 0), the constant model of §4; or
    ejector_curve : the ejector's characteristic (§8.1), one or the other
    air_consumption_l_min : C_EJ, l/min (≥ 0)
    target_mbar : Δp (0 < Δp < p_a);  minimum_mbar : Δp_min (0 ≤ Δp_min < p_a)
    process_time_s : t_P, holding duration counted from the start of evacuation (> 0)
    ambient_mbar : p_a;  evacuation_factor : k_ev (constant model only)
    max_vacuum_mbar : the ejector's maximum vacuum (default: no limit; with a curve the lower of
    this and the curve's last point)
    required_minimum_mbar : Δp_req; the point is infeasible when Δp_min < Δp_req (default 0)
    air_specific_energy_kwh_per_m3 : e_air; when given, ``energy_wh = C · e_air``
    (C in l = 1e-3 m³, kWh = 1e3 Wh, so Wh = l · kWh/m³).
    switching_time_s : t_sw ≥ 0;  min_hysteresis_mbar : h_min ≥ 0;  max_switching_hz : f_max > 0
    or None (§8.4; 0, 0 and None switch the valve rules off).

    With a curve, t_E = T(0 → Δp) and t_R = T(Δp_min → Δp) of §8.3 with the leak in the integral
    (as F(Δp) − F(Δp_min), the grid's arithmetic); under the constant model the paper's form.
    """
    pa, kev = check_ambient_and_factor(ambient_mbar, evacuation_factor)
    # one operating point: every argument a single number (evaluate_grid takes arrays)
    target, minimum = (scalar(name, v) for name, v in
                       zip(("target_mbar", "minimum_mbar"), check_pressures(target_mbar, minimum_mbar, pa)))
    volume_cm3 = scalar("dead_volume_cm3", limit("dead_volume_cm3", dead_volume_cm3, gt=0.0))
    leak = scalar("system_leak_rate_mbar_s", limit("system_leak_rate_mbar_s", system_leak_rate_mbar_s, ge=0.0))
    if (suction_flow_l_min is None) == (ejector_curve is None):
        raise InvalidInput("give the ejector's suction_flow_l_min or its ejector_curve, one of them",
                           errors=[{"field": "ejector_curve" if ejector_curve is not None else "suction_flow_l_min",
                                    "problem": "exactly one of suction_flow_l_min and ejector_curve"}])
    consumption = scalar("air_consumption_l_min", limit("air_consumption_l_min", air_consumption_l_min, ge=0.0))
    process = scalar("process_time_s", limit("process_time_s", process_time_s, gt=0.0))
    max_vac = scalar("max_vacuum_mbar", limit("max_vacuum_mbar", max_vacuum_mbar, gt=0.0, allow_inf=True))
    required = scalar("required_minimum_mbar", limit("required_minimum_mbar", required_minimum_mbar, allow_inf=True))
    t_sw = scalar("switching_time_s", limit("switching_time_s", switching_time_s, ge=0.0))
    h_min = scalar("min_hysteresis_mbar", limit("min_hysteresis_mbar", min_hysteresis_mbar, ge=0.0))
    f_max = math.inf if max_switching_hz is None else scalar(
        "max_switching_hz", limit("max_switching_hz", max_switching_hz, gt=0.0))
    energy_rate = None
    if air_specific_energy_kwh_per_m3 is not None:
        energy_rate = scalar("air_specific_energy_kwh_per_m3",
                              limit("air_specific_energy_kwh_per_m3", air_specific_energy_kwh_per_m3, ge=0.0))
    throughput = leak * volume_cm3 / NORMAL_PRESSURE_MBAR                  # q, §8.2

    cumulative: tuple[float, float] | None = None
    if ejector_curve is not None:
        max_vac = min(max_vac, ejector_curve.max_vacuum_mbar)
        times = cumulative_time_s(ejector_curve, volume_cm3, throughput, [target, minimum])[0]
        cumulative = (float(times[0]), float(times[1]))
        reach = float(reachable_vacuum_mbar(ejector_curve, throughput))
        suction_l_s = math.nan                                             # unused with a curve
    else:
        assert suction_flow_l_min is not None
        suction = scalar("suction_flow_l_min", limit("suction_flow_l_min", suction_flow_l_min, gt=0.0))
        suction_l_s = suction / S_PER_MIN
        if not suction_l_s > 0.0:       # positive in l/min, underflowed to 0 in l/s (5e-324 l/min)
            raise InvalidInput("suction_flow_l_min is too small: it underflows to 0 l/s",
                               errors=[{"field": "suction_flow_l_min", "value": suction,
                                        "problem": "underflows to 0 in l/s", "limit": {"gt": 0}}])
        tau_s = kev * (volume_cm3 / CM3_PER_L) / suction_l_s
        reach = constant_reach_mbar(leak, tau_s, pa)
    code, t_e, t_r, t_l, x, y, z, t_on, pulses = cycle_point(
        volume_cm3 / CM3_PER_L, leak, suction_l_s, target, minimum, process,
        pa, kev, max_vac, required, cumulative_s=cumulative, reachable_mbar=None if cumulative is None else reach,
        switching_time_s=t_sw, min_hysteresis_mbar=h_min, max_switching_hz=f_max)
    consumption_l_s = consumption / S_PER_MIN
    air_l = None if t_on is None else consumption_l_s * t_on
    continuous_l = consumption_l_s * process
    energy = None if (energy_rate is None or air_l is None) else air_l * energy_rate
    return CycleResult(
        system_leak_rate_mbar_s=leak, evacuation_time_s=t_e, reevacuation_time_s=t_r,
        leak_phase_time_s=t_l, full_cycles=None if x is None else int(x), leak_fraction=y,
        reevacuation_fraction=z, ejector_on_time_s=t_on, air_consumption_l=air_l,
        continuous_air_consumption_l=continuous_l, feasible=code == REASON_OK,
        reason=REASONS[code], energy_wh=energy, reachable_vacuum_mbar=min(reach, max_vac),
        pulses=None if pulses is None else int(pulses), leak_throughput_ncm3_s=throughput)

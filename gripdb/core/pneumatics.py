"""Leakage, evacuation and the compressed-air cycle of a vacuum gripping system.

MODEL.md §3–§5, reconstructing paper Eqs. 4–10 (Gabriel et al., Machines 2021, 9(8):149).

Units at the interface (the API's): pressures and pressure differences in mbar (Δp is vacuum below
ambient ``p_a``), dead volume in cm³, flows in l/min (normal litres), leak rates in mbar/s, times in
s, air in normal litres (l). Internally volumes go to litres (``/1000``) and flows to l/s (``/60``)
so that ``V[l] / S[l/s]`` is in seconds.

The cycle (one configuration, one operating point Δp, Δp_min)::

    t_E = k_ev · V · ln(p_a / (p_a − Δp)) / S                   initial evacuation          (4)
    C_E = C_EJ · t_E                                                                         (5)
    t_R = k_ev · V · ln((p_a − Δp_min) / (p_a − Δp)) / S        one re-evacuation
    t_L = (Δp − Δp_min) / L_sys                                 one leakage phase (ejector off)
    t_P = t_E + t_L·(x + y) + t_R·(x + z)                                                    (6)
    Δt  = (t_P − t_E) mod (t_L + t_R),  x = floor((t_P − t_E) / (t_L + t_R))                 (7)
    Δt < t_L :  y = Δt / t_L,  z = 0                                                         (8)
    else     :  y = 1,         z = (Δt − t_L) / t_R                                          (9)
    C   = C_EJ · (t_E + (x + z)·t_R)                                                        (10)
    t_on = C / C_EJ   (ejector operating time)

Edge cases (MODEL.md §4), as reason codes rather than exceptions, because they are valid questions
with a "no" answer:

=====  ====================================  ==============================================
code   reason                                meaning
=====  ====================================  ==============================================
0      ``ok``                                feasible
1      ``minimum_not_below_target``          Δp_min ≥ Δp: no hysteresis, not a cell of the
                                             grid (continuous suction is the separate baseline)
2      ``above_ejector_max``                 Δp above the ejector's maximum vacuum
3      ``target_not_reached_in_process_time``  t_P ≤ t_E: the target is never reached
4      ``below_required_minimum``            Δp_min < Δp_req: the part is not held safely
                                             throughout the leak phase (MODEL.md §5)
=====  ====================================  ==============================================

When several apply, the lowest code > 0 wins (the order above: first what makes the cycle
undefined, then what makes it unsafe). Codes 1–3 leave the cycle undefined (``None`` in the scalar
result, NaN in the grid); under code 4 the cycle is computed (the paper draws such cells,
transparent, in its Fig. 11) but the cell is not feasible. ``L_sys = 0`` is no edge case for
feasibility: no re-evacuation, ``C = C_E``, ``x = y = z = 0`` and the leak phase is endless
(``leak_phase_time_s`` None in the scalar result).

Input that is physically impossible (Δp ≥ p_a, negative volume, flow ≤ 0, non-finite numbers...)
raises :class:`gripdb.errors.InvalidInput` naming the argument, which uses the API's field names.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from gripdb.errors import InvalidInput

DEFAULT_AMBIENT_MBAR = 1013.25
#: Schmalz's allowance for the ejector's suction flow falling with the vacuum; lengthens t_E, t_R.
DEFAULT_EVACUATION_FACTOR = 1.3
#: Dead volume at which the paper measured its leak rates (3 m of 8/6 mm tubing).
DEFAULT_LEAK_REFERENCE_VOLUME_CM3 = 85.0
CM3_PER_L = 1000.0
S_PER_MIN = 60.0

LeakScaling = Literal["inverse", "linear"]

REASON_OK = 0
REASON_MINIMUM_NOT_BELOW_TARGET = 1
REASON_ABOVE_EJECTOR_MAX = 2
REASON_TARGET_NOT_REACHED = 3
REASON_BELOW_REQUIRED_MINIMUM = 4
#: Reason code → string, index = code. Stable: the API exposes the strings.
REASONS: tuple[str, ...] = (
    "ok",
    "minimum_not_below_target",
    "above_ejector_max",
    "target_not_reached_in_process_time",
    "below_required_minimum",
)


# --------------------------------------------------------------------------------------------
# Validation shared by the scalar and the grid evaluators
# --------------------------------------------------------------------------------------------

def _finite_array(name: str, value) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInput(f"{name} must be numeric", errors=[{"field": name, "problem": "not numeric"}]) from None
    if not np.all(np.isfinite(arr)):
        raise InvalidInput(f"{name} must be finite", errors=[{"field": name, "problem": "not finite"}])
    return arr


def _limit(name: str, value, *, gt: float | None = None, ge: float | None = None,
           lt: float | None = None, allow_inf: bool = False) -> np.ndarray:
    """Check bounds, raising InvalidInput with the violated limit; returns the float array."""
    arr = np.asarray(value, dtype=float) if allow_inf else _finite_array(name, value)
    if allow_inf and np.any(np.isnan(arr)):
        raise InvalidInput(f"{name} must not be NaN", errors=[{"field": name, "problem": "not a number"}])
    checks = (("gt", gt, lambda a, b: a > b), ("ge", ge, lambda a, b: a >= b), ("lt", lt, lambda a, b: a < b))
    for key, bound, ok in checks:
        if bound is not None and not np.all(ok(arr, bound)):
            bad = arr[~ok(arr, bound)] if arr.ndim else arr
            raise InvalidInput(f"{name} must be {key} {bound:g}",
                               errors=[{"field": name, "value": float(np.ravel(bad)[0]),
                                        "limit": {key: float(bound)}}])
    return arr


def _check_ambient_and_factor(ambient_mbar, evacuation_factor) -> tuple[float, float]:
    pa = float(_limit("ambient_mbar", ambient_mbar, gt=0.0))
    kev = float(_limit("evacuation_factor", evacuation_factor, gt=0.0))
    return pa, kev


def _check_pressures(target_mbar, minimum_mbar, ambient_mbar: float) -> tuple[np.ndarray, np.ndarray]:
    # A vacuum of p_a or more would mean zero or negative absolute pressure: impossible, not infeasible.
    target = _limit("target_mbar", target_mbar, gt=0.0, lt=ambient_mbar)
    minimum = _limit("minimum_mbar", minimum_mbar, ge=0.0, lt=ambient_mbar)
    return target, minimum


# --------------------------------------------------------------------------------------------
# Leakage scaling (MODEL.md §3)
# --------------------------------------------------------------------------------------------

def system_leak_rate_mbar_s(cup_leak_rate_mbar_s, dead_volume_cm3, *, cup_count=None,
                            reference_volume_cm3=DEFAULT_LEAK_REFERENCE_VOLUME_CM3,
                            scaling: LeakScaling = "inverse"):
    """Pressure-drop rate of the whole system from the per-cup reference leak rates, mbar/s.

    ``inverse`` (default, MODEL.md §3 Decision): a leak of fixed geometry passes a fixed air
    throughput ``q_i = L_ref,i · V_ref``, draining the whole volume: ``L_sys = Σ_i L_ref,i · V_ref / V``.
    ``linear`` (the paper's literal wording): each cup is associated with ``V/n`` and the rate
    scales linearly with it, ``L_sys = L_ref · (V/n) / V_ref``; for mixed cups ``L_ref`` is their
    mean (which reduces to the formula for identical cups).

    Two call forms:
    - ``cup_count=None``: ``cup_leak_rate_mbar_s`` is (..., n), one reference rate per cup, and
      ``dead_volume_cm3`` broadcasts against (...).
    - ``cup_count`` given: ``cup_leak_rate_mbar_s`` is the rate of one cup of n identical cups; it,
      ``cup_count`` and ``dead_volume_cm3`` broadcast together (e.g. (K,) configurations).

    reference_volume_cm3 : the dead volume the rates were measured with (85 cm³ in the paper).
    """
    volume = _limit("dead_volume_cm3", dead_volume_cm3, gt=0.0)
    v_ref = _limit("leak_reference_volume_cm3", reference_volume_cm3, gt=0.0)
    rates = _limit("leak_rate_mbar_s", cup_leak_rate_mbar_s, ge=0.0)
    if cup_count is None:
        if rates.ndim == 0:
            rates = rates[None]
        n = rates.shape[-1]
        if n == 0:
            raise InvalidInput("a configuration needs at least one cup",
                               errors=[{"field": "cup_count", "value": 0, "limit": {"ge": 1}}])
        total, mean = rates.sum(axis=-1), rates.mean(axis=-1)
    else:
        n = _limit("cup_count", cup_count, ge=1.0)
        total, mean = n * rates, rates
    if scaling == "inverse":
        result = total * v_ref / volume
    elif scaling == "linear":
        result = mean * (volume / n) / v_ref
    else:
        raise InvalidInput(f"unknown leak scaling {scaling!r}",
                           errors=[{"field": "leak_scaling", "value": scaling, "problem": "one of inverse, linear"}])
    return float(result) if np.ndim(result) == 0 else result


# --------------------------------------------------------------------------------------------
# One operating point
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class CycleResult:
    """Compressed-air use of one configuration at one operating point (paper Eqs. 4–10).

    ``None`` marks a quantity that does not exist at this point (see the module's reason table).
    """

    system_leak_rate_mbar_s: float
    evacuation_time_s: float | None          # t_E, Eq. 4
    reevacuation_time_s: float | None        # t_R
    leak_phase_time_s: float | None          # t_L (None also when L_sys = 0: the phase never ends)
    full_cycles: int | None                  # x, Eq. 7
    leak_fraction: float | None              # y, Eqs. 8/9
    reevacuation_fraction: float | None      # z, Eqs. 8/9
    ejector_on_time_s: float | None          # t_on = t_E + (x + z)·t_R
    air_consumption_l: float | None          # C, Eq. 10, normal litres
    continuous_air_consumption_l: float      # baseline C_EJ·t_P (ejector never switched off)
    feasible: bool
    reason: str
    energy_wh: float | None = None           # C·e_air when e_air was given


def _cycle_point(dead_volume_l: float, leak_rate_mbar_s: float, suction_flow_l_s: float,
                 target_mbar: float, minimum_mbar: float, process_time_s: float,
                 ambient_mbar: float, evacuation_factor: float, max_vacuum_mbar: float,
                 required_minimum_mbar: float) -> tuple:
    """The cycle at one point in plain Python floats (no validation, no unit conversion).

    Returns ``(code, t_E, t_R, t_L, x, y, z, t_on)``; undefined entries are ``None``. This is the
    reference the vectorised grid is tested against and the loop the benchmark times, so it does
    the same arithmetic in the same order as :func:`_grid_block`.
    """
    above_max = target_mbar > max_vacuum_mbar
    if minimum_mbar >= target_mbar:
        code = REASON_MINIMUM_NOT_BELOW_TARGET
    elif above_max:
        code = REASON_ABOVE_EJECTOR_MAX
    else:
        code = REASON_OK
    tau_s = evacuation_factor * dead_volume_l / suction_flow_l_s       # time constant k_ev·V/S
    log_target = math.log(ambient_mbar - target_mbar)
    t_e = tau_s * (math.log(ambient_mbar) - log_target)                 # Eq. 4
    hold_s = process_time_s - t_e
    if code == REASON_OK and hold_s <= 0.0:
        code = REASON_TARGET_NOT_REACHED
    if code != REASON_OK:
        # The ejector never reaches a target above its maximum: no evacuation time exists.
        return code, None if above_max else t_e, None, None, None, None, None, None
    t_r = tau_s * (math.log(ambient_mbar - minimum_mbar) - log_target)  # one re-evacuation
    if leak_rate_mbar_s > 0.0:
        t_l = (target_mbar - minimum_mbar) * (1.0 / leak_rate_mbar_s)   # one leak phase
        period_s = t_l + t_r
        x = math.floor(hold_s / period_s)                               # Eq. 7
        dt = hold_s - x * period_s
        y = min(dt / t_l, 1.0)                                          # Eqs. 8/9 in one line each:
        z = max(dt - t_l, 0.0) / t_r                                    # y < 1 ⇔ z = 0
    else:
        t_l, x, y, z = None, 0, 0.0, 0.0                                # no leak: hold forever
    t_on = t_e + (x + z) * t_r                                          # Eq. 10 / C_EJ
    if minimum_mbar < required_minimum_mbar:
        code = REASON_BELOW_REQUIRED_MINIMUM
    return code, t_e, t_r, t_l, x, y, z, t_on


def evaluate_cycle(*, dead_volume_cm3: float, system_leak_rate_mbar_s: float,
                   suction_flow_l_min: float, air_consumption_l_min: float,
                   target_mbar: float, minimum_mbar: float, process_time_s: float,
                   ambient_mbar: float = DEFAULT_AMBIENT_MBAR,
                   evacuation_factor: float = DEFAULT_EVACUATION_FACTOR,
                   max_vacuum_mbar: float = math.inf, required_minimum_mbar: float = 0.0,
                   air_specific_energy_kwh_per_m3: float | None = None) -> CycleResult:
    """Air consumption of one configuration at one operating point (paper Eqs. 4–10).

    dead_volume_cm3 : V, cm³ (> 0)
    system_leak_rate_mbar_s : L_sys, mbar/s (≥ 0), already scaled to V (:func:`system_leak_rate_mbar_s`)
    suction_flow_l_min : S, l/min (> 0);  air_consumption_l_min : C_EJ, l/min (≥ 0)
    target_mbar : Δp (0 < Δp < p_a);  minimum_mbar : Δp_min (0 ≤ Δp_min < p_a)
    process_time_s : t_P, holding duration counted from the start of evacuation (> 0)
    ambient_mbar : p_a;  evacuation_factor : k_ev
    max_vacuum_mbar : the ejector's maximum vacuum (default: no limit)
    required_minimum_mbar : Δp_req; the point is infeasible when Δp_min < Δp_req (default 0)
    air_specific_energy_kwh_per_m3 : e_air; when given, ``energy_wh = C · e_air``
    (C in l = 1e-3 m³, kWh = 1e3 Wh, so Wh = l · kWh/m³).
    """
    pa, kev = _check_ambient_and_factor(ambient_mbar, evacuation_factor)
    target, minimum = (float(v) for v in _check_pressures(target_mbar, minimum_mbar, pa))
    volume_cm3 = float(_limit("dead_volume_cm3", dead_volume_cm3, gt=0.0))
    leak = float(_limit("system_leak_rate_mbar_s", system_leak_rate_mbar_s, ge=0.0))
    suction = float(_limit("suction_flow_l_min", suction_flow_l_min, gt=0.0))
    consumption = float(_limit("air_consumption_l_min", air_consumption_l_min, ge=0.0))
    process = float(_limit("process_time_s", process_time_s, gt=0.0))
    max_vac = float(_limit("max_vacuum_mbar", max_vacuum_mbar, gt=0.0, allow_inf=True))
    required = float(_limit("required_minimum_mbar", required_minimum_mbar, allow_inf=True))
    energy_rate = None
    if air_specific_energy_kwh_per_m3 is not None:
        energy_rate = float(_limit("air_specific_energy_kwh_per_m3", air_specific_energy_kwh_per_m3, ge=0.0))

    code, t_e, t_r, t_l, x, y, z, t_on = _cycle_point(
        volume_cm3 / CM3_PER_L, leak, suction / S_PER_MIN, target, minimum, process,
        pa, kev, max_vac, required)
    consumption_l_s = consumption / S_PER_MIN
    air_l = None if t_on is None else consumption_l_s * t_on
    continuous_l = consumption_l_s * process
    energy = None if (energy_rate is None or air_l is None) else air_l * energy_rate
    return CycleResult(
        system_leak_rate_mbar_s=leak, evacuation_time_s=t_e, reevacuation_time_s=t_r,
        leak_phase_time_s=t_l, full_cycles=None if x is None else int(x), leak_fraction=y,
        reevacuation_fraction=z, ejector_on_time_s=t_on, air_consumption_l=air_l,
        continuous_air_consumption_l=continuous_l, feasible=code == REASON_OK,
        reason=REASONS[code], energy_wh=energy)


# --------------------------------------------------------------------------------------------
# The grid: many configurations × (Δp, Δp_min), by broadcasting (MODEL.md §5)
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class CycleGrid:
    """Eqs. 4–10 evaluated for K configurations on a T × M grid of (Δp, Δp_min).

    target_mbar : (T,)  Δp axis;   minimum_mbar : (M,)  Δp_min axis
    air_consumption_l : (K, T, M) float   C, normal litres; NaN where the cycle is undefined
                                          (reasons 1–3), computed under reason 4
    ejector_on_time_s : (K, T, M) float   t_on; NaN as above
    full_cycles : (K, T, M) float         x (integer-valued; float so it can carry NaN)
    leak_fraction, reevacuation_fraction : (K, T, M) float   y, z
    feasible : (K, T, M) bool             reason == 0
    reason : (K, T, M) int8               code into :data:`REASONS`
    evacuation_time_s : (K, T) float      t_E; NaN above the ejector's maximum
    continuous_air_consumption_l : (K,)   C_EJ·t_P
    """

    target_mbar: np.ndarray
    minimum_mbar: np.ndarray
    air_consumption_l: np.ndarray
    ejector_on_time_s: np.ndarray
    full_cycles: np.ndarray
    leak_fraction: np.ndarray
    reevacuation_fraction: np.ndarray
    feasible: np.ndarray
    reason: np.ndarray
    evacuation_time_s: np.ndarray
    continuous_air_consumption_l: np.ndarray

    @property
    def shape(self) -> tuple[int, int, int]:
        return self.air_consumption_l.shape


def pressure_axis_mbar(start: float, stop: float, step: float) -> np.ndarray:
    """Inclusive axis ``start, start+step, ..., ≤ stop`` (mbar), robust to rounding of ``step``.

    ``stop`` is included when it lies on the lattice within 1e-9 of a step.
    """
    start, stop, step = (float(v) for v in (start, stop, step))
    if not (math.isfinite(start) and math.isfinite(stop) and math.isfinite(step)) or step <= 0:
        raise InvalidInput("a pressure range needs finite start and stop and a positive step",
                           errors=[{"field": "step", "value": step, "limit": {"gt": 0}}])
    if stop < start:
        raise InvalidInput("a pressure range needs stop ≥ start",
                           errors=[{"field": "stop", "value": stop, "limit": {"ge": start}}])
    count = int(math.floor((stop - start) / step + 1e-9)) + 1
    # start + i·step rather than cumulative addition: no drift over long axes.
    return start + step * np.arange(count, dtype=float)


def _per_config(name: str, value, k: int) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim > 1 or (arr.ndim == 1 and arr.shape[0] not in (1, k)):
        raise InvalidInput(f"{name} must be a scalar or one value per configuration",
                           errors=[{"field": name, "value": list(arr.shape), "problem": f"scalar or ({k},)"}])
    return np.broadcast_to(arr, (k,)).astype(float)


# Cells per block of the grid kernel: small enough that the block's temporaries stay near the
# cache, large enough that numpy's per-call overhead (~1 µs per ufunc) is amortised. Measured on
# the 2-core EPYC of docs/benchmarks.md (100 × 100 × 100 cells): 4 k → 58, 16 k → 110,
# 64 k → 127, 256 k → 125, unblocked → 76 M cells/s.
DEFAULT_BLOCK_CELLS = 65_536


def _grid_block(tau_s, inv_leak, hold_s, t_e, log_gap_tm, hyst_tm, out_x, out_y, out_z, out_on):
    """Eqs. 6–10 on one block of shape (k, t, M) in place (float64 temporaries, no Python loop).

    tau_s (k,1,1) = k_ev·V/S;  inv_leak (k,1,1) = 1/L_sys (0 where L_sys = 0);  hold_s (k,t,1) =
    t_P − t_E;  t_e (k,t,1);  log_gap_tm (1,t,M) = ln(p_a − Δp_min) − ln(p_a − Δp);
    hyst_tm (1,t,M) = Δp − Δp_min. Writes x, y, z and t_on = t_E + (x+z)·t_R into the outputs.
    Garbage (incl. NaN from 0/0) appears only in cells the caller masks as undefined.
    """
    t_r = tau_s * log_gap_tm                     # one re-evacuation, (k,t,M)
    t_l = inv_leak * hyst_tm                     # one leak phase
    period = t_l + t_r
    np.divide(hold_s, period, out=out_x)
    np.floor(out_x, out=out_x)                   # x, Eq. 7
    np.multiply(out_x, period, out=period)
    np.subtract(hold_s, period, out=period)      # Δt = hold − x·period, Eq. 7 (same as the scalar)
    np.divide(period, t_l, out=out_y)
    np.minimum(out_y, 1.0, out=out_y)            # y, Eqs. 8/9
    np.subtract(period, t_l, out=out_z)
    np.maximum(out_z, 0.0, out=out_z)
    np.divide(out_z, t_r, out=out_z)             # z, Eqs. 8/9
    np.add(out_x, out_z, out=out_on)
    np.multiply(out_on, t_r, out=out_on)
    np.add(out_on, t_e, out=out_on)              # t_on = t_E + (x + z)·t_R, Eq. 10 / C_EJ
    # No leak: the first leak phase never ends; x = y = z = 0 and t_on = t_E.
    no_leak = inv_leak == 0.0
    if no_leak.any():
        no_leak = np.broadcast_to(no_leak, out_x.shape)
        out_x[no_leak] = 0.0
        out_y[no_leak] = 0.0
        out_z[no_leak] = 0.0
        np.copyto(out_on, np.broadcast_to(t_e, out_on.shape), where=no_leak)


def evaluate_grid(*, dead_volume_cm3, system_leak_rate_mbar_s, suction_flow_l_min, air_consumption_l_min,
                  target_mbar, minimum_mbar, process_time_s, max_vacuum_mbar=math.inf,
                  required_minimum_mbar=0.0, ambient_mbar: float = DEFAULT_AMBIENT_MBAR,
                  evacuation_factor: float = DEFAULT_EVACUATION_FACTOR,
                  block_cells: int = DEFAULT_BLOCK_CELLS) -> CycleGrid:
    """Evaluate the cycle for K configurations × T targets × M minima at once (Eqs. 4–10).

    Per configuration, scalar or (K,): ``dead_volume_cm3`` (cm³), ``system_leak_rate_mbar_s``
    (mbar/s), ``suction_flow_l_min``, ``air_consumption_l_min`` (l/min), ``process_time_s`` (s),
    ``max_vacuum_mbar`` (mbar, default no limit), ``required_minimum_mbar`` (Δp_req, mbar).
    K is the longest of these (1 when all are scalars).
    ``target_mbar`` (T,) and ``minimum_mbar`` (M,): the Δp and Δp_min axes, mbar.
    ``ambient_mbar``, ``evacuation_factor``: scalars.

    Everything is numpy broadcasting: terms depending on one axis only (the logarithms, t_E, the
    masks) are computed on that axis, the (K, T, M) work runs block by block (``block_cells``
    cells, whole configurations or target rows) so temporaries stay in cache. There is no Python
    loop over cells. A cell agrees with :func:`evaluate_cycle` at the same point to rounding.
    Feasible: Δp_min < Δp, Δp ≤ max vacuum, t_P > t_E, Δp_min ≥ Δp_req (MODEL.md §5).
    Returns a :class:`CycleGrid`.
    """
    pa, kev = _check_ambient_and_factor(ambient_mbar, evacuation_factor)
    target, minimum = _check_pressures(target_mbar, minimum_mbar, pa)
    target, minimum = np.atleast_1d(target).ravel(), np.atleast_1d(minimum).ravel()
    per_config = {
        "dead_volume_cm3": _limit("dead_volume_cm3", dead_volume_cm3, gt=0.0),
        "system_leak_rate_mbar_s": _limit("system_leak_rate_mbar_s", system_leak_rate_mbar_s, ge=0.0),
        "suction_flow_l_min": _limit("suction_flow_l_min", suction_flow_l_min, gt=0.0),
        "air_consumption_l_min": _limit("air_consumption_l_min", air_consumption_l_min, ge=0.0),
        "process_time_s": _limit("process_time_s", process_time_s, gt=0.0),
        "max_vacuum_mbar": _limit("max_vacuum_mbar", max_vacuum_mbar, gt=0.0, allow_inf=True),
        "required_minimum_mbar": _limit("required_minimum_mbar", required_minimum_mbar, allow_inf=True),
    }
    k = max([int(np.size(v)) for v in per_config.values() if np.ndim(v) > 0] or [1])
    cfg = {name: _per_config(name, value, k) for name, value in per_config.items()}
    n_t, n_m = target.size, minimum.size

    # --- terms on one axis only -------------------------------------------------------------
    tau_s = kev * (cfg["dead_volume_cm3"] / CM3_PER_L) / (cfg["suction_flow_l_min"] / S_PER_MIN)   # (K,)
    log_target = np.log(pa - target)                                                           # (T,)
    t_e = tau_s[:, None] * (math.log(pa) - log_target)[None, :]                                # (K,T) Eq. 4
    hold_s = cfg["process_time_s"][:, None] - t_e                                              # (K,T)
    leak = cfg["system_leak_rate_mbar_s"]
    # 1/L with 0 marking "no leak" (handled in the kernel); the scalar does (Δp−Δp_min)·(1/L) too.
    inv_leak = np.divide(1.0, leak, out=np.zeros(k), where=leak > 0)
    log_gap = np.log(pa - minimum)[None, :] - log_target[:, None]                              # (T,M)
    hyst = target[:, None] - minimum[None, :]                                                  # (T,M)
    not_below = minimum[None, :] >= target[:, None]                                            # (T,M)
    above_max = target[None, :] > cfg["max_vacuum_mbar"][:, None]                              # (K,T)
    not_reached = hold_s <= 0.0                                                                # (K,T)
    req_ok = minimum[None, :] >= cfg["required_minimum_mbar"][:, None]                         # (K,M)

    shape = (k, n_t, n_m)
    x, y, z, t_on = (np.empty(shape) for _ in range(4))

    # --- the (K,T,M) kernel, block by block ------------------------------------------------------
    cells_per_config = n_t * n_m
    if cells_per_config >= block_cells:
        rows = max(1, block_cells // max(n_m, 1))           # split one configuration into target rows
        blocks = [(c, c + 1, r, min(r + rows, n_t)) for c in range(k) for r in range(0, n_t, rows)]
    else:
        per = max(1, block_cells // max(cells_per_config, 1))
        blocks = [(c, min(c + per, k), 0, n_t) for c in range(0, k, per)]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for c0, c1, r0, r1 in blocks:
            sl = (slice(c0, c1), slice(r0, r1))
            _grid_block(tau_s[c0:c1, None, None], inv_leak[c0:c1, None, None],
                        hold_s[sl][..., None], t_e[sl][..., None],
                        log_gap[None, r0:r1], hyst[None, r0:r1],
                        x[sl], y[sl], z[sl], t_on[sl])

    # --- reasons: assigned lowest priority first, so the highest-priority reason wins ------------
    reason = np.zeros(shape, dtype=np.int8)
    np.copyto(reason, np.int8(REASON_TARGET_NOT_REACHED), where=not_reached[:, :, None])
    np.copyto(reason, np.int8(REASON_ABOVE_EJECTOR_MAX), where=above_max[:, :, None])
    np.copyto(reason, np.int8(REASON_MINIMUM_NOT_BELOW_TARGET), where=not_below[None, :, :])
    undefined = reason != REASON_OK
    np.copyto(reason, np.int8(REASON_BELOW_REQUIRED_MINIMUM), where=~undefined & ~req_ok[:, None, :])
    feasible = reason == REASON_OK
    for arr in (x, y, z, t_on):
        np.copyto(arr, np.nan, where=undefined)

    air_l = t_on * (cfg["air_consumption_l_min"] / S_PER_MIN)[:, None, None]                 # Eq. 10
    t_e_out = np.where(above_max, np.nan, t_e)
    continuous_l = cfg["air_consumption_l_min"] / S_PER_MIN * cfg["process_time_s"]
    return CycleGrid(target_mbar=target, minimum_mbar=minimum, air_consumption_l=air_l,
                     ejector_on_time_s=t_on, full_cycles=x, leak_fraction=y, reevacuation_fraction=z,
                     feasible=feasible, reason=reason, evacuation_time_s=t_e_out,
                     continuous_air_consumption_l=continuous_l)


# --------------------------------------------------------------------------------------------
# The choice (MODEL.md §5)
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class BestCell:
    """The feasible cell of least air consumption."""

    configuration: int
    target_index: int
    minimum_index: int
    target_mbar: float
    minimum_mbar: float
    air_consumption_l: float
    ejector_on_time_s: float
    continuous_air_consumption_l: float


@dataclass(frozen=True)
class GridChoice:
    """The best cell overall, the reference's own best cell, and the savings.

    savings_vs_reference = 1 − C_best / C_ref,best (None without a feasible reference cell);
    savings_vs_continuous = 1 − C_best / (C_EJ·t_P of the best configuration) (None when that is 0).
    """

    best: BestCell | None
    reference_best: BestCell | None
    savings_vs_reference: float | None
    savings_vs_continuous: float | None


def best_cell(grid: CycleGrid, configurations=None) -> BestCell | None:
    """Least C among the feasible cells of ``grid`` (optionally of some configurations only).

    configurations : iterable of configuration indices, default all. Ties go to the first cell in
    (configuration, target, minimum) order, i.e. the earlier configuration and the lower Δp —
    deterministic, so a repeated request gives the same answer. None when no cell is feasible.
    """
    index = np.arange(grid.shape[0]) if configurations is None else np.asarray(list(configurations), dtype=int)
    if index.size == 0:
        return None
    consumption = np.where(grid.feasible[index], grid.air_consumption_l[index], np.inf)
    flat = int(np.argmin(consumption))
    if not np.isfinite(consumption.flat[flat]):
        return None
    ci, ti, mi = np.unravel_index(flat, consumption.shape)
    c = int(index[ci])
    return BestCell(configuration=c, target_index=int(ti), minimum_index=int(mi),
                    target_mbar=float(grid.target_mbar[ti]), minimum_mbar=float(grid.minimum_mbar[mi]),
                    air_consumption_l=float(grid.air_consumption_l[c, ti, mi]),
                    ejector_on_time_s=float(grid.ejector_on_time_s[c, ti, mi]),
                    continuous_air_consumption_l=float(grid.continuous_air_consumption_l[c]))


def savings_fraction(air_consumption_l: float, baseline_l: float) -> float | None:
    """``1 − C / C_baseline`` (0.67 = 67 % less air); None when the baseline is 0 or not finite."""
    if not (math.isfinite(baseline_l) and baseline_l > 0):
        return None
    return 1.0 - float(air_consumption_l) / float(baseline_l)


def choose_best(grid: CycleGrid, *, reference_configuration: int | None = None,
                candidate_configurations=None) -> GridChoice:
    """The dimensioning answer of MODEL.md §5 from an evaluated grid.

    reference_configuration : index of the reference configuration in ``grid``; its own best
        admissible cell is the baseline of ``savings_vs_reference``. It is excluded from the
        candidates unless ``candidate_configurations`` names it.
    candidate_configurations : indices to choose among (default all but the reference).
    """
    k = grid.shape[0]
    if candidate_configurations is None:
        candidate_configurations = [c for c in range(k) if c != reference_configuration] or list(range(k))
    best = best_cell(grid, candidate_configurations)
    reference = None if reference_configuration is None else best_cell(grid, [reference_configuration])
    vs_reference = vs_continuous = None
    if best is not None:
        vs_continuous = savings_fraction(best.air_consumption_l, best.continuous_air_consumption_l)
        if reference is not None:
            vs_reference = savings_fraction(best.air_consumption_l, reference.air_consumption_l)
    return GridChoice(best=best, reference_best=reference, savings_vs_reference=vs_reference,
                      savings_vs_continuous=vs_continuous)


def energy_wh(air_consumption_l, air_specific_energy_kwh_per_m3):
    """Energy of the compressed air, ``E = C · e_air`` in Wh (l · kWh/m³ = Wh). Broadcasts."""
    return np.asarray(air_consumption_l, dtype=float) * float(air_specific_energy_kwh_per_m3)

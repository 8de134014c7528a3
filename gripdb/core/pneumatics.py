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
1      ``minimum_not_below_target``          Δp_min ≥ Δp (to 1e-6 mbar): no hysteresis, not a
                                             cell of the grid (continuous suction is the
                                             separate baseline)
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
from concurrent.futures import ThreadPoolExecutor
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from gripdb.core.buffers import BufferPool, aligned_empty
from gripdb.errors import InvalidInput

DEFAULT_AMBIENT_MBAR = 1013.25
#: Schmalz's allowance for the ejector's suction flow falling with the vacuum; lengthens t_E, t_R.
DEFAULT_EVACUATION_FACTOR = 1.3
#: Dead volume at which the paper measured its leak rates (3 m of 8/6 mm tubing).
DEFAULT_LEAK_REFERENCE_VOLUME_CM3 = 85.0
CM3_PER_L = 1000.0
S_PER_MIN = 60.0
#: Leak rates below this count as leak-free. The floor keeps t_L = (Δp − Δp_min)/L finite
#: (≤ 1013 mbar / 1e-12 mbar/s ≈ 3·10⁷ years), so no inf·0 can appear in Eq. 7.
MIN_LEAK_RATE_MBAR_S = 1e-12
#: A hysteresis Δp − Δp_min below this is zero hysteresis (reason ``minimum_not_below_target``):
#: far below any gauge's resolution, and it keeps t_L, t_R and the cycle count x finite.
PRESSURE_RESOLUTION_MBAR = 1e-6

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


def _scalar(name: str, arr: np.ndarray) -> float:
    """The one number of a 0-d array; InvalidInput naming ``name`` for anything of another shape."""
    if np.ndim(arr) != 0:
        raise InvalidInput(f"{name} must be a single number",
                           errors=[{"field": name, "value": list(np.shape(arr)), "problem": "scalar"}])
    return float(arr)


def _unresolvable() -> InvalidInput:
    # Reached only for absurd scales (t_R < 1e-300·t_P): a dead volume of ~0 against a huge flow.
    return InvalidInput(
        "dead volume and suction flow give a re-evacuation time too short to count the cycles",
        errors=[{"field": "dead_volume_cm3", "problem": "too small relative to suction_flow_l_min to resolve"}])


def _check_ambient_and_factor(ambient_mbar, evacuation_factor) -> tuple[float, float]:
    pa = _scalar("ambient_mbar", _limit("ambient_mbar", ambient_mbar, gt=0.0))
    kev = _scalar("evacuation_factor", _limit("evacuation_factor", evacuation_factor, gt=0.0))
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
        if not np.all(n == np.floor(n)):
            raise InvalidInput("cup_count must be a whole number",
                               errors=[{"field": "cup_count", "value": float(np.ravel(n[n != np.floor(n)])[0])
                                        if n.ndim else float(n), "problem": "not an integer"}])
        total, mean = n * rates, rates
    if scaling not in ("inverse", "linear"):
        raise InvalidInput(f"unknown leak scaling {scaling!r}",
                           errors=[{"field": "leak_scaling", "value": scaling, "problem": "one of inverse, linear"}])
    with np.errstate(over="ignore"):         # an overflow is reported below, naming the input
        result = total * v_ref / volume if scaling == "inverse" else mean * (volume / n) / v_ref
    if not np.all(np.isfinite(result)):
        # Only for volumes of ~1e-300 cm³ against real ones: name the input, not the product.
        name = "dead_volume_cm3" if scaling == "inverse" else "leak_reference_volume_cm3"
        raise InvalidInput(f"{name} is too small: the system leak rate overflows",
                           errors=[{"field": name, "problem": "too small for the other volume"}])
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
                 required_minimum_mbar: float, details: bool = True) -> tuple:
    """The cycle at one point in plain Python floats (no validation, no unit conversion).

    Returns ``(code, t_E, t_R, t_L, x, y, z, t_on)``; undefined entries are ``None``. This is the
    reference the vectorised grid is tested against and the loop the benchmark times, so it does
    the same arithmetic in the same order as :func:`_grid_block`. ``details=False`` skips Δt, y
    and z (returned as None), as the grid does unless its x, y, z are asked for: the benchmark's
    like-for-like loop.
    """
    above_max = target_mbar > max_vacuum_mbar
    hysteresis_mbar = target_mbar - minimum_mbar
    if hysteresis_mbar < PRESSURE_RESOLUTION_MBAR:
        code = REASON_MINIMUM_NOT_BELOW_TARGET
    elif above_max:
        code = REASON_ABOVE_EJECTOR_MAX
    else:
        code = REASON_OK
    tau_s = evacuation_factor * dead_volume_l / suction_flow_l_s       # time constant k_ev·V/S
    # ln(p_a/(p_a − Δp)) = log1p(Δp/(p_a − Δp)): no cancellation for small Δp.
    absolute_mbar = ambient_mbar - target_mbar                          # p_e, absolute pressure
    t_e = tau_s * math.log1p(target_mbar / absolute_mbar)               # Eq. 4
    hold_s = process_time_s - t_e
    if code == REASON_OK and hold_s <= 0.0:
        code = REASON_TARGET_NOT_REACHED
    if code != REASON_OK:
        # The ejector never reaches a target above its maximum: no evacuation time exists.
        return code, None if above_max else t_e, None, None, None, None, None, None
    # ln((p_a − Δp_min)/(p_a − Δp)) = log1p((Δp − Δp_min)/(p_a − Δp)): stays > 0 for any
    # hysteresis > 0, where a difference of two logarithms of ~p_a can round to 0.
    t_r = tau_s * math.log1p(hysteresis_mbar / absolute_mbar)          # one re-evacuation
    if t_r <= 0.0 or not math.isfinite(hold_s / t_r):
        raise _unresolvable()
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
        reevacuating_s = max(x * t_r, hold_s - (x + 1) * t_l)
    else:
        t_l, x, y, z = None, 0, 0.0, 0.0                                # no leak: hold forever
        reevacuating_s = 0.0
    t_on = t_e + reevacuating_s                                         # Eq. 10 / C_EJ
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
    # one operating point: every argument a single number (evaluate_grid takes arrays)
    target, minimum = (_scalar(name, v) for name, v in
                       zip(("target_mbar", "minimum_mbar"), _check_pressures(target_mbar, minimum_mbar, pa)))
    volume_cm3 = _scalar("dead_volume_cm3", _limit("dead_volume_cm3", dead_volume_cm3, gt=0.0))
    leak = _scalar("system_leak_rate_mbar_s", _limit("system_leak_rate_mbar_s", system_leak_rate_mbar_s, ge=0.0))
    suction = _scalar("suction_flow_l_min", _limit("suction_flow_l_min", suction_flow_l_min, gt=0.0))
    consumption = _scalar("air_consumption_l_min", _limit("air_consumption_l_min", air_consumption_l_min, ge=0.0))
    process = _scalar("process_time_s", _limit("process_time_s", process_time_s, gt=0.0))
    max_vac = _scalar("max_vacuum_mbar", _limit("max_vacuum_mbar", max_vacuum_mbar, gt=0.0, allow_inf=True))
    required = _scalar("required_minimum_mbar", _limit("required_minimum_mbar", required_minimum_mbar, allow_inf=True))
    energy_rate = None
    if air_specific_energy_kwh_per_m3 is not None:
        energy_rate = _scalar("air_specific_energy_kwh_per_m3",
                              _limit("air_specific_energy_kwh_per_m3", air_specific_energy_kwh_per_m3, ge=0.0))

    suction_l_s = suction / S_PER_MIN
    if not suction_l_s > 0.0:       # positive in l/min, underflowed to 0 in l/s (5e-324 l/min)
        raise InvalidInput("suction_flow_l_min is too small: it underflows to 0 l/s",
                           errors=[{"field": "suction_flow_l_min", "value": suction,
                                    "problem": "underflows to 0 in l/s", "limit": {"gt": 0}}])
    code, t_e, t_r, t_l, x, y, z, t_on = _cycle_point(
        volume_cm3 / CM3_PER_L, leak, suction_l_s, target, minimum, process,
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

    x, y, z may be given as arrays or, through ``details`` (a callable returning ``(x, y, z)``),
    computed on first access and then kept: no caller of the dimensioning reads them, and writing
    them with the rest made :func:`evaluate_grid` about 1.5× slower (docs/benchmarks.md). The
    attributes are read-only, as in the frozen dataclass this class replaces.
    """

    __slots__ = ("target_mbar", "minimum_mbar", "air_consumption_l", "ejector_on_time_s", "feasible", "reason",
                 "evacuation_time_s", "continuous_air_consumption_l", "_xyz", "_details")

    def __init__(self, *, target_mbar, minimum_mbar, air_consumption_l, ejector_on_time_s, feasible, reason,
                 evacuation_time_s, continuous_air_consumption_l, full_cycles=None, leak_fraction=None,
                 reevacuation_fraction=None,
                 details: Callable[[], tuple[np.ndarray, np.ndarray, np.ndarray]] | None = None) -> None:
        given = (full_cycles, leak_fraction, reevacuation_fraction)
        missing = [v is None for v in given]
        if (details is None and any(missing)) or (details is not None and not all(missing)):
            raise TypeError("give full_cycles, leak_fraction and reevacuation_fraction, or details, not both")
        values = dict(target_mbar=target_mbar, minimum_mbar=minimum_mbar, air_consumption_l=air_consumption_l,
                      ejector_on_time_s=ejector_on_time_s, feasible=feasible, reason=reason,
                      evacuation_time_s=evacuation_time_s, continuous_air_consumption_l=continuous_air_consumption_l,
                      _xyz=None if details is not None else given, _details=details)
        for name, value in values.items():
            object.__setattr__(self, name, value)

    def __setattr__(self, name, value):
        raise AttributeError(f"CycleGrid is read-only ({name})")

    def __reduce__(self):
        # Pickled (e.g. between Dask workers) with x, y, z evaluated: the lazy closure is local.
        fields = {name: getattr(self, name) for name in (
            "target_mbar", "minimum_mbar", "air_consumption_l", "ejector_on_time_s", "feasible", "reason",
            "evacuation_time_s", "continuous_air_consumption_l", "full_cycles", "leak_fraction",
            "reevacuation_fraction")}
        return _rebuild_cycle_grid, (fields,)

    def __repr__(self) -> str:
        return f"CycleGrid(shape={self.shape}, feasible={int(np.count_nonzero(self.feasible))})"

    @property
    def shape(self) -> tuple[int, int, int]:
        return self.air_consumption_l.shape

    def _cycle_details(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        # Two threads may both compute it on first access; they get identical arrays.
        if self._xyz is None:
            object.__setattr__(self, "_xyz", tuple(self._details()))
        return self._xyz

    @property
    def full_cycles(self) -> np.ndarray:
        """(K, T, M) float: x, Eq. 7 (NaN where the cycle is undefined)."""
        return self._cycle_details()[0]

    @property
    def leak_fraction(self) -> np.ndarray:
        """(K, T, M) float: y, Eqs. 8/9."""
        return self._cycle_details()[1]

    @property
    def reevacuation_fraction(self) -> np.ndarray:
        """(K, T, M) float: z, Eqs. 8/9."""
        return self._cycle_details()[2]


def _rebuild_cycle_grid(fields: dict) -> CycleGrid:
    return CycleGrid(**fields)


def pressure_axis_points(start: float, stop: float, step: float) -> int:
    """Number of points of :func:`pressure_axis_mbar` (without building it), for size limits."""
    start, stop, step = (float(v) for v in (start, stop, step))
    if not (math.isfinite(start) and math.isfinite(stop) and math.isfinite(step)) or step <= 0:
        raise InvalidInput("a pressure range needs finite start and stop and a positive step",
                           errors=[{"field": "step", "value": step, "limit": {"gt": 0}}])
    if stop < start:
        raise InvalidInput("a pressure range needs stop ≥ start",
                           errors=[{"field": "stop", "value": stop, "limit": {"ge": start}}])
    intervals = (stop - start) / step
    if not intervals < 2.0**53:     # a step of 1e-310 over 800 mbar: inf points, no integer count
        raise InvalidInput(f"a pressure step of {step!r} mbar gives too many points from {start:g} to {stop:g} mbar",
                           errors=[{"field": "step", "value": step, "problem": "too small for the range",
                                    "limit": {"ge": (stop - start) / 2.0**53}}])
    return int(math.floor(intervals + 1e-9)) + 1


def pressure_axis_mbar(start: float, stop: float, step: float, *, max_points: int | None = None) -> np.ndarray:
    """Inclusive axis ``start, start+step, ..., ≤ stop`` (mbar), robust to rounding of ``step``.

    ``stop`` is included when it lies on the lattice within 1e-9 of a step. ``max_points``
    bounds the length (InvalidInput naming ``step`` beyond it) before anything is allocated.
    """
    count = pressure_axis_points(start, stop, step)
    if max_points is not None and count > max_points:
        raise InvalidInput(f"the pressure range has {count} points, more than {max_points}",
                           errors=[{"field": "step", "value": float(step), "limit": {"max_points": max_points}}])
    start, step = float(start), float(step)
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
# the 2-core EPYC of docs/benchmarks.md (100 × 100 × 100 cells, before the work skipping):
# 4 k → 58, 16 k → 110, 64 k → 127, 256 k → 125, unblocked → 76 M cells/s.
DEFAULT_BLOCK_CELLS = 65_536


#: Where grids take their output arrays and temporaries from (see :mod:`gripdb.core.buffers`):
#: the memory of grids the callers have dropped, instead of fresh pages the kernel must zero.
GRID_BUFFERS = BufferPool()


def _allocator(buffers: BufferPool | None):
    # Aligned to a cache line either way (see gripdb.core.buffers.ALIGN_BYTES: split vector
    # loads made the contiguous passes twice as slow).
    return aligned_empty if buffers is None else buffers.empty


def _count(configs) -> int:
    return configs.stop - configs.start if isinstance(configs, slice) else configs.size


def _aligned_copy(a: np.ndarray) -> np.ndarray:
    out = aligned_empty(a.shape, a.dtype)
    np.copyto(out, a)
    return out


class _Scratch:
    """Contiguous, cache-line-aligned temporaries for one block, allocated once per grid and
    reused. The kernel's arithmetic runs on these only, and its results are copied into the
    outputs at the end: numpy 2.4 buffers (copies) the output of a ufunc that writes a strided
    sub-block on every inner loop (numpy gh-13307, gh-17471). Measured on the Xeon of
    docs/benchmarks.md, 100 × 13 × 50 cells: ``a + b`` into a strided sub-block 0.83 ns a cell,
    into contiguous scratch 0.18, a strided ``copyto`` 0.27."""

    NAMES = ("t_r", "t_l", "a", "b")
    DETAIL_NAMES = ("x", "y", "z")

    def __init__(self, cells: int, empty=np.empty, details: bool = False) -> None:
        names = self.NAMES + (self.DETAIL_NAMES if details else ())
        self._buffers = [empty((cells,), float) for _ in names]

    def views(self, shape: tuple[int, ...]):
        n = math.prod(shape)
        return [b[:n].reshape(shape) for b in self._buffers]


def _grid_block(scratch: _Scratch, *, tau_s, inv_leak, consumption_l_s, hold_s, t_e, log_gap_tm, hyst_tm,
                no_leak, details: bool) -> dict[str, np.ndarray]:
    """Eqs. 6–10 on one block of C configurations × R targets × M minima.

    Per configuration (C, 1, 1): tau_s = k_ev·V/S (s), inv_leak = 1/L_sys (s/mbar, 0 =
    leak-free), consumption_l_s = C_EJ (l/s); no_leak: indices of the leak-free ones, or None.
    Per (configuration, target) (C, R, 1): hold_s = t_P − t_E (s), NaN where Δp is above the
    ejector's maximum or not reached in time; t_e (s). Per (target, minimum) (1, R, M),
    contiguous: log_gap_tm = ln((p_a − Δp_min)/(p_a − Δp)), NaN where Δp_min ≥ Δp;
    hyst_tm = Δp − Δp_min (mbar).
    Returns (C, R, M) scratch views: ``t_on`` (s), ``air_l`` (l) and, with ``details``, ``x``,
    ``y``, ``z``; valid until the next block.

    The NaN marking "no cycle here" rides on the inputs and propagates through every step
    (floor, minimum and maximum all keep NaN), so undefined cells need no masking pass.
    The ejector's time after the evacuation is formed as in the scalar,
    ``(x + z)·t_R = max(x·t_R, hold − (x + 1)·t_L)`` (Eqs. 7 and 9 with z eliminated), so the
    plain path never forms Δt, y or z: 12 passes over the block.
    """
    views = scratch.views((tau_s.shape[0], log_gap_tm.shape[1], log_gap_tm.shape[2]))
    t_r, t_l, a, b = views[:4]
    np.multiply(tau_s, log_gap_tm, out=t_r)      # one re-evacuation
    np.multiply(inv_leak, hyst_tm, out=t_l)      # one leak phase
    np.add(t_l, t_r, out=a)                      # the period t_L + t_R
    np.divide(hold_s, a, out=b)
    np.floor(b, out=b)                           # x, Eq. 7
    result = {"t_on": b, "air_l": a}
    if details:                                  # the same steps as the scalar
        x, y, z = views[4:]
        np.copyto(x, b)
        np.multiply(b, a, out=a)
        np.subtract(hold_s, a, out=a)            # Δt = hold − x·period, Eq. 7
        np.divide(a, t_l, out=y)
        np.clip(y, 0.0, 1.0, out=y)              # y, Eqs. 8/9
        np.subtract(a, t_l, out=z)
        np.maximum(z, 0.0, out=z)
        np.divide(z, t_r, out=z)
        np.minimum(z, 1.0, out=z)                # z, Eqs. 8/9
        result.update(x=x, y=y, z=z)
    np.multiply(b, t_l, out=a)
    np.add(a, t_l, out=a)                        # (x + 1)·t_L
    np.subtract(hold_s, a, out=a)                # hold − (x + 1)·t_L
    np.multiply(b, t_r, out=b)                   # x·t_R
    np.maximum(a, b, out=b)                      # (x + z)·t_R
    if no_leak is not None:                      # the first leak phase never ends: x = y = z = 0
        # 0·(t_R + hold) is 0 where a cycle exists and NaN where not, like everything else.
        zero = (t_r[no_leak] + hold_s[no_leak]) * 0.0
        b[no_leak] = zero
        if details:
            for name in ("x", "y", "z"):
                result[name][no_leak] = zero
    np.add(b, t_e, out=b)                        # t_on = t_E + (x + z)·t_R, Eq. 10 / C_EJ
    np.multiply(b, consumption_l_s, out=a)       # C, Eq. 10
    return result


def _extent(mask: np.ndarray) -> np.ndarray:
    """(A, B) bool -> (A,) int: one past the last True of each row (0 for a row without any).

    Everything at or beyond the extent is False, whatever the order of the axis: the extents
    bound the work without assuming sorted axes (sorted ones just make them tight).
    """
    last = mask.shape[1] - np.argmax(mask[:, ::-1], axis=1)
    return np.where(mask.any(axis=1), last, 0)


def _blocks(row_extent: np.ndarray, col_extent: np.ndarray, n_t: int, n_m: int, block_cells: int):
    """Cover the region where a cycle can exist: bands ``(r0, r1, m_hi, blocks)``, each block
    ``(configs, r_hi)``.

    Row bands [r0, r1) of the target axis, at most 1/8 of it each; within a band only minima
    [0, m_hi) can have a cycle (``col_extent``), so a triangular region (ascending axes:
    Δp_min < Δp) is covered by a staircase that wastes about 1/16 of it. In a band only the
    configurations with rows there (``row_extent`` > r0) are computed, grouped by extent (so a
    block's rows [r0, r_hi) fit all of its configurations closely) and taken in ascending order
    within a block: ``configs`` is a slice where they are consecutive, else an index array.
    Bands without such configurations are left out. Cells outside the blocks are left to the
    caller (NaN).
    """
    band = max(1, min(-(-n_t // 8), block_cells // max(n_m, 1)))
    by_extent = np.argsort(-row_extent, kind="stable")        # longest first
    out = []
    for r0 in range(0, n_t, band):
        r1 = min(r0 + band, n_t)
        m_hi = int(col_extent[r0:r1].max(initial=0))
        active = by_extent[: int(np.count_nonzero(row_extent > r0))]
        if active.size == 0:
            continue
        per = max(1, block_cells // max((r1 - r0) * max(m_hi, 1), 1))
        blocks = []
        for i in range(0, active.size, per):
            members = np.sort(active[i:i + per])
            r_hi = min(r1, int(row_extent[members].max()))
            first, last = int(members[0]), int(members[-1])
            blocks.append((slice(first, last + 1) if last - first + 1 == members.size else members, r_hi))
        out.append((r0, r1, m_hi, blocks))
    return out


def evaluate_grid(*, dead_volume_cm3, system_leak_rate_mbar_s, suction_flow_l_min, air_consumption_l_min,
                  target_mbar, minimum_mbar, process_time_s, max_vacuum_mbar=math.inf,
                  required_minimum_mbar=0.0, ambient_mbar: float = DEFAULT_AMBIENT_MBAR,
                  evacuation_factor: float = DEFAULT_EVACUATION_FACTOR,
                  block_cells: int = DEFAULT_BLOCK_CELLS, workers: int = 1,
                  cycle_details: bool = False, out: CycleGrid | None = None,
                  buffers: BufferPool | None = GRID_BUFFERS) -> CycleGrid:
    """Evaluate the cycle for K configurations × T targets × M minima at once (Eqs. 4–10).

    Per configuration, scalar or (K,): ``dead_volume_cm3`` (cm³), ``system_leak_rate_mbar_s``
    (mbar/s), ``suction_flow_l_min``, ``air_consumption_l_min`` (l/min), ``process_time_s`` (s),
    ``max_vacuum_mbar`` (mbar, default no limit), ``required_minimum_mbar`` (Δp_req, mbar).
    K is the longest of these (1 when all are scalars).
    ``target_mbar`` (T,) and ``minimum_mbar`` (M,): the Δp and Δp_min axes, mbar.
    ``ambient_mbar``, ``evacuation_factor``: scalars.

    Everything is numpy broadcasting: terms depending on one or two axes (the logarithms, t_E,
    the masks) are computed on those axes; the (K, T, M) arithmetic runs block by block
    (``block_cells`` cells) so the temporaries stay in cache, and only where a cycle can exist:
    rows past a configuration's last reachable target and minima past the last one below each
    target are left NaN without being computed (for ascending axes, about half of a square grid).
    There is no Python loop over cells. ``workers`` > 1 evaluates disjoint ranges of
    configurations in that many threads (numpy releases the GIL in its loops); the default 1 suits
    callers that are themselves parallel (API worker threads, Dask tasks).
    A cell agrees with :func:`evaluate_cycle` at the same point to rounding.
    Feasible: Δp_min < Δp, Δp ≤ max vacuum, t_P > t_E, Δp_min ≥ Δp_req (MODEL.md §5).
    ``cycle_details``: also write x, y, z in this pass; by default they are evaluated again on
    first access to ``CycleGrid.full_cycles`` & co. (the dimensioning reads only C, t_on,
    feasible and reason; three more (K,T,M) arrays made the grid ≈ 1.5× slower).
    ``out``: a grid of the same (K,T,M) returned earlier whose C, t_on, feasible and reason
    arrays are overwritten instead of allocating fresh ones (for callers evaluating many grids
    in a row). Fresh memory is zeroed by the kernel on first touch, which measured 4–6 ms per
    10⁶ cells, as much as the arithmetic. ``out`` is consumed: its arrays now hold this result.
    ``buffers``: where the output arrays and temporaries come from otherwise: by default
    :data:`GRID_BUFFERS`, which recycles the memory of grids nobody refers to any more (the
    same saving as ``out=`` without the caller's bookkeeping); None for fresh ``np.empty``.
    Returns a :class:`CycleGrid`.
    """
    pa, kev = _check_ambient_and_factor(ambient_mbar, evacuation_factor)
    target, minimum = _check_pressures(target_mbar, minimum_mbar, pa)
    target, minimum = np.atleast_1d(target).ravel(), np.atleast_1d(minimum).ravel()
    for name, axis in (("target_mbar", target), ("minimum_mbar", minimum)):
        if axis.size == 0:
            raise InvalidInput(f"{name} needs at least one value",
                               errors=[{"field": name, "value": 0, "limit": {"min_points": 1}}])
    per_config = {
        "dead_volume_cm3": _limit("dead_volume_cm3", dead_volume_cm3, gt=0.0),
        "system_leak_rate_mbar_s": _limit("system_leak_rate_mbar_s", system_leak_rate_mbar_s, ge=0.0),
        "suction_flow_l_min": _limit("suction_flow_l_min", suction_flow_l_min, gt=0.0),
        "air_consumption_l_min": _limit("air_consumption_l_min", air_consumption_l_min, ge=0.0),
        "process_time_s": _limit("process_time_s", process_time_s, gt=0.0),
        "max_vacuum_mbar": _limit("max_vacuum_mbar", max_vacuum_mbar, gt=0.0, allow_inf=True),
        "required_minimum_mbar": _limit("required_minimum_mbar", required_minimum_mbar, allow_inf=True),
    }
    no_configs = [name for name, v in per_config.items() if np.ndim(v) > 0 and np.size(v) == 0]
    if no_configs:
        raise InvalidInput(f"{no_configs[0]} has no configuration",
                           errors=[{"field": no_configs[0], "value": 0, "limit": {"min_items": 1}}])
    k = max([int(np.size(v)) for v in per_config.values() if np.ndim(v) > 0] or [1])
    cfg = {name: _per_config(name, value, k) for name, value in per_config.items()}
    n_t, n_m = target.size, minimum.size

    # --- terms on one axis only -------------------------------------------------------------
    tau_s = kev * (cfg["dead_volume_cm3"] / CM3_PER_L) / (cfg["suction_flow_l_min"] / S_PER_MIN)   # (K,)
    absolute = pa - target                                                                     # (T,) p_e
    t_e = tau_s[:, None] * np.log1p(target / absolute)[None, :]                                # (K,T) Eq. 4
    hold_s = cfg["process_time_s"][:, None] - t_e                                              # (K,T)
    leak = cfg["system_leak_rate_mbar_s"]
    # 1/L with 0 marking "no leak" (handled in the kernel); the scalar does (Δp−Δp_min)·(1/L) too.
    inv_leak = np.divide(1.0, leak, out=np.zeros(k), where=leak >= MIN_LEAK_RATE_MBAR_S)
    no_leak = inv_leak == 0.0                                                                  # (K,)
    hyst = target[:, None] - minimum[None, :]                                                  # (T,M)
    not_below = hyst < PRESSURE_RESOLUTION_MBAR                                                # (T,M)
    with np.errstate(invalid="ignore"):     # log1p(< −1) where Δp_min > Δp: masked, never used
        log_gap = np.log1p(hyst / absolute[:, None])                                           # (T,M)
    # t_R = τ·log_gap must be > 0 and hold/t_R finite in every cell with hysteresis (Eq. 7
    # divides by the period, Eq. 9 by t_R); checked once with the extremes (conservative).
    if not not_below.all():
        shortest_t_r = float(tau_s.min()) * float(log_gap[~not_below].min())
        with np.errstate(divide="ignore", over="ignore"):
            if shortest_t_r <= 0.0 or not math.isfinite(max(float(hold_s.max()), 0.0) / shortest_t_r):
                raise _unresolvable()
    above_max = target[None, :] > cfg["max_vacuum_mbar"][:, None]                              # (K,T)
    not_reached = hold_s <= 0.0                                                                # (K,T)
    req_ok = minimum[None, :] >= cfg["required_minimum_mbar"][:, None]                         # (K,M)

    consumption_l_s = cfg["air_consumption_l_min"] / S_PER_MIN                                 # (K,)
    shape = (k, n_t, n_m)
    # Reason codes per plane, "no reason" as 8: the lowest code > 0 wins, so the cell's code is
    # the minimum over the three planes (one np.minimum each), and & 7 turns 8 into 0 (ok).
    # A lookup (np.take) instead cost 1.3 ms per 10⁶ cells, these four int8 passes 0.3 ms.
    code_tm = np.where(not_below, np.int8(REASON_MINIMUM_NOT_BELOW_TARGET), np.int8(8))        # (T,M)
    code_kt = np.where(above_max, np.int8(REASON_ABOVE_EJECTOR_MAX),
                       np.where(not_reached, np.int8(REASON_TARGET_NOT_REACHED), np.int8(8)))  # (K,T)
    code_km = np.where(req_ok, np.int8(8), np.int8(REASON_BELOW_REQUIRED_MINIMUM))            # (K,M)
    row_extent = _extent(~(above_max | not_reached))     # (K,) rows beyond have no cycle
    col_extent = _extent(~not_below)                      # (T,) minima beyond have no cycle

    # "No cycle" as NaN in the kernel's inputs (see _grid_block): on the (T,M) and (K,T) planes only.
    log_gap_nan = np.where(not_below, np.nan, log_gap)                                         # (T,M)
    hold_nan = np.where(above_max | not_reached, np.nan, hold_s)                               # (K,T)
    workers = max(1, min(int(workers), k))
    empty = _allocator(buffers)

    reuse = {}
    if out is not None:
        if not isinstance(out, CycleGrid) or out.shape != shape:
            raise InvalidInput(f"out must be a CycleGrid of shape {shape}",
                               errors=[{"field": "out", "problem": f"CycleGrid of shape {shape}"}])
        reuse = {"t_on": out.ejector_on_time_s, "air_l": out.air_consumption_l, "reason": out.reason,
                 "feasible": out.feasible}
        wanted = {"t_on": np.float64, "air_l": np.float64, "reason": np.int8, "feasible": np.bool_}
        if any(not (isinstance(a, np.ndarray) and a.dtype == wanted[n] and a.flags.c_contiguous and a.flags.writeable)
               for n, a in reuse.items()):
            raise InvalidInput("out must be a grid returned by evaluate_grid",
                               errors=[{"field": "out", "problem": "arrays not writable in place"}])

    def evaluate(details: bool, with_reason: bool, reuse: dict) -> dict[str, np.ndarray]:
        """All (K,T,M) outputs: t_on and C always, x, y, z with ``details``, reasons with
        ``with_reason``; taken from ``reuse`` where given, else allocated untouched. Every cell
        is written (a recycled buffer holds whatever its last user left)."""
        names = ("t_on", "air_l") + (("x", "y", "z") if details else ())
        out = {name: reuse.get(name, None) for name in names}
        out = {name: empty(shape, float) if arr is None else arr for name, arr in out.items()}
        if with_reason:
            out["reason"] = reuse.get("reason", None)
            out["feasible"] = reuse.get("feasible", None)
            if out["reason"] is None or out["feasible"] is None:
                out["reason"], out["feasible"] = empty(shape, np.int8), empty(shape, np.bool_)

        def configurations(lo: int, hi: int) -> None:
            """Configurations lo:hi — reasons, then Eqs. 6–10 where a cycle can exist, NaN elsewhere."""
            if with_reason:
                reason = out["reason"][lo:hi]
                np.minimum(code_tm[None, :, :], code_kt[lo:hi, :, None], out=reason)
                np.minimum(reason, code_km[lo:hi, None, :], out=reason)
                np.equal(reason, 8, out=out["feasible"][lo:hi])
                np.bitwise_and(reason, 7, out=reason)
            extent = row_extent[lo:hi]
            bands = _blocks(extent, col_extent, n_t, n_m, block_cells)
            scratch = _Scratch(max([_count(configs) * (r_hi - r0) * m_hi for r0, _, m_hi, blocks in bands
                                    for configs, r_hi in blocks] or [0]), empty, details)
            arrays = [out[name][lo:hi] for name in names]
            # NaN where no cycle can exist, as slices (a fancy-indexed fill of only the blocks'
            # configurations cost 2.5× more): each configuration's rows from its extent on, and
            # in each band the minima past m_hi for all configurations. Cells a block computes
            # past a configuration's own extent come out NaN anyway.
            for j in np.flatnonzero(extent < n_t):
                for arr in arrays:
                    arr[j, extent[j]:] = np.nan
            for r0, r1, m_hi, _ in bands:
                if m_hi < n_m:
                    for arr in arrays:
                        arr[:, r0:r1, m_hi:] = np.nan
            # this range's per-configuration terms, indexed by the blocks' local configurations
            tau_r, inv_leak_r, consumption_r = tau_s[lo:hi], inv_leak[lo:hi], consumption_l_s[lo:hi]
            no_leak_r, hold_r, t_e_r = no_leak[lo:hi], hold_nan[lo:hi], t_e[lo:hi]
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                for r0, r1, m_hi, blocks in bands:
                    if m_hi == 0:
                        continue
                    tm = (None, slice(r0, r1), slice(0, m_hi))
                    log_gap_band, hyst_band = _aligned_copy(log_gap_nan[tm]), _aligned_copy(hyst[tm])
                    for configs, r_hi in blocks:
                        rows = slice(r0, r_hi)
                        leak_free = no_leak_r[configs]
                        results = _grid_block(
                            scratch, tau_s=tau_r[configs, None, None], inv_leak=inv_leak_r[configs, None, None],
                            consumption_l_s=consumption_r[configs, None, None],
                            hold_s=hold_r[configs, rows, None], t_e=t_e_r[configs, rows, None],
                            no_leak=np.flatnonzero(leak_free) if leak_free.any() else None,
                            log_gap_tm=log_gap_band[:, :r_hi - r0], hyst_tm=hyst_band[:, :r_hi - r0],
                            details=details)
                        for name, arr in zip(names, arrays):
                            arr[configs, rows, :m_hi] = results[name]

        # Threads over disjoint ranges of configurations: numpy releases the GIL inside each
        # ufunc, so on n cores the (K,T,M) work runs up to n-fold in parallel. No two threads
        # touch a cell.
        if workers == 1:
            configurations(0, k)
        else:
            bounds = np.linspace(0, k, workers + 1).round().astype(int)
            with ThreadPoolExecutor(max_workers=workers) as pool:
                for future in [pool.submit(configurations, int(lo), int(hi))
                               for lo, hi in zip(bounds[:-1], bounds[1:]) if hi > lo]:
                    future.result()
        return out

    result = evaluate(cycle_details, with_reason=True, reuse=reuse)
    xyz = dict(full_cycles=result["x"], leak_fraction=result["y"], reevacuation_fraction=result["z"]) \
        if cycle_details else {}

    def details():
        """On first access to x, y or z: the same arithmetic again, keeping them this time."""
        again = evaluate(True, with_reason=False, reuse={})
        return again["x"], again["y"], again["z"]

    t_e_out = np.where(above_max, np.nan, t_e)
    continuous_l = cfg["air_consumption_l_min"] / S_PER_MIN * cfg["process_time_s"]
    return CycleGrid(target_mbar=target, minimum_mbar=minimum, air_consumption_l=result["air_l"],
                     ejector_on_time_s=result["t_on"], feasible=result["feasible"], reason=result["reason"],
                     evacuation_time_s=t_e_out, continuous_air_consumption_l=continuous_l,
                     **(xyz or {"details": details}))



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
    if index.size == grid.shape[0] and (index == np.arange(index.size)).all():
        feasible, air_l = grid.feasible, grid.air_consumption_l     # all of them: no copies
    else:
        feasible, air_l = grid.feasible[index], grid.air_consumption_l[index]
    consumption = np.where(feasible, air_l, np.inf)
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

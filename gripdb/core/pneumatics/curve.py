"""Ejector characteristic, leak equilibrium and valve rules (docs/model.md §8).

Units at the interface (the API's): pressure differences Δp in mbar (vacuum below ambient), curve
flows Q in Nl/min, leak throughputs q in Ncm³/s (§8.2), dead volumes V in cm³, times in s.
Internally flows go to Ncm³/s (``× 1000 / 60``), so that ``V[cm³] / p_n[mbar] · Δp[mbar] / Q[Ncm³/s]``
is in seconds. p_n = 1013.25 mbar is the reference of the normal litre.

The time to evacuate from Δp_1 to Δp_2 (§8.3), from V·dΔp/dt = p_n·(Q(Δp) − q)::

    T(Δp_1 → Δp_2) = (V/p_n) · ∫_{Δp_1}^{Δp_2} dΔp / (Q(Δp) − q)

With g(Δp) = Q(Δp) − q linear on a piece [u_1, u_2] of one segment of the curve, the piece takes
``(V/p_n)·(u_2 − u_1)·ln(g_2/g_1)/(g_2 − g_1)``, the §8.3 closed form ``ln((a−q+bΔp_2)/(a−q+bΔp_1))/b``
rewritten so that the slope b = 0 needs no case of its own. It is evaluated as
``(u_2 − u_1)/g_1 · φ(g_2/g_1)`` with ``φ(w) = ln(w)/(w − 1)``, φ(1) = 1, computed by Kahan's
log1p device (the ``w − 1`` of the rounded w, so the rounding of w cancels): a few ulps for every
w > 0, b → 0 included, where ``ln(...)/b`` divides two vanishing numbers.

Configurations with different curves are evaluated together by stacking the curves into (K, P)
arrays (:class:`CurveStack`, shorter curves padded by repeating their last point, which adds
segments of zero length and zero time); work over the (K, A) or (K, T, M) cells is whole-array
numpy, the only Python loops run over the ≤ P breakpoints of a curve.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from gripdb.core.errors import InvalidInput
from gripdb.core.pneumatics.common import (CM3_PER_L, DEFAULT_LEAK_REFERENCE_VOLUME_CM3, REASONS, S_PER_MIN,
                                           FloatArray, limit)

#: Reference pressure of the normal litre (Nl, Ncm³), mbar (docs/model.md §8).
NORMAL_PRESSURE_MBAR = 1013.25

#: §8.5: a cell failing several rules reports the first of these (the reason codes' order).
REASON_PRECEDENCE: tuple[str, ...] = REASONS[1:]

BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.intp]


def _ncm3_s(flow_nl_min: FloatArray) -> FloatArray:
    """Nl/min → Ncm³/s, multiplying before dividing: whole Nl/min values stay exact (12 → 200)."""
    return flow_nl_min * CM3_PER_L / S_PER_MIN


def _readonly(a: FloatArray) -> FloatArray:
    a.setflags(write=False)
    return a


def validate_curve(vacuum_mbar: npt.ArrayLike, suction_flow_nl_min: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Check an ejector characteristic (docs/model.md §8.1); returns both as float arrays (J+1,).

    vacuum_mbar : Δp_j, mbar, (J+1,);  suction_flow_nl_min : Q_j, Nl/min, (J+1,).
    A curve is valid when it has at least 2 points, starts at Δp_0 = 0, Δp strictly increasing,
    all finite, Q_j ≥ 0 and never increasing, Q_0 > 0 (an ejector that sucks) and Q_J = 0 exactly
    (Δp_J is the maximum vacuum). Anything else raises InvalidInput with one entry per offending
    point, named as the API's ``ejector_curve.<j>.vacuum_mbar`` / ``.suction_flow_nl_min``.
    """
    try:
        vac = np.array(vacuum_mbar, dtype=float)
        flow = np.array(suction_flow_nl_min, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInput("an ejector curve needs numeric points",
                           errors=[{"field": "ejector_curve", "problem": "not numeric"}]) from None
    if vac.ndim != 1 or flow.ndim != 1 or vac.shape != flow.shape:
        raise InvalidInput("an ejector curve needs as many vacuum values as flows, in one list each",
                           errors=[{"field": "ejector_curve", "value": [list(vac.shape), list(flow.shape)],
                                    "problem": "vacuum_mbar and suction_flow_nl_min of equal length"}])
    if vac.size < 2:
        raise InvalidInput("an ejector curve needs at least 2 points",
                           errors=[{"field": "ejector_curve", "value": int(vac.size), "problem": "too few points",
                                    "limit": {"min_items": 2}}])
    # A valid curve (the common case: tables, and the effective curves of the hoses, built by the
    # hundred per job) passes two whole-array checks of the same rules; only an invalid one is
    # walked point by point below, to name each offending point. (Strictly increasing from 0 to a
    # finite end: all finite; non-increasing from a finite Q_0 to Q_J = 0: all finite and ≥ 0;
    # NaN fails every comparison.)
    if (vac[0] == 0.0 and math.isfinite(vac[-1]) and math.isfinite(flow[0]) and flow[0] > 0.0 and flow[-1] == 0.0
            and bool(np.all(vac[1:] > vac[:-1])) and bool(np.all(flow[1:] <= flow[:-1]))):
        return vac, flow
    errors: list[dict[str, Any]] = []

    def bad(j: int, name: str, value: float, problem: str, bound: dict[str, float] | None) -> None:
        entry: dict[str, Any] = {"field": f"ejector_curve.{j}.{name}", "value": value, "problem": problem}
        if bound is not None:
            entry["limit"] = bound
        errors.append(entry)

    last = vac.size - 1
    for j in range(vac.size):
        v, q = float(vac[j]), float(flow[j])
        if not math.isfinite(v):
            bad(j, "vacuum_mbar", v, "not finite", None)
        elif j == 0 and v != 0.0:
            bad(j, "vacuum_mbar", v, "the curve starts at 0 mbar", {"eq": 0.0})
        elif j > 0 and math.isfinite(vac[j - 1]) and not v > vac[j - 1]:
            bad(j, "vacuum_mbar", v, "vacuum strictly increasing", {"gt": float(vac[j - 1])})
        if not math.isfinite(q):
            bad(j, "suction_flow_nl_min", q, "not finite", None)
        elif q < 0.0:
            bad(j, "suction_flow_nl_min", q, "negative flow", {"ge": 0.0})
        elif j > 0 and math.isfinite(flow[j - 1]) and q > flow[j - 1]:
            bad(j, "suction_flow_nl_min", q, "flow never increasing with vacuum", {"le": float(flow[j - 1])})
        elif j == 0 and q == 0.0:
            bad(j, "suction_flow_nl_min", q, "the ejector sucks nothing at 0 mbar", {"gt": 0.0})
        elif j == last and q != 0.0:
            bad(j, "suction_flow_nl_min", q, "the last point is the maximum vacuum: flow 0", {"eq": 0.0})
    if errors:
        raise InvalidInput(f"invalid ejector curve at {errors[0]['field']}: {errors[0]['problem']}", errors=errors)
    return vac, flow


@dataclass(frozen=True, eq=False)
class EjectorCurve:
    """An ejector's characteristic, linear between its points (docs/model.md §8.1).

    vacuum_mbar : (J+1,) float  Δp_j, mbar: 0 = Δp_0 < Δp_1 < … < Δp_J = Δp_max
    suction_flow_nl_min : (J+1,) float  Q_j, Nl/min, non-increasing, Q_J = 0
    Validated on construction (:func:`validate_curve`); the arrays are read-only.
    """

    vacuum_mbar: FloatArray
    suction_flow_nl_min: FloatArray

    def __post_init__(self) -> None:
        vac, flow = validate_curve(self.vacuum_mbar, self.suction_flow_nl_min)
        object.__setattr__(self, "vacuum_mbar", _readonly(vac))
        object.__setattr__(self, "suction_flow_nl_min", _readonly(flow))

    @property
    def max_vacuum_mbar(self) -> float:
        """Δp_max = Δp_J, mbar: where the suction flow has fallen to 0."""
        return float(self.vacuum_mbar[-1])


def constant_curve(suction_flow_l_min: float, evacuation_factor: float, ambient_mbar: float) -> EjectorCurve:
    """The constant model of docs/model.md §4 as a curve (§8.1): Q(Δp) = (S/k_ev)·(p_a − Δp)/p_n.

    suction_flow_l_min : S, l/min (> 0);  evacuation_factor : k_ev (> 0);  ambient_mbar : p_a (> 0).
    Linear in Δp, so exactly one segment: (0, S·p_a/(k_ev·p_n)) to (p_a, 0) in (mbar, Nl/min).
    With q = 0, §8.3 on it gives Eq. 4: (V/p_n)·∫_0^Δp k_ev·p_n·dΔp/(S·(p_a − Δp)) =
    k_ev·V·ln(p_a/(p_a − Δp))/S, to rounding (tests/core/test_curve.py, 1e-12).
    """
    s = float(limit("suction_flow_l_min", suction_flow_l_min, gt=0.0))
    kev = float(limit("evacuation_factor", evacuation_factor, gt=0.0))
    pa = float(limit("ambient_mbar", ambient_mbar, gt=0.0))
    return EjectorCurve(np.array([0.0, pa]), np.array([s / kev * (pa / NORMAL_PRESSURE_MBAR), 0.0]))


def leak_throughput_ncm3_s(leak_rate_mbar_s: npt.ArrayLike,
                           reference_volume_cm3: npt.ArrayLike = DEFAULT_LEAK_REFERENCE_VOLUME_CM3
                           ) -> float | FloatArray:
    """Air a configuration's leaks pass, Ncm³/s (docs/model.md §8.2): q = Σ_i L_ref,i·V_ref/p_n.

    leak_rate_mbar_s : (..., n) the reference pressure-drop rates L_ref,i of its n cups, mbar/s
    (a scalar is one cup);  reference_volume_cm3 : V_ref, cm³, broadcasting against (...).
    Returns (...) (a float for one configuration). §3's inverse scaling is L_sys = q·p_n/V.
    """
    rates = limit("leak_rate_mbar_s", leak_rate_mbar_s, ge=0.0)
    v_ref = limit("leak_reference_volume_cm3", reference_volume_cm3, gt=0.0)
    total = np.atleast_1d(rates).sum(axis=-1) * v_ref / NORMAL_PRESSURE_MBAR
    return float(total) if np.ndim(total) == 0 else total


@dataclass(frozen=True, eq=False)
class CurveStack:
    """K curves as padded arrays, for evaluating many configurations at once.

    vacuum_mbar, suction_flow_nl_min : (K, P) float, P the longest curve's point count; a shorter
    curve repeats its last point (Δp_max, 0), which adds zero-length segments that take no time.
    Build with :func:`stack_curves`; :meth:`take` picks rows, e.g. the ejector of each of K
    configurations from a stack of E distinct ejectors.
    """

    vacuum_mbar: FloatArray
    suction_flow_nl_min: FloatArray

    @property
    def max_vacuum_mbar(self) -> FloatArray:
        """(K,) Δp_max of each curve, mbar."""
        return self.vacuum_mbar[:, -1]

    def take(self, index: npt.ArrayLike) -> CurveStack:
        """The stack of curves ``index`` (K',) int into this one's rows."""
        idx = np.asarray(index, dtype=np.intp)
        return CurveStack(_readonly(self.vacuum_mbar[idx]), _readonly(self.suction_flow_nl_min[idx]))


def stack_curves(curves: Sequence[EjectorCurve]) -> CurveStack:
    """(K,) curves → :class:`CurveStack` of (K, P) arrays (K ≥ 1)."""
    if len(curves) == 0:
        raise InvalidInput("no ejector curve given", errors=[{"field": "ejector_curve", "value": 0,
                                                               "limit": {"min_items": 1}}])
    p = max(c.vacuum_mbar.size for c in curves)
    vac = np.empty((len(curves), p))
    flow = np.empty((len(curves), p))
    for i, c in enumerate(curves):
        n = c.vacuum_mbar.size
        vac[i, :n], vac[i, n:] = c.vacuum_mbar, c.vacuum_mbar[-1]
        flow[i, :n], flow[i, n:] = c.suction_flow_nl_min, 0.0
    return CurveStack(_readonly(vac), _readonly(flow))


def _as_stack(curves: EjectorCurve | Sequence[EjectorCurve] | CurveStack) -> CurveStack:
    if isinstance(curves, CurveStack):
        return curves
    if isinstance(curves, EjectorCurve):
        return stack_curves([curves])
    return stack_curves(curves)


# --- the integral of §8.3 -------------------------------------------------------------------------

def _phi(w: FloatArray) -> FloatArray:
    """φ(w) = ln(w)/(w − 1), φ(1) = 1, for w > 0 (inf at w = 0, NaN below); any shape.

    Kahan's device: w − 1 is formed from the rounded w itself, so the rounding of w cancels
    between numerator and denominator and φ is accurate to a few ulps for all w > 0.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        d = w - 1.0
        return np.where(d == 0.0, 1.0, np.log(w) / np.where(d == 0.0, 1.0, d))


def _piece(length: FloatArray, g_start: FloatArray, g_end: FloatArray) -> FloatArray:
    """∫ dΔp / g over one linear piece of length ``length`` (mbar) from g_start to g_end (Ncm³/s).

    Returns mbar/(Ncm³/s) (times V/p_n: seconds): 0 for a piece of zero length, +inf when g
    reaches 0 or below on it, else length/g_start·φ(g_end/g_start). Shapes broadcast.
    """
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        value = length / g_start * _phi(g_end / g_start)
    return np.where(length <= 0.0, 0.0, np.where((g_end > 0.0) & (g_start > 0.0), value, np.inf))


@dataclass(frozen=True)
class _Prepared:
    """Per configuration: the curve's breakpoints and what §8.3 needs of them.

    vac : (K, P) mbar;  g : (K, P) Q_j − q, Ncm³/s;  cum : (K, P) ∫_0^{Δp_j} dΔp/g, mbar/(Ncm³/s)
    (inf from Δp_reach on);  scale : (K,) V/p_n, cm³/mbar;  reach : (K,) Δp_reach, mbar.
    """

    vac: FloatArray
    g: FloatArray
    cum: FloatArray
    scale: FloatArray
    reach: FloatArray

    def segment(self, u: FloatArray) -> IntArray:
        """(K, A) index j of the segment [Δp_j, Δp_{j+1}) holding u (K, A) (last segment beyond).

        j = #{p ∈ 1…P−2 : Δp_p ≤ u}, per row. One binary search over all rows at once: the inner
        breakpoints of row k become the complex keys k + i·Δp_p, which numpy orders
        lexicographically (real part, then imaginary), so the rows' keys lie in one sorted array
        (each row's Δp non-decreasing) and a query k + i·u lands after exactly the breakpoints of
        rows < k and those of row k at or below u. The comparisons are those of the floats
        themselves (no offset added, nothing rounded), so j is the same as P comparisons per cell
        at a cost of log P (bench/bench_hoses.py: the effective curves have 10–190 points).
        """
        k, p = self.vac.shape
        inner = p - 2
        if inner <= 0:
            return np.zeros(u.shape, dtype=np.intp)
        rows = np.arange(k, dtype=float)
        keys = (rows[:, None] + 1j * self.vac[:, 1:p - 1]).ravel()
        query = rows[:, None] + 1j * u
        found: IntArray = np.searchsorted(keys, query.ravel(), side="right").reshape(u.shape)
        found -= (np.arange(k, dtype=np.intp) * inner)[:, None]         # the rows before k's own
        return found

    def g_at(self, j: IntArray, u: FloatArray) -> FloatArray:
        """(K, A) g(u) = Q(u) − q in segment j, Ncm³/s.

        As the weighted mean (g_j·(Δp_{j+1} − u) + g_{j+1}·(u − Δp_j))/(Δp_{j+1} − Δp_j): exact at
        both ends, and with each distance to an end formed from the inputs directly, accurate
        relative to g even where g is close to 0 near the maximum vacuum.
        """
        lo, hi = np.take_along_axis(self.vac, j, 1), np.take_along_axis(self.vac, j + 1, 1)
        g_lo, g_hi = np.take_along_axis(self.g, j, 1), np.take_along_axis(self.g, j + 1, 1)
        width = hi - lo
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = (g_lo * (hi - u) + g_hi * (u - lo)) / width
        return np.where(width > 0.0, mean, g_lo)


def _per_config(name: str, value: npt.ArrayLike, k: int, *, gt: float | None = None,
                ge: float | None = None) -> FloatArray:
    arr = limit(name, value, gt=gt, ge=ge)
    if arr.ndim > 1 or (arr.ndim == 1 and arr.shape[0] not in (1, k)):
        raise InvalidInput(f"{name} must be a scalar or one value per configuration",
                           errors=[{"field": name, "value": list(arr.shape), "problem": f"scalar or ({k},)"}])
    return np.broadcast_to(arr, (k,)).astype(float)


def _prepare(curves: EjectorCurve | Sequence[EjectorCurve] | CurveStack, dead_volume_cm3: npt.ArrayLike,
             leak_ncm3_s: npt.ArrayLike) -> _Prepared:
    stack = _as_stack(curves)
    volume, leak = np.asarray(dead_volume_cm3, dtype=float), np.asarray(leak_ncm3_s, dtype=float)
    k = max(stack.vacuum_mbar.shape[0], volume.size if volume.ndim else 1, leak.size if leak.ndim else 1)
    if stack.vacuum_mbar.shape[0] not in (1, k):
        raise InvalidInput("one curve, or one per configuration",
                           errors=[{"field": "ejector_curve", "value": stack.vacuum_mbar.shape[0],
                                    "problem": f"1 or {k} curves"}])
    vac = np.broadcast_to(stack.vacuum_mbar, (k, stack.vacuum_mbar.shape[1]))
    flow = np.broadcast_to(stack.suction_flow_nl_min, vac.shape)
    volume = _per_config("dead_volume_cm3", dead_volume_cm3, k, gt=0.0)
    leak = _per_config("leak_ncm3_s", leak_ncm3_s, k, ge=0.0)
    g = _ncm3_s(flow) - leak[:, None]
    reach = _reach(vac, _ncm3_s(flow), leak)
    cum = np.zeros(vac.shape)
    # All segments' pieces at once, (K, P−1), then summed left to right along each row:
    # np.cumsum (add.accumulate) adds in order, the same sums as a loop over the segments.
    np.cumsum(_piece(np.diff(vac, axis=1), g[:, :-1], g[:, 1:]), axis=1, out=cum[:, 1:])
    cum[vac >= reach[:, None]] = np.inf
    return _Prepared(vac=np.ascontiguousarray(vac), g=g, cum=cum, scale=volume / NORMAL_PRESSURE_MBAR,
                     reach=reach)


def _reach(vac: FloatArray, flow_ncm3_s: FloatArray, leak: FloatArray) -> FloatArray:
    """(K,) smallest Δp with Q(Δp) ≤ q, mbar (vac, flow (K, P) in mbar and Ncm³/s, leak (K,))."""
    k_idx = np.arange(vac.shape[0])
    j = np.argmax(flow_ncm3_s <= leak[:, None], axis=1)      # first breakpoint at or below q (Q_J = 0)
    prev = np.maximum(j - 1, 0)
    q_hi, q_lo = flow_ncm3_s[k_idx, prev], flow_ncm3_s[k_idx, j]
    # Interpolated from the breakpoint j, so that q = Q_j gives Δp_j exactly; Q_{j−1} > q ≥ Q_j.
    with np.errstate(invalid="ignore", divide="ignore"):
        back = (leak - q_lo) / (q_hi - q_lo) * (vac[k_idx, j] - vac[k_idx, prev])
    return np.where(j == 0, 0.0, vac[k_idx, j] - back)


def reachable_vacuum_mbar(curves: EjectorCurve | Sequence[EjectorCurve] | CurveStack,
                          leak_ncm3_s: npt.ArrayLike) -> float | FloatArray:
    """Δp_reach, mbar (docs/model.md §8.3): the smallest Δp with Q(Δp) ≤ q.

    The vacuum at which suction and leak balance; Δp_max when q = 0, 0 when q ≥ Q_0. A target
    Δp ≥ Δp_reach is never reached (reason ``leak_exceeds_suction``).
    curves : one curve or K (a sequence or :class:`CurveStack`);  leak_ncm3_s : q, Ncm³/s, scalar or (K,).
    Returns a float for one curve and a scalar leak, else (K,).
    """
    stack = _as_stack(curves)
    leak = limit("leak_ncm3_s", leak_ncm3_s, ge=0.0)
    k = max(stack.vacuum_mbar.shape[0], leak.size if leak.ndim else 1)
    vac = np.broadcast_to(stack.vacuum_mbar, (k, stack.vacuum_mbar.shape[1]))
    flow = _ncm3_s(np.broadcast_to(stack.suction_flow_nl_min, vac.shape))
    reach = _reach(vac, flow, _per_config("leak_ncm3_s", leak, k, ge=0.0))
    return float(reach[0]) if isinstance(curves, EjectorCurve) and leak.ndim == 0 else reach


def evacuation_time_s(curve: EjectorCurve, dead_volume_cm3: npt.ArrayLike, leak_ncm3_s: npt.ArrayLike,
                      from_mbar: npt.ArrayLike, to_mbar: npt.ArrayLike) -> float | FloatArray:
    """T(Δp_1 → Δp_2) = (V/p_n)·∫_{Δp_1}^{Δp_2} dΔp/(Q(Δp) − q), s (docs/model.md §8.3).

    curve : the ejector's characteristic;  dead_volume_cm3 : V, cm³ (> 0);  leak_ncm3_s : q,
    Ncm³/s (≥ 0);  from_mbar : Δp_1 ≥ 0, to_mbar : Δp_2 ≥ Δp_1, mbar. All four broadcast together
    (any shape); a float when all are scalars.
    +inf when Q(Δp) ≤ q somewhere in [Δp_1, Δp_2), i.e. Δp_2 ≥ Δp_reach (the vacuum is never
    reached); 0 when Δp_2 = Δp_1. Each segment of the curve within [Δp_1, Δp_2] is integrated in
    closed form and the positive pieces summed (a loop over the J segments): no cancellation,
    a few ulps per segment. This is the reference form; :func:`cumulative_time_s` and
    :func:`reevacuation_time_s` are the grid's.
    """
    lo = limit("from_mbar", from_mbar, ge=0.0)
    hi = limit("to_mbar", to_mbar, ge=0.0)
    below = np.broadcast_to(hi < lo, np.broadcast_shapes(hi.shape, lo.shape))
    if below.any():
        raise InvalidInput("to_mbar must not be below from_mbar",
                           errors=[{"field": "to_mbar", "value": float(np.broadcast_to(hi, below.shape)[below][0]),
                                    "problem": "below from_mbar",
                                    "limit": {"ge": float(np.broadcast_to(lo, below.shape)[below][0])}}])
    volume = limit("dead_volume_cm3", dead_volume_cm3, gt=0.0)
    leak = limit("leak_ncm3_s", leak_ncm3_s, ge=0.0)
    lo, hi, volume, leak = np.broadcast_arrays(lo, hi, volume, leak)
    vac = curve.vacuum_mbar
    flow = _ncm3_s(curve.suction_flow_nl_min)
    total = np.zeros(lo.shape)
    for j in range(vac.size - 1):
        a, b = np.maximum(lo, vac[j]), np.minimum(hi, vac[j + 1])
        width = vac[j + 1] - vac[j]
        g_lo, g_hi = flow[j] - leak, flow[j + 1] - leak
        g_a = (g_lo * (vac[j + 1] - a) + g_hi * (a - vac[j])) / width
        g_b = (g_lo * (vac[j + 1] - b) + g_hi * (b - vac[j])) / width
        total = total + _piece(b - a, g_a, g_b)
    leaks = np.ravel(leak)
    reach = _reach(np.broadcast_to(vac, (leaks.size, vac.size)), np.broadcast_to(flow, (leaks.size, flow.size)),
                   leaks).reshape(leak.shape)
    time = np.where((hi >= reach) & (hi > lo), np.inf, volume / NORMAL_PRESSURE_MBAR * total)
    return float(time) if time.ndim == 0 else time


def _axis(name: str, value: npt.ArrayLike) -> FloatArray:
    axis = np.atleast_1d(limit(name, value, ge=0.0))
    if axis.ndim != 1:
        raise InvalidInput(f"{name} must be one axis", errors=[{"field": name, "value": list(axis.shape),
                                                               "problem": "one-dimensional"}])
    return axis


def cumulative_time_s(curves: EjectorCurve | Sequence[EjectorCurve] | CurveStack, dead_volume_cm3: npt.ArrayLike,
                      leak_ncm3_s: npt.ArrayLike, axis_mbar: npt.ArrayLike) -> FloatArray:
    """F(Δp) = T(0 → Δp), s, for K configurations on a pressure axis (docs/model.md §8.3): (K, A).

    curves : one curve for all or K (sequence or :class:`CurveStack`, e.g. ``stack.take(ejector_of_config)``);
    dead_volume_cm3 : V, cm³, scalar or (K,);  leak_ncm3_s : q, Ncm³/s, scalar or (K,);
    axis_mbar : (A,) Δp ≥ 0, mbar, any order.
    +inf at and beyond Δp_reach. On the grid, t_E = F(Δp) (K, T) and t_R = F(Δp) − F(Δp_min).

    How: the integral up to each breakpoint is accumulated once per configuration ((K, P), the
    P−1 segments' closed forms on (K, P−1) at once, summed in order); an axis point's segment is found by one binary search
    over all configurations' breakpoints (:meth:`_Prepared.segment`), and one closed-form piece from the segment's start is added: one logarithm per cell.

    Accuracy: F itself to a few ulps per segment. The difference F(Δp) − F(Δp_min) loses what the
    two share: its absolute error is a few ε·F(Δp) (ε = 2.2e-16; tests/core/test_curve.py bounds
    it by 16ε·F(Δp)), so relative to t_R it is ≈ ε·F(Δp)/t_R ≲ ε·(Δp/h)·g(Δp_min)/g(Δp), with
    h = Δp − Δp_min and g = Q − q. At 1e-6 relative this matters only for hystereses below about
    1e-3 mbar (Δp/h ~ 1e6, so ~1e-9 times the g ratio) or within a hair of Δp_reach, where
    g(Δp) → 0. :func:`reevacuation_time_s` integrates [Δp_min, Δp] directly and has no such loss.
    """
    axis = _axis("axis_mbar", axis_mbar)
    prep = _prepare(curves, dead_volume_cm3, leak_ncm3_s)
    u = np.broadcast_to(axis, (prep.vac.shape[0], axis.size))
    j = prep.segment(u)
    start = np.take_along_axis(prep.vac, j, 1)
    partial = _piece(u - start, np.take_along_axis(prep.g, j, 1), prep.g_at(j, u))
    with np.errstate(invalid="ignore"):             # inf cumulative + anything stays inf
        f = (np.take_along_axis(prep.cum, j, 1) + partial) * prep.scale[:, None]
    return np.where(u >= prep.reach[:, None], np.inf, f)


def reevacuation_time_s(curves: EjectorCurve | Sequence[EjectorCurve] | CurveStack, dead_volume_cm3: npt.ArrayLike,
                        leak_ncm3_s: npt.ArrayLike, target_mbar: npt.ArrayLike,
                        minimum_mbar: npt.ArrayLike) -> FloatArray:
    """t_R = T(Δp_min → Δp), s, integrated directly on [Δp_min, Δp] (docs/model.md §8.3): (K, T, M).

    Arguments as :func:`cumulative_time_s`; target_mbar (T,) Δp, minimum_mbar (M,) Δp_min.
    NaN where Δp_min > Δp, 0 where equal, +inf where Δp ≥ Δp_reach.

    Where Δp and Δp_min lie in one segment of the curve (what a small hysteresis does) the
    piece [Δp_min, Δp] is one closed form, (Δp − Δp_min)/g(Δp_min)·φ(g(Δp)/g(Δp_min)), accurate to a
    few ulps however small Δp − Δp_min. Across segments it is the piece from Δp_min to the end of
    its segment + the whole segments between (a difference of the cumulated (K, P) breakpoint
    integrals, exactly 0 for adjacent segments) + the piece from the start of Δp's segment: the
    only loss is in that difference, relative ≲ a few ε·F(Δp_j)/(time across the whole segments
    between): a property of the curve's spacing, not of the hysteresis.
    Cost: F's (K, T) and (K, M) planes, then per (K, T, M) cell three adds and two masks, plus a
    gather, one closed form and a scatter for the cells whose ends share a segment; several times
    the one subtraction of F(Δp) − F(Δp_min), so use it where that difference's loss matters.
    """
    target, minimum = _axis("target_mbar", target_mbar), _axis("minimum_mbar", minimum_mbar)
    prep = _prepare(curves, dead_volume_cm3, leak_ncm3_s)
    k = prep.vac.shape[0]
    b = np.broadcast_to(target, (k, target.size))
    a = np.broadcast_to(minimum, (k, minimum.size))
    j_b, j_a = prep.segment(b), prep.segment(a)
    g_b, g_a = prep.g_at(j_b, b), prep.g_at(j_a, a)
    # (K, T): from the start of Δp's segment to Δp, and the cumulated integral up to that start
    from_start_b = _piece(b - np.take_along_axis(prep.vac, j_b, 1), np.take_along_axis(prep.g, j_b, 1), g_b)
    cum_b = np.take_along_axis(prep.cum, j_b, 1)
    # (K, M): from Δp_min to the end of its segment, and the cumulated integral up to that end
    to_end_a = _piece(np.take_along_axis(prep.vac, j_a + 1, 1) - a, g_a, np.take_along_axis(prep.g, j_a + 1, 1))
    cum_a = np.take_along_axis(prep.cum, j_a + 1, 1)
    with np.errstate(invalid="ignore"):             # inf − inf where Δp ≥ Δp_reach: overwritten below
        t = np.subtract(cum_b[:, :, None], cum_a[:, None, :])
        t += to_end_a[:, None, :]
        t += from_start_b[:, :, None]
    # Cells with both ends in one segment, one closed form each (only those: a gather, not a pass
    # over the grid). The sum above would subtract the whole segment's time there, inf on the
    # segment that holds Δp_reach.
    cell = np.flatnonzero(np.equal(j_b[:, :, None], j_a[:, None, :]))       # flat (K, T, M) indices
    plane = target.size * minimum.size
    kk, tm = np.divmod(cell, plane)
    tt, mm = np.divmod(tm, minimum.size)
    hyst = target[:, None] - minimum[None, :]                                   # (T, M)
    np.put(t, cell, _piece(hyst.ravel()[tm], g_a[kk, mm], g_b[kk, tt]))
    t *= prep.scale[:, None, None]
    np.copyto(t, np.inf, where=(b >= prep.reach[:, None])[:, :, None])
    np.copyto(t, np.nan, where=(target[:, None] < minimum[None, :])[None, :, :])
    return t


# --- valves (docs/model.md §8.4) -------------------------------------------------------------------

def pulse_count(full_cycles: npt.ArrayLike, reevacuation_fraction: npt.ArrayLike) -> FloatArray:
    """N_p = x + (1 if z > 0 else 0): re-evacuation pulses started in the holding time (§8.4).

    full_cycles : x (Eq. 7), reevacuation_fraction : z (Eqs. 8/9); broadcast, any shape
    (float, so that a NaN of an undefined cell stays NaN).
    """
    x = np.asarray(full_cycles, dtype=float)
    z = np.asarray(reevacuation_fraction, dtype=float)
    return np.where(np.isnan(z), np.nan, x + (z > 0.0))


def valve_on_time_s(evacuation_time_s: npt.ArrayLike, reevacuation_time_s: npt.ArrayLike,
                    full_cycles: npt.ArrayLike, reevacuation_fraction: npt.ArrayLike,
                    switch_time_s: npt.ArrayLike) -> FloatArray:
    """t_on = t_E + (x + z)·t_R + (1 + N_p)·t_sw, s (docs/model.md §8.4); C = C_EJ·t_on.

    Each switch-on (the first evacuation and each of the N_p pulses) adds t_sw (valve response,
    s, ≥ 0) of on-time that does not evacuate. All arguments broadcast, any shape. t_sw = 0 gives
    Eq. 10's t_on.
    """
    t_sw = limit("switch_time_s", switch_time_s, ge=0.0)
    t_e, t_r = np.asarray(evacuation_time_s, dtype=float), np.asarray(reevacuation_time_s, dtype=float)
    x, z = np.asarray(full_cycles, dtype=float), np.asarray(reevacuation_fraction, dtype=float)
    return np.asarray(t_e + (x + z) * t_r + (1.0 + pulse_count(x, z)) * t_sw, dtype=float)


def hysteresis_allowed(target_mbar: npt.ArrayLike, minimum_mbar: npt.ArrayLike,
                       min_hysteresis_mbar: npt.ArrayLike) -> BoolArray:
    """Δp − Δp_min ≥ h_min (equal allowed), else reason ``hysteresis_below_minimum`` (§8.4).

    target_mbar Δp, minimum_mbar Δp_min, min_hysteresis_mbar h_min (≥ 0; 0 switches the rule
    off), mbar; broadcast, any shape. Cells with Δp_min ≥ Δp fail the earlier rule
    ``minimum_not_below_target`` whatever this one says.
    """
    h_min = limit("min_hysteresis_mbar", min_hysteresis_mbar, ge=0.0)
    hyst = np.asarray(target_mbar, dtype=float) - np.asarray(minimum_mbar, dtype=float)
    return np.asarray((h_min == 0.0) | (hyst >= h_min), dtype=np.bool_)


def switching_allowed(leak_phase_time_s: npt.ArrayLike, reevacuation_time_s: npt.ArrayLike,
                      max_switching_hz: float | None) -> BoolArray:
    """1/(t_L + t_R) ≤ f_max (equal allowed), else reason ``switching_too_frequent`` (§8.4).

    leak_phase_time_s t_L, reevacuation_time_s t_R, s, broadcast (t_L = inf, no leak: allowed);
    max_switching_hz f_max > 0, Hz; None switches the rule off (all allowed). NaN cells: False.
    """
    t = np.asarray(leak_phase_time_s, dtype=float) + np.asarray(reevacuation_time_s, dtype=float)
    if max_switching_hz is None:
        return np.ones(t.shape, dtype=np.bool_)
    f_max = float(limit("max_switching_hz", max_switching_hz, gt=0.0))
    with np.errstate(divide="ignore"):
        return np.asarray(1.0 / t <= f_max, dtype=np.bool_)

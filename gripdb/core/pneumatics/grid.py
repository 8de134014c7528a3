"""The cycle for many configurations × (Δp, Δp_min) at once, by numpy broadcasting (docs/model.md §5)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
import numpy.typing as npt

from gripdb.core.buffers import BufferPool, aligned_empty
from gripdb.core.errors import InvalidInput
from gripdb.core.pneumatics.common import (CM3_PER_L, DEFAULT_AMBIENT_MBAR, DEFAULT_EVACUATION_FACTOR,
                                           MIN_LEAK_RATE_MBAR_S, PRESSURE_RESOLUTION_MBAR, REASON_ABOVE_EJECTOR_MAX,
                                           REASON_BELOW_REQUIRED_MINIMUM, REASON_HYSTERESIS_BELOW_MINIMUM,
                                           REASON_LEAK_EXCEEDS_SUCTION, REASON_MINIMUM_NOT_BELOW_TARGET,
                                           REASON_SWITCHING_TOO_FREQUENT, REASON_TARGET_NOT_REACHED, S_PER_MIN,
                                           check_ambient_and_factor, check_pressures, limit, unresolvable)
from gripdb.core.pneumatics.curve import (NORMAL_PRESSURE_MBAR, EjectorCurve, cumulative_time_s, pulse_count,
                                          reachable_vacuum_mbar, stack_curves)

#: An array of any dtype; the grid's arrays are float64 but for ``reason`` (int8) and ``feasible``.
Array = npt.NDArray[Any]
#: Where arrays come from: ``np.empty``-like (shape, dtype) → array.
Allocator = Callable[..., Array]
#: x, y, z of Eqs. 7–9, (K, T, M) each.
CycleDetails = tuple[Array, Array, Array]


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
    evacuation_time_s : (K, T) float      t_E; NaN above the ejector's maximum or Δp_reach
    continuous_air_consumption_l : (K,)   C_EJ·t_P
    reachable_vacuum_mbar : (K,) float    min(Δp_reach, Δp_max), docs/model.md §8.3 (NaN: not given)
    pulses : (K, T, M) float              N_p = x + [z > 0], §8.4 (from x and z, computed on access)

    x, y, z may be given as arrays or, through ``details`` (a callable returning ``(x, y, z)``),
    computed on first access and then kept: no caller of the dimensioning reads them, and writing
    them with the rest made :func:`evaluate_grid` about 1.5× slower (docs/benchmarks.md). The
    attributes are read-only, as in the frozen dataclass this class replaces.
    """

    __slots__ = ("target_mbar", "minimum_mbar", "air_consumption_l", "ejector_on_time_s", "feasible", "reason",
                 "evacuation_time_s", "continuous_air_consumption_l", "reachable_vacuum_mbar", "_xyz", "_details")
    target_mbar: Array
    minimum_mbar: Array
    air_consumption_l: Array
    ejector_on_time_s: Array
    feasible: Array
    reason: Array
    evacuation_time_s: Array
    continuous_air_consumption_l: Array
    reachable_vacuum_mbar: Array
    _xyz: CycleDetails | None
    _details: Callable[[], CycleDetails] | None

    def __init__(self, *, target_mbar: Array, minimum_mbar: Array, air_consumption_l: Array,
                 ejector_on_time_s: Array, feasible: Array, reason: Array, evacuation_time_s: Array,
                 continuous_air_consumption_l: Array, full_cycles: Array | None = None,
                 leak_fraction: Array | None = None, reevacuation_fraction: Array | None = None,
                 details: Callable[[], CycleDetails] | None = None,
                 reachable_vacuum_mbar: Array | None = None) -> None:
        given = (full_cycles, leak_fraction, reevacuation_fraction)
        missing = [v is None for v in given]
        if (details is None and any(missing)) or (details is not None and not all(missing)):
            raise TypeError("give full_cycles, leak_fraction and reevacuation_fraction, or details, not both")
        values = dict(target_mbar=target_mbar, minimum_mbar=minimum_mbar, air_consumption_l=air_consumption_l,
                      ejector_on_time_s=ejector_on_time_s, feasible=feasible, reason=reason,
                      evacuation_time_s=evacuation_time_s, continuous_air_consumption_l=continuous_air_consumption_l,
                      reachable_vacuum_mbar=(np.full(np.shape(continuous_air_consumption_l), np.nan)
                                             if reachable_vacuum_mbar is None else reachable_vacuum_mbar),
                      _xyz=None if details is not None else given, _details=details)
        for name, value in values.items():
            object.__setattr__(self, name, value)

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"CycleGrid is read-only ({name})")

    def __reduce__(self) -> tuple[Callable[..., CycleGrid], tuple[Array, ...]]:
        # Pickled (e.g. between Dask workers) with x, y, z evaluated: the lazy closure is local.
        return _rebuild_cycle_grid, tuple(getattr(self, name) for name in _PICKLED)

    def __repr__(self) -> str:
        return f"CycleGrid(shape={self.shape}, feasible={int(np.count_nonzero(self.feasible))})"

    @property
    def shape(self) -> tuple[int, int, int]:
        k, t, m = self.air_consumption_l.shape
        return int(k), int(t), int(m)

    def _cycle_details(self) -> CycleDetails:
        # Two threads may both compute it on first access; they get identical arrays.
        xyz = self._xyz
        if xyz is None:
            assert self._details is not None        # __init__ took one or the other
            xyz = self._details()
            object.__setattr__(self, "_xyz", xyz)
        return xyz

    @property
    def full_cycles(self) -> Array:
        """(K, T, M) float: x, Eq. 7 (NaN where the cycle is undefined)."""
        return self._cycle_details()[0]

    @property
    def leak_fraction(self) -> Array:
        """(K, T, M) float: y, Eqs. 8/9."""
        return self._cycle_details()[1]

    @property
    def reevacuation_fraction(self) -> Array:
        """(K, T, M) float: z, Eqs. 8/9."""
        return self._cycle_details()[2]

    @property
    def pulses(self) -> Array:
        """(K, T, M) float: N_p = x + [z > 0], the re-evacuation pulses in the holding time (§8.4)."""
        return pulse_count(self.full_cycles, self.reevacuation_fraction)


_PICKLED = ("target_mbar", "minimum_mbar", "air_consumption_l", "ejector_on_time_s", "feasible", "reason",
            "evacuation_time_s", "continuous_air_consumption_l", "full_cycles", "leak_fraction",
            "reevacuation_fraction", "reachable_vacuum_mbar")


def _rebuild_cycle_grid(target_mbar: Array, minimum_mbar: Array, air_consumption_l: Array, ejector_on_time_s: Array,
                        feasible: Array, reason: Array, evacuation_time_s: Array,
                        continuous_air_consumption_l: Array, full_cycles: Array, leak_fraction: Array,
                        reevacuation_fraction: Array, reachable_vacuum_mbar: Array) -> CycleGrid:
    """A pickled grid back (the arguments in the order of ``_PICKLED``)."""
    return CycleGrid(target_mbar=target_mbar, minimum_mbar=minimum_mbar, air_consumption_l=air_consumption_l,
                     ejector_on_time_s=ejector_on_time_s, feasible=feasible, reason=reason,
                     evacuation_time_s=evacuation_time_s, continuous_air_consumption_l=continuous_air_consumption_l,
                     full_cycles=full_cycles, leak_fraction=leak_fraction, reevacuation_fraction=reevacuation_fraction,
                     reachable_vacuum_mbar=reachable_vacuum_mbar)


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


def pressure_axis_mbar(start: float, stop: float, step: float, *, max_points: int | None = None) -> Array:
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


def _per_config(name: str, value: npt.ArrayLike, k: int) -> Array:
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


def _allocator(buffers: BufferPool | None) -> Allocator:
    # Aligned to a cache line either way (see gripdb.core.buffers.ALIGN_BYTES: split vector
    # loads made the contiguous passes twice as slow).
    return aligned_empty if buffers is None else buffers.empty


def _count(configs: slice | Array) -> int:
    return int(configs.stop - configs.start) if isinstance(configs, slice) else int(configs.size)


def _aligned_copy(a: Array) -> Array:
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

    NAMES = ("t_r", "t_l", "a", "b", "c")
    DETAIL_NAMES = ("x", "y", "z")

    def __init__(self, cells: int, empty: Allocator = np.empty, details: bool = False) -> None:
        names = self.NAMES + (self.DETAIL_NAMES if details else ())
        self._buffers = [empty((cells,), float) for _ in names]
        self._flags = empty((cells,), np.bool_)

    def views(self, shape: tuple[int, ...]) -> list[Array]:
        """The float buffers as (C, R, M) views (t_r, t_l, a, b, c, then x, y, z), then the flags."""
        n = math.prod(shape)
        return [b[:n].reshape(shape) for b in self._buffers] + [self._flags[:n].reshape(shape)]


def _grid_block(scratch: _Scratch, *, tau_s: Array, inv_leak: Array, consumption_l_s: Array, hold_s: Array,
                t_e: Array, log_gap_tm: Array, hyst_tm: Array, no_leak: Array | None, details: bool,
                f_target: Array | None = None, f_minimum: Array | None = None, switch_s: Array | None = None,
                max_hz: Array | None = None) -> dict[str, Array]:
    """Eqs. 6–10 and the valve rules of docs/model.md §8.4 on one block of C configurations ×
    R targets × M minima.

    Per configuration (C, 1, 1): tau_s = k_ev·V/S (s), inv_leak = 1/L_sys (s/mbar, 0 =
    leak-free), consumption_l_s = C_EJ (l/s); no_leak: indices of the leak-free ones, or None.
    Per (configuration, target) (C, R, 1): hold_s = t_P − t_E (s), NaN where Δp is above the
    ejector's maximum, at or above Δp_reach, or not reached in time; t_e (s). Per (target,
    minimum) (1, R, M), contiguous: log_gap_tm = ln((p_a − Δp_min)/(p_a − Δp)), NaN where
    Δp_min ≥ Δp; hyst_tm = Δp − Δp_min (mbar), NaN there too for curve blocks.
    The re-evacuation time: t_R = tau_s·log_gap_tm (the constant model, the paper's form), or,
    for ejectors with a curve, t_R = f_target − f_minimum with f_target (C, R, 1) = F(Δp) and
    f_minimum (C, 1, M) = F(Δp_min), F the cumulated evacuation time of §8.3 (then tau_s and
    log_gap_tm are not read). The valves, (C, 1, 1) or None (rule off for the whole block):
    switch_s = t_sw (s) adds (1 + N_p)·t_sw to t_on; max_hz = f_max (Hz, inf = off) flags cells
    with 1/(t_L + t_R) > f_max.
    Returns (C, R, M) scratch views: ``t_on`` (s), ``air_l`` (l), with ``max_hz`` the bool
    ``too_frequent`` and, with ``details``, ``x``, ``y``, ``z``; valid until the next block.

    The NaN marking "no cycle here" rides on the inputs and propagates through every step
    (floor, minimum and maximum all keep NaN), so undefined cells need no masking pass.
    The ejector's time after the evacuation is formed as in the scalar,
    ``(x + z)·t_R = max(x·t_R, hold − (x + 1)·t_L)`` (Eqs. 7 and 9 with z eliminated), so the
    plain path never forms Δt, y or z: 12 passes over the block. N_p = x + [z > 0] the same way:
    z > 0 ⇔ hold − (x + 1)·t_L > x·t_R.
    """
    views = scratch.views((tau_s.shape[0], log_gap_tm.shape[1], log_gap_tm.shape[2]))
    t_r, t_l, a, b, c = views[:5]
    flags = views[-1]
    if f_target is not None and f_minimum is not None:
        np.subtract(f_target, f_minimum, out=t_r)    # one re-evacuation, T(Δp_min → Δp) of §8.3
    else:
        np.multiply(tau_s, log_gap_tm, out=t_r)      # one re-evacuation
    np.multiply(inv_leak, hyst_tm, out=t_l)      # one leak phase
    if no_leak is not None:
        # 0·(t_R + t_L + hold) is 0 where a cycle exists and NaN where not, like everything else
        # (the "no cycle" NaN rides on t_R in the constant model, on t_L = 0·NaN with a curve).
        zero = (t_r[no_leak] + t_l[no_leak] + hold_s[no_leak]) * 0.0
    np.add(t_l, t_r, out=a)                      # the period t_L + t_R
    result = {"t_on": b, "air_l": a}
    if max_hz is not None:                       # §8.4: 1/(t_L + t_R) > f_max, as the scalar
        np.divide(1.0, a, out=c)
        np.greater(c, max_hz, out=flags)
        if no_leak is not None:                  # no leak: never switches
            flags[no_leak] = False
        result["too_frequent"] = flags
    np.divide(hold_s, a, out=b)
    np.floor(b, out=b)                           # x, Eq. 7
    if details:                                  # the same steps as the scalar
        x, y, z = views[5:8]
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
    if switch_s is not None:
        np.multiply(b, t_r, out=t_l)             # x·t_R (t_L is not needed any more)
        np.greater(a, t_l, out=c)                # [z > 0]
        np.add(c, b, out=c)                      # N_p
        np.add(c, 1.0, out=c)
        np.multiply(c, switch_s, out=c)          # (1 + N_p)·t_sw, §8.4
        np.maximum(a, t_l, out=b)                # (x + z)·t_R
    else:
        np.multiply(b, t_r, out=b)               # x·t_R
        np.maximum(a, b, out=b)                  # (x + z)·t_R
    if no_leak is not None:                      # the first leak phase never ends: x = y = z = 0
        b[no_leak] = zero
        if switch_s is not None:                 # N_p = 0: the first switch-on only
            c[no_leak] = zero + switch_s[no_leak]
        if details:
            for name in ("x", "y", "z"):
                result[name][no_leak] = zero
    np.add(b, t_e, out=b)                        # t_on = t_E + (x + z)·t_R, Eq. 10 / C_EJ
    if switch_s is not None:
        np.add(b, c, out=b)                      # + (1 + N_p)·t_sw
    np.multiply(b, consumption_l_s, out=a)       # C, Eq. 10
    return result


def _extent(mask: Array) -> Array:
    """(A, B) bool -> (A,) int: one past the last True of each row (0 for a row without any).

    Everything at or beyond the extent is False, whatever the order of the axis: the extents
    bound the work without assuming sorted axes (sorted ones just make them tight).
    """
    last = mask.shape[1] - np.argmax(mask[:, ::-1], axis=1)
    return np.where(mask.any(axis=1), last, 0)


Block = tuple[slice | Array, int]
Band = tuple[int, int, int, list[Block]]


def _blocks(row_extent: Array, col_extent: Array, n_t: int, n_m: int, block_cells: int) -> list[Band]:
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


def evaluate_grid(*, dead_volume_cm3: npt.ArrayLike, system_leak_rate_mbar_s: npt.ArrayLike,
                  suction_flow_l_min: npt.ArrayLike, air_consumption_l_min: npt.ArrayLike,
                  target_mbar: npt.ArrayLike, minimum_mbar: npt.ArrayLike, process_time_s: npt.ArrayLike,
                  max_vacuum_mbar: npt.ArrayLike = math.inf, required_minimum_mbar: npt.ArrayLike = 0.0,
                  ambient_mbar: float = DEFAULT_AMBIENT_MBAR,
                  evacuation_factor: float = DEFAULT_EVACUATION_FACTOR,
                  block_cells: int = DEFAULT_BLOCK_CELLS, workers: int = 1,
                  cycle_details: bool = False, out: CycleGrid | None = None,
                  buffers: BufferPool | None = GRID_BUFFERS,
                  ejector_curves: Sequence[EjectorCurve | None] | None = None,
                  switching_time_s: npt.ArrayLike = 0.0, min_hysteresis_mbar: npt.ArrayLike = 0.0,
                  max_switching_hz: npt.ArrayLike = math.inf) -> CycleGrid:
    """Evaluate the cycle for K configurations × T targets × M minima at once (Eqs. 4–10, §8).

    Per configuration, scalar or (K,): ``dead_volume_cm3`` (cm³), ``system_leak_rate_mbar_s``
    (mbar/s), ``suction_flow_l_min``, ``air_consumption_l_min`` (l/min), ``process_time_s`` (s),
    ``max_vacuum_mbar`` (mbar, default no limit), ``required_minimum_mbar`` (Δp_req, mbar).
    K is the longest of these (1 when all are scalars).
    ``target_mbar`` (T,) and ``minimum_mbar`` (M,): the Δp and Δp_min axes, mbar.
    ``ambient_mbar``, ``evacuation_factor``: scalars.

    The ejector model (docs/model.md §8), per configuration: ``ejector_curves`` (K,) or (1,),
    None entries (or None for all) for the constant model of §4 — t_E, t_R in the paper's form
    from S and k_ev, with the leak equilibrium Δp_reach = p_a − L_sys·τ of its equivalent curve —,
    an :class:`EjectorCurve` for §8.3 — t_E = F(Δp), t_R = F(Δp) − F(Δp_min), F tabulated once per
    configuration on each axis (:func:`cumulative_time_s`) and broadcast over the cells, the
    maximum vacuum the lower of ``max_vacuum_mbar`` and the curve's last point,
    ``suction_flow_l_min`` not read. Valves (§8.4), scalar or (K,): ``switching_time_s`` t_sw ≥ 0,
    ``min_hysteresis_mbar`` h_min ≥ 0, ``max_switching_hz`` f_max > 0 (inf: off). 0, 0 and inf
    give Eqs. 4–10 exactly. Reasons as :data:`REASONS`, the lowest code of a cell winning (§8.5).

    Everything is numpy broadcasting: terms depending on one or two axes (the logarithms, t_E,
    the masks) are computed on those axes; the (K, T, M) arithmetic runs block by block
    (``block_cells`` cells) so the temporaries stay in cache, and only where a cycle can exist:
    rows past a configuration's last reachable target and minima past the last one below each
    target are left NaN without being computed (for ascending axes, about half of a square grid).
    There is no Python loop over cells. ``workers`` > 1 evaluates disjoint ranges of
    configurations in that many threads (numpy releases the GIL in its loops); the default 1 suits
    callers that are themselves parallel (API worker threads, Dask tasks).
    A cell agrees with :func:`evaluate_cycle` at the same point to rounding.
    Feasible: Δp_min < Δp, Δp ≤ max vacuum, Δp < Δp_reach, Δp − Δp_min ≥ h_min, t_P > t_E,
    1/(t_L + t_R) ≤ f_max, Δp_min ≥ Δp_req (docs/model.md §5, §8).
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
    pa, kev = check_ambient_and_factor(ambient_mbar, evacuation_factor)
    target, minimum = check_pressures(target_mbar, minimum_mbar, pa)
    target, minimum = np.atleast_1d(target).ravel(), np.atleast_1d(minimum).ravel()
    for name, axis in (("target_mbar", target), ("minimum_mbar", minimum)):
        if axis.size == 0:
            raise InvalidInput(f"{name} needs at least one value",
                               errors=[{"field": name, "value": 0, "limit": {"min_points": 1}}])
    per_config = {
        "dead_volume_cm3": limit("dead_volume_cm3", dead_volume_cm3, gt=0.0),
        "system_leak_rate_mbar_s": limit("system_leak_rate_mbar_s", system_leak_rate_mbar_s, ge=0.0),
        "suction_flow_l_min": limit("suction_flow_l_min", suction_flow_l_min, gt=0.0),
        "air_consumption_l_min": limit("air_consumption_l_min", air_consumption_l_min, ge=0.0),
        "process_time_s": limit("process_time_s", process_time_s, gt=0.0),
        "max_vacuum_mbar": limit("max_vacuum_mbar", max_vacuum_mbar, gt=0.0, allow_inf=True),
        "required_minimum_mbar": limit("required_minimum_mbar", required_minimum_mbar, allow_inf=True),
        "switching_time_s": limit("switching_time_s", switching_time_s, ge=0.0),
        "min_hysteresis_mbar": limit("min_hysteresis_mbar", min_hysteresis_mbar, ge=0.0),
        "max_switching_hz": limit("max_switching_hz", max_switching_hz, gt=0.0, allow_inf=True),
    }
    no_configs = [name for name, v in per_config.items() if np.ndim(v) > 0 and np.size(v) == 0]
    if no_configs:
        raise InvalidInput(f"{no_configs[0]} has no configuration",
                           errors=[{"field": no_configs[0], "value": 0, "limit": {"min_items": 1}}])
    sizes = [int(np.size(v)) for v in per_config.values() if np.ndim(v) > 0]
    if ejector_curves is not None:
        sizes.append(len(ejector_curves))
    k = max(sizes or [1])
    cfg = {name: _per_config(name, value, k) for name, value in per_config.items()}
    curves = _per_config_curves(ejector_curves, k)
    n_t, n_m = target.size, minimum.size

    # --- terms on one axis only -------------------------------------------------------------
    tau_s = kev * (cfg["dead_volume_cm3"] / CM3_PER_L) / (cfg["suction_flow_l_min"] / S_PER_MIN)   # (K,)
    absolute = pa - target                                                                     # (T,) p_e
    t_e = tau_s[:, None] * np.log1p(target / absolute)[None, :]                                # (K,T) Eq. 4
    leak = cfg["system_leak_rate_mbar_s"]
    # 1/L with 0 marking "no leak" (handled in the kernel); the scalar does (Δp−Δp_min)·(1/L) too.
    inv_leak = np.divide(1.0, leak, out=np.zeros(k), where=leak >= MIN_LEAK_RATE_MBAR_S)
    no_leak = inv_leak == 0.0                                                                  # (K,)
    # The leak equilibrium (§8.3); for the constant model that of its equivalent curve (§8.1).
    reach = np.where(no_leak, pa, pa - leak * tau_s)                                           # (K,)
    max_vac = cfg["max_vacuum_mbar"].copy()
    # Ejectors with a curve (§8.3): F on both axes, once per configuration.
    with_curve = np.array([c is not None for c in curves], dtype=bool)
    curve_rows = np.flatnonzero(with_curve)
    f_target = f_minimum = None
    if curve_rows.size:
        stack = stack_curves([c for c in curves if c is not None])
        volume_c = cfg["dead_volume_cm3"][curve_rows]
        leak_ncm3_s = np.where(no_leak[curve_rows], 0.0, leak[curve_rows]) * volume_c / NORMAL_PRESSURE_MBAR  # q, §8.2
        f_target = np.full((k, n_t), np.nan)
        f_minimum = np.full((k, n_m), np.nan)
        f_target[curve_rows] = cumulative_time_s(stack, volume_c, leak_ncm3_s, target)
        f_minimum[curve_rows] = cumulative_time_s(stack, volume_c, leak_ncm3_s, minimum)
        t_e[curve_rows] = f_target[curve_rows]
        reach[curve_rows] = reachable_vacuum_mbar(stack, leak_ncm3_s)
        max_vac[curve_rows] = np.minimum(max_vac[curve_rows], stack.max_vacuum_mbar)
    hold_s = cfg["process_time_s"][:, None] - t_e                                              # (K,T)
    hyst = target[:, None] - minimum[None, :]                                                  # (T,M)
    not_below = hyst < PRESSURE_RESOLUTION_MBAR                                                # (T,M)
    with np.errstate(invalid="ignore"):     # log1p(< −1) where Δp_min > Δp: masked, never used
        log_gap = np.log1p(hyst / absolute[:, None])                                           # (T,M)
    # t_R must be > 0 and hold/t_R finite in every cell with hysteresis (Eq. 7 divides by the
    # period, Eq. 9 by t_R); checked once with the extremes (conservative). With a curve,
    # t_R ≥ (V/p_n)·(Δp − Δp_min)/Q_0, the suction never being above Q_0.
    if not not_below.all():
        shortest_hyst = float(hyst[~not_below].min())
        bounds = []
        if curve_rows.size < k:
            bounds.append(float(tau_s[~with_curve].min()) * float(log_gap[~not_below].min()))
        if curve_rows.size:
            q0 = stack.suction_flow_nl_min[:, 0] * CM3_PER_L / S_PER_MIN
            bounds.append(float((cfg["dead_volume_cm3"][curve_rows] / NORMAL_PRESSURE_MBAR / q0).min()) * shortest_hyst)
        shortest_t_r = min(bounds)
        with np.errstate(divide="ignore", over="ignore"):
            if shortest_t_r <= 0.0 or not math.isfinite(max(float(hold_s.max()), 0.0) / shortest_t_r):
                raise unresolvable()
    above_max = target[None, :] > max_vac[:, None]                                             # (K,T)
    leak_exceeds = target[None, :] >= reach[:, None]                                           # (K,T)
    not_reached = ~(hold_s > 0.0)                                                              # (K,T)
    req_ok = minimum[None, :] >= cfg["required_minimum_mbar"][:, None]                         # (K,M)

    consumption_l_s = cfg["air_consumption_l_min"] / S_PER_MIN                                 # (K,)
    shape = (k, n_t, n_m)
    # Reason codes per plane, "no reason" as 8: the lowest code > 0 wins (§8.5), so the cell's
    # code is the minimum over the planes (one np.minimum each), and & 7 turns 8 into 0 (ok).
    # A lookup (np.take) instead cost 1.3 ms per 10⁶ cells, these int8 passes 0.3 ms.
    # The hysteresis rule depends on (T, M) and the configuration's h_min: one (T, M) plane per
    # distinct h_min (a few ejectors), picked per configuration.
    h_values, h_of_config = np.unique(cfg["min_hysteresis_mbar"], return_inverse=True)
    code_htm = np.where(not_below[None], np.int8(REASON_MINIMUM_NOT_BELOW_TARGET),
                        np.where(hyst[None] < h_values[:, None, None], np.int8(REASON_HYSTERESIS_BELOW_MINIMUM),
                                 np.int8(8)))                                                  # (H,T,M)
    code_kt = np.where(above_max, np.int8(REASON_ABOVE_EJECTOR_MAX),
                       np.where(leak_exceeds, np.int8(REASON_LEAK_EXCEEDS_SUCTION),
                                np.where(not_reached, np.int8(REASON_TARGET_NOT_REACHED), np.int8(8))))  # (K,T)
    code_km = np.where(req_ok, np.int8(8), np.int8(REASON_BELOW_REQUIRED_MINIMUM))            # (K,M)
    no_cycle_kt = above_max | leak_exceeds | not_reached
    row_extent = _extent(~no_cycle_kt)                    # (K,) rows beyond have no cycle
    col_extent = _extent(~not_below)                      # (T,) minima beyond have no cycle

    # "No cycle" as NaN in the kernel's inputs (see _grid_block): on the (T,M) and (K,T) planes only.
    log_gap_nan = np.where(not_below, np.nan, log_gap)                                         # (T,M)
    # With a curve t_R = F(Δp) − F(Δp_min) carries no NaN: there it rides on t_L via Δp − Δp_min.
    hyst_nan = np.where(not_below, np.nan, hyst)                                               # (T,M)
    hold_nan = np.where(no_cycle_kt, np.nan, hold_s)                                           # (K,T)
    switch_s, max_hz = cfg["switching_time_s"], cfg["max_switching_hz"]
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

    def evaluate(details: bool, with_reason: bool, reuse: dict[str, Array]) -> dict[str, Array]:
        """All (K,T,M) outputs: t_on and C always, x, y, z with ``details``, reasons with
        ``with_reason``; taken from ``reuse`` where given, else allocated untouched. Every cell
        is written (a recycled buffer holds whatever its last user left)."""
        names = ("t_on", "air_l") + (("x", "y", "z") if details else ())
        out = {name: reuse[name] if name in reuse else empty(shape, float) for name in names}
        if with_reason:
            if "reason" in reuse and "feasible" in reuse:
                out["reason"], out["feasible"] = reuse["reason"], reuse["feasible"]
            else:
                out["reason"], out["feasible"] = empty(shape, np.int8), empty(shape, np.bool_)

        def configurations(lo: int, hi: int) -> None:
            """Configurations lo:hi — reasons, then Eqs. 6–10 where a cycle can exist, NaN elsewhere."""
            reason = out["reason"][lo:hi] if with_reason else None
            if reason is not None:
                if h_values.size == 1:
                    np.minimum(code_htm[0][None, :, :], code_kt[lo:hi, :, None], out=reason)
                else:
                    np.take(code_htm, h_of_config[lo:hi], axis=0, out=reason)
                    np.minimum(reason, code_kt[lo:hi, :, None], out=reason)
                np.minimum(reason, code_km[lo:hi, None, :], out=reason)
            extent = row_extent[lo:hi]
            curve_r = with_curve[lo:hi]
            bands = _blocks(extent, col_extent, n_t, n_m, block_cells)
            # a block is all constant-model or all curve configurations (one t_R formula each)
            by_model = ([(False, bands)] if not curve_r.any() else
                        [(False, _blocks(np.where(curve_r, 0, extent), col_extent, n_t, n_m, block_cells)),
                         (True, _blocks(np.where(curve_r, extent, 0), col_extent, n_t, n_m, block_cells))])
            scratch = _Scratch(max([_count(configs) * (r_hi - r0) * m_hi for _, model_bands in by_model
                                    for r0, _, m_hi, blocks in model_bands for configs, r_hi in blocks] or [0]),
                               empty, details)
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
            switch_r, max_hz_r = switch_s[lo:hi], max_hz[lo:hi]
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                for curve_model, model_bands in by_model:
                    for r0, r1, m_hi, blocks in model_bands:
                        if m_hi == 0:
                            continue
                        tm = (None, slice(r0, r1), slice(0, m_hi))
                        log_gap_band = _aligned_copy(log_gap_nan[tm])
                        hyst_band = _aligned_copy((hyst_nan if curve_model else hyst)[tm])
                        for configs, r_hi in blocks:
                            rows = slice(r0, r_hi)
                            leak_free = no_leak_r[configs]
                            sw, hz = switch_r[configs], max_hz_r[configs]
                            curve_terms = {}
                            if curve_model:
                                assert f_target is not None and f_minimum is not None
                                curve_terms = dict(f_target=f_target[lo:hi][configs, rows, None],
                                                   f_minimum=f_minimum[lo:hi][configs, None, :m_hi])
                            results = _grid_block(
                                scratch, tau_s=tau_r[configs, None, None], inv_leak=inv_leak_r[configs, None, None],
                                consumption_l_s=consumption_r[configs, None, None],
                                hold_s=hold_r[configs, rows, None], t_e=t_e_r[configs, rows, None],
                                no_leak=np.flatnonzero(leak_free) if leak_free.any() else None,
                                log_gap_tm=log_gap_band[:, :r_hi - r0], hyst_tm=hyst_band[:, :r_hi - r0],
                                details=details, switch_s=sw[:, None, None] if sw.any() else None,
                                max_hz=hz[:, None, None] if np.isfinite(hz).any() else None, **curve_terms)
                            for name, arr in zip(names, arrays):
                                arr[configs, rows, :m_hi] = results[name]
                            if reason is not None and "too_frequent" in results:
                                cells = reason[configs, rows, :m_hi]
                                reason[configs, rows, :m_hi] = np.where(
                                    results["too_frequent"], np.minimum(cells, np.int8(REASON_SWITCHING_TOO_FREQUENT)),
                                    cells)
            if reason is not None:
                np.equal(reason, 8, out=out["feasible"][lo:hi])
                np.bitwise_and(reason, 7, out=reason)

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
    def details() -> CycleDetails:
        """On first access to x, y or z: the same arithmetic again, keeping them this time."""
        again = evaluate(True, with_reason=False, reuse={})
        return again["x"], again["y"], again["z"]

    t_e_out = np.where(above_max | leak_exceeds, np.nan, t_e)
    continuous_l = cfg["air_consumption_l_min"] / S_PER_MIN * cfg["process_time_s"]
    return CycleGrid(target_mbar=target, minimum_mbar=minimum, air_consumption_l=result["air_l"],
                     ejector_on_time_s=result["t_on"], feasible=result["feasible"], reason=result["reason"],
                     evacuation_time_s=t_e_out, continuous_air_consumption_l=continuous_l,
                     full_cycles=result.get("x"), leak_fraction=result.get("y"),
                     reevacuation_fraction=result.get("z"), details=None if cycle_details else details,
                     reachable_vacuum_mbar=np.minimum(reach, max_vac))


def _per_config_curves(curves: Sequence[EjectorCurve | None] | None, k: int) -> list[EjectorCurve | None]:
    """(K,) curves (None: the constant model) from None, one for all, or one per configuration."""
    if curves is None:
        return [None] * k
    curves = list(curves)
    if len(curves) not in (1, k):
        raise InvalidInput("ejector_curves must be one curve or one per configuration",
                           errors=[{"field": "ejector_curves", "value": len(curves), "problem": f"1 or {k} entries"}])
    if any(c is not None and not isinstance(c, EjectorCurve) for c in curves):
        raise InvalidInput("ejector_curves entries must be EjectorCurve or None",
                           errors=[{"field": "ejector_curves", "problem": "not an EjectorCurve"}])
    return curves * k if len(curves) == 1 else curves

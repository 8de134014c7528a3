"""Units, reason codes and the input checks shared by the scalar cycle and the grid.

Units at the interface (the API's): pressures and pressure differences in mbar (Δp is vacuum below
ambient ``p_a``), dead volume in cm³, flows in l/min (normal litres), leak rates in mbar/s, times in
s, air in normal litres (l). Internally volumes go to litres (``/1000``) and flows to l/s (``/60``)
so that ``V[l] / S[l/s]`` is in seconds. The reason codes are explained in
:mod:`gripdb.core.pneumatics`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal

import numpy as np
import numpy.typing as npt

from gripdb.core.errors import InvalidInput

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
REASON_LEAK_EXCEEDS_SUCTION = 3
REASON_HYSTERESIS_BELOW_MINIMUM = 4
REASON_TARGET_NOT_REACHED = 5
REASON_SWITCHING_TOO_FREQUENT = 6
REASON_BELOW_REQUIRED_MINIMUM = 7
#: Reason code → string, index = code. A cell failing several rules reports the lowest code > 0,
#: so the codes are numbered in the order of docs/model.md §8.5. The API exposes the strings only;
#: the codes may be renumbered when a rule is added (stored results keep strings).
REASONS: tuple[str, ...] = (
    "ok",
    "minimum_not_below_target",
    "above_ejector_max",
    "leak_exceeds_suction",
    "hysteresis_below_minimum",
    "target_not_reached_in_process_time",
    "switching_too_frequent",
    "below_required_minimum",
)
#: Codes under which the cycle does not exist (NaN in the grid, None in the scalar result): no
#: hysteresis, a target the ejector or the leak equilibrium never reaches, or not in time. Under
#: the others the cycle is computed (the cell is drawn) but not admissible.
UNDEFINED_CYCLE_REASONS: tuple[int, ...] = (REASON_MINIMUM_NOT_BELOW_TARGET, REASON_ABOVE_EJECTOR_MAX,
                                            REASON_LEAK_EXCEEDS_SUCTION, REASON_TARGET_NOT_REACHED)


#: A float64 array of any shape (0-d for a scalar).
FloatArray = npt.NDArray[np.float64]


def finite_array(name: str, value: npt.ArrayLike) -> FloatArray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInput(f"{name} must be numeric", errors=[{"field": name, "problem": "not numeric"}]) from None
    if not np.all(np.isfinite(arr)):
        raise InvalidInput(f"{name} must be finite", errors=[{"field": name, "problem": "not finite"}])
    return arr


def limit(name: str, value: npt.ArrayLike, *, gt: float | None = None, ge: float | None = None,
          lt: float | None = None, allow_inf: bool = False) -> FloatArray:
    """Check bounds, raising InvalidInput with the violated limit; returns the float array."""
    arr = np.asarray(value, dtype=float) if allow_inf else finite_array(name, value)
    if allow_inf and np.any(np.isnan(arr)):
        raise InvalidInput(f"{name} must not be NaN", errors=[{"field": name, "problem": "not a number"}])
    checks: tuple[tuple[str, float | None, Callable[[FloatArray, float], npt.NDArray[np.bool_]]], ...] = (
        ("gt", gt, np.greater), ("ge", ge, np.greater_equal), ("lt", lt, np.less))
    for key, bound, ok in checks:
        if bound is not None and not np.all(ok(arr, bound)):
            bad = arr[~ok(arr, bound)] if arr.ndim else arr
            raise InvalidInput(f"{name} must be {key} {bound:g}",
                               errors=[{"field": name, "value": float(np.ravel(bad)[0]),
                                        "limit": {key: float(bound)}}])
    return arr


def scalar(name: str, arr: FloatArray) -> float:
    """The one number of a 0-d array; InvalidInput naming ``name`` for anything of another shape."""
    if np.ndim(arr) != 0:
        raise InvalidInput(f"{name} must be a single number",
                           errors=[{"field": name, "value": list(np.shape(arr)), "problem": "scalar"}])
    return float(arr)


def unresolvable() -> InvalidInput:
    # Reached only for absurd scales (t_R < 1e-300·t_P): a dead volume of ~0 against a huge flow.
    return InvalidInput(
        "dead volume and suction flow give a re-evacuation time too short to count the cycles",
        errors=[{"field": "dead_volume_cm3", "problem": "too small relative to suction_flow_l_min to resolve"}])


def check_ambient_and_factor(ambient_mbar: float, evacuation_factor: float) -> tuple[float, float]:
    pa = scalar("ambient_mbar", limit("ambient_mbar", ambient_mbar, gt=0.0))
    kev = scalar("evacuation_factor", limit("evacuation_factor", evacuation_factor, gt=0.0))
    return pa, kev


def check_pressures(target_mbar: npt.ArrayLike, minimum_mbar: npt.ArrayLike, ambient_mbar: float
                    ) -> tuple[FloatArray, FloatArray]:
    # A vacuum of p_a or more would mean zero or negative absolute pressure: impossible, not infeasible.
    target = limit("target_mbar", target_mbar, gt=0.0, lt=ambient_mbar)
    minimum = limit("minimum_mbar", minimum_mbar, ge=0.0, lt=ambient_mbar)
    return target, minimum


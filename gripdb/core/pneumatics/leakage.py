"""Leakage scaled to the system's dead volume (docs/model.md §3)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from gripdb.core.errors import InvalidInput
from gripdb.core.pneumatics.common import DEFAULT_LEAK_REFERENCE_VOLUME_CM3, FloatArray, LeakScaling, limit


def system_leak_rate_mbar_s(cup_leak_rate_mbar_s: npt.ArrayLike, dead_volume_cm3: npt.ArrayLike, *,
                            cup_count: npt.ArrayLike | None = None,
                            reference_volume_cm3: npt.ArrayLike = DEFAULT_LEAK_REFERENCE_VOLUME_CM3,
                            scaling: LeakScaling = "inverse") -> float | FloatArray:
    """Pressure-drop rate of the whole system from the per-cup reference leak rates, mbar/s.

    ``inverse`` (default, docs/model.md §3 Decision): a leak of fixed geometry passes a fixed air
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
    volume = limit("dead_volume_cm3", dead_volume_cm3, gt=0.0)
    v_ref = limit("leak_reference_volume_cm3", reference_volume_cm3, gt=0.0)
    rates = limit("leak_rate_mbar_s", cup_leak_rate_mbar_s, ge=0.0)
    if cup_count is None:
        if rates.ndim == 0:
            rates = rates[None]
        n = rates.shape[-1]
        if n == 0:
            raise InvalidInput("a configuration needs at least one cup",
                               errors=[{"field": "cup_count", "value": 0, "limit": {"ge": 1}}])
        total, mean = rates.sum(axis=-1), rates.mean(axis=-1)
    else:
        n = limit("cup_count", cup_count, ge=1.0)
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


"""Dead volume of a gripping system: the air the ejector has to pump out (docs/model.md §2).

All cups hang on one central vacuum distributor, one hose each (paper §3):

    V = V_dist + Σ_i [V_cup,i + V_fitting + a_hose · (L_extra + ‖P_i − P_dist‖)],   a_hose = π·ID²/4

Units: positions and lengths in mm, hose inner diameter in mm, volumes in cm³
(``mm² · mm = mm³``, ``1 cm³ = 1000 mm³``).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from gripdb.core.errors import InvalidInput

#: Defaults of docs/model.md §2. The paper's 85 cm³ reference volume is 3 m of 8/6 mm tubing.
DEFAULT_HOSE_INNER_DIAMETER_MM = 6.0
DEFAULT_EXTRA_HOSE_LENGTH_MM = 100.0
DEFAULT_DISTRIBUTOR_VOLUME_CM3 = 40.0
DEFAULT_FITTING_VOLUME_CM3 = 0.0
MM3_PER_CM3 = 1000.0


def hose_cross_section_mm2(inner_diameter_mm: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Inner cross-section ``a_hose = π·ID²/4`` of a hose, mm² (6 mm ID → 28.27 mm² = 28.3 cm³/m)."""
    d = np.asarray(inner_diameter_mm, dtype=np.float64)
    area: npt.NDArray[np.float64] = np.pi * d * d / 4.0
    return area


def _check_non_negative(name: str, value: npt.ArrayLike) -> npt.NDArray[np.float64]:
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise InvalidInput(f"{name} must be non-negative and finite",
                           errors=[{"field": name, "value": arr.tolist(), "limit": {"ge": 0}}])
    return arr


def hose_lengths_mm(cup_positions_mm: npt.ArrayLike, distributor_position_mm: npt.ArrayLike | None = None, *,
                    extra_hose_length_mm: float = DEFAULT_EXTRA_HOSE_LENGTH_MM) -> npt.NDArray[np.float64]:
    """Hose length per cup ``L_extra + ‖P_i − P_dist‖``, mm.

    cup_positions_mm : (..., n, 2) or (..., n, 3) cup centres, mm (leading axes: a batch of
                       layouts, e.g. a GA population)
    distributor_position_mm : (2,) / (3,) or broadcastable to (..., 1, dim); default the origin
                              (the PCA frame's origin is the part's centre of mass, where the
                              distributor sits)
    Returns (..., n) mm.
    """
    positions = np.asarray(cup_positions_mm, dtype=float)
    if positions.ndim < 2 or positions.shape[-1] not in (2, 3):
        raise InvalidInput("cup positions must have shape (..., n, 2) or (..., n, 3)",
                           errors=[{"field": "positions_mm", "value": list(positions.shape),
                                    "problem": "last axis of length 2 or 3"}])
    if not np.all(np.isfinite(positions)):
        raise InvalidInput("cup positions must be finite",
                           errors=[{"field": "positions_mm", "problem": "not finite"}])
    if distributor_position_mm is None:
        offsets = positions
    else:
        dist = np.asarray(distributor_position_mm, dtype=float)
        if dist.shape[-1] != positions.shape[-1]:
            raise InvalidInput("the distributor position needs the same dimension as the cups",
                               errors=[{"field": "distributor_position_mm", "value": dist.tolist(),
                                        "problem": f"length {positions.shape[-1]}"}])
        if dist.ndim == 1:
            dist = dist[None, :]                      # one distributor for every cup
        offsets = positions - dist
    extra = _check_non_negative("extra_hose_length_mm", extra_hose_length_mm)
    lengths: npt.NDArray[np.float64] = extra + np.linalg.norm(offsets, axis=-1)
    return lengths


def dead_volume_cm3(cup_positions_mm: npt.ArrayLike, cup_internal_volume_cm3: npt.ArrayLike, *,
                    distributor_position_mm: npt.ArrayLike | None = None,
                    hose_inner_diameter_mm: float = DEFAULT_HOSE_INNER_DIAMETER_MM,
                    extra_hose_length_mm: float = DEFAULT_EXTRA_HOSE_LENGTH_MM,
                    distributor_volume_cm3: float = DEFAULT_DISTRIBUTOR_VOLUME_CM3,
                    fitting_volume_cm3: float = DEFAULT_FITTING_VOLUME_CM3) -> float | npt.NDArray[np.float64]:
    """Total dead volume of the gripping system, cm³ (docs/model.md §2).

    ``V = V_dist + Σ_i [V_cup,i + V_fitting + a_hose·(L_extra + ‖P_i − P_dist‖)]``

    cup_positions_mm : (..., n, 2) or (..., n, 3) mm
    cup_internal_volume_cm3 : scalar or broadcastable to (..., n), cm³ (from the gripper table)
    distributor_position_mm : see :func:`hose_lengths_mm` (default origin = centre of mass)
    hose_inner_diameter_mm, extra_hose_length_mm : mm; distributor_volume_cm3, fitting_volume_cm3 : cm³
    Returns a float for a single layout (n, dim), else an array of the leading shape (...).
    A layout with zero cups has the distributor's volume only.
    """
    lengths = hose_lengths_mm(cup_positions_mm, distributor_position_mm,
                              extra_hose_length_mm=extra_hose_length_mm)       # (..., n)
    a_hose = hose_cross_section_mm2(_check_non_negative("hose_inner_diameter_mm", hose_inner_diameter_mm))
    cup = _check_non_negative("cup_internal_volume_cm3", cup_internal_volume_cm3)
    fitting = _check_non_negative("fitting_volume_cm3", fitting_volume_cm3)
    distributor = _check_non_negative("distributor_volume_cm3", distributor_volume_cm3)
    per_cup = np.broadcast_to(cup, lengths.shape) + fitting + a_hose * lengths / MM3_PER_CM3
    total = distributor + per_cup.sum(axis=-1)
    return float(total) if np.ndim(total) == 0 else total

"""Robustness of a placement to positioning errors (docs/model.md §6.9, beyond the paper).

The share of K random perturbations of the cup positions under which (a) every cup is still a
feasible centre (raster look-up, off the raster infeasible) and (b) the configuration still holds
the part, as judged by a caller-supplied vectorised predicate.

Perturbation model: each cup moves by an isotropic 2D Gaussian error with standard deviation
``tolerance_mm`` per axis (the placement tolerance). By default the cups' errors are independent
(mounting errors of each cup); ``common_offset=True`` moves all cups of a sample by one shared
error instead (a rigid gripper frame placed with an error). For "every cup stays feasible" the
independent model is usually the more pessimistic one: a shared error correlates the cups'
fates, independent errors multiply their risks.

What "holds" means lives with the caller (the pressure model, §1 and §5): pass
``holds(positions (K, N, 2) mm, ngoi (K, N)) -> (K,) bool``; :func:`ngoi_sum_holds` builds the
usual one, "Σ_i w_i · nGOI_i ≥ required", e.g. with w_i = cup area and required = F_req / Δp_min.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import numpy.typing as npt

from gripdb.core.placement.raster import RasterLookup
from gripdb.core.types import PlacementGrid

#: Default placement tolerance σ (mm), docs/model.md §6.9.
DEFAULT_TOLERANCE_MM = 2.0
#: Default number of random perturbations K: the share then has a standard error of at most
#: 0.5/sqrt(K) ≈ 0.016.
DEFAULT_SAMPLES = 1000

#: ``holds(positions (K, N, 2) mm, ngoi (K, N)) -> (K,) bool``
HoldsFn = Callable[[npt.NDArray[np.float64], npt.NDArray[np.float64]], npt.ArrayLike]


@dataclass(frozen=True)
class RobustnessResult:
    """share : float           fraction of perturbations with every cup feasible *and* holding
    feasible_share : float      fraction with every cup feasible (holding not asked)
    holds_share : float | None  fraction holding (positions possibly infeasible); None without ``holds``
    cup_feasible_share : (N,) float   per cup, fraction of perturbations it stayed feasible
    samples : int               K
    tolerance_mm : float        σ
    """

    share: float
    feasible_share: float
    holds_share: float | None
    cup_feasible_share: npt.NDArray[np.float64]
    samples: int
    tolerance_mm: float


def ngoi_sum_holds(required: float, cup_weights: npt.ArrayLike = 1.0) -> HoldsFn:
    """A ``holds`` predicate: Σ_i cup_weights_i · nGOI_i ≥ ``required`` (per perturbation).

    cup_weights : scalar or (N,) (e.g. suction area per cup, mm²); required in the same units
    times nGOI (e.g. required force / Δp_min). A tiny relative slack (1e-12) keeps the
    unperturbed configuration that meets the requirement exactly from failing on rounding.
    """
    w = np.asarray(cup_weights, dtype=float)

    def holds(positions: npt.NDArray[np.float64],  # noqa: ARG001 - the HoldsFn signature
              ngoi: npt.NDArray[np.float64]) -> npt.NDArray[np.bool_]:
        held: npt.NDArray[np.bool_] = np.sum(w * ngoi, axis=-1) >= required * (1.0 - 1e-12)
        return held

    return holds


def placement_robustness(
    grid: PlacementGrid | RasterLookup,
    cups_xy_mm: npt.ArrayLike,
    *,
    tolerance_mm: float = DEFAULT_TOLERANCE_MM,
    samples: int = DEFAULT_SAMPLES,
    holds: HoldsFn | None = None,
    seed: int | np.random.Generator = 0,
    common_offset: bool = False,
) -> RobustnessResult:
    """Share of K perturbations of ``cups_xy_mm`` that stay feasible and hold (§6.9).

    Parameters
    ----------
    grid : PlacementGrid or a RasterLookup built from one
    cups_xy_mm : (N, 2) float, mm
    tolerance_mm : float >= 0      σ of the per-cup, per-axis Gaussian position error
    samples : int >= 1             K
    holds : callable, optional     ``holds(positions (K, N, 2), ngoi (K, N)) -> (K,) bool``
    seed : int or numpy.random.Generator
    common_offset : bool           one error per sample shared by all cups (default: per cup)

    Returns
    -------
    RobustnessResult
    """
    if samples < 1:
        raise ValueError("samples must be >= 1")
    if not (np.isfinite(tolerance_mm) and tolerance_mm >= 0):
        raise ValueError("tolerance_mm must be >= 0")
    lookup = grid if isinstance(grid, RasterLookup) else RasterLookup.from_grid(grid)
    x = np.asarray(cups_xy_mm, dtype=float)
    if x.ndim != 2 or x.shape[1] != 2:
        raise ValueError(f"cups_xy_mm must be (N, 2), got {x.shape}")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)

    err_shape = (samples, 1, 2) if common_offset else (samples,) + x.shape
    positions = x[None] + rng.normal(scale=tolerance_mm, size=err_shape)            # (K, N, 2)
    cup_ok = lookup.is_feasible(positions)                                          # (K, N)
    all_ok = cup_ok.all(axis=1)
    if holds is not None:
        held = np.asarray(holds(positions, lookup.ngoi_at(positions)), dtype=bool).reshape(samples)
        both = all_ok & held
        holds_share = float(held.mean())
    else:
        both = all_ok
        holds_share = None
    return RobustnessResult(
        share=float(both.mean()),
        feasible_share=float(all_ok.mean()),
        holds_share=holds_share,
        cup_feasible_share=cup_ok.mean(axis=0),
        samples=int(samples),
        tolerance_mm=float(tolerance_mm),
    )

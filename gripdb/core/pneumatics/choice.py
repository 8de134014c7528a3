"""The choice of the best cell and the savings (docs/model.md §5)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gripdb.core.pneumatics.grid import CycleGrid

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


def best_cell(grid: CycleGrid, configurations: Sequence[int] | None = None) -> BestCell | None:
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


def choose_best(grid: CycleGrid, *, reference_configurations: Sequence[int] = (),
                candidate_configurations: Sequence[int] | None = None) -> GridChoice:
    """The dimensioning answer of docs/model.md §5 from an evaluated grid.

    reference_configurations : indices of the reference design's rows in ``grid`` (one per ejector
        it may use); their best admissible cell is the baseline of ``savings_vs_reference``. They
        are excluded from the candidates unless ``candidate_configurations`` names them.
    candidate_configurations : indices to choose among (default all but the references).
    """
    references = list(reference_configurations)
    if candidate_configurations is None:
        candidate_configurations = [c for c in range(grid.shape[0]) if c not in references] or range(grid.shape[0])
    best = best_cell(grid, candidate_configurations)
    reference = best_cell(grid, references) if references else None
    vs_reference = vs_continuous = None
    if best is not None:
        vs_continuous = savings_fraction(best.air_consumption_l, best.continuous_air_consumption_l)
        if reference is not None:
            vs_reference = savings_fraction(best.air_consumption_l, reference.air_consumption_l)
    return GridChoice(best=best, reference_best=reference, savings_vs_reference=vs_reference,
                      savings_vs_continuous=vs_continuous)

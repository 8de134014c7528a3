"""Cup placement (docs/model.md §6.8–§6.9): the constrained genetic algorithm and robustness.

Public API::

    place_cups(grid, initial_points_mm, r_max_mm, *, clearance_mm=5.0, weights=(1, 1, 1),
               population=80, generations=150, stall_generations=30, seed=0) -> PlacementResult
    placement_robustness(grid, cups_xy_mm, *, tolerance_mm=2.0, samples=1000, holds=None,
                         seed=0) -> RobustnessResult
    PlacementProblem(grid, initial_points_mm, r_max_mm, ...).evaluate(X) / .repair(X)
    minimize_ga(problem, *, population, generations, stall_generations, rng) -> GAResult
"""

from gripdb.core.placement.ga import GAResult, initial_population, minimize_ga
from gripdb.core.placement.place import PlacementResult, place_cups
from gripdb.core.placement.problem import (
    DEFAULT_CLEARANCE_MM,
    DEFAULT_WEIGHTS,
    Evaluation,
    PlacementProblem,
)
from gripdb.core.placement.raster import RasterLookup
from gripdb.core.placement.robustness import (
    RobustnessResult,
    ngoi_sum_holds,
    placement_robustness,
)

__all__ = [
    "DEFAULT_CLEARANCE_MM",
    "DEFAULT_WEIGHTS",
    "Evaluation",
    "GAResult",
    "PlacementProblem",
    "PlacementResult",
    "RasterLookup",
    "RobustnessResult",
    "initial_population",
    "minimize_ga",
    "ngoi_sum_holds",
    "place_cups",
    "placement_robustness",
]

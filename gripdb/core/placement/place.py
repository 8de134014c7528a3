"""``place_cups``: optimise the cup positions of one (n, d) candidate over all segmentation
variants and keep the best (docs/model.md §6.8).

Variants are independent GA runs; the best is the feasible one of least fitness, else the
infeasible one of least violation. Randomness: ``numpy.random.SeedSequence(seed).spawn(V)``
gives every variant its own generator, so a variant's result does not depend on how many
variants run before it, or whether they run in one process or in parallel.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import numpy.typing as npt

from gripdb.core.placement.ga import (
    DEFAULT_GENERATIONS,
    DEFAULT_POPULATION,
    DEFAULT_STALL_GENERATIONS,
    GAResult,
    minimize_ga,
)
from gripdb.core.placement.problem import (
    DEFAULT_CLEARANCE_MM,
    DEFAULT_WEIGHTS,
    PlacementProblem,
)
from gripdb.core.placement.raster import RasterLookup
from gripdb.core.types import SURFACE_CLASSES, PlacementGrid
from gripdb.core.errors import InvalidInput


@dataclass(frozen=True)
class PlacementResult:
    """The placement of one (n, d) candidate.

    variant : int                 index of the segmentation variant kept
    cups_xy_mm : (N, 2) float     cup centres, PCA frame, mm
    surface_class : (N,) int8     surface-class code under each cup (-1 ungraspable)
    surface_class_name : tuple[str | None, ...]   names from ``SURFACE_CLASSES`` (None for -1)
    ngoi : (N,) float             nGOI under each cup
    fitness, f1, f2, f3 : float   objective of the kept placement (Eqs. 1–3)
    feasible : bool               every constraint holds
    violation : float             total constraint violation (0 when feasible)
    evaluations : int             fitness evaluations over all variants
    generations : int             generations run for the kept variant
    reason : str | None           why it is infeasible (None when feasible)
    message : str                 how the kept variant's run ended
    diameter_mm, clearance_mm : float
    variants : tuple[GAResult | None, ...]   every variant's run (None: skipped by a
                                  pre-check that proved it impossible)
    """

    variant: int
    cups_xy_mm: npt.NDArray[np.float64]
    surface_class: npt.NDArray[np.int8]
    surface_class_name: tuple[str | None, ...]
    ngoi: npt.NDArray[np.float64]
    fitness: float
    f1: float
    f2: float
    f3: float
    feasible: bool
    violation: float
    evaluations: int
    generations: int
    reason: str | None
    message: str
    diameter_mm: float
    clearance_mm: float
    variants: tuple[GAResult | None, ...]


def _as_variants(initial_points_mm: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """(N, 2), (V, N, 2) or a list of (N, 2) -> (V, N, 2) float."""
    if isinstance(initial_points_mm, (list, tuple)) and initial_points_mm and \
            np.ndim(initial_points_mm[0]) == 2:
        shapes = {np.shape(v) for v in initial_points_mm}
        if len(shapes) != 1:
            raise InvalidInput(f"all variants must have the same number of cups, got {sorted(shapes)}")
    arr = np.asarray(initial_points_mm, dtype=float)
    if arr.ndim == 2:
        arr = arr[None]
    if arr.ndim != 3 or arr.shape[2] != 2 or arr.shape[0] < 1 or arr.shape[1] < 1:
        raise InvalidInput(f"initial points must be (V, N, 2) or (N, 2), got shape {arr.shape}")
    return arr


def _r_max_per_variant(r_max_mm: npt.ArrayLike, n_variants: int, n_cups: int) -> npt.NDArray[np.float64]:
    """scalar, (N,) or (V, N) -> (V, N) float."""
    r = np.asarray(r_max_mm, dtype=float)
    if r.ndim == 2 and r.shape != (n_variants, n_cups):
        raise InvalidInput(f"r_max_mm of shape {r.shape} does not match {n_variants} variants of {n_cups} cups")
    if r.ndim == 1 and r.shape != (n_cups,):
        raise InvalidInput(f"r_max_mm of shape {r.shape} does not match {n_cups} cups")
    if r.ndim > 2:
        raise InvalidInput("r_max_mm must be a scalar, (N,) or (V, N)")
    return np.broadcast_to(r, (n_variants, n_cups)).copy()


def _certainly_impossible(lookup: RasterLookup, n_cups: int, diameter_mm: float,
                          clearance_mm: float) -> str | None:
    """Cheap proofs of impossibility that hold for every variant, or None."""
    if not lookup.feasible.any():
        return f"no feasible centre for this diameter ({diameter_mm:g} mm): the graspable area eroded by d/2 is empty"
    if n_cups > 1:
        # Centres >= s apart <=> discs of radius s/2 around them are disjoint; all of them lie in
        # the feasible set dilated by s/2, so their total area cannot exceed the dilation's.
        radius = 0.5 * (diameter_mm + clearance_mm)
        need = n_cups * np.pi * radius ** 2
        have = lookup.dilated_feasible_area_mm2(radius)
        if need > have:
            return (f"too many cups for the feasible area: {n_cups} cups of {diameter_mm:g} mm "
                    f"(+{clearance_mm:g} mm clearance) need {need / 100:.0f} cm², the feasible "
                    f"area admits at most {have / 100:.0f} cm²")
    return None


def place_cups(
    grid: PlacementGrid,
    initial_points_mm: npt.ArrayLike,
    r_max_mm: npt.ArrayLike,
    *,
    clearance_mm: float = DEFAULT_CLEARANCE_MM,
    weights: Sequence[float] = DEFAULT_WEIGHTS,
    population: int = DEFAULT_POPULATION,
    generations: int = DEFAULT_GENERATIONS,
    stall_generations: int | None = DEFAULT_STALL_GENERATIONS,
    seed: int = 0,
    lookup: RasterLookup | None = None,
) -> PlacementResult:
    """Optimise the N cup centres for every segmentation variant, keep the best.

    Parameters
    ----------
    grid : PlacementGrid            feasible centres / nGOI / surface class for ``grid.diameter_mm``
    initial_points_mm : (V, N, 2), list of V (N, 2), or (N, 2) float, mm   P_I per variant (§6.7)
    r_max_mm : float, (N,) or (V, N) float, mm   confinement radius per cup (§6.8)
    clearance_mm : float, mm        rim-to-rim gap: centres >= diameter + clearance apart (default 5)
    weights : (w1, w2, w3)          of f1, f2, f3 (default equal)
    population, generations, stall_generations : GA size (defaults 80, 150, 30)
    seed : int                      same seed and inputs -> identical result
    lookup : RasterLookup, optional  prebuilt for ``grid`` (shared across calls)

    Returns
    -------
    PlacementResult. An impossible problem is not an error: it comes back with
    ``feasible=False`` and a ``reason``.
    """
    variants = _as_variants(initial_points_mm)
    n_var, n_cups, _ = variants.shape
    r_max = _r_max_per_variant(r_max_mm, n_var, n_cups)
    lookup = lookup if lookup is not None else RasterLookup.from_grid(grid)
    streams = np.random.SeedSequence(int(seed)).spawn(n_var)

    global_reason = _certainly_impossible(lookup, n_cups, float(grid.diameter_mm), clearance_mm)
    runs: list[GAResult | None] = []
    problems: list[PlacementProblem] = []
    pre_reasons: list[str | None] = []
    for v in range(n_var):
        problem = PlacementProblem(grid, variants[v], r_max[v], clearance_mm=clearance_mm,
                                   weights=weights, lookup=lookup)
        problems.append(problem)
        reason = global_reason
        if reason is None and not problem.can_reach.all():
            bad = np.nonzero(~problem.can_reach)[0]
            reason = ("no feasible centre within r_max of initial point(s) "
                      + ", ".join(str(int(c)) for c in bad))
        pre_reasons.append(reason)
        if reason is not None:
            runs.append(None)
            continue
        runs.append(minimize_ga(problem, population=population, generations=generations,
                                stall_generations=stall_generations,
                                rng=np.random.default_rng(streams[v])))

    evaluations = sum(r.evaluations for r in runs if r is not None)
    ran = {v: run for v, run in enumerate(runs) if run is not None}
    if ran:
        best_v = min(ran, key=lambda v: (not ran[v].feasible, ran[v].violation, ran[v].fitness))
        best = ran[best_v]
        x, generations_run, message = best.x, best.generations, best.message
        reason = None if best.feasible else "; ".join(problems[best_v].constraint_report(x))
    else:
        # Every variant proved impossible before the GA: report the repaired initial points of
        # variant 0 as a best effort, with the proof as the reason.
        best_v = 0
        x = problems[0].repair(variants[0][None])[0]
        generations_run, message = 0, "skipped: impossible before optimisation"
        reason = pre_reasons[0]

    problem = problems[best_v]
    ev = problem.evaluate(x)
    feasible = bool(ev.violation[0] == 0.0)
    if feasible:
        reason = None
    elif not reason:
        reason = "; ".join(problem.constraint_report(x)) or "infeasible"
    codes = lookup.surface_class_at(x)
    return PlacementResult(
        variant=int(best_v),
        cups_xy_mm=np.array(x, dtype=float),
        surface_class=codes,
        surface_class_name=tuple(SURFACE_CLASSES[c] if 0 <= c < len(SURFACE_CLASSES) else None
                                 for c in codes.tolist()),
        ngoi=lookup.ngoi_at(x),
        fitness=float(ev.fitness[0]),
        f1=float(ev.f1[0]),
        f2=float(ev.f2[0]),
        f3=float(ev.f3[0]),
        feasible=feasible,
        violation=float(ev.violation[0]),
        evaluations=int(evaluations),
        generations=int(generations_run),
        reason=reason,
        message=message,
        diameter_mm=float(grid.diameter_mm),
        clearance_mm=float(clearance_mm),
        variants=tuple(runs),
    )

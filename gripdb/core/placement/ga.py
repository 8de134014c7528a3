"""A small vectorised genetic algorithm for :class:`PlacementProblem` (docs/model.md §6.8).

Why our own and not pymoo: the fitness of one population costs ~0.1 ms, pymoo's per-generation
overhead ~2.5 ms; on the same problem, budget, initial population and repair this GA measured
7–14× faster than pymoo's GA, at equal or better median fitness (``bench/bench_ga.py``,
``docs/benchmarks.md``). pymoo stays the reference.

One generation:

1. **Selection**: binary tournaments on a rank that orders the population by Deb's rules —
   feasible before infeasible, infeasible by total violation, feasible by fitness
   (``np.lexsort((fitness, violation))`` does exactly that, since violation is 0 iff feasible).
2. **Crossover** (probability ``crossover_rate`` per pair): cup-wise uniform crossover (a cup's
   (x, y) is inherited as a unit, because each cup lives in its own confinement disc) followed
   by BLX-α blending of each coordinate (``blend_alpha``).
3. **Mutation**: each cup moves with probability ``max(1/N, mutation_rate)`` by an isotropic
   Gaussian step whose σ is ``r_max_i`` times a log-uniform factor in
   [``mutation_sigma_min``, ``mutation_sigma_max``] — coarse steps explore the disc, fine steps
   polish the springs of Eq. 1. Then, with probability ``rotation_rate``, the whole child is
   rotated about its own centroid by a Gaussian angle of the same log-uniform scale (arc length
   ≈ factor · mean r_max). Why: f1 is invariant under rigid motions and a rotation about the
   centroid leaves f2 unchanged, so good layouts lie along curved valleys that per-cup steps
   can only follow by many coordinated moves; on the door benchmark it lowered the median
   fitness at most n.
4. **Repair** into the admissible set of every cup (``PlacementProblem.repair``).
5. **Survival**: (μ + λ) — parents and children ranked together, the best ``population`` kept
   (elitism: the best individual is never lost). In the first ``niche_fraction`` of the
   generation cap the rank is crowded: an individual whose whole layout lies within
   ``niche_radius`` · mean r_max (RMS per cup) of a better-ranked one is demoted behind every
   uncrowded individual of its violation level (one matrix product per generation). Why: at
   small n the problem is multimodal (a cup leaves the window upwards or downwards, the layout
   settles at one rotation or another) and plain (μ + λ) let the first basin found fill the
   population, so each run was a lottery between basins; crowding keeps several basins alive
   until the plain phase polishes the best. On the benchmark (30 seeds) it lowered the median
   fitness at n = 3–5 on both door parts, most at n = 3–4. The stall stop does not count
   during the crowding phase (spreading the effort slows the best's progress there).

The initial population is ``P_I`` itself (repaired; unchanged when it is admissible, so a
feasible start is always kept), then perturbations of it with σ = r_max/2, repaired.
The run stops after ``generations`` generations or when the best individual has not improved
for ``stall_generations`` generations counted after the crowding phase.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial.distance import pdist

from gripdb.core.placement.problem import PlacementProblem

DEFAULT_POPULATION = 80
DEFAULT_GENERATIONS = 150
DEFAULT_STALL_GENERATIONS = 30
#: Relative fitness improvement below which a generation counts as a stall.
STALL_RTOL = 1e-7


@dataclass(frozen=True)
class GAResult:
    """The best individual of one run.

    x : (N, 2) float, mm      moved grasp points P_M
    fitness, f1, f2, f3 : float   its objective (Eqs. 1–3, weighted sum)
    feasible : bool           violation == 0
    violation : float         total constraint violation (mm, see ``problem``)
    evaluations : int         individuals evaluated (initial population included)
    generations : int         generations run
    message : str             why the run stopped
    """

    x: npt.NDArray[np.float64]
    fitness: float
    f1: float
    f2: float
    f3: float
    feasible: bool
    violation: float
    evaluations: int
    generations: int
    message: str


def initial_population(problem: PlacementProblem, population: int,
                       rng: np.random.Generator) -> npt.NDArray[np.float64]:
    """(population, N, 2) mm: repaired ``P_I`` first, then repaired Gaussian perturbations of it
    with σ = r_max/2 per coordinate."""
    p_i = problem.initial_points_mm
    sigma = (0.5 * problem.r_max_mm)[None, :, None]
    X = p_i[None] + rng.normal(size=(population, problem.n_cups, 2)) * sigma
    X[0] = p_i
    return problem.repair(X)


def minimize_ga(
    problem: PlacementProblem,
    *,
    population: int = DEFAULT_POPULATION,
    generations: int = DEFAULT_GENERATIONS,
    stall_generations: int | None = DEFAULT_STALL_GENERATIONS,
    crossover_rate: float = 0.9,
    blend_alpha: float = 0.3,
    mutation_rate: float = 0.5,
    mutation_sigma_min: float = 0.001,
    mutation_sigma_max: float = 0.3,
    rotation_rate: float = 0.3,
    niche_radius: float = 0.1,
    niche_fraction: float = 0.5,
    rng: np.random.Generator | None = None,
    x0: npt.ArrayLike | None = None,
) -> GAResult:
    """Minimise ``problem`` with the GA described in the module docstring.

    Parameters
    ----------
    problem : PlacementProblem
    population : int >= 2       individuals per generation (also children per generation)
    generations : int >= 0      generation cap; evaluations <= population · (generations + 1)
    stall_generations : int or None   stop after this many generations without improvement of
                                the best individual; None or 0 = never stop early
    crossover_rate, blend_alpha, mutation_rate, mutation_sigma_min, mutation_sigma_max,
    rotation_rate : float       operator parameters (module docstring); sigmas are fractions of
                                each cup's r_max. Defaults tuned on the benchmark's door problems
                                (bench/bench_ga.py); the medians differ little between settings.
    niche_radius : float >= 0   crowding radius of survival (module docstring, step 5) as a
                                fraction of the mean r_max (RMS distance per cup); 0 = off
    niche_fraction : float      crowding applies in the first ``niche_fraction · generations``
                                generations, plain (mu + lambda) after
    rng : numpy.random.Generator   the only source of randomness (default: ``default_rng(0)``)
    x0 : (population, N, 2) float, optional   initial population instead of
                                :func:`initial_population` (repaired before use)
    """
    if population < 2:
        raise ValueError("population must be >= 2")
    if generations < 0:
        raise ValueError("generations must be >= 0")
    rng = np.random.default_rng(0) if rng is None else rng
    n = problem.n_cups
    r_max = problem.r_max_mm
    pop = int(population)
    n_pairs = (pop + 1) // 2

    X = initial_population(problem, pop, rng) if x0 is None else problem.repair(x0)
    ev = problem.evaluate(X)
    # Keep the population sorted by Deb rank (best first) throughout: then an individual's
    # index *is* its rank, and a tournament is a min() of indices.
    order = np.lexsort((ev.fitness, ev.violation))
    X, fit, vio = X[order], ev.fitness[order], ev.violation[order]
    evaluations = pop
    best_key = (vio[0], fit[0])
    stall = 0
    gen = 0
    message = f"reached the generation cap ({generations})"
    p_mut = max(1.0 / n, mutation_rate)
    log_lo, log_hi = np.log(mutation_sigma_min), np.log(mutation_sigma_max)
    r_mean = float(r_max.mean())
    niche_until = int(niche_fraction * generations) if niche_radius > 0 else 0
    niche_d2 = n * (niche_radius * r_mean) ** 2      # squared distance between whole layouts
    pair_j = np.triu_indices(2 * pop, 1)[1] if niche_until else None   # pdist's pair order

    for gen in range(1, generations + 1):
        # 1. Binary tournaments on the Deb rank (= index, see above): 2 parents per pair.
        parents = rng.integers(pop, size=(2, 2 * n_pairs)).min(axis=0)
        pa, pb = X[parents[:n_pairs]], X[parents[n_pairs:]]           # (pairs, N, 2)

        # 2. Cup-wise uniform crossover + BLX-alpha blending.
        do_cx = rng.random((n_pairs, 1, 1)) < crossover_rate
        swap = (rng.random((n_pairs, n, 1)) < 0.5) & do_cx
        ca = np.where(swap, pb, pa)
        cb = np.where(swap, pa, pb)
        u = rng.uniform(-blend_alpha, 1.0 + blend_alpha, size=(2, n_pairs, n, 2))
        u = np.where(do_cx, u, 0.0)                                     # no crossover -> copies
        diff = cb - ca
        children = np.concatenate([ca + u[0] * diff, cb - u[1] * diff])[:pop]

        # 3. Gaussian mutation, sigma a log-uniform fraction of each cup's r_max.
        mutate = rng.random((pop, n)) < p_mut
        sigma = np.exp(rng.uniform(log_lo, log_hi, size=(pop, n))) * r_max
        step = rng.normal(size=(pop, n, 2)) * (sigma * mutate)[..., None]
        children = children + step
        if rotation_rate > 0 and n > 1:
            # Rigid rotation about the child's centroid (module docstring: f1 and f2 unchanged).
            centre = children.mean(axis=1, keepdims=True)                    # (pop, 1, 2)
            rel = children - centre
            radius = np.sqrt(np.square(rel).sum(-1)).mean(-1)               # (pop,) mm
            scale = np.exp(rng.uniform(log_lo, log_hi, size=pop)) * r_mean
            theta = rng.normal(size=pop) * scale / np.maximum(radius, 1e-9)
            theta = np.where(rng.random(pop) < rotation_rate, theta, 0.0)[:, None]
            cos, sin = np.cos(theta), np.sin(theta)
            children = centre + np.stack([cos * rel[..., 0] - sin * rel[..., 1],
                                          sin * rel[..., 0] + cos * rel[..., 1]], axis=-1)

        # 4. Repair, evaluate.
        children = problem.repair(children)
        cev = problem.evaluate(children)
        evaluations += pop

        # 5. (mu + lambda) survival by Deb rank.
        X_all = np.concatenate([X, children])
        fit_all = np.concatenate([fit, cev.fitness])
        vio_all = np.concatenate([vio, cev.violation])
        keep = np.lexsort((fit_all, vio_all))
        if gen <= niche_until:
            # Crowding: demote, within its violation level, every individual that lies within
            # the niche radius of a better-ranked one, so one basin cannot fill the population.
            # pdist (a C loop) and not a matrix product: OpenBLAS threads stall on a busy host.
            d2 = pdist(X_all[keep].reshape(len(keep), -1), "sqeuclidean")
            crowded = np.zeros(len(keep), bool)
            assert pair_j is not None          # set whenever niche_until > 0
            crowded[pair_j[d2 < niche_d2]] = True      # j is within reach of a better i < j
            keep = keep[np.lexsort((fit_all[keep], crowded, vio_all[keep]))]
        keep = keep[:pop]
        X, fit, vio = X_all[keep], fit_all[keep], vio_all[keep]

        # Stall detection on the best individual (index 0 after the sort).
        new_key = (vio[0], fit[0])
        improved = (new_key[0] < best_key[0] - 1e-12) or (
            new_key[0] == best_key[0]
            and new_key[1] < best_key[1] - STALL_RTOL * max(abs(best_key[1]), 1e-12))
        if improved:
            best_key = new_key
            stall = 0
        elif gen > niche_until:  # crowding spreads the effort: no stall stop while it runs
            stall += 1
            if stall_generations and stall >= stall_generations:
                message = f"no improvement for {stall_generations} generations"
                break

    x = X[0]
    ev_best = problem.evaluate(x)
    return GAResult(
        x=x.copy(),
        fitness=float(ev_best.fitness[0]),
        f1=float(ev_best.f1[0]),
        f2=float(ev_best.f2[0]),
        f3=float(ev_best.f3[0]),
        feasible=bool(ev_best.violation[0] == 0.0),
        violation=float(ev_best.violation[0]),
        evaluations=evaluations,
        generations=gen,
        message=message,
    )

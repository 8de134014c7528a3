"""The constrained placement problem of docs/model.md §6.8 (paper §2.1, Eqs. 1–3), vectorised.

Genes: the N moved grasp points ``P_M`` (mm, PCA frame), an individual is an (N, 2) array and a
population a (pop, N, 2) array. Every function here works on whole populations at once.

Constraints (all must hold; their violations are summed into one number ``violation`` >= 0,
0 exactly when feasible):

* **area**: every ``P_M,i`` is a feasible centre for the diameter (raster look-up, off the raster
  infeasible); violation = distance (mm) to the feasible set.
* **confinement**: ``‖P_M,i − P_I,i‖ ≤ r_max,i``; violation = excess distance (mm).
* **no overlap**: ``‖P_M,i − P_M,k‖ ≥ d + clearance`` for i < k; violation = shortfall (mm).
* **some holding force**: ``Σ nGOI(P_M,i) > 0``; violation 1 otherwise (nothing else can make
  f3 finite, see below).

Fitness, minimised: ``w1·f1 + w2·f2 + w3·f3`` with

* f1 (Eq. 1, virtual springs) = Σ_{i<k} (‖P_I,i − P_I,k‖ − ‖P_M,i − P_M,k‖)² / Σ_{i<k} ‖P_I,i − P_I,k‖²,
* f2 (Eq. 2, centre of mass) = ‖mean_i P_M,i − c_m‖ / mean_i r_max,i,
* f3 (Eq. 3, form fit) = N / Σ_i nGOI(P_M,i), i.e. 1 / mean nGOI; with Σ nGOI = 0 it is
  evaluated as N / (N · ``F3_NGOI_FLOOR``) = 1 / ``F3_NGOI_FLOOR`` (finite, large) and the
  individual is infeasible anyway.
"""

from __future__ import annotations

from typing import Any, NamedTuple, Sequence

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from gripdb.core.placement.raster import RasterLookup
from gripdb.core.types import PlacementGrid
from gripdb.core.errors import InvalidInput

#: Default clearance between neighbouring cup rims (mm): room for the fittings and the
#: placement tolerance of the robot, so cups of diameter d sit at least d + 5 mm apart.
DEFAULT_CLEARANCE_MM = 5.0
#: Default weights (w1, w2, w3) of f1, f2, f3: equal, as docs/model.md §6.8.
DEFAULT_WEIGHTS = (1.0, 1.0, 1.0)
#: nGOI floor for f3 when a configuration touches no nGOI at all: f3 = 1 / floor = 1000 instead
#: of infinity (such a configuration is also marked infeasible).
F3_NGOI_FLOOR = 1e-3
#: Numerical slack (mm) on the confinement and overlap constraints, far below any pixel pitch;
#: a point projected exactly onto the confinement circle must count as inside.
CONSTRAINT_TOL_MM = 1e-9

#: What :meth:`PlacementProblem._terms` returns: the population X (pop, N, 2), f1, f2, f3 (pop,),
#: nGOI (pop, N), the area and confinement violations (pop, N), the overlap violation
#: (pop, pairs), the holding violation (pop,) and the pair distances (pop, pairs).
_Terms = tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64],
               npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64],
               npt.NDArray[np.float64], npt.NDArray[np.float64]]


class Evaluation(NamedTuple):
    """What :meth:`PlacementProblem.evaluate` returns; every field is (pop,) float."""

    fitness: npt.NDArray[np.float64]
    f1: npt.NDArray[np.float64]
    f2: npt.NDArray[np.float64]
    f3: npt.NDArray[np.float64]
    violation: npt.NDArray[np.float64]


class PlacementProblem:
    """One (n, d, variant) placement problem: grid, initial points, confinement radii.

    Parameters
    ----------
    grid : PlacementGrid
        Feasible centres, nGOI and surface class for this diameter.
    initial_points_mm : (N, 2) float
        The segmentation's initial grasp points ``P_I`` (mm, PCA frame), §6.7.
    r_max_mm : float or (N,) float
        Confinement radius per cup (mm), ``r_max >= 0``.
    clearance_mm : float
        Extra gap between cup rims; centres must be ``diameter_mm + clearance_mm`` apart.
    weights : (3,) float
        ``(w1, w2, w3)``, each >= 0.
    lookup : RasterLookup, optional
        A look-up already built for ``grid`` (saves the distance transform when several variants
        share one grid).

    Building the problem precomputes, per cup, the nearest **admissible** pixel (feasible *and*
    inside the cup's confinement disc) for every pixel of a window around the disc, so the
    repair operator is one table look-up per point.
    """

    def __init__(
        self,
        grid: PlacementGrid,
        initial_points_mm: npt.ArrayLike,
        r_max_mm: npt.ArrayLike,
        *,
        clearance_mm: float = DEFAULT_CLEARANCE_MM,
        weights: Sequence[float] = DEFAULT_WEIGHTS,
        lookup: RasterLookup | None = None,
    ) -> None:
        p_i = np.asarray(initial_points_mm, dtype=float)
        if p_i.ndim != 2 or p_i.shape[1] != 2 or p_i.shape[0] < 1:
            raise InvalidInput(f"initial points must be an (N, 2) array, got shape {p_i.shape}")
        if not np.all(np.isfinite(p_i)):
            raise InvalidInput("initial points must be finite")
        n = p_i.shape[0]
        r_max = np.asarray(r_max_mm, dtype=float)
        if r_max.shape not in ((), (n,)):
            raise InvalidInput(f"r_max_mm must be a scalar or ({n},), got shape {r_max.shape}")
        r_max = np.broadcast_to(r_max, (n,)).copy()
        if not np.all(np.isfinite(r_max)) or np.any(r_max < 0):
            raise InvalidInput("r_max_mm must be finite and >= 0 for every cup")
        w = np.asarray(weights, dtype=float)
        if w.shape != (3,) or not np.all(np.isfinite(w)) or np.any(w < 0):
            raise InvalidInput("weights must be three finite numbers >= 0")
        if not (np.isfinite(clearance_mm) and clearance_mm >= 0):
            raise InvalidInput("clearance_mm must be >= 0")
        if not (np.isfinite(grid.diameter_mm) and grid.diameter_mm > 0):
            raise InvalidInput("grid.diameter_mm must be > 0")

        self.grid = grid
        self.lookup = lookup if lookup is not None else RasterLookup.from_grid(grid)
        self.initial_points_mm: npt.NDArray[np.float64] = p_i
        self.r_max_mm: npt.NDArray[np.float64] = r_max
        self.n_cups = n
        self.clearance_mm = float(clearance_mm)
        self.diameter_mm = float(grid.diameter_mm)
        self.min_spacing_mm = self.diameter_mm + self.clearance_mm
        self.weights: npt.NDArray[np.float64] = w
        self.center_of_mass_mm: npt.NDArray[np.float64] = np.asarray(grid.center_of_mass_xy_mm, dtype=float).reshape(2)

        # Pair bookkeeping for Eq. 1 and the overlap constraint (upper triangle, i < k).
        self._pair_a, self._pair_b = np.triu_indices(n, k=1)
        d_init = np.linalg.norm(p_i[self._pair_a] - p_i[self._pair_b], axis=-1)
        self._pair_dist_init: npt.NDArray[np.float64] = d_init
        den = float(np.sum(d_init ** 2))
        # Coincident initial points (degenerate segmentation) would divide by zero; fall back
        # to the spacing the cups must keep anyway, so f1 stays a dimensionless O(1) number.
        self._f1_den = den if den > 0 else max(len(d_init), 1) * self.min_spacing_mm ** 2
        # Eq. 2 is normalised by the mean r_max; never by less than one pixel, so cups pinned
        # with r_max = 0 do not divide by zero.
        self._f2_den = max(float(r_max.mean()), self.lookup.pitch_mm)

        self._ngoi_flat = self.lookup.ngoi.ravel()
        self._build_admissible_windows()

    # ------------------------------------------------------------------ precomputation
    def _build_admissible_windows(self) -> None:
        """Per cup, nearest admissible pixel for every pixel of a window around its disc.

        The window of cup c is the raster rows ``_win_i0[c] .. _win_i0[c] + Si - 1`` and columns
        ``_win_j0[c] .. _win_j0[c] + Sj - 1``: the bounding box of the largest confinement disc,
        shifted to lie inside the raster, so it always covers the cup's disc ∩ raster and memory
        stays below N·H·W int32. ``_win_nearest[c, a, b]`` is the flat raster index of the
        admissible pixel nearest to window pixel (a, b), or -1 when no pixel centre of cup c's
        disc is feasible; the repair then uses ``_fallback_xy[c]``. ``has_admissible[c]``: the
        repair has an admissible target for cup c (a feasible pixel centre in the disc, or P_I
        itself). ``can_reach[c]``: some point of the disc lies in a feasible pixel at all (a pixel
        whose centre is within r_max + pitch·√2/2); False proves the problem infeasible.
        """
        lk = self.lookup
        p = lk.pitch_mm
        H, W = lk.frame.shape
        x0, y0 = lk.frame.origin_mm
        half = int(np.ceil(self.r_max_mm.max() / p)) + 1
        si, sj = min(2 * half + 1, H), min(2 * half + 1, W)
        ci = np.rint((self.initial_points_mm[:, 1] - y0) / p).astype(np.int64)
        cj = np.rint((self.initial_points_mm[:, 0] - x0) / p).astype(np.int64)
        self._win_i0: npt.NDArray[np.int64] = np.clip(ci - half, 0, H - si)
        self._win_j0: npt.NDArray[np.int64] = np.clip(cj - half, 0, W - sj)
        self._win_shape = (si, sj)
        nearest = np.full((self.n_cups, si, sj), -1, dtype=np.int32 if H * W < 2**31 else np.int64)
        has_admissible = np.zeros(self.n_cups, dtype=bool)
        can_reach = np.zeros(self.n_cups, dtype=bool)
        fallback = np.empty((self.n_cups, 2))
        for c in range(self.n_cups):
            gi = self._win_i0[c] + np.arange(si)[:, None]        # (Si, 1) raster rows
            gj = self._win_j0[c] + np.arange(sj)[None, :]        # (1, Sj) raster columns
            # Pixel centres computed exactly as RasterFrame.to_xy does, so a pixel judged
            # inside the disc here is judged inside by evaluate() too.
            in_disc = np.hypot(x0 + gj * p - self.initial_points_mm[c, 0],
                               y0 + gi * p - self.initial_points_mm[c, 1]) <= self.r_max_mm[c]
            d_centre = np.hypot(x0 + gj * p - self.initial_points_mm[c, 0],
                                y0 + gi * p - self.initial_points_mm[c, 1])
            can_reach[c] = bool(np.any(lk.feasible[gi, gj]
                                       & (d_centre <= self.r_max_mm[c] + p * np.sqrt(0.5))))
            admissible = lk.feasible[gi, gj] & in_disc
            if admissible.any():
                has_admissible[c] = True
                _, (ai, aj) = ndimage.distance_transform_edt(~admissible, return_indices=True)
                nearest[c] = (self._win_i0[c] + ai) * W + (self._win_j0[c] + aj)
            # Without an admissible pixel centre: P_I itself when it is feasible (a disc smaller
            # than a pixel, r_max = 0, holds no pixel centre but P_I is admissible); else the
            # feasible pixel nearest to P_I (the least confinement violation any feasible centre
            # can have), or P_I if nothing at all is feasible.
            if bool(lk.is_feasible(self.initial_points_mm[c])):
                has_admissible[c] = can_reach[c] = True
                fallback[c] = self.initial_points_mm[c]
            else:
                fallback[c] = lk.nearest_feasible_xy(self.initial_points_mm[c])
        self._win_nearest: npt.NDArray[np.signedinteger[Any]] = nearest   # int32 while H·W < 2³¹
        self.has_admissible: npt.NDArray[np.bool_] = has_admissible
        self.can_reach: npt.NDArray[np.bool_] = can_reach
        self._fallback_xy: npt.NDArray[np.float64] = fallback

    # ------------------------------------------------------------------ operators
    def repair(self, X: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Move every point of ``X`` (pop, N, 2) mm into its admissible set; returns a new array.

        1. A point outside its confinement disc is projected radially onto the disc.
        2. If the (projected) point is a feasible centre it stays where it is (genes stay
           continuous); otherwise it jumps to the nearest pixel centre that is feasible *and*
           within r_max (precomputed distance-transform indices, one look-up).

        Doing "nearest feasible pixel, then pull into the disc" as two steps can undo the first
        step (the pull lands on a hole); the combined look-up cannot. When a cup's disc and the
        feasible set do not intersect (``has_admissible[c]`` False) the cup is put on the
        feasible pixel nearest to its initial point: feasible, but violating confinement by the
        least possible amount; such a problem has (up to a sub-pixel sliver, see ``can_reach``)
        no feasible solution and is reported so.
        Overlap is not repaired; it is left to the constraint-first ranking.
        """
        X = np.array(X, dtype=float, copy=True)
        p_i = self.initial_points_mm
        r_max = self.r_max_mm
        delta = X - p_i
        r = np.hypot(delta[..., 0], delta[..., 1])                      # (pop, N)
        outside = r > r_max
        # Shrink by a hair so rounding never leaves the projected point outside the circle.
        scale = np.where(outside, r_max * (1.0 - 1e-12) / np.where(r > 0, r, 1.0), 1.0)
        X = p_i + delta * scale[..., None]

        lk = self.lookup
        ok = lk.is_feasible(X)
        if ok.all():
            return X
        p = lk.pitch_mm
        x0, y0 = lk.frame.origin_mm
        pop_idx, cup_idx = np.nonzero(~ok)
        pts = X[pop_idx, cup_idx]
        a = np.rint((pts[:, 1] - y0) / p).astype(np.int64) - self._win_i0[cup_idx]
        b = np.rint((pts[:, 0] - x0) / p).astype(np.int64) - self._win_j0[cup_idx]
        # A projected point off the raster is clipped to the window edge: its nearest admissible
        # pixel is then approximate, which is all a repair needs.
        np.clip(a, 0, self._win_shape[0] - 1, out=a)
        np.clip(b, 0, self._win_shape[1] - 1, out=b)
        flat = self._win_nearest[cup_idx, a, b]
        snapped = np.where((flat >= 0)[:, None], lk.flat_to_xy(np.maximum(flat, 0)),
                           self._fallback_xy[cup_idx])
        X[pop_idx, cup_idx] = snapped
        return X

    # ------------------------------------------------------------------ evaluation
    def _terms(self, X: npt.ArrayLike) -> _Terms:
        X = np.asarray(X, dtype=float)
        if X.ndim == 2:
            X = X[None]
        if X.shape[1:] != (self.n_cups, 2):
            raise ValueError(f"X must be (pop, {self.n_cups}, 2), got {X.shape}")
        lk = self.lookup
        n = self.n_cups

        # Pair distances of the moved points, (pop, n_pairs).
        # (take + square + sqrt on the x and y planes is ~4x faster than fancy-indexing the
        # (pop, N, 2) array and calling hypot; this is the hot loop of the GA.)
        xs, ys = X[..., 0], X[..., 1]
        a, b = self._pair_a, self._pair_b
        d_moved = np.sqrt(np.square(xs.take(a, axis=1) - xs.take(b, axis=1))
                          + np.square(ys.take(a, axis=1) - ys.take(b, axis=1)))
        f1 = np.sum((self._pair_dist_init - d_moved) ** 2, axis=-1) / self._f1_den       # Eq. 1
        dc = X.mean(axis=1) - self.center_of_mass_mm
        f2 = np.hypot(dc[:, 0], dc[:, 1]) / self._f2_den                                  # Eq. 2
        flat, inside = lk.locate(X)                                                       # (pop, N)
        ngoi = np.where(inside, self._ngoi_flat[flat], 0.0)
        ngoi_sum = ngoi.sum(axis=-1)
        f3 = n / np.maximum(ngoi_sum, n * F3_NGOI_FLOOR)                                   # Eq. 3

        v_area = lk.area_violation_mm(X, flat, inside)                                    # (pop, N)
        di = X - self.initial_points_mm
        r = np.hypot(di[..., 0], di[..., 1])
        v_conf = np.maximum(r - self.r_max_mm - CONSTRAINT_TOL_MM, 0.0)                   # (pop, N)
        v_overlap = np.maximum(self.min_spacing_mm - CONSTRAINT_TOL_MM - d_moved, 0.0)    # (pop, pairs)
        v_hold = (ngoi_sum <= 0).astype(float)                                            # (pop,)
        return X, f1, f2, f3, ngoi, v_area, v_conf, v_overlap, v_hold, d_moved

    def evaluate(self, X: npt.ArrayLike) -> Evaluation:
        """Fitness terms and total constraint violation of a population.

        Parameters
        ----------
        X : (pop, N, 2) float, mm (an (N, 2) array is taken as a population of one)

        Returns
        -------
        Evaluation(fitness, f1, f2, f3, violation), each (pop,) float, all finite;
        ``violation == 0`` exactly when every constraint holds.
        """
        _, f1, f2, f3, _, v_area, v_conf, v_overlap, v_hold, _ = self._terms(X)
        w1, w2, w3 = self.weights
        fitness = w1 * f1 + w2 * f2 + w3 * f3
        violation = v_area.sum(-1) + v_conf.sum(-1) + v_overlap.sum(-1) + v_hold
        return Evaluation(fitness, f1, f2, f3, violation)

    def constraint_report(self, x: npt.ArrayLike) -> list[str]:
        """Human-readable list of the constraints one placement ``x`` (N, 2) mm violates
        (empty when feasible); used for the ``reason`` of an infeasible result."""
        X, _, _, _, ngoi, v_area, v_conf, v_overlap, v_hold, d_moved = self._terms(x)
        out: list[str] = []
        bad_area = np.nonzero(v_area[0] > 0)[0]
        if bad_area.size:
            out.append("no feasible centre for cup(s) " + ", ".join(str(c) for c in bad_area)
                       + " (outside the graspable area eroded for this diameter)")
        bad_conf = np.nonzero(v_conf[0] > 0)[0]
        if bad_conf.size:
            no_adm = [int(c) for c in bad_conf if not self.can_reach[c]]
            msg = ("cup(s) " + ", ".join(str(c) for c in bad_conf)
                   + " further than r_max from the initial point")
            if no_adm:
                msg += (" (no feasible centre within r_max of initial point(s) "
                        + ", ".join(str(c) for c in no_adm) + ")")
            out.append(msg)
        if np.any(v_overlap[0] > 0):
            k = int(np.argmin(d_moved[0]))
            out.append(f"cups overlap: cups {self._pair_a[k]} and {self._pair_b[k]} are "
                       f"{d_moved[0, k]:.1f} mm apart, need d + clearance = "
                       f"{self.min_spacing_mm:.1f} mm")
        if v_hold[0] > 0:
            out.append("no holding force: every cup sits where nGOI = 0")
        return out

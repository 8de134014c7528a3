"""Holding under a general load: falling off and slipping per cup, and jaws (docs/model.md §11).

One linear-programming core (HiGHS: ``scipy.optimize.linprog(method="highs")`` for the block and
contact LPs, and HiGHS's own ``highspy`` bindings where one layout's LP is solved again and again
with other right-hand sides, warm-started, :func:`_layout_solver`) serves both grippers:

- **cups** (:func:`cup_holding`, :func:`cup_holding_worst`): the least Δp at which a rigid gripper
  body on cups in the grip plane holds a load: every seal stays pressed (N_i = V_i − s_i ≥ 0,
  falling off) and friction under the seals carries the in-plane force and the torsion
  (|T_i| ≤ μ·N_i as the 16-gon of §11, slipping);
- **jaws** (:func:`jaw_gripping_force_n`, seed 000 Eq. 2) and **contacts** (:func:`contact_forces`,
  seed 003's grasp matrix): the least actuator force F_G, every contact's normal force equal to it,
  whose friction cones (16-gons) carry the load's wrench.

Grip frame (§11): cups at (x_i, y_i, 0), z from the part into the gripper; the load acts at the
centre of mass c = (c_x, c_y, −h). Units: mm, N, N·mm, kg, m/s², mbar (Δp, vacuum below ambient);
``F[N] = Δp[mbar] · A[mm²] · 1e-4``.

The friction polygon is the regular 16-gon inscribed in the circle of radius μN with vertices at
the angles 2πk/16 of the frame's x axis (of the tangent basis t1, t2 for a contact). This module
writes it by its vertices (T = Σ_k λ_k v_k, λ ≥ 0, Σ_k λ_k ≤ μN): 1 + 16n columns and n + 3 rows
per problem, n rows fewer than the 16n of its facets (the tests check it against the facet form).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
from scipy.optimize import linprog

from gripdb.core.errors import InvalidInput
from gripdb.core.holding import MBAR_MM2_TO_N, _cup_arrays, _rigid_forces

#: Sides of the friction polygon (docs/model.md §11): vertices at 2πk/16, exact along the axes.
POLYGON_SIDES = 16
#: Its inradius over its circumradius: the most it under-states friction (0.981).
POLYGON_INRADIUS = math.cos(math.pi / POLYGON_SIDES)
#: The in-plane directions searched for a "lateral acceleration up to a", rad (the polygon's vertices).
DIRECTIONS_RAD = 2.0 * np.pi * np.arange(POLYGON_SIDES) / POLYGON_SIDES
_VERTICES = np.column_stack([np.cos(DIRECTIONS_RAD), np.sin(DIRECTIONS_RAD)])          # (16, 2)
_FACET_NORMALS = np.column_stack([np.cos(DIRECTIONS_RAD + math.pi / POLYGON_SIDES),
                                  np.sin(DIRECTIONS_RAD + math.pi / POLYGON_SIDES)])    # (16, 2)
# Δp at the falling-off bound within this relative margin counts as "falling off binds": HiGHS
# returns the bound itself when it is active; 1e-7 is its default feasibility tolerance.
_BINDING_RTOL = 1e-7
# HiGHS without presolve: these LPs have nothing to remove (every column is a vertex of a polygon
# in use, every row binds somewhere), and presolving them cost a fifth of a 16-direction solve.
_HIGHS_OPTIONS = {"presolve": False}
# Layouts judged at once (their K·S problems' arrays in memory together; 200 samples are one chunk).
_LAYOUT_CHUNK = 256
# Optimal bases of solved layouts tried on the others before the rest go to block LPs.
_TEMPLATES = 8
# Cups closer together than this fraction of the layout's size count as one point (no torsion).
_COINCIDENT_RTOL = 1e-9

Binding = Literal["falling_off", "slipping", "nothing_to_hold"]


@dataclass(frozen=True)
class Wrench:
    """What the gripper must supply to the part, about the grip frame's origin.

    force_n : (3,) F_c = m·(a − g), N;  moment_nmm : (3,) M_c = c × F_c, N·mm.
    """

    force_n: npt.NDArray[np.float64]
    moment_nmm: npt.NDArray[np.float64]


def _vector3(name: str, value: npt.ArrayLike) -> npt.NDArray[np.float64]:
    v = np.asarray(value, dtype=float).reshape(-1)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise InvalidInput(f"{name} must be a finite 3-vector",
                           errors=[{"field": name, "value": v.tolist(), "problem": "finite [x, y, z]"}])
    return v


def load_wrench(mass_kg: float, acceleration_m_s2: npt.ArrayLike, gravity_m_s2: npt.ArrayLike,
                center_of_mass_mm: npt.ArrayLike) -> Wrench:
    """The load of docs/model.md §11: ``F_c = m·(a − g)`` at c, ``M_c = c × F_c``.

    acceleration_m_s2, gravity_m_s2 : (3,) in the grip frame (gravity (0, 0, −9.81) for a
    horizontal gripper above the part); center_of_mass_mm : (3,), its z = −h (into the part).
    """
    m = float(mass_kg)
    if not (math.isfinite(m) and m > 0):
        raise InvalidInput("mass_kg must be positive and finite",
                           errors=[{"field": "mass_kg", "value": m, "limit": {"gt": 0}}])
    a = _vector3("acceleration_vector_m_s2", acceleration_m_s2)
    g = _vector3("gravity_vector_m_s2", gravity_m_s2)
    c = _vector3("center_of_mass_mm", center_of_mass_mm)
    force = m * (a - g)
    return Wrench(force, np.cross(c, force))


def lateral_wrenches(mass_kg: float, acceleration_m_s2: npt.ArrayLike, gravity_m_s2: npt.ArrayLike,
                     center_of_mass_mm: npt.ArrayLike, lateral_m_s2: float) -> list[Wrench]:
    """The 16 loads of a "lateral acceleration up to ``lateral_m_s2``" (docs/model.md §11): the
    in-plane acceleration ``lateral·(cos θ_k, sin θ_k, 0)`` added to ``acceleration_m_s2`` for
    θ_k = 2πk/16 (:data:`DIRECTIONS_RAD`). Only the circle need be searched: Δp_req is convex in
    the load (a projection of a polyhedron), so its maximum over the disc is on the boundary."""
    a = _vector3("acceleration_vector_m_s2", acceleration_m_s2)
    return [load_wrench(mass_kg, a + float(lateral_m_s2) * np.array([v[0], v[1], 0.0]), gravity_m_s2,
                        center_of_mass_mm) for v in _VERTICES]


# --------------------------------------------------------------------------------------------
# Cups
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class CupHolding:
    """The answer of docs/model.md §11 for one layout under one load.

    required_vacuum_mbar : least Δp that holds, mbar (inf: no vacuum holds, see ``infeasible``)
    falling_off_vacuum_mbar : the least Δp at which every seal stays pressed (§1's rigid Δp_req
                              with S1), mbar; ≤ required_vacuum_mbar (where the layout tilts: that
                              of the moment it can react, as §1 reports it)
    binding : ``falling_off`` (cup ``binding_cup`` is the first to lift), ``slipping`` (friction
              needs more than the seals' pressing), or ``nothing_to_hold`` (Δp = 0 holds); None
              when infeasible
    normal_load_n : (n,) s_i, the rigid share of S1·(F_z, M_x, M_y), N (negative: pressed on)
    pressing_force_n : (n,) N_i = V_i − s_i at the required vacuum, N (NaN when infeasible)
    friction_force_n : (n, 2) T_i at the required vacuum, N (NaN when infeasible); Σ T = S2·F_xy
    unbalanced_moment_nmm : tilting moment the layout cannot react by normal forces (cups on a
                            line, one cup), N·mm; > 0 makes it infeasible
    infeasible : None, or why no vacuum holds the load, in words
    wrench : the load this answers
    """

    required_vacuum_mbar: float
    falling_off_vacuum_mbar: float
    binding: Binding | None
    binding_cup: int | None
    normal_load_n: npt.NDArray[np.float64]
    pressing_force_n: npt.NDArray[np.float64]
    friction_force_n: npt.NDArray[np.float64]
    unbalanced_moment_nmm: float
    infeasible: str | None
    wrench: Wrench


def _safeties(safety_falling_off: float, safety_sliding: float, friction_coefficient: float) -> None:
    for name, value, low in (("safety_falling_off", safety_falling_off, 1.0), ("safety_sliding", safety_sliding, 1.0),
                             ("friction_coefficient", friction_coefficient, 0.0)):
        if not (math.isfinite(value) and value >= low and (low > 0 or value > 0)):
            raise InvalidInput(f"{name} must be {'at least 1' if low else 'positive'} and finite",
                               errors=[{"field": name, "value": value, "limit": {"ge": low} if low else {"gt": 0}}])


def _layout(positions_mm: npt.ArrayLike, area_mm2: npt.ArrayLike, ngoi: npt.ArrayLike
            ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    xy = np.asarray(positions_mm, dtype=float)
    if xy.ndim != 2 or xy.shape[0] == 0 or xy.shape[1] not in (2, 3) or not np.all(np.isfinite(xy)):
        raise InvalidInput("cup positions must be a finite (n, 2) or (n, 3) array with n ≥ 1",
                           errors=[{"field": "positions_mm", "value": list(xy.shape), "problem": "finite (n, 2)"}])
    area, g = _cup_arrays(area_mm2, ngoi, xy.shape[0])
    return xy[:, :2].copy(), area, g


@dataclass(frozen=True)
class _Prepared:
    """What §11 needs of K loads on one or S layouts before any LP (docs/model.md §11), by arrays.

    loads (K, S, n) s_i, N; unbalanced (K, S) N·mm; twist (K, S) N·mm of torsion coincident cups
    cannot carry; floor (K, S) Δp_fall, mbar;
    in_plane (K, 2) S2·F_xy, N; torsion (K,) S2·M_z, N·mm; capacity (S, n) c_i, N/mbar.
    """

    loads: npt.NDArray[np.float64]
    unbalanced: npt.NDArray[np.float64]
    twist: npt.NDArray[np.float64]
    floor: npt.NDArray[np.float64]
    in_plane: npt.NDArray[np.float64]
    torsion: npt.NDArray[np.float64]
    capacity: npt.NDArray[np.float64]


def _prepare(xy: npt.NDArray[np.float64], area: npt.NDArray[np.float64], capacity: npt.NDArray[np.float64],
             wrenches: Sequence[Wrench], safety_falling_off: float, safety_sliding: float) -> _Prepared:
    """:class:`_Prepared` for xy (S, n, 2) layouts, capacity (S, n).

    s_i: the rigid shares (§1's rule, :func:`holding._rigid_forces`) with Σ s = S1·F_z and
    Σ s·(x, y) = S1·(−M_y, M_x), all K × S at once."""
    count, n = xy.shape[:2]
    force = np.array([w.force_n for w in wrenches], dtype=float)                  # (K, 3)
    moment = np.array([w.moment_nmm for w in wrenches], dtype=float)              # (K, 3)
    k_count = force.shape[0]
    totals = np.repeat(safety_falling_off * force[:, 2], count)                   # (K·S,)
    first = np.repeat(safety_falling_off * np.column_stack([-moment[:, 1], moment[:, 0]]), count, axis=0)
    layouts = np.broadcast_to(xy, (k_count, count, n, 2)).reshape(k_count * count, n, 2)
    shares, unbalanced = _rigid_forces(totals, area, layouts, None, first_moment=first)
    loads = shares.reshape(k_count, count, n)
    floor = np.maximum(0.0, (loads / capacity[None]).max(axis=2))
    in_plane = safety_sliding * force[:, :2]
    torsion = safety_sliding * moment[:, 2]
    # coincident cups (one point p): Σ p × T = p × ΣT is fixed by the in-plane force
    size = 1.0 + np.abs(xy).max(axis=(1, 2))                                        # (S,)
    coincident = np.ptp(xy, axis=1).max(axis=1) <= _COINCIDENT_RTOL * size          # (S,)
    p = xy.mean(axis=1)                                                             # (S, 2)
    residual = torsion[:, None] - (p[None, :, 0] * in_plane[:, None, 1] - p[None, :, 1] * in_plane[:, None, 0])
    magnitude = np.hypot(in_plane[:, 0], in_plane[:, 1])                            # (K,)
    scale = magnitude[:, None] * size[None, :] + np.abs(torsion)[:, None]
    twist = np.where(coincident[None, :] & (np.abs(residual) > _COINCIDENT_RTOL * scale), np.abs(residual), 0.0)
    return _Prepared(loads, np.asarray(unbalanced, dtype=float).reshape(k_count, count), twist, floor,
                     in_plane, torsion, capacity)


def _friction_lp_solution(xy: npt.NDArray[np.float64], capacity: npt.NDArray[np.float64],
                          loads: npt.NDArray[np.float64], floor_mbar: float, in_plane: npt.NDArray[np.float64],
                          torsion: float, mu: float) -> npt.NDArray[np.float64] | None:
    """HiGHS's solution (Δp, λ (16n)) of :func:`_friction_lp`'s LP, or None when it finds none
    (:func:`_layout_solver`: one solve, without linprog's per-call checks)."""
    return _LayoutSolvers(mu).solve(0, xy, capacity, loads, floor_mbar, in_plane, torsion)


def _friction_lp(xy: npt.NDArray[np.float64], capacity: npt.NDArray[np.float64], loads: npt.NDArray[np.float64],
                 floor_mbar: float, in_plane: npt.NDArray[np.float64], torsion: float, mu: float
                 ) -> tuple[float, npt.NDArray[np.float64]] | None:
    """min Δp ≥ floor s.t. ∃ λ_ik ≥ 0: Σ_k λ_ik ≤ μ(c_i Δp − s_i), Σ_ik λ_ik v_k = F_xy,
    Σ_ik λ_ik (p_i × v_k) = M_z. ``capacity`` c_i = nGOI_i·A_i·1e-4 N/mbar. Returns (Δp, T (n, 2))
    or None when HiGHS finds no solution."""
    x = _friction_lp_solution(xy, capacity, loads, floor_mbar, in_plane, torsion, mu)
    if x is None:
        return None
    weights = x[1:].reshape(xy.shape[0], POLYGON_SIDES)
    return max(float(x[0]), floor_mbar), weights @ _VERTICES


def _answer(xy: npt.NDArray[np.float64], prepared: _Prepared, k: int, wrench: Wrench, mu: float,
            solution: tuple[float, npt.NDArray[np.float64]] | None = None) -> CupHolding:
    """:func:`cup_holding`'s answer for load k of ``prepared`` (one layout, S = 1); ``solution``
    (Δp, T (n, 2)) when the friction LP was solved already."""
    n = xy.shape[0]
    loads, capacity = prepared.loads[k, 0], prepared.capacity[0]
    unbalanced, twist = float(prepared.unbalanced[k, 0]), float(prepared.twist[k, 0])
    per_cup = loads / capacity
    first = int(np.argmax(per_cup))
    floor = float(prepared.floor[k, 0])
    nan_n, nan_t = np.full(n, np.nan), np.full((n, 2), np.nan)
    if unbalanced > 0:
        return CupHolding(math.inf, floor, None, None, loads, nan_n, nan_t, unbalanced,
                          f"the cups cannot react {unbalanced:.4g} N·mm of the load's tilting moment (cups on a line "
                          "under a moment about that line, or one cup beside the centre of mass): the part tilts "
                          "at any vacuum", wrench)
    if twist > 0:
        return CupHolding(math.inf, floor, None, None, loads, nan_n, nan_t, 0.0,
                          f"the cups sit at one point and cannot carry {twist:.4g} N·mm of torsion about it: the part "
                          "turns at any vacuum", wrench)
    in_plane, torsion = prepared.in_plane[k], float(prepared.torsion[k])
    if in_plane[0] == 0.0 and in_plane[1] == 0.0 and torsion == 0.0:
        binding: Binding = "falling_off" if per_cup[first] > 0 else "nothing_to_hold"
        return CupHolding(floor, floor, binding, first if binding == "falling_off" else None, loads,
                          capacity * floor - loads, np.zeros((n, 2)), 0.0, None, wrench)
    solved = solution if solution is not None else _friction_lp(xy, capacity, loads, floor, in_plane, torsion, mu)
    if solved is None:
        return CupHolding(math.inf, floor, None, None, loads, nan_n, nan_t, 0.0,
                          "the solver found no friction forces that carry the in-plane load and torsion", wrench)
    vacuum, friction = solved
    falls = per_cup[first] > 0 and vacuum <= floor * (1.0 + _BINDING_RTOL)
    return CupHolding(vacuum, floor, "falling_off" if falls else "slipping", first if falls else None, loads,
                      capacity * vacuum - loads, friction, 0.0, None, wrench)


def cup_holding(positions_mm: npt.ArrayLike, area_mm2: npt.ArrayLike, ngoi: npt.ArrayLike, wrench: Wrench, *,
                safety_falling_off: float, safety_sliding: float, friction_coefficient: float) -> CupHolding:
    """The least Δp at which the cups hold ``wrench`` (docs/model.md §11).

    positions_mm : (n, 2|3) cup centres in the grip plane, mm; area_mm2, ngoi : (n,) or scalars.
    S1 = ``safety_falling_off`` multiplies (F_z, M_x, M_y), S2 = ``safety_sliding`` (F_x, F_y, M_z);
    μ = ``friction_coefficient``.

    1. s_i: the rigid shares of S1·(F_z, M_x, M_y) (§1's rule, :func:`holding._rigid_forces`).
    2. Falling off alone: Δp_fall = max(0, max_i s_i / c_i), c_i = nGOI_i·A_i·1e-4 (N/mbar).
    3. Without in-plane load and torsion that is the answer (T = 0). Otherwise the least
       Δp ≥ Δp_fall for which T_i in μN_i's 16-gon carry S2·(F_x, F_y, M_z): one LP.
    Infeasible (no vacuum holds): a tilting moment the layout cannot react (cups on a line under
    a moment about that line, one cup off the centre of mass), or torsion on coincident cups.
    """
    return cup_holding_worst(positions_mm, area_mm2, ngoi, [wrench], safety_falling_off=safety_falling_off,
                             safety_sliding=safety_sliding, friction_coefficient=friction_coefficient)[1]


def cup_holding_worst(positions_mm: npt.ArrayLike, area_mm2: npt.ArrayLike, ngoi: npt.ArrayLike,
                      wrenches: Sequence[Wrench], *, safety_falling_off: float, safety_sliding: float,
                      friction_coefficient: float) -> tuple[int, CupHolding]:
    """The load among ``wrenches`` that needs the most vacuum, and its :func:`cup_holding` answer
    (``(index, answer)``; a load no vacuum holds is the worst at once, the first such).

    Exact: every load's least Δp is found (the loads that need friction one after another on one
    warm-started HiGHS model, :func:`_directions_lp`: the 16 directions of one layout share the
    matrix but have 16 different optimal bases), the largest kept (ties within 1e-9 keep the
    first) with its friction forces from the same solve.
    """
    xy, area, g = _layout(positions_mm, area_mm2, ngoi)
    _safeties(safety_falling_off, safety_sliding, friction_coefficient)
    if len(wrenches) == 0:
        raise InvalidInput("no load to hold", errors=[{"field": "load", "problem": "no load"}])
    capacity = (g * area * MBAR_MM2_TO_N)[None]
    prepared = _prepare(xy[None], area, capacity, wrenches, safety_falling_off, safety_sliding)
    impossible = np.flatnonzero((prepared.unbalanced[:, 0] > 0) | (prepared.twist[:, 0] > 0))
    if impossible.size:
        k = int(impossible[0])
        return k, _answer(xy, prepared, k, wrenches[k], friction_coefficient)
    # every load's Δp, then the worst one's full answer
    k_count = len(wrenches)
    if k_count == 1:                            # one load: its answer is the worst, one LP at most
        return 0, _answer(xy, prepared, 0, wrenches[0], friction_coefficient)
    values = np.array(prepared.floor[:, 0], dtype=float)
    friction = np.flatnonzero(~((prepared.in_plane == 0.0).all(axis=1) & (prepared.torsion == 0.0)))
    forces = np.full((k_count, xy.shape[0], 2), np.nan)
    if friction.size:
        # one layout's loads have as many optimal bases as loads: one block-diagonal LP, forces kept
        friction_out = np.empty((friction.size, xy.shape[0], 2))
        solved = _directions_lp(xy, capacity[0], prepared.loads[friction, 0], prepared.floor[friction, 0],
                                prepared.in_plane[friction], prepared.torsion[friction], friction_coefficient,
                                friction_out)
        if solved is None:              # all in one block-diagonal LP
            solved = _block_lp(np.broadcast_to(xy, (friction.size,) + xy.shape),
                               np.broadcast_to(capacity[0], (friction.size, xy.shape[0])), prepared.loads[friction, 0],
                               prepared.floor[friction, 0], prepared.in_plane[friction], prepared.torsion[friction],
                               friction_coefficient, friction_out=friction_out)
        if solved is None:              # one at a time, each its own answer below
            solved = np.array([_answer(xy, prepared, int(k), wrenches[int(k)], friction_coefficient).required_vacuum_mbar
                               for k in friction])
        else:
            forces[friction] = friction_out
        values[friction] = solved
    worst = 0
    for k in range(1, k_count):                 # the first of equal ones (within 1e-9)
        if values[k] > values[worst] * (1.0 + 1e-9):
            worst = k
    known = None if np.isnan(forces[worst]).any() else (float(values[worst]), forces[worst])
    return worst, _answer(xy, prepared, worst, wrenches[worst], friction_coefficient, solution=known)


def _layout_solver(xy: npt.NDArray[np.float64], capacity: npt.NDArray[np.float64], mu: float,
                   rhs: npt.NDArray[np.float64], floor_mbar: float) -> Any:
    """A ``highspy.Highs`` holding :func:`_friction_lp`'s LP of one layout (xy (n, 2), capacity (n,))
    for the right-hand side ``rhs`` (n + 3,) = (−μ s_i, F_x, F_y, M_z / size) and Δp ≥ floor_mbar.

    Columns: Δp (cost 1), then λ_ik ≥ 0 (16 per cup); rows: n inequalities
    −μ c_i Δp + Σ_k λ_ik ≤ −μ s_i, and the equalities Σ λ v = F_xy, Σ λ (p_i × v_k)/size = M_z/size
    (size = 1 + max |x|, |y| mm, so the torsion row is in N like the others). The ``highspy``
    bindings of the HiGHS that scipy's linprog runs: without linprog's per-call checks (≈ 1.3 ms,
    8× HiGHS's own run on these small LPs) and able to change the right-hand side and re-solve
    from the previous basis."""
    import highspy
    from scipy import sparse

    n = xy.shape[0]
    cols = 1 + POLYGON_SIDES * n
    # the standard form's matrix without its n slack columns (the inequalities are row bounds here)
    csc = sparse.csc_matrix(_standard_matrix(xy[None], capacity[None], mu)[0, :, :cols])
    model = highspy.HighsLp()
    model.num_col_, model.num_row_ = cols, n + 3
    model.col_cost_ = np.concatenate([[1.0], np.zeros(cols - 1)])
    model.col_lower_ = np.concatenate([[floor_mbar], np.zeros(cols - 1)])
    model.col_upper_ = np.full(cols, np.inf)
    model.row_lower_ = np.concatenate([np.full(n, -np.inf), rhs[n:]])
    model.row_upper_ = np.asarray(rhs, dtype=float)
    model.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    model.a_matrix_.start_, model.a_matrix_.index_, model.a_matrix_.value_ = csc.indptr, csc.indices, csc.data
    solver = highspy.Highs()  # type: ignore[no-untyped-call]  # (highspy types its methods, not __init__)
    solver.setOptionValue("output_flag", False)
    solver.setOptionValue("presolve", "off")             # as _HIGHS_OPTIONS; presolve would also drop the basis
    solver.passModel(model)
    return solver


def _layout_rhs(xy: npt.NDArray[np.float64], loads: npt.NDArray[np.float64], in_plane: npt.NDArray[np.float64],
                torsion: npt.NDArray[np.float64], mu: float) -> npt.NDArray[np.float64]:
    """(..., n + 3) the right-hand sides of :func:`_layout_solver` for loads (..., n), in_plane (..., 2),
    torsion (...) on the layout xy (n, 2)."""
    size = 1.0 + float(np.abs(xy).max())
    return np.concatenate([-mu * loads, in_plane, (torsion / size)[..., None]], axis=-1)


def _solved(solver: Any) -> npt.NDArray[np.float64] | None:
    """The solution (Δp, λ) of a ``highspy.Highs`` just run, or None unless it is optimal."""
    import highspy

    if solver.getModelStatus() != highspy.HighsModelStatus.kOptimal:
        return None
    return np.asarray(solver.getSolution().col_value, dtype=float)


class _LayoutSolvers:
    """One warm ``highspy.Highs`` per layout (:func:`_layout_solver`), for :func:`_friction_lp`'s
    problems whose layout (xy, capacity) has been solved before with another load: the matrix is
    the same, so only the right-hand side and Δp's bound change and HiGHS starts from the last
    optimal basis of that layout."""

    def __init__(self, mu: float) -> None:
        self.mu = mu
        self.solvers: dict[int, Any] = {}

    def solve(self, layout: int, xy: npt.NDArray[np.float64], capacity: npt.NDArray[np.float64],
              loads: npt.NDArray[np.float64], floor_mbar: float, in_plane: npt.NDArray[np.float64],
              torsion: float) -> npt.NDArray[np.float64] | None:
        """(Δp, λ) of the problem, or None when HiGHS finds no optimum; ``layout`` names (xy, capacity)."""
        rhs = _layout_rhs(xy, loads, in_plane, np.asarray(torsion), self.mu)
        solver = self.solvers.get(layout)
        if solver is None:
            solver = self.solvers[layout] = _layout_solver(xy, capacity, self.mu, rhs, floor_mbar)
        else:
            n = xy.shape[0]
            lower = np.concatenate([np.full(n, -np.inf), rhs[n:]])
            solver.changeRowsBounds(n + 3, np.arange(n + 3, dtype=np.int32), lower, rhs)
            solver.changeColsBounds(1, np.zeros(1, dtype=np.int32), np.full(1, floor_mbar), np.full(1, np.inf))
        solver.run()
        return _solved(solver)


def _directions_lp(xy: npt.NDArray[np.float64], capacity: npt.NDArray[np.float64], loads: npt.NDArray[np.float64],
                   floor: npt.NDArray[np.float64], in_plane: npt.NDArray[np.float64], torsion: npt.NDArray[np.float64],
                   mu: float, friction_out: npt.NDArray[np.float64]) -> npt.NDArray[np.float64] | None:
    """:func:`_friction_lp` for K loads on one layout: (K,) Δp, and each load's T_i in
    ``friction_out`` (K, n, 2); None when HiGHS does not solve one of them.

    xy (n, 2), capacity (n,); loads (K, n), floor (K,), in_plane (K, 2), torsion (K,). The K
    problems share the LP's matrix (the layout's columns and rows); only the right-hand sides (the
    shares s_i, the in-plane force and the torsion) and Δp's lower bound change from one to the
    next. So one HiGHS instance (:func:`_layout_solver`) holds the model and solves them one after
    another, each warm-started from the previous one's optimal basis: a few simplex iterations
    each, where the block-diagonal LP of all K (:func:`_block_lp`) solves K × (1 + 16n) columns
    from scratch (docs/benchmarks.md § Holding under a general load: 12 cups × 16 directions)."""
    n = xy.shape[0]
    solvers = _LayoutSolvers(mu)                       # one layout: one model, re-solved per load
    values = np.empty(loads.shape[0])
    for k in range(loads.shape[0]):
        x = solvers.solve(0, xy, capacity, loads[k], float(floor[k]), in_plane[k], float(torsion[k]))
        if x is None:
            return None
        values[k] = max(float(x[0]), float(floor[k]))
        friction_out[k] = x[1:].reshape(n, POLYGON_SIDES) @ _VERTICES
    return values


def _block_lp(xy: npt.NDArray[np.float64], capacity: npt.NDArray[np.float64], loads: npt.NDArray[np.float64],
              floor: npt.NDArray[np.float64], in_plane: npt.NDArray[np.float64], torsion: npt.NDArray[np.float64],
              mu: float, friction_out: npt.NDArray[np.float64] | None = None) -> npt.NDArray[np.float64] | None:
    """:func:`_friction_lp` for B independent problems at once, as one block-diagonal LP (their
    Δp summed is minimal exactly when each is). xy (B, n, 2), capacity / loads (B, n), floor (B,),
    in_plane (B, 2), torsion (B,). Returns (B,) Δp, or None when HiGHS does not solve it; with
    ``friction_out`` (B, n, 2) also each problem's T_i there."""
    from scipy import sparse

    b, n = capacity.shape
    cols = 1 + POLYGON_SIDES * n
    offset = np.arange(b) * cols                                    # (B,) each block's Δp column
    size = 1.0 + np.abs(xy).max(axis=(1, 2))                        # (B,)
    # inequalities: row (block, cup) = −μ c_i Δp + Σ_k λ_ik ≤ −μ s_i
    row = np.arange(b * n).reshape(b, n)
    lam = offset[:, None, None] + 1 + POLYGON_SIDES * np.arange(n)[None, :, None] + np.arange(POLYGON_SIDES)
    ub = sparse.csr_matrix((np.concatenate([(-mu * capacity).ravel(), np.ones(lam.size)]),
                            (np.concatenate([row.ravel(), np.repeat(row.ravel(), POLYGON_SIDES)]),
                             np.concatenate([np.repeat(offset, n), lam.ravel()]))), shape=(b * n, b * cols))
    # equalities: ΣT_x, ΣT_y, Σ p × T / size per block
    cross = (xy[:, :, 0, None] * _VERTICES[None, None, :, 1] - xy[:, :, 1, None] * _VERTICES[None, None, :, 0])
    values = np.concatenate([np.broadcast_to(_VERTICES[:, 0], lam.shape).ravel(),
                             np.broadcast_to(_VERTICES[:, 1], lam.shape).ravel(),
                             (cross / size[:, None, None]).ravel()])
    eq_rows = np.concatenate([np.repeat(3 * np.arange(b) + r, n * POLYGON_SIDES) for r in range(3)])
    eq = sparse.csr_matrix((values, (eq_rows, np.tile(lam.ravel(), 3))), shape=(3 * b, b * cols))
    b_eq = np.column_stack([in_plane, torsion / size]).ravel()
    cost = np.zeros(b * cols)
    cost[offset] = 1.0
    bounds = np.zeros((b * cols, 2))
    bounds[:, 1] = np.inf
    bounds[offset, 0] = floor
    result = linprog(cost, A_ub=ub, b_ub=(-mu * loads).ravel(), A_eq=eq, b_eq=b_eq, bounds=bounds, method="highs",
                     options=_HIGHS_OPTIONS)
    if result.status != 0:
        return None
    x = np.asarray(result.x, dtype=float)
    if friction_out is not None:        # (B, n, 2) the T_i of each problem's solution
        friction_out[...] = x[lam] @ _VERTICES
    solved: npt.NDArray[np.float64] = np.maximum(x[offset], floor)
    return solved


def _standard_form(xy: npt.NDArray[np.float64], capacity: npt.NDArray[np.float64], loads: npt.NDArray[np.float64],
                   floor: npt.NDArray[np.float64], in_plane: npt.NDArray[np.float64],
                   torsion: npt.NDArray[np.float64], mu: float
                   ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """:func:`_friction_lp` of S problems in standard form A x = b, x ≥ 0, min x_0, with
    x = (Δp − floor, λ (16n), slack (n)); rows: n friction rows, then ΣT_x, ΣT_y, torsion / size.
    xy (S, n, 2), capacity / loads (S, n), floor (S,), in_plane (S, 2), torsion (S,).
    Returns A (S, n + 3, 1 + 17n), b (S, n + 3); A depends on the layout only, b on the load."""
    return _standard_matrix(xy, capacity, mu), _standard_rhs(xy, capacity, loads, floor, in_plane, torsion, mu)


def _standard_matrix(xy: npt.NDArray[np.float64], capacity: npt.NDArray[np.float64], mu: float
                     ) -> npt.NDArray[np.float64]:
    """A (S, n + 3, 1 + 17n) of :func:`_standard_form`: the layouts' part (xy (S, n, 2), capacity (S, n))."""
    count, n = capacity.shape
    size = 1.0 + np.abs(xy).max(axis=(1, 2))
    a = np.zeros((count, n + 3, 1 + 17 * n))
    rows = np.arange(n)
    a[:, rows, 0] = -mu * capacity
    a[:, :n, 1:1 + POLYGON_SIDES * n] = np.repeat(np.eye(n), POLYGON_SIDES, axis=1)[None]
    a[:, rows, 1 + POLYGON_SIDES * n + rows] = 1.0
    a[:, n, 1:1 + POLYGON_SIDES * n] = np.tile(_VERTICES[:, 0], n)
    a[:, n + 1, 1:1 + POLYGON_SIDES * n] = np.tile(_VERTICES[:, 1], n)
    cross = xy[:, :, 0, None] * _VERTICES[None, None, :, 1] - xy[:, :, 1, None] * _VERTICES[None, None, :, 0]
    a[:, n + 2, 1:1 + POLYGON_SIDES * n] = cross.reshape(count, -1) / size[:, None]
    return a


def _standard_rhs(xy: npt.NDArray[np.float64], capacity: npt.NDArray[np.float64], loads: npt.NDArray[np.float64],
                  floor: npt.NDArray[np.float64], in_plane: npt.NDArray[np.float64],
                  torsion: npt.NDArray[np.float64], mu: float) -> npt.NDArray[np.float64]:
    """b (S, n + 3) of :func:`_standard_form`: the loads' part."""
    count, n = capacity.shape
    size = 1.0 + np.abs(xy).max(axis=(1, 2))
    b = np.empty((count, n + 3))
    b[:, :n] = -mu * loads + mu * capacity * floor[:, None]
    b[:, n] = in_plane[:, 0]
    b[:, n + 1] = in_plane[:, 1]
    b[:, n + 2] = torsion / size
    return b


def _template_basis(a: npt.NDArray[np.float64], x: npt.NDArray[np.float64]) -> npt.NDArray[np.int64] | None:
    """The columns of an optimal basis at the solution x of one standard-form LP (A (m, N)):
    the positive variables, completed by zero ones (slacks first) to a nonsingular m × m basis.
    None when x is not a basic solution."""
    m = a.shape[0]
    scale = 1.0 + float(np.abs(x).max())
    basic: list[int] = [int(j) for j in np.flatnonzero(x > 1e-9 * scale)]
    if len(basic) > m or np.linalg.matrix_rank(a[:, basic]) < len(basic):
        return None
    slack_first = list(range(a.shape[1] - 1, -1, -1))
    for j in slack_first:
        if len(basic) == m:
            break
        if j not in basic and np.linalg.matrix_rank(a[:, basic + [j]]) == len(basic) + 1:
            basic.append(j)
    return np.array(sorted(basic)) if len(basic) == m else None


def _certified(a: npt.NDArray[np.float64], b: npt.NDArray[np.float64], basis: npt.NDArray[np.int64]
               ) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.float64]]:
    """For S standard-form LPs (A (S, m, N), b (S, m), min x_0) and one basis: whether that basis is
    optimal for each (primal x_B ≥ 0 and reduced costs c − Aᵀy ≥ 0, to 10⁻⁹ of the data's size; the
    simplex method's optimality conditions, so the value is the LP's optimum), and x_0 there."""
    count, m, cols = a.shape
    bm = a[:, :, basis]                                                    # (S, m, m)
    cost = np.zeros(cols)
    cost[0] = 1.0
    with np.errstate(all="ignore"):
        try:
            x_b = np.linalg.solve(bm, b[..., None])[..., 0]                # (S, m)
            y = np.linalg.solve(np.transpose(bm, (0, 2, 1)), np.broadcast_to(cost[basis], (count, m))[..., None])[..., 0]
        except np.linalg.LinAlgError:
            return np.zeros(count, dtype=bool), np.zeros(count)
        a_y = np.einsum("smn,sm->sn", a, y)                                # (S, N) Aᵀy
        reduced = cost[None, :] - a_y
        residual = np.abs(np.einsum("smk,sk->sm", bm, x_b) - b).max(axis=1)
    scale_x = 1.0 + np.abs(b).max(axis=1) + np.abs(x_b).max(axis=1)
    scale_d = 1.0 + np.abs(a_y).max(axis=1)
    ok = (np.all(np.isfinite(x_b), axis=1) & np.all(np.isfinite(reduced), axis=1)
          & (x_b.min(axis=1) >= -1e-9 * scale_x) & (reduced.min(axis=1) >= -1e-9 * scale_d)
          & (residual <= 1e-9 * scale_x))
    value = np.zeros(count)
    where = np.flatnonzero(basis == 0)
    if where.size:
        value = np.maximum(x_b[:, int(where[0])], 0.0)
    return ok, value


def _many_friction_lp(xy: npt.NDArray[np.float64], capacity: npt.NDArray[np.float64],
                      loads: npt.NDArray[np.float64], floor: npt.NDArray[np.float64],
                      in_plane: npt.NDArray[np.float64], torsion: npt.NDArray[np.float64],
                      mu: float, layout_of: npt.NDArray[np.int64] | None = None) -> npt.NDArray[np.float64]:
    """(S,) :func:`_friction_lp`'s Δp for S problems (layouts and loads; ``inf`` where HiGHS finds
    none). xy (S, n, 2), capacity / loads (S, n), floor (S,), in_plane (S, 2), torsion (S,);
    layout_of (S,) int: which problems share a layout (xy and capacity), so that their solves share
    one warm HiGHS model (:class:`_LayoutSolvers`); default every problem its own.

    Perturbed layouts are small changes of one another and the 16 directions of a lateral load
    change only the right-hand side, so the optimal basis of one problem (solved by HiGHS) is often
    optimal for others: it is checked for each (:func:`_certified`, the simplex method's optimality
    conditions, so a certified value is that problem's LP optimum). Per load (the problems with one
    right-hand side of in-plane force and torsion): the basis of a problem not certified is tried
    next, up to ``_TEMPLATES`` solved problems; those left, and loads of one problem (the 16
    directions of one layout have 16 optimal bases), are solved in block-diagonal LPs of 32
    (:func:`_block_lp`, the size HiGHS is fastest at per problem here)."""
    count, n = capacity.shape
    out = np.full(count, np.nan)
    layouts = np.arange(count) if layout_of is None else np.asarray(layout_of)
    solvers = _LayoutSolvers(mu)

    # A depends on the layout only: once per distinct layout (the loads of one layout, e.g. the 16
    # directions, share it), b per problem. Callers pass at most _LAYOUT_CHUNK layouts at a time.
    distinct, layout_index = np.unique(layouts, return_inverse=True)
    first = np.zeros(distinct.size, dtype=np.intp)
    first[layout_index[::-1]] = np.arange(count)[::-1]                  # a problem of each layout
    matrices = _standard_matrix(xy[first], capacity[first], mu)          # (L, n + 3, 1 + 17n)

    def form(rows: npt.NDArray[np.int64]) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        return matrices[layout_index[rows]], _standard_rhs(xy[rows], capacity[rows], loads[rows], floor[rows],
                                                           in_plane[rows], torsion[rows], mu)

    _, group_of = np.unique(np.column_stack([in_plane, torsion]), axis=0, return_inverse=True)
    left: list[npt.NDArray[np.int64]] = []
    for group in range(int(group_of.max()) + 1):
        pending = np.flatnonzero(group_of.ravel() == group)
        for _ in range(_TEMPLATES):
            if pending.size <= 1:         # one problem alone is solved with the others left, in one LP
                break
            template = int(pending[0])
            x = solvers.solve(int(layouts[template]), xy[template], capacity[template], loads[template],
                              float(floor[template]), in_plane[template], float(torsion[template]))
            pending = pending[1:]
            if x is None:
                out[template] = np.inf
                continue
            out[template] = max(float(x[0]), float(floor[template]))
            a_t, b_t = form(np.array([template]))
            structural = np.concatenate([[x[0] - floor[template]], x[1:]])
            full = np.concatenate([structural, b_t[0, :n] - a_t[0, :n, :1 + POLYGON_SIDES * n] @ structural])
            basis = _template_basis(a_t[0], full)
            if basis is None:
                continue
            certified = np.zeros(pending.size, dtype=bool)
            for start in range(0, pending.size, 256):         # bounded memory: 256 problems' A at a time
                chunk = pending[start:start + 256]
                ok, value = _certified(*form(chunk), basis)
                out[chunk[ok]] = floor[chunk[ok]] + value[ok]
                certified[start:start + 256] = ok
            pending = pending[~certified]
        left.append(pending)
    pending = np.concatenate(left) if left else np.zeros(0, dtype=np.int64)
    for start in range(0, pending.size, 32):
        chunk = pending[start:start + 32]
        solved = _block_lp(xy[chunk], capacity[chunk], loads[chunk], floor[chunk], in_plane[chunk], torsion[chunk],
                           mu)
        if solved is None:          # one at a time, so a problem HiGHS cannot solve is that one's inf
            solved = np.array([np.inf if (r := _friction_lp(xy[s], capacity[s], loads[s], float(floor[s]),
                                                             in_plane[s], float(torsion[s]), mu)) is None else r[0]
                               for s in chunk])
        out[chunk] = solved
    return out


def layouts_required_vacuum_mbar(positions_mm: npt.ArrayLike, area_mm2: npt.ArrayLike, ngoi: npt.ArrayLike,
                                 wrenches: Sequence[Wrench], *, safety_falling_off: float, safety_sliding: float,
                                 friction_coefficient: float) -> npt.NDArray[np.float64]:
    """(S,) the worst-load Δp_req (mbar) of S layouts of the same cups (the perturbed placements of
    docs/model.md §6.9), as :func:`cup_holding_worst` gives it for each; ``inf`` where a layout holds
    at no vacuum or a cup of it holds nothing (nGOI 0: it left the graspable surface).

    positions_mm : (S, n, 2) mm; area_mm2 : scalar or (n,); ngoi : (S, n) or (n,).
    Every (load, layout) pair is solved exactly, as :func:`cup_holding_worst` does for one layout:
    :func:`_many_friction_lp` over all pairs at once (one load's layouts mostly share a basis).
    """
    xy = np.asarray(positions_mm, dtype=float)
    if xy.ndim != 3 or xy.shape[2] != 2 or xy.shape[0] == 0 or xy.shape[1] == 0 or not np.all(np.isfinite(xy)):
        raise InvalidInput("layouts must be a finite (S, n, 2) array",
                           errors=[{"field": "positions_mm", "value": list(xy.shape), "problem": "finite (S, n, 2)"}])
    _safeties(safety_falling_off, safety_sliding, friction_coefficient)
    count, n = xy.shape[:2]
    area, _ = _cup_arrays(area_mm2, 1.0, n)
    g = np.broadcast_to(np.asarray(ngoi, dtype=float), (count, n))
    if count > _LAYOUT_CHUNK:           # bounded memory: K·chunk problems' arrays at a time
        return np.concatenate([layouts_required_vacuum_mbar(
            xy[i:i + _LAYOUT_CHUNK], area, g[i:i + _LAYOUT_CHUNK], wrenches, safety_falling_off=safety_falling_off,
            safety_sliding=safety_sliding, friction_coefficient=friction_coefficient)
            for i in range(0, count, _LAYOUT_CHUNK)])
    usable = np.all(g > 0, axis=1)
    capacity = np.where(g > 0, g, 1.0) * area * MBAR_MM2_TO_N                  # (S, n)
    k_count = len(wrenches)
    prepared = _prepare(xy, area, capacity, wrenches, safety_falling_off, safety_sliding)
    loads, floor = prepared.loads, prepared.floor
    in_plane, torsion = prepared.in_plane, prepared.torsion
    tilted = ((prepared.unbalanced > 0) | (prepared.twist > 0)).any(axis=0)      # (S,)
    active = usable & ~tilted
    values = np.array(floor, dtype=float)                                        # (K, S)
    friction = ~((in_plane == 0.0).all(axis=1) & (torsion == 0.0))                 # (K,) loads that need T
    ks, ss = np.nonzero(friction[:, None] & active[None, :])
    if ks.size:
        # the problems of one load together: they share a basis most often
        values[ks, ss] = _many_friction_lp(xy[ss], capacity[ss], loads[ks, ss], floor[ks, ss], in_plane[ks],
                                           torsion[ks], friction_coefficient, layout_of=ss)
    best = values.max(axis=0) if k_count else np.full(count, np.inf)
    return np.where(active, best, np.inf)


# --------------------------------------------------------------------------------------------
# Jaws
# --------------------------------------------------------------------------------------------

def jaw_gripping_force_n(resultant_force_n: float, *, safety_factor: float, friction_coefficient: float,
                         jaw_angle_deg: float) -> float:
    """Seed 000 Eq. 2: ``F_G = S·F_res / (2·(μ cos α − sin α))``, N, for two jaws whose gripping
    planes make the angle α (0 = parallel). ``inf`` when μ cos α ≤ sin α: friction cannot hold the
    part however hard the jaws press (the answer says so; it is not an input error)."""
    alpha = math.radians(float(jaw_angle_deg))
    denominator = 2.0 * (friction_coefficient * math.cos(alpha) - math.sin(alpha))
    if denominator <= 0.0:
        return math.inf
    return float(safety_factor) * float(resultant_force_n) / denominator


def tangent_basis(normal: npt.ArrayLike) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """docs/model.md §11: t1 = unit(e × n), e the grip-frame axis least aligned with the unit
    normal n (the first such of x, y, z), t2 = n × t1."""
    n = np.asarray(normal, dtype=float)
    axis = np.zeros(3)
    axis[int(np.argmin(np.abs(n)))] = 1.0          # argmin returns the first of equal values
    t1 = np.cross(axis, n)
    t1 /= np.linalg.norm(t1)
    return t1, np.cross(n, t1)


@dataclass(frozen=True)
class ContactAnswer:
    """The least actuator force holding a wrench through given contacts (docs/model.md §11).

    gripping_force_n : F_G, every contact's normal force, N (inf: no F_G holds, see ``infeasible``)
    contact_force_n : (m, 3) f_i = F_G·n_i + t_i, N (NaN when infeasible)
    friction_utilisation : (m,) |t_i| in its 16-gon's gauge over μ_i·F_G (1: at the limit)
    binding_contact : the contact with the highest utilisation (None when infeasible or F_G = 0)
    """

    gripping_force_n: float
    contact_force_n: npt.NDArray[np.float64]
    friction_utilisation: npt.NDArray[np.float64]
    binding_contact: int | None
    infeasible: str | None


def contact_forces(positions_mm: npt.ArrayLike, normals: npt.ArrayLike, friction_coefficients: npt.ArrayLike,
                   wrench: Wrench, *, safety_factor: float) -> ContactAnswer:
    """min F_G s.t. Σ f_i = S·F_c, Σ p_i × f_i = S·M_c (G·f = S·w, G the grasp matrix of seed 003),
    f_i = F_G·n_i + Σ_k λ_ik (cos θ_k t1_i + sin θ_k t2_i), λ ≥ 0, Σ_k λ_ik ≤ μ_i·F_G.

    positions_mm : (m, 3) contact points in the grip frame; normals : (m, 3) inward (into the
    part), normalised here; friction_coefficients : (m,) or scalar μ_i ≥ 0; wrench : the load
    (:func:`load_wrench`); safety_factor : S on the whole wrench.
    """
    p = np.asarray(positions_mm, dtype=float)
    nrm = np.asarray(normals, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] == 0 or nrm.shape != p.shape:
        raise InvalidInput("contacts need a position and a normal each, (m, 3)",
                           errors=[{"field": "contacts", "value": list(p.shape), "problem": "(m, 3) and (m, 3)"}])
    length = np.linalg.norm(nrm, axis=1)
    if not np.all(np.isfinite(p)) or not np.all(np.isfinite(length)) or np.any(length <= 1e-12):
        bad = int(np.flatnonzero(~np.isfinite(length) | (length <= 1e-12))[0]) if np.any(
            ~np.isfinite(length) | (length <= 1e-12)) else 0
        raise InvalidInput("contact positions must be finite and normals non-zero",
                           errors=[{"field": f"contacts.{bad}.normal", "problem": "finite, non-zero"}])
    nrm = nrm / length[:, None]
    mu = np.broadcast_to(np.asarray(friction_coefficients, dtype=float), (p.shape[0],))
    if not np.all(np.isfinite(mu)) or np.any(mu < 0):
        raise InvalidInput("friction coefficients must be finite and ≥ 0",
                           errors=[{"field": "friction_coefficient", "limit": {"ge": 0}}])
    m = p.shape[0]
    size = 1.0 + float(np.abs(p).max())
    # columns: F_G, then λ_ik; generators of contact i: its 16 tangent directions
    generators = np.empty((m, POLYGON_SIDES, 3))
    for i in range(m):
        t1, t2 = tangent_basis(nrm[i])
        generators[i] = _VERTICES[:, :1] * t1 + _VERTICES[:, 1:] * t2
    cols = 1 + m * POLYGON_SIDES
    a_eq = np.zeros((6, cols))
    a_eq[:3, 0] = nrm.sum(axis=0)
    a_eq[3:, 0] = np.cross(p, nrm).sum(axis=0) / size
    a_eq[:3, 1:] = generators.reshape(-1, 3).T
    a_eq[3:, 1:] = np.cross(np.repeat(p, POLYGON_SIDES, axis=0), generators.reshape(-1, 3)).T / size
    b_eq = safety_factor * np.concatenate([wrench.force_n, wrench.moment_nmm / size])
    a_ub = np.zeros((m, cols))
    a_ub[:, 0] = -mu
    for i in range(m):
        a_ub[i, 1 + POLYGON_SIDES * i: 1 + POLYGON_SIDES * (i + 1)] = 1.0
    cost = np.zeros(cols)
    cost[0] = 1.0
    bounds = np.zeros((cols, 2))
    bounds[:, 1] = np.inf
    result = linprog(cost, A_ub=a_ub, b_ub=np.zeros(m), A_eq=a_eq, b_eq=b_eq, bounds=bounds, method="highs",
                     options=_HIGHS_OPTIONS)
    if result.status != 0:
        return ContactAnswer(math.inf, np.full((m, 3), np.nan), np.full(m, np.nan), None,
                             "no gripping force holds this load through these contacts: their normals and friction "
                             "cones cannot balance its force and moment")
    grip = float(result.x[0])
    weights = result.x[1:].reshape(m, POLYGON_SIDES)
    tangential = np.einsum("ik,ikj->ij", weights, generators)          # (m, 3)
    forces = grip * nrm + tangential
    utilisation = np.zeros(m)
    for i in range(m):
        t1, t2 = tangent_basis(nrm[i])
        local = np.array([tangential[i] @ t1, tangential[i] @ t2])
        gauge = float(np.max(_FACET_NORMALS @ local)) / POLYGON_INRADIUS        # 16-gon gauge of t_i
        limit = mu[i] * grip
        utilisation[i] = 0.0 if gauge <= 0 else (gauge / limit if limit > 0 else math.inf)
    binding = int(np.argmax(utilisation)) if grip > 0 and utilisation.max() > 0 else None
    return ContactAnswer(grip, forces, np.minimum(utilisation, 1.0) if grip > 0 else utilisation, binding, None)

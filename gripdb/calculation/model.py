"""One calculation: a configuration resolved to numbers, what it must hold, the grid, the choice.

The calculators (``/v1/calculations``) and the dimensioning jobs both go through these functions,
so a configuration gives the same numbers whichever way it is asked (``tests/test_calculation.py``).
The steps (docs/model.md §1–§5):

1. :class:`Configuration` — the cups (area, nGOI, positions in the grip plane), the dead volume
   V (§2) and the system leak rate L_sys (§3); :class:`Ejector` — S, C_EJ and the maximum vacuum.
2. :func:`requirement` — what one configuration must hold under a :class:`HoldingTask`: the load
   share and Δp_req (§1), in reference mode Δp_ref / k, ``inf`` where the layout tilts.
3. :func:`evaluate` — the (Δp, Δp_min) grid of Eqs. 4–10 for every (configuration, ejector) row.
4. :func:`choose` — the least-air feasible cell among the candidates, the reference's own best
   cell and the savings (§5).

Everything here works on numbers; looking rows up in the database is
:mod:`gripdb.calculation.calculators`' (the calculators) or the job snapshot's (the jobs) business.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np

from gripdb.calculation.loads import LoadReading
from gripdb.core import grip_forces, holding, pneumatics
from gripdb.core.grip_forces import CupHolding
from gripdb.core.holding import LoadShare
from gripdb.core.pneumatics import CycleGrid, GridChoice
from gripdb.core.operation import AnnualFigures, Operation, annual_figures, savings_per_year
from gripdb.core.pneumatics import hoses as hose_model
from gripdb.core.pneumatics.curve import EjectorCurve
from gripdb.core.pneumatics.hoses import Hoses
from gripdb.errors import InvalidInput, invalid

Mode = Literal["reference", "load"]
Distribution = Literal["sum", "rigid"]


@dataclass(frozen=True)
class Ejector:
    """An ejector as the cycle sees it (docs/model.md §4, §8): suction flow S and consumption C_EJ
    (l/min), maximum vacuum (mbar, None = no limit); ``id`` and ``name`` when it is a table row.

    curve : its characteristic (§8.1), or None for the constant model of §4 (S with k_ev). With a
    curve, S is the data sheet's nominal value, not used, and the maximum is the curve's last point.
    switching_time_s t_sw, min_hysteresis_mbar h_min, max_switching_hz f_max: the valve rules of
    §8.4 (0, 0 and None: off).
    """

    suction_flow_l_min: float | None
    air_consumption_l_min: float
    max_vacuum_mbar: float | None
    id: int | None = None
    name: str | None = None
    curve: EjectorCurve | None = None
    switching_time_s: float = 0.0
    min_hysteresis_mbar: float = 0.0
    max_switching_hz: float | None = None

    @property
    def model(self) -> Literal["curve", "constant"]:
        """Which ejector model the cycle uses (§8.1)."""
        return "constant" if self.curve is None else "curve"

    @property
    def effective_max_vacuum_mbar(self) -> float:
        """The maximum vacuum the cycle uses: the curve's last point, else the given maximum (inf: none)."""
        given = math.inf if self.max_vacuum_mbar is None else float(self.max_vacuum_mbar)
        return given if self.curve is None else min(given, self.curve.max_vacuum_mbar)

    def describe(self) -> dict[str, Any]:
        """The ejector's numbers as the answers show them (curve as points, Nl/min at mbar)."""
        return {"ejector_id": self.id, "ejector_name": self.name, "ejector_model": self.model,
                "suction_flow_l_min": self.suction_flow_l_min, "air_consumption_l_min": self.air_consumption_l_min,
                "max_vacuum_mbar": finite("max_vacuum_mbar", self.effective_max_vacuum_mbar)
                if math.isfinite(self.effective_max_vacuum_mbar) else None,
                "switching_time_s": self.switching_time_s, "min_hysteresis_mbar": self.min_hysteresis_mbar,
                "max_switching_hz": self.max_switching_hz}


def ejector_from_values(values: dict[str, Any]) -> Ejector:
    """An :class:`Ejector` from a table row's or a job snapshot's values: ``suction_flow_l_min``,
    ``air_consumption_l_min``, ``max_vacuum_mbar``, optional ``id``, ``name``, ``curve``
    ([[vacuum_mbar, suction_flow_nl_min], …] or None) and the valve fields (None = rule off)."""
    points = values.get("curve")
    curve = None
    if points:
        curve = EjectorCurve(np.array([p[0] for p in points], dtype=float), np.array([p[1] for p in points], dtype=float))
    return Ejector(suction_flow_l_min=values.get("suction_flow_l_min"),
                   air_consumption_l_min=float(values["air_consumption_l_min"]),
                   max_vacuum_mbar=values.get("max_vacuum_mbar"), id=values.get("id"), name=values.get("name"),
                   curve=curve, switching_time_s=float(values.get("switching_time_s") or 0.0),
                   min_hysteresis_mbar=float(values.get("min_hysteresis_mbar") or 0.0),
                   max_switching_hz=values.get("max_switching_hz") or None)


@dataclass(frozen=True)
class Configuration:
    """A configuration resolved to numbers.

    areas_mm2 : (n,) effective cup areas, mm²;  ngoi : (n,) nGOI per cup
    positions_mm : (n, 2) cup centres in the grip plane, mm, or None (positions unknown)
    dead_volume_cm3 : V (§2);  system_leak_rate_mbar_s : L_sys scaled to V (§3)
    hoses : each cup's hose to the distributor (§9), whose resistance the cycle then counts, or
    None (no resistance: the paper's model); their volume is in V either way
    hose_inner_diameter_mm : the hoses' size when it is a dimension of the configuration (§9.3)
    """

    areas_mm2: np.ndarray
    ngoi: np.ndarray
    positions_mm: np.ndarray | None
    dead_volume_cm3: float
    system_leak_rate_mbar_s: float
    hoses: Hoses | None = None
    hose_inner_diameter_mm: float | None = None

    @property
    def leak_throughput_ncm3_s(self) -> float:
        """q = L_sys·V/p_n, the leaks' air flow (docs/model.md §8.2), Ncm³/s."""
        return float(self.system_leak_rate_mbar_s * self.dead_volume_cm3 / pneumatics.NORMAL_PRESSURE_MBAR)

    @property
    def cup_count(self) -> int:
        return int(self.areas_mm2.size)


@dataclass(frozen=True)
class HoldingTask:
    """What must be held (docs/model.md §1).

    mode : ``reference`` (the reference configuration holds the part at Δp_ref) or ``load``
    required_force_n : F_req, N (reference mode: Δp_ref · Σ_ref nGOI·A0)
    reference : the reference configuration (reference mode), else None
    reference_target_mbar : Δp_ref (reference mode), else None
    distribution : the caller's choice, or None for :func:`default_distribution`'s
    load_point_mm : (2,) the centre of mass projected into the grip plane, mm
    load : the load read for docs/model.md §11 (load mode); with the rigid distribution the
           requirement is then §11's (falling off and slipping), else §1's rigid rule on F_req
    center_of_mass_mm : (3,) where the load acts, its z = −h below the grip plane, mm
    """

    mode: Mode
    required_force_n: float
    reference: Configuration | None = None
    reference_target_mbar: float | None = None
    distribution: Distribution | None = None
    load_point_mm: tuple[float, float] = (0.0, 0.0)
    load: LoadReading | None = None
    center_of_mass_mm: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Requirement:
    """What one configuration must hold: its load share, the rule that shared it, the oversizing
    factor k (whenever a reference is known, else None) and Δp_req, mbar (the force balance's,
    also where the layout tilts). ``robust_minimum_mbar``: the perturbed layouts' Δp_req at the
    request's ``min_robustness`` quantile (:func:`robust_requirement`, docs/model.md §6.9; ``inf``
    when too few of them hold at any vacuum), None when the nominal layout alone is judged."""

    share: LoadShare
    distribution: Distribution
    oversizing_factor: float | None
    required_minimum_mbar: float
    robust_minimum_mbar: float | None = None
    holding: CupHolding | None = None
    direction_deg: float | None = None

    @property
    def tilts(self) -> bool:
        """No vacuum holds the nominal layout: it tilts (§1) or, by §11, turns or tilts."""
        return self.share.tilts or (self.holding is not None and self.holding.infeasible is not None)

    def describe_holding(self) -> dict[str, Any]:
        """What binds (docs/model.md §11) as the answers show it: ``binding`` (falling_off,
        slipping, nothing_to_hold; None where nothing holds or the rule is §1's), ``binding_cup``,
        ``worst_direction_deg`` (where a lateral direction was searched) and ``holding_model``."""
        answer = self.holding
        if answer is None:
            return {"holding_model": "section_1", "binding": None, "binding_cup": None, "worst_direction_deg": None,
                    "falling_off_vacuum_mbar": None, "infeasible": None}
        return {"holding_model": "section_11", "binding": answer.binding, "binding_cup": answer.binding_cup,
                "worst_direction_deg": self.direction_deg,
                "falling_off_vacuum_mbar": finite_or_none(answer.falling_off_vacuum_mbar),
                "infeasible": answer.infeasible}

    @property
    def grid_minimum_mbar(self) -> float:
        """Δp_req as the grid uses it: a layout that tilts holds at no Δp_min, so every cell of it
        is ``below_required_minimum``; with a robust requirement, the larger of the nominal and
        the robust Δp_req (the nominal layout must hold as well)."""
        if self.tilts:
            return math.inf
        if self.robust_minimum_mbar is None:
            return self.required_minimum_mbar
        return max(self.required_minimum_mbar, self.robust_minimum_mbar)


def default_distribution(mode: Mode, explicit: Distribution | None, has_positions: bool) -> Distribution:
    """The load distribution of docs/model.md §1: the caller's, else ``sum`` in reference mode
    and wherever positions are unknown, else ``rigid``."""
    if explicit is not None:
        return explicit
    return "rigid" if mode == "load" and has_positions else "sum"


def reference_task(reference: Configuration, target_mbar: float, *, distribution: Distribution | None = None,
                   load_point_mm: tuple[float, float] = (0.0, 0.0)) -> HoldingTask:
    """Reference mode: F_req = Δp_ref · Σ_ref nGOI·A0. A reference whose force under- or overflows
    is the reference's fault, and named so."""
    force = holding.reference_required_force_n(target_mbar, reference.ngoi, reference.areas_mm2)
    if not (math.isfinite(force) and force > 0):
        raise invalid("reference.configuration", f"the reference holds {force!r} N at {target_mbar:g} mbar: its "
                      "cups' nGOI·area is too small or too large", value=force,
                      problem="reference force not positive and finite")
    return HoldingTask(mode="reference", required_force_n=force, reference=reference,
                       reference_target_mbar=float(target_mbar), distribution=distribution,
                       load_point_mm=load_point_mm)


def requirement(config: Configuration, task: HoldingTask) -> Requirement:
    """Δp_req of ``config`` under ``task`` (docs/model.md §1).

    The force F_req is shared by the distribution (:func:`default_distribution`); in reference
    mode with the sum rule Δp_req = Δp_ref / k directly, k = Σ nGOI·A / Σ_ref nGOI·A0 (the round
    trip through F_req gave 600.0000000000001 mbar for a copy of a 600 mbar reference, whose own
    (Δp, 600) cells then failed as below the required minimum).
    """
    distribution = default_distribution(task.mode, task.distribution, config.positions_mm is not None)
    if distribution == "rigid" and config.positions_mm is None:
        raise invalid("positions_mm", "the rigid distribution needs the cup positions", problem="missing")
    if task.mode == "load" and distribution == "rigid" and task.load is not None:
        return section_11_requirement(config, task, task.load)
    share = holding.load_share(task.required_force_n, config.areas_mm2, config.ngoi, distribution=distribution,
                               positions_mm=config.positions_mm if distribution == "rigid" else None,
                               load_point_mm=task.load_point_mm)
    k = None
    required = share.required_vacuum_mbar
    if task.reference is not None:
        k = holding.oversizing_factor(config.ngoi, config.areas_mm2, task.reference.ngoi, task.reference.areas_mm2)
        if task.mode == "reference" and distribution == "sum":
            required = float(holding.reference_required_vacuum_mbar(task.reference_target_mbar, k))
    return Requirement(share=share, distribution=distribution, oversizing_factor=k,
                       required_minimum_mbar=float(required))


def section_11_requirement(config: Configuration, task: HoldingTask, load: LoadReading) -> Requirement:
    """Δp_req by docs/model.md §11: the least vacuum at which every seal stays pressed and friction
    carries the in-plane load and torsion, for the worst of the load's directions. Its share is
    §1's form of the normal loads s_i (what ``pushed``, ``unbalanced_moment_nmm`` and the per-cup
    falling-off vacuum report); where no vacuum holds, ``tilts`` and Δp_req is the falling-off
    vacuum of what the layout can carry, as §1 reports a tilting layout's."""
    assert config.positions_mm is not None
    wrenches = load.wrenches(task.center_of_mass_mm)
    k, answer = grip_forces.cup_holding_worst(
        config.positions_mm, config.areas_mm2, config.ngoi, wrenches, safety_falling_off=load.safety_falling_off,
        safety_sliding=load.safety_sliding, friction_coefficient=load.friction_coefficient)
    capacity = config.ngoi * config.areas_mm2 * holding.MBAR_MM2_TO_N
    per_cup = answer.normal_load_n / capacity
    total = float(np.abs(answer.normal_load_n).sum())
    governing = answer.binding_cup if answer.binding_cup is not None else int(np.argmax(per_cup))
    required = answer.required_vacuum_mbar if answer.infeasible is None else answer.falling_off_vacuum_mbar
    share = LoadShare(cup_forces_n=answer.normal_load_n, cup_required_vacuum_mbar=per_cup,
                      required_vacuum_mbar=float(required), governing_cup=governing,
                      pushed=answer.normal_load_n < -1e-9 * total, unbalanced_moment_nmm=answer.unbalanced_moment_nmm,
                      distribution="rigid")
    k_reference = None
    if task.reference is not None:
        k_reference = holding.oversizing_factor(config.ngoi, config.areas_mm2, task.reference.ngoi,
                                                task.reference.areas_mm2)
    return Requirement(share=share, distribution="rigid", oversizing_factor=k_reference,
                       required_minimum_mbar=float(required), holding=answer,
                       direction_deg=None if load.directions_deg is None else load.directions_deg[k])


def evaluate(rows: Sequence[tuple[Configuration, Ejector, Requirement]], *, target_mbar: np.ndarray,
             minimum_mbar: np.ndarray, process_time_s: float, ambient_mbar: float,
             evacuation_factor: float) -> CycleGrid:
    """Eqs. 4–10 for every (configuration, ejector, requirement) row over the (Δp, Δp_min) axes
    (mbar): a (K, T, M) :class:`CycleGrid`, K = len(rows), row order kept."""
    def column(values: list[float]) -> np.ndarray:
        return np.array(values, dtype=float)

    ejectors = [e for _, e, _ in rows]
    curves = suction_curves([(c, e) for c, e, _ in rows], ambient_mbar=ambient_mbar,
                            evacuation_factor=evacuation_factor, max_target_mbar=float(np.max(target_mbar)))
    return pneumatics.evaluate_grid(
        dead_volume_cm3=column([c.dead_volume_cm3 for c, _, _ in rows]),
        system_leak_rate_mbar_s=column([c.system_leak_rate_mbar_s for c, _, _ in rows]),
        # with a curve S is not read; any positive number passes the constant model's check
        suction_flow_l_min=column([1.0 if e.curve is not None or e.suction_flow_l_min is None
                                   else e.suction_flow_l_min for e in ejectors]),
        air_consumption_l_min=column([e.air_consumption_l_min for e in ejectors]),
        max_vacuum_mbar=column([math.inf if e.max_vacuum_mbar is None else e.max_vacuum_mbar for e in ejectors]),
        required_minimum_mbar=column([r.grid_minimum_mbar for _, _, r in rows]),
        target_mbar=target_mbar, minimum_mbar=minimum_mbar, process_time_s=process_time_s,
        ambient_mbar=ambient_mbar, evacuation_factor=evacuation_factor,
        ejector_curves=curves,
        switching_time_s=column([e.switching_time_s for e in ejectors]),
        min_hysteresis_mbar=column([e.min_hysteresis_mbar for e in ejectors]),
        max_switching_hz=column([math.inf if e.max_switching_hz is None else e.max_switching_hz for e in ejectors]))


def suction_curves(pairs: Sequence[tuple[Configuration, Ejector]], *, ambient_mbar: float,
                   evacuation_factor: float, max_target_mbar: float) -> list[EjectorCurve | None]:
    """The suction each (configuration, ejector) evacuates with (docs/model.md §8, §9): the
    ejector's curve (None: the constant model of §4, the paper's form), or, where the configuration
    has hoses, the effective curve Q_eff(Δp) through them — of the ejector's curve, or of the
    constant model's equivalent curve (§8.1), so the leak is in the integral there too. The hose
    tables of all pairs are built in one batch (:func:`hoses.effective_curves`); ``max_target_mbar``
    is the highest target the caller integrates to (it bounds the tables' refinement)."""
    out: list[EjectorCurve | None] = [e.curve for _, e in pairs]
    hosed = [i for i, (c, _) in enumerate(pairs) if c.hoses is not None]
    if hosed:
        base = [own_curve(pairs[i][1], ambient_mbar, evacuation_factor) for i in hosed]
        tables = hose_model.effective_curves(
            base, [pairs[i][0].hoses for i in hosed], ambient_mbar,
            leak_ncm3_s=np.array([pairs[i][0].leak_throughput_ncm3_s for i in hosed]),
            max_target_mbar=np.array([min(max_target_mbar, pairs[i][1].effective_max_vacuum_mbar) for i in hosed]))
        for i, table in zip(hosed, tables):
            out[i] = table
    return out


def own_curve(ejector: Ejector, ambient_mbar: float, evacuation_factor: float) -> EjectorCurve:
    """The ejector's characteristic (§8.1): its curve, or the constant model's equivalent curve
    Q = (S/k_ev)·(p_a − Δp)/p_n."""
    if ejector.curve is not None:
        return ejector.curve
    if ejector.suction_flow_l_min is None:
        raise invalid("suction_flow_l_min", "an ejector without a curve needs its suction flow", problem="missing")
    return pneumatics.constant_curve(ejector.suction_flow_l_min, evacuation_factor, ambient_mbar)


def hose_point(config: Configuration, ejector: Ejector, *, target_mbar: float, ambient_mbar: float,
               evacuation_factor: float) -> dict[str, float | None]:
    """The hoses at the target vacuum (docs/model.md §9.2): the distributor's vacuum, the hoses'
    pressure loss (mbar) and the suction they pass (Nl/min); None for a configuration without hoses."""
    if config.hoses is None:
        return {"distributor_vacuum_mbar": None, "hose_pressure_loss_mbar": None,
                "effective_suction_flow_nl_min": None}
    point = hose_model.hose_operating_point(own_curve(ejector, ambient_mbar, evacuation_factor), config.hoses,
                                            ambient_mbar, target_mbar)
    return {"distributor_vacuum_mbar": finite("distributor_vacuum_mbar", point.distributor_vacuum_mbar),
            "hose_pressure_loss_mbar": finite("hose_pressure_loss_mbar", point.hose_pressure_loss_mbar),
            "effective_suction_flow_nl_min": finite("effective_suction_flow_nl_min",
                                                    point.effective_suction_flow_nl_min)}


def cycle_at(config: Configuration, ejector: Ejector, *, target_mbar: float, minimum_mbar: float,
             process_time_s: float, ambient_mbar: float, evacuation_factor: float,
             required_minimum_mbar: float = 0.0,
             air_specific_energy_kwh_per_m3: float | None = None) -> pneumatics.CycleResult:
    """The cycle of one (configuration, ejector) at one cell, through the same model as
    :func:`evaluate` (the scalar of docs/model.md §4/§8/§9): what a grid cell is made of."""
    curve = suction_curves([(config, ejector)], ambient_mbar=ambient_mbar, evacuation_factor=evacuation_factor,
                           max_target_mbar=target_mbar)[0]
    return pneumatics.evaluate_cycle(
        dead_volume_cm3=config.dead_volume_cm3, system_leak_rate_mbar_s=config.system_leak_rate_mbar_s,
        suction_flow_l_min=None if curve is not None else ejector.suction_flow_l_min,
        ejector_curve=curve, air_consumption_l_min=ejector.air_consumption_l_min,
        target_mbar=target_mbar, minimum_mbar=minimum_mbar, process_time_s=process_time_s,
        ambient_mbar=ambient_mbar, evacuation_factor=evacuation_factor,
        max_vacuum_mbar=math.inf if ejector.max_vacuum_mbar is None else ejector.max_vacuum_mbar,
        required_minimum_mbar=required_minimum_mbar, air_specific_energy_kwh_per_m3=air_specific_energy_kwh_per_m3,
        switching_time_s=ejector.switching_time_s,
        min_hysteresis_mbar=ejector.min_hysteresis_mbar, max_switching_hz=ejector.max_switching_hz)


def switching(result: pneumatics.CycleResult) -> dict[str, Any]:
    """What a valve engineer reads off a cell (docs/model.md §8.4): the hysteresis's pulses N_p,
    the switching frequency 1/(t_L + t_R) (Hz, None without a leak: it never switches again), one
    pulse's on-time t_R and one leak phase t_L (s)."""
    t_l, t_r = result.leak_phase_time_s, result.reevacuation_time_s
    return {"pulses": result.pulses,
            "switching_frequency_hz": None if t_l is None or t_r is None else finite(
                "switching_frequency_hz", 1.0 / (t_l + t_r)),
            "reevacuation_time_s": finite("reevacuation_time_s", t_r),
            "leak_phase_time_s": finite("leak_phase_time_s", t_l),
            "evacuation_time_s": finite("evacuation_time_s", result.evacuation_time_s),
            "reachable_vacuum_mbar": finite("reachable_vacuum_mbar", result.reachable_vacuum_mbar)}


def choose(grid: CycleGrid, *, candidates: Sequence[int], references: Sequence[int] = ()) -> GridChoice:
    """The answer of docs/model.md §5: the least-air feasible cell among the ``candidates`` rows,
    the best cell among the ``references`` rows (the reference design with each ejector) and the
    savings of the first against the second and against continuous suction."""
    return pneumatics.choose_best(grid, candidate_configurations=list(candidates),
                                  reference_configurations=list(references))


def axis_edge_warnings(cell: pneumatics.BestCell, *, targets_mbar: np.ndarray, minima_mbar: np.ndarray,
                       required_minimum_mbar: float, max_vacuum_mbar: float | None,
                       ambient_mbar: float) -> list[str]:
    """Warnings, in words and with the values, when the best ``cell`` lies on an edge of the
    requested pressure axes that the bounds, not the physics, put there (docs/model.md §5): when
    one more step of that axis, beyond the edge, would give a cell that is admissible next to it
    (so the answer may change if the axis is widened):

    - Δp at the top of the target axis, and Δp + step still within the ejector's maximum vacuum
      (``max_vacuum_mbar``, None: no limit) and below ambient. At the ejector's maximum the
      ejector chose it.
    - Δp at the bottom of the target axis, and Δp − step still above the cell's Δp_min.
    - Δp_min at the bottom of the minimum axis, and Δp_min − step still ≥ Δp_req
      (``required_minimum_mbar``, the grid's): a wider hysteresis would hold as well.
    - Δp_min at the top of the minimum axis, and Δp_min + step still below Δp.

    An axis of one point is the caller's fixed choice, not a bound that cut a search: no warning.
    targets_mbar : (T,), minima_mbar : (M,) the axes, mbar.
    """
    targets, minima = np.asarray(targets_mbar, dtype=float), np.asarray(minima_mbar, dtype=float)
    dp, dp_min = cell.target_mbar, cell.minimum_mbar
    where = f"the best cell (Δp = {dp:g} mbar, Δp_min = {dp_min:g} mbar)"
    out = []
    if targets.size > 1:
        step = float(targets[1] - targets[0])
        limit = math.inf if max_vacuum_mbar is None else max_vacuum_mbar
        if cell.target_index == targets.size - 1 and dp + step <= limit and dp + step < ambient_mbar:
            reach = (f"the ejector reaches {max_vacuum_mbar:g} mbar" if max_vacuum_mbar is not None
                     else "the ejector states no maximum vacuum")
            out.append(f"{where} is at the top of the requested target axis (pressure_grid.target_mbar stops at "
                       f"{targets[-1]:g} mbar), while {reach}: the axis, not the ejector, capped the target; raise "
                       "pressure_grid.target_mbar.stop to see whether a higher target uses less air")
        if cell.target_index == 0 and dp - step > dp_min:
            out.append(f"{where} is at the bottom of the requested target axis (pressure_grid.target_mbar starts at "
                       f"{targets[0]:g} mbar), while targets down to Δp_min would be cells too: lower "
                       "pressure_grid.target_mbar.start to see whether a lower target uses less air")
    if minima.size > 1:
        step = float(minima[1] - minima[0])
        if cell.minimum_index == 0 and dp_min - step >= required_minimum_mbar:
            out.append(f"{where} is at the bottom of the requested minimum axis (pressure_grid.minimum_mbar starts "
                       f"at {minima[0]:g} mbar), while the part is held down to Δp_req = {required_minimum_mbar:.4g} "
                       "mbar: the axis, not the holding requirement, set the switch-on threshold; lower "
                       "pressure_grid.minimum_mbar.start to see whether a wider hysteresis uses less air")
        if cell.minimum_index == minima.size - 1 and dp_min + step < dp:
            out.append(f"{where} is at the top of the requested minimum axis (pressure_grid.minimum_mbar stops at "
                       f"{minima[-1]:g} mbar), while thresholds up to the target would be cells too: raise "
                       "pressure_grid.minimum_mbar.stop to see whether a narrower hysteresis uses less air")
    return out


def percent(fraction: float | None) -> float | None:
    """A saving given as a fraction in percent, None for None."""
    return None if fraction is None else 100.0 * fraction


def finite(name: str, value: float | None) -> float | None:
    """A finite float, None for None. An overflow is refused naming the output rather than sent
    as ``null`` behind the client's back."""
    if value is None:
        return None
    value = float(value)
    if not math.isfinite(value):
        raise invalid(name, f"the inputs make {name} overflow", problem="not finite")
    return value


def name_cup_fields(exc: InvalidInput) -> InvalidInput:
    """The core names a cup by index (``ngoi`` with ``cup_index`` 3): name the request's field
    ``cups.3.ngoi`` instead."""
    for error in exc.errors:
        if error.get("field") == "ngoi" and "cup_index" in error:
            error["field"] = f"cups.{error.pop('cup_index')}.ngoi"
    return exc


#: A perturbed layout meeting its requirement exactly must not fail on rounding (relative slack).
_HOLD_SLACK = 1 - 1e-12


def holding_rule(samples: dict[str, Any], rigid_force_n: float | None
                 ) -> Literal["rigid", "capacity", "section_11"]:
    """The rule a perturbed layout is judged by: that of the nominal Δp_req (docs/model.md §6.9):
    §11's own LP per layout where the load lies in the grip plane (``sample_section_11_mbar``)."""
    if "sample_section_11_mbar" in samples:
        return "section_11"
    return "rigid" if rigid_force_n is not None and "sample_rigid_mbar_per_n" in samples else "capacity"


def sample_required_minimum_mbar(samples: dict[str, Any], capacity_mm2: float, requirement_: Requirement, *,
                                 rigid_force_n: float | None) -> np.ndarray:
    """(K,) Δp_req of each perturbed layout (docs/model.md §6.9), mbar, by the rule that gave the
    nominal one (:func:`holding_rule`):

    - docs/model.md §11 with a load in the grip plane: its own LP's Δp_req, precomputed as
      ``sample_section_11_mbar`` (``inf`` stored as None);
    - rigid distribution (``rigid_force_n`` = F_req, N): its own rigid Δp_req,
      F_req · ``sample_rigid_mbar_per_n`` (``inf`` where it tilts, stored as None);
    - sum rule and reference mode (Δp_req ∝ 1/Σ nGOI·A): Δp_req · capacity / capacity_s, the
      vacuum at which its Σ nGOI·A carries the force the nominal layout carries at Δp_req
      (``inf`` where no cup of it holds anything).

    ``inf`` wherever a cup of the layout left the admissible centres (``sample_feasible``).
    samples : the placement's ``robustness_samples``; capacity_mm2 : the nominal Σ nGOI·A, mm².
    """
    feasible = np.asarray(samples["sample_feasible"], dtype=bool)
    rule = holding_rule(samples, rigid_force_n)
    if rule == "section_11":
        required = np.array([np.inf if v is None else v for v in samples["sample_section_11_mbar"]], dtype=float)
    elif rule == "rigid":
        per_n = np.array([np.inf if v is None else v for v in samples["sample_rigid_mbar_per_n"]], dtype=float)
        required = rigid_force_n * per_n
    else:
        capacity = np.asarray(samples["sample_capacity_mm2"], dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            required = np.where(capacity > 0, requirement_.required_minimum_mbar * capacity_mm2 / capacity, np.inf)
    return np.where(feasible, required, np.inf)


def quantile_requirement_mbar(sample_required_mbar: np.ndarray, min_robustness: float) -> float:
    """The least vacuum at which at least ``min_robustness`` of the K perturbed layouts hold:
    the k-th smallest of ``sample_required_mbar`` (K,) mbar, k = ⌈q·K⌉ (at least 1), so k/K ≥ q.

    This is numpy's ``quantile(..., method="inverted_cdf")`` (the empirical distribution's
    inverse), with the rank taken in exact arithmetic up to a relative 1e-12: numpy forms q·K in
    floats, and 0.55 · 100 = 55.000000000000007 made it take the 56th of 100 samples instead of
    the 55th. ``inf`` when fewer than that share hold at any vacuum. (Interpolating methods would
    return a vacuum between two samples, which holds in fewer than q of them.)

    >>> quantile_requirement_mbar(np.arange(1.0, 21.0), 0.95)      # the 19th of 20
    19.0
    """
    values = np.sort(np.asarray(sample_required_mbar, dtype=float).ravel())
    if values.size == 0:
        raise ValueError("no perturbed layouts to take a quantile of")
    if not 0.0 <= min_robustness <= 1.0:
        raise ValueError(f"min_robustness {min_robustness!r} is not a share in [0, 1]")
    rank = max(1, math.ceil(min_robustness * values.size * (1 - 1e-12)))
    return float(values[rank - 1])


def robust_requirement(requirement_: Requirement, samples: dict[str, Any] | None, capacity_mm2: float,
                       min_robustness: float, *, rigid_force_n: float | None) -> Requirement:
    """``requirement_`` with its robust Δp_req (docs/model.md §6.9): the perturbed layouts' Δp_req
    (:func:`sample_required_minimum_mbar`) at the ``min_robustness`` quantile
    (:func:`quantile_requirement_mbar`), so that a Δp_min at or above it holds in at least that
    share of the perturbations. Unchanged (nominal only) when ``min_robustness`` is 0, when the
    placement was not sampled or when the nominal layout tilts."""
    if min_robustness <= 0 or not samples or requirement_.tilts:
        return requirement_
    required = sample_required_minimum_mbar(samples, capacity_mm2, requirement_, rigid_force_n=rigid_force_n)
    return replace(requirement_, robust_minimum_mbar=quantile_requirement_mbar(required, min_robustness))


def robustness(samples: dict[str, Any] | None, capacity_mm2: float, requirement_: Requirement,
               minimum_mbar: float | None, *, rigid_force_n: float | None,
               min_robustness: float = 0.0) -> dict[str, Any] | None:
    """Share of perturbed placements (docs/model.md §6.9) that stay feasible and still hold at the
    chosen Δp_min: whose own Δp_req (:func:`sample_required_minimum_mbar`, by the rule that gave
    the nominal one) is ≤ Δp_min. A rigid layout is judged by its own rigid Δp_req (one that tilts
    never holds); under the sum rule and in reference mode, by whether its Σ nGOI·A still carries
    the force the nominal layout carries at Δp_req.

    samples : the placement's ``robustness_samples`` (or None: not sampled); minimum_mbar : the
    chosen cell's Δp_min (None: no feasible cell, ``share`` None); min_robustness : the share
    asked, q (0: nominal only). Besides the share: ``share_at_any_vacuum`` (of the layouts that
    hold at some vacuum: the most any Δp_min achieves), ``required_minimum_mbar_nominal`` and
    ``required_minimum_mbar_robust`` (the q-quantile, None when q = 0, or when too few perturbed
    layouts hold at any vacuum, which ``note`` then says in words). None when not sampled.
    """
    if not samples:
        return None
    required = sample_required_minimum_mbar(samples, capacity_mm2, requirement_, rigid_force_n=rigid_force_n)
    share = None if minimum_mbar is None else float((minimum_mbar >= required * _HOLD_SLACK).mean())
    robust = requirement_.robust_minimum_mbar
    holding = float(np.isfinite(required).mean())
    out: dict[str, Any] = {
        "share": share, "feasible_share": float(np.asarray(samples["sample_feasible"], dtype=bool).mean()),
        "share_at_any_vacuum": holding, "samples": int(samples["samples"]), "tolerance_mm": samples["tolerance_mm"],
        "holding_rule": holding_rule(samples, rigid_force_n), "min_robustness": float(min_robustness),
        "required_minimum_mbar_nominal": finite_or_none(requirement_.required_minimum_mbar),
        "required_minimum_mbar_robust": None if robust is None else finite_or_none(robust)}
    if robust is not None and not math.isfinite(robust):
        out["note"] = (f"only {100 * holding:.1f} % of the {out['samples']} perturbed layouts (cups moved by "
                       f"σ = {out['tolerance_mm']:g} mm) hold at any vacuum, fewer than the "
                       f"{100 * min_robustness:g} % asked (min_robustness): no Δp_min holds in that share, so "
                       "every cell is below_required_minimum")
    return out


def finite_or_none(value: float) -> float | None:
    """A float as JSON can carry it: None for ±inf and NaN."""
    return float(value) if math.isfinite(value) else None


def operation_of(spec: Any) -> Operation | None:
    """The core's :class:`Operation` of a request's ``operation`` (a pydantic model or its dict), or None."""
    if spec is None:
        return None
    values = spec if isinstance(spec, dict) else spec.model_dump()
    return Operation(**values)


def _figures(figures: AnnualFigures | None) -> dict[str, Any] | None:
    if figures is None:
        return None
    return {"air_m3": finite("air_m3", figures.air_m3), "energy_kwh": finite("energy_kwh", figures.energy_kwh),
            "cost": finite("cost", figures.cost), "currency": figures.currency, "co2_kg": finite("co2_kg", figures.co2_kg)}


def per_year(air_per_cycle_l: float | None, operation: Operation | None) -> dict[str, Any] | None:
    """docs/model.md §10 for one configuration's air per cycle C (l): ``{air_m3, energy_kwh, cost,
    currency, co2_kg}``, None without an operation or a C."""
    if operation is None or air_per_cycle_l is None:
        return None
    return _figures(annual_figures(air_per_cycle_l, operation))


def savings_per_year_of(air_per_cycle_l: float | None, operation: Operation | None, *,
                        reference_air_per_cycle_l: float | None,
                        continuous_air_per_cycle_l: float | None) -> dict[str, Any] | None:
    """§10's savings ``{vs_reference, vs_continuous}`` in the shape of :func:`per_year`."""
    if operation is None or air_per_cycle_l is None or continuous_air_per_cycle_l is None:
        return None
    saved = savings_per_year(air_per_cycle_l, operation, reference_air_per_cycle_l=reference_air_per_cycle_l,
                             continuous_air_per_cycle_l=continuous_air_per_cycle_l)
    return {"vs_reference": _figures(saved.vs_reference), "vs_continuous": _figures(saved.vs_continuous)}

"""Response bodies of the synchronous calculators (``/v1/calculations``); their requests are
:mod:`gripdb.calculation.requests`.

Units are in the field names (docs/model.md): pressures in mbar, volumes in cm³, flows in l/min,
times in s, forces in N, lengths in mm.
"""

from __future__ import annotations

from enum import StrEnum
from typing import Literal

from pydantic import Field

from gripdb.core.pneumatics import REASONS
from gripdb.parameters import Distribution
from service.schemas import Output

Reason = Literal[REASONS]  # type: ignore[valid-type]


# --------------------------------------------------------------------------------------------
# Air consumption at one operating point
# --------------------------------------------------------------------------------------------

class EjectorUsed(Output):
    """The ejector a calculation used (docs/model.md §4, §8), from the table or the request."""

    ejector_id: int | None = Field(description="the table row, null for an ejector given in the request")
    ejector_name: str | None
    ejector_model: Literal["constant", "curve"] = Field(
        description="constant: suction S with the allowance k_ev (§4); curve: the characteristic Q(Δp) (§8.1)")
    suction_flow_l_min: float | None = Field(description="S (the data sheet's nominal value where a curve is used)")
    air_consumption_l_min: float = Field(description="C_EJ while on")
    max_vacuum_mbar: float | None = Field(description="the maximum vacuum the cycle used (a curve's last point)")
    switching_time_s: float = Field(description="t_sw per switch-on (0: rule off), §8.4")
    min_hysteresis_mbar: float = Field(description="h_min (0: rule off), §8.4")
    max_switching_hz: float | None = Field(description="f_max (null: rule off), §8.4")


class PerYear(Output):
    """What a configuration takes (or saves) in a year (docs/model.md §10)."""

    air_m3: float = Field(description="normal m³ of compressed air")
    energy_kwh: float = Field(description="air · e_air")
    cost: float | None = Field(description="energy · price_per_kwh, in currency (null without a price)")
    currency: str | None
    co2_kg: float | None = Field(description="energy · co2_kg_per_kwh (null without a factor)")


class SavingsPerYear(Output):
    vs_reference: PerYear | None = Field(description="against the reference design's best setting (null: none)")
    vs_continuous: PerYear = Field(description="against sucking continuously for the whole holding time")


class AirConsumptionResponse(Output):
    """Fields are null where the quantity does not exist at this point (see ``reason``)."""

    system_leak_rate_mbar_s: float = Field(description="L_sys scaled to the dead volume")
    evacuation_time_s: float | None = Field(description="t_E, Eq. 4 or §8.3 (null above the ejector's maximum "
                                                        "or the reachable vacuum)")
    reevacuation_time_s: float | None = Field(description="t_R, one re-evacuation Δp_min → Δp")
    leak_phase_time_s: float | None = Field(description="t_L, one leak phase (null when L_sys = 0)")
    full_cycles: int | None = Field(description="x, complete leak + re-evacuation cycles, Eq. 7")
    leak_fraction: float | None = Field(description="y, Eqs. 8/9")
    reevacuation_fraction: float | None = Field(description="z, Eqs. 8/9")
    ejector_on_time_s: float | None = Field(description="t_on = t_E + (x + z)·t_R + (1 + N_p)·t_sw")
    air_consumption_l: float | None = Field(description="C, Eq. 10, normal litres")
    continuous_air_consumption_l: float = Field(description="baseline: ejector on for all of t_P")
    feasible: bool
    reason: Reason
    energy_wh: float | None = Field(None, description="C·e_air, only when e_air was given")
    reachable_vacuum_mbar: float = Field(description="the highest vacuum this ejector reaches against this leak: "
                                                     "min(Δp_reach, maximum vacuum), §8.3")
    pulses: int | None = Field(description="N_p, re-evacuation pulses in the holding time, §8.4")
    switching_frequency_hz: float | None = Field(description="1/(t_L + t_R), pulses a second while holding "
                                                             "(null without a leak)")
    leak_throughput_ncm3_s: float = Field(description="q = L_sys·V/p_n, the leaks' air flow, §8.2")
    ejector: EjectorUsed
    distributor_vacuum_mbar: float | None = Field(
        description="with hoses: the vacuum at the distributor (the ejector) while the cups are at the target, §9.2")
    hose_pressure_loss_mbar: float | None = Field(description="with hoses: distributor vacuum − target")
    effective_suction_flow_nl_min: float | None = Field(
        description="with hoses: the suction the hoses pass at the target, Q_eff(Δp), §9.2")
    per_year: PerYear | None = Field(description="with operation: this configuration over a year, §10")
    savings_per_year: SavingsPerYear | None = Field(
        description="with operation: against continuous suction (a calculator has no reference)")


# --------------------------------------------------------------------------------------------
# Holding force
# --------------------------------------------------------------------------------------------

class CupLoad(Output):
    area_mm2: float
    ngoi: float
    force_n: float = Field(description="normal load on this cup, s_i (negative: pressed, not pulled); as normal_load_n")
    required_vacuum_mbar: float = Field(description="vacuum at which this cup's seal just stays pressed, s_i/(nGOI·A)")
    pushed: bool
    normal_load_n: float = Field(description="s_i: this cup's rigid share of S1·(F_z, M_x, M_y), docs/model.md §11")
    pressing_force_n: float | None = Field(
        description="N_i = V_i − s_i at the required vacuum (null: sum rule, or no vacuum holds)")
    friction_force_n: list[float] | None = Field(
        description="[T_x, T_y] under this cup's seal at the required vacuum, N (null: sum rule, or no vacuum holds)")


class HoldingModel(StrEnum):
    """Which rule gave Δp_req: ``section_11`` (docs/model.md §11: falling off and slipping per cup)
    or ``section_1`` (§1's sum rule, or the rigid rule of results computed before §11)."""

    SECTION_1 = "section_1"
    SECTION_11 = "section_11"


class BindingCondition(StrEnum):
    """What sets Δp_req (docs/model.md §11): a cup's seal lifting (``falling_off``), friction under
    the seals (``slipping``), or nothing pulls the part off (``nothing_to_hold``)."""

    FALLING_OFF = "falling_off"
    SLIPPING = "slipping"
    NOTHING_TO_HOLD = "nothing_to_hold"


class HoldingForceResponse(Output):
    resultant_force_n: float = Field(description="F_res = m·|g + a| (the largest of a lateral search)")
    required_force_n: float = Field(description="F_req of §1: the load case's, Eq. 1's, or for vectors "
                                                "S1·|F_z| + S2·|F_xy|/μ (what the sum rule shares)")
    load_model: Literal["load_case_I", "load_case_II", "load_case_III", "equation_1", "vectors"]
    distribution: Distribution
    holding_model: HoldingModel = Field(
        description="section_11 (every cup's position: falling off and slipping) or section_1 (the sum rule)")
    required_vacuum_mbar: float = Field(
        description="Δp_req: the least vacuum that holds (where nothing holds: the falling-off vacuum of the moment "
                    "the layout can carry, with holdable false)")
    vacuum_force_n: float = Field(description="Σ nGOI·A·Δp_req: the suction force of all cups at Δp_req")
    falling_off_vacuum_mbar: float | None = Field(
        description="the least vacuum at which every seal stays pressed (§1's rigid Δp_req with S1); section_11")
    binding: BindingCondition | None = Field(
        description="what sets Δp_req: falling_off (binding_cup lifts first), slipping, nothing_to_hold; null: sum "
                    "rule, or no vacuum holds")
    binding_cup: int | None
    worst_direction_deg: float | None = Field(
        description="with lateral_acceleration_m_s2: the direction (of 2πk/16 from the grip frame's x axis) that "
                    "needs the most vacuum")
    infeasible: str | None = Field(description="why no vacuum holds the load (null when one does)")
    safety_falling_off: float = Field(description="S1 used")
    safety_sliding: float = Field(description="S2 used")
    friction_coefficient: float = Field(description="μ used")
    governing_cup: int
    unbalanced_moment_nmm: float = Field(description="moment the cup layout cannot react (collinear/single cups)")
    holdable: bool = Field(description="Δp_req below ambient and some vacuum holds")
    warnings: list[str]
    cups: list[CupLoad]


class JawForceResponse(Output):
    resultant_force_n: float = Field(description="F_res = m·|g + a|")
    gripping_force_n: float | None = Field(description="F_G of seed 000 Eq. 2 (null: friction cannot hold)")
    friction_margin: float = Field(description="μ cos α − sin α: ≤ 0 means no grip by friction")
    holdable: bool
    reason: str | None


class ContactForce(Output):
    force_n: list[float] | None = Field(description="[f_x, f_y, f_z] on the part at this contact, N")
    normal_force_n: float | None = Field(description="its normal component: the gripping force F_G")
    tangential_force_n: float | None = Field(description="|t_i|, the friction it carries, N")
    friction_utilisation: float | None = Field(description="t_i over its friction polygon's limit μ·F_G (1: at it)")


class ContactForcesResponse(Output):
    gripping_force_n: float | None = Field(description="the least F_G that holds (null: none holds)")
    holdable: bool
    reason: str | None
    binding_contact: int | None = Field(description="the contact whose friction is used most (null: none)")
    load_force_n: list[float] = Field(description="F_c = m·(a − g), before the safety factor")
    load_moment_nmm: list[float] = Field(description="M_c = c × F_c about the grip frame's origin")
    contacts: list[ContactForce]


# --------------------------------------------------------------------------------------------
# The dimensioning grid
# --------------------------------------------------------------------------------------------

class GridCell(Output):
    configuration: int = Field(description="index into configurations; -1 = the reference")
    name: str | None
    target_mbar: float
    minimum_mbar: float
    air_consumption_l: float
    ejector_on_time_s: float
    continuous_air_consumption_l: float
    energy_wh: float | None = None
    pulses: int | None = Field(None, description="N_p at this cell, §8.4")
    switching_frequency_hz: float | None = Field(None, description="1/(t_L + t_R) at this cell (null: no leak)")
    per_year: PerYear | None = Field(None, description="with operation: this cell over a year, §10")
    savings_per_year: SavingsPerYear | None = Field(
        None, description="with operation: against the reference's best cell and continuous suction, §10")


class GridConfigurationResult(Output):
    """One configuration's grid: 2-D arrays indexed [target][minimum] on the response's axes.

    ``air_consumption_l`` is null where the cell is infeasible; ``ejector_on_time_s`` is null only
    where no cycle exists (no hysteresis, above the maximum or the reachable vacuum, not in time),
    so cells that fail a valve rule or the required minimum can still be drawn.
    """

    index: int
    name: str | None
    cup_count: int
    dead_volume_cm3: float
    system_leak_rate_mbar_s: float
    required_minimum_mbar: float = Field(description="Δp_req from the force balance")
    oversizing_factor: float | None = Field(description="k = Σ nGOI·A / Σ_ref nGOI·A0 (reference mode)")
    distribution: Distribution
    unbalanced_moment_nmm: float = Field(
        description="moment of the load the cup layout cannot react (collinear or single cups with the centre "
                    "of mass off their line), N·mm; > 0: the part tilts, and every cell is infeasible "
                    "(below_required_minimum)")
    pushed_cups: list[int]
    ejector_id: int | None
    ejector_model: Literal["constant", "curve"]
    suction_flow_l_min: float | None
    air_consumption_l_min: float
    max_vacuum_mbar: float | None
    switching_time_s: float
    min_hysteresis_mbar: float
    max_switching_hz: float | None
    reachable_vacuum_mbar: float = Field(description="min(Δp_reach, maximum vacuum), §8.3: targets at or above "
                                                     "it are leak_exceeds_suction")
    pulses: list[list[float | None]] = Field(description="N_p per cell (null where no cycle exists)")
    continuous_air_consumption_l: float
    air_consumption_l: list[list[float | None]]
    ejector_on_time_s: list[list[float | None]]
    feasible: list[list[bool]]
    reason: list[list[Reason]]
    best: GridCell | None


class GridResponse(Output):
    target_mbar: list[float]
    minimum_mbar: list[float]
    required_force_n: float
    configurations: list[GridConfigurationResult]
    reference: GridConfigurationResult | None
    best: GridCell | None = Field(description="least air among the feasible cells of all configurations")
    reference_best: GridCell | None
    savings_vs_reference_percent: float | None = Field(
        description="100·(1 − C_best / C_reference,best), in percent as a dimensioning job's savings")
    savings_vs_continuous_percent: float | None = Field(
        description="100·(1 − C_best / (C_EJ·t_P)) of the best configuration, in percent")

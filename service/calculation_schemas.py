"""Request and response bodies of the synchronous calculators (``/v1/calculations``).

Units are in the field names (MODEL.md): pressures in mbar (``*_mbar`` is a vacuum below ambient,
except ``ambient_mbar``), volumes in cm³, flows in l/min, times in s, forces in N, mass in kg,
lengths in mm. Inputs are strict (no ``true`` for a number, no strings for numbers, no unknown
fields, no NaN/Infinity) and bounded, so no valid input can overflow the computation.
Choices between alternatives ("a value or a table row") are checked by the router, which names
the offending field in a 422 problem.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from gripdb.core.pneumatics import REASONS
from gripdb.catalog.schemas import DB_INT_MAX
from gripdb.loads import HandlingLoad, LoadCase  # noqa: F401 - LoadCase re-exported
from service.schemas import Output, StrictInput

Reason = Literal[REASONS]  # type: ignore[valid-type]
LeakScaling = Literal["inverse", "linear"]
Distribution = Literal["sum", "rigid"]

# Bounds: generous for any real gripper, tight enough that nothing overflows a float64.
Pressure = Annotated[float, Field(ge=0.0, le=2000.0)]
Position = Annotated[list[Annotated[float, Field(ge=-1e5, le=1e5)]], Field(min_length=2, max_length=3)]
SurfaceClassName = Annotated[str, Field(min_length=1, max_length=64)]
Ngoi = Annotated[float, Field(ge=0.001, le=1.5)]     # the data tables' floor
MAX_CUPS = 1000


# --------------------------------------------------------------------------------------------
# Air consumption at one operating point
# --------------------------------------------------------------------------------------------

class AirConsumptionRequest(StrictInput):
    """One configuration at one operating point (paper Eqs. 4–10).

    Leakage: ``leak_rate_mbar_s`` (per cup, measured at ``leak_reference_volume_cm3``) **or**
    ``gripper_id`` + ``roughness_rz_um`` (the leakage table's row). Ejector: ``suction_flow_l_min``
    + ``air_consumption_l_min`` (+ optional ``max_vacuum_mbar``) **or** ``ejector_id``.
    """

    cup_count: int = Field(ge=1, le=MAX_CUPS, description="number of cups (identical)")
    dead_volume_cm3: float = Field(gt=0.0, le=1e7, description="total dead volume V of the system")
    leak_rate_mbar_s: float | None = Field(None, ge=0.0, le=1e5,
                                           description="pressure-drop rate of ONE cup at the reference volume")
    leak_reference_volume_cm3: float = Field(85.0, gt=0.0, le=1e7,
                                             description="dead volume at which leak_rate_mbar_s was measured")
    gripper_id: int | None = Field(None, ge=1, le=DB_INT_MAX, description="take the leak rate from this gripper's table")
    roughness_rz_um: float | None = Field(None, ge=0.0, le=1e4, description="the part's roughness Rz (µm)")
    leak_scaling: LeakScaling = Field("inverse", description="MODEL.md §3: inverse (default) or linear")
    suction_flow_l_min: float | None = Field(None, ge=1e-3, le=1e5, description="ejector suction flow S")
    air_consumption_l_min: float | None = Field(None, ge=1e-3, le=1e5,
                                                description="ejector compressed-air consumption C_EJ while on")
    max_vacuum_mbar: float | None = Field(None, gt=0.0, le=2000.0, description="ejector maximum vacuum")
    ejector_id: int | None = Field(None, ge=1, le=DB_INT_MAX, description="take S, C_EJ and the maximum from this ejector")
    target_mbar: float = Field(gt=0.0, le=2000.0, description="target vacuum Δp (< ambient_mbar)")
    minimum_mbar: Pressure = Field(description="re-evacuation threshold Δp_min")
    process_time_s: float = Field(gt=0.0, le=1e7, description="holding duration t_P from the start of evacuation")
    ambient_mbar: float = Field(1013.25, ge=100.0, le=2000.0, description="ambient pressure p_a (absolute)")
    evacuation_factor: float = Field(1.3, gt=0.0, le=10.0, description="k_ev, lengthens t_E and t_R")
    air_specific_energy_kwh_per_m3: float | None = Field(
        None, ge=0.0, le=10.0, description="e_air; when given the answer carries energy_wh = C·e_air")


class AirConsumptionResponse(Output):
    """Fields are null where the quantity does not exist at this point (see ``reason``)."""

    system_leak_rate_mbar_s: float = Field(description="L_sys scaled to the dead volume")
    evacuation_time_s: float | None = Field(description="t_E, Eq. 4 (null above the ejector's maximum)")
    reevacuation_time_s: float | None = Field(description="t_R, one re-evacuation Δp_min → Δp")
    leak_phase_time_s: float | None = Field(description="t_L, one leak phase (null when L_sys = 0)")
    full_cycles: int | None = Field(description="x, complete leak + re-evacuation cycles, Eq. 7")
    leak_fraction: float | None = Field(description="y, Eqs. 8/9")
    reevacuation_fraction: float | None = Field(description="z, Eqs. 8/9")
    ejector_on_time_s: float | None = Field(description="t_on = t_E + (x + z)·t_R")
    air_consumption_l: float | None = Field(description="C, Eq. 10, normal litres")
    continuous_air_consumption_l: float = Field(description="baseline: ejector on for all of t_P")
    feasible: bool
    reason: Reason
    energy_wh: float | None = Field(None, description="C·e_air, only when e_air was given")


# --------------------------------------------------------------------------------------------
# Holding force
# --------------------------------------------------------------------------------------------

class CalculatorLoad(HandlingLoad):
    """What must be held (load mode, MODEL.md §1): the part's mass and a handling load
    (:class:`gripdb.loads.HandlingLoad`: a Schmalz load case, or seed 000 Eq. 1)."""

    mass_kg: float = Field(gt=0.0, le=1e5)


class CupSpec(StrictInput):
    """One cup: ``diameter_mm`` or ``gripper_id``; ``ngoi`` or ``surface_class`` (needs ``gripper_id``;
    default nGOI 1 = the manufacturer's value); ``position_mm`` in the grip plane (needed by the
    rigid distribution)."""

    diameter_mm: float | None = Field(None, ge=0.1, le=5000.0)
    gripper_id: int | None = Field(None, ge=1, le=DB_INT_MAX)
    ngoi: float | None = Field(None, ge=0.001, le=1.5)      # the data tables' floor
    surface_class: str | None = Field(None, min_length=1, max_length=64)
    position_mm: Position | None = None


class HoldingForceRequest(CalculatorLoad):
    cups: list[CupSpec] = Field(min_length=1, max_length=MAX_CUPS)
    center_of_mass_mm: Position | None = Field(
        None, description="load point (projected into the grip plane); default the origin of the positions")
    distribution: Distribution | None = Field(
        None, description="rigid (needs every position) or sum; default rigid when all positions are given")
    ambient_mbar: float = Field(1013.25, ge=100.0, le=2000.0)


class CupLoad(Output):
    area_mm2: float
    ngoi: float
    force_n: float = Field(description="normal load on this cup (negative: pressed, not pulled)")
    required_vacuum_mbar: float = Field(description="vacuum at which this cup just holds its share")
    pushed: bool


class HoldingForceResponse(Output):
    resultant_force_n: float = Field(description="F_res = m·|g + a|")
    required_force_n: float
    load_model: Literal["load_case_I", "load_case_II", "load_case_III", "equation_1"]
    distribution: Distribution
    required_vacuum_mbar: float = Field(description="Δp_req = max over cups")
    governing_cup: int
    unbalanced_moment_nmm: float = Field(description="moment the cup layout cannot react (collinear/single cups)")
    holdable: bool = Field(description="Δp_req below ambient and nothing left unbalanced")
    warnings: list[str]
    cups: list[CupLoad]


# --------------------------------------------------------------------------------------------
# The dimensioning grid
# --------------------------------------------------------------------------------------------

class GridPressureRange(StrictInput):
    start: Pressure
    stop: Pressure
    step: float = Field(gt=0.0, le=2000.0)


class GridConfiguration(StrictInput):
    """One candidate configuration, given explicitly.

    Cups: ``gripper_id`` (diameter, area, internal volume and, with the request's
    ``roughness_rz_um``, the leak rate from the tables) or ``diameter_mm`` + ``leak_rate_mbar_s``
    (+ ``cup_internal_volume_cm3`` when the dead volume comes from positions).
    Count: ``cup_count`` or the length of ``positions_mm``. Dead volume: ``dead_volume_cm3`` or
    from ``positions_mm`` (MODEL.md §2). nGOI: ``ngoi`` (one value or one per cup) or
    ``surface_class`` (one or one per cup, needs ``gripper_id``); default 1.
    """

    name: str | None = Field(None, max_length=100)
    cup_count: int | None = Field(None, ge=1, le=MAX_CUPS)
    gripper_id: int | None = Field(None, ge=1, le=DB_INT_MAX)
    diameter_mm: float | None = Field(None, ge=0.1, le=5000.0)
    leak_rate_mbar_s: float | None = Field(None, ge=0.0, le=1e5)
    leak_reference_volume_cm3: float | None = Field(None, gt=0.0, le=1e7)
    cup_internal_volume_cm3: float | None = Field(None, ge=0.0, le=1e6)
    ngoi: Ngoi | list[Ngoi] | None = None
    surface_class: SurfaceClassName | list[SurfaceClassName] | None = None
    positions_mm: list[Position] | None = Field(None, min_length=1, max_length=MAX_CUPS)
    dead_volume_cm3: float | None = Field(None, gt=0.0, le=1e7)
    ejector_id: int | None = Field(None, ge=1, le=DB_INT_MAX, description="overrides the request's ejector for this one")


class GridReference(StrictInput):
    """Reference mode (the paper's): this configuration holds the part at ``target_mbar``."""

    configuration: GridConfiguration
    target_mbar: float = Field(ge=1.0, le=2000.0, description="Δp_ref (≥ 1 mbar, as a job's)")


class GridRequest(StrictInput):
    configurations: list[GridConfiguration] = Field(min_length=1, max_length=64)
    reference: GridReference | None = Field(None, description="reference mode (exactly one of reference, load)")
    load: CalculatorLoad | None = Field(None, description="load mode")
    reference_index: int | None = Field(None, ge=0, description="load mode: the configuration to save against")
    distribution: Distribution | None = Field(
        None, description="default: sum in reference mode; in load mode rigid where positions are given")
    center_of_mass_mm: Position | None = Field(None, description="load point and distributor position")
    roughness_rz_um: float | None = Field(None, ge=0.0, le=1e4)
    leak_scaling: LeakScaling = "inverse"
    target_mbar: GridPressureRange
    minimum_mbar: GridPressureRange
    process_time_s: float = Field(gt=0.0, le=1e7)
    ejector_id: int | None = Field(None, ge=1, le=DB_INT_MAX)
    suction_flow_l_min: float | None = Field(None, ge=1e-3, le=1e5)
    air_consumption_l_min: float | None = Field(None, ge=1e-3, le=1e5)
    max_vacuum_mbar: float | None = Field(None, gt=0.0, le=2000.0)
    ambient_mbar: float = Field(1013.25, ge=100.0, le=2000.0)
    evacuation_factor: float = Field(1.3, gt=0.0, le=10.0)
    hose_inner_diameter_mm: float = Field(6.0, ge=0.0, le=200.0)
    extra_hose_length_mm: float = Field(100.0, ge=0.0, le=1e5)
    distributor_volume_cm3: float = Field(40.0, ge=0.0, le=1e6)
    fitting_volume_cm3: float = Field(0.0, ge=0.0, le=1e5)
    air_specific_energy_kwh_per_m3: float | None = Field(None, ge=0.0, le=10.0)


class GridCell(Output):
    configuration: int = Field(description="index into configurations; -1 = the reference")
    name: str | None
    target_mbar: float
    minimum_mbar: float
    air_consumption_l: float
    ejector_on_time_s: float
    continuous_air_consumption_l: float
    energy_wh: float | None = None


class GridConfigurationResult(Output):
    """One configuration's grid: 2-D arrays indexed [target][minimum] on the response's axes.

    ``air_consumption_l`` is null where the cell is infeasible; ``ejector_on_time_s`` is null only
    where no cycle exists (reasons 1–3), so cells under the required minimum can still be drawn.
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
    suction_flow_l_min: float
    air_consumption_l_min: float
    max_vacuum_mbar: float | None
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

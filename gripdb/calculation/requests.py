"""What the synchronous calculators take (``/v1/calculations``): the inputs of one operating point,
of a holding-force question and of an explicit grid.

Units are in the field names (docs/model.md): pressures in mbar (``*_mbar`` is a vacuum below
ambient, except ``ambient_mbar``), volumes in cm³, flows in l/min, times in s, forces in N, mass in
kg, lengths in mm. Every bound and default comes from :mod:`gripdb.parameters`. Choices between
alternatives ("a value or a table row") are checked by :mod:`gripdb.calculation.calculators`,
which names the offending field.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from gripdb.calculation.loads import DEFAULT_GRAVITY_VECTOR_M_S2, CalculatorLoad
from gripdb.core.holding import (DEFAULT_ACCELERATION_M_S2, DEFAULT_FRICTION_COEFFICIENT, DEFAULT_SAFETY_FACTOR,
                                 STANDARD_GRAVITY_M_S2)
from gripdb.parameters import (MAX_CONTACTS, AccelerationVectorM_S2, DirectionVector, FrictionCoefficient,
                               GravityVectorM_S2, JawAngleDeg, MassKg, SafetyFactor)
from gripdb.parameters import (AMBIENT_DEFAULT, Hose, OperationSpec, DISTRIBUTOR_VOLUME_DEFAULT, EVACUATION_FACTOR_DEFAULT,
                               EXTRA_HOSE_LENGTH_DEFAULT, FITTING_VOLUME_DEFAULT, HOSE_INNER_DIAMETER_DEFAULT,
                               LEAK_REFERENCE_VOLUME_DEFAULT, MAX_CUPS, AirSpecificEnergy, AmbientMbar, CupDiameterMm,
                               CupInternalVolumeCm3, CurvePoints, DeadVolumeCm3, Distribution, DistributorVolumeCm3,
                               EvacuationFactor, ExtraHoseLengthMm, FittingVolumeCm3, FlowLMin, HoseInnerDiameterMm,
                               LeakRateMbarS, LeakReferenceVolumeCm3, LeakScaling, MaxSwitchingHz,
                               MaxVacuumMbar, MinHysteresisMbar, Ngoi, nullable_enum, PositionMm,
                               PressureStepMbar, ProcessTimeS, RoughnessRzUm, RowId, StrictInput,
                               SurfaceClassName, SwitchingTimeS, TargetMbar, VacuumMbar)

CupCount = Annotated[int, Field(ge=1, le=MAX_CUPS, description="number of cups (identical)")]


class InlineEjector(StrictInput):
    """An ejector given in the request (docs/model.md §4, §8), or ``ejector_id`` for a table row.

    Its suction: ``suction_flow_l_min`` (the constant model, with ``max_vacuum_mbar``, which a
    vacuum ejector always has) **or** ``ejector_curve`` (points from 0 mbar, vacuum strictly
    increasing, flow never increasing, the last point's flow 0: that point is the maximum vacuum).
    Valves (§8.4): ``switching_time_s``, ``min_hysteresis_mbar``, ``max_switching_hz``; omitted,
    0 or null switch a rule off (the paper's model). ``ejector_id`` takes all of these from the
    table and excludes every one of them.
    """

    ejector_id: RowId | None = Field(None, description="take S or the curve, C_EJ, the maximum and the valve "
                                                       "values from this ejector")
    suction_flow_l_min: FlowLMin | None = Field(None, description="ejector suction flow S (constant model)")
    ejector_curve: CurvePoints | None = Field(
        None, description="the ejector's characteristic instead of suction_flow_l_min")
    air_consumption_l_min: FlowLMin | None = Field(None, description="ejector compressed-air consumption C_EJ "
                                                                    "while on")
    max_vacuum_mbar: MaxVacuumMbar | None = Field(None, description="the ejector's maximum vacuum (required with "
                                                                    "suction_flow_l_min; a curve ends at it)")
    switching_time_s: SwitchingTimeS | None = None
    min_hysteresis_mbar: MinHysteresisMbar | None = None
    max_switching_hz: MaxSwitchingHz | None = None


class AirConsumptionRequest(InlineEjector):
    """One configuration at one operating point (paper Eqs. 4–10, docs/model.md §8).

    Leakage: ``leak_rate_mbar_s`` (per cup, measured at ``leak_reference_volume_cm3``) **or**
    ``gripper_id`` + ``roughness_rz_um`` (the leakage table's row). Ejector: see
    :class:`InlineEjector`.
    """

    cup_count: CupCount
    dead_volume_cm3: DeadVolumeCm3 = Field(description="total dead volume V of the system")
    leak_rate_mbar_s: LeakRateMbarS | None = None
    leak_reference_volume_cm3: LeakReferenceVolumeCm3 = LEAK_REFERENCE_VOLUME_DEFAULT
    gripper_id: RowId | None = Field(None, description="take the leak rate from this gripper's table")
    roughness_rz_um: RoughnessRzUm | None = None
    leak_scaling: LeakScaling = Field("inverse", description="docs/model.md §3: inverse (default) or linear")
    target_mbar: TargetMbar = Field(description="target vacuum Δp (< ambient_mbar)")
    minimum_mbar: VacuumMbar = Field(description="re-evacuation threshold Δp_min")
    process_time_s: ProcessTimeS
    ambient_mbar: AmbientMbar = AMBIENT_DEFAULT
    evacuation_factor: EvacuationFactor = EVACUATION_FACTOR_DEFAULT
    air_specific_energy_kwh_per_m3: AirSpecificEnergy | None = Field(
        None, description="e_air; when given the answer carries energy_wh = C·e_air")
    hoses: list[Hose] | None = Field(
        None, min_length=1, max_length=MAX_CUPS,
        description="one hose per cup to the distributor (docs/model.md §9): their flow resistance counts; "
                    "dead_volume_cm3 stays the system's whole volume. Omitted: no resistance")
    operation: OperationSpec | None = Field(None, description="how the gripper runs over a year: the answer "
                                                              "then carries per_year (docs/model.md §10)")


class CupSpec(StrictInput):
    """One cup: ``diameter_mm`` or ``gripper_id``; ``ngoi`` or ``surface_class`` (needs ``gripper_id``;
    default nGOI 1 = the manufacturer's value); ``position_mm`` in the grip plane (needed by the
    rigid distribution)."""

    diameter_mm: CupDiameterMm | None = None
    gripper_id: RowId | None = None
    ngoi: Ngoi | None = None
    surface_class: SurfaceClassName | None = None
    position_mm: PositionMm | None = None


class HoldingForceRequest(CalculatorLoad):
    """What must be held and by which cups. With every cup's position the answer is docs/model.md
    §11's (falling off and slipping per cup, the worst direction of ``lateral_acceleration_m_s2``);
    without positions §1's sum rule on F_req."""

    cups: list[CupSpec] = Field(min_length=1, max_length=MAX_CUPS)
    center_of_mass_mm: PositionMm | None = Field(
        None, description="where the load acts, in the frame of the positions; its z is the depth below the grip "
                          "plane (negative into the part), default 0; default the origin")
    distribution: nullable_enum(Distribution) = Field(
        None, description="rigid (needs every position) or sum; default rigid when all positions are given")
    ambient_mbar: AmbientMbar = AMBIENT_DEFAULT


class GridPressureRange(StrictInput):
    start: VacuumMbar
    stop: VacuumMbar
    step: PressureStepMbar


class GridConfiguration(StrictInput):
    """One candidate configuration, given explicitly.

    Cups: ``gripper_id`` (diameter, area, internal volume and, with the request's
    ``roughness_rz_um``, the leak rate from the tables) or ``diameter_mm`` + ``leak_rate_mbar_s``
    (+ ``cup_internal_volume_cm3`` when the dead volume comes from positions).
    Count: ``cup_count`` or the length of ``positions_mm``. Dead volume: ``dead_volume_cm3`` or
    from ``positions_mm`` (docs/model.md §2). nGOI: ``ngoi`` (one value or one per cup) or
    ``surface_class`` (one or one per cup, needs ``gripper_id``); default 1.
    """

    name: str | None = Field(None, max_length=100)
    cup_count: CupCount | None = None
    gripper_id: RowId | None = None
    diameter_mm: CupDiameterMm | None = None
    leak_rate_mbar_s: LeakRateMbarS | None = None
    leak_reference_volume_cm3: LeakReferenceVolumeCm3 | None = None
    cup_internal_volume_cm3: CupInternalVolumeCm3 | None = None
    ngoi: Ngoi | list[Ngoi] | None = None
    surface_class: SurfaceClassName | list[SurfaceClassName] | None = None
    positions_mm: list[PositionMm] | None = Field(None, min_length=1, max_length=MAX_CUPS)
    dead_volume_cm3: DeadVolumeCm3 | None = None
    ejector_id: RowId | None = Field(None, description="overrides the request's ejector for this one")


class GridReference(StrictInput):
    """Reference mode (the paper's): this configuration holds the part at ``target_mbar``."""

    configuration: GridConfiguration
    target_mbar: TargetMbar = Field(description="Δp_ref")


class GridRequest(InlineEjector):
    configurations: list[GridConfiguration] = Field(min_length=1, max_length=64)
    reference: GridReference | None = Field(None, description="reference mode (exactly one of reference, load)")
    load: CalculatorLoad | None = Field(None, description="load mode")
    reference_index: int | None = Field(None, ge=0, description="load mode: the configuration to save against")
    distribution: nullable_enum(Distribution) = Field(
        None, description="default: sum in reference mode; in load mode rigid where positions are given")
    center_of_mass_mm: PositionMm | None = Field(None, description="load point and distributor position")
    roughness_rz_um: RoughnessRzUm | None = None
    leak_scaling: LeakScaling = "inverse"
    target_mbar: GridPressureRange
    minimum_mbar: GridPressureRange
    process_time_s: ProcessTimeS
    ambient_mbar: AmbientMbar = AMBIENT_DEFAULT
    evacuation_factor: EvacuationFactor = EVACUATION_FACTOR_DEFAULT
    hose_inner_diameter_mm: HoseInnerDiameterMm = HOSE_INNER_DIAMETER_DEFAULT
    extra_hose_length_mm: ExtraHoseLengthMm = EXTRA_HOSE_LENGTH_DEFAULT
    hose_resistance: bool = Field(
        False, description="count the flow resistance of each cup's hose, laid from its position to the "
                           "distributor (center_of_mass_mm) as the dead volume lays it (docs/model.md §9), as a "
                           "dimensioning does; needs positions_mm. Default off: the paper's model")
    distributor_volume_cm3: DistributorVolumeCm3 = DISTRIBUTOR_VOLUME_DEFAULT
    fitting_volume_cm3: FittingVolumeCm3 = FITTING_VOLUME_DEFAULT
    air_specific_energy_kwh_per_m3: AirSpecificEnergy | None = None
    operation: OperationSpec | None = Field(None, description="how the gripper runs over a year: the best "
                                                              "cells then carry per_year (docs/model.md §10)")


class JawForceRequest(StrictInput):
    """Two jaws gripping by friction (seed 000 Eq. 2): ``F_G = S·F_res / (2(μ cos α − sin α))``,
    F_res = m·|g + a| (a along gravity, as the load cases read it)."""

    mass_kg: MassKg
    acceleration_m_s2: float = Field(DEFAULT_ACCELERATION_M_S2, ge=-1000.0, le=1000.0,
                                     description="along gravity; 25 m/s² = emergency stop (Seegräber)")
    gravity_m_s2: float = Field(STANDARD_GRAVITY_M_S2, gt=0.0, le=100.0)
    safety_factor: SafetyFactor = DEFAULT_SAFETY_FACTOR
    friction_coefficient: FrictionCoefficient = DEFAULT_FRICTION_COEFFICIENT
    jaw_angle_deg: JawAngleDeg = 0.0


class ContactSpec(StrictInput):
    """One contact of a finger or jaw: where, its inward normal (into the part), its friction."""

    position_mm: PositionMm = Field(description="[x, y, z] in the grip frame (z 0 when only [x, y])")
    normal: DirectionVector = Field(description="inward: the direction the finger presses the part")
    friction_coefficient: FrictionCoefficient = DEFAULT_FRICTION_COEFFICIENT


class ContactForcesRequest(StrictInput):
    """The least gripping force F_G of one drive (every normal force equal to it) that holds the
    load through these contacts (docs/model.md §11, seed 003's grasp matrix)."""

    contacts: list[ContactSpec] = Field(min_length=1, max_length=MAX_CONTACTS)
    mass_kg: MassKg
    acceleration_vector_m_s2: AccelerationVectorM_S2 = Field(default_factory=lambda: [0.0, 0.0, 0.0])
    gravity_vector_m_s2: GravityVectorM_S2 = Field(default_factory=lambda: list(DEFAULT_GRAVITY_VECTOR_M_S2))
    center_of_mass_mm: PositionMm | None = Field(None, description="where the load acts; default the origin")
    safety_factor: SafetyFactor = Field(DEFAULT_SAFETY_FACTOR, description="S on the whole wrench")


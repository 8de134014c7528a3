"""The dimensioning request, shared by the REST API and the CLI. Strict like every input; every
bound and default is :mod:`gripdb.parameters`'."""

from __future__ import annotations



from pydantic import Field, field_validator, model_validator

from gripdb import parameters as P
from gripdb.calculation.loads import HandlingLoad
from gripdb.validation import cross_field_error


class PressureRange(P.StrictInput):
    """An axis of the pressure grid, mbar: start, start + step, … ≤ stop."""

    start: P.VacuumMbar
    stop: P.VacuumMbar
    step: P.PressureStepMbar

    @model_validator(mode="after")
    def _order(self) -> PressureRange:
        if self.stop < self.start:
            raise cross_field_error(f"stop ({self.stop}) must not be below start ({self.start})", "stop", "start")
        if (self.stop - self.start) / self.step >= P.MAX_AXIS_POINTS:
            raise cross_field_error(f"more than {P.MAX_AXIS_POINTS} points on one pressure axis", "step")
        return self


class PressureGrid(P.StrictInput):
    target_mbar: PressureRange = PressureRange(start=300, stop=800, step=10)
    minimum_mbar: PressureRange = PressureRange(start=100, stop=790, step=10)


class ReferenceSpec(P.StrictInput):
    """The reference design (the paper's n0 cups of d0, holding the part at Δp_ref)."""

    cup_count: P.PlacedCupCount
    gripper_id: P.RowId | None = None
    diameter_mm: P.CupDiameterMm | None = None
    target_mbar: P.TargetMbar = Field(description="Δp_ref")

    @model_validator(mode="after")
    def _one_gripper(self) -> ReferenceSpec:
        if (self.gripper_id is None) == (self.diameter_mm is None):
            raise cross_field_error("give exactly one of gripper_id or diameter_mm", "gripper_id", "diameter_mm")
        return self


class LoadSpec(HandlingLoad):
    """What must be held, from the handling task (docs/model.md §1): a vendor load case or seed 000
    Eq. 1, read exactly as the calculators read it (:func:`gripdb.calculation.loads.required_force_n`)."""

    mass_kg: P.MassKg | None = Field(default=None, description="default: the part's mass_kg")
    distribution: P.nullable_enum(P.Distribution) = Field(
        default=None, description="default rigid (the placed cups' positions are known)")


class HoseSpec(P.StrictInput):
    inner_diameter_mm: P.HoseInnerDiameterMm = Field(P.HOSE_INNER_DIAMETER_DEFAULT,
                                                      description="the hoses' inner diameter ID, mm")
    extra_length_mm: P.ExtraHoseLengthMm = Field(P.EXTRA_HOSE_LENGTH_DEFAULT,
                                                 description="L_extra, hose length added to each cup's, mm")
    distributor_volume_cm3: P.DistributorVolumeCm3 = Field(P.DISTRIBUTOR_VOLUME_DEFAULT,
                                                           description="V_dist, the distributor's volume, cm³")
    fitting_volume_cm3: P.FittingVolumeCm3 = Field(P.FITTING_VOLUME_DEFAULT,
                                                   description="V_fitting, each cup's fitting volume, cm³")
    resistance: bool = Field(True, description="count the hoses' flow resistance (docs/model.md §9); false: "
                                               "their volume only, the paper's model")


class GASpec(P.StrictInput):
    population: P.Population = Field(P.POPULATION_DEFAULT, description="individuals per generation")
    generations: P.Generations = Field(P.GENERATIONS_DEFAULT, description="most generations")
    stall_generations: P.Generations = Field(P.STALL_GENERATIONS_DEFAULT,
                                             description="generations without improvement that end the run")
    weights: P.Weights = Field(P.WEIGHTS_DEFAULT, description="weights of f1 (springs), f2 (centre), f3 (holding "
                                                              "force) in the fitness")
    clearance_mm: P.ClearanceMm = Field(P.CLEARANCE_DEFAULT, description="least gap between two cups' rims, mm")
    r_max_mm: P.RMaxMm | None = Field(
        default=None, description="confinement radius; default half the radius of a disc of the segment's area")


class PlacementOptions(P.StrictInput):
    """How each (n, gripper) is placed (docs/model.md §6.8–6.9) and its hoses laid (§2)."""

    hose: HoseSpec = HoseSpec()
    ga: GASpec = GASpec()
    geometry: P.GeometryOptions = P.GeometryOptions()
    seed: P.Seed = Field(0, description="seed of the GA and the robustness samples: the same seed, the same answer")
    segmentation_variants: P.Variants = Field(P.VARIANTS_DEFAULT, description="segmentation variants the GA "
                                                                              "starts from, the best kept (§6.7)")
    leak_scaling: P.LeakScaling = Field("inverse", description="the system leak rate over the dead volume V: "
                                                               "inverse (a fixed throughput, ∝ 1/V) or linear (§3)")
    robustness_samples: P.RobustnessSamples = Field(P.ROBUSTNESS_SAMPLES_DEFAULT, description=(
        "perturbed placements judged per configuration (§6.9; 0: none)"))
    placement_tolerance_mm: P.PlacementToleranceMm = Field(P.PLACEMENT_TOLERANCE_DEFAULT, description=(
        "σ of each cup's placement error in the robustness samples, mm"))


class DimensioningRequest(PlacementOptions):
    part_id: P.RowId
    cup_counts: list[P.PlacedCupCount] = Field(min_length=1, max_length=P.MAX_PLACED_CUPS,
                                               description="the cup counts n to try")
    gripper_ids: list[P.RowId] | None = Field(None, min_length=1, max_length=32, description=(
        "the grippers to try, by table id (or diameters_mm)"))
    diameters_mm: list[P.CupDiameterMm] | None = Field(None, min_length=1, max_length=32, description=(
        "the cup diameters d to try, mm: the table's gripper of each (or gripper_ids)"))
    ejector_ids: list[P.RowId] | None = Field(None, min_length=1, max_length=32, description=(
        "the ejectors to try, by table id; default every ejector of the table"))
    reference: ReferenceSpec | None = None
    load: LoadSpec | None = None
    pressure_grid: PressureGrid = PressureGrid()
    process_time_s: P.ProcessTimeS = P.PROCESS_TIME_DEFAULT
    roughness_rz_um: P.RoughnessRzUm | None = None
    ambient_mbar: P.AmbientMbar = P.AMBIENT_DEFAULT
    evacuation_factor: P.EvacuationFactor = P.EVACUATION_FACTOR_DEFAULT
    min_robustness: P.MinRobustness = P.MIN_ROBUSTNESS_DEFAULT
    hose_inner_diameters_mm: list[P.HoseInnerDiameterMm] | None = Field(
        None, min_length=1, max_length=P.MAX_HOSE_SIZES,
        description="hose sizes to compare (docs/model.md §9.3): each a dimension of the configuration beside n, "
                    "d and the ejector; default the one hose.inner_diameter_mm (which the reference design keeps)")
    operation: P.OperationSpec | None = Field(
        None, description="how the gripper runs over a year: configurations then carry per_year and "
                          "savings_per_year (docs/model.md §10)")

    @model_validator(mode="after")
    def _choices(self) -> DimensioningRequest:
        if (self.gripper_ids is None) == (self.diameters_mm is None):
            raise cross_field_error("give exactly one of gripper_ids or diameters_mm", "gripper_ids", "diameters_mm")
        if self.reference is None and self.load is None:
            raise cross_field_error("give reference (the paper's mode) and/or load (what must be held)",
                                    "reference", "load")
        return self

    @field_validator("cup_counts", "gripper_ids", "diameters_mm", "ejector_ids", "hose_inner_diameters_mm")
    @classmethod
    def _distinct(cls, values):
        # one task per (n, gripper): a repeated value would only compute the same thing twice
        if values is not None:
            repeated = sorted({v for v in values if values.count(v) > 1})
            if repeated:
                raise ValueError(f"has duplicates: {repeated}")
        return values

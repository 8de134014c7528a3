"""The dimensioning request, shared by the REST API and the CLI. Strict like every input."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from gripdb.catalog.schemas import RowId
from gripdb.loads import HandlingLoad
from gripdb.validation import cross_field_error


class _In(BaseModel):
    model_config = ConfigDict(strict=True, extra="forbid", allow_inf_nan=False)


class PressureRange(_In):
    """An axis of the pressure grid, mbar: start, start + step, … ≤ stop."""

    start: Annotated[float, Field(ge=0, lt=1013.25)]
    stop: Annotated[float, Field(ge=0, lt=1013.25)]
    step: Annotated[float, Field(gt=0, le=1000)]

    @model_validator(mode="after")
    def _order(self):
        if self.stop < self.start:
            raise cross_field_error(f"stop ({self.stop}) must not be below start ({self.start})", "stop", "start")
        if (self.stop - self.start) / self.step > 2000:
            raise cross_field_error("more than 2000 points on one pressure axis", "step")
        return self


class PressureGrid(_In):
    target_mbar: PressureRange = PressureRange(start=300, stop=800, step=10)
    minimum_mbar: PressureRange = PressureRange(start=100, stop=790, step=10)


class ReferenceSpec(_In):
    """The reference design (the paper's n0 cups of d0, holding the part at Δp_ref)."""

    cup_count: Annotated[int, Field(ge=1, le=24)]
    gripper_id: RowId | None = None
    diameter_mm: Annotated[float, Field(gt=0, le=500)] | None = None
    # ≥ 1 mbar: a reference held at 5e-324 mbar needs no force, and any layout "saved" against it
    target_mbar: Annotated[float, Field(ge=1, lt=1013.25)]

    @model_validator(mode="after")
    def _one_gripper(self):
        if (self.gripper_id is None) == (self.diameter_mm is None):
            raise cross_field_error("give exactly one of gripper_id or diameter_mm", "gripper_id", "diameter_mm")
        return self


class LoadSpec(HandlingLoad):
    """What must be held, from the handling task (MODEL.md §1): a vendor load case or seed 000
    Eq. 1, read exactly as the calculators read it (:func:`gripdb.loads.required_force_n`)."""

    mass_kg: Annotated[float, Field(ge=1e-6, le=10000)] | None = Field(
        default=None, description="default: the part's mass_kg")
    distribution: Literal["sum", "rigid"] = "rigid"


class HoseSpec(_In):
    # ≥ 0.5 mm: the model counts a hose's volume, not its flow resistance, so a hair-thin hose
    # would look like a saving (5e-324 mm "won" with less air than the 6 mm default)
    inner_diameter_mm: Annotated[float, Field(ge=0.5, le=100)] = 6.0
    extra_length_mm: Annotated[float, Field(ge=0, le=100000)] = 100.0
    distributor_volume_cm3: Annotated[float, Field(ge=0, le=100000)] = 40.0
    fitting_volume_cm3: Annotated[float, Field(ge=0, le=10000)] = 0.0


class GASpec(_In):
    population: Annotated[int, Field(ge=4, le=1000)] = 80
    generations: Annotated[int, Field(ge=1, le=5000)] = 150
    stall_generations: Annotated[int, Field(ge=1, le=5000)] = 30
    weights: Annotated[list[Annotated[float, Field(ge=0, le=1000)]], Field(min_length=3, max_length=3)] = [1.0, 1.0, 1.0]
    clearance_mm: Annotated[float, Field(ge=0, le=1000)] = 5.0
    r_max_mm: Annotated[float, Field(gt=0, le=5000)] | None = Field(
        default=None, description="confinement radius; default half the radius of a disc of the segment's area")


class GeometryOptions(_In):
    grip_side: Literal["auto", "+z", "-z"] | None = Field(default=None, description="default: the part's")
    tilt_limit_deg: Annotated[float, Field(gt=0, le=89)] | None = None
    edge_margin_mm: Annotated[float, Field(ge=0, le=500)] | None = None
    tolerance_zone_mm: Annotated[float, Field(ge=0, le=500)] | None = None
    pitch_mm: Annotated[float, Field(ge=0.25, le=50)] | None = None


class DimensioningRequest(_In):
    part_id: RowId
    cup_counts: Annotated[list[Annotated[int, Field(ge=1, le=24)]], Field(min_length=1, max_length=24)]
    gripper_ids: Annotated[list[RowId], Field(min_length=1, max_length=32)] | None = None
    diameters_mm: Annotated[list[Annotated[float, Field(gt=0, le=500)]], Field(min_length=1, max_length=32)] | None = None
    ejector_ids: Annotated[list[RowId], Field(min_length=1, max_length=32)] | None = None
    reference: ReferenceSpec | None = None
    load: LoadSpec | None = None
    pressure_grid: PressureGrid = PressureGrid()
    process_time_s: Annotated[float, Field(gt=0, le=86400)] = 2.0
    roughness_rz_um: Annotated[float, Field(ge=0, le=1000)] | None = None
    ambient_mbar: Annotated[float, Field(gt=500, le=1100)] = 1013.25
    evacuation_factor: Annotated[float, Field(ge=1, le=10)] = 1.3
    leak_scaling: Literal["inverse", "linear"] = "inverse"
    hose: HoseSpec = HoseSpec()
    ga: GASpec = GASpec()
    geometry: GeometryOptions = GeometryOptions()
    seed: Annotated[int, Field(ge=0, le=2**31 - 1)] = 0
    segmentation_variants: Annotated[int, Field(ge=1, le=32)] = 4
    robustness_samples: Annotated[int, Field(ge=0, le=10000)] = 200
    placement_tolerance_mm: Annotated[float, Field(ge=0, le=100)] = 2.0

    @model_validator(mode="after")
    def _choices(self):
        if (self.gripper_ids is None) == (self.diameters_mm is None):
            raise cross_field_error("give exactly one of gripper_ids or diameters_mm", "gripper_ids", "diameters_mm")
        if self.reference is None and self.load is None:
            raise cross_field_error("give reference (the paper's mode) and/or load (what must be held)",
                                    "reference", "load")
        return self

    @field_validator("cup_counts", "gripper_ids", "diameters_mm", "ejector_ids")
    @classmethod
    def _distinct(cls, values):
        # one task per (n, gripper): a repeated value would only compute the same thing twice
        if values is not None:
            repeated = sorted({v for v in values if values.count(v) > 1})
            if repeated:
                raise ValueError(f"has duplicates: {repeated}")
        return values

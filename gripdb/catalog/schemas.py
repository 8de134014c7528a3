"""Row schemas of the data tables, shared by the REST API, CSV import and the CLI.

Inputs are strict: unknown fields rejected, no ``true`` for a float, no ``"1.5"`` in JSON,
no non-finite numbers. Units are in the names.
"""

from __future__ import annotations

import datetime as dt
import math
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, computed_field, model_validator

from gripdb.parameters import (LEAK_REFERENCE_VOLUME_DEFAULT, MAX_CURVE_POINTS, CupDiameterMm, CurvePoint,
                               CurveSuctionFlowNlMin, CurveVacuumMbar, FlowLMin, LeakReferenceVolumeCm3,
                               MaxSwitchingHz, MaxVacuumMbar, MinHysteresisMbar, Ngoi, RowId, StrictInput,
                               SwitchingTimeS)
from gripdb.text import check_storable
from gripdb.validation import cross_field_error, worded_pattern

# a name starts and ends with a letter, digit or mark, so no name is changed by trimming it
Name = Annotated[str, Field(min_length=1, max_length=128, pattern=worded_pattern(
    r"^[A-Za-z0-9]([A-Za-z0-9 _.\-/+]*[A-Za-z0-9_.\-/+])?$",
    "letters A–Z, a–z, digits and the signs space _ . - / +, starting with a letter or digit and not ending in a "
    "space"))]
# free texts: whatever a lab writes, but nothing the database cannot store (gripdb.text)
Text = Annotated[str, Field(max_length=4000), AfterValidator(check_storable)]
ShortText = Annotated[str, Field(max_length=64), AfterValidator(check_storable)]
SurfaceClassName = Annotated[str, Field(min_length=1, max_length=64, pattern=worded_pattern(
    r"^[a-z][a-z0-9_]*$", "lower-case letters a–z, digits and _, starting with a letter"))]
# Physical floors, not just "> 0", from gripdb.parameters (one definition for the tables and the
# requests): a row of 5e-324 would make every calculation using it underflow. The floors lie far
# below any real suction cup or ejector, so no measurement is refused.
#: an effective suction area, mm² (π·(0.1 mm)²/4 ≈ 0.008 mm²)
EffectiveAreaMm2 = Annotated[float, Field(ge=0.005, le=4e6)]

_In = StrictInput


class _Out(BaseModel):
    model_config = ConfigDict(from_attributes=True, allow_inf_nan=False)
    id: int
    version: int
    created_at: dt.datetime | None = None
    updated_at: dt.datetime | None = None


# --- grippers ---------------------------------------------------------------------------------

class GripperFields(_In):
    name: Name
    family: ShortText = ""
    shape: Literal["circular"] = "circular"
    diameter_mm: CupDiameterMm
    effective_area_mm2: EffectiveAreaMm2 | None = Field(
        default=None, description="Effective suction area; default π·d²/4")
    internal_volume_cm3: Annotated[float, Field(ge=0, le=10000)]
    material: ShortText = ""
    notes: Text = ""


class GripperPatch(_In):
    name: Name | None = None
    family: ShortText | None = None
    shape: Literal["circular"] | None = None
    diameter_mm: CupDiameterMm | None = None
    effective_area_mm2: EffectiveAreaMm2 | None = None
    internal_volume_cm3: Annotated[float, Field(ge=0, le=10000)] | None = None
    material: ShortText | None = None
    notes: Text | None = None


class GripperOut(_Out):
    name: str
    family: str
    shape: str
    diameter_mm: float
    effective_area_mm2: float | None
    internal_volume_cm3: float
    material: str
    notes: str

    @computed_field(description="Area used in F = nGOI·Δp·A: effective_area_mm2, else π·d²/4")
    @property
    def suction_area_mm2(self) -> float:
        return suction_area_mm2(self.diameter_mm, self.effective_area_mm2)


def suction_area_mm2(diameter_mm: float, effective_area_mm2: float | None) -> float:
    """The stored effective area, else the circle's π·d²/4 (docs/model.md §1)."""
    return effective_area_mm2 if effective_area_mm2 is not None else math.pi * diameter_mm ** 2 / 4.0


# --- surface classes ---------------------------------------------------------------------------

class SurfaceClassFields(_In):
    name: SurfaceClassName
    description: Text = ""


class SurfaceClassPatch(_In):
    name: SurfaceClassName | None = None
    description: Text | None = None


class SurfaceClassOut(_Out):
    name: str
    description: str


# --- holding factors (nGOI) ----------------------------------------------------------------------

class HoldingFactorFields(_In):
    gripper_id: RowId
    surface_class: SurfaceClassName
    ngoi: Ngoi
    sample_count: Annotated[int, Field(ge=1, le=1_000_000)] | None = None
    std_dev: Annotated[float, Field(ge=0, le=10)] | None = None
    source: Text = ""


class HoldingFactorPatch(_In):
    gripper_id: RowId | None = None
    surface_class: SurfaceClassName | None = None
    ngoi: Ngoi | None = None
    sample_count: Annotated[int, Field(ge=1, le=1_000_000)] | None = None
    std_dev: Annotated[float, Field(ge=0, le=10)] | None = None
    source: Text | None = None


class HoldingFactorOut(_Out):
    gripper_id: int
    surface_class: str
    ngoi: float
    sample_count: int | None
    std_dev: float | None
    source: str


# --- leakage rates -------------------------------------------------------------------------------

class _RzRange:
    @model_validator(mode="after")
    def _range(self):
        lo, hi = getattr(self, "rz_min_um"), getattr(self, "rz_max_um")
        if lo is not None and hi is not None and not hi > lo:
            raise cross_field_error(f"rz_max_um ({hi}) must exceed rz_min_um ({lo})", "rz_max_um", "rz_min_um")
        return self


class LeakageRateFields(_RzRange, _In):
    gripper_id: RowId
    rz_min_um: Annotated[float, Field(ge=0, le=1000)]
    rz_max_um: Annotated[float, Field(gt=0, le=1000)]
    leak_rate_mbar_s: Annotated[float, Field(ge=0, le=10000)]
    reference_volume_cm3: LeakReferenceVolumeCm3 = LEAK_REFERENCE_VOLUME_DEFAULT
    source: Text = ""


class LeakageRatePatch(_RzRange, _In):
    gripper_id: RowId | None = None
    rz_min_um: Annotated[float, Field(ge=0, le=1000)] | None = None
    rz_max_um: Annotated[float, Field(gt=0, le=1000)] | None = None
    leak_rate_mbar_s: Annotated[float, Field(ge=0, le=10000)] | None = None
    reference_volume_cm3: LeakReferenceVolumeCm3 | None = None
    source: Text | None = None


class LeakageRateOut(_Out):
    gripper_id: int
    rz_min_um: float
    rz_max_um: float
    leak_rate_mbar_s: float
    reference_volume_cm3: float
    source: str


# --- ejectors ------------------------------------------------------------------------------------
# The valve's rules (docs/model.md §8.4) are null where they do not apply; t_sw and h_min are off at 0 too.

class EjectorFields(_In):
    name: Name
    suction_flow_l_min: FlowLMin
    air_consumption_l_min: FlowLMin
    max_vacuum_mbar: MaxVacuumMbar
    switching_time_s: SwitchingTimeS | None = None
    min_hysteresis_mbar: MinHysteresisMbar | None = None
    max_switching_hz: MaxSwitchingHz | None = None
    source: Text = ""


class EjectorPatch(_In):
    name: Name | None = None
    suction_flow_l_min: FlowLMin | None = None
    air_consumption_l_min: FlowLMin | None = None
    max_vacuum_mbar: MaxVacuumMbar | None = None
    switching_time_s: SwitchingTimeS | None = None
    min_hysteresis_mbar: MinHysteresisMbar | None = None
    max_switching_hz: MaxSwitchingHz | None = None
    source: Text | None = None


class CurvePointOut(BaseModel):
    vacuum_mbar: float
    suction_flow_nl_min: float


class EjectorOut(_Out):
    name: str
    suction_flow_l_min: float
    air_consumption_l_min: float
    max_vacuum_mbar: float
    switching_time_s: float | None
    min_hysteresis_mbar: float | None
    max_switching_hz: float | None
    source: str
    curve: list[CurvePointOut] | None = Field(
        default=None, description="the ejector's rows of ejector-curve-points, ordered by vacuum; null: none "
                                  "(the constant model of suction_flow_l_min)")
    curve_complete: bool | None = Field(
        default=None, description="whether the curve is one a calculation can use (starts at 0 mbar, vacuum "
                                  "increasing, flow never increasing, last flow 0); null without a curve")


# --- ejector curve points (docs/model.md §8.1) -----------------------------------------------------

class EjectorCurvePointFields(_In):
    ejector_id: RowId
    vacuum_mbar: CurveVacuumMbar
    suction_flow_nl_min: CurveSuctionFlowNlMin
    source: Text = ""


class EjectorCurvePointPatch(_In):
    ejector_id: RowId | None = None
    vacuum_mbar: CurveVacuumMbar | None = None
    suction_flow_nl_min: CurveSuctionFlowNlMin | None = None
    source: Text | None = None


class EjectorCurvePointOut(_Out):
    ejector_id: int
    vacuum_mbar: float
    suction_flow_nl_min: float
    source: str


class CurvePointWrite(CurvePoint):
    """A point of ``PUT /v1/ejectors/{id}/curve``: the row it becomes, without its ejector."""

    source: Text = ""


class CurveWrite(_In):
    """The whole curve of one ejector, replacing its rows of ejector-curve-points; [] removes it."""

    curve: Annotated[list[CurvePointWrite], Field(max_length=MAX_CURVE_POINTS)]


class CurveOut(BaseModel):
    """An ejector's curve, with whether a calculation can use it and, if not, why."""

    ejector_id: int
    curve: list[CurvePointOut] | None
    curve_complete: bool | None
    problems: list[dict[str, Any]] = Field(default_factory=list, description="what keeps an incomplete curve "
                                                                             "from being used, point by point")

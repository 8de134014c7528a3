"""Request parameters: one definition of each, with its unit, bounds and default.

Every operation that takes a parameter of a given name and meaning (the calculators, the
dimensioning jobs, the part routes, the CLI) takes it from here, so its bounds and its default
cannot drift apart between operations; ``tests/api/test_parameters.py`` reads the OpenAPI document
and fails when two fields of one name disagree. Defaults are the numeric core's constants.

The bounds are physical floors and ceilings, generous for any real gripper and tight enough that
nothing valid overflows a float64:

- ambient pressure 500–1100 mbar: sea level ± weather up to ≈ 5 000 m altitude;
- a vacuum (``*_mbar`` other than ambient) at most 1100 mbar, and below the request's ambient
  pressure (checked where both are known, :mod:`gripdb.calculation`);
- a hose of at least 0.5 mm inner diameter (the thinnest vacuum tubing sold is 2 mm);
- a mass of at least 1 mg, a holding process of at most a day.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, Optional, get_args

from pydantic import BaseModel, ConfigDict, Field, WithJsonSchema

from gripdb.core import volume
from gripdb.core.geometry.params import GeometryParams
from gripdb.core.placement import ga, problem, robustness
from gripdb.core.pneumatics import DEFAULT_AMBIENT_MBAR, DEFAULT_EVACUATION_FACTOR, DEFAULT_LEAK_REFERENCE_VOLUME_CM3
from gripdb.validation import worded_pattern
from gripdb.core.operation import DEFAULT_AIR_SPECIFIC_ENERGY_KWH_PER_M3, MAX_HOURS_PER_YEAR

#: Largest value of a signed 32-bit integer column: ids beyond it are a 422, not an overflow.
DB_INT_MAX = 2**31 - 1


def nullable_enum(literal: Any) -> Any:
    """``literal | None`` for an optional enum field of a JSON body whose null means "the
    default" (leaving it out says the same), declared as ``{"enum": [..., null]}``: a client
    generator makes that ``Enum | None``, while pydantic's own anyOf [enum, null] becomes a class
    of its own (``…Type0``) per field, and the enum alone (null not declared, but accepted) is a
    request the schema calls invalid and the service takes (schemathesis' ST201)."""
    return Annotated[Optional[literal], WithJsonSchema({"enum": [*get_args(literal), None]})]


class StrictInput(BaseModel):
    """Base of every request body: no ``true`` for a number, no ``"1.5"``, no unknown field, no
    NaN or Infinity."""

    model_config = ConfigDict(strict=True, extra="forbid", allow_inf_nan=False)


RowId = Annotated[int, Field(ge=1, le=DB_INT_MAX)]

# --- pressures, mbar ------------------------------------------------------------------------
MAX_AMBIENT_MBAR = 1100.0
AmbientMbar = Annotated[float, Field(gt=500.0, le=MAX_AMBIENT_MBAR, description="ambient pressure p_a (absolute), mbar")]
AMBIENT_DEFAULT = DEFAULT_AMBIENT_MBAR
#: A vacuum Δp below ambient, mbar (0 allowed: a threshold Δp_min of 0).
VacuumMbar = Annotated[float, Field(ge=0.0, le=MAX_AMBIENT_MBAR)]
#: A target vacuum, mbar: ≥ 1 mbar (a target of 5e-324 mbar holds nothing and saves everything).
TargetMbar = Annotated[float, Field(ge=1.0, le=MAX_AMBIENT_MBAR)]
#: An ejector's maximum vacuum, as data sheets state it: against the standard atmosphere.
MaxVacuumMbar = Annotated[float, Field(ge=1.0, lt=DEFAULT_AMBIENT_MBAR, description="ejector maximum vacuum, mbar")]
PressureStepMbar = Annotated[float, Field(gt=0.0, le=1000.0)]
#: Points of one pressure axis.
MAX_AXIS_POINTS = 2001
EvacuationFactor = Annotated[float, Field(ge=1.0, le=10.0, description="k_ev (≥ 1: no ejector beats its own "
                                                                          "nominal flow), lengthens t_E and t_R")]
EVACUATION_FACTOR_DEFAULT = DEFAULT_EVACUATION_FACTOR

# --- volumes, flows, leaks --------------------------------------------------------------------
DeadVolumeCm3 = Annotated[float, Field(gt=0.0, le=1e7)]
LeakRateMbarS = Annotated[float, Field(ge=0.0, le=1e4, description="pressure-drop rate of ONE cup at the "
                                                                    "leak reference volume, mbar/s")]
LeakReferenceVolumeCm3 = Annotated[float, Field(gt=0.0, le=1e5, description="dead volume at which the leak rate "
                                                                            "was measured, cm³")]
LEAK_REFERENCE_VOLUME_DEFAULT = DEFAULT_LEAK_REFERENCE_VOLUME_CM3
CupInternalVolumeCm3 = Annotated[float, Field(ge=0.0, le=1e4)]
FlowLMin = Annotated[float, Field(ge=1e-3, le=1e5)]
RoughnessRzUm = Annotated[float, Field(ge=0.0, le=1000.0, description="the part's roughness Rz, µm")]
LeakScaling = Literal["inverse", "linear"]
Distribution = Literal["sum", "rigid"]

# --- the ejector's characteristic and its valve (docs/model.md §8.1, §8.4) -------------------------------
#: A point's vacuum Δp_j on an ejector curve, mbar: 0 (the first point) up to the maximum vacuum,
#: which, as ``MaxVacuumMbar``, lies below the standard atmosphere.
CurveVacuumMbar = Annotated[float, Field(ge=0.0, lt=DEFAULT_AMBIENT_MBAR,
                                         description="vacuum Δp_j of a curve point, mbar")]
#: A point's suction flow Q_j, Nl/min: 0 at the maximum vacuum, at most ``FlowLMin``'s ceiling.
CurveSuctionFlowNlMin = Annotated[float, Field(ge=0.0, le=1e5, description="suction flow Q_j at that vacuum, "
                                                                           "normal litres per minute")]
#: Points of one curve: vendors tabulate about ten; the grid's cost grows with the count.
MAX_CURVE_POINTS = 100


class CurvePoint(StrictInput):
    """One point (Δp_j, Q_j) of an ejector characteristic (docs/model.md §8.1); linear between points."""

    vacuum_mbar: CurveVacuumMbar
    suction_flow_nl_min: CurveSuctionFlowNlMin


#: A whole curve as requests give it: ≥ 2 points (0 mbar first, the maximum vacuum with flow 0 last);
#: the order rules are :func:`gripdb.core.pneumatics.curve.validate_curve`'s.
CurvePoints = Annotated[list[CurvePoint], Field(min_length=2, max_length=MAX_CURVE_POINTS)]
#: t_sw, the valve's response added to each switch-on, s (0 or null: rule off, §8.4).
SwitchingTimeS = Annotated[float, Field(ge=0.0, le=10.0, description="valve switching time t_sw added to every "
                                                                     "switch-on, s (0: none)")]
#: h_min, the least hysteresis Δp − Δp_min an air-saving controller accepts, mbar (0 or null: rule off).
MinHysteresisMbar = Annotated[float, Field(ge=0.0, lt=DEFAULT_AMBIENT_MBAR,
                                           description="least hysteresis Δp − Δp_min the controller accepts, "
                                                       "mbar (0: no minimum)")]
#: f_max, the most re-evacuations a second before the controller gives up, Hz (null: rule off).
MaxSwitchingHz = Annotated[float, Field(gt=0.0, le=1000.0, description="most switch-ons per second the "
                                                                      "controller allows, Hz")]

# --- hoses (docs/model.md §2, §9) ----------------------------------------------------------------
#: ≥ 0.5 mm: below any vacuum tubing sold (2 mm is the thinnest); the hose's resistance (§9) makes a
#: thin hose slow, and the floor keeps its closed-form flow far from under- and overflow.
HoseInnerDiameterMm = Annotated[float, Field(ge=0.5, le=100.0)]
#: A hose's length from its cup to the distributor, mm (0: no resistance, §9.1).
HoseLengthMm = Annotated[float, Field(ge=0.0, le=1e5, description="hose length ℓ from the cup to the "
                                                                  "distributor, mm")]
#: Hose sizes one dimensioning may compare (each a dimension beside n, d and the ejector, §9.3).
MAX_HOSE_SIZES = 8

HOSE_INNER_DIAMETER_DEFAULT = volume.DEFAULT_HOSE_INNER_DIAMETER_MM
ExtraHoseLengthMm = Annotated[float, Field(ge=0.0, le=1e5)]
EXTRA_HOSE_LENGTH_DEFAULT = volume.DEFAULT_EXTRA_HOSE_LENGTH_MM
DistributorVolumeCm3 = Annotated[float, Field(ge=0.0, le=1e5)]
DISTRIBUTOR_VOLUME_DEFAULT = volume.DEFAULT_DISTRIBUTOR_VOLUME_CM3
FittingVolumeCm3 = Annotated[float, Field(ge=0.0, le=1e4)]
FITTING_VOLUME_DEFAULT = volume.DEFAULT_FITTING_VOLUME_CM3


class Hose(StrictInput):
    """One cup's hose to the distributor (docs/model.md §9.1): resistance and volume."""

    inner_diameter_mm: HoseInnerDiameterMm
    length_mm: HoseLengthMm

# --- jobs ---------------------------------------------------------------------------------------
#: Jobs one recalculation may name (``job_ids``); more is "all" or "stale" without a list.
MAX_RECALCULATION_JOBS = 1000
JobId = Annotated[str, Field(min_length=1, max_length=64, description="a dimensioning's id")]


# --- cups and loads ---------------------------------------------------------------------------
CupDiameterMm = Annotated[float, Field(ge=0.1, le=2000.0)]
Ngoi = Annotated[float, Field(ge=0.001, le=1.5, description="force on this geometry / manufacturer's force")]
SurfaceClassName = Annotated[str, Field(min_length=1, max_length=64)]
#: Cups counted by a calculator (no placement).
MAX_CUPS = 1000
#: Cups placed by the genetic algorithm: its cost grows with n², and no real gripper has more.
MAX_PLACED_CUPS = 24
PlacedCupCount = Annotated[int, Field(ge=1, le=MAX_PLACED_CUPS)]
MassKg = Annotated[float, Field(ge=1e-6, le=1e4, description="mass of the part, kg (≥ 1 mg)")]
ProcessTimeS = Annotated[float, Field(gt=0.0, le=86400.0, description="holding duration t_P from the start of "
                                                                      "evacuation, s")]
PROCESS_TIME_DEFAULT = 2.0
Coordinate = Annotated[float, Field(ge=-1e5, le=1e5)]
PositionMm = Annotated[list[Coordinate], Field(min_length=2, max_length=3)]
AirSpecificEnergy = Annotated[float, Field(ge=0.0, le=10.0, description="e_air, kWh per normal m³")]

# Loads as vectors in the grip frame (docs/model.md §11). Bounds as the scalar form's: an
# acceleration component within ±1000 m/s² (100 g), gravity within ±100 m/s² per component.
AccelerationVectorM_S2 = Annotated[list[Annotated[float, Field(ge=-1000.0, le=1000.0)]],
                                   Field(min_length=3, max_length=3, description="[a_x, a_y, a_z] in the grip "
                                                                                  "frame, m/s²")]
GravityVectorM_S2 = Annotated[list[Annotated[float, Field(ge=-100.0, le=100.0)]],
                              Field(min_length=3, max_length=3, description="[g_x, g_y, g_z] in the grip frame, "
                                                                             "m/s² (default [0, 0, -9.81])")]
LateralAccelerationM_S2 = Annotated[float, Field(ge=0.0, le=1000.0, description=(
    "any in-plane acceleration up to this, m/s²: the worst of the 16 directions 2πk/16 (docs/model.md §11)"))]
SafetyFactor = Annotated[float, Field(ge=1.0, le=100.0)]
#: μ of a cup or a jaw on the part: ≥ 0.01, below any real pair (lubricated steel ≈ 0.05), which keeps
#: F/μ and its moments far from overflowing.
FrictionCoefficient = Annotated[float, Field(ge=0.01, le=5.0, description="μ")]
#: Angle between a jaw's gripping plane and the gripping direction's normal (seed 000 Eq. 2; 0 = parallel).
JawAngleDeg = Annotated[float, Field(ge=0.0, lt=90.0, description="α, 0° = parallel jaws")]
#: Cups the open holding-force calculator solves by docs/model.md §11's LP when a load lies in the
#: grip plane (≈ 20 ms for 100 cups and 16 directions; 1000 cups take 1.6 s). Loads normal to the
#: plane need no LP and keep MAX_CUPS.
MAX_SECTION_11_CUPS = 100
#: Contacts of one grasp: fingers or jaw contact points (a grasp matrix of 6 × 16·m columns).
MAX_CONTACTS = 64
DirectionVector = Annotated[list[Annotated[float, Field(ge=-1e3, le=1e3)]],
                            Field(min_length=3, max_length=3, description="a direction; normalised, not zero")]
AIR_SPECIFIC_ENERGY_DEFAULT = DEFAULT_AIR_SPECIFIC_ENERGY_KWH_PER_M3


class OperationSpec(StrictInput):
    """How the gripper runs over a year (docs/model.md §10): the answer then carries ``per_year``
    (air, energy, cost, CO₂) and ``savings_per_year``. Price and CO₂ factor have no default: they
    are the caller's figures (cost and CO₂ null where not given)."""

    cycles_per_hour: Annotated[float, Field(ge=0.0, le=36_000.0, description="handling cycles per hour and "
                                                                            "gripper")]
    hours_per_year: Annotated[float, Field(ge=0.0, le=MAX_HOURS_PER_YEAR, description="operating hours a year")]
    grippers: Annotated[int, Field(ge=1, le=1_000_000, description="identical grippers in the fleet")] = 1
    air_specific_energy_kwh_per_m3: AirSpecificEnergy = AIR_SPECIFIC_ENERGY_DEFAULT
    price_per_kwh: Annotated[float, Field(ge=0.0, le=1000.0, description="energy price per kWh")] | None = None
    currency: Annotated[str, Field(pattern=worded_pattern(r"^[A-Z]{3}$", "three capital letters (an ISO 4217 code "
                                                                            "such as EUR)"),
                                    description="ISO 4217 code, e.g. EUR")] | None = None
    co2_kg_per_kwh: Annotated[float, Field(ge=0.0, le=10.0, description="grid emission factor, kg CO₂ per "
                                                                        "kWh")] | None = None

# --- the genetic algorithm (docs/model.md §6.8) -------------------------------------------------------
Population = Annotated[int, Field(ge=4, le=1000)]
POPULATION_DEFAULT = ga.DEFAULT_POPULATION
Generations = Annotated[int, Field(ge=1, le=5000)]
GENERATIONS_DEFAULT = ga.DEFAULT_GENERATIONS
STALL_GENERATIONS_DEFAULT = ga.DEFAULT_STALL_GENERATIONS
Weights = Annotated[list[Annotated[float, Field(ge=0.0, le=1000.0)]], Field(min_length=3, max_length=3)]
WEIGHTS_DEFAULT = list(problem.DEFAULT_WEIGHTS)
ClearanceMm = Annotated[float, Field(ge=0.0, le=1000.0)]
CLEARANCE_DEFAULT = problem.DEFAULT_CLEARANCE_MM
RMaxMm = Annotated[float, Field(gt=0.0, le=5000.0)]
Seed = Annotated[int, Field(ge=0, le=2**31 - 1)]
Variants = Annotated[int, Field(ge=1, le=32)]
VARIANTS_DEFAULT = 4
RobustnessSamples = Annotated[int, Field(ge=0, le=10000)]
ROBUSTNESS_SAMPLES_DEFAULT = 200
PlacementToleranceMm = Annotated[float, Field(ge=0.0, le=100.0)]
PLACEMENT_TOLERANCE_DEFAULT = robustness.DEFAULT_TOLERANCE_MM
#: The share of the perturbed placements (docs/model.md §6.9) in which the chosen Δp_min must
#: hold: the requirement is the perturbed layouts' Δp_req at this quantile (never below the
#: nominal layout's). 0 = the nominal layout only (the paper's rule); 1 = every sampled layout.
MinRobustness = Annotated[float, Field(ge=0.0, le=1.0, description=(
    "share of the perturbed placements in which the chosen Δp_min must hold (0 = the nominal layout only)"))]
MIN_ROBUSTNESS_DEFAULT = 0.95

# --- geometry (docs/model.md §6.4–6.5); None = the part's or the pipeline's default ----------------------
GripSide = Literal["auto", "+z", "-z"]
TiltLimitDeg = Annotated[float, Field(gt=0.0, le=89.0)]
MarginMm = Annotated[float, Field(ge=0.0, le=500.0)]
PitchMm = Annotated[float, Field(ge=0.25, le=50.0)]
GEOMETRY_DEFAULTS = GeometryParams()


class GeometryOptions(StrictInput):
    """Geometry parameters a request may set (docs/model.md §6.4–6.5); unset ones are the part's
    (grip side) or the pipeline's defaults."""

    grip_side: nullable_enum(GripSide) = Field(None, description="default: the part's")
    tilt_limit_deg: TiltLimitDeg | None = Field(None, description=f"default {GEOMETRY_DEFAULTS.tilt_limit_deg:g}°")
    edge_margin_mm: MarginMm | None = Field(None, description=f"default {GEOMETRY_DEFAULTS.edge_margin_mm:g} mm")
    tolerance_zone_mm: MarginMm | None = Field(None, description=f"default {GEOMETRY_DEFAULTS.tolerance_zone_mm:g} mm")
    pitch_mm: PitchMm | None = Field(None, description=f"default {GEOMETRY_DEFAULTS.pitch_mm:g} mm")

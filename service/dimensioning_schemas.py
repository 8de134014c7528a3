"""Response bodies of the dimensioning jobs (``/v1/dimensionings``, ``/v1/recalculations``); the
request is :class:`gripdb.jobs.schemas.DimensioningRequest`.

The result is what :func:`gripdb.jobs.compute.assemble` builds (docs/model.md §5) and the engine
stores, with ``timings``; one model per concept (a placement, a configuration, its grid, the
chosen cell, the robustness block), each a :class:`~service.schemas.Document`: a field the
computation gains before it is declared here still reaches the client, and a result stored by an
earlier version without a newer field reads as null there (those fields default to null).
Units are in the field names: pressures mbar, volumes cm³ or normal litres, times s, lengths mm.
"""

from __future__ import annotations

import datetime as dt
from enum import StrEnum
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, Field

from gripdb.jobs.schemas import DimensioningRequest
from gripdb.models.jobs import JobStage, JobStatus
from service.calculation_schemas import BindingCondition, HoldingModel, PerYear, Reason, SavingsPerYear
from service.part_schemas import GeometryParameters, Placement
from service.schemas import Document, Page, documented_as

def _without_nulls(value: Any) -> Any:
    """The JSON value without its null fields, at any depth."""
    if isinstance(value, dict):
        return {k: _without_nulls(v) for k, v in value.items() if v is not None}
    if isinstance(value, list):
        return [_without_nulls(v) for v in value]
    return value


#: The request as the job stored it when it was accepted (not validated again on reading), without
#: its null fields: a null there is "the default", which leaving the field out says too, and some
#: of them (``geometry.grip_side``, ``load.distribution``) are documented as optional enums, which a
#: generated client cannot read a null into.
RequestEcho = Annotated[documented_as(DimensioningRequest), AfterValidator(_without_nulls)]


class EjectorModel(StrEnum):
    """How an ejector's evacuation is computed: ``constant`` suction S with the allowance k_ev
    (docs/model.md §4), or its characteristic ``curve`` Q(Δp) (§8.1)."""

    CONSTANT = "constant"
    CURVE = "curve"


class ConfigurationRole(StrEnum):
    """A configuration the job chooses among (``candidate``) or the reference design."""

    CANDIDATE = "candidate"
    REFERENCE = "reference"


class JobMode(StrEnum):
    """``reference``: the paper's mode, holding as the reference design holds at Δp_ref;
    ``load``: holding the request's load (docs/model.md §1)."""

    REFERENCE = "reference"
    LOAD = "load"


# --------------------------------------------------------------------------------------------
# one configuration × ejector of a job
# --------------------------------------------------------------------------------------------

class ConfigurationGrid(Document):
    """A configuration's (Δp, Δp_min) grid with one ejector (docs/model.md §4–5): 2-D arrays
    indexed [target][minimum] on the axes ``target_mbar`` and ``minimum_mbar``.
    ``air_consumption_l`` and ``ejector_on_time_s`` are null where the cell is infeasible;
    ``reason`` says why (``ok`` where feasible)."""

    target_mbar: list[float] = Field(description="Δp axis, mbar")
    minimum_mbar: list[float] = Field(description="Δp_min axis, mbar")
    air_consumption_l: list[list[float | None]] = Field(description="C per cycle, normal litres (Eq. 10)")
    ejector_on_time_s: list[list[float | None]]
    feasible: list[list[bool]]
    reason: list[list[Reason]]


class GridBestCell(Document):
    """The least-air feasible cell of one configuration × ejector."""

    target_mbar: float
    minimum_mbar: float
    air_consumption_l: float
    ejector_on_time_s: float


class HoldingRule(StrEnum):
    """How a perturbed layout is judged (docs/model.md §6.9): ``rigid``, by its own rigid-body
    Δp_req; ``capacity``, by its Σ nGOI·A against the nominal layout's; ``section_11``, by its own
    falling-off and slipping LP (§11, a load in the grip plane)."""

    RIGID = "rigid"
    CAPACITY = "capacity"
    SECTION_11 = "section_11"


class HoldingOutcome(Document):
    """What holds a configuration in load mode (docs/model.md §11): which condition sets Δp_req,
    at which cup, for which direction of a lateral acceleration, and the depth of the centre of
    mass below the grip plane it was computed with."""

    holding_model: HoldingModel = Field(description="section_11 (falling off and slipping) or section_1 (sum rule)")
    binding: BindingCondition | None = Field(description="falling_off, slipping or nothing_to_hold (null: the sum "
                                                         "rule, or no vacuum holds)")
    binding_cup: int | None = Field(description="the cup that lifts first (falling_off)")
    worst_direction_deg: float | None = Field(description="the lateral direction that needs the most vacuum")
    falling_off_vacuum_mbar: float | None = Field(description="the least vacuum at which every seal stays pressed")
    infeasible: str | None = Field(description="why no vacuum holds the nominal layout")
    center_of_mass_depth_mm: float | None = Field(description="h: the centre of mass below the grip plane, mm")


class Robustness(Document):
    """How the placement holds when every cup lands off its planned position by σ =
    ``tolerance_mm`` (docs/model.md §6.9), judged over ``samples`` perturbed layouts. The fields
    after ``tolerance_mm`` are null in results computed before the robust requirement existed."""

    share: float | None = Field(description="share of the perturbed layouts that hold at the chosen Δp_min "
                                            "(null: no feasible cell)")
    feasible_share: float = Field(description="share with every cup on a feasible centre")
    samples: int
    tolerance_mm: float
    share_at_any_vacuum: float | None = Field(
        None, description="share that holds at some vacuum: the most any Δp_min achieves")
    holding_rule: HoldingRule | None = None
    min_robustness: float | None = Field(None, description="the share asked (the request's min_robustness; 0: "
                                                           "nominal only)")
    required_minimum_mbar_nominal: float | None = Field(None, description="Δp_req of the planned layout")
    required_minimum_mbar_robust: float | None = Field(
        None, description="Δp_req holding in min_robustness of the layouts (null when min_robustness is 0, or when "
                          "too few hold at any vacuum, which note says)")
    note: str | None = Field(None, description="what the robust requirement could not do, in words")


class ConfigurationResult(Document):
    """One (n, gripper) configuration with one ejector: its placement, dead volume V and system
    leak rate L_sys (§2–3), requirement Δp_req (§1), grid and least-air cell. A configuration that
    could not be placed is listed once, with ``feasible`` false, the ``reason`` and the GA's best
    try, and no ejector, grid or numbers. ``grid`` is null in the summary view
    (``GET /v1/dimensionings/{id}?view=summary``); ``GET …/configurations/{index}/grid`` gives it."""

    role: ConfigurationRole = ConfigurationRole.CANDIDATE
    cup_count: int
    gripper_id: int
    diameter_mm: float
    ejector_id: int | None = Field(description="null for a configuration that could not be placed")
    feasible: bool = Field(description="whether it could be placed (its cells have their own feasibility)")
    reason: str | None = Field(None, description="why it could not be placed")
    placement: Placement
    oversizing_factor: float | None = Field(None, description="k = Σ nGOI·A / Σ_ref nGOI·A0 (reference mode)")
    required_minimum_mbar: float | None = Field(None, description="Δp_req of the nominal layout")
    unbalanced_moment_nmm: float | None = Field(
        None, description="moment of the load the cups cannot react, N·mm (> 0: the part tilts, no cell is feasible)")
    hose_inner_diameter_mm: float | None = Field(
        None, description="the hoses' size of this configuration (docs/model.md §9.3; null: no hoses laid)")
    dead_volume_cm3: float | None = None
    system_leak_rate_mbar_s: float | None = None
    ejector_model: EjectorModel | None = None
    reachable_vacuum_mbar: float | None = Field(
        None, description="the highest vacuum the ejector reaches against this leak, min(Δp_reach, maximum), §8.3")
    per_year: PerYear | None = Field(None, description="with operation: its best cell over a year, §10")
    savings_per_year: SavingsPerYear | None = Field(None, description="with operation: its best cell's savings, §10")
    continuous_air_consumption_l: float | None = Field(None, description="the ejector on for all of t_P")
    grid: ConfigurationGrid | None = None
    best_cell: GridBestCell | None = Field(None, description="null: no feasible cell")
    robustness: Robustness | None = Field(None, description="null: not sampled (robustness_samples = 0)")
    holding: HoldingOutcome | None = Field(None, description="load mode: what binds (docs/model.md §11)")


class ChosenConfiguration(Document):
    """The chosen cell: a configuration, an ejector and the switching points Δp / Δp_min, with
    what a valve engineer reads off it (docs/model.md §8.4)."""

    cup_count: int
    gripper_id: int
    diameter_mm: float
    ejector_id: int
    ejector_name: str
    ejector_model: EjectorModel | None = None
    target_mbar: float = Field(description="Δp, where the ejector switches off")
    minimum_mbar: float = Field(description="Δp_min, where it switches on again")
    hysteresis_mbar: float | None = Field(None, description="Δp − Δp_min")
    pulses: int | None = Field(None, description="N_p, re-evacuation pulses in the holding time")
    switching_frequency_hz: float | None = Field(None, description="1/(t_L + t_R) while holding (null: no leak)")
    reevacuation_time_s: float | None = Field(None, description="t_R, one re-evacuation Δp_min → Δp")
    evacuation_time_s: float | None = Field(None, description="t_E, 0 → Δp")
    reachable_vacuum_mbar: float | None = None
    air_consumption_l: float = Field(description="C per cycle, normal litres")
    ejector_on_time_s: float
    continuous_air_consumption_l: float
    required_minimum_mbar: float | None = None
    oversizing_factor: float | None = None
    hose_inner_diameter_mm: float | None = Field(None, description="the hoses' size (null: no hoses laid)")
    distributor_vacuum_mbar: float | None = Field(
        None, description="the vacuum at the distributor while the cups are at Δp (null: no hose resistance), §9.2")
    hose_pressure_loss_mbar: float | None = Field(None, description="distributor vacuum − Δp")
    effective_suction_flow_nl_min: float | None = Field(None, description="Q_eff(Δp) through the hoses, §9.2")
    per_year: PerYear | None = Field(None, description="with operation: over a year, §10")
    savings_per_year: SavingsPerYear | None = Field(None, description="with operation: against the reference "
                                                                      "and continuous suction, §10")
    robustness: Robustness | None = None
    holding: HoldingOutcome | None = Field(None, description="load mode: what binds (docs/model.md §11)")


class Savings(Document):
    """Air saved by the chosen cell, percent: against the reference design's best cell (null
    without one) and against continuous suction over t_P."""

    vs_reference_percent: float | None
    vs_continuous_percent: float | None


class Timings(Document):
    """Wall-clock seconds of the job: in all, of assembling the answer, and of each configuration's
    placement on its worker (keyed ``role:n×gripper_id``)."""

    total_s: float
    assemble_s: float
    configuration_s: dict[str, float | None]


class Provenance(Document):
    """What a result was computed from: the computation's version, the data rows' versions, the
    mesh, the parameters and the seed (a result is reproducible from these)."""

    code_version: str = Field(description="the declared version of the computation, e.g. g1.m2")
    package_version: str | None = None
    task_code_versions: list[str] = Field(default_factory=list,
                                          description="the code versions the configurations were placed with")
    mesh_sha256: str
    data_versions: dict[str, dict[str, int]] = Field(description="table → row id → row version used")
    dataset_version: int
    parameters: RequestEcho
    geometry_parameters: GeometryParameters  # type: ignore[valid-type]
    roughness_rz_um: float | None = None
    seed: int
    illustrative_data: bool = Field(description="whether rows of the illustrative default data set were used")
    illustrative_rows: dict[str, list[int]] = Field(default_factory=dict)
    data_note: str | None = None
    revision: int
    computed_at: dt.datetime


class JobResult(Document):
    """A job's answer (docs/model.md §5): the chosen cell (``best``), the reference design's best
    cell, every configuration × ejector, the savings and what to be warned about."""

    mode: JobMode
    required_force_n: float | None = Field(description="F_req, N: the load's (load mode) or what the reference design "
                                                        "holds at Δp_ref (reference mode); null when not computed")
    best: ChosenConfiguration | None = Field(description="null: no feasible cell (warnings say why)")
    reference: ChosenConfiguration | None
    configurations: list[ConfigurationResult] = Field(
        description="the candidates, each placed configuration once per ejector, then those not placed")
    reference_configurations: list[ConfigurationResult] = Field(
        default_factory=list, description="the reference design once per ejector, or once with feasible false "
                                          "when it could not be placed")
    savings: Savings
    warnings: list[str]
    timings: Timings | None = None
    provenance: Provenance | None = Field(None, description="as the job's own provenance")


# --------------------------------------------------------------------------------------------
# the job resource
# --------------------------------------------------------------------------------------------

class JobProgress(Document):
    """``done`` of ``total`` configurations placed, and the stage the job is in (null before it
    starts; a finished job keeps its last stage)."""

    done: int
    total: int
    stage: JobStage | None = None


class JobOut(Document):
    """A dimensioning job: its status and progress, the request it was queued with and, once
    finished, its current result (``GET …/results`` keeps the earlier revisions)."""

    id: str
    part_id: int
    status: JobStatus
    progress: JobProgress
    revision: int = Field(description="the result revision being computed or shown (recalculation adds one)")
    error: str | None = None
    stale: bool | None = Field(None, description="whether the data the result used changed since (null: no result)")
    stale_reasons: list[str] = Field(default_factory=list)
    created_at: dt.datetime
    started_at: dt.datetime | None = None
    finished_at: dt.datetime | None = None
    request: RequestEcho
    result: JobResult | None = None
    provenance: Provenance | None = None


class JobPage(Page[JobOut]):
    """A page of dimensioning jobs (without their results)."""


class ResultRevision(Document):
    """One computed revision of a job's result (a recalculation adds one)."""

    revision: int
    created_at: dt.datetime
    result: JobResult
    provenance: Provenance


class JobEvent(Document):
    """The ``data`` of an event of ``GET /v1/dimensionings/{id}/events``: the job's status and
    progress, ``message`` in words ("placement 3 of 10")."""

    status: JobStatus
    stage: JobStage | None
    done: int
    total: int
    message: str
    error: str | None = None


class RecalculationOut(Document):
    """A recalculation run: the jobs it queued and how many of them have finished."""

    id: str
    scope: Literal["stale", "all"]
    status: JobStatus
    job_ids: list[str]
    done: int = 0
    total: int = 0
    created_at: dt.datetime
    finished_at: dt.datetime | None = None

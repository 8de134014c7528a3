"""The synchronous calculators over HTTP: air consumption at one operating point, holding force
and load distribution, and the grid of explicit configurations. The computation is
:mod:`gripdb.calculation.calculators`; these routes only translate."""

from __future__ import annotations

from fastapi import APIRouter, Response

from gripdb.calculation import calculators
from gripdb.calculation.requests import (AirConsumptionRequest, ContactForcesRequest, GridRequest, HoldingForceRequest,
                                         JawForceRequest)
from service.calculation_schemas import (AirConsumptionResponse, ContactForcesResponse, GridCell,
                                         GridConfigurationResult, GridResponse, HoldingForceResponse, JawForceResponse,
                                         PerYear, SavingsPerYear)
from service.deps import SessionDep
from service.problems import problem_responses

router = APIRouter(prefix="/v1/calculations", tags=["calculations"])


@router.post("/air-consumption", operation_id="calculate_air_consumption", response_model=AirConsumptionResponse,
             response_model_exclude_unset=True, responses=problem_responses(422),
             summary="Compressed air of one configuration at one operating point (paper Eqs. 4–10)")
def calculate_air_consumption(body: AirConsumptionRequest, session: SessionDep) -> AirConsumptionResponse:
    return AirConsumptionResponse(**calculators.air_consumption(body, session))


@router.post("/holding-force", operation_id="calculate_holding_force", response_model=HoldingForceResponse,
             responses=problem_responses(422),
             summary="The required vacuum of a cup layout: falling off and slipping per cup (docs/model.md §11)")
def calculate_holding_force(body: HoldingForceRequest, session: SessionDep) -> HoldingForceResponse:
    return HoldingForceResponse(**calculators.holding_force(body, session))


@router.post("/jaw-force", operation_id="calculate_jaw_force", response_model=JawForceResponse,
             responses=problem_responses(422),
             summary="Gripping force of two jaws holding by friction (seed 000 Eq. 2, docs/model.md §11)")
def calculate_jaw_force(body: JawForceRequest) -> JawForceResponse:
    return JawForceResponse(**calculators.jaw_force(body))


@router.post("/contact-forces", operation_id="calculate_contact_forces", response_model=ContactForcesResponse,
             responses=problem_responses(422),
             summary="Least gripping force and the contact forces of a grasp (grasp matrix, docs/model.md §11)")
def calculate_contact_forces(body: ContactForcesRequest) -> ContactForcesResponse:
    return ContactForcesResponse(**calculators.contact_forces(body))


@router.post("/grid", operation_id="calculate_grid", response_model=GridResponse, responses=problem_responses(422),
             summary="Air consumption of explicit configurations over a (Δp, Δp_min) grid, and the best cell")
def calculate_grid(body: GridRequest, session: SessionDep) -> Response:
    answer = calculators.grid(body, session)

    def year_models(fields: dict) -> dict:
        # The year's figures are nested models: built from their dicts (one per configuration
        # and best cell, validated), so the serializer meets the types the schema declares.
        if fields.get("per_year") is not None:
            fields["per_year"] = PerYear.model_validate(fields["per_year"])
        if fields.get("savings_per_year") is not None:
            fields["savings_per_year"] = SavingsPerYear.model_validate(fields["savings_per_year"])
        return fields

    def cell(best) -> GridCell | None:
        fields = answer.cell(best)
        return None if fields is None else GridCell.model_construct(**year_models(fields))

    def configuration(i: int) -> GridConfigurationResult:
        fields = answer.configuration(i)
        fields["best"] = None if fields["best"] is None else GridCell.model_construct(**year_models(fields["best"]))
        # Built without re-validation (model_construct): every number was checked finite by the
        # calculation and the arrays are Python floats/bools/strings; validating ~10⁵ cells twice
        # (here and as response_model) cost more than the whole computation.
        return GridConfigurationResult.model_construct(**year_models(fields))

    response = GridResponse.model_construct(
        target_mbar=answer.grid.target_mbar.tolist(), minimum_mbar=answer.grid.minimum_mbar.tolist(),
        required_force_n=answer.required_force_n,
        configurations=[configuration(i) for i in range(answer.candidates)],
        reference=None if answer.reference_row is None else configuration(answer.reference_row),
        best=cell(answer.best), reference_best=cell(answer.reference_best),
        savings_vs_reference_percent=answer.savings_vs_reference_percent,
        savings_vs_continuous_percent=answer.savings_vs_continuous_percent)
    # A Response is passed through as is; response_model above still documents the schema.
    return Response(content=GridResponse.__pydantic_serializer__.to_json(response), media_type="application/json")

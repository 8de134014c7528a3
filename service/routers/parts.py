"""Parts: mesh upload, geometry, preview, segmentation and single (n, d) placements."""

from typing import Annotated, Literal, Optional

from fastapi import APIRouter, Depends, File, Form, Query, Response, UploadFile
from fastapi.concurrency import run_in_threadpool
from pydantic import Field, model_validator
from pydantic.json_schema import SkipJsonSchema

from gripdb import parameters as P
from gripdb.errors import InvalidInput, PayloadTooLarge
from gripdb.jobs.schemas import GASpec, PlacementOptions
from gripdb.parts import geometry as part_geometry
from gripdb.parts import service as parts
from gripdb.repositories import data as repo
from gripdb.validation import cross_field_error
from service.deps import SessionDep, SettingsDep, WriteKey
from service.http import binary_content, headers_doc
from service.limits import MAX_SYNC_GA_EVALUATIONS
from service.part_schemas import PartGeometry, PartOut, PartPage, PlacementOut, Segmentation
from service.problems import problem_responses
from service.schemas import Offset, RowIdPath, StrictInput

router = APIRouter(tags=["parts"])

Finite = dict(allow_inf_nan=False)


def geometry_query(grip_side: Annotated[P.GripSide | SkipJsonSchema[None], Query()] = None,
                   tilt_limit_deg: Annotated[Optional[P.TiltLimitDeg], Query(**Finite)] = None,
                   edge_margin_mm: Annotated[Optional[P.MarginMm], Query(**Finite)] = None,
                   tolerance_zone_mm: Annotated[Optional[P.MarginMm], Query(**Finite)] = None,
                   pitch_mm: Annotated[Optional[P.PitchMm], Query(**Finite)] = None) -> dict:
    """The geometry parameters of :class:`gripdb.parameters.GeometryOptions` as query parameters."""
    return {"grip_side": grip_side, "tilt_limit_deg": tilt_limit_deg, "edge_margin_mm": edge_margin_mm,
            "tolerance_zone_mm": tolerance_zone_mm, "pitch_mm": pitch_mm}


GeometryParamsDep = Annotated[dict, Depends(geometry_query)]


def _parse_com(value: Optional[str]) -> Optional[list[float]]:
    if value is None or value == "":
        return None
    import math

    try:
        parts_ = [float(v) for v in value.replace("[", "").replace("]", "").split(",")]
    except ValueError:
        parts_ = []
    if len(parts_) != 3 or not all(math.isfinite(v) for v in parts_):
        raise InvalidInput("center_of_mass_mm must be three finite numbers 'x,y,z' in mm",
                           errors=[{"field": "center_of_mass_mm", "value": value, "problem": "expected x,y,z"}])
    return parts_


@router.post("/v1/parts", operation_id="create_part", status_code=201, response_model=PartOut,
             dependencies=[WriteKey], responses={201: headers_doc("Location"),
                                                 200: {"description": "the same bytes were stored before",
                                                       "model": PartOut, **headers_doc("Location")},
                                                 **problem_responses(401, 403, 409, 413, 415, 422)})
async def create_part(
    response: Response, session: SessionDep, settings: SettingsDep,
    file: Annotated[UploadFile, File(description="STL (binary/ASCII), PLY, OBJ or STEP")],
    name: Annotated[Optional[str], Form(max_length=200)] = None,
    # SkipJsonSchema: documented as an optional enum, not anyOf [enum, null] (which a client
    # generator turns into a …Type0 class); leaving it out is what null would mean
    units: Annotated[Literal["mm", "m", "in"] | SkipJsonSchema[None], Form(description="default mm")] = None,
    file_type: Annotated[Optional[str], Form(max_length=8, description="default: the file name's extension")] = None,
    roughness_rz_um: Annotated[Optional[float], Form(ge=0, le=1000, **Finite)] = None,
    mass_kg: Annotated[Optional[float], Form(ge=1e-6, le=10000, **Finite,
                                             description="kg, 1e-6 (1 mg) to 10 000")] = None,
    center_of_mass_mm: Annotated[Optional[str], Form(description="x,y,z in mm, in the file's coordinate "
                                                     "system, whatever the file's units")] = None,
    grip_side: Annotated[P.GripSide | SkipJsonSchema[None], Form(description="default auto")] = None,
):
    """Upload a mesh. The bytes are stored with their sha256; the same bytes again return the
    stored part (200), unless a field given with them differs from the stored part's (409: the
    stored part is not changed, and the new values would not be used). Parsing runs in a child
    process with a memory cap."""
    data = await file.read(settings.max_upload_bytes + 1)
    if len(data) > settings.max_upload_bytes:
        raise PayloadTooLarge(f"the file exceeds {settings.max_upload_bytes} bytes",
                              errors=[{"field": "file", "limit": {"max_bytes": settings.max_upload_bytes}}])
    filename = file.filename or ""
    ft = file_type or (filename.rsplit(".", 1)[-1] if "." in filename else "")
    # in mm as its name says, whatever the file's units: every length the API takes and gives is
    # in mm, the mesh is converted to mm on loading
    com = _parse_com(center_of_mass_mm)
    part, created = await run_in_threadpool(
        parts.upload_part, session, data=data, file_type=ft, name=name or filename or "part", units=units,
        roughness_rz_um=roughness_rz_um, mass_kg=mass_kg, center_of_mass_mm=com, grip_side=grip_side,
        max_faces=settings.max_mesh_faces)
    if not created:
        response.status_code = 200
    response.headers["Location"] = f"/v1/parts/{part.id}"
    return PartOut.model_validate(part)


@router.get("/v1/parts", operation_id="list_parts", response_model=PartPage)
def list_parts(session: SessionDep, limit: Annotated[int, Query(ge=1, le=500)] = 50,
               offset: Offset = 0):
    rows, total = parts.list_parts(session, limit, offset)
    return PartPage(items=[PartOut.model_validate(p) for p in rows], total=total, limit=limit, offset=offset)


@router.get("/v1/parts/{part_id}", operation_id="get_part", response_model=PartOut, responses=problem_responses(404))
def get_part(part_id: RowIdPath, session: SessionDep):
    return PartOut.model_validate(parts.get_part(session, part_id))


@router.delete("/v1/parts/{part_id}", operation_id="delete_part", status_code=204, dependencies=[WriteKey],
               responses=problem_responses(401, 403, 404, 409))
def delete_part(part_id: RowIdPath, session: SessionDep):
    parts.delete_part(session, parts.get_part(session, part_id))
    return Response(status_code=204)


def _geometry(session, part_id: RowIdPath, overrides: dict):
    part = parts.get_part(session, part_id)
    params = part_geometry.params_for(part, overrides)
    return part, part_geometry.analysed(session, part, params)


@router.get("/v1/parts/{part_id}/geometry", operation_id="get_part_geometry", response_model=PartGeometry,
            responses=problem_responses(404, 422))
def get_geometry(part_id: RowIdPath, session: SessionDep, geometry: GeometryParamsDep,
                 diameter_mm: Annotated[Optional[P.CupDiameterMm], Query(**Finite)] = None):
    """Frame, area, centre of mass, outline and graspable area (GeoJSON, frame coordinates, mm)
    and, for a diameter, the area of each surface class where a cup centre may go."""
    _, geom = _geometry(session, part_id, geometry)
    return part_geometry.geometry_document(geom, diameter_mm)


def _picture(media_type: str) -> dict:
    return {200: {"description": "The picture", **binary_content(media_type)}, **problem_responses(404, 422)}


@router.get("/v1/parts/{part_id}/preview.svg", operation_id="get_part_preview_svg", response_class=Response,
            responses=_picture("image/svg+xml"))
def preview_svg(part_id: RowIdPath, session: SessionDep, geometry: GeometryParamsDep,
                diameter_mm: Annotated[Optional[P.CupDiameterMm], Query(**Finite)] = None):
    from gripdb.reports import preview

    _, geom = _geometry(session, part_id, geometry)
    return Response(preview.render_preview_svg(geom, diameter_mm=diameter_mm), media_type="image/svg+xml")


@router.get("/v1/parts/{part_id}/preview.png", operation_id="get_part_preview_png", response_class=Response,
            responses=_picture("image/png"))
def preview_png(part_id: RowIdPath, session: SessionDep, geometry: GeometryParamsDep,
                diameter_mm: Annotated[Optional[P.CupDiameterMm], Query(**Finite)] = None):
    from gripdb.reports import preview

    _, geom = _geometry(session, part_id, geometry)
    return Response(preview.render_preview_png(geom, diameter_mm=diameter_mm), media_type="image/png")


class SegmentationIn(StrictInput):
    cup_count: P.PlacedCupCount
    variants: P.Variants = Field(1, description="variants to return (a placement tries "
                                                f"{P.VARIANTS_DEFAULT} by default)")
    start_angle_deg: Optional[Annotated[float, Field(ge=-360, le=360)]] = None
    diameter_mm: Optional[P.CupDiameterMm] = Field(
        default=None, description="decides whether the centre of mass is a feasible centre (the disc segment)")
    geometry: P.GeometryOptions = P.GeometryOptions()


@router.post("/v1/parts/{part_id}/segmentation", operation_id="segment_part", response_model=Segmentation,
             responses=problem_responses(404, 422))
def segment(part_id: RowIdPath, body: SegmentationIn, session: SessionDep):
    """Segments and initial grasp points P_I (docs/model.md §6.7), one entry per variant."""
    from gripdb.core.geometry import pipeline

    _, geom = _geometry(session, part_id, body.geometry.model_dump())
    mask = None if body.diameter_mm is None else pipeline.feasible_centres(geom, body.diameter_mm)
    return {"cup_count": body.cup_count,
            "center_of_mass_feasible": mask is not None and pipeline.center_of_mass_feasible(geom, mask),
            "variants": part_geometry.segmentation_document(geom, mask, body.cup_count, body.variants,
                                                            body.start_angle_deg)}


class PlacementIn(StrictInput):
    cup_count: P.PlacedCupCount
    gripper_id: Optional[P.RowId] = None
    diameter_mm: Optional[P.CupDiameterMm] = None
    population: P.Population = P.POPULATION_DEFAULT
    generations: P.Generations = P.GENERATIONS_DEFAULT
    stall_generations: P.Generations = P.STALL_GENERATIONS_DEFAULT
    weights: P.Weights = P.WEIGHTS_DEFAULT
    r_max_mm: Optional[P.RMaxMm] = None
    clearance_mm: P.ClearanceMm = P.CLEARANCE_DEFAULT
    seed: P.Seed = 0
    variants: P.Variants = P.VARIANTS_DEFAULT
    robustness_samples: P.RobustnessSamples = P.ROBUSTNESS_SAMPLES_DEFAULT
    placement_tolerance_mm: P.PlacementToleranceMm = P.PLACEMENT_TOLERANCE_DEFAULT
    geometry: P.GeometryOptions = P.GeometryOptions()

    def options(self) -> PlacementOptions:
        """The job's placement options these fields stand for (no hose: a placement computes no air)."""
        return PlacementOptions(ga=GASpec(population=self.population, generations=self.generations,
                                          stall_generations=self.stall_generations, weights=self.weights,
                                          clearance_mm=self.clearance_mm, r_max_mm=self.r_max_mm),
                                geometry=self.geometry, seed=self.seed, segmentation_variants=self.variants,
                                robustness_samples=self.robustness_samples,
                                placement_tolerance_mm=self.placement_tolerance_mm)

    @model_validator(mode="after")
    def _one(self):
        if (self.gripper_id is None) == (self.diameter_mm is None):
            raise cross_field_error("give exactly one of gripper_id or diameter_mm", "gripper_id", "diameter_mm")
        return self


def _check_ga_budget(body: PlacementIn) -> None:
    evaluations = body.population * (body.generations + 1) * body.variants
    if evaluations > MAX_SYNC_GA_EVALUATIONS:
        raise InvalidInput(
            f"population × (generations + 1) × variants = {body.population} × {body.generations + 1} × "
            f"{body.variants} = {evaluations} GA evaluations, more than {MAX_SYNC_GA_EVALUATIONS} for a synchronous "
            "placement: lower one of them, or run a dimensioning job (POST /v1/dimensionings)",
            errors=[{"field": name, "value": getattr(body, name),
                     "limit": {"max_evaluations": MAX_SYNC_GA_EVALUATIONS}}
                    for name in ("population", "generations", "variants")])


@router.post("/v1/parts/{part_id}/placements", operation_id="place_cups", response_model=PlacementOut,
             responses=problem_responses(404, 422))
def place(part_id: RowIdPath, body: PlacementIn, session: SessionDep):
    """Place n cups of one gripper by the constrained GA (docs/model.md §6.8), synchronously; at most
    ``service.limits.MAX_SYNC_GA_EVALUATIONS`` fitness evaluations, population × (generations + 1) × variants."""
    from gripdb.jobs import compute
    from gripdb.jobs import service as jobs

    _check_ga_budget(body)

    part, geom = _geometry(session, part_id, body.geometry.model_dump())
    gripper = (repo.get_gripper(session, body.gripper_id) if body.gripper_id is not None
               else repo.get_gripper_by_diameter(session, body.diameter_mm))
    snapshot = jobs.gripper_snapshot(gripper, repo.holding_factors_by_class(session, gripper.id), None)
    factors = snapshot["ngoi_by_class"]
    spec = jobs.placement_spec(body.options().model_dump(), snapshot, body.cup_count)
    from gripdb.core.geometry import pipeline

    grid = pipeline.placement_grid(geom, gripper.diameter_mm, factors)
    part_geometry.require_graspable(grid, gripper.diameter_mm)
    result = compute.place_configuration(geom, spec)
    out = dict(result["placement"])
    out.update({"cup_count": body.cup_count, "gripper_id": gripper.id, "diameter_mm": gripper.diameter_mm,
                "warnings": [f"surface class {c} present but has no nGOI row for gripper {gripper.id}: "
                             "not graspable" for c in grid.extra.get("classes_without_ngoi", [])]
                + [f"surface class {c} has an nGOI row for gripper {gripper.id}, but the geometry never "
                   "classifies a footprint as it: its nGOI is not used" for c in grid.extra.get("classes_not_detectable", [])]})
    rob = result.get("robustness_samples")
    out["robustness"] = None if rob is None else {
        "feasible_share": rob["feasible_share"], "samples": rob["samples"], "tolerance_mm": rob["tolerance_mm"],
        "note": "share of perturbed layouts with every cup feasible; holding at a chosen Δp_min is judged "
                "by the dimensioning job"}
    if result.get("dead_volume_cm3") is not None:
        out["dead_volume_cm3"] = result["dead_volume_cm3"]
        out["capacity_mm2"] = result["capacity_mm2"]
    return out

"""REST endpoints of the measured-data tables, generated from one ``TableSpec`` each so the
six tables share one code path (list/get/create/replace/patch/delete/versions/CSV), and an
ejector's whole curve (``/v1/ejectors/{id}/curve``)."""

import datetime as dt
import inspect
from enum import StrEnum
from typing import Annotated, Any, Optional

from fastapi import APIRouter, Depends, Query, Request, Response
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import StreamingResponse
from pydantic import BaseModel, Field, create_model
from pydantic.json_schema import SkipJsonSchema

from gripdb.catalog import csv_io, curves
from gripdb.catalog import rows as catalog
from gripdb.catalog.schemas import CurveOut, CurveWrite
from gripdb.parameters import DB_INT_MAX
from gripdb.catalog.tables import EJECTORS, TABLES, TableSpec
from gripdb.errors import InvalidInput, UnsupportedMediaType
from service.deps import IfMatch, SessionDep, WriteKey
from service.http import (binary_content, check_if_match, etag, expected_version, headers_doc, media_charset,
                          media_type, wants_csv)
from service.problems import problem_responses
from service.schemas import Offset, Output, Page, RowIdPath

router = APIRouter()

#: a CSV export or import: the file, not JSON (a client generator reads it as bytes)
CSV_CONTENT = binary_content("text/csv")["content"]
class ExportFormat(StrEnum):
    """A listing as JSON (one page) or CSV (every row matching the filters)."""

    JSON = "json"
    CSV = "csv"


class ImportMode(StrEnum):
    """``upsert``: rows matched by their natural key are updated, the others created; ``replace``:
    also deletes the rows the file does not have."""

    UPSERT = "upsert"
    REPLACE = "replace"


#: a single row's answer: its ETag, the version an If-Match of a write names
_ROW = {200: headers_doc("ETag")}


class Revision(Output):
    version: int
    operation: str
    content: dict[str, Any] = Field(description="the row's fields as they were after this operation")
    dataset_version: int
    changed_at: dt.datetime


class ImportSummary(Output):
    table: str
    rows: int
    created: int
    updated: int
    unchanged: int
    deleted: int
    dataset_version: int


class TableVersions(Output):
    rows: int
    row_versions: dict[str, int] = Field(description="row id → row version")


class DatasetInfo(Output):
    version: int
    content_sha256: str
    tables: dict[str, TableVersions]


def _filter_dependency(spec: TableSpec):
    """A dependency whose signature lists the table's natural-key filters as typed query
    parameters, so they appear in the OpenAPI document."""
    params = []
    for name in spec.filters:
        annotation = spec.out.model_fields[name].annotation
        if annotation is float:
            query = Query(None, allow_inf_nan=False)
        elif annotation is int:
            query = Query(None, ge=1, le=DB_INT_MAX)
        else:
            query = Query(None)
        params.append(inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY,
                                        default=query, annotation=Optional[annotation]))

    def dependency(**filters):
        return filters

    dependency.__signature__ = inspect.Signature(params)
    return dependency


def _add_table_routes(spec: TableSpec) -> None:
    base = f"/v1/{spec.name}"
    plural = spec.table
    tag = spec.name
    Fields, Patch, Out = spec.fields, spec.patch, spec.out
    ListOut = create_model(f"{Out.__name__}Page", __base__=Page[Out])
    filter_dep = _filter_dependency(spec)

    def _one(session, row, response: Response) -> BaseModel:
        response.headers["ETag"] = etag(row.version)
        return catalog.output(session, spec, row)

    @router.get(base, operation_id=f"list_{plural}", tags=[tag], response_model=ListOut,
                summary=f"List {spec.name}",
                responses={200: {"content": CSV_CONTENT, **headers_doc("X-Total-Count", "Content-Disposition",
                                                                       when="with text/csv")},
                           **problem_responses(422)},
                description="JSON: one page (`limit`, `offset`). CSV (`format=csv` or `Accept: text/csv`): every "
                            "row matching the filters, streamed; `limit` and `offset` are refused with it.")
    def list_rows(request: Request, session: SessionDep, filters: Annotated[dict, Depends(filter_dep)],
                  limit: Annotated[int, Query(ge=1, le=1000)] = 100, offset: Offset = 0,
                  format: Annotated[ExportFormat | SkipJsonSchema[None],
                                    Query(description="default: by Accept (text/csv), else json")] = None):
        if wants_csv(request, format):
            return _csv_export(request, filters)
        rows, total = catalog.list_rows(session, spec, filters, limit, offset)
        return ListOut(items=catalog.outputs(session, spec, rows), total=total, limit=limit, offset=offset)

    def _csv_export(request: Request, filters: dict) -> StreamingResponse:
        paging = [name for name in ("limit", "offset") if name in request.query_params]
        if paging:
            # a CSV is the table (or its filtered rows) as a whole: a page of it, imported back
            # with mode=replace, deleted every other row
            raise InvalidInput(f"a CSV export is every row matching the filters; {' and '.join(paging)} "
                               "page the JSON list only",
                               errors=[{"field": name, "value": request.query_params[name],
                                        "problem": "not with format=csv"} for name in paging])
        # The export streams after the handler has returned, so it reads through a session of its
        # own, closed when the stream ends; on PostgreSQL one REPEATABLE READ snapshot serves the
        # count and the rows.
        export_session = request.app.state.session_factory()
        try:
            if export_session.get_bind().dialect.name == "postgresql":
                export_session.connection(execution_options={"isolation_level": "REPEATABLE READ"})
            total = catalog.count_rows(export_session, spec, filters)
        except BaseException:
            export_session.close()
            raise

        def stream():
            try:
                for piece in csv_io.iter_csv(export_session, spec, filters):
                    yield piece.encode("utf-8")
            finally:
                export_session.close()

        return StreamingResponse(stream(), media_type="text/csv; charset=utf-8",
                                 headers={"X-Total-Count": str(total),
                                          "Content-Disposition": f'attachment; filename="{spec.name}.csv"'})

    @router.post(base, operation_id=f"create_{spec.singular}", tags=[tag], response_model=Out, status_code=201,
                 dependencies=[WriteKey],
                 responses={201: headers_doc("ETag", "Location"), **problem_responses(401, 403, 409, 422)})
    def create_row(body: Fields, session: SessionDep, response: Response):
        row = catalog.create_row(session, spec, body.model_dump())
        response.headers["Location"] = f"{base}/{row.id}"
        return _one(session, row, response)

    @router.get(base + "/{row_id}", operation_id=f"get_{spec.singular}", tags=[tag], response_model=Out,
                responses={**_ROW, **problem_responses(404)})
    def get_row(row_id: RowIdPath, session: SessionDep, response: Response):
        return _one(session, catalog.get_row(session, spec, row_id), response)

    @router.put(base + "/{row_id}", operation_id=f"replace_{spec.singular}", tags=[tag], response_model=Out,
                dependencies=[WriteKey], responses={**_ROW, **problem_responses(401, 403, 404, 409, 412, 422, 428)})
    def replace_row(row_id: RowIdPath, body: Fields, session: SessionDep, response: Response, if_match: IfMatch = None):
        row = catalog.get_row(session, spec, row_id)
        version = expected_version(if_match, row.version)
        return _one(session, catalog.update_row(session, spec, row, body.model_dump(), version), response)

    @router.patch(base + "/{row_id}", operation_id=f"update_{spec.singular}", tags=[tag], response_model=Out,
                  dependencies=[WriteKey],
                  responses={**_ROW, **problem_responses(401, 403, 404, 409, 412, 422, 428)})
    def patch_row(row_id: RowIdPath, body: Patch, session: SessionDep, response: Response, if_match: IfMatch = None):
        row = catalog.get_row(session, spec, row_id)
        version = expected_version(if_match, row.version)
        changes = body.model_dump(exclude_unset=True)
        return _one(session, catalog.update_row(session, spec, row, changes, version), response)

    @router.delete(base + "/{row_id}", operation_id=f"delete_{spec.singular}", tags=[tag], status_code=204,
                   dependencies=[WriteKey], responses=problem_responses(401, 403, 404, 409, 412, 428))
    def delete_row(row_id: RowIdPath, session: SessionDep, if_match: IfMatch = None,
                   cascade: Annotated[bool, Query(description="also delete the rows that reference this one")] = False):
        row = catalog.get_row(session, spec, row_id)
        version = expected_version(if_match, row.version)
        catalog.delete_row(session, spec, row, version, cascade=cascade)
        return Response(status_code=204)

    @router.get(base + "/{row_id}/versions", operation_id=f"list_{spec.singular}_versions", tags=[tag],
                response_model=list[Revision], responses=problem_responses(404))
    def versions(row_id: RowIdPath, session: SessionDep):
        return [Revision.model_validate(r) for r in catalog.history(session, spec, row_id)]

    @router.post(base + ":import", operation_id=f"import_{plural}", tags=[tag], response_model=ImportSummary,
                 dependencies=[WriteKey], responses=problem_responses(401, 403, 409, 412, 413, 415, 422),
                 openapi_extra={"requestBody": {"required": True, "content": CSV_CONTENT}},
                 summary=f"Import {spec.name} from CSV (atomic: one bad row and nothing changes)")
    async def import_rows(request: Request, session: SessionDep,
                          mode: Annotated[ImportMode, Query()] = ImportMode.UPSERT,
                          cascade: Annotated[bool, Query(description="replace: also delete the rows that "
                                                         "reference the rows it deletes")] = False):
        ctype = request.headers.get("content-type", "")
        if media_type(ctype) not in ("text/csv", "text/plain") or media_charset(ctype) not in (None, "utf-8", "us-ascii"):
            raise UnsupportedMediaType(f"send the CSV as text/csv, not {ctype or 'no content type'}",
                                       errors=[{"field": "Content-Type", "value": ctype, "problem": "not text/csv in UTF-8",
                                                "limit": {"expected": "text/csv; charset=utf-8"}}])
        raw = await request.body()
        try:
            text = raw.decode("utf-8-sig")
        except UnicodeDecodeError as exc:
            raise InvalidInput(f"the CSV is not UTF-8 (byte {exc.start})",
                               errors=[{"field": "body", "problem": "not UTF-8"}]) from None
        # the import is synchronous database work: keep it off the event loop
        summary = await run_in_threadpool(csv_io.import_csv, session, spec, text, mode.value, cascade=cascade)
        return ImportSummary(table=spec.name, dataset_version=catalog.dataset_version(session), **summary)


for _spec in TABLES:
    _add_table_routes(_spec)


def _curve_out(ejector_id: int, points, curve_etag: str, response: Response) -> CurveOut:
    response.headers["ETag"] = curve_etag
    return CurveOut(ejector_id=ejector_id, **curves.curve_fields(points), problems=curves.point_problems(points)
                    if points else [])


@router.get("/v1/ejectors/{row_id}/curve", operation_id="get_ejector_curve", tags=["ejectors"],
            response_model=CurveOut, responses={**_ROW, **problem_responses(404)},
            summary="The ejector's characteristic curve (its rows of ejector-curve-points) and the curve's ETag",
            description="`curve` ordered by vacuum (null: none); `curve_complete` whether a calculation can use "
                        "it; `problems` what keeps it from that, naming each point's row. The ETag changes with any "
                        "write to one of its points; `PUT` takes it in If-Match.")
def get_ejector_curve(row_id: RowIdPath, session: SessionDep, response: Response):
    catalog.get_row(session, EJECTORS, row_id)
    points, curve_etag = catalog.curve_of(session, row_id)
    return _curve_out(row_id, points, curve_etag, response)


@router.put("/v1/ejectors/{row_id}/curve", operation_id="replace_ejector_curve", tags=["ejectors"],
            response_model=CurveOut, dependencies=[WriteKey],
            responses={**_ROW, **problem_responses(401, 403, 404, 412, 422, 428)},
            summary="Replace the ejector's whole curve atomically ([] removes it)",
            description="The points in vacuum order, checked whole (starts at 0 mbar, vacuum strictly increasing, "
                        "flow never increasing, last flow 0; a 422 names the point, `curve.3.suction_flow_nl_min`, "
                        "and stores nothing). If-Match: the ETag of `GET /v1/ejectors/{id}/curve` (or `*`). Points are "
                        "matched to the stored rows by vacuum (kept ids, updated when they differ), the rest deleted "
                        "and created: one data-set version, none when nothing changes.")
def replace_ejector_curve(row_id: RowIdPath, body: CurveWrite, session: SessionDep, response: Response,
                          if_match: IfMatch = None):
    def precondition(current: str) -> None:
        check_if_match(if_match, current, resource="the ejector's curve", example=current)

    points, curve_etag = catalog.replace_curve(session, row_id, [p.model_dump() for p in body.curve], precondition)
    return _curve_out(row_id, points, curve_etag, response)


@router.get("/v1/dataset", operation_id="get_dataset", tags=["dataset"], response_model=DatasetInfo,
            summary="Version and content hash of the whole measured-data set")
def get_dataset(session: SessionDep):
    return DatasetInfo(**catalog.dataset_info(session))

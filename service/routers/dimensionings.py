"""Dimensioning jobs (docs/model.md §5) and recalculations: 202 + Location, status resources,
a summary view without the grids, one configuration's grid, and the progress as server-sent
events."""

import asyncio
import json
from enum import StrEnum
from typing import Annotated, Any, Literal, Optional

from fastapi import APIRouter, FastAPI, Header, Path, Query, Request, Response
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import StreamingResponse
from pydantic import Field

from gripdb.errors import NotFound
from gripdb.jobs import service as jobs
from gripdb.jobs.schemas import DimensioningRequest
from gripdb.models import Dimensioning, Recalculation
from gripdb.models.jobs import FINISHED, UNFINISHED, JobStage, JobStatus
from gripdb.parameters import DB_INT_MAX, MAX_RECALCULATION_JOBS, JobId
from service.deps import SessionDep, WriteKey
from service.dimensioning_schemas import (ConfigurationGrid, JobEvent, JobOut, JobPage, RecalculationOut,
                                          ResultRevision)
from service.http import headers_doc
from service.problems import problem_response, problem_responses
from service.schemas import Offset, StrictInput

router = APIRouter(tags=["dimensionings"])

class ResultView(StrEnum):
    """How much of a result to send: ``full``, with every configuration's grid, or ``summary``,
    without them (each configuration's ``grid`` null; ``GET …/configurations/{index}/grid`` gives
    one): tens of kB instead of megabytes."""

    FULL = "full"
    SUMMARY = "summary"


View = Annotated[ResultView, Query()]
#: a GET of a job that is queued or running says when to look again
_RETRY_WHILE_RUNNING = headers_doc("Retry-After", when="while the job is queued or running")


class RecalculationIn(StrictInput):
    scope: Literal["stale", "all"] = "stale"
    job_ids: list[JobId] | None = Field(
        None, min_length=1, max_length=MAX_RECALCULATION_JOBS,
        description="only these jobs (each must exist), of those in scope: with scope stale a current one is "
                    "left as it is; omitted = every job in scope")


def _engine(request: Request):
    return request.app.state.job_engine


_UNKNOWN: Any = object()


def _without_grids(result: dict[str, Any]) -> dict[str, Any]:
    """The result of the summary view: every configuration's ``grid`` null (≈ 40 bytes of JSON a
    cell: the paper's door's 143 000 cells are most of its 8.6 MB)."""
    out = dict(result)
    for key in ("configurations", "reference_configurations"):
        if key in out:
            out[key] = [{**entry, "grid": None} for entry in out[key]]
    return out


def _result_document(row, view: str) -> dict[str, Any]:
    result = row.result if view == ResultView.FULL else _without_grids(row.result)
    return result | {"provenance": row.provenance}


def _job_out(session, job: Dimensioning, *, view: ResultView | None = ResultView.FULL, stale: Any = _UNKNOWN) -> JobOut:
    """The job resource; ``view`` None for list pages (no result: results can be large),
    ``"summary"`` without the grids. ``stale``: the job's entry of
    :func:`gripdb.jobs.service.job_staleness`, computed here when not given."""
    if stale is _UNKNOWN:
        stale = jobs.job_staleness(session, [job])[job.id]
    shown = jobs.current_result(session, job) if view is not None else None
    return JobOut.model_validate({
        "id": job.id, "part_id": job.part_id, "status": job.status,
        "progress": {"done": job.progress_done, "total": job.progress_total, "stage": job.progress_stage},
        "revision": job.revision, "error": job.error, "stale": None if stale is None else bool(stale),
        "stale_reasons": stale or [], "created_at": job.created_at, "started_at": job.started_at,
        "finished_at": job.finished_at, "request": job.request,
        "result": _result_document(shown, view) if shown else None,
        "provenance": shown.provenance if shown else None})


def _retry_after(response: Response, job: Dimensioning) -> None:
    if job.status in UNFINISHED:
        response.headers["Retry-After"] = str(jobs.POLL_AFTER_S)


@router.post("/v1/dimensionings", operation_id="create_dimensioning", status_code=202, response_model=JobOut,
             dependencies=[WriteKey],
             responses={202: headers_doc("Location", "Retry-After"), **problem_responses(401, 403, 404, 413, 422)})
async def create_dimensioning(body: DimensioningRequest, request: Request, response: Response, session: SessionDep,
                              idempotency_key: Annotated[Optional[str], Header(alias="Idempotency-Key",
                                                                              max_length=200)] = None):
    """Queue a dimensioning job; 202 with ``Location`` and, while it is to be computed,
    ``Retry-After`` (seconds until its progress is worth reading again; or follow
    ``GET …/events``). A malformed or impossible request is a 422 now. The same
    ``Idempotency-Key`` with the same body returns the same job."""
    job, created = await run_in_threadpool(jobs.create_job, session, body, idempotency_key)
    await run_in_threadpool(session.commit)
    if created or job.status in UNFINISHED:
        _engine(request).submit(job.id)
    response.headers["Location"] = f"/v1/dimensionings/{job.id}"
    _retry_after(response, job)
    return await run_in_threadpool(_job_out, session, job)


@router.get("/v1/dimensionings", operation_id="list_dimensionings", response_model=JobPage)
def list_dimensionings(session: SessionDep, part_id: Annotated[Optional[int], Query(ge=1, le=DB_INT_MAX)] = None,
                       status: Optional[JobStatus] = None,
                       stale: Optional[bool] = None,
                       sort: Annotated[Literal["created_at", "-created_at"], Query(
                           description="created_at: oldest first; -created_at: newest first")] = "created_at",
                       limit: Annotated[int, Query(ge=1, le=500)] = 50, offset: Offset = 0):
    """Jobs without their results, one page. ``total`` counts every job matching the filters; a
    job without a result counts as not stale."""
    page, total, staleness = jobs.list_jobs(session, part_id=part_id, status=status, stale=stale, sort=sort,
                                            limit=limit, offset=offset)
    return JobPage(items=[_job_out(session, j, view=None, stale=staleness[j.id]) for j in page],
                   total=total, limit=limit, offset=offset)


@router.get("/v1/dimensionings/{job_id}", operation_id="get_dimensioning", response_model=JobOut,
            responses={200: _RETRY_WHILE_RUNNING, **problem_responses(404)})
def get_dimensioning(job_id: str, session: SessionDep, response: Response, view: View = ResultView.FULL):
    """Status, progress and, once finished, the result. ``Retry-After`` while the job is queued or
    running."""
    job = jobs.get_job(session, job_id)
    _retry_after(response, job)
    return _job_out(session, job, view=view)


@router.get("/v1/dimensionings/{job_id}/results", operation_id="list_dimensioning_results",
            response_model=list[ResultRevision], responses=problem_responses(404))
def list_results(job_id: str, session: SessionDep, view: View = ResultView.FULL):
    """Every computed revision of the job's result, oldest first (recalculation keeps them)."""
    job = jobs.get_job(session, job_id)
    return [ResultRevision.model_validate({"revision": r.revision, "created_at": r.created_at,
                                           "result": _result_document(r, view), "provenance": r.provenance})
            for r in jobs.results(session, job)]


ConfigurationIndex = Annotated[int, Path(ge=0, le=DB_INT_MAX, description="position in the result's list")]


def _grid(session, job_id: str, index: int, key: str) -> ConfigurationGrid:
    _, row = jobs.finished_result(session, job_id, what="a grid")
    entries = row.result.get(key, [])
    if index >= len(entries):
        raise NotFound(f"dimensioning {job_id} has {len(entries)} {key.replace('_', ' ')}; there is no index {index}",
                       errors=[{"field": "index", "value": index, "problem": "no such configuration",
                                "limit": {"lt": len(entries)}}])
    grid = entries[index].get("grid")
    if grid is None:
        raise NotFound(f"{key.replace('_', ' ')} {index} of dimensioning {job_id} could not be placed: it has no grid",
                       errors=[{"field": "index", "value": index, "problem": "configuration not placed (feasible false)"}])
    return ConfigurationGrid.model_validate(grid)


_GRID_RESPONSES = {404: problem_response(404, "Problem: no such job, or no such configuration, or one not placed"),
                   409: {**problem_response(409, "Problem: the job has no result (yet)"),
                         **headers_doc("Retry-After", when="while the job is queued or running")}}


@router.get("/v1/dimensionings/{job_id}/configurations/{index}/grid", operation_id="get_dimensioning_grid",
            response_model=ConfigurationGrid, responses=_GRID_RESPONSES)
def get_configuration_grid(job_id: str, index: ConfigurationIndex, session: SessionDep):
    """The (Δp, Δp_min) grid of ``result.configurations[index]`` (the summary view leaves it out)."""
    return _grid(session, job_id, index, "configurations")


@router.get("/v1/dimensionings/{job_id}/reference-configurations/{index}/grid",
            operation_id="get_dimensioning_reference_grid", response_model=ConfigurationGrid,
            responses=_GRID_RESPONSES)
def get_reference_grid(job_id: str, index: ConfigurationIndex, session: SessionDep):
    """The grid of ``result.reference_configurations[index]``."""
    return _grid(session, job_id, index, "reference_configurations")


#: how often the event stream reads the job, and after how long without an event it sends a
#: comment line (proxies close connections idle for a minute or so)
EVENT_POLL_S = 0.5
EVENT_KEEPALIVE_S = 15.0


def _event(job: Dimensioning) -> JobEvent:
    stage = job.progress_stage
    if job.status == JobStatus.QUEUED:
        message = "queued"
    elif stage == JobStage.PLACEMENT:
        message = f"placement {job.progress_done} of {job.progress_total}"
    else:
        message = str(stage or job.status)
    if job.status in FINISHED:
        message = f"{job.status}" + (f": {job.error}" if job.error else "")
    return JobEvent(status=job.status, stage=stage, done=job.progress_done, total=job.progress_total,
                    message=message, error=job.error)


def _read_event(session_factory, job_id: str) -> JobEvent | None:
    with session_factory() as session:
        job = session.get(Dimensioning, job_id)
        return None if job is None else _event(job)


def _sse(event: str, data: JobEvent, event_id: int, *, retry_ms: int | None = None) -> bytes:
    lines = [f"id: {event_id}", f"event: {event}"]
    if retry_ms is not None:
        lines.append(f"retry: {retry_ms}")
    lines.append("data: " + json.dumps(data.model_dump(mode="json"), ensure_ascii=False))
    return ("\n".join(lines) + "\n\n").encode("utf-8")


_EVENTS_DOC = (
    "Server-sent events (`text/event-stream`) of the job's progress, for a front end to follow without "
    "polling: an event `progress` whenever the status, the stage or the number of configurations placed "
    "changes (and one at once), then one event `end` with the final status, after which the stream ends "
    "(close the EventSource on `end`: it would reconnect otherwise). Each `data` is a JSON `JobEvent`: "
    "`status`, `stage` (geometry, placement, grid, report), `done` of `total` configurations placed and "
    "`message`, e.g. \"placement 3 of 10\". A comment line every 15 s keeps idle connections open.")


EVENTS_PATH = "/v1/dimensionings/{job_id}/events"
#: One event of the stream, as an EventSource reads it (Open API 3.1 has no ``itemSchema``: the
#: ``text/event-stream`` schema describes each event, schemathesis reads it so): its ``data`` is a
#: JSON :class:`JobEvent`. A bare ``{"type": "string"}`` here was an event-schema violation of
#: every event (found by fuzzing).
EVENT_SCHEMA = {
    "type": "object", "required": ["event", "id", "data"],
    "properties": {
        "event": {"enum": ["progress", "end"]},
        "id": {"type": "string", "description": "1, 2, … in the order sent"},
        "retry": {"type": "integer", "minimum": 0, "description": "ms; in the first event only"},
        "data": {"type": "string", "contentMediaType": "application/json",
                 "contentSchema": {"$ref": "#/components/schemas/JobEvent"}},
    },
}


def events_openapi(doc: dict[str, Any]) -> dict[str, Any]:
    """``doc`` with :data:`EVENT_SCHEMA` as the event stream's schema and ``JobEvent`` (and the
    enums it uses) among its components."""
    schemas = doc.setdefault("components", {}).setdefault("schemas", {})
    event = JobEvent.model_json_schema(ref_template="#/components/schemas/{model}")
    for name, sub in event.pop("$defs", {}).items():
        schemas.setdefault(name, sub)
    schemas.setdefault("JobEvent", event)
    doc["paths"][EVENTS_PATH]["get"]["responses"]["200"]["content"]["text/event-stream"]["schema"] = EVENT_SCHEMA
    return doc


@router.get(EVENTS_PATH, operation_id="stream_dimensioning_events",
            response_class=StreamingResponse, description=_EVENTS_DOC,
            responses={200: {"description": "The event stream; each event's data is a JobEvent",
                             "content": {"text/event-stream": {"schema": EVENT_SCHEMA}}},
                       **problem_responses(404)})
async def stream_events(job_id: str, request: Request, session: SessionDep):
    await run_in_threadpool(jobs.get_job, session, job_id)   # an unknown job is a 404, not an empty stream
    session_factory = request.app.state.session_factory

    async def events():
        # a session per read, none held between: the stream may last as long as the job
        sent, last, idle_s = 0, None, 0.0
        while True:
            event = await run_in_threadpool(_read_event, session_factory, job_id)
            if event is None:       # deleted while followed
                return
            if event != last:
                sent += 1
                yield _sse("progress", event, sent, retry_ms=1000 * jobs.POLL_AFTER_S if sent == 1 else None)
                last, idle_s = event, 0.0
            if event.status in FINISHED:
                sent += 1
                yield _sse("end", event, sent)
                return
            await asyncio.sleep(EVENT_POLL_S)
            idle_s += EVENT_POLL_S
            if idle_s >= EVENT_KEEPALIVE_S:
                yield b": keep-alive\n\n"
                idle_s = 0.0

    return StreamingResponse(events(), media_type="text/event-stream",
                             headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"})


def _recalc_out(session, rec: Recalculation) -> RecalculationOut:
    rows = [session.get(Dimensioning, j) for j in rec.job_ids]
    done = sum(1 for j in rows if j is not None and j.status in FINISHED)
    status = rec.status
    if status == JobStatus.RUNNING and done == len(rows):
        status = JobStatus.SUCCEEDED if all(j.status == JobStatus.SUCCEEDED for j in rows if j) else JobStatus.FAILED
        rec.status = status
        from gripdb.models.base import utcnow
        rec.finished_at = utcnow()
        session.flush()
    return RecalculationOut(id=rec.id, scope=rec.scope, status=status, job_ids=rec.job_ids, done=done,
                            total=len(rows), created_at=rec.created_at, finished_at=rec.finished_at)


@router.post("/v1/recalculations", operation_id="create_recalculation", status_code=202,
             response_model=RecalculationOut, dependencies=[WriteKey],
             responses={202: headers_doc("Location"), **problem_responses(401, 403, 422)})
async def create_recalculation(body: RecalculationIn, request: Request, response: Response, session: SessionDep):
    """Recompute stale (or all) finished results on the cluster, or only those of ``job_ids``; earlier
    results stay retrievable.
    Idempotent: jobs already being recomputed are not queued twice, and up-to-date results are
    not recomputed by ``scope=stale``."""
    from gripdb.jobs.recalc import start_recalculation

    rec = await run_in_threadpool(start_recalculation, session, body.scope, body.job_ids)
    await run_in_threadpool(session.commit)
    for job_id in rec.job_ids:
        _engine(request).submit(job_id)
    response.headers["Location"] = f"/v1/recalculations/{rec.id}"
    return await run_in_threadpool(_recalc_out, session, rec)


@router.get("/v1/recalculations/{recalculation_id}", operation_id="get_recalculation",
            response_model=RecalculationOut, responses=problem_responses(404))
def get_recalculation(recalculation_id: str, session: SessionDep):
    rec = session.get(Recalculation, recalculation_id)
    if rec is None:
        raise NotFound(f"recalculation {recalculation_id} does not exist",
                       errors=[{"field": "recalculation_id", "value": recalculation_id}])
    return _recalc_out(session, rec)


def install(app: FastAPI) -> None:
    """Start the job engine in the app's lifespan (never at import)."""
    from gripdb.jobs.engine import JobEngine

    async def start(app: FastAPI) -> None:
        settings = app.state.settings
        app.state.job_engine = JobEngine(app.state.session_factory, address=settings.dask_address,
                                         n_workers=settings.dask_workers, processes=settings.dask_processes)
        await app.state.job_engine.start()

    async def stop(app: FastAPI) -> None:
        await app.state.job_engine.stop()

    app.state.startup_hooks.append(start)
    app.state.shutdown_hooks.append(stop)

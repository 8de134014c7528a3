"""Dimensioning jobs (docs/model.md §5) and recalculations: 202 + Location, status resources."""

from typing import Annotated, Any, Literal, Optional

from fastapi import APIRouter, FastAPI, Header, Query, Request, Response

from gripdb.jobs import service as jobs
from gripdb.models.jobs import FINISHED, UNFINISHED, JobStatus
from gripdb.jobs.schemas import DimensioningRequest
from gripdb.models import Dimensioning, Recalculation
from service.deps import SessionDep, WriteKey
from service.problems import problem_responses
from gripdb.parameters import DB_INT_MAX
from service.schemas import Offset, Output, Page, StrictInput

router = APIRouter(tags=["dimensionings"])


class JobOut(Output):
    id: str
    part_id: int
    status: JobStatus
    progress: dict[str, int]
    revision: int
    error: Optional[str] = None
    stale: Optional[bool] = None
    stale_reasons: list[str] = []
    created_at: Any = None
    started_at: Any = None
    finished_at: Any = None
    request: dict[str, Any]
    result: Optional[dict[str, Any]] = None
    provenance: Optional[dict[str, Any]] = None


class JobPage(Page[JobOut]):
    """A page of dimensioning jobs (without their results)."""


class ResultRevision(Output):
    revision: int
    created_at: Any
    result: dict[str, Any]
    provenance: dict[str, Any]


class RecalculationIn(StrictInput):
    scope: Literal["stale", "all"] = "stale"


class RecalculationOut(Output):
    id: str
    scope: str
    status: str
    job_ids: list[str]
    done: int = 0
    total: int = 0
    created_at: Any = None
    finished_at: Any = None


def _engine(request: Request):
    return request.app.state.job_engine


_UNKNOWN: Any = object()


def _job_out(session, job: Dimensioning, *, with_result: bool = True, stale: Any = _UNKNOWN) -> JobOut:
    """The job resource; ``with_result=False`` for list pages (results can be large). ``stale``:
    the job's entry of :func:`gripdb.jobs.service.job_staleness`, computed here when not given."""
    if stale is _UNKNOWN:
        stale = jobs.job_staleness(session, [job])[job.id]
    shown = jobs.current_result(session, job) if with_result else None
    return JobOut(id=job.id, part_id=job.part_id, status=job.status,
                  progress={"done": job.progress_done, "total": job.progress_total}, revision=job.revision,
                  error=job.error, stale=None if stale is None else bool(stale), stale_reasons=stale or [],
                  created_at=job.created_at, started_at=job.started_at, finished_at=job.finished_at,
                  request=job.request, result=(shown.result | {"provenance": shown.provenance}) if shown else None,
                  provenance=shown.provenance if shown else None)


@router.post("/v1/dimensionings", operation_id="create_dimensioning", status_code=202, response_model=JobOut,
             dependencies=[WriteKey], responses=problem_responses(401, 403, 404, 413, 422))
async def create_dimensioning(body: DimensioningRequest, request: Request, response: Response, session: SessionDep,
                              idempotency_key: Annotated[Optional[str], Header(alias="Idempotency-Key",
                                                                              max_length=200)] = None):
    """Queue a dimensioning job; 202 with ``Location``. A malformed or impossible request is a 422
    now. The same ``Idempotency-Key`` with the same body returns the same job."""
    from fastapi.concurrency import run_in_threadpool

    job, created = await run_in_threadpool(jobs.create_job, session, body, idempotency_key)
    await run_in_threadpool(session.commit)
    if created or job.status in UNFINISHED:
        _engine(request).submit(job.id)
    response.headers["Location"] = f"/v1/dimensionings/{job.id}"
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
    return JobPage(items=[_job_out(session, j, with_result=False, stale=staleness[j.id]) for j in page],
                   total=total, limit=limit, offset=offset)


@router.get("/v1/dimensionings/{job_id}", operation_id="get_dimensioning", response_model=JobOut,
            responses=problem_responses(404))
def get_dimensioning(job_id: str, session: SessionDep):
    return _job_out(session, jobs.get_job(session, job_id))


@router.get("/v1/dimensionings/{job_id}/results", operation_id="list_dimensioning_results",
            response_model=list[ResultRevision], responses=problem_responses(404))
def list_results(job_id: str, session: SessionDep):
    """Every computed revision of the job's result, oldest first (recalculation keeps them)."""
    job = jobs.get_job(session, job_id)
    return [ResultRevision(revision=r.revision, created_at=r.created_at, result=r.result, provenance=r.provenance)
            for r in jobs.results(session, job)]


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
             response_model=RecalculationOut, dependencies=[WriteKey], responses=problem_responses(401, 403, 422))
async def create_recalculation(body: RecalculationIn, request: Request, response: Response, session: SessionDep):
    """Recompute stale (or all) finished results on the cluster; earlier results stay retrievable.
    Idempotent: jobs already being recomputed are not queued twice, and up-to-date results are
    not recomputed by ``scope=stale``."""
    from fastapi.concurrency import run_in_threadpool

    from gripdb.jobs.recalc import start_recalculation

    rec = await run_in_threadpool(start_recalculation, session, body.scope)
    await run_in_threadpool(session.commit)
    for job_id in rec.job_ids:
        _engine(request).submit(job_id)
    response.headers["Location"] = f"/v1/recalculations/{rec.id}"
    return await run_in_threadpool(_recalc_out, session, rec)


@router.get("/v1/recalculations/{recalculation_id}", operation_id="get_recalculation",
            response_model=RecalculationOut, responses=problem_responses(404))
def get_recalculation(recalculation_id: str, session: SessionDep):
    from gripdb.errors import NotFound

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

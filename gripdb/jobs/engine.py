"""The job engine on Dask distributed.

``Client()`` with no address starts an in-process ``LocalCluster`` (the embedded default);
``GRIPDB_DASK_ADDRESS=tcp://host:8786`` points the same code at a cluster. The coordinator of a
job runs in the API process (an asyncio task); the heavy work runs on the workers: one task for
the part's geometry, one per (n, gripper) configuration. Job state lives in the database, so a
job whose tasks are lost (worker killed, API restarted) is resumed from its rows: finished
configurations are kept, unfinished ones are submitted again (tasks are pure and idempotent).
"""

from __future__ import annotations

import asyncio
import logging
import os
import time
import traceback
from typing import Any

from sqlalchemy.orm import Session, sessionmaker

from gripdb.errors import InvalidInput
from gripdb.jobs import compute, service
from gripdb.jobs.schemas import DimensioningRequest
from gripdb.models.base import utcnow
from gripdb.models.jobs import JobStage, JobStatus, TaskStatus
from gripdb.core.geometry.params import GeometryParams
from gripdb.core.geometry.pipeline import PartGeometry
from gripdb.parts import geometry as part_geometry
from gripdb.parts import service as parts
from gripdb.provenance import code_version

log = logging.getLogger("gripdb.jobs")


def _geometry_task(cached_blob: bytes | None, mesh_npz: bytes | None, geometry_params: dict[str, Any]):
    """The part's geometry: decoded from the cache's bytes (``PartGeometry.to_bytes``, plain
    arrays, never unpickled) when the coordinator found them, else analysed from the mesh."""
    if cached_blob is not None:
        return PartGeometry.from_bytes(cached_blob)
    return compute.analyse(mesh_npz, geometry_params)


def _encode_task(geometry: PartGeometry) -> bytes:
    """The geometry as the cache stores it, encoded where it was computed."""
    return geometry.to_bytes()


def _configuration_task(geometry, spec: dict[str, Any]) -> dict[str, Any]:
    started = time.perf_counter()
    result = compute.place_configuration(geometry, spec)
    result["seconds"] = time.perf_counter() - started
    result["code_version"] = code_version()     # the worker's: it may run other code than the API
    return result


def _stored_request(body: dict[str, Any]) -> DimensioningRequest:
    """A stored request, validated under this version's rules. One accepted by an earlier
    version may break a rule added since (a floor, the cell limit): its recalculation then fails
    with that said in words, and the job's earlier results stay."""
    from pydantic import ValidationError

    try:
        return DimensioningRequest.model_validate(body)
    except ValidationError as exc:
        from gripdb.validation import problem_in_words

        problems = "; ".join(f"{'.'.join(str(p) for p in e['loc']) or 'request'} {problem_in_words(e)}"
                             for e in exc.errors())
        raise InvalidInput(f"the stored request no longer passes this version's rules ({problems}); "
                           "earlier results are kept: submit a corrected request as a new job",
                           errors=[{"field": ".".join(str(p) for p in e["loc"]), "problem": problem_in_words(e)}
                                   for e in exc.errors()]) from None


class JobEngine:
    """Runs dimensioning jobs on a Dask cluster; one coordinator coroutine per job."""

    def __init__(self, session_factory: sessionmaker[Session], *, address: str | None = None,
                 n_workers: int | None = None, processes: bool = True) -> None:
        self.session_factory = session_factory
        self.address = address
        self.n_workers = n_workers or os.cpu_count() or 1
        self.processes = processes
        self.client = None
        self.cluster = None
        self._running: dict[str, asyncio.Task] = {}
        self._client_lock: asyncio.Lock | None = None

    async def start(self, *, resume: bool = True) -> None:
        """With ``resume`` (the API's engine), resume the jobs that were queued or running when the
        previous process stopped. A command-line run passes ``resume=False``: jobs queued or
        running in the database may be a live server's, and a second coordinator would compute
        them twice and race it to store the result. The cluster itself starts with the first
        job, so a process that serves only data costs nothing."""
        self._client_lock = asyncio.Lock()
        if resume:
            for job_id in await asyncio.to_thread(self._unfinished):
                self.submit(job_id)

    async def ensure_client(self):
        from distributed import Client, LocalCluster

        async with self._client_lock:
            if self.client is None:
                if self.address:
                    self.client = await Client(self.address, asynchronous=True)
                else:
                    # dashboard on a free port: a fixed 8787 collides with any other cluster here
                    self.cluster = await LocalCluster(n_workers=self.n_workers, threads_per_worker=1,
                                                      processes=self.processes, asynchronous=True,
                                                      dashboard_address=":0")
                    self.client = await Client(self.cluster, asynchronous=True)
        return self.client

    async def stop(self) -> None:
        for task in list(self._running.values()):
            task.cancel()
        for task in list(self._running.values()):
            try:
                await task
            except BaseException:  # cancelled coordinators; their jobs resume at the next start
                pass
        if self.client is not None:
            await self.client.close()
        if self.cluster is not None:
            await self.cluster.close()

    def _unfinished(self) -> list[str]:
        with self.session_factory() as session:
            return service.unfinished_jobs(session)

    def submit(self, job_id: str) -> None:
        """Start (or resume) the job's coordinator unless one is already running."""
        if job_id in self._running and not self._running[job_id].done():
            return
        task = asyncio.get_running_loop().create_task(self._run(job_id), name=f"dimensioning-{job_id}")
        self._running[job_id] = task
        task.add_done_callback(lambda t, j=job_id: self._running.pop(j, None) if self._running.get(j) is t else None)

    async def wait(self, job_id: str) -> None:
        task = self._running.get(job_id)
        if task is not None:
            await asyncio.shield(task)

    # --- the coordinator ------------------------------------------------------------------------
    def _prepare(self, job_id: str):
        with self.session_factory() as session, session.begin():
            job = service.get_job(session, job_id)
            if job.snapshot is None or job.snapshot_revision != job.revision:
                request = _stored_request(job.request)
                job.snapshot = service.validate_request(session, request)
                job.snapshot_revision = job.revision
            snapshot = job.snapshot
            tasks = service.ensure_tasks(session, job, snapshot)
            # a job resumed after an upgrade: configurations placed by other code are placed again,
            # so one result never mixes code versions
            for t in tasks:
                if t.status == TaskStatus.DONE and (t.result or {}).get("code_version") != code_version():
                    t.status, t.result, t.seconds = TaskStatus.PENDING, None, None
            done = [t for t in tasks if t.status == TaskStatus.DONE]
            # every configuration placed already (a resumed job): straight to the grid
            stage = JobStage.GEOMETRY if len(done) < len(tasks) else JobStage.GRID
            service.mark(session, job, status=JobStatus.RUNNING, started_at=job.started_at or utcnow(),
                         attempts=job.attempts + 1, progress_done=len(done), progress_stage=stage)
            pending = [(t.id, service.task_spec(job.request, snapshot, t)) for t in tasks if t.status != TaskStatus.DONE]
            return job.request, snapshot, pending

    def _geometry_input(self, part_id: int, geometry_params: dict[str, Any]) -> tuple[bytes | None, bytes | None]:
        """(cached geometry bytes, None) or (None, the stored mesh): the mesh is only shipped to
        the workers when the geometry is not cached. A transaction of its own that writes nothing:
        reading the cache marks the row used from another connection, which SQLite would make
        wait behind :meth:`_prepare`'s writes."""
        with self.session_factory() as session:
            part = parts.get_part(session, part_id)
            blob = part_geometry.cached_geometry_blob(session, part, GeometryParams.from_dict(geometry_params))
            return (blob, None) if blob is not None else (None, parts.stored_mesh_npz(session, part))

    def _cache_geometry(self, part_id: int, geometry_params: dict[str, Any], blob: bytes) -> None:
        with self.session_factory() as session, session.begin():
            part = parts.get_part(session, part_id)
            part_geometry.store_geometry_blob(session, part, GeometryParams.from_dict(geometry_params), blob)

    def _mark_stage(self, job_id: str, stage: JobStage) -> None:
        """Record the stage the job enters, in a transaction of its own so that the job resource
        and its event stream (other sessions) see it while the stage runs."""
        with self.session_factory() as session, session.begin():
            service.mark(session, service.get_job(session, job_id), progress_stage=stage)

    def _store_task(self, task_id: int, result: dict[str, Any]) -> None:
        from gripdb.models import DimensioningTask

        with self.session_factory() as session, session.begin():
            task = session.get(DimensioningTask, task_id)
            task.result, task.status, task.seconds = result, TaskStatus.DONE, result.get("seconds")
            job = service.get_job(session, task.dimensioning_id)
            job.progress_done = min(job.progress_total, job.progress_done + 1)

    def _finish(self, job_id: str, snapshot: dict[str, Any], started: float) -> None:
        from sqlalchemy import select

        from gripdb.models import DimensioningTask

        self._mark_stage(job_id, JobStage.GRID)
        # read and computed without writing; nothing else writes a running job's tasks
        with self.session_factory() as session:
            job = service.get_job(session, job_id)
            tasks = list(session.execute(select(DimensioningTask).where(
                DimensioningTask.dimensioning_id == job.id, DimensioningTask.revision == job.revision)
                .order_by(DimensioningTask.id)).scalars())
            configs = [t.result for t in tasks if t.role == "candidate"]
            reference = next((t.result for t in tasks if t.role == "reference"), None)
            mass = service.job_mass_kg(job.request, snapshot)
            t0 = time.perf_counter()
            result = compute.assemble(job.request, snapshot["ejectors"], configs, reference, mass_kg=mass)
            result["timings"] = {"total_s": time.perf_counter() - started,
                                 "assemble_s": time.perf_counter() - t0,
                                 "configuration_s": {f"{t.role}:{t.cup_count}x{t.gripper_id}": t.seconds
                                                     for t in tasks}}
            task_code_versions = [t.result.get("code_version") or "unknown" for t in tasks]
        self._mark_stage(job_id, JobStage.REPORT)
        with self.session_factory() as session, session.begin():
            job = service.get_job(session, job_id)
            prov = service.provenance(snapshot, job, task_code_versions)
            service.store_result(session, job, result, prov)
            service.mark(session, job, status=JobStatus.SUCCEEDED, finished_at=utcnow(), progress_done=job.progress_total)

    def _fail(self, job_id: str, message: str) -> None:
        with self.session_factory() as session, session.begin():
            job = service.get_job(session, job_id)
            service.mark(session, job, status=JobStatus.FAILED, error=message[:4000], finished_at=utcnow())

    async def _run(self, job_id: str) -> None:
        started = time.perf_counter()
        try:
            request, snapshot, pending = await asyncio.to_thread(self._prepare, job_id)
            if pending:
                import dask
                from distributed import as_completed

                blob, mesh_npz = await asyncio.to_thread(self._geometry_input, snapshot["part"]["id"],
                                                         snapshot["geometry_params"])
                client = await self.ensure_client()
                # The input travels inside the geometry task, not scattered ahead: the scheduler
                # keeps a task's arguments and runs it again when the worker holding its result
                # dies, whereas scattered bytes lost with the one worker holding them are gone
                # (a worker killed right after the scatter, before the broadcast had copied them,
                # failed the job with "lost dependencies"). Sent once per job, so the warning
                # about a large graph (the cached geometry of a big part is tens of MB) is moot.
                with dask.config.set({"distributed.admin.large-graph-warning-threshold": "1 GiB"}):
                    geometry = client.submit(_geometry_task, blob, None if blob is not None else mesh_npz,
                                             snapshot["geometry_params"], key=f"geometry-{job_id}-{time.time_ns()}",
                                             retries=2)
                futures = {client.submit(_configuration_task, geometry, spec, retries=2,
                                         key=f"config-{job_id}-{task_id}-{time.time_ns()}"): task_id
                           for task_id, spec in pending}
                # the client's own loop: without it as_completed follows the process's default
                # client, and another client opened and closed in this process (a diagnostic, a
                # test's observer) would leave every running job waiting for ever
                async for future in as_completed([geometry, *futures], loop=client.loop):
                    if future.key == geometry.key:
                        if future.status != "finished":
                            await future        # raises the geometry's error (its result is not fetched)
                        # the placements start once the geometry is there
                        await asyncio.to_thread(self._mark_stage, job_id, JobStage.PLACEMENT)
                        continue
                    result = await future
                    await asyncio.to_thread(self._store_task, futures[future], result)
                if blob is None:
                    try:
                        new_blob = await client.submit(_encode_task, geometry, retries=2)
                        await asyncio.to_thread(self._cache_geometry, snapshot["part"]["id"],
                                                snapshot["geometry_params"], new_blob)
                    except Exception:  # the cache is an optimisation: the job's result does not depend on it
                        log.warning("could not cache the geometry of part %s", snapshot["part"]["id"], exc_info=True)
            await asyncio.to_thread(self._finish, job_id, snapshot, started)
        except asyncio.CancelledError:
            raise  # shutting down: the job stays running/queued and resumes at the next start
        except Exception as exc:  # a task that raises marks the job failed with the reason
            detail = getattr(exc, "detail", None) or f"{type(exc).__name__}: {exc}"
            log.error("dimensioning %s failed: %s\n%s", job_id, detail, traceback.format_exc())
            await asyncio.to_thread(self._fail, job_id, detail)

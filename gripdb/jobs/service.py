"""Dimensioning jobs in the database: creation (with idempotency keys), the data snapshot and
provenance a run computes from, task bookkeeping, results and staleness."""

from __future__ import annotations

import hashlib
import json
import uuid
from typing import Any

from sqlalchemy import and_, exists, func, or_, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from gripdb.calculation import loads
from gripdb.provenance import code_version, package_version
from gripdb.catalog.defaults import ILLUSTRATIVE
from gripdb.catalog.rows import dataset_version
from gripdb.catalog.schemas import suction_area_mm2
from gripdb.core import pneumatics
from gripdb.core.geometry.params import GeometryParams
from gripdb.errors import Conflict, InvalidInput, NotFound
from gripdb.core.pneumatics import DEFAULT_LEAK_REFERENCE_VOLUME_CM3
from gripdb.jobs.schemas import DimensioningRequest
from gripdb.models.jobs import UNFINISHED, JobStatus, TaskStatus
from gripdb.models import (Dimensioning, DimensioningResult, DimensioningTask, Ejector, EjectorCurvePoint, Gripper,
                           HoldingFactor, LeakageRate, Part)
from gripdb.models.base import utcnow
from gripdb.parts import geometry as part_geometry
from gripdb.parts import service as parts
from gripdb.repositories import data as repo


#: Most grid cells one job may compute and store: configurations × ejectors × targets × minima.
#: The answer holds every cell (≈ 40 bytes of JSON each, ≈ 40 MB at the limit) and is assembled,
#: stored and served whole by the API process; the paper's door (10 configurations, 4 ejectors,
#: 51 × 70 pressures) is 143 000.
MAX_JOB_CELLS = 1_000_000


def request_hash(body: dict[str, Any]) -> str:
    return hashlib.sha256(json.dumps(body, sort_keys=True, default=str).encode()).hexdigest()


def geometry_params_for(part: Part, request: DimensioningRequest) -> GeometryParams:
    """The part's geometry parameters with the request's overrides."""
    overrides = {k: v for k, v in request.geometry.model_dump().items() if v is not None}
    overrides.setdefault("grip_side", part.grip_side)
    if part.center_of_mass_mm is not None:
        overrides.setdefault("center_of_mass_mm", tuple(part.center_of_mass_mm))
    return GeometryParams(**overrides)


def _grippers(session: Session, request: DimensioningRequest) -> list[Gripper]:
    if request.gripper_ids is not None:
        return [repo.get_gripper(session, gid, field=f"gripper_ids[{i}]") for i, gid in enumerate(request.gripper_ids)]
    return [repo.get_gripper_by_diameter(session, d, field=f"diameters_mm[{i}]")
            for i, d in enumerate(request.diameters_mm or [])]


def _reference_gripper(session: Session, request: DimensioningRequest) -> Gripper | None:
    ref = request.reference
    if ref is None:
        return None
    if ref.gripper_id is not None:
        return repo.get_gripper(session, ref.gripper_id, field="reference.gripper_id")
    return repo.get_gripper_by_diameter(session, ref.diameter_mm, field="reference.diameter_mm")


def validate_request(session: Session, request: DimensioningRequest) -> dict[str, Any]:
    """Everything that makes a request impossible is found here, before a job exists (422 now,
    not a failed job later). Returns the data snapshot the job computes from."""
    part = parts.get_part(session, request.part_id)
    roughness = request.roughness_rz_um if request.roughness_rz_um is not None else part.roughness_rz_um
    if roughness is None:
        raise InvalidInput("the part has no roughness_rz_um and the request gives none; the leakage table is "
                           "keyed by roughness", errors=[{"field": "roughness_rz_um", "problem": "missing"}])
    if request.load is not None:
        mass_kg = request.load.mass_kg if request.load.mass_kg is not None else part.mass_kg
        if mass_kg is None:
            raise InvalidInput("load mode needs load.mass_kg or the part's mass_kg",
                               errors=[{"field": "load.mass_kg", "problem": "missing"}])
        try:
            loads.required_force_n(request.load, mass_kg)  # an impossible load is a 422 now
        except InvalidInput as exc:
            for error in exc.errors:
                error["field"] = "load." + str(error.get("field", ""))
            raise
    grid = request.pressure_grid
    if grid.minimum_mbar.start >= grid.target_mbar.stop:
        raise InvalidInput("every minimum_mbar is at or above every target_mbar: the grid has no cell",
                           errors=[{"field": "pressure_grid.minimum_mbar.start", "value": grid.minimum_mbar.start,
                                    "limit": {"lt": grid.target_mbar.stop}}])
    for axis in ("target_mbar", "minimum_mbar"):
        stop = getattr(grid, axis).stop
        if stop >= request.ambient_mbar:
            raise InvalidInput(f"pressure_grid.{axis}.stop must be below ambient_mbar",
                               errors=[{"field": f"pressure_grid.{axis}.stop", "value": stop,
                                        "limit": {"lt": request.ambient_mbar}}])
    if request.reference and request.reference.target_mbar >= request.ambient_mbar:
        raise InvalidInput("reference.target_mbar must be below ambient_mbar",
                           errors=[{"field": "reference.target_mbar", "value": request.reference.target_mbar,
                                    "limit": {"lt": request.ambient_mbar}}])
    grippers = _grippers(session, request)
    ref_gripper = _reference_gripper(session, request)
    # each ejector with the request field that chose it, which names it in an error about its curve
    if request.ejector_ids is not None:
        chosen = [(repo.get_ejector(session, eid, field=f"ejector_ids[{i}]"), f"ejector_ids[{i}]")
                  for i, eid in enumerate(request.ejector_ids)]
    else:
        chosen = [(e, "ejector_ids") for e in repo.list_ejectors(session)]
        if not chosen:
            raise InvalidInput("the ejector table is empty", errors=[{"field": "ejector_ids", "problem": "no ejectors"}])
    ejectors = [e for e, _ in chosen]
    # an incomplete curve (being built point by point) is a 422 now, naming the ejector and the point
    curve_points = {e.id: repo.ejector_curve_points(session, e.id, field=field) for e, field in chosen}
    # candidates × hose sizes (§9.3), and the reference with its one hose
    hose_sizes = len(request.hose_inner_diameters_mm or [request.hose.inner_diameter_mm])
    configurations = len(request.cup_counts) * len(grippers) * hose_sizes + (1 if request.reference else 0)
    n_targets = pneumatics.pressure_axis_points(**grid.target_mbar.model_dump())
    n_minima = pneumatics.pressure_axis_points(**grid.minimum_mbar.model_dump())
    cells = configurations * len(ejectors) * n_targets * n_minima
    if cells > MAX_JOB_CELLS:
        raise InvalidInput(f"the job would compute {configurations} configurations × {len(ejectors)} ejectors × "
                           f"{n_targets} × {n_minima} pressures = {cells} cells, more than {MAX_JOB_CELLS}: "
                           "coarsen pressure_grid or give fewer cup_counts, grippers, hose sizes or ejector_ids",
                           errors=[{"field": "pressure_grid", "value": cells, "limit": {"max_cells": MAX_JOB_CELLS}}])
    all_grippers = {g.id: g for g in grippers + ([ref_gripper] if ref_gripper else [])}
    illustrative: dict[str, list[int]] = {"grippers": [], "holding_factors": [], "leakage_rates": [], "ejectors": [],
                                          "ejector_curve_points": []}
    gripper_data, versions = {}, {"grippers": {}, "holding_factors": {}, "leakage_rates": {}, "ejectors": {},
                                  "ejector_curve_points": {}}
    for g in all_grippers.values():
        leak = repo.find_leakage_rate(session, g.id, roughness)
        factors = repo.holding_factors_by_class(session, g.id)
        # keyed by str(id): the snapshot is stored as JSON, whose object keys are strings
        gripper_data[str(g.id)] = gripper_snapshot(g, factors, leak)
        versions["grippers"][str(g.id)] = g.version
        # every nGOI and leakage row of the gripper: a row added or changed can change the answer
        for row in factors.values():
            versions["holding_factors"][str(row.id)] = row.version
        for row in session.execute(select(LeakageRate).where(LeakageRate.gripper_id == g.id)).scalars():
            versions["leakage_rates"][str(row.id)] = row.version
        # the rows the answer is computed from that still carry the default set's marker
        if ILLUSTRATIVE in (g.notes or ""):
            illustrative["grippers"].append(g.id)
        illustrative["holding_factors"] += [row.id for row in factors.values() if ILLUSTRATIVE in (row.source or "")]
        if ILLUSTRATIVE in (leak.source or ""):
            illustrative["leakage_rates"].append(leak.id)
    for e in ejectors:
        versions["ejectors"][str(e.id)] = e.version
        if ILLUSTRATIVE in (e.source or ""):
            illustrative["ejectors"].append(e.id)
        for point in curve_points[e.id] or []:
            versions["ejector_curve_points"][str(point.id)] = point.version
            if ILLUSTRATIVE in (point.source or ""):
                illustrative["ejector_curve_points"].append(point.id)
    geometry = geometry_params_for(part, request)
    try:
        part_geometry.check_params(session, part, geometry)   # a pitch below the floor is a 422 now
    except InvalidInput as exc:
        for error in exc.errors:
            error["field"] = "geometry." + str(error.get("field", ""))
        raise
    return {
        "part": {"id": part.id, "sha256": part.sha256, "mass_kg": part.mass_kg},
        "roughness_rz_um": roughness,
        "grippers": gripper_data,
        "candidate_gripper_ids": [g.id for g in grippers],
        "reference_gripper_id": ref_gripper.id if ref_gripper else None,
        "ejectors": [repo.ejector_snapshot(e, curve_points[e.id]) for e in ejectors],
        "geometry_params": geometry.to_dict(),
        "data_versions": versions,
        "dataset_version": dataset_version(session),
        "illustrative_data": any(illustrative.values()),
        "illustrative_rows": {table: sorted(set(ids)) for table, ids in illustrative.items() if ids},
    }


def create_job(session: Session, request: DimensioningRequest, idempotency_key: str | None) -> tuple[Dimensioning, bool]:
    """(job, created). The same idempotency key and body return the existing job; the same key
    with another body is a 422."""
    body = request.model_dump(mode="json")
    digest = request_hash(body)
    if idempotency_key is not None:
        existing = session.execute(select(Dimensioning).where(Dimensioning.idempotency_key == idempotency_key)
                                   ).scalars().first()
        if existing is not None:
            if existing.request_sha256 != digest:
                raise InvalidInput("this Idempotency-Key was used with another request body",
                                   errors=[{"field": "Idempotency-Key", "value": idempotency_key,
                                            "problem": "reused with a different body"}])
            return existing, False
    validate_request(session, request)
    job = Dimensioning(id=str(uuid.uuid4()), part_id=request.part_id, status=JobStatus.QUEUED, request=body,
                       request_sha256=digest, idempotency_key=idempotency_key, revision=1)
    try:
        with session.begin_nested():
            session.add(job)
            session.flush()
    except IntegrityError:
        # a concurrent request with the same key committed first: answer as if we came second
        if idempotency_key is None:
            raise
        return create_job(session, request, idempotency_key)
    return job, True


#: how long a client polling an unfinished job is asked to wait between reads (``Retry-After``,
#: seconds): one configuration's placement takes seconds, a whole job tens of seconds to minutes
POLL_AFTER_S = 2


def get_job(session: Session, job_id: str) -> Dimensioning:
    job = session.get(Dimensioning, job_id)
    if job is None:
        raise NotFound(f"dimensioning {job_id} does not exist", errors=[{"field": "id", "value": job_id}])
    return job


def current_result(session: Session, job: Dimensioning) -> DimensioningResult | None:
    return session.execute(select(DimensioningResult).where(DimensioningResult.dimensioning_id == job.id)
                           .order_by(DimensioningResult.revision.desc())).scalars().first()


def finished_result(session: Session, job_id: str, what: str = "a report") -> tuple[Dimensioning, DimensioningResult]:
    """(job, its current result row); :class:`NotFound` for an unknown job, :class:`Conflict`
    while it has no result (with :data:`POLL_AFTER_S` while it may still get one). ``what`` names
    what needs the result, in the message."""
    job = get_job(session, job_id)
    row = current_result(session, job)
    if row is None:
        detail = f"dimensioning {job_id} is not finished (status {job.status}); {what} needs its result"
        if job.status == JobStatus.FAILED:
            detail = f"dimensioning {job_id} failed without a result: {job.error or 'no error recorded'}"
        raise Conflict(detail, errors=[{"field": "job_id", "value": job_id, "problem": f"status {job.status}"}],
                       retry_after_s=POLL_AFTER_S if job.status in UNFINISHED else None)
    return job, row


def results(session: Session, job: Dimensioning) -> list[DimensioningResult]:
    return list(session.execute(select(DimensioningResult).where(DimensioningResult.dimensioning_id == job.id)
                                .order_by(DimensioningResult.revision)).scalars())


#: the tables whose rows a result used, as its provenance's ``data_versions`` names them
VERSIONED_TABLES = (("grippers", Gripper), ("holding_factors", HoldingFactor), ("leakage_rates", LeakageRate),
                    ("ejectors", Ejector), ("ejector_curve_points", EjectorCurvePoint))
#: dependent table → (its model, the column naming the parent, the parent's table, the parent's
#: singular): a result used every row of these of its grippers and ejectors, so one added makes it stale
DEPENDENT_TABLES = {"holding_factors": (HoldingFactor, "gripper_id", "grippers", "gripper"),
                    "leakage_rates": (LeakageRate, "gripper_id", "grippers", "gripper"),
                    "ejector_curve_points": (EjectorCurvePoint, "ejector_id", "ejectors", "ejector")}


def current_versions(session: Session) -> dict[str, dict[str, int]]:
    out: dict[str, dict[str, int]] = {}
    for name, model in VERSIONED_TABLES:
        out[name] = {str(i): v for i, v in session.execute(select(model.id, model.version))}
    return out


def stale_reasons(provenance: dict[str, Any], current: dict[str, dict[str, int]],
                  current_dependent_rows: dict[str, dict[str, set[str]]] | None = None) -> list[str]:
    """Why a stored result no longer matches the data and code it would be computed from now."""
    reasons = []
    if provenance.get("code_version") != code_version():
        reasons.append(f"code version {provenance.get('code_version')} → {code_version()}")
    # configurations placed by workers running other code (an external cluster not yet upgraded)
    other = sorted(set(provenance.get("task_code_versions", [])) - {code_version()})
    if other:
        reasons.append(f"configurations computed with code version {', '.join(other)}, not {code_version()}")
    for table, rows in provenance.get("data_versions", {}).items():
        for row_id, version in rows.items():
            now = current.get(table, {}).get(row_id)
            if now is None:
                reasons.append(f"{table} row {row_id} was deleted")
            elif now != version:
                reasons.append(f"{table} row {row_id} changed (v{version} → v{now})")
    # a job over every ejector (ejector_ids null) would consider the ones added since
    if "ejector_ids" in provenance.get("parameters", {}) and provenance["parameters"]["ejector_ids"] is None:
        recorded = set(provenance.get("data_versions", {}).get("ejectors", {}))
        added = sorted(int(i) for i in set(current.get("ejectors", {})) - recorded)
        if added:
            reasons.append(f"ejectors rows {added} added (the job uses every ejector)")
    # a row added to a used gripper's nGOI or leakage rows, or a used ejector's curve (a result
    # stored before the curves existed recorded none: any curve point of its ejectors is added)
    if current_dependent_rows:
        for table, per_parent in current_dependent_rows.items():
            _model, _column, parent_table, what = DEPENDENT_TABLES[table]
            recorded = set(provenance.get("data_versions", {}).get(table, {}))
            for parent_id, ids in per_parent.items():
                if parent_id in provenance.get("data_versions", {}).get(parent_table, {}):
                    added = ids - recorded
                    if added:
                        reasons.append(f"{table} rows {sorted(int(i) for i in added)} added for {what} {parent_id}")
    return reasons


def dependent_rows(session: Session) -> dict[str, dict[str, set[str]]]:
    """Per table of :data:`DEPENDENT_TABLES`: parent id → the ids of its rows (as strings, the
    provenance's JSON keys)."""
    out: dict[str, dict[str, set[str]]] = {}
    for table, (model, column, _parent, _what) in DEPENDENT_TABLES.items():
        out[table] = {}
        for row_id, parent_id in session.execute(select(model.id, getattr(model, column))):
            out[table].setdefault(str(parent_id), set()).add(str(row_id))
    return out


def _latest_provenance(session: Session, job_ids: list[str]) -> dict[str, dict[str, Any]]:
    """The provenance of each job's newest result revision (jobs without a result are absent)."""
    if not job_ids:
        return {}
    newest = (select(DimensioningResult.dimensioning_id, func.max(DimensioningResult.revision).label("revision"))
              .where(DimensioningResult.dimensioning_id.in_(job_ids))
              .group_by(DimensioningResult.dimensioning_id).subquery())
    stmt = (select(DimensioningResult.dimensioning_id, DimensioningResult.provenance)
            .join(newest, and_(DimensioningResult.dimensioning_id == newest.c.dimensioning_id,
                               DimensioningResult.revision == newest.c.revision)))
    return {job_id: prov for job_id, prov in session.execute(stmt)}


def job_staleness(session: Session, jobs: list[Dimensioning]) -> dict[str, list[str] | None]:
    """Per job, why its current result is stale ([] = up to date), or None without a result.
    Reads only the provenance of each job's newest result, not the result itself."""
    current, rows = current_versions(session), dependent_rows(session)
    latest = _latest_provenance(session, [job.id for job in jobs])
    return {job.id: None if job.id not in latest else stale_reasons(latest[job.id], current, rows) for job in jobs}


#: orders of the job list: oldest first (the default) or newest first; ties broken by id so pages
#: never overlap or skip a job
JOB_SORTS = ("created_at", "-created_at")
#: jobs whose staleness is judged per round trip when the list is filtered by ``stale``
STALE_SCAN_BATCH = 500


def _ordered_job_keys(session: Session, filters: list[Any], newest_first: bool):
    """The ids of the jobs matching ``filters`` in list order, in batches of
    :data:`STALE_SCAN_BATCH` (keyset pagination on (created_at, id): each batch is one indexed
    query, and no more than one batch of ids is held)."""
    created, job_id = Dimensioning.created_at, Dimensioning.id
    order = (created.desc(), job_id.desc()) if newest_first else (created.asc(), job_id.asc())
    last = None
    while True:
        stmt = select(created, job_id).where(*filters)
        if last is not None:
            after = (or_(created < last[0], and_(created == last[0], job_id < last[1])) if newest_first
                     else or_(created > last[0], and_(created == last[0], job_id > last[1])))
            stmt = stmt.where(after)
        keys = session.execute(stmt.order_by(*order).limit(STALE_SCAN_BATCH)).all()
        if not keys:
            return
        yield [k.id for k in keys]
        last = keys[-1]


def list_jobs(session: Session, *, part_id: int | None = None, status: str | None = None,
              stale: bool | None = None, sort: str = "created_at", limit: int = 50, offset: int = 0
              ) -> tuple[list[Dimensioning], int, dict[str, list[str] | None]]:
    """One page of the job list: (jobs of the page, total matching, staleness of the page's jobs
    as :func:`job_staleness`). ``part_id`` and ``status`` filter, count and page in SQL; only the
    page's rows are loaded.

    ``stale`` is not a column: a result is stale by comparing its provenance (JSON: row versions,
    code versions) with the tables now (:func:`stale_reasons`). With it, the jobs that can match
    (for ``stale=true`` those with a result, an SQL ``EXISTS``) are scanned in list order,
    :data:`STALE_SCAN_BATCH` ids and newest provenances per round trip: the time grows with the
    number of such jobs, the memory with the batch, and still only the page's job rows are
    loaded. A job without a result counts as not stale."""
    if sort not in JOB_SORTS:
        raise ValueError(f"sort must be one of {JOB_SORTS}")
    filters: list[Any] = []
    if part_id is not None:
        filters.append(Dimensioning.part_id == part_id)
    if status is not None:
        filters.append(Dimensioning.status == status)
    newest_first = sort.startswith("-")
    if stale is None:
        total = session.scalar(select(func.count()).select_from(Dimensioning).where(*filters))
        order = ((Dimensioning.created_at.desc(), Dimensioning.id.desc()) if newest_first
                 else (Dimensioning.created_at.asc(), Dimensioning.id.asc()))
        page = list(session.execute(select(Dimensioning).where(*filters).order_by(*order)
                                    .limit(limit).offset(offset)).scalars())
        return page, total, job_staleness(session, page)
    if stale:
        filters.append(exists().where(DimensioningResult.dimensioning_id == Dimensioning.id))
    current, rows = current_versions(session), dependent_rows(session)
    total, page_reasons = 0, {}
    for batch in _ordered_job_keys(session, filters, newest_first):
        latest = _latest_provenance(session, batch)
        for job_id in batch:
            reasons = None if job_id not in latest else stale_reasons(latest[job_id], current, rows)
            if bool(reasons) != stale:
                continue
            if offset <= total < offset + limit:
                page_reasons[job_id] = reasons
            total += 1
    by_id = {job.id: job for job in session.execute(
        select(Dimensioning).where(Dimensioning.id.in_(list(page_reasons)))).scalars()} if page_reasons else {}
    return [by_id[job_id] for job_id in page_reasons], total, page_reasons


def start_revision(session: Session, job: Dimensioning) -> None:
    """Queue a new computation of a finished job (recalculation); its earlier results stay."""
    if job.status in UNFINISHED:
        return
    job.revision += 1
    job.status = JobStatus.QUEUED
    job.error = None
    job.progress_done = 0
    job.progress_stage = None
    job.finished_at = None
    session.flush()


def mark(session: Session, job: Dimensioning, **fields) -> None:
    for k, v in fields.items():
        setattr(job, k, v)
    session.flush()


def ensure_tasks(session: Session, job: Dimensioning, snapshot: dict[str, Any]) -> list[DimensioningTask]:
    """The task rows of the job's current revision (created on first call, kept across restarts)."""
    tasks = list(session.execute(select(DimensioningTask).where(DimensioningTask.dimensioning_id == job.id,
                                                                DimensioningTask.revision == job.revision)).scalars())
    if tasks:
        return tasks
    request = job.request
    for gid in snapshot["candidate_gripper_ids"]:
        for n in request["cup_counts"]:
            tasks.append(DimensioningTask(dimensioning_id=job.id, revision=job.revision, role="candidate",
                                          cup_count=n, gripper_id=gid, status=TaskStatus.PENDING))
    if request.get("reference"):
        tasks.append(DimensioningTask(dimensioning_id=job.id, revision=job.revision, role="reference",
                                      cup_count=request["reference"]["cup_count"],
                                      gripper_id=snapshot["reference_gripper_id"], status=TaskStatus.PENDING))
    session.add_all(tasks)
    job.progress_total = len(tasks)
    session.flush()
    return tasks


def gripper_snapshot(gripper: Gripper, factors: dict[str, HoldingFactor], leak: LeakageRate | None
                     ) -> dict[str, Any]:
    """A gripper as a placement task sees it (JSON-able): diameter, effective area, internal
    volume, nGOI by surface class and the leakage row for the part's roughness (None: leak-free,
    for a placement that computes no air)."""
    return {"id": gripper.id, "name": gripper.name, "diameter_mm": gripper.diameter_mm,
            "area_mm2": suction_area_mm2(gripper.diameter_mm, gripper.effective_area_mm2),
            "internal_volume_cm3": gripper.internal_volume_cm3,
            "ngoi_by_class": {name: row.ngoi for name, row in factors.items()},
            "leak_rate_mbar_s": 0.0 if leak is None else leak.leak_rate_mbar_s,
            "leak_reference_volume_cm3": (DEFAULT_LEAK_REFERENCE_VOLUME_CM3 if leak is None
                                          else leak.reference_volume_cm3)}


def placement_spec(options: dict[str, Any], gripper: dict[str, Any], cup_count: int) -> dict[str, Any]:
    """What one placement task computes from (:func:`gripdb.jobs.compute.place_configuration`):
    the :class:`PlacementOptions` of a job request (stored, as a dict) or of a synchronous
    placement, and one gripper's snapshot (:func:`gripper_snapshot`)."""
    return {"cup_count": cup_count, "gripper": gripper, "ga": options["ga"], "hose": options["hose"],
            "seed": options["seed"], "variants": options["segmentation_variants"],
            "leak_scaling": options["leak_scaling"], "robustness_samples": options["robustness_samples"],
            "placement_tolerance_mm": options["placement_tolerance_mm"]}


def task_spec(job_request: dict[str, Any], snapshot: dict[str, Any], task: DimensioningTask) -> dict[str, Any]:
    """One placement task of a job; in load mode with the job's load (``section_11``), so that the
    worker also computes its perturbed layouts' §11 Δp_req (docs/model.md §11) in parallel with
    the other tasks, rather than the coordinator after all of them."""
    spec = placement_spec(job_request, snapshot["grippers"][str(task.gripper_id)], task.cup_count)
    load = job_request.get("load")
    if load:
        from gripdb.jobs.compute import section_11_key

        spec["section_11"] = section_11_key(load, job_mass_kg(job_request, snapshot))
    return spec


def job_mass_kg(job_request: dict[str, Any], snapshot: dict[str, Any]) -> float | None:
    """The mass a job's load is read with: the load's ``mass_kg``, else the part's (None: neither)."""
    return (job_request.get("load") or {}).get("mass_kg") or snapshot["part"]["mass_kg"]


def provenance(snapshot: dict[str, Any], job: Dimensioning, task_code_versions: list[str] | None = None
               ) -> dict[str, Any]:
    """What the result was computed from. ``task_code_versions``: the code versions the workers
    reported for the configurations (they may run other code than this process)."""
    return {
        "code_version": code_version(),
        "package_version": package_version(),
        "task_code_versions": sorted(set(task_code_versions or [])),
        "mesh_sha256": snapshot["part"]["sha256"],
        "data_versions": snapshot["data_versions"],
        "dataset_version": snapshot["dataset_version"],
        "parameters": job.request,
        "geometry_parameters": snapshot["geometry_params"],
        "roughness_rz_um": snapshot["roughness_rz_um"],
        "seed": job.request["seed"],
        "illustrative_data": snapshot["illustrative_data"],
        "illustrative_rows": snapshot.get("illustrative_rows", {}),
        "data_note": ILLUSTRATIVE if snapshot["illustrative_data"] else None,
        "revision": job.revision,
        "computed_at": utcnow().isoformat(),
    }


def store_result(session: Session, job: Dimensioning, result: dict[str, Any], prov: dict[str, Any]) -> None:
    existing = session.execute(select(DimensioningResult).where(DimensioningResult.dimensioning_id == job.id,
                                                                DimensioningResult.revision == job.revision)
                               ).scalars().first()
    if existing is not None:  # a re-run of a revision already stored (idempotent tasks): keep one
        existing.result, existing.provenance = result, prov
    else:
        session.add(DimensioningResult(dimensioning_id=job.id, revision=job.revision, result=result, provenance=prov))
    session.flush()


def unfinished_jobs(session: Session) -> list[str]:
    return list(session.execute(select(Dimensioning.id).where(Dimensioning.status.in_(UNFINISHED))
                                .order_by(Dimensioning.created_at)).scalars())


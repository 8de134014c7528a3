"""Recalculation of stale (or all) results: a new revision per job, earlier ones kept."""

from __future__ import annotations

import uuid
from collections.abc import Sequence

from sqlalchemy import select
from sqlalchemy.orm import Session

from gripdb.errors import InvalidInput
from gripdb.jobs import service
from gripdb.models import Dimensioning, Recalculation
from gripdb.models.base import utcnow
from gripdb.models.jobs import FINISHED, UNFINISHED, JobStatus


def jobs_to_recalculate(session: Session, scope: str, job_ids: Sequence[str] | None = None) -> list[Dimensioning]:
    """The finished jobs in ``scope`` ("stale" or "all"), oldest first; of those only ``job_ids`` when given."""
    query = select(Dimensioning).where(Dimensioning.status.in_(FINISHED))
    if job_ids is not None:
        query = query.where(Dimensioning.id.in_(job_ids))
    finished = list(session.execute(query.order_by(Dimensioning.created_at)).scalars())
    if scope == "all":
        return finished
    staleness = service.job_staleness(session, finished)
    return [j for j in finished if staleness[j.id]]


def start_recalculation(session: Session, scope: str, job_ids: Sequence[str] | None = None) -> Recalculation:
    """Queue a new revision of every job in scope (of ``job_ids`` only, when given: each must
    exist, else InvalidInput naming ``job_ids[i]``). Jobs already queued or running (e.g. by a
    recalculation still in progress) are included but not queued again."""
    if job_ids is not None:
        known = set(session.execute(select(Dimensioning.id).where(Dimensioning.id.in_(job_ids))).scalars())
        missing = [(i, j) for i, j in enumerate(job_ids) if j not in known]
        if missing:
            raise InvalidInput(f"dimensioning {missing[0][1]} does not exist",
                               errors=[{"field": f"job_ids[{i}]", "value": j, "problem": "no such dimensioning"}
                                       for i, j in missing])
    unfinished = select(Dimensioning.id).where(Dimensioning.status.in_(UNFINISHED))
    if job_ids is not None:
        unfinished = unfinished.where(Dimensioning.id.in_(job_ids))
    in_progress = list(session.execute(unfinished).scalars())
    chosen = jobs_to_recalculate(session, scope, job_ids)
    for job in chosen:
        service.start_revision(session, job)
    ids = [j.id for j in chosen] + [j for j in in_progress if j not in {c.id for c in chosen}
                                     and _was_recalculated(session, j)]
    now = utcnow()          # one instant: nothing to do finishes when it is created, not before
    rec = Recalculation(id=str(uuid.uuid4()), scope=scope, status=JobStatus.RUNNING if ids else JobStatus.SUCCEEDED, job_ids=ids,
                        created_at=now, finished_at=None if ids else now)
    session.add(rec)
    session.flush()
    return rec


def _was_recalculated(session: Session, job_id: str) -> bool:
    job = session.get(Dimensioning, job_id)
    return job is not None and job.revision > 1

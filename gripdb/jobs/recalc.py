"""Recalculation of stale (or all) results: a new revision per job, earlier ones kept."""

from __future__ import annotations

import uuid

from sqlalchemy import select
from sqlalchemy.orm import Session

from gripdb.jobs import service
from gripdb.models import Dimensioning, Recalculation
from gripdb.models.base import utcnow
from gripdb.models.jobs import FINISHED, UNFINISHED, JobStatus


def jobs_to_recalculate(session: Session, scope: str) -> list[Dimensioning]:
    finished = list(session.execute(select(Dimensioning).where(Dimensioning.status.in_(FINISHED))
                                    .order_by(Dimensioning.created_at)).scalars())
    if scope == "all":
        return finished
    staleness = service.job_staleness(session, finished)
    return [j for j in finished if staleness[j.id]]


def start_recalculation(session: Session, scope: str) -> Recalculation:
    """Queue a new revision of every job in scope. Jobs already queued or running (e.g. by a
    recalculation still in progress) are included but not queued again."""
    in_progress = list(session.execute(select(Dimensioning.id).where(
        Dimensioning.status.in_(UNFINISHED))).scalars())
    chosen = jobs_to_recalculate(session, scope)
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

"""Dimensioning jobs (docs/model.md §5), their per-configuration tasks, every computed result
revision, and recalculation runs. Job state lives here, not in the Dask scheduler: queued work
dies with the scheduler, so a job is resumable from these rows alone."""

from __future__ import annotations

import datetime as dt
from enum import StrEnum
from typing import Any

from sqlalchemy import JSON, Float, ForeignKey, Integer, String, Text, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column

from gripdb.models.base import Base, UTCDateTime, utcnow

class JobStatus(StrEnum):
    """Where a dimensioning job (or a recalculation run) is. Stored as its string."""

    QUEUED = "queued"
    RUNNING = "running"
    SUCCEEDED = "succeeded"
    FAILED = "failed"


#: a job still to be computed (by the process that owns it), and one that has ended
UNFINISHED = (JobStatus.QUEUED, JobStatus.RUNNING)
FINISHED = (JobStatus.SUCCEEDED, JobStatus.FAILED)


class JobStage(StrEnum):
    """What a running job is doing, in the order a job passes through them (stored as the string;
    NULL before the job first starts, and on jobs finished before stages were recorded):

    - ``geometry``: the part's geometry is analysed (or read from the geometry cache);
    - ``placement``: the configurations are placed, ``progress_done`` of ``progress_total``;
    - ``grid``: the pressure grid of every configuration × ejector is evaluated and the best cell
      chosen (docs/model.md §4–5);
    - ``report``: the answer the reports are drawn from (result and provenance) is written.

    A finished job keeps the last stage it entered: ``report`` when it succeeded, the stage it
    failed in otherwise."""

    GEOMETRY = "geometry"
    PLACEMENT = "placement"
    GRID = "grid"
    REPORT = "report"


class TaskStatus(StrEnum):
    """A configuration task of a job: to be placed, or placed (its result stored)."""

    PENDING = "pending"
    DONE = "done"


class Dimensioning(Base):
    __tablename__ = "dimensionings"

    id: Mapped[str] = mapped_column(String(36), primary_key=True)
    part_id: Mapped[int] = mapped_column(ForeignKey("parts.id", ondelete="RESTRICT"), index=True)
    status: Mapped[str] = mapped_column(String(16), index=True)
    request: Mapped[dict[str, Any]] = mapped_column(JSON)
    request_sha256: Mapped[str] = mapped_column(String(64))
    idempotency_key: Mapped[str | None] = mapped_column(String(200), unique=True, nullable=True)
    revision: Mapped[int] = mapped_column(Integer, default=1)
    progress_done: Mapped[int] = mapped_column(Integer, default=0)
    progress_total: Mapped[int] = mapped_column(Integer, default=0)
    #: the :class:`JobStage` the current revision is in (or ended in); NULL before it starts
    progress_stage: Mapped[str | None] = mapped_column(String(16), nullable=True)
    error: Mapped[str | None] = mapped_column(Text, nullable=True)
    #: the data the current revision computes from (row values and versions), fixed when the
    #: revision first starts so that a resumed run finishes with what its first tasks used
    snapshot: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    snapshot_revision: Mapped[int | None] = mapped_column(Integer, nullable=True)
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    created_at: Mapped[dt.datetime] = mapped_column(UTCDateTime(), default=utcnow, index=True)
    started_at: Mapped[dt.datetime | None] = mapped_column(UTCDateTime(), nullable=True)
    finished_at: Mapped[dt.datetime | None] = mapped_column(UTCDateTime(), nullable=True)


class DimensioningTask(Base):
    """One (n, gripper) configuration of one revision of a job; ``result`` once computed."""

    __tablename__ = "dimensioning_tasks"
    __table_args__ = (UniqueConstraint("dimensioning_id", "revision", "cup_count", "gripper_id", "role",
                                       name="uq_dimensioning_tasks_key"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    dimensioning_id: Mapped[str] = mapped_column(ForeignKey("dimensionings.id", ondelete="CASCADE"), index=True)
    revision: Mapped[int] = mapped_column(Integer)
    role: Mapped[str] = mapped_column(String(16), default="candidate")
    cup_count: Mapped[int] = mapped_column(Integer)
    gripper_id: Mapped[int] = mapped_column(Integer)
    status: Mapped[str] = mapped_column(String(16), default=TaskStatus.PENDING)
    result: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    seconds: Mapped[float | None] = mapped_column(Float, nullable=True)


class DimensioningResult(Base):
    """A computed result; recalculation adds a revision and keeps the earlier ones."""

    __tablename__ = "dimensioning_results"
    __table_args__ = (UniqueConstraint("dimensioning_id", "revision", name="uq_dimensioning_results_key"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    dimensioning_id: Mapped[str] = mapped_column(ForeignKey("dimensionings.id", ondelete="CASCADE"), index=True)
    revision: Mapped[int] = mapped_column(Integer)
    result: Mapped[dict[str, Any]] = mapped_column(JSON)
    provenance: Mapped[dict[str, Any]] = mapped_column(JSON)
    created_at: Mapped[dt.datetime] = mapped_column(UTCDateTime(), default=utcnow)


class Recalculation(Base):
    __tablename__ = "recalculations"

    id: Mapped[str] = mapped_column(String(36), primary_key=True)
    scope: Mapped[str] = mapped_column(String(8))
    status: Mapped[str] = mapped_column(String(16))
    job_ids: Mapped[list[str]] = mapped_column(JSON, default=list)
    created_at: Mapped[dt.datetime] = mapped_column(UTCDateTime(), default=utcnow)
    finished_at: Mapped[dt.datetime | None] = mapped_column(UTCDateTime(), nullable=True)

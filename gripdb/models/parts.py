"""Parts: the uploaded mesh (original bytes with their sha256), the parsed mesh, and derived
geometry cached per (part, parameters)."""

from __future__ import annotations

import datetime as dt
from typing import Any

from sqlalchemy import JSON, Float, ForeignKey, Integer, LargeBinary, String, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column

from gripdb.models.base import Base, UTCDateTime, utcnow


class Part(Base):
    __tablename__ = "parts"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(200))
    sha256: Mapped[str] = mapped_column(String(64), unique=True)
    file_type: Mapped[str] = mapped_column(String(16))
    units: Mapped[str] = mapped_column(String(8))
    size_bytes: Mapped[int] = mapped_column(Integer)
    face_count: Mapped[int] = mapped_column(Integer)
    vertex_count: Mapped[int] = mapped_column(Integer)
    roughness_rz_um: Mapped[float | None] = mapped_column(Float, nullable=True)
    mass_kg: Mapped[float | None] = mapped_column(Float, nullable=True)
    center_of_mass_mm: Mapped[list[float] | None] = mapped_column(JSON, nullable=True)
    grip_side: Mapped[str] = mapped_column(String(8), default="auto")
    summary: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    created_at: Mapped[dt.datetime] = mapped_column(UTCDateTime(), default=utcnow)


class PartFile(Base):
    """The original upload, byte for byte (kept apart so listing parts never loads it)."""

    __tablename__ = "part_files"

    part_id: Mapped[int] = mapped_column(ForeignKey("parts.id", ondelete="CASCADE"), primary_key=True)
    data: Mapped[bytes] = mapped_column(LargeBinary)
    mesh_npz: Mapped[bytes] = mapped_column(LargeBinary)


class GeometryCache(Base):
    """Derived geometry of a part for one parameter set: ``PartGeometry.to_bytes`` (npz of plain
    arrays and JSON, read without unpickling). ``size_bytes`` and ``last_used_at`` bound the
    table (``GRIPDB_GEOMETRY_CACHE_MAX_BYTES``, least recently used rows evicted first)."""

    __tablename__ = "geometry_cache"
    __table_args__ = (UniqueConstraint("part_id", "params_key", name="uq_geometry_cache_key"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    part_id: Mapped[int] = mapped_column(ForeignKey("parts.id", ondelete="CASCADE"), index=True)
    params_key: Mapped[str] = mapped_column(String(64))
    code_version: Mapped[str] = mapped_column(String(32))
    data: Mapped[bytes] = mapped_column(LargeBinary)
    size_bytes: Mapped[int] = mapped_column(Integer)
    created_at: Mapped[dt.datetime] = mapped_column(UTCDateTime(), default=utcnow)
    last_used_at: Mapped[dt.datetime] = mapped_column(UTCDateTime(), default=utcnow, index=True)

"""The measured-data tables (docs/model.md §1–§4, §8): grippers, surface classes, holding factors
(nGOI), leakage rates, ejectors and their curve points, plus the revision log that keeps every version of every
row retrievable.

Every data row carries ``version`` (SQLAlchemy's ``version_id_col``): an UPDATE is emitted as
``... WHERE id = :id AND version = :seen`` so of two writers holding the same version exactly
one succeeds (the other gets ``StaleDataError`` → HTTP 412).
"""

from __future__ import annotations

import datetime as dt
from typing import Any

from sqlalchemy import (JSON, CheckConstraint, Float, ForeignKey, Integer, String, Text,
                        UniqueConstraint)
from sqlalchemy.orm import Mapped, mapped_column

from gripdb.core.pneumatics import DEFAULT_LEAK_REFERENCE_VOLUME_CM3
from gripdb.models.base import Base, TimestampMixin, UTCDateTime, utcnow


class Gripper(TimestampMixin, Base):
    __tablename__ = "grippers"
    __table_args__ = (
        CheckConstraint("diameter_mm > 0", name="diameter_positive"),
        CheckConstraint("internal_volume_cm3 >= 0", name="volume_nonnegative"),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(128), unique=True)
    family: Mapped[str] = mapped_column(String(64), default="")
    shape: Mapped[str] = mapped_column(String(32), default="circular")
    diameter_mm: Mapped[float] = mapped_column(Float)
    effective_area_mm2: Mapped[float | None] = mapped_column(Float, nullable=True)
    internal_volume_cm3: Mapped[float] = mapped_column(Float)
    material: Mapped[str] = mapped_column(String(64), default="")
    notes: Mapped[str] = mapped_column(Text, default="")
    version: Mapped[int] = mapped_column(Integer, default=1)
    __mapper_args__ = {"version_id_col": version}


class SurfaceClass(TimestampMixin, Base):
    __tablename__ = "surface_classes"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(64), unique=True)
    description: Mapped[str] = mapped_column(Text, default="")
    version: Mapped[int] = mapped_column(Integer, default=1)
    __mapper_args__ = {"version_id_col": version}


class HoldingFactor(TimestampMixin, Base):
    """nGOI of one gripper on one surface class (docs/model.md §1); one row per pair."""

    __tablename__ = "holding_factors"
    __table_args__ = (
        UniqueConstraint("gripper_id", "surface_class", name="uq_holding_factors_pair"),
        CheckConstraint("ngoi > 0 AND ngoi <= 1.5", name="ngoi_range"),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    gripper_id: Mapped[int] = mapped_column(ForeignKey("grippers.id", ondelete="RESTRICT"), index=True)
    surface_class: Mapped[str] = mapped_column(ForeignKey("surface_classes.name", ondelete="RESTRICT"))
    ngoi: Mapped[float] = mapped_column(Float)
    sample_count: Mapped[int | None] = mapped_column(Integer, nullable=True)
    std_dev: Mapped[float | None] = mapped_column(Float, nullable=True)
    source: Mapped[str] = mapped_column(Text, default="")
    version: Mapped[int] = mapped_column(Integer, default=1)
    __mapper_args__ = {"version_id_col": version}


class LeakageRate(TimestampMixin, Base):
    """Pressure-drop rate of one gripper on a roughness range [rz_min_um, rz_max_um) measured with
    dead volume ``reference_volume_cm3`` (docs/model.md §3)."""

    __tablename__ = "leakage_rates"
    __table_args__ = (
        CheckConstraint("rz_min_um >= 0 AND rz_max_um > rz_min_um", name="rz_range"),
        CheckConstraint("leak_rate_mbar_s >= 0", name="rate_nonnegative"),
        CheckConstraint("reference_volume_cm3 > 0", name="volume_positive"),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    gripper_id: Mapped[int] = mapped_column(ForeignKey("grippers.id", ondelete="RESTRICT"), index=True)
    rz_min_um: Mapped[float] = mapped_column(Float)
    rz_max_um: Mapped[float] = mapped_column(Float)
    leak_rate_mbar_s: Mapped[float] = mapped_column(Float)
    reference_volume_cm3: Mapped[float] = mapped_column(Float, default=DEFAULT_LEAK_REFERENCE_VOLUME_CM3)
    source: Mapped[str] = mapped_column(Text, default="")
    version: Mapped[int] = mapped_column(Integer, default=1)
    __mapper_args__ = {"version_id_col": version}


class Ejector(TimestampMixin, Base):
    """An ejector: the constant model's suction flow (docs/model.md §4), its air consumption and
    maximum vacuum, and its valve (§8.4): ``switching_time_s`` t_sw, ``min_hysteresis_mbar``
    h_min, ``max_switching_hz`` f_max, each NULL when the rule does not apply (t_sw and h_min
    also 0). Its characteristic curve, when it has one, is its rows of ``ejector_curve_points``."""

    __tablename__ = "ejectors"
    __table_args__ = (
        CheckConstraint("suction_flow_l_min > 0", name="suction_positive"),
        CheckConstraint("air_consumption_l_min > 0", name="air_positive"),
        CheckConstraint("max_vacuum_mbar > 0", name="vacuum_positive"),
        # NULL passes a CHECK: a rule switched off
        CheckConstraint("switching_time_s >= 0", name="switching_time_nonnegative"),
        CheckConstraint("min_hysteresis_mbar >= 0", name="hysteresis_nonnegative"),
        CheckConstraint("max_switching_hz > 0", name="switching_rate_positive"),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(128), unique=True)
    suction_flow_l_min: Mapped[float] = mapped_column(Float)
    air_consumption_l_min: Mapped[float] = mapped_column(Float)
    max_vacuum_mbar: Mapped[float] = mapped_column(Float)
    switching_time_s: Mapped[float | None] = mapped_column(Float, nullable=True)
    min_hysteresis_mbar: Mapped[float | None] = mapped_column(Float, nullable=True)
    max_switching_hz: Mapped[float | None] = mapped_column(Float, nullable=True)
    source: Mapped[str] = mapped_column(Text, default="")
    version: Mapped[int] = mapped_column(Integer, default=1)
    __mapper_args__ = {"version_id_col": version}


class EjectorCurvePoint(TimestampMixin, Base):
    """One point (Δp_j, Q_j) of an ejector's characteristic (docs/model.md §8.1): suction flow in
    normal litres per minute at a vacuum in mbar; one row per (ejector, vacuum). The ejector's
    rows ordered by vacuum are its curve; the rules a whole curve obeys are checked where a
    whole curve is written or used (``gripdb.catalog.curves``)."""

    __tablename__ = "ejector_curve_points"
    __table_args__ = (
        UniqueConstraint("ejector_id", "vacuum_mbar", name="uq_ejector_curve_points_point"),
        CheckConstraint("vacuum_mbar >= 0", name="vacuum_nonnegative"),
        CheckConstraint("suction_flow_nl_min >= 0", name="flow_nonnegative"),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    ejector_id: Mapped[int] = mapped_column(ForeignKey("ejectors.id", ondelete="RESTRICT"))
    vacuum_mbar: Mapped[float] = mapped_column(Float)
    suction_flow_nl_min: Mapped[float] = mapped_column(Float)
    source: Mapped[str] = mapped_column(Text, default="")
    version: Mapped[int] = mapped_column(Integer, default=1)
    __mapper_args__ = {"version_id_col": version}


class RowRevision(Base):
    """Every version of every data row, as written (create, update) or removed (delete)."""

    __tablename__ = "row_revisions"
    __table_args__ = (UniqueConstraint("table_name", "row_id", "version", "operation",
                                       name="uq_row_revisions_key"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    table_name: Mapped[str] = mapped_column(String(64), index=True)
    row_id: Mapped[int] = mapped_column(Integer, index=True)
    version: Mapped[int] = mapped_column(Integer)
    operation: Mapped[str] = mapped_column(String(16))
    content: Mapped[dict[str, Any]] = mapped_column(JSON)
    dataset_version: Mapped[int] = mapped_column(Integer)
    changed_at: Mapped[dt.datetime] = mapped_column(UTCDateTime(), default=utcnow)


class DatasetState(Base):
    """One row: the data set's version, bumped by every change to any data table."""

    __tablename__ = "dataset_state"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    version: Mapped[int] = mapped_column(Integer, default=0)

"""Specifications of the data tables: which model, which schemas, which natural key, which
filters, and who references whom. One spec per table drives the whole CRUD/CSV machinery, so
the six tables share one tested code path instead of six pasted ones."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from pydantic import BaseModel
from sqlalchemy.orm import Session

from gripdb.catalog import curves
from gripdb.catalog import schemas as s
from gripdb.models import Base, Ejector, EjectorCurvePoint, Gripper, HoldingFactor, LeakageRate, SurfaceClass


@dataclass(frozen=True)
class Reference:
    """``model.column`` points at ``target_column`` of this table."""

    model: type[Base]
    column: str
    target_column: str = "id"


@dataclass(frozen=True)
class Parent:
    """``column`` of a table's rows holds the id of a row of ``model`` (its parent: the gripper of
    an nGOI row, the ejector of a curve point), which a CSV may give by name instead, in the
    column ``name_column`` (the parent's ``name``)."""

    model: type[Base]
    column: str                    # e.g. "gripper_id"
    name_column: str               # e.g. "gripper": the CSV column of the parent's name

    @property
    def what(self) -> str:
        """The parent's singular, for messages: "gripper"."""
        return self.name_column


@dataclass(frozen=True)
class TableSpec:
    name: str                      # URL and CSV name, e.g. "holding-factors"
    singular: str                  # for operationIds, e.g. "holding_factor"
    model: type[Base]
    fields: type[BaseModel]
    patch: type[BaseModel]
    out: type[BaseModel]
    natural_key: tuple[str, ...]
    filters: tuple[str, ...]
    referenced_by: tuple[Reference, ...] = ()
    parent: Parent | None = None
    immutable_when_referenced: tuple[str, ...] = field(default=())
    #: fields of ``out`` kept in other tables (an ejector's curve): (session, row ids) → per id
    inline: Callable[[Session, Sequence[int]], dict[int, dict[str, Any]]] | None = None

    @property
    def table(self) -> str:
        return self.model.__tablename__

    @property
    def field_names(self) -> list[str]:
        return list(self.fields.model_fields)


GRIPPER_PARENT = Parent(Gripper, "gripper_id", "gripper")

GRIPPERS = TableSpec(
    name="grippers", singular="gripper", model=Gripper, fields=s.GripperFields, patch=s.GripperPatch,
    out=s.GripperOut, natural_key=("name",), filters=("name", "family", "diameter_mm"),
    referenced_by=(Reference(HoldingFactor, "gripper_id"), Reference(LeakageRate, "gripper_id")),
)
SURFACE_CLASSES = TableSpec(
    name="surface-classes", singular="surface_class", model=SurfaceClass, fields=s.SurfaceClassFields,
    patch=s.SurfaceClassPatch, out=s.SurfaceClassOut, natural_key=("name",), filters=("name",),
    referenced_by=(Reference(HoldingFactor, "surface_class", "name"),),
    immutable_when_referenced=("name",),
)
HOLDING_FACTORS = TableSpec(
    name="holding-factors", singular="holding_factor", model=HoldingFactor, fields=s.HoldingFactorFields,
    patch=s.HoldingFactorPatch, out=s.HoldingFactorOut, natural_key=("gripper_id", "surface_class"),
    filters=("gripper_id", "surface_class"), parent=GRIPPER_PARENT,
)
LEAKAGE_RATES = TableSpec(
    name="leakage-rates", singular="leakage_rate", model=LeakageRate, fields=s.LeakageRateFields,
    patch=s.LeakageRatePatch, out=s.LeakageRateOut, natural_key=("gripper_id", "rz_min_um", "rz_max_um"),
    filters=("gripper_id",), parent=GRIPPER_PARENT,
)
EJECTORS = TableSpec(
    name="ejectors", singular="ejector", model=Ejector, fields=s.EjectorFields, patch=s.EjectorPatch,
    out=s.EjectorOut, natural_key=("name",), filters=("name",),
    referenced_by=(Reference(EjectorCurvePoint, "ejector_id"),), inline=curves.inline,
)
EJECTOR_CURVE_POINTS = TableSpec(
    name=curves.TABLE, singular="ejector_curve_point", model=EjectorCurvePoint,
    fields=s.EjectorCurvePointFields, patch=s.EjectorCurvePointPatch, out=s.EjectorCurvePointOut,
    natural_key=("ejector_id", "vacuum_mbar"), filters=("ejector_id",),
    parent=Parent(Ejector, "ejector_id", "ejector"),
)

#: in dependency order: a table only references tables before it
TABLES: tuple[TableSpec, ...] = (GRIPPERS, SURFACE_CLASSES, HOLDING_FACTORS, LEAKAGE_RATES, EJECTORS,
                                 EJECTOR_CURVE_POINTS)
BY_NAME: dict[str, TableSpec] = {t.name: t for t in TABLES} | {t.table: t for t in TABLES}

"""The versioned write path of the data tables: reads, checks, create/update/delete with their
row history, and the data-set version.

Services only ``flush()``; the caller (the request's session dependency, the CLI) owns the
transaction, so an import that fails on row 37 leaves nothing of rows 1–36 behind.
"""

from __future__ import annotations

import hashlib
import json
from typing import Any

from pydantic import ValidationError
from sqlalchemy import func, select, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session
from sqlalchemy.orm.exc import StaleDataError

from gripdb.catalog.tables import BY_NAME, TABLES, TableSpec
from gripdb.errors import Conflict, InvalidInput, NotFound, PreconditionFailed
from gripdb.models import DatasetState, Gripper, LeakageRate, RowRevision, SurfaceClass
from gripdb.models.base import utcnow


def spec_for(table: str) -> TableSpec:
    try:
        return BY_NAME[table]
    except KeyError:
        raise NotFound(f"unknown table {table!r}; known: {', '.join(t.name for t in TABLES)}",
                       errors=[{"field": "table", "value": table}]) from None


def row_content(spec: TableSpec, row: Any) -> dict[str, Any]:
    """The row's data fields (no timestamps) as JSON-able values."""
    return {"id": row.id, "version": row.version, **{f: getattr(row, f) for f in spec.field_names}}


# --- data-set version ----------------------------------------------------------------------------

def bump_dataset_version(session: Session) -> int:
    """Increment the data set's version in this transaction and return the new value.

    The UPDATE takes a row lock on PostgreSQL, so concurrent writers serialise here and every
    change gets its own data-set version."""
    result = session.execute(update(DatasetState).where(DatasetState.id == 1)
                             .values(version=DatasetState.version + 1))
    if result.rowcount == 0:
        session.add(DatasetState(id=1, version=1))
        session.flush()
        return 1
    return session.execute(select(DatasetState.version).where(DatasetState.id == 1)).scalar_one()


def dataset_version(session: Session) -> int:
    return session.execute(select(DatasetState.version).where(DatasetState.id == 1)).scalar() or 0


def dataset_info(session: Session) -> dict[str, Any]:
    """Version counter, content hash and per-table row versions of the whole data set."""
    digest = hashlib.sha256()
    tables: dict[str, Any] = {}
    for spec in TABLES:
        rows = session.execute(select(spec.model).order_by(spec.model.id)).scalars().all()
        contents = [row_content(spec, r) for r in rows]
        digest.update(spec.table.encode())
        digest.update(json.dumps(contents, sort_keys=True, default=str).encode())
        tables[spec.table] = {"rows": len(rows), "row_versions": {str(r.id): r.version for r in rows}}
    return {"version": dataset_version(session), "content_sha256": digest.hexdigest(), "tables": tables}


def _record(session: Session, spec: TableSpec, row: Any, operation: str, ds_version: int) -> None:
    session.add(RowRevision(table_name=spec.table, row_id=row.id, version=row.version, operation=operation,
                            content=row_content(spec, row), dataset_version=ds_version))


# --- reads -----------------------------------------------------------------------------------------

def list_rows(session: Session, spec: TableSpec, filters: dict[str, Any], limit: int, offset: int):
    stmt = select(spec.model)
    for key, value in filters.items():
        if value is not None:
            stmt = stmt.where(getattr(spec.model, key) == value)
    total = session.execute(select(func.count()).select_from(stmt.subquery())).scalar_one()
    rows = session.execute(stmt.order_by(spec.model.id).limit(limit).offset(offset)).scalars().all()
    return rows, total


def get_row(session: Session, spec: TableSpec, row_id: int) -> Any:
    row = session.get(spec.model, row_id)
    if row is None:
        raise NotFound(f"{spec.singular} {row_id} does not exist", errors=[{"field": "id", "value": row_id}])
    return row


def history(session: Session, spec: TableSpec, row_id: int) -> list[RowRevision]:
    revs = session.execute(select(RowRevision).where(RowRevision.table_name == spec.table,
                                                     RowRevision.row_id == row_id)
                           .order_by(RowRevision.id)).scalars().all()
    if not revs:
        raise NotFound(f"{spec.singular} {row_id} has no history", errors=[{"field": "id", "value": row_id}])
    return list(revs)


# --- checks ---------------------------------------------------------------------------------------

def _check_references(session: Session, spec: TableSpec, data: dict[str, Any], row_label: str = "") -> None:
    where = f" ({row_label})" if row_label else ""
    if spec.has_gripper and session.get(Gripper, data["gripper_id"]) is None:
        raise InvalidInput(f"gripper_id {data['gripper_id']} does not exist{where}",
                           errors=[{"field": "gripper_id", "value": data["gripper_id"],
                                    "problem": "no such gripper"}])
    if "surface_class" in data and spec.model is not SurfaceClass:
        exists = session.execute(select(SurfaceClass.id).where(SurfaceClass.name == data["surface_class"])).first()
        if exists is None:
            raise InvalidInput(f"surface class {data['surface_class']!r} does not exist{where}",
                               errors=[{"field": "surface_class", "value": data["surface_class"],
                                        "problem": "no such surface class"}])


def _check_unique(session: Session, spec: TableSpec, data: dict[str, Any], self_id: int | None) -> None:
    stmt = select(spec.model.id)
    for key in spec.natural_key:
        stmt = stmt.where(getattr(spec.model, key) == data[key])
    if self_id is not None:
        stmt = stmt.where(spec.model.id != self_id)
    other = session.execute(stmt).scalar()
    if other is not None:
        key = {k: data[k] for k in spec.natural_key}
        raise Conflict(f"another {spec.singular} with {key} already exists (id {other})",
                       errors=[{"field": k, "value": data[k], "problem": f"duplicate of id {other}"}
                               for k in spec.natural_key])


def _check_leak_overlap(session: Session, data: dict[str, Any], self_id: int | None) -> None:
    stmt = select(LeakageRate).where(LeakageRate.gripper_id == data["gripper_id"],
                                     LeakageRate.rz_min_um < data["rz_max_um"],
                                     LeakageRate.rz_max_um > data["rz_min_um"])
    if self_id is not None:
        stmt = stmt.where(LeakageRate.id != self_id)
    other = session.execute(stmt).scalars().first()
    if other is not None:
        raise Conflict(
            f"roughness range [{data['rz_min_um']}, {data['rz_max_um']}) µm overlaps leakage rate {other.id} "
            f"[{other.rz_min_um}, {other.rz_max_um}) µm of gripper {data['gripper_id']}",
            errors=[{"field": "rz_min_um", "value": data["rz_min_um"], "problem": f"overlaps id {other.id}"},
                    {"field": "rz_max_um", "value": data["rz_max_um"], "problem": f"overlaps id {other.id}"}])


def _referencing(session: Session, spec: TableSpec, row: Any) -> list[tuple[Any, int]]:
    found = []
    for ref in spec.referenced_by:
        target = getattr(row, ref.target_column)
        count = session.execute(select(func.count()).select_from(ref.model)
                                .where(getattr(ref.model, ref.column) == target)).scalar_one()
        if count:
            found.append((ref, count))
    return found


def _validate_all(session: Session, spec: TableSpec, data: dict[str, Any], self_id: int | None,
                  row_label: str = "") -> None:
    _check_references(session, spec, data, row_label)
    _check_unique(session, spec, data, self_id)
    if spec.model is LeakageRate:
        _check_leak_overlap(session, data, self_id)


def _flush(session: Session, spec: TableSpec) -> None:
    try:
        session.flush()
    except StaleDataError:
        raise PreconditionFailed(f"the {spec.singular} was changed by another writer; re-read it and retry") from None
    except IntegrityError as exc:
        raise Conflict(f"the change to {spec.table} violates a database constraint: {exc.orig}") from None


# --- writes ------------------------------------------------------------------------------------------

def check_version(spec: TableSpec, row: Any, expected_version: int | None) -> None:
    if expected_version is not None and expected_version != row.version:
        raise PreconditionFailed(
            f"{spec.singular} {row.id} is at version {row.version}, not {expected_version}; re-read it and retry",
            errors=[{"field": "If-Match", "value": expected_version, "problem": f"current version is {row.version}"}])


def _unused_id(session: Session, spec: TableSpec) -> int | None:
    """The id for a new row that no row of ``spec`` ever had, on SQLite; None elsewhere.

    SQLite tables without AUTOINCREMENT give a new row max(id) + 1, so deleting the newest row
    and creating another hands the deleted row's id out again: its history and every stored
    result that recorded "gripper 7 at version 1" would then name a different row (and the
    history's unique key refused the commit: a 500 found by fuzzing). The revisions remember
    every id a table has used. PostgreSQL sequences never hand an id out twice."""
    if session.get_bind().dialect.name != "sqlite":
        return None
    in_table = session.execute(select(func.max(spec.model.id))).scalar() or 0
    in_history = session.execute(select(func.max(RowRevision.row_id))
                                 .where(RowRevision.table_name == spec.table)).scalar() or 0
    return max(in_table, in_history) + 1


def create_row(session: Session, spec: TableSpec, data: dict[str, Any]) -> Any:
    _validate_all(session, spec, data, None)
    row = spec.model(**data)
    # The version bump is the transaction's first write: it takes SQLite's write lock (pysqlite
    # begins a transaction at the first DML) and PostgreSQL's row lock, so the highest id is read
    # below with no other writer between the read and the INSERT (two concurrent creates read
    # the same max otherwise: a 409 for one of them).
    ds_version = bump_dataset_version(session)
    new_id = _unused_id(session, spec)
    if new_id is not None:
        row.id = new_id
    session.add(row)
    _flush(session, spec)
    _record(session, spec, row, "create", ds_version)
    _flush(session, spec)          # a constraint the history refuses is a 409 here, not a 500 at commit
    return row


def update_row(session: Session, spec: TableSpec, row: Any, changes: dict[str, Any],
               expected_version: int | None) -> Any:
    """Apply ``changes`` (already validated field values) to ``row`` if it is still at
    ``expected_version``. A change that leaves the content as it was still counts as a write."""
    check_version(spec, row, expected_version)
    merged = {f: getattr(row, f) for f in spec.field_names} | changes
    try:
        # the whole row after a patch: field rules (a patch may send null for a required field)
        # and row invariants (e.g. rz_max > rz_min against the stored rz_min)
        spec.fields.model_validate(merged)
    except ValidationError as exc:
        errors = []
        for err in exc.errors():
            field = ".".join(str(p) for p in err.get("loc", ())) or ", ".join(sorted(changes)) or "body"
            entry = {"field": field, "problem": err.get("msg", "invalid")}
            if field in merged:
                entry["value"] = merged[field]
            errors.append(entry)
        raise InvalidInput(f"{spec.singular} {row.id} would not be valid after this change: "
                           + "; ".join(f"{e['field']}: {e['problem']}" for e in errors), errors=errors) from None
    for key in spec.immutable_when_referenced:
        if key in changes and changes[key] != getattr(row, key) and _referencing(session, spec, row):
            raise Conflict(f"{spec.singular} {row.id}'s {key} cannot change while other rows reference it",
                           errors=[{"field": key, "value": changes[key], "problem": "referenced"}])
    _validate_all(session, spec, merged, row.id)
    for key, value in changes.items():
        setattr(row, key, value)
    # touch the row so an UPDATE (and so a version bump) is emitted even when no column changed:
    # an explicit re-save is a write the caller asked for
    row.updated_at = utcnow()
    _flush(session, spec)
    _record(session, spec, row, "update", bump_dataset_version(session))
    _flush(session, spec)
    return row


def delete_row(session: Session, spec: TableSpec, row: Any, expected_version: int | None,
               cascade: bool = False, cascade_option: str = "cascade=true") -> None:
    """Delete ``row``; with ``cascade`` also the rows referencing it, else refuse while any do.
    ``cascade_option`` is how the caller's interface spells the option (``--cascade`` on the
    command line), so the refusal names one the caller can pass."""
    check_version(spec, row, expected_version)
    refs = _referencing(session, spec, row)
    if refs and not cascade:
        what = ", ".join(f"{count} {ref.model.__tablename__}" for ref, count in refs)
        raise Conflict(f"{spec.singular} {row.id} is referenced by {what}; delete those first or pass {cascade_option}",
                       errors=[{"field": "id", "value": row.id, "problem": f"referenced by {what}"}])
    ds_version = bump_dataset_version(session)
    for ref, _count in refs:
        dep_spec = BY_NAME[ref.model.__tablename__]
        deps = session.execute(select(ref.model).where(
            getattr(ref.model, ref.column) == getattr(row, ref.target_column))).scalars().all()
        for dep in deps:
            _record(session, dep_spec, dep, "delete", ds_version)
            session.delete(dep)
    # no ORM relationships between the tables, so the unit of work cannot order the deletes:
    # flush the dependents first or the foreign key refuses the parent's delete
    _flush(session, spec)
    _record(session, spec, row, "delete", ds_version)
    session.delete(row)
    _flush(session, spec)

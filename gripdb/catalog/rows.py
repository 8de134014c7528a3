"""The versioned write path of the data tables: reads, checks, create/update/delete with their
row history, and the data-set version.

Services only ``flush()``; the caller (the request's session dependency, the CLI) owns the
transaction, so an import that fails on row 37 leaves nothing of rows 1–36 behind.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

from pydantic import BaseModel, ValidationError
from sqlalchemy import Select, func, select, update
from sqlalchemy.exc import IntegrityError, OperationalError
from sqlalchemy.orm import Session
from sqlalchemy.orm.exc import StaleDataError

from gripdb.catalog import curves
from gripdb.catalog.tables import BY_NAME, EJECTOR_CURVE_POINTS, EJECTORS, TABLES, Reference, TableSpec
from gripdb.db import SQLITE_BUSY_TIMEOUT_S, is_lock_timeout
from gripdb.errors import (
    Conflict,
    InvalidInput,
    NotFound,
    PreconditionFailed,
    Busy,
)
from gripdb.models import DatasetState, EjectorCurvePoint, LeakageRate, RowRevision, SurfaceClass
from gripdb.models.base import utcnow
from gripdb.validation import problem_in_words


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

#: how long a writer waits for another one holding the data set (a bulk CSV import holds it for
#: seconds) before it is told "busy, retry" (503 with Retry-After) rather than waiting on
BUSY_WAIT_S = 5


def _update_dataset_state(session: Session, increment: int) -> int:
    """``version += increment`` on the data set's row, waiting at most ``BUSY_WAIT_S`` for the
    write lock; the version after it. The first write of every change to the data tables, so
    every writer takes the same lock first (two orders would deadlock on PostgreSQL)."""
    connection = session.connection()
    dialect = connection.dialect.name
    # PostgreSQL: SET LOCAL ends with the transaction. SQLite: the wait is the connection's busy
    # timeout, so it is put back to the engine's (gripdb.db) once the lock is held.
    if dialect == "postgresql":
        connection.exec_driver_sql(f"SET LOCAL lock_timeout = '{BUSY_WAIT_S}s'")
    elif dialect == "sqlite":
        connection.exec_driver_sql(f"PRAGMA busy_timeout = {BUSY_WAIT_S * 1000}")
    try:
        result = session.execute(update(DatasetState).where(DatasetState.id == 1)
                                 .values(version=DatasetState.version + increment))
    except OperationalError as exc:
        if is_lock_timeout(exc):
            raise Busy(
                f"another write to the data tables (e.g. a CSV import) is in progress; retry in {BUSY_WAIT_S} s",
                errors=[{"field": "dataset", "problem": "busy", "limit": {"wait_s": BUSY_WAIT_S}}],
                retry_after_s=BUSY_WAIT_S) from None
        raise
    finally:
        if dialect == "sqlite":
            connection.exec_driver_sql(f"PRAGMA busy_timeout = {SQLITE_BUSY_TIMEOUT_S * 1000}")
    if result.rowcount == 0:
        session.add(DatasetState(id=1, version=increment))
        session.flush()
        return increment
    return session.execute(select(DatasetState.version).where(DatasetState.id == 1)).scalar_one()


def lock_dataset(session: Session) -> None:
    """Take the data set's write lock for the rest of the transaction without changing its
    version: a bulk write reads the tables after this, so nothing changes under it."""
    _update_dataset_state(session, 0)


def bump_dataset_version(session: Session) -> int:
    """Increment the data set's version in this transaction and return the new value.

    The UPDATE takes a row lock on PostgreSQL (SQLite's write lock), so concurrent writers
    serialise here and every change gets its own data-set version."""
    return _update_dataset_state(session, 1)


def dataset_version(session: Session) -> int:
    return session.execute(select(DatasetState.version).where(DatasetState.id == 1)).scalar() or 0


def dataset_info(session: Session) -> dict[str, Any]:
    """Version counter, content hash and per-table row versions of the whole data set."""
    digest = hashlib.sha256()
    tables: dict[str, Any] = {}
    for spec in TABLES:
        # plain rows, not ORM objects: the same values, and a 100 000-row table hashes in seconds
        rows = session.execute(select(*spec.model.__table__.c).order_by(spec.model.id)).all()
        contents = [row_content(spec, r) for r in rows]
        digest.update(spec.table.encode())
        digest.update(json.dumps(contents, sort_keys=True, default=str).encode())
        tables[spec.table] = {"rows": len(rows), "row_versions": {str(r.id): r.version for r in rows}}
    return {"version": dataset_version(session), "content_sha256": digest.hexdigest(), "tables": tables}


def _record(session: Session, spec: TableSpec, row: Any, operation: str, ds_version: int) -> None:
    session.add(RowRevision(table_name=spec.table, row_id=row.id, version=row.version, operation=operation,
                            content=row_content(spec, row), dataset_version=ds_version))


# --- reads -----------------------------------------------------------------------------------------

def filtered(spec: TableSpec, filters: dict[str, Any], stmt: Select | None = None) -> Select:
    """``stmt`` (default: the table's rows) with the natural-key filters that are not None."""
    stmt = select(spec.model) if stmt is None else stmt
    for key, value in filters.items():
        if value is not None:
            stmt = stmt.where(getattr(spec.model, key) == value)
    return stmt


def count_rows(session: Session, spec: TableSpec, filters: dict[str, Any]) -> int:
    stmt = filtered(spec, filters, select(func.count()).select_from(spec.model))
    return session.execute(stmt).scalar_one()


def list_rows(session: Session, spec: TableSpec, filters: dict[str, Any], limit: int, offset: int):
    rows = session.execute(filtered(spec, filters).order_by(spec.model.id).limit(limit).offset(offset)).scalars().all()
    return rows, count_rows(session, spec, filters)


def outputs(session: Session, spec: TableSpec, rows: Sequence[Any]) -> list[BaseModel]:
    """The rows as the API shows them (``spec.out``), with the fields other tables hold
    (``spec.inline``: an ejector's curve) read in one query for all of them."""
    if spec.inline is None:
        return [spec.out.model_validate(r) for r in rows]
    extra = spec.inline(session, [r.id for r in rows])
    own = [name for name in spec.out.model_fields if name not in next(iter(extra.values()), {})]
    return [spec.out.model_validate({name: getattr(r, name) for name in own} | extra[r.id]) for r in rows]


def output(session: Session, spec: TableSpec, row: Any) -> BaseModel:
    return outputs(session, spec, [row])[0]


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

def _check_references(session: Session, spec: TableSpec, data: dict[str, Any]) -> None:
    parent = spec.parent
    if parent is not None and session.get(parent.model, data[parent.column]) is None:
        raise InvalidInput(f"{parent.column} {data[parent.column]} does not exist",
                           errors=[{"field": parent.column, "value": data[parent.column],
                                    "problem": f"no such {parent.what}"}])
    if "surface_class" in data and spec.model is not SurfaceClass:
        exists = session.execute(select(SurfaceClass.id).where(SurfaceClass.name == data["surface_class"])).first()
        if exists is None:
            raise InvalidInput(f"surface class {data['surface_class']!r} does not exist",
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


def _validate_all(session: Session, spec: TableSpec, data: dict[str, Any], self_id: int | None) -> None:
    _check_references(session, spec, data)
    _check_unique(session, spec, data, self_id)
    if spec.model is LeakageRate:
        _check_leak_overlap(session, data, self_id)
    elif spec.model is EjectorCurvePoint:
        curves.check_point(session, data, self_id)


def _flush(session: Session, spec: TableSpec) -> None:
    try:
        session.flush()
    except StaleDataError:
        # the version the write was based on (its If-Match) was current when read, and another
        # writer's commit came between: the same answer as a stale If-Match
        raise PreconditionFailed(f"the {spec.singular} was changed by another writer; re-read it and retry",
                                 errors=[{"field": "If-Match", "problem": "the row was changed by another writer "
                                          "after it was read"}]) from None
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
    history's unique key would refuse the commit). The revisions remember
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
            entry = {"field": field, "problem": problem_in_words(err)}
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
    ds_version = bump_dataset_version(session)     # the data set's lock before the row's
    for key, value in changes.items():
        setattr(row, key, value)
    # touch the row so an UPDATE (and so a version bump) is emitted even when no column changed:
    # an explicit re-save is a write the caller asked for
    row.updated_at = utcnow()
    _flush(session, spec)
    _record(session, spec, row, "update", ds_version)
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


# --- bulk writes (a CSV import) -----------------------------------------------------------------------
#
# A CSV import writes up to 100 000 rows and as many revisions. Through the ORM, or even Core's
# executemany, each row costs tens of microseconds of parameter processing and, on PostgreSQL,
# query parsing (bench/bench_csv_import.py): these helpers hand plain values to the driver, as
# COPY on PostgreSQL and one prepared executemany on SQLite.


class StoredRow(NamedTuple):
    id: int
    version: int
    values: dict[str, Any]          # the data fields, as ``spec.field_names``


def stored_rows(session: Session, spec: TableSpec, filters: dict[str, Any] | None = None) -> dict[int, StoredRow]:
    """Every row of the table by id (those matching ``filters`` with them), read in one statement
    as plain values (no ORM objects: a 100 000-row table loads in well under a second)."""
    table = spec.model.__table__
    names = spec.field_names
    stmt = select(table.c.id, table.c.version, *(table.c[f] for f in names))
    for key, value in (filters or {}).items():
        stmt = stmt.where(table.c[key] == value)
    result = session.execute(stmt)
    return {r[0]: StoredRow(r[0], r[1], dict(zip(names, r[2:]))) for r in result}


def referencing_counts(session: Session, spec: TableSpec) -> list[tuple[Reference, dict[Any, int]]]:
    """Per table referencing ``spec``: how many of its rows point at each referenced value."""
    counts = []
    for ref in spec.referenced_by:
        column = getattr(ref.model, ref.column)
        counts.append((ref, dict(session.execute(select(column, func.count()).group_by(column)).all())))
    return counts


class _Driver:
    """Plain-value bulk statements on the session's connection (its transaction)."""

    def __init__(self, session: Session) -> None:
        self.connection = session.connection()
        self.dialect = self.connection.dialect
        self.postgresql = self.dialect.name == "postgresql"
        self.raw = self.connection.connection.driver_connection

    def bind(self, column, value: Any) -> Any:
        """``value`` as SQLAlchemy would send it for ``column`` (a timestamp, once per import)."""
        processor = column.type.dialect_impl(self.dialect).bind_processor(self.dialect)
        return processor(value) if processor else value

    def insert(self, table_name: str, columns: list[str], rows: list[tuple]) -> None:
        if not rows:
            return
        cursor = self.raw.cursor()
        if self.postgresql:
            with cursor.copy(f"COPY {table_name} ({', '.join(columns)}) FROM STDIN") as copy:
                for row in rows:
                    copy.write_row(row)
        else:
            cursor.executemany(f"INSERT INTO {table_name} ({', '.join(columns)}) "
                               f"VALUES ({', '.join('?' * len(columns))})", rows)
        cursor.close()

    def new_ids(self, table_name: str, count: int) -> list[int]:
        """PostgreSQL: ``count`` ids from the table's sequence (never handed out twice)."""
        cursor = self.raw.cursor()
        cursor.execute("SELECT nextval(pg_get_serial_sequence(%s, 'id')) FROM generate_series(1, %s)",
                       (table_name, count))
        ids = [r[0] for r in cursor.fetchall()]
        cursor.close()
        return ids

    def update(self, table_name: str, columns: list[str], rows: list[tuple], now: Any) -> int:
        """``rows``: (id, version read, *values of ``columns``); sets them, bumps the version and
        ``updated_at`` where the version is still the one read. The number of rows updated."""
        cursor = self.raw.cursor()
        if self.postgresql:
            staged = f"gripdb_bulk_{table_name}"
            cursor.execute(f"CREATE TEMPORARY TABLE {staged} ON COMMIT DROP AS "
                           f"SELECT id, version, {', '.join(columns)} FROM {table_name} WITH NO DATA")
            with cursor.copy(f"COPY {staged} (id, version, {', '.join(columns)}) FROM STDIN") as copy:
                for row in rows:
                    copy.write_row(row)
            cursor.execute(f"UPDATE {table_name} AS t SET {', '.join(f'{c} = s.{c}' for c in columns)}, "
                           "version = t.version + 1, updated_at = %s "
                           f"FROM {staged} AS s WHERE t.id = s.id AND t.version = s.version", (now,))
            count = cursor.rowcount
            cursor.execute(f"DROP TABLE {staged}")
        else:
            cursor.executemany(f"UPDATE {table_name} SET {', '.join(f'{c} = ?' for c in columns)}, "
                               "version = version + 1, updated_at = ? WHERE id = ? AND version = ?",
                               [(*row[2:], now, row[0], row[1]) for row in rows])
            count = cursor.rowcount
        cursor.close()
        return count

    def delete(self, table_name: str, ids: list[int]) -> int:
        cursor = self.raw.cursor()
        if self.postgresql:
            cursor.execute(f"DELETE FROM {table_name} WHERE id = ANY(%s)", (ids,))
        else:
            cursor.executemany(f"DELETE FROM {table_name} WHERE id = ?", [(i,) for i in ids])
        count = cursor.rowcount
        cursor.close()
        return count


def apply_bulk(session: Session, spec: TableSpec, creates: list[dict[str, Any]],
               updates: list[tuple[StoredRow, dict[str, Any]]], deletes: list[StoredRow], *,
               cascade: bool) -> None:
    """Write a checked plan in a few statements, as one data-set version.

    ``creates``: the field values of new rows; ``updates``: (the stored row, its new field values,
    with the natural key it was matched by unchanged);
    ``deletes``: stored rows to delete, with the rows referencing them when ``cascade``. Every
    row written or deleted gets its revision, as ``create_row``/``update_row``/``delete_row``
    give one. The caller has taken ``lock_dataset`` before reading what the plan was checked
    against, so no other writer changes these rows meanwhile; the version-guarded UPDATE
    still refuses (412) a row whose version moved. Nothing is committed here."""
    if not (creates or updates or deletes):
        return
    ds_version = bump_dataset_version(session)
    # the driver's own errors: its statements bypass SQLAlchemy, which would wrap them
    dbapi = session.get_bind().dialect.loaded_dbapi
    try:
        _write_bulk(session, spec, creates, updates, deletes, cascade, ds_version)
    except dbapi.IntegrityError as exc:     # a constraint the checks did not foresee: a 409, not a 500
        raise Conflict(f"the change to {spec.table} violates a database constraint: {exc}") from None
    except dbapi.DataError as exc:          # a value the database refuses: a 422, not a 500
        raise InvalidInput(f"the database refused a value of {spec.table}: {exc}; nothing was imported") from None
    session.expire_all()        # ORM objects read before the bulk write would show the old rows


def _write_bulk(session: Session, spec: TableSpec, creates: list[dict[str, Any]],
                updates: list[tuple[StoredRow, dict[str, Any]]], deletes: list[StoredRow], cascade: bool,
                ds_version: int) -> None:
    driver = _Driver(session)
    names = spec.field_names
    now = utcnow()
    stamp = driver.bind(spec.model.__table__.c.updated_at, now)
    revisions: list[tuple] = []

    def revision(table_spec: TableSpec, row_id: int, version: int, values: dict[str, Any], operation: str) -> tuple:
        content = json.dumps({"id": row_id, "version": version, **values})
        return (table_spec.table, row_id, version, operation, content, ds_version, stamp)

    if deletes:
        for ref in spec.referenced_by if cascade else ():
            dep_spec = BY_NAME[ref.model.__tablename__]
            targets = {r.id if ref.target_column == "id" else r.values[ref.target_column] for r in deletes}
            dependents = [r for r in stored_rows(session, dep_spec).values() if r.values[ref.column] in targets]
            revisions += [revision(dep_spec, r.id, r.version, r.values, "delete") for r in dependents]
            # no ORM relationships order the deletes: the dependents go first or the foreign key refuses
            _delete(driver, dep_spec, [r.id for r in dependents])
        revisions += [revision(spec, r.id, r.version, r.values, "delete") for r in deletes]
        _delete(driver, spec, [r.id for r in deletes])
    if updates:
        # the natural key is what matched the row, so it is unchanged: left out of the SET, it
        # costs no upkeep of its unique index and foreign keys
        changing = [f for f in names if f not in spec.natural_key]
        count = driver.update(spec.table, changing, [(row.id, row.version, *(values[f] for f in changing))
                                                     for row, values in updates], stamp)
        if count != len(updates):
            raise PreconditionFailed(f"{len(updates) - count} {spec.table} rows were changed by another writer "
                                     "during the import; export again and retry",
                                     errors=[{"field": "version", "problem": "rows changed by another writer during "
                                              "the import"}])
        revisions += [revision(spec, row.id, row.version + 1, values, "update") for row, values in updates]
    if creates:
        first_id = _unused_id(session, spec)
        # SQLite: ids no row ever had (see _unused_id); PostgreSQL: the sequence's
        ids = (list(range(first_id, first_id + len(creates))) if first_id is not None
               else driver.new_ids(spec.table, len(creates)))
        driver.insert(spec.table, ["id", "version", "created_at", "updated_at", *names],
                      [(i, 1, stamp, stamp, *(values[f] for f in names)) for i, values in zip(ids, creates)])
        revisions += [revision(spec, i, 1, values, "create") for i, values in zip(ids, creates)]
    driver.insert(RowRevision.__tablename__, ["table_name", "row_id", "version", "operation", "content",
                                              "dataset_version", "changed_at"], revisions)


def _delete(driver: _Driver, spec: TableSpec, ids: list[int]) -> None:
    if ids and driver.delete(spec.table, ids) != len(ids):
        raise PreconditionFailed(f"{spec.table} rows were deleted by another writer during the import; retry",
                                 errors=[{"field": "id", "problem": "rows deleted by another writer during the import"}])


# --- an ejector's whole curve (PUT /v1/ejectors/{id}/curve) ----------------------------------------------

def curve_of(session: Session, ejector_id: int) -> tuple[list[EjectorCurvePoint], str]:
    """The ejector's curve rows in vacuum order and the curve's ETag (``curves.curve_etag``)."""
    points = curves.points_by_ejector(session, [ejector_id]).get(ejector_id, [])
    return points, curves.curve_etag([(p.id, p.version) for p in points])


def replace_curve(session: Session, ejector_id: int, points: list[dict[str, Any]],
                  precondition: Callable[[str], None]) -> tuple[list[EjectorCurvePoint], str]:
    """Make ``points`` (``vacuum_mbar``, ``suction_flow_nl_min``, ``source``; in vacuum order,
    checked whole) the ejector's curve, [] removing it; (the rows, the new ETag).

    ``precondition(etag)`` is called with the curve's ETag once the data set's write lock is
    held (so no other writer moves it between the check and the write) and raises to refuse.
    Points are matched to the stored rows by vacuum: a matched row keeps its id and is updated
    only if its flow or source differ, the others are deleted and created, all as one data-set
    version (none when nothing changes), each with its revision, as a CSV import writes them."""
    lock_dataset(session)
    get_row(session, EJECTORS, ejector_id)
    _stored, etag = curve_of(session, ejector_id)
    precondition(etag)
    if points:
        curves.check_write(points)
    spec = EJECTOR_CURVE_POINTS
    stored = {r.values["vacuum_mbar"]: r for r in stored_rows(session, spec, {"ejector_id": ejector_id}).values()}
    wanted = [{"ejector_id": ejector_id, **p} for p in points]
    creates = [values for values in wanted if values["vacuum_mbar"] not in stored]
    updates = [(stored[values["vacuum_mbar"]], values) for values in wanted
               if values["vacuum_mbar"] in stored and stored[values["vacuum_mbar"]].values != values]
    kept = {values["vacuum_mbar"] for values in wanted}
    deletes = [row for vacuum, row in stored.items() if vacuum not in kept]
    apply_bulk(session, spec, creates, updates, deletes, cascade=False)
    return curve_of(session, ejector_id)

"""The versioned write path of the data tables, CSV import/export and the data-set version.

Services only ``flush()``; the caller (the request's session dependency, the CLI) owns the
transaction, so an import that fails on row 37 leaves nothing of rows 1–36 behind.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
from typing import Any, Iterable, NamedTuple

from pydantic import ValidationError
from sqlalchemy import func, select, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session
from sqlalchemy.orm.exc import StaleDataError

from gripdb.catalog.schemas import DB_INT_MAX
from gripdb.catalog.tables import BY_NAME, TABLES, TableSpec
from gripdb.errors import Conflict, GripdbError, InvalidInput, NotFound, PreconditionFailed
from gripdb.models import DatasetState, Gripper, LeakageRate, RowRevision, SurfaceClass
from gripdb.models.base import utcnow
from gripdb.validation import error_fields, error_limit

MAX_CSV_ROWS = 100_000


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


# --- CSV ---------------------------------------------------------------------------------------------

def csv_columns(spec: TableSpec) -> list[str]:
    cols = ["id", "version"] + spec.field_names
    if spec.has_gripper:
        cols.insert(cols.index("gripper_id") + 1, "gripper")
    return cols


def export_csv(session: Session, spec: TableSpec, rows: Iterable[Any] | None = None) -> str:
    if rows is None:
        rows = session.execute(select(spec.model).order_by(spec.model.id)).scalars().all()
    names = dict(session.execute(select(Gripper.id, Gripper.name)).all()) if spec.has_gripper else {}
    buf = io.StringIO()
    # RFC 4180 line ends: the writer quotes a field holding any character of the line
    # terminator, so with "\n" alone a "\r" in a text went out unquoted and the table's own
    # export could not be imported again
    writer = csv.DictWriter(buf, fieldnames=csv_columns(spec), lineterminator="\r\n")
    writer.writeheader()
    for row in rows:
        content = row_content(spec, row)
        if spec.has_gripper:
            content["gripper"] = names.get(row.gripper_id, "")
        writer.writerow({k: ("" if v is None else repr(v) if isinstance(v, float) else v)
                         for k, v in content.items()})
    return buf.getvalue()


def _csv_error(row_number: int, column: str, value: Any, problem: str,
               error: type[GripdbError] = InvalidInput, limit: dict[str, Any] | None = None) -> GripdbError:
    """The error of one CSV cell: row, column, value, problem and, where a bound was broken, the
    ``limit`` (``{"ge": 0}``, ``{"max_rows": 100000}``), as the JSON API's 422s give it."""
    entry = {"row": row_number, "column": column, "value": value, "problem": problem}
    if limit:
        entry["limit"] = limit
    return error(f"CSV row {row_number}, column {column!r}: {problem}; nothing was imported", errors=[entry])


class CsvRow(NamedTuple):
    """One parsed data row: its spreadsheet row number, its validated field values and the
    ``id`` / ``version`` it was exported with (None where the cell is blank or absent)."""

    row_number: int
    values: dict[str, Any]
    row_id: int | None
    version: int | None


def parse_csv(session: Session, spec: TableSpec, text: str) -> list[CsvRow]:
    """Parse and validate every row; raise on the first bad one with its row number (the header
    is row 1, so data rows start at 2, as a spreadsheet shows them)."""
    try:
        return _parse_csv(session, spec, text)
    except csv.Error as exc:  # malformed quoting, stray carriage returns, NUL bytes
        raise InvalidInput(f"the CSV is malformed: {exc}; nothing was imported",
                           errors=[{"row": None, "column": None, "problem": str(exc)}]) from None


def _whole_number(row_number: int, column: str, text: str | None) -> int | None:
    """A blank cell as None, else the cell as an id or version (a whole number ≥ 1)."""
    if not text:
        return None
    try:
        number = int(text)
    except ValueError:
        number = 0
    if not 1 <= number <= DB_INT_MAX:
        raise _csv_error(row_number, column, text, f"must be blank or a whole number from 1 to {DB_INT_MAX}",
                         limit={"ge": 1, "le": DB_INT_MAX})
    return number


def _parse_csv(session: Session, spec: TableSpec, text: str) -> list[CsvRow]:
    reader = csv.DictReader(io.StringIO(text))
    if reader.fieldnames is None:
        raise InvalidInput("the CSV is empty: a header row is required",
                           errors=[{"row": 1, "column": None, "problem": "no header"}])
    header = [h.strip() for h in reader.fieldnames]
    allowed = set(csv_columns(spec))
    for col in header:
        if col not in allowed:
            raise _csv_error(1, col, col, f"unknown column; allowed: {', '.join(csv_columns(spec))}")
    gripper_ids = dict(session.execute(select(Gripper.name, Gripper.id)).all()) if spec.has_gripper else {}
    parsed: list[CsvRow] = []
    for n, raw in enumerate(reader, start=2):
        if n - 1 > MAX_CSV_ROWS:
            raise _csv_error(n, "", None, f"more than {MAX_CSV_ROWS} rows", limit={"max_rows": MAX_CSV_ROWS})
        if None in raw:  # more cells than header columns
            raise _csv_error(n, "", raw[None], "more cells than header columns")
        # Blanks around names, references and numbers are dropped (hand-written "SAB 30, plane,
        # 0.97"; names cannot end in a blank), free texts are kept as written so a table's own
        # export imports back unchanged; a blank cell is empty.
        row = {}
        for k, v in raw.items():
            key = k.strip()
            if isinstance(v, str):
                v = "" if not v.strip() else (v if key in FREE_TEXT_COLUMNS else v.strip())
            row[key] = v
        row_id = _whole_number(n, "id", row.pop("id", None))
        version = _whole_number(n, "version", row.pop("version", None))
        if spec.has_gripper:
            name = row.pop("gripper", "") or ""
            if not row.get("gripper_id"):
                if not name:
                    raise _csv_error(n, "gripper_id", "", "give gripper_id or gripper (name)")
                if name not in gripper_ids:
                    raise _csv_error(n, "gripper", name, "no gripper of that name")
                row["gripper_id"] = str(gripper_ids[name])
        data = {k: v for k, v in row.items() if v not in ("", None)}
        for key, value in data.items():
            if isinstance(value, str) and value.lower() in {"nan", "inf", "+inf", "-inf", "infinity", "-infinity"}:
                raise _csv_error(n, key, value, "non-finite number")
        try:
            model = spec.fields.model_validate(data, strict=False)
        except ValidationError as exc:
            err = exc.errors()[0]
            # a cross-field rule names its fields (gripdb.validation): the first is the cell to fix
            fields = error_fields(err)
            column = ".".join(str(p) for p in err.get("loc", ())) or (fields[0] if fields else "(row)")
            raise _csv_error(n, column, data.get(column, None), err["msg"], limit=error_limit(err)) from None
        values = model.model_dump()
        for key, value in values.items():
            if isinstance(value, float) and not math.isfinite(value):
                raise _csv_error(n, key, value, "non-finite number")
        parsed.append(CsvRow(n, values, row_id, version))
    return parsed


#: CSV columns imported exactly as written (every other value loses surrounding blanks).
FREE_TEXT_COLUMNS = frozenset({"family", "material", "notes", "description", "source"})


def _key_text(spec: TableSpec, values: dict[str, Any]) -> str:
    """The natural key of a row's values, e.g. ``name='SAB 30'``."""
    return ", ".join(f"{k}={values[k]!r}" for k in spec.natural_key)


def _check_identity(session: Session, spec: TableSpec, item: CsvRow, existing: Any) -> None:
    """Refuse a row whose ``id`` names another row than the one its natural key matched: the
    import matches rows by natural key only, so a changed key under a kept id (a rename) would
    otherwise create a second row beside the first, and an id that belongs to another row
    means the file is not an export of this table."""
    n, given = item.row_number, item.row_id
    if given is None or (existing is not None and existing.id == given):
        return
    blank = "; blank the id cell to match by " + ", ".join(spec.natural_key) + " alone"
    if existing is not None:
        stored = _key_text(spec, row_content(spec, existing))
        raise _csv_error(n, "id", given, f"the stored {spec.singular} with {stored} has id {existing.id}, "
                         f"not {given}{blank}", Conflict)
    holder = session.get(spec.model, given)
    if holder is not None:
        stored = _key_text(spec, row_content(spec, holder))
        raise _csv_error(n, "id", given, f"{spec.singular} {given} is stored with {stored}, not "
                         f"{_key_text(spec, item.values)}: the import cannot change a row's "
                         f"{', '.join(spec.natural_key)} (use PATCH){blank}", Conflict)


def _check_csv_version(spec: TableSpec, item: CsvRow, existing: Any) -> None:
    """Refuse to overwrite a row changed since the file's version of it was read (the CSV's
    If-Match): importing an old export would otherwise revert the newer values."""
    if item.version is not None and item.version != existing.version:
        raise _csv_error(item.row_number, "version", item.version,
                         f"{spec.singular} {existing.id} is at version {existing.version}, not {item.version}: "
                         "it changed since this file was exported; export it again and redo the edit",
                         PreconditionFailed)


def import_csv(session: Session, spec: TableSpec, text: str, mode: str = "upsert", *,
               cascade: bool = False, cascade_option: str = "cascade=true") -> dict[str, int]:
    """Import rows atomically and return the counts ``created``, ``updated``, ``unchanged``,
    ``deleted`` and ``rows``.

    ``upsert``: rows matching a natural key (``name``; ``gripper_id`` + ``surface_class`` for
    holding factors, ``gripper_id`` + the roughness range for leakage rates) are updated, others
    created. ``replace``: additionally, rows absent from the file are deleted — refused while
    other rows reference them unless ``cascade``, which deletes those too, as
    ``delete_row(cascade=True)`` does; ``cascade_option`` names the option in that refusal.

    The ``id`` and ``version`` columns an export writes make the import optimistic, as If-Match
    does for the JSON API: a non-blank ``version`` that differs from the stored row's is a 412
    when the row would change; a non-blank ``id`` must be the id of the row the natural key
    matched, and may not belong to another row (a rename), else 409. A blank or absent ``id`` /
    ``version`` matches by natural key alone (upsert by name); an id no stored row has is
    ignored and the row created under a new id. Any refusal leaves nothing imported."""
    if mode not in ("upsert", "replace"):
        raise InvalidInput(f"mode must be 'upsert' or 'replace', not {mode!r}",
                           errors=[{"field": "mode", "value": mode}])
    if cascade and mode != "replace":   # nothing to cascade: say so rather than ignore the option
        raise InvalidInput(f"{cascade_option} applies to mode 'replace' only, not {mode!r}",
                           errors=[{"field": "cascade", "value": True, "problem": "needs mode 'replace'"}])
    parsed = parse_csv(session, spec, text)
    seen_keys: dict[tuple, int] = {}
    created = updated = unchanged = deleted = 0
    kept_ids: set[int] = set()
    for item in parsed:
        n, values = item.row_number, item.values
        key = tuple(values[k] for k in spec.natural_key)
        if key in seen_keys:
            raise _csv_error(n, ",".join(spec.natural_key), list(key), f"duplicate of row {seen_keys[key]}")
        seen_keys[key] = n
        stmt = select(spec.model)
        for k in spec.natural_key:
            stmt = stmt.where(getattr(spec.model, k) == values[k])
        existing = session.execute(stmt).scalars().first()
        _check_identity(session, spec, item, existing)
        try:
            if existing is None:
                row = create_row(session, spec, values)
                created += 1
            else:
                row = existing
                if {f: getattr(existing, f) for f in spec.field_names} == values:
                    unchanged += 1
                else:
                    _check_csv_version(spec, item, existing)
                    update_row(session, spec, existing, values, None)
                    updated += 1
        except (InvalidInput, Conflict) as exc:
            first = exc.errors[0] if exc.errors else {}
            raise _csv_error(n, first.get("field", ""), first.get("value"), exc.detail) from None
        kept_ids.add(row.id)
    if mode == "replace":
        others = session.execute(select(spec.model).where(spec.model.id.not_in(kept_ids or {-1}))).scalars().all()
        for row in others:
            try:
                delete_row(session, spec, row, None, cascade=cascade, cascade_option=cascade_option)
            except Conflict as exc:
                raise InvalidInput(f"replace would delete {spec.singular} {row.id}, but: {exc.detail}; "
                                   "nothing was imported", errors=exc.errors) from None
            deleted += 1
    return {"created": created, "updated": updated, "unchanged": unchanged, "deleted": deleted,
            "rows": len(parsed)}

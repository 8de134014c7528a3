"""CSV export, parsing and import of the data tables, on top of the versioned write path of
``gripdb.catalog.rows``: an import is atomic because it only flushes, as every write there does.
"""

from __future__ import annotations

import csv
import io
import math
from typing import Any, Iterable, NamedTuple

from pydantic import ValidationError
from sqlalchemy import select
from sqlalchemy.orm import Session

from gripdb.catalog.rows import create_row, delete_row, row_content, update_row
from gripdb.catalog.schemas import DB_INT_MAX
from gripdb.catalog.tables import TableSpec
from gripdb.errors import Conflict, GripdbError, InvalidInput, PreconditionFailed
from gripdb.models import Gripper
from gripdb.validation import error_fields, error_limit

MAX_CSV_ROWS = 100_000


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

"""CSV export, parsing and import of the data tables, on top of the versioned write path of
``gripdb.catalog.rows``.

An import is planned in memory against the whole table, read once after taking the data set's
write lock, and written in bulk (``rows.apply_bulk``) as one data-set version: 100 000 rows in
seconds where one statement per row took minutes (``bench/bench_csv_import.py``). It only
flushes, so one bad row and nothing is imported.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Iterator
from itertools import pairwise
from typing import Any, NamedTuple

from pydantic import ValidationError
from sqlalchemy import select
from sqlalchemy.orm import Session

from gripdb.catalog.rows import (
    StoredRow,
    apply_bulk,
    filtered,
    lock_dataset,
    referencing_counts,
    stored_rows,
)
from gripdb.parameters import DB_INT_MAX
from gripdb.catalog.tables import Parent, TableSpec
from gripdb.errors import Conflict, GripdbError, InvalidInput, PreconditionFailed
from gripdb.catalog.curves import FinalRow, import_problem
from gripdb.models import EjectorCurvePoint, LeakageRate, SurfaceClass
from gripdb.validation import error_fields, error_limit, problem_in_words

MAX_CSV_ROWS = 100_000
#: rows per chunk of a streamed export (one database round trip and one write each)
EXPORT_CHUNK_ROWS = 1000

#: CSV columns imported exactly as written (every other value loses surrounding blanks), and the
#: only ones whose cells can start with a formula character: names, surface classes and shapes
#: start with a letter or digit by their patterns (gripdb.catalog.schemas)
FREE_TEXT_COLUMNS = frozenset({"family", "material", "notes", "description", "source"})
#: the leading characters a spreadsheet reads as a formula (OWASP, "CSV Injection")
FORMULA_LEADS = ("=", "+", "-", "@", "\t", "\r")
#: the prefix that makes a spreadsheet show a cell as text
TEXT_MARK = "'"


def csv_columns(spec: TableSpec) -> list[str]:
    cols = ["id", "version"] + spec.field_names
    if spec.parent is not None:
        cols.insert(cols.index(spec.parent.column) + 1, spec.parent.name_column)
    return cols


# --- export ------------------------------------------------------------------------------------------

def neutralise(text: str) -> str:
    """A free-text cell as exported: ``'`` prefixed when it starts with a formula character, so
    a spreadsheet shows it as text instead of running it, and when it starts with ``'`` itself,
    so that the import removing one leading ``'`` (:func:`restore`) gives every text back exactly."""
    return TEXT_MARK + text if text.startswith((*FORMULA_LEADS, TEXT_MARK)) else text


def restore(text: str) -> str:
    """A free-text cell as imported: the leading ``'`` of :func:`neutralise` removed (as a
    spreadsheet hides it). A hand-written cell that should start with ``'`` is written ``''…``."""
    return text[len(TEXT_MARK):] if text.startswith(TEXT_MARK) else text


def _cell(column: str, value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)          # shortest text that reads back as the same float
    if column in FREE_TEXT_COLUMNS:
        return neutralise(value)
    return value


def iter_csv(session: Session, spec: TableSpec, filters: dict[str, Any] | None = None,
             chunk_rows: int = EXPORT_CHUNK_ROWS) -> Iterator[str]:
    """The table's rows matching ``filters`` (all of them without), ordered by id, as CSV text:
    the header, then one piece per ``chunk_rows`` rows, read from one statement streamed by the
    database (a server-side cursor on PostgreSQL), so memory does not grow with the table."""
    model = spec.model
    columns = [model.id, model.version] + [getattr(model, f) for f in spec.field_names]
    names = ["id", "version", *spec.field_names]
    stmt = select(*columns)
    parent = spec.parent
    if parent is not None:
        stmt = select(*columns, parent.model.name).outerjoin(parent.model,
                                                             parent.model.id == getattr(model, parent.column))
        names.append(parent.name_column)
    stmt = filtered(spec, filters or {}, stmt).order_by(model.id).execution_options(yield_per=chunk_rows)
    buf = io.StringIO()
    # RFC 4180 line ends: the writer quotes a field holding any character of the line
    # terminator, so with "\n" alone a "\r" in a text went out unquoted and the table's own
    # export could not be imported again
    writer = csv.DictWriter(buf, fieldnames=csv_columns(spec), lineterminator="\r\n")
    writer.writeheader()
    yield buf.getvalue()
    for partition in session.execute(stmt).partitions():
        buf.seek(0)
        buf.truncate()
        writer.writerows({name: _cell(name, value) for name, value in zip(names, row)} for row in partition)
        yield buf.getvalue()


def export_csv(session: Session, spec: TableSpec) -> str:
    """The whole table as one CSV text (:func:`iter_csv` joined)."""
    return "".join(iter_csv(session, spec))


# --- parsing -----------------------------------------------------------------------------------------

def _field(column: str | None) -> str:
    """A CSV error's ``field``: the column, or ``body`` when the error is not one column's (no
    header, a row of the wrong width, malformed CSV)."""
    return column or "body"


def _csv_error(row_number: int | None, column: str | None, value: Any, problem: str,
               error: type[GripdbError] = InvalidInput, limit: dict[str, Any] | None = None) -> GripdbError:
    """The error of one CSV cell: row, column, value, problem and, where a bound was broken, the
    ``limit`` (``{"ge": 0}``, ``{"max_rows": 100000}``), as the JSON API's 422s give it; its
    ``field`` (which every problem entry has) is :func:`_field`."""
    entry = {"field": _field(column), "row": row_number, "column": column, "value": value, "problem": problem}
    if limit:
        entry["limit"] = limit
    where = f"CSV row {row_number}" + (f", column {column!r}" if column else "")
    return error(f"{where}: {problem}; nothing was imported", errors=[entry])


class CsvRow(NamedTuple):
    """One parsed data row: its spreadsheet row number, its validated field values and the
    ``id`` / ``version`` it was exported with (None where the cell is blank or absent)."""

    row_number: int
    values: dict[str, Any]
    row_id: int | None
    version: int | None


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


def _stray_quote(record: str) -> tuple[int, int, int] | None:
    """Where the first quote inside an unquoted field of one record (its raw text, CRLFs and all)
    is: (field index from 0, line within the record from 0, character on that line from 1), or
    None. RFC 4180 §2.5–2.7: a field holding a quote must be quoted and its quotes doubled; Python's
    reader keeps ``x"y`` as it is. The record has passed the strict reader, so quoted fields are
    well formed and only the unquoted ones need looking at."""
    field, line, line_start, state = 0, 0, 0, "start"     # start | bare | quoted | closed
    for i, ch in enumerate(record):
        if ch == "\n":
            line, line_start = line + 1, i + 1
        if state == "quoted":
            state = "closed" if ch == '"' else "quoted"
        elif ch == ",":
            field, state = field + 1, "start"
        elif ch == '"':
            if state == "bare":
                return field, line, i - line_start + 1
            state = "quoted"             # an opening quote, or the second of a doubled one
        elif state == "start" and ch not in "\r\n":
            state = "bare"
    return None


def _records(text: str) -> Iterator[tuple[int, list[str]]]:
    """The non-blank records of an RFC 4180 text with their spreadsheet row numbers (the header
    is row 1). Strict: an unterminated quote or text after a closing quote is a 422 naming the
    row, not a field silently running to the end of the file; a quote inside an unquoted field
    (``x"y``) is a 422 naming the row, the column and the line and character of the quote."""
    raw: list[str] = []                    # the physical lines of the record being read

    def lines() -> Iterator[str]:
        for line in io.StringIO(text):
            raw.append(line)
            yield line

    reader = csv.reader(lines(), strict=True)
    number, header = 0, []
    while True:
        raw.clear()
        try:
            cells = next(reader)
        except StopIteration:
            return
        except csv.Error as exc:  # malformed quoting, stray carriage returns
            raise _csv_error(number + 1, None, None, f"malformed CSV (line {reader.line_num}): {exc}") from None
        if not cells:            # a blank line (a trailing CRLF) is no record
            continue
        number += 1
        stray = _stray_quote("".join(raw))
        if stray is not None:
            field, line_in_record, char = stray
            line = reader.line_num - len(raw) + 1 + line_in_record
            column = header[field] if number > 1 and field < len(header) else None
            error = _csv_error(number, column, cells[field],
                               f"a quote inside an unquoted field (line {line}, character {char}, field "
                               f"{field + 1}): RFC 4180 wants such a field quoted and its quotes doubled")
            error.errors[0]["line"] = line
            raise error
        if number == 1:
            header = [h.strip() for h in cells]
        yield number, cells


def _header(spec: TableSpec, cells: list[str]) -> list[str]:
    """The header's column names (blanks around them dropped); unknown and repeated names are one
    422 naming every one of them."""
    header = [h.strip() for h in cells]
    allowed = csv_columns(spec)
    errors = [{"field": _field(col), "row": 1, "column": col, "value": col, "problem": "unknown column",
               "limit": {"allowed": allowed}} for col in dict.fromkeys(header) if col not in allowed]
    seen: set[str] = set()
    errors += [{"field": _field(col), "row": 1, "column": col, "value": col, "problem": "column given twice"}
               for col in header if col in seen or seen.add(col)]
    if errors:
        named = ", ".join(f"{e['column']!r} ({e['problem']})" for e in errors)
        raise InvalidInput(f"CSV row 1 (the header): {named}; allowed: {', '.join(allowed)}; nothing was imported",
                           errors=errors)
    return header


def _parent_by_name(row_number: int, parent: Parent, data: dict[str, Any], ids_by_name: dict[str, int]) -> None:
    """Resolve the parent's name cell (``gripper``, ``ejector``) into ``data``: the id column is
    set from the name when blank; when both are given they must name the same row (an edited
    name beside a kept id is a mistake either way, and taking one silently would hide it)."""
    name = data.pop(parent.name_column, "")
    if parent.column in data:
        try:
            given = int(data[parent.column])
        except ValueError:           # not a whole number: the row schema names the id cell
            return
        if name and ids_by_name.get(name) != given:
            raise _csv_error(row_number, parent.name_column, name,
                             f"{parent.what} {name!r} is not {parent.column} {data[parent.column]}; "
                             f"give one of them or both of the same {parent.what}")
        return
    if not name:
        raise _csv_error(row_number, parent.column, "", f"give {parent.column} or {parent.name_column} (name)")
    if name not in ids_by_name:
        raise _csv_error(row_number, parent.name_column, name, f"no {parent.what} of that name")
    data[parent.column] = ids_by_name[name]


def parse_csv(session: Session, spec: TableSpec, text: str) -> list[CsvRow]:
    """Parse and validate every row; raise on the first bad one with its row number (the header
    is row 1, so data rows start at 2, as a spreadsheet shows them)."""
    records = _records(text)
    first = next(records, None)
    if first is None:
        raise InvalidInput("the CSV is empty: a header row is required",
                           errors=[{"field": _field(None), "row": 1, "column": None, "problem": "no header"}])
    header = _header(spec, first[1])
    width = len(header)
    parent = spec.parent
    parent_ids = dict(session.execute(select(parent.model.name, parent.model.id)).all()) if parent else {}
    validate = spec.fields.model_validate
    parsed: list[CsvRow] = []
    for n, cells in records:
        if n - 1 > MAX_CSV_ROWS:
            raise _csv_error(n, "", None, f"more than {MAX_CSV_ROWS} rows", limit={"max_rows": MAX_CSV_ROWS})
        if len(cells) != width:
            what = "more" if len(cells) > width else "fewer"
            raise _csv_error(n, "", len(cells), f"{what} cells ({len(cells)}) than header columns ({width})",
                             limit={"cells": width})
        # Blanks around names, references and numbers are dropped (hand-written "SAB 30, plane,
        # 0.97"; names cannot end in a blank), free texts are kept as written (but for the
        # export's text mark) so a table's own export imports back unchanged; a blank cell is
        # absent (the field's default). Non-finite numbers ("nan", "1e309") are refused by the
        # schemas (allow_inf_nan=False).
        data = {}
        for key, v in zip(header, cells):
            if key in FREE_TEXT_COLUMNS:
                if v.strip():
                    data[key] = restore(v)
            elif v := v.strip():
                data[key] = v
        row_id = _whole_number(n, "id", data.pop("id", None))
        version = _whole_number(n, "version", data.pop("version", None))
        if parent is not None:
            _parent_by_name(n, parent, data, parent_ids)
        try:
            model = validate(data, strict=False)
        except ValidationError as exc:
            err = exc.errors()[0]
            # a cross-field rule names its fields (gripdb.validation): the first is the cell to fix
            fields = error_fields(err)
            column = ".".join(str(p) for p in err.get("loc", ())) or (fields[0] if fields else "(row)")
            raise _csv_error(n, column, data.get(column, None), problem_in_words(err), limit=error_limit(err)) from None
        parsed.append(CsvRow(n, model.model_dump(), row_id, version))
    return parsed


# --- import ------------------------------------------------------------------------------------------

def _key_text(spec: TableSpec, values: dict[str, Any]) -> str:
    """The natural key of a row's values, e.g. ``name='SAB 30'``."""
    return ", ".join(f"{k}={values[k]!r}" for k in spec.natural_key)


def _check_identity(spec: TableSpec, item: CsvRow, existing: StoredRow | None,
                    stored: dict[int, StoredRow]) -> None:
    """Refuse a row whose ``id`` names another row than the one its natural key matched: the
    import matches rows by natural key only, so a changed key under a kept id (a rename) would
    otherwise create a second row beside the first, and an id that belongs to another row
    means the file is not an export of this table."""
    n, given = item.row_number, item.row_id
    if given is None or (existing is not None and existing.id == given):
        return
    blank = "; blank the id cell to match by " + ", ".join(spec.natural_key) + " alone"
    if existing is not None:
        raise _csv_error(n, "id", given, f"the stored {spec.singular} with {_key_text(spec, existing.values)} "
                         f"has id {existing.id}, not {given}{blank}", Conflict)
    holder = stored.get(given)
    if holder is not None:
        raise _csv_error(n, "id", given, f"{spec.singular} {given} is stored with {_key_text(spec, holder.values)}, "
                         f"not {_key_text(spec, item.values)}: the import cannot change a row's "
                         f"{', '.join(spec.natural_key)} (use PATCH){blank}", Conflict)


def _check_csv_version(spec: TableSpec, item: CsvRow, existing: StoredRow) -> None:
    """Refuse to overwrite a row changed since the file's version of it was read (the CSV's
    If-Match): importing an old export would otherwise revert the newer values."""
    if item.version is not None and item.version != existing.version:
        raise _csv_error(item.row_number, "version", item.version,
                         f"{spec.singular} {existing.id} is at version {existing.version}, not {item.version}: "
                         "it changed since this file was exported; export it again and redo the edit",
                         PreconditionFailed)


class _References:
    """The rows a table's rows may point at, read once: the parent's ids and surface-class names."""

    def __init__(self, session: Session, spec: TableSpec) -> None:
        parent = spec.parent
        self.parent_ids = set(session.execute(select(parent.model.id)).scalars()) if parent else set()
        self.check_classes = "surface_class" in spec.field_names and spec.model is not SurfaceClass
        self.classes = set(session.execute(select(SurfaceClass.name)).scalars()) if self.check_classes else set()

    def check(self, spec: TableSpec, item: CsvRow) -> None:
        values, n = item.values, item.row_number
        parent = spec.parent
        if parent is not None and values[parent.column] not in self.parent_ids:
            raise _csv_error(n, parent.column, values[parent.column],
                             f"{parent.column} {values[parent.column]} does not exist")
        if self.check_classes and values["surface_class"] not in self.classes:
            raise _csv_error(n, "surface_class", values["surface_class"],
                             f"surface class {values['surface_class']!r} does not exist")


def _check_leak_overlaps(final: list[FinalRow]) -> None:
    """Refuse roughness ranges of one gripper that overlap in the table as the import leaves it.
    ``final``: (CSV row number or None, stored id or None, values) of every row that will be stored."""
    by_gripper: dict[int, list] = {}
    for entry in final:
        by_gripper.setdefault(entry[2]["gripper_id"], []).append(entry)
    for gripper_id, ranges in by_gripper.items():
        ranges.sort(key=lambda e: (e[2]["rz_min_um"], e[2]["rz_max_um"]))
        for low, high in pairwise(ranges):
            if low[2]["rz_max_um"] > high[2]["rz_min_um"]:
                # name the CSV row (of the two, the one further down the file) that brings the overlap
                row, other = (high, low) if low[0] is None or (high[0] is not None and high[0] > low[0]) else (low, high)
                what = f"row {other[0]}" if other[0] is not None else f"leakage rate {other[1]}"
                v, o = row[2], other[2]
                problem = (f"roughness range [{v['rz_min_um']}, {v['rz_max_um']}) µm overlaps {what} "
                           f"[{o['rz_min_um']}, {o['rz_max_um']}) µm of gripper {gripper_id}")
                raise _csv_error(row[0], "rz_min_um", v["rz_min_um"], problem)


def _check_curves(final: list[FinalRow], ejector_ids: set[int]) -> None:
    """Refuse an import that leaves the curve of an ejector the file names incomplete or invalid
    (``gripdb.catalog.curves``): per ejector, the file is a whole curve or completes one."""
    found = import_problem(final, ejector_ids)
    if found is None:
        return
    row, point, broken = found.row, found.point, found.problem
    problem = f"the curve of ejector {row.values['ejector_id']} as the import leaves it: {broken.problem}"
    if point is not None and point is not row:      # a stored point the file leaves as it is
        problem += f" at its stored point id {point.row_id} ({point.values['vacuum_mbar']} mbar)"
    value = broken.value if point is row else row.values.get(found.column)
    raise _csv_error(row.row_number, found.column, value, problem, limit=broken.limit)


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
    ignored and the row created under a new id. Any refusal leaves nothing imported.

    The whole import is one data-set version (none when nothing changes). It holds the data
    set's write lock from before it reads the table until the caller's commit: other writers
    wait up to ``rows.BUSY_WAIT_S`` and are then told to retry (503)."""
    if mode not in ("upsert", "replace"):
        raise InvalidInput(f"mode must be 'upsert' or 'replace', not {mode!r}",
                           errors=[{"field": "mode", "value": mode}])
    if cascade and mode != "replace":   # nothing to cascade: say so rather than ignore the option
        raise InvalidInput(f"{cascade_option} applies to mode 'replace' only, not {mode!r}",
                           errors=[{"field": "cascade", "value": True, "problem": "needs mode 'replace'"}])
    lock_dataset(session)
    parsed = parse_csv(session, spec, text)
    stored = stored_rows(session, spec)
    by_key = {tuple(r.values[k] for k in spec.natural_key): r for r in stored.values()}
    references = _References(session, spec)
    seen_keys: dict[tuple, int] = {}
    creates: list[CsvRow] = []
    updates: list[tuple[StoredRow, CsvRow]] = []
    kept: dict[int, CsvRow | None] = {}          # stored id → the CSV row that keeps it
    unchanged = 0
    for item in parsed:
        n, values = item.row_number, item.values
        key = tuple(values[k] for k in spec.natural_key)
        if key in seen_keys:
            raise _csv_error(n, ",".join(spec.natural_key), list(key), f"duplicate of row {seen_keys[key]}")
        seen_keys[key] = n
        existing = by_key.get(key)
        _check_identity(spec, item, existing, stored)
        references.check(spec, item)
        if existing is None:
            creates.append(item)
            continue
        kept[existing.id] = item
        if existing.values == values:
            unchanged += 1
        else:
            _check_csv_version(spec, item, existing)
            updates.append((existing, item))
    deletes = [r for i, r in sorted(stored.items()) if i not in kept] if mode == "replace" else []
    if spec.model in (LeakageRate, EjectorCurvePoint):
        # every row as the import leaves the table: rules between rows are checked on that
        final = [FinalRow(item.row_number, None, item.values) for item in creates]
        final += [FinalRow(item.row_number if item else None, i, item.values if item else stored[i].values)
                  for i, item in ((i, kept.get(i)) for i in stored) if mode == "upsert" or item is not None]
        if spec.model is LeakageRate:
            _check_leak_overlaps(final)
        else:
            _check_curves(final, {item.values["ejector_id"] for item in parsed})
    if deletes and spec.referenced_by:
        _check_deletable(session, spec, deletes, cascade, cascade_option)
    apply_bulk(session, spec, [item.values for item in creates],
               [(row, item.values) for row, item in updates], deletes, cascade=cascade)
    return {"created": len(creates), "updated": len(updates), "unchanged": unchanged, "deleted": len(deletes),
            "rows": len(parsed)}


def _check_deletable(session: Session, spec: TableSpec, deletes: list[StoredRow], cascade: bool,
                     cascade_option: str) -> None:
    """Without ``cascade``, refuse a replace that would delete a row other rows reference,
    naming the first such row and what references it."""
    if cascade:
        return
    counts = referencing_counts(session, spec)
    for row in deletes:
        found = [(ref, per_target.get(row.id if ref.target_column == "id" else row.values[ref.target_column], 0))
                 for ref, per_target in counts]
        what = ", ".join(f"{count} {ref.model.__tablename__}" for ref, count in found if count)
        if what:
            raise InvalidInput(f"replace would delete {spec.singular} {row.id}, but: {spec.singular} {row.id} is "
                               f"referenced by {what}; delete those first or pass {cascade_option}; "
                               "nothing was imported",
                               errors=[{"field": "id", "value": row.id, "problem": f"referenced by {what}"}])

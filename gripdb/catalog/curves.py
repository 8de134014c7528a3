"""Ejector curves in the data tables (docs/model.md §8.1): the rules their rows obey, the curve of
an ejector read from them, and its ETag.

A curve is an ejector's rows of ``ejector_curve_points`` ordered by vacuum. Whole, it is valid
when :func:`gripdb.core.pneumatics.curve.validate_curve` accepts it: it starts at 0 mbar, vacuum
strictly increases, flow never increases (and is > 0 at 0 mbar) and the last point's flow is 0.

Who checks what:

- a **row write** (POST, PUT, PATCH of one point) builds a curve point by point, so the whole
  rule cannot hold after every step (the first point written may be the maximum vacuum). It
  checks what a point can break between its neighbours (:func:`check_point`): flow not above the
  flow of the point below it, not below the flow of the point above it, flow > 0 at 0 mbar, at
  most ``MAX_CURVE_POINTS`` points. A DELETE needs no check: a point taken out of an ordered
  sequence leaves it ordered;
- a **CSV import** and ``PUT /v1/ejectors/{id}/curve`` write whole curves and check them whole
  (:func:`import_problem`, :func:`check_write`), per ejector the file or body touches: a 422
  naming the point, and nothing is stored;
- the **calculations** check the curve they use whole (``gripdb.repositories.data.ejector_curve``),
  so a curve still being built is a 422 naming its point there, not a wrong number.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from typing import Any, NamedTuple

from sqlalchemy import select
from sqlalchemy.orm import Session

from gripdb.core.pneumatics.curve import validate_curve
from gripdb.errors import InvalidInput
from gripdb.models import EjectorCurvePoint
from gripdb.parameters import MAX_CURVE_POINTS

#: the table's name in URLs and CSV, as the errors name it
TABLE = "ejector-curve-points"


class CurveProblem(NamedTuple):
    """One broken rule of a whole curve: the point's index j in vacuum order (None for the curve
    as a whole: too few points), its column (None likewise), value, problem and limit."""

    point: int | None
    column: str | None
    value: Any
    problem: str
    limit: dict[str, Any] | None


def curve_problems(vacuum_mbar: Sequence[float], suction_flow_nl_min: Sequence[float]) -> list[CurveProblem]:
    """What keeps the points (in vacuum order) from being a valid curve ([] when they are one),
    by the core's rule (``validate_curve``), with each entry's point index split out of the
    core's field name ``ejector_curve.<j>.<column>``, so callers can name it in their own terms."""
    if len(vacuum_mbar) > MAX_CURVE_POINTS:
        return [CurveProblem(None, None, len(vacuum_mbar), f"more than {MAX_CURVE_POINTS} points",
                             {"max_items": MAX_CURVE_POINTS})]
    try:
        validate_curve(list(vacuum_mbar), list(suction_flow_nl_min))
    except InvalidInput as exc:
        out = []
        for entry in exc.errors:
            parts = str(entry.get("field", "")).split(".")
            point, column = (int(parts[1]), parts[2]) if len(parts) == 3 else (None, None)
            out.append(CurveProblem(point, column, entry.get("value"), str(entry.get("problem", "invalid")),
                                    entry.get("limit")))
        return out
    return []


def _entry(field: str, problem: CurveProblem) -> dict[str, Any]:
    entry: dict[str, Any] = {"field": field, "value": problem.value, "problem": problem.problem}
    if problem.limit is not None:
        entry["limit"] = problem.limit
    return entry


def check_write(points: Sequence[dict[str, Any]], field: str = "curve") -> None:
    """Refuse a whole curve given in order (``PUT …/curve``): a 422 naming each point as
    ``<field>.<j>.<column>`` (``curve.3.suction_flow_nl_min``), value and limit."""
    problems = curve_problems([p["vacuum_mbar"] for p in points], [p["suction_flow_nl_min"] for p in points])
    if problems:
        errors = [_entry(f"{field}.{p.point}.{p.column}" if p.point is not None else field, p) for p in problems]
        raise InvalidInput(f"the curve is not valid at {errors[0]['field']}: {errors[0]['problem']}; "
                           "nothing was stored", errors=errors)


def check_point(session: Session, data: dict[str, Any], self_id: int | None) -> None:
    """The rules one point written alone must keep (see the module's docstring): against the
    other points of its ejector (``self_id``: the point's own row when it is updated)."""
    ejector_id, vacuum, flow = data["ejector_id"], data["vacuum_mbar"], data["suction_flow_nl_min"]
    stmt = select(EjectorCurvePoint).where(EjectorCurvePoint.ejector_id == ejector_id)
    if self_id is not None:
        stmt = stmt.where(EjectorCurvePoint.id != self_id)
    others = list(session.execute(stmt).scalars())
    if len(others) >= MAX_CURVE_POINTS:
        raise InvalidInput(f"ejector {ejector_id} has {len(others)} curve points, the most a curve may have",
                           errors=[{"field": "ejector_id", "value": ejector_id, "problem": "too many points",
                                    "limit": {"max_items": MAX_CURVE_POINTS}}])
    below = max((p for p in others if p.vacuum_mbar < vacuum), key=lambda p: p.vacuum_mbar, default=None)
    above = min((p for p in others if p.vacuum_mbar > vacuum), key=lambda p: p.vacuum_mbar, default=None)
    errors: list[dict[str, Any]] = []
    if vacuum == 0.0 and flow == 0.0:
        errors.append({"field": "suction_flow_nl_min", "value": flow, "problem": "the ejector sucks nothing at 0 mbar",
                       "limit": {"gt": 0.0}})
    if below is not None and flow > below.suction_flow_nl_min:
        errors.append({"field": "suction_flow_nl_min", "value": flow,
                       "problem": f"flow never increasing with vacuum: the point at {below.vacuum_mbar} mbar "
                                  f"(id {below.id}) has {below.suction_flow_nl_min} Nl/min",
                       "limit": {"le": below.suction_flow_nl_min}})
    if above is not None and flow < above.suction_flow_nl_min:
        errors.append({"field": "suction_flow_nl_min", "value": flow,
                       "problem": f"flow never increasing with vacuum: the point at {above.vacuum_mbar} mbar "
                                  f"(id {above.id}) has {above.suction_flow_nl_min} Nl/min",
                       "limit": {"ge": above.suction_flow_nl_min}})
    if errors:
        raise InvalidInput(f"the point ({vacuum} mbar, {flow} Nl/min) breaks the curve of ejector {ejector_id}: "
                           + "; ".join(e["problem"] for e in errors), errors=errors)


class FinalRow(NamedTuple):
    """A row as a CSV import leaves the table: its CSV row number (None: a stored row the file
    does not name), its stored id (None: created) and its field values."""

    row_number: int | None
    row_id: int | None
    values: dict[str, Any]


class ImportProblem(NamedTuple):
    """The broken rule of a curve an import leaves (``problem``), at ``point`` (None for the
    whole curve), and the file's row to name for it: the point's own, else (a stored point the
    file leaves) its neighbour's from the file, else the file's first row of that ejector."""

    row: FinalRow
    column: str
    point: FinalRow | None
    problem: CurveProblem


def import_problem(final: Sequence[FinalRow], ejector_ids: set[int]) -> ImportProblem | None:
    """The first broken rule of the curves of ``ejector_ids`` (those the file names) as the
    import leaves them; None when every one of them is a valid curve."""
    by_ejector: dict[int, list[FinalRow]] = {}
    for row in final:
        if row.values["ejector_id"] in ejector_ids:
            by_ejector.setdefault(row.values["ejector_id"], []).append(row)
    for ejector_id in sorted(by_ejector):
        points = sorted(by_ejector[ejector_id], key=lambda p: p.values["vacuum_mbar"])
        problems = curve_problems([p.values["vacuum_mbar"] for p in points],
                                  [p.values["suction_flow_nl_min"] for p in points])
        if not problems:
            continue
        first = problems[0]
        in_file = [p for p in points if p.row_number is not None]
        fallback = min(in_file, key=lambda p: p.row_number or 0)
        if first.point is None:
            return ImportProblem(fallback, "ejector_id", None, first)
        j = first.point
        named = next((points[k] for k in (j, j - 1, j + 1) if 0 <= k < len(points)
                      and points[k].row_number is not None), fallback)
        return ImportProblem(named, first.column or "ejector_id", points[j], first)
    return None


# --- reads ------------------------------------------------------------------------------------------

def points_by_ejector(session: Session, ejector_ids: Sequence[int]) -> dict[int, list[EjectorCurvePoint]]:
    """The curve rows of each ejector that has any, ordered by vacuum (one query)."""
    out: dict[int, list[EjectorCurvePoint]] = {}
    if not ejector_ids:
        return out
    stmt = (select(EjectorCurvePoint).where(EjectorCurvePoint.ejector_id.in_(list(ejector_ids)))
            .order_by(EjectorCurvePoint.ejector_id, EjectorCurvePoint.vacuum_mbar))
    for point in session.execute(stmt).scalars():
        out.setdefault(point.ejector_id, []).append(point)
    return out


def curve_fields(points: Sequence[EjectorCurvePoint] | None) -> dict[str, Any]:
    """``curve`` and ``curve_complete`` of an ejector's representation (``EjectorOut``)."""
    if not points:
        return {"curve": None, "curve_complete": None}
    vacuum, flow = [p.vacuum_mbar for p in points], [p.suction_flow_nl_min for p in points]
    return {"curve": [{"vacuum_mbar": v, "suction_flow_nl_min": q} for v, q in zip(vacuum, flow)],
            "curve_complete": not curve_problems(vacuum, flow)}


def inline(session: Session, ejector_ids: Sequence[int]) -> dict[int, dict[str, Any]]:
    """The curve fields of each of ``ejector_ids``, as the ejector table shows them inline."""
    points = points_by_ejector(session, ejector_ids)
    return {i: curve_fields(points.get(i)) for i in ejector_ids}


def curve_etag(points: Sequence[tuple[int, int]]) -> str:
    """The entity tag of an ejector's curve from its rows' (id, version): any write to one of its
    points (a row write, a CSV import, ``PUT …/curve``) changes it, and ids are never reused."""
    text = ",".join(f"{i}:{v}" for i, v in sorted(points))
    return f'"c{hashlib.sha256(text.encode()).hexdigest()[:16]}"'


def point_problems(points: Sequence[EjectorCurvePoint]) -> list[dict[str, Any]]:
    """What keeps stored points (in vacuum order) from being a usable curve, each entry naming
    the row: ``{"field": "ejector-curve-points/<id>.<column>", "value", "problem", "limit"}``."""
    problems = curve_problems([p.vacuum_mbar for p in points], [p.suction_flow_nl_min for p in points])
    return [_entry(f"{TABLE}/{points[p.point].id}.{p.column}" if p.point is not None else TABLE, p)
            for p in problems]

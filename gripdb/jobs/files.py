"""The files of a finished dimensioning: the report figure (SVG, PNG) and the best layout as a 3D
model (GLB, STL), drawn from the job's current result on the part and geometry parameters that
result was computed with (its provenance), so a file always shows what the numbers came from.
The HTTP routes (``service/routers/reports.py``) and ``gripdb dimension --report/--layout`` both
make them here."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from sqlalchemy.orm import Session

from gripdb.core.geometry.params import GeometryParams
from gripdb.errors import Conflict
from gripdb.jobs import service as jobs
from gripdb.parts import geometry as part_geometry
from gripdb.parts import service as parts
from gripdb.reports import figure, layout

#: the file formats of each kind
REPORT_FORMATS = ("svg", "png")
LAYOUT_FORMATS = ("glb", "stl")


@dataclass(frozen=True)
class JobFile:
    """A drawn file: its bytes, a file name to offer, and the reasons its result is stale ([]
    when up to date: a file saved from a result whose data changed since must say so)."""

    content: bytes
    filename: str
    stale: list[str] = field(default_factory=list)


def _finished(session: Session, job_id: str):
    """(job, current result row, stale reasons); NotFound for an unknown job, Conflict while it
    has no result (with a Retry-After while it may still get one)."""
    job, row = jobs.finished_result(session, job_id)
    return job, row, jobs.job_staleness(session, [job])[job.id] or []


def best_layout(job_id: str, result: dict[str, Any]) -> tuple[list[dict[str, Any]], float]:
    """(the best configuration's cups, its diameter mm); Conflict when nothing is feasible."""
    config = figure.best_configuration(result)
    if config is None:
        raise Conflict(f"dimensioning {job_id} found no feasible configuration: there is no layout to export",
                       errors=[{"field": "job_id", "value": job_id, "problem": "result.best is null"}])
    return config["placement"]["cups"], float(result["best"]["diameter_mm"])


def report_file(session: Session, job_id: str, fmt: str, *,
                recompute_hint: str = "POST /v1/recalculations recomputes it") -> JobFile:
    """The report figure (:mod:`gripdb.reports.figure`) as ``fmt`` (svg or png). A stale result's
    title and notes say so, with ``recompute_hint`` (how the caller's interface recomputes)."""
    job, row, stale = _finished(session, job_id)
    part = parts.get_part(session, job.part_id)
    params = GeometryParams.from_dict(row.provenance["geometry_parameters"])
    geometry = part_geometry.analysed(session, part, params)
    title = f"Dimensioning {job.id} (revision {row.revision}) — part {part.name!s} (id {part.id})"
    prov = row.provenance
    notes = [f"gripdb {prov.get('code_version')}, data set {prov.get('dataset_version')}, "
             f"computed {prov.get('computed_at')}"]
    if prov.get("data_note"):
        notes.append(str(prov["data_note"]))
    if stale:
        title = "STALE — " + title
        notes.append("STALE: the data it was computed from changed since (" + "; ".join(stale) + f"); {recompute_hint}")
    render = figure.render_report_svg if fmt == "svg" else figure.render_report_png
    drawn = render(row.result, geometry.outline, title=title, footnote="\n".join(notes))
    content = drawn.encode("utf-8") if isinstance(drawn, str) else drawn
    return JobFile(content, f"dimensioning-{job.id}-report.{fmt}", stale)


def layout_file(session: Session, job_id: str, fmt: str) -> JobFile:
    """The part with one cylinder per cup of the best configuration (:mod:`gripdb.reports.layout`)
    as ``fmt`` (glb or stl); Conflict when nothing is feasible."""
    job, row, stale = _finished(session, job_id)
    cups, diameter = best_layout(job_id, row.result)
    vertices, faces = parts.load_mesh(session, parts.get_part(session, job.part_id))
    render = layout.layout_glb if fmt == "glb" else layout.layout_stl
    return JobFile(render(vertices, faces, cups, diameter), f"dimensioning-{job.id}-layout.{fmt}", stale)

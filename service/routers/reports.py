"""Reports of a finished dimensioning: the figure (SVG, PNG) and the cup layout as a 3D model (GLB, STL).

Each is drawn from the job's current result, on the part and geometry parameters that result
was computed with (its provenance), so a report always shows what the numbers came from."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Response

from gripdb.core.geometry.params import GeometryParams
from gripdb.errors import Conflict
from gripdb.jobs import service as jobs
from gripdb.parts import geometry as part_geometry
from gripdb.parts import service as parts
from gripdb.reports import figure, layout
from service.deps import SessionDep
from service.http import binary_content, headers_doc
from service.problems import problem_response

router = APIRouter(tags=["dimensionings"])


def _finished(session, job_id: str):
    """(job, current result row, stale reasons: [] when up to date); 404 for an unknown job, 409
    while it has no result (with Retry-After while it may still get one)."""
    job, row = jobs.finished_result(session, job_id)
    return job, row, jobs.job_staleness(session, [job])[job.id] or []


def _stale_headers(stale: list[str]) -> dict[str, str]:
    """``Gripdb-Stale: true|false`` on every report and layout: a file saved from a result whose
    data has changed since must say so, as the job's own JSON does."""
    return {"Gripdb-Stale": "true" if stale else "false"}


def _best_layout(job_id: str, result: dict[str, Any]) -> tuple[list[dict[str, Any]], float]:
    config = figure.best_configuration(result)
    if config is None:
        raise Conflict(f"dimensioning {job_id} found no feasible configuration: there is no layout to export",
                       errors=[{"field": "job_id", "value": job_id, "problem": "result.best is null"}])
    return config["placement"]["cups"], float(result["best"]["diameter_mm"])


def _figure_inputs(session, job_id: str) -> tuple[dict[str, Any], Any, str, str | None, list[str]]:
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
        notes.append("STALE: the data it was computed from changed since (" + "; ".join(stale)
                     + "); POST /v1/recalculations recomputes it")
    return row.result, geometry.outline, title, "\n".join(notes), stale


def _mesh_inputs(session, job_id: str):
    job, row, stale = _finished(session, job_id)
    cups, diameter = _best_layout(job_id, row.result)
    vertices, faces = parts.load_mesh(session, parts.get_part(session, job.part_id))
    return job, vertices, faces, cups, diameter, stale


#: the 409 of a report of a job without a result, with the wait while it may still get one
_UNFINISHED = {**problem_response(409, "Problem: the job has no result (yet), or no feasible configuration"),
               **headers_doc("Retry-After", when="while the job is queued or running")}


def _image(content_type: str, *headers: str) -> dict:
    """The responses of a report route: the file (``content_type``, not JSON) with its headers,
    404 for an unknown job and 409 while it has no result."""
    return {200: {"description": "The file", **binary_content(content_type),
                  **headers_doc("Gripdb-Stale", *headers)},
            404: problem_response(404), 409: _UNFINISHED}


@router.get("/v1/dimensionings/{job_id}/report.svg", operation_id="get_dimensioning_report_svg",
            response_class=Response, responses=_image("image/svg+xml"))
def get_report_svg(job_id: str, session: SessionDep):
    """The report figure: (a) the chosen layout on the part outline, (b) air consumption over
    (Δp, Δp − Δp_min) for the chosen configuration (paper Fig. 11; inadmissible cells in a grey and
    hatch per reason), (c) the least air consumption per (n, d), ranked, the 20 least when there are
    more. 409 while the job has no result."""
    result, outline, title, note, stale = _figure_inputs(session, job_id)
    return Response(figure.render_report_svg(result, outline, title=title, footnote=note), media_type="image/svg+xml",
                    headers=_stale_headers(stale))


@router.get("/v1/dimensionings/{job_id}/report.png", operation_id="get_dimensioning_report_png",
            response_class=Response, responses=_image("image/png"))
def get_report_png(job_id: str, session: SessionDep):
    """The report figure of ``report.svg`` as PNG."""
    result, outline, title, note, stale = _figure_inputs(session, job_id)
    return Response(figure.render_report_png(result, outline, title=title, footnote=note), media_type="image/png",
                    headers=_stale_headers(stale))


@router.get("/v1/dimensionings/{job_id}/layout.glb", operation_id="get_dimensioning_layout_glb",
            response_class=Response, responses=_image("model/gltf-binary", "Content-Disposition"))
def get_layout_glb(job_id: str, session: SessionDep):
    """The part with one cylinder per cup of the best configuration (binary glTF; nodes ``part``
    and ``cup-<i>``; vertex data in the part's original mm, node scale 0.001 to glTF metres).
    409 while the job has no result or when it found no feasible configuration."""
    job, vertices, faces, cups, diameter, stale = _mesh_inputs(session, job_id)
    return Response(layout.layout_glb(vertices, faces, cups, diameter), media_type="model/gltf-binary",
                    headers={"Content-Disposition": f'attachment; filename="dimensioning-{job.id}-layout.glb"',
                             **_stale_headers(stale)})


@router.get("/v1/dimensionings/{job_id}/layout.stl", operation_id="get_dimensioning_layout_stl",
            response_class=Response, responses=_image("model/stl", "Content-Disposition"))
def get_layout_stl(job_id: str, session: SessionDep):
    """The same layout as one binary STL in the part's original coordinates (mm): the part's faces
    first, then the cups' cylinders. 409 as for ``layout.glb``."""
    job, vertices, faces, cups, diameter, stale = _mesh_inputs(session, job_id)
    return Response(layout.layout_stl(vertices, faces, cups, diameter), media_type="model/stl",
                    headers={"Content-Disposition": f'attachment; filename="dimensioning-{job.id}-layout.stl"',
                             **_stale_headers(stale)})

"""Reports of a finished dimensioning: the figure (SVG, PNG) and the cup layout as a 3D model (GLB, STL).

Each is drawn from the job's current result, on the part and geometry parameters that result
was computed with (its provenance), so a report always shows what the numbers came from."""

from __future__ import annotations

from fastapi import APIRouter, Response

from gripdb.jobs import files
from service.deps import SessionDep
from service.http import binary_content, headers_doc
from service.problems import problem_response

router = APIRouter(tags=["dimensionings"])


def _stale_headers(stale: list[str]) -> dict[str, str]:
    """``Gripdb-Stale: true|false`` on every report and layout: a file saved from a result whose
    data has changed since must say so, as the job's own JSON does."""
    return {"Gripdb-Stale": "true" if stale else "false"}


def _file(drawn: files.JobFile, media_type: str, *, attachment: bool = False) -> Response:
    headers = _stale_headers(drawn.stale)
    if attachment:
        headers["Content-Disposition"] = f'attachment; filename="{drawn.filename}"'
    return Response(drawn.content, media_type=media_type, headers=headers)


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
    return _file(files.report_file(session, job_id, "svg"), "image/svg+xml")


@router.get("/v1/dimensionings/{job_id}/report.png", operation_id="get_dimensioning_report_png",
            response_class=Response, responses=_image("image/png"))
def get_report_png(job_id: str, session: SessionDep):
    """The report figure of ``report.svg`` as PNG."""
    return _file(files.report_file(session, job_id, "png"), "image/png")


@router.get("/v1/dimensionings/{job_id}/layout.glb", operation_id="get_dimensioning_layout_glb",
            response_class=Response, responses=_image("model/gltf-binary", "Content-Disposition"))
def get_layout_glb(job_id: str, session: SessionDep):
    """The part with one cylinder per cup of the best configuration (binary glTF; nodes ``part``
    and ``cup-<i>``; vertex data in the part's original mm, node scale 0.001 to glTF metres).
    409 while the job has no result or when it found no feasible configuration."""
    return _file(files.layout_file(session, job_id, "glb"), "model/gltf-binary", attachment=True)


@router.get("/v1/dimensionings/{job_id}/layout.stl", operation_id="get_dimensioning_layout_stl",
            response_class=Response, responses=_image("model/stl", "Content-Disposition"))
def get_layout_stl(job_id: str, session: SessionDep):
    """The same layout as one binary STL in the part's original coordinates (mm): the part's faces
    first, then the cups' cylinders. 409 as for ``layout.glb``."""
    return _file(files.layout_file(session, job_id, "stl"), "model/stl", attachment=True)

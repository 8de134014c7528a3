"""The configurator page (issue 17): ``GET /`` is ``service/static/index.html`` and
``GET /static/{path}`` the page's modules, style sheet and vendored three.js, all shipped inside
the package (package data) so the page needs nothing from the internet.

Not part of the OpenAPI document (they are not API operations), but routed like every other
operation, so the route policy (open reads, ``service.policy.POLICY``) applies to them too.

No ``ETag`` on these answers: a response with one is never gzip-encoded (``service.compression``),
and three.js is 2 MB raw, 0.4 MB gzipped. ``Last-Modified`` with ``Cache-Control: no-cache`` lets a
browser revalidate (304) instead, so an upgraded package is seen at the next load.
"""

from __future__ import annotations

from email.utils import format_datetime, parsedate_to_datetime
from datetime import datetime, timezone
from pathlib import Path

from fastapi import APIRouter, Request
from fastapi.responses import FileResponse, Response

from gripdb.errors import NotFound

STATIC_DIR = Path(__file__).resolve().parent.parent / "static"

#: media types by suffix (the standard library's table varies with the machine's /etc/mime.types)
MEDIA_TYPES = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8",
               ".mjs": "text/javascript; charset=utf-8", ".css": "text/css; charset=utf-8",
               ".svg": "image/svg+xml", ".png": "image/png", ".json": "application/json", "": "text/plain; charset=utf-8"}

router = APIRouter(include_in_schema=False)


def _file_response(request: Request, path: Path) -> Response:
    modified = datetime.fromtimestamp(int(path.stat().st_mtime), tz=timezone.utc)
    headers = {"Cache-Control": "no-cache", "Last-Modified": format_datetime(modified, usegmt=True),
               "X-Content-Type-Options": "nosniff"}
    since = request.headers.get("If-Modified-Since")
    if since:
        try:
            if parsedate_to_datetime(since) >= modified:
                return Response(status_code=304, headers=headers)
        except (TypeError, ValueError):      # an unparsable date is ignored (RFC 9110 §13.1.3)
            pass
    response = FileResponse(path, media_type=MEDIA_TYPES.get(path.suffix, "application/octet-stream"),
                            headers=headers, stat_result=path.stat())
    del response.headers["etag"]      # Starlette's own, from size and time: see the module's docstring
    return response


@router.get("/")
def configurator_page(request: Request):
    return _file_response(request, STATIC_DIR / "index.html")


@router.get("/static/{file_path:path}")
def configurator_file(request: Request, file_path: str):
    path = (STATIC_DIR / file_path).resolve()
    # inside the static directory only (no "..", no symlink out), and only files
    if not path.is_relative_to(STATIC_DIR) or not path.is_file():
        raise NotFound(f"no file {file_path!r} in the configurator's static files")
    return _file_response(request, path)

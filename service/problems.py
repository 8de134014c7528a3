"""RFC 9457 problem details for every 4xx/5xx the service answers.

One handler per error family. Validation errors are sanitised before they are echoed: a
non-finite number (``NaN``, ``Infinity``, ``1e309``) in the request cannot be serialised as
JSON, which is what turned such input into a 500 with the stock handler (ENGINEERING.md).
"""

from __future__ import annotations

import logging
import math
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from gripdb.errors import GripdbError

PROBLEM_JSON = "application/problem+json"
TYPE_BASE = "https://gripdb.dev/problems/"
log = logging.getLogger("gripdb.service")

PROBLEM_SCHEMA = {
    "content": {
        PROBLEM_JSON: {
            "schema": {
                "type": "object",
                "properties": {
                    "type": {"type": "string"},
                    "title": {"type": "string"},
                    "status": {"type": "integer"},
                    "detail": {"type": "string"},
                    "instance": {"type": "string"},
                    "errors": {"type": "array", "items": {"type": "object"}},
                },
                "required": ["type", "title", "status"],
            }
        }
    }
}


def problem_responses(*codes: int) -> dict[int | str, dict[str, Any]]:
    """``responses=`` entries for a route, so the OpenAPI document declares its problems."""
    return {code: {"description": "Problem", **PROBLEM_SCHEMA} for code in codes}


def problem(status: int, title: str, detail: str, *, slug: str, instance: str | None = None,
            errors: list[dict[str, Any]] | None = None,
            headers: dict[str, str] | None = None) -> JSONResponse:
    body: dict[str, Any] = {"type": TYPE_BASE + slug, "title": title, "status": status, "detail": detail}
    if instance:
        body["instance"] = instance
    if errors:
        body["errors"] = [_json_safe(e) for e in errors]
    return JSONResponse(body, status_code=status, media_type=PROBLEM_JSON, headers=headers)


def _json_safe(value: Any) -> Any:
    """Replace what JSON cannot carry (non-finite floats, bytes, arbitrary objects) by strings."""
    if isinstance(value, float):
        return value if math.isfinite(value) else repr(value)
    if isinstance(value, (str, int, bool)) or value is None:
        return value
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, bytes):
        return f"<{len(value)} bytes>"
    return str(value)


def _field_path(loc: tuple[Any, ...]) -> str:
    parts = [str(p) for p in loc if p not in ("body",)]
    return ".".join(parts) if parts else "body"


def validation_errors(exc_errors: list[dict[str, Any]]) -> list[dict[str, Any]]:
    out = []
    for err in exc_errors:
        entry: dict[str, Any] = {
            "field": _field_path(tuple(err.get("loc", ()))),
            "problem": err.get("msg", "invalid"),
            "code": err.get("type", "invalid"),
        }
        if "input" in err and err.get("type") != "missing":
            entry["value"] = err["input"]
        ctx = err.get("ctx") or {}
        for key in ("gt", "ge", "lt", "le", "max_length", "min_length", "expected"):
            if key in ctx:
                entry["limit"] = {key: ctx[key]}
        out.append(entry)
    return out


def install_problem_handlers(app: FastAPI) -> None:
    @app.exception_handler(GripdbError)
    async def _domain(request: Request, exc: GripdbError) -> JSONResponse:
        return problem(exc.status, exc.title, exc.detail, slug=exc.type_slug,
                       instance=str(request.url.path), errors=exc.errors, headers=exc.headers)

    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, exc: RequestValidationError) -> JSONResponse:
        errors = validation_errors(list(exc.errors()))
        fields = ", ".join(sorted({e["field"] for e in errors}))
        return problem(422, "Request failed validation", f"Invalid request: {fields}",
                       slug="validation", instance=str(request.url.path), errors=errors)

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        title = {404: "Not found", 405: "Method not allowed", 413: "Payload too large"}.get(
            exc.status_code, "HTTP error")
        return problem(exc.status_code, title, str(exc.detail), slug=f"http-{exc.status_code}",
                       instance=str(request.url.path), headers=getattr(exc, "headers", None))

    @app.exception_handler(Exception)
    async def _unexpected(request: Request, exc: Exception) -> JSONResponse:
        from sqlalchemy.exc import DBAPIError, OperationalError

        if isinstance(exc, OperationalError) or (isinstance(exc, DBAPIError) and exc.connection_invalidated):
            return problem(503, "Database unavailable", "The database could not be reached; retry shortly.",
                           slug="database-unavailable", instance=str(request.url.path),
                           headers={"Retry-After": "5"})
        log.exception("unhandled error on %s", request.url.path)
        return problem(500, "Internal error", "An unexpected error occurred; it has been logged.",
                       slug="internal", instance=str(request.url.path))

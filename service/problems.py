"""RFC 9457 problem details for every 4xx/5xx the service answers.

One handler per error family. Validation errors are sanitised before they are echoed: a
non-finite number (``NaN``, ``Infinity``, ``1e309``) in the request cannot be serialised as
JSON, which is what turned such input into a 500 with the stock handler (docs/engineering.md).
"""

from __future__ import annotations

import logging
import math
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel, ConfigDict, Field
from starlette.exceptions import HTTPException as StarletteHTTPException

from gripdb.db import is_lock_timeout
from gripdb.errors import (Busy, Conflict, Forbidden, GripdbError, InvalidInput, NotFound, PayloadTooLarge,
                           PreconditionFailed, PreconditionRequired, Unauthorized, UnsupportedMediaType)
from gripdb.validation import BOUND_KEYS, error_fields, error_limit, problem_in_words

PROBLEM_JSON = "application/problem+json"
TYPE_BASE = "https://gripdb.dev/problems/"
log = logging.getLogger("gripdb.service")



class ProblemError(BaseModel):
    """One thing wrong with a request: which field (a dotted path into the body, ``load.mass_kg``,
    ``cup_counts.2``, or a query, path or header name), the value given, what is wrong with it in
    words, and the limit it broke. Entries may carry more (``code``: pydantic's error type;
    ``stored``: the stored value a 409 compares with)."""

    model_config = ConfigDict(extra="allow")

    field: str
    value: Any = Field(None, description="the value given, as sent (absent when the field is missing)")
    problem: str | None = Field(None, description="what is wrong, in words")
    limit: Any = Field(None, description='the bound broken: an object naming it ({"ge": 0}, {"max_bytes": …}, '
                                         '{"allowed": […]}) or a number')
    code: str | None = Field(None, description="the validator's error type (json_invalid, greater_than_equal, …)")


class Problem(BaseModel):
    """An RFC 9457 problem document: every 4xx and 5xx answer of the service."""

    model_config = ConfigDict(extra="allow")

    type: str = Field(description=f"URI of the problem kind, {TYPE_BASE}<slug>")
    title: str
    status: int
    detail: str = Field(description="what happened, for a person")
    instance: str | None = Field(None, description="the request path")
    errors: list[ProblemError] = Field(default_factory=list, description="one entry per offending field")


#: the problem document's component name, referenced by every error response of the document
PROBLEM_REF = {"$ref": "#/components/schemas/Problem"}
PROBLEM_SCHEMA = {"content": {PROBLEM_JSON: {"schema": PROBLEM_REF}}}
#: headers a problem of some statuses carries (the challenge of a 401, the wait of a 429 or 503)
PROBLEM_HEADERS = {
    401: {"WWW-Authenticate": {"description": "ApiKey (send the key in X-API-Key)", "schema": {"type": "string"}}},
    429: {"Retry-After": {"description": "seconds until a request of this key is accepted again",
                          "schema": {"type": "integer"}}},
    503: {"Retry-After": {"description": "seconds to wait before retrying", "schema": {"type": "integer"}}},
}


#: HTTP status, title and type slug of each domain error class (looked up along the class's MRO,
#: so a subclass inherits its parent's status). The domain raises; only the service knows HTTP.
ERROR_STATUS: dict[type[GripdbError], tuple[int, str, str]] = {
    InvalidInput: (422, "Invalid input", "invalid-input"),
    NotFound: (404, "Not found", "not-found"),
    Conflict: (409, "Conflict", "conflict"),
    PreconditionFailed: (412, "Precondition failed", "precondition-failed"),
    PreconditionRequired: (428, "Precondition required", "precondition-required"),
    Unauthorized: (401, "Unauthorized", "unauthorized"),
    Forbidden: (403, "Forbidden", "forbidden"),
    PayloadTooLarge: (413, "Payload too large", "payload-too-large"),
    UnsupportedMediaType: (415, "Unsupported media type", "unsupported-media-type"),
    Busy: (503, "Busy", "busy"),
    GripdbError: (400, "Bad request", "bad-request"),
}


def error_status(exc: GripdbError) -> tuple[int, str, str]:
    """(status, title, slug) of a domain error: the entry of the nearest class in its MRO."""
    for cls in type(exc).__mro__:
        if cls in ERROR_STATUS:
            return ERROR_STATUS[cls]
    raise TypeError(f"{type(exc).__name__} is not a GripdbError")


def error_headers(exc: GripdbError) -> dict[str, str] | None:
    """Response headers a domain error implies: the challenge of a 401 (RFC 9110 §11.6.1),
    ``Retry-After`` (whole seconds, rounded up) of a transient refusal."""
    headers: dict[str, str] = {}
    if isinstance(exc, Unauthorized):
        headers["WWW-Authenticate"] = "ApiKey"
    if exc.retry_after_s is not None:
        headers["Retry-After"] = str(max(1, math.ceil(exc.retry_after_s)))
    return headers or None


#: The detail of FastAPI's HTTPException for a request body it cannot decode.
BODY_PARSE_ERROR = "There was an error parsing the body"


def allowed_methods(app: FastAPI, scope: dict[str, Any]) -> list[str]:
    """Every method some route of ``app`` serves at the scope's path, sorted."""
    from starlette.routing import Match

    # Asked method by method through the public ``matches`` (included routers are not flat lists
    # of routes in FastAPI ≥ 0.16x): a full match means the path serves that method.
    return sorted(method for method in ("DELETE", "GET", "HEAD", "OPTIONS", "PATCH", "POST", "PUT")
                  if any(route.matches({**scope, "method": method})[0] == Match.FULL
                         for route in app.router.routes))


def problem_openapi(schema: dict[str, Any]) -> dict[str, Any]:
    """The OpenAPI document as the service behaves: every 422 is a problem document (FastAPI
    declares its own ``HTTPValidationError`` JSON, which this service never sends), and every
    problem response refers to the one ``Problem`` component (a client generator made a class of
    each inlined copy: 480 of 582)."""
    for operations in schema.get("paths", {}).values():
        for operation in operations.values():
            responses = operation.get("responses", {})
            if "422" in responses and PROBLEM_JSON not in responses["422"].get("content", {}):
                responses["422"] = {"description": "Problem: the request failed validation", **PROBLEM_SCHEMA}
    components = schema.setdefault("components", {}).setdefault("schemas", {})
    definitions = Problem.model_json_schema(ref_template="#/components/schemas/{model}")
    components.update(definitions.pop("$defs", {}))
    components["Problem"] = definitions
    text = str(schema.get("paths", {}))
    for name in ("HTTPValidationError", "ValidationError"):
        if name in components and f"#/components/schemas/{name}" not in text:
            del components[name]
    return schema


def problem_response(code: int, description: str = "Problem") -> dict[str, Any]:
    """The OpenAPI response of a problem with status ``code``: the ``Problem`` component and the
    headers that status carries."""
    headers = PROBLEM_HEADERS.get(code)
    return {"description": description, **PROBLEM_SCHEMA, **({"headers": headers} if headers else {})}


def problem_responses(*codes: int) -> dict[int | str, dict[str, Any]]:
    """``responses=`` entries for a route, so the OpenAPI document declares its problems."""
    return {code: problem_response(code) for code in codes}


def problem(status: int, title: str, detail: str, *, slug: str, instance: str | None = None,
            errors: list[dict[str, Any]] | None = None,
            headers: dict[str, str] | None = None) -> JSONResponse:
    body: dict[str, Any] = {"type": TYPE_BASE + slug, "title": title, "status": status, "detail": _json_safe(detail)}
    if instance:
        body["instance"] = _json_safe(instance)
    if errors:
        body["errors"] = [_json_safe(e) for e in errors]
    return JSONResponse(body, status_code=status, media_type=PROBLEM_JSON, headers=headers)


def _json_safe(value: Any) -> Any:
    """Replace what JSON cannot carry (non-finite floats, bytes, arbitrary objects) by strings."""
    if isinstance(value, float):
        return value if math.isfinite(value) else repr(value)
    if isinstance(value, str):
        # a lone surrogate ("\ud800" is valid JSON text) cannot be written as UTF-8: echoed back
        # as it is, the 422 itself could not be sent
        try:
            value.encode("utf-8")
        except UnicodeEncodeError:
            return value.encode("utf-8", "backslashreplace").decode("utf-8")
        return value
    if isinstance(value, (int, bool)) or value is None:
        return value
    if isinstance(value, dict):
        return {_json_safe(str(k)): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, bytes):
        return f"<{len(value)} bytes>"
    return str(value)


#: pydantic's tags of union members in an error's location (``ngoi.constrained-float``,
#: ``ngoi.list[constrained-float]``): not fields, so not part of the field path
_UNION_TAGS = frozenset({"float", "int", "str", "bool", "list", "dict", "none"})


def _field_path(loc: tuple[Any, ...]) -> str:
    parts = [str(p) for p in loc if p not in ("body",)
             and not (isinstance(p, str) and (p in _UNION_TAGS or not p.isidentifier()))]
    return ".".join(parts) if parts else "body"


def validation_errors(exc_errors: list[dict[str, Any]]) -> list[dict[str, Any]]:
    out = []
    for err in exc_errors:
        loc = tuple(err.get("loc", ()))
        if err.get("type") == "json_invalid":
            # FastAPI puts the character position where the JSON broke in ``loc``: not a field
            broken: dict[str, Any] = {"field": "body", "problem": err.get("msg", "invalid JSON"), "code": "json_invalid"}
            if loc and isinstance(loc[-1], int):
                broken["position"] = loc[-1]
            out.append(broken)
            continue
        fields = error_fields(err)
        if fields:
            # a cross-field rule (gripdb.validation.cross_field_error): one entry per field it
            # concerns, under the model's location, with that field's value
            given = err.get("input") if isinstance(err.get("input"), dict) else {}
            for name in fields:
                entry = {"field": _field_path((*loc, name)), "problem": err.get("msg", "invalid"),
                         "code": err.get("type", "invalid")}
                if name in given:
                    entry["value"] = given[name]
                out.append(entry)
            continue
        entry: dict[str, Any] = {
            "field": _field_path(loc),
            "problem": problem_in_words(err),
            "code": err.get("type", "invalid"),
        }
        if "input" in err and err.get("type") != "missing":
            entry["value"] = err["input"]
        limit = error_limit(err, BOUND_KEYS + ("expected",))
        if limit:
            entry["limit"] = limit
        out.append(entry)
    # a value failing every member of a union (nGOI as a number or a list) gave one entry per
    # member; with the tags dropped they name the same field: keep the first (the scalar's)
    seen: set[str] = set()
    return [e for e in out if e["field"] == "body" or not (e["field"] in seen or seen.add(e["field"]))]


def errors_in_words(errors: list[dict[str, Any]]) -> str:
    """The detail of a validation problem: each field with what is allowed, in words
    (``load.safety_factor must be at least 1; cup_counts.0 must be at least 1``)."""
    return "; ".join(f"{e['field']} {e.get('problem') or 'is invalid'}" for e in errors) or "body is invalid"


def install_problem_handlers(app: FastAPI) -> None:
    @app.exception_handler(GripdbError)
    async def _domain(request: Request, exc: GripdbError) -> JSONResponse:
        status, title, slug = error_status(exc)
        return problem(status, title, exc.detail, slug=slug, instance=str(request.url.path), errors=exc.errors,
                       headers=error_headers(exc))

    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, exc: RequestValidationError) -> JSONResponse:
        errors = validation_errors(list(exc.errors()))
        return problem(422, "Request failed validation", "Invalid request: " + errors_in_words(errors),
                       slug="validation", instance=str(request.url.path), errors=errors)

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        if exc.status_code == 400:
            # Only the framework raises a bare 400: a body it cannot decode (JSON that is not
            # UTF-8, a multipart body without boundary or cut short). The same 422 as any other
            # body that does not parse (``abc``), naming the body.
            if exc.detail == BODY_PARSE_ERROR:
                what, code = "not decodable as JSON (UTF-8)", "json_invalid"
            else:
                what, code = str(exc.detail), "body_invalid"
            return problem(422, "Request failed validation", f"Invalid request: body ({what})",
                           slug="validation", instance=str(request.url.path),
                           errors=[{"field": "body", "problem": what, "code": code}])
        title = {404: "Not found", 405: "Method not allowed", 413: "Payload too large"}.get(
            exc.status_code, "HTTP error")
        headers = dict(getattr(exc, "headers", None) or {})
        if exc.status_code == 405:
            # Starlette names only the methods of the one route it matched; RFC 9110 §15.5.6
            # wants every method the resource supports.
            headers["Allow"] = ", ".join(allowed_methods(request.app, request.scope))
        return problem(exc.status_code, title, str(exc.detail), slug=f"http-{exc.status_code}",
                       instance=str(request.url.path), headers=headers or None)

    @app.exception_handler(Exception)
    async def _unexpected(request: Request, exc: Exception) -> JSONResponse:
        from sqlalchemy.exc import DataError, DBAPIError, OperationalError

        if isinstance(exc, DataError):
            # a value the database refuses (a text it cannot store, a number out of its range):
            # the request's fault, whichever check should have caught it first
            refusal = str(exc.orig).strip().splitlines()[0] if str(exc.orig).strip() else type(exc.orig).__name__
            return problem(422, "Invalid input", f"the database refused a value of the request: {refusal}",
                           slug="invalid-input", instance=str(request.url.path),
                           errors=[{"field": "request", "problem": refusal}])
        if isinstance(exc, OperationalError) and is_lock_timeout(exc):
            return problem(503, "Busy", "another write holds the data; retry shortly.", slug="busy",
                           instance=str(request.url.path), headers={"Retry-After": "5"})
        if isinstance(exc, OperationalError) or (isinstance(exc, DBAPIError) and exc.connection_invalidated):
            return problem(503, "Database unavailable", "The database could not be reached; retry shortly.",
                           slug="database-unavailable", instance=str(request.url.path),
                           headers={"Retry-After": "5"})
        log.exception("unhandled error on %s", request.url.path)
        return problem(500, "Internal error", "An unexpected error occurred; it has been logged.",
                       slug="internal", instance=str(request.url.path))


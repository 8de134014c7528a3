"""Small HTTP helpers shared by the routers: ETags, If-Match, content negotiation."""

from __future__ import annotations

import re

from fastapi import Request

from gripdb.errors import PreconditionFailed, PreconditionRequired

_ETAG = re.compile(r'^(?:W/)?"v(\d+)"$')


def if_match_required_openapi(schema: dict) -> dict:
    """Declare If-Match required in the OpenAPI document, as the service behaves: every
    operation taking it writes an existing row and answers 428 without it. The route takes it
    as optional only so that its absence is that 428 (RFC 6585) and not a validation 422; a
    generated client that read "optional" built calls that could only fail."""
    for operations in schema.get("paths", {}).values():
        for operation in operations.values():
            for param in operation.get("parameters", []) if isinstance(operation, dict) else []:
                if param.get("in") == "header" and param.get("name", "").lower() == "if-match":
                    param["required"] = True
                    param["schema"] = {"type": "string", "title": "If-Match"}
    return schema


def etag(version: int) -> str:
    return f'"v{version}"'


def expected_version(if_match: str | None, current_version: int) -> int:
    """The version the writer says it read. A write on an existing row without If-Match is a
    428; an If-Match naming another version (or unparsable) is a 412; ``*`` matches any."""
    if if_match is None:
        raise PreconditionRequired(
            'this write changes an existing row: send If-Match with the ETag you read (e.g. If-Match: "v3")',
            errors=[{"field": "If-Match", "problem": "missing"}])
    tags = [t.strip() for t in if_match.split(",") if t.strip()]
    if "*" in tags:
        return current_version
    versions = []
    for tag in tags:
        m = _ETAG.match(tag)
        if m:
            versions.append(int(m.group(1)))
    if current_version in versions:
        return current_version
    raise PreconditionFailed(
        f"If-Match {if_match} does not match the current version {etag(current_version)}; re-read and retry",
        errors=[{"field": "If-Match", "value": if_match, "problem": f"current ETag is {etag(current_version)}"}])


def media_type(header: str) -> str:
    """The media type of a Content-Type value, lower-cased (RFC 9110 §8.3.1: type and subtype
    are case-insensitive): ``Text/CSV; charset=UTF-8`` → ``text/csv``."""
    return header.split(";", 1)[0].strip().lower()


def media_charset(header: str) -> str | None:
    """The ``charset`` parameter of a Content-Type value, lower-cased, or None."""
    for param in header.split(";")[1:]:
        name, _, value = param.partition("=")
        if name.strip().lower() == "charset":
            return value.strip().strip('"').lower()
    return None


def wants_csv(request: Request, format_: str | None) -> bool:
    if format_ is not None:
        return format_ == "csv"
    accepted = {media_type(item) for item in request.headers.get("accept", "").split(",")}
    return "text/csv" in accepted and "application/json" not in accepted

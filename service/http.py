"""Small HTTP helpers shared by the routers: ETags, If-Match, content negotiation, and how the
OpenAPI document declares response headers and binary bodies."""

from __future__ import annotations

import re
from typing import Any

from fastapi import Request

from gripdb.errors import PreconditionFailed, PreconditionRequired

#: one element of an entity-tag list: optional weakness, the opaque tag, then a comma or the end
_ENTITY_TAG = re.compile(r'[\s,]*(W/)?"([\x21\x23-\x7e\x80-\xff]*)"\s*(?:,\s*|$)')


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


#: every response header the service sends, as the OpenAPI document declares it (one place; the
#: routes name the ones they send with :func:`headers_doc`)
RESPONSE_HEADERS: dict[str, dict[str, Any]] = {
    "ETag": {"description": 'the version read, e.g. "v3" (a strong validator: send it back in If-Match to write). '
                            "A response with an ETag is never gzip-encoded, so the tag names one representation",
             "schema": {"type": "string"}},
    "Location": {"description": "the created or queued resource", "schema": {"type": "string"}},
    "Gripdb-Stale": {"description": "true when data the result was computed from changed since (see the job's "
                                    "stale_reasons)", "schema": {"type": "string", "enum": ["true", "false"]}},
    "X-Total-Count": {"description": "rows in the CSV export (with text/csv)", "schema": {"type": "integer"}},
    "Retry-After": {"description": "seconds to wait before asking again", "schema": {"type": "integer"}},
    "Content-Disposition": {"description": 'attachment; filename="…" (the file name to save it under)',
                            "schema": {"type": "string"}},
}


def headers_doc(*names: str, when: str | None = None) -> dict[str, Any]:
    """The ``headers`` of an OpenAPI response: the named :data:`RESPONSE_HEADERS`; ``when`` says
    in words when they are sent, if not always."""
    out = {}
    for name in names:
        doc = dict(RESPONSE_HEADERS[name])
        if when:
            doc["description"] = f"{doc['description']} ({when})"
        out[name] = doc
    return {"headers": out}


#: the schema of a body that is a file, not JSON: client generators read ``format: binary`` as
#: bytes (and a body without a schema as nothing at all)
BINARY = {"type": "string", "format": "binary"}


def binary_content(*media_types: str) -> dict[str, Any]:
    """The ``content`` of an OpenAPI response or request body that is a file of ``media_types``."""
    return {"content": {m: {"schema": dict(BINARY)} for m in media_types}}


def etag(version: int) -> str:
    return f'"v{version}"'


def _entity_tags(field: str) -> list[tuple[bool, str]] | None:
    """The (weak, opaque-tag) pairs of an If-Match list (RFC 9110 §8.8.3: ``W/"v3", "v4"``), or
    None when the field is not such a list."""
    tags, position = [], 0
    while position < len(field):
        m = _ENTITY_TAG.match(field, position)
        if m is None:
            return None
        tags.append((m.group(1) is not None, m.group(2)))
        position = m.end()
    return tags


def expected_version(if_match: str | None, current_version: int) -> int:
    """The version the writer says it read. A write on an existing row without If-Match is a
    428; an If-Match that does not match the current ETag is a 412. Matching is RFC 9110's
    strong comparison (§13.1.1): the opaque tags are equal character for character and neither
    is weak, so ``W/"v3"`` and ``"v03"`` do not match ``"v3"``; ``*`` alone matches the row
    (it exists); a field that is neither ``*`` nor a list of entity tags matches nothing."""
    check_if_match(if_match, etag(current_version))
    return current_version


def check_if_match(if_match: str | None, current: str, resource: str = "an existing row",
                   example: str = '"v3"') -> None:
    """Refuse a write whose If-Match does not match the current ETag ``current`` (``"v3"``, an
    ejector curve's ``"c…"``), by the rules of :func:`expected_version`: 428 without one, 412
    when it does not match. ``resource`` and ``example`` word the 428."""
    if if_match is None:
        raise PreconditionRequired(
            f"this write changes {resource}: send If-Match with the ETag you read (e.g. If-Match: {example})",
            errors=[{"field": "If-Match", "problem": "missing"}])
    if if_match.strip() == "*":
        return
    tags = _entity_tags(if_match.strip())
    if tags is None:
        problem = f'not "*" nor a list of entity tags such as {current}'
    elif any(not weak and f'"{opaque}"' == current for weak, opaque in tags):
        return
    elif any(weak and f'"{opaque}"' == current for weak, opaque in tags):
        problem = f"a weak ETag never matches If-Match (RFC 9110 §13.1.1); send {current}"
    else:
        problem = f"current ETag is {current}"
    raise PreconditionFailed(
        f"If-Match {if_match} does not match the current version {current}; re-read and retry",
        errors=[{"field": "If-Match", "value": if_match, "problem": problem}])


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

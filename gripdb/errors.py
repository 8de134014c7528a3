"""The domain's exception root. Each error carries its HTTP status; the service renders it
as an RFC 9457 problem body (``service/problems.py``), the CLI as a message.

``errors`` is a list of ``{"field": ..., "value": ..., "limit"/"problem": ...}`` entries so a
client can point at the offending input.
"""

from __future__ import annotations

from typing import Any


class GripdbError(Exception):
    status: int = 400
    title: str = "Bad request"
    type_slug: str = "bad-request"

    def __init__(self, detail: str, *, errors: list[dict[str, Any]] | None = None,
                 headers: dict[str, str] | None = None) -> None:
        super().__init__(detail)
        self.detail = detail
        self.errors = errors or []
        self.headers = headers or {}


class InvalidInput(GripdbError):
    """Input that is well-formed but physically or logically impossible (422)."""
    status, title, type_slug = 422, "Invalid input", "invalid-input"


class NotFound(GripdbError):
    status, title, type_slug = 404, "Not found", "not-found"


class Conflict(GripdbError):
    status, title, type_slug = 409, "Conflict", "conflict"


class PreconditionFailed(GripdbError):
    status, title, type_slug = 412, "Precondition failed", "precondition-failed"


class PreconditionRequired(GripdbError):
    status, title, type_slug = 428, "Precondition required", "precondition-required"


class Unauthorized(GripdbError):
    status, title, type_slug = 401, "Unauthorized", "unauthorized"


class Forbidden(GripdbError):
    status, title, type_slug = 403, "Forbidden", "forbidden"


class PayloadTooLarge(GripdbError):
    status, title, type_slug = 413, "Payload too large", "payload-too-large"


class UnsupportedMediaType(GripdbError):
    status, title, type_slug = 415, "Unsupported media type", "unsupported-media-type"


class ServiceUnavailable(GripdbError):
    status, title, type_slug = 503, "Service unavailable", "service-unavailable"

"""The exception root of gripdb and the errors the numeric core raises.

They carry what a caller needs to point at the offending input and nothing about the transport:
``errors`` is a list of ``{"field", "value", "problem", "limit"}`` entries naming the argument (the
API's field names). Whoever presents them decides how: the service maps each class to an HTTP
status and an RFC 9457 problem document (``service/problems.py``), the CLI prints one line.
"""

from __future__ import annotations

from typing import Any


class GripdbError(Exception):
    """Root of every error gripdb raises on purpose.

    detail : one sentence for a person;  errors : the entries naming fields, values and limits;
    retry_after_s : for a transient refusal (busy, rate limited), when trying again makes sense.
    """

    def __init__(self, detail: str, *, errors: list[dict[str, Any]] | None = None,
                 retry_after_s: float | None = None) -> None:
        super().__init__(detail)
        self.detail = detail
        self.errors: list[dict[str, Any]] = errors or []
        self.retry_after_s = retry_after_s


class InvalidInput(GripdbError):
    """Input that is well-formed but physically or logically impossible."""


class PayloadTooLarge(GripdbError):
    """Input too big to process within the stated limit (a mesh of too many triangles)."""


class UnsupportedMediaType(GripdbError):
    """Input in a format the computation cannot read (a file type, a missing reader)."""

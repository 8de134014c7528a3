"""Reading pydantic validation errors the same way wherever they are rendered (the HTTP
problem bodies in ``service.problems``, the CSV import's row errors), and the errors of
cross-field rules in request and row models, naming the fields they concern.

A ``ValueError`` raised in a pydantic model validator has no location of its own, so the
problem body named ``body`` ("give exactly one of gripper_ids or diameters_mm", field ``body``)
and a CSV error the column ``(row)``. :func:`cross_field_error` carries the field names in the
error's context; ``service.problems.validation_errors`` and the CSV import turn them into one
entry per field.
"""

from __future__ import annotations

from typing import Any

from pydantic_core import PydanticCustomError

#: the bounds a pydantic error reports in its ``ctx``
BOUND_KEYS = ("gt", "ge", "lt", "le", "max_length", "min_length")


def cross_field_error(message: str, *fields: str) -> PydanticCustomError:
    """Raise this from a model validator: ``message`` as the problem, ``fields`` (the one to
    change first) as the fields, relative to the model's own location."""
    # the message is the template: braces in it would be read as placeholders
    return PydanticCustomError("cross_field", message.replace("{", "(").replace("}", ")"), {"fields": list(fields)})


def error_limit(err: dict[str, Any], keys: tuple[str, ...] = BOUND_KEYS) -> dict[str, Any] | None:
    """The bound a pydantic error (an entry of ``ValidationError.errors()``) was broken against,
    as an error body's ``limit`` (``{"ge": 0}``), or None."""
    ctx = err.get("ctx") or {}
    found = {k: ctx[k] for k in keys if k in ctx}
    return found or None


def error_fields(err: dict[str, Any]) -> list[str]:
    """The fields a :func:`cross_field_error` names ([] for any other error)."""
    return list((err.get("ctx") or {}).get("fields") or [])

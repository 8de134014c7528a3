"""Errors of cross-field rules in request and row models, naming the fields they concern.

A ``ValueError`` raised in a pydantic model validator has no location of its own, so the
problem body named ``body`` ("give exactly one of gripper_ids or diameters_mm", field ``body``)
and a CSV error the column ``(row)``. :func:`cross_field_error` carries the field names in the
error's context; ``service.problems.validation_errors`` and the CSV import turn them into one
entry per field.
"""

from __future__ import annotations

from pydantic_core import PydanticCustomError


def cross_field_error(message: str, *fields: str) -> PydanticCustomError:
    """Raise this from a model validator: ``message`` as the problem, ``fields`` (the one to
    change first) as the fields, relative to the model's own location."""
    # the message is the template: braces in it would be read as placeholders
    return PydanticCustomError("cross_field", message.replace("{", "(").replace("}", ")"), {"fields": list(fields)})

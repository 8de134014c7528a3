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


#: what a string pattern of a model allows, in words (:func:`worded_pattern`): a person reads a
#: message, not a regular expression
PATTERN_WORDS: dict[str, str] = {}


def worded_pattern(regex: str, words: str) -> str:
    """``regex``, registered with what it allows in ``words`` (used in ``Field(pattern=...)``;
    :func:`problem_in_words` says the words when a value does not match)."""
    PATTERN_WORDS[regex] = words
    return regex


def _number(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def _length_unit(ctx: dict[str, Any], key: str) -> str:
    count = ctx.get(key)
    what = "character" if str(ctx.get("field_type", "")).lower() == "string" else "item"
    return f"{count} {what}{'' if count == 1 else 's'}"


def problem_in_words(err: dict[str, Any]) -> str:
    """What a pydantic error (an entry of ``ValidationError.errors()``) says is allowed, in words
    ("must be at least 1", "must be one of 'I', 'II' or 'III'"); the message of a rule of ours
    (:func:`cross_field_error`, a ``ValueError`` of a validator) as it is."""
    kind = err.get("type", "")
    ctx = err.get("ctx") or {}
    bounds = {"greater_than_equal": ("ge", "must be at least"), "greater_than": ("gt", "must be greater than"),
              "less_than_equal": ("le", "must be at most"), "less_than": ("lt", "must be below")}
    if kind in bounds:
        key, words = bounds[kind]
        return f"{words} {_number(ctx.get(key))}"
    if kind == "string_too_short" and ctx.get("min_length") == 1:
        return "must not be empty"
    if kind in ("too_short", "string_too_short"):
        return f"needs at least {_length_unit(ctx, 'min_length')}"
    if kind in ("too_long", "string_too_long"):
        return f"may have at most {_length_unit(ctx, 'max_length')}"
    if kind == "string_pattern_mismatch":
        words = PATTERN_WORDS.get(str(ctx.get("pattern")))
        return f"must be {words}" if words else "is not in the allowed form"
    if kind in ("literal_error", "enum"):
        return f"must be one of {ctx.get('expected')}"
    if kind == "missing":
        return "is required"
    if kind == "extra_forbidden":
        return "is not a field here (misspelt, or belongs elsewhere)"
    if kind == "finite_number":
        return "must be a finite number (not NaN or infinity)"
    if kind in ("float_type", "float_parsing"):
        return "must be a number (not text, not true/false)"
    if kind in ("int_type", "int_parsing", "int_from_float"):
        return "must be a whole number (not text, not true/false)"
    if kind in ("bool_type", "bool_parsing"):
        return "must be true or false"
    if kind in ("string_type",):
        return "must be a text"
    if kind in ("list_type",):
        return "must be a list"
    if kind in ("model_type", "dict_type", "model_attributes_type"):
        return "must be an object"
    if kind == "none_required":
        return "must be left out (or null)"
    message = str(err.get("msg", "invalid"))
    # a ValueError of a validator of ours: pydantic prefixes it
    return message.removeprefix("Value error, ")

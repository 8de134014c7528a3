"""The domain's errors: the core's (:mod:`gripdb.core.errors`) and those of stored data and
access. None carries a transport status; ``service/problems.py`` maps each class to one.
"""

from __future__ import annotations

from gripdb.core.errors import GripdbError, InvalidInput, PayloadTooLarge, UnsupportedMediaType

__all__ = ["GripdbError", "InvalidInput", "PayloadTooLarge", "UnsupportedMediaType", "NotFound", "Conflict",
           "PreconditionFailed", "PreconditionRequired", "Busy", "Unauthorized", "Forbidden", "invalid"]


class NotFound(GripdbError):
    """A stored row, part or job that does not exist."""


class Conflict(GripdbError):
    """A write that contradicts what is stored (a duplicate key, a rename under a kept id)."""


class PreconditionFailed(GripdbError):
    """A write based on a version of the row that is no longer the stored one."""


class PreconditionRequired(GripdbError):
    """A write to an existing row that does not say which version it is based on."""


class Busy(GripdbError):
    """A write that has to wait for another (a bulk import holds the data set's lock): try again
    after ``retry_after_s``."""


class Unauthorized(GripdbError):
    """An operation that needs a key, asked without one."""


class Forbidden(GripdbError):
    """A key that is not valid."""


def invalid(field: str, detail: str, **entry: object) -> InvalidInput:
    """An :class:`InvalidInput` with one error entry for ``field``: ``entry`` gives its value,
    problem and limit (the detail is the problem when none is given)."""
    return InvalidInput(detail, errors=[{"field": field, **(entry or {"problem": detail})}])

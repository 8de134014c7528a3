"""Shared request/response base classes.

Inputs are strict (no ``true`` for a float, no ``"1.5"``), reject unknown fields and reject
non-finite numbers. Outputs are checked for finiteness too: an overflow must not serialise as
``null`` behind the client's back.
"""

from __future__ import annotations

from typing import Annotated, Generic, TypeVar

from fastapi import Path, Query
from pydantic import BaseModel, ConfigDict

from gripdb.parameters import DB_INT_MAX, StrictInput

__all__ = ["Offset", "Output", "Page", "RowIdPath", "StrictInput"]

#: a row id in a path; beyond the database integer range is a 422, not an overflow
RowIdPath = Annotated[int, Path(ge=1, le=DB_INT_MAX)]
Offset = Annotated[int, Query(ge=0, le=DB_INT_MAX)]


class Output(BaseModel):
    model_config = ConfigDict(allow_inf_nan=False, from_attributes=True)


Item = TypeVar("Item")


class Page(Output, Generic[Item]):
    """One page of a listing: its items, how many there are in all, and the page's bounds.
    Subclassed per item type (``class PartPage(Page[PartOut])``) so each listing has a plain
    schema name."""

    items: list[Item]
    total: int
    limit: int
    offset: int

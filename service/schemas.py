"""Shared request/response base classes.

Inputs are strict (no ``true`` for a float, no ``"1.5"``), reject unknown fields and reject
non-finite numbers. Outputs are checked for finiteness too: an overflow must not serialise as
``null`` behind the client's back.
"""

from __future__ import annotations

from typing import Annotated, Any, Generic, TypeVar

from fastapi import Path, Query
from pydantic import BaseModel, ConfigDict, GetCoreSchemaHandler, GetJsonSchemaHandler
from pydantic.json_schema import JsonSchemaValue
from pydantic_core import core_schema

from gripdb.parameters import DB_INT_MAX, StrictInput

__all__ = ["Document", "Offset", "Output", "Page", "RowIdPath", "StrictInput", "documented_as"]

#: a row id in a path; beyond the database integer range is a 422, not an overflow
RowIdPath = Annotated[int, Path(ge=1, le=DB_INT_MAX)]
Offset = Annotated[int, Query(ge=0, le=DB_INT_MAX)]


class Output(BaseModel):
    model_config = ConfigDict(allow_inf_nan=False, from_attributes=True)


class Document(Output):
    """A response document that passes on fields it does not declare (``extra="allow"``): a
    result stored by another version of the computation, or a field the computation gained before
    its model here did, reaches the client as it was stored instead of failing the response.
    A client generator reads them as ``additional_properties``; the tests check that an example
    job sends no field its models do not declare."""

    model_config = ConfigDict(extra="allow")


class _DocumentedAs:
    """Validated as a JSON object, documented as ``model`` (see :func:`documented_as`)."""

    def __init__(self, model: type[BaseModel]) -> None:
        self.model = model

    def __get_pydantic_core_schema__(self, source: Any, handler: GetCoreSchemaHandler) -> core_schema.CoreSchema:
        return core_schema.dict_schema(core_schema.str_schema(), core_schema.any_schema())

    def __get_pydantic_json_schema__(self, schema: core_schema.CoreSchema,
                                     handler: GetJsonSchemaHandler) -> JsonSchemaValue:
        return handler(self.model.__pydantic_core_schema__)


def documented_as(model: type[BaseModel]) -> Any:
    """An annotation for a stored JSON object (``dict``) that the OpenAPI document declares as
    ``model``: the request a job was created with is stored as it was accepted, and validating it
    again under today's rules on every read could refuse an old job's own answer (a floor raised
    since). Documented as ``model``'s component, the one the request body declares."""
    return Annotated[dict[str, Any], _DocumentedAs(model)]


Item = TypeVar("Item")


class Page(Output, Generic[Item]):
    """One page of a listing: its items, how many there are in all, and the page's bounds.
    Subclassed per item type (``class PartPage(Page[PartOut])``) so each listing has a plain
    schema name."""

    items: list[Item]
    total: int
    limit: int
    offset: int

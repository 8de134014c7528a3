"""One home for request parameters (gripdb/parameters.py): two inputs of the same name and meaning
have the same bounds and default in every operation, read from the OpenAPI document that clients
are generated from."""

from __future__ import annotations

from collections import defaultdict
from typing import Any

import pytest

BOUNDS = ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum")

#: Names that mean different things in different operations, and why their bounds differ.
DIFFERENT_MEANINGS = {
    # cups counted by a calculator (≤ 1000) or placed by the genetic algorithm (≤ 24, its cost
    # grows with n²) — gripdb.parameters.MAX_CUPS and MAX_PLACED_CUPS
    "cup_count": "counted or placed",
    # segmentation: how many variants to show (default 1, the paper's cut); placement: how many
    # to try (default 4)
    "variants": "shown or tried",
    # a list's items are compared through their own names; these are row ids and page bounds of
    # the data tables, which belong to the tables (limit = page size of a listing)
    "limit": "page sizes of different listings",
}


def _numeric(schema: dict[str, Any]) -> dict[str, Any] | None:
    """The numeric part of a property schema (through ``anyOf [X, null]``), or None."""
    if schema.get("type") in ("number", "integer"):
        return schema
    for option in schema.get("anyOf", []):
        if option.get("type") in ("number", "integer"):
            return option
    return None


def _inputs(document: dict[str, Any]) -> dict[str, list[tuple[str, dict[str, Any], Any]]]:
    """name → [(where, bounds, default)] of every numeric input that declares a bound: properties
    of the component schemas and query parameters of the operations."""
    found: dict[str, list[tuple[str, dict[str, Any], Any]]] = defaultdict(list)

    def add(name: str, where: str, schema: dict[str, Any], default: Any) -> None:
        numeric = _numeric(schema)
        if numeric is None:
            return
        bounds = {k: numeric[k] for k in BOUNDS if k in numeric}
        if bounds:
            found[name].append((where, bounds, default))

    for model, schema in document["components"]["schemas"].items():
        for name, prop in schema.get("properties", {}).items():
            add(name, model, prop, prop.get("default", "(required)" if name in schema.get("required", []) else None))
    for path, operations in document["paths"].items():
        for method, operation in operations.items():
            for parameter in operation.get("parameters", []):
                if parameter.get("in") == "query":
                    add(parameter["name"], f"{method.upper()} {path}", parameter.get("schema", {}),
                        parameter.get("schema", {}).get("default"))
    return found


@pytest.fixture(scope="module")
def document():
    from service.app import create_app
    from gripdb.settings import Settings

    return create_app(Settings(database_url="sqlite://", api_keys="k" * 16)).openapi()


def test_one_name_one_set_of_bounds(document):
    disagreements = []
    for name, uses in sorted(_inputs(document).items()):
        if name in DIFFERENT_MEANINGS:
            continue
        distinct = {tuple(sorted(bounds.items())) for _, bounds, _ in uses}
        if len(distinct) > 1:
            disagreements.append(f"{name}: " + "; ".join(f"{where} {bounds}" for where, bounds, _ in uses))
    assert disagreements == []


def test_one_name_one_default(document):
    disagreements = []
    for name, uses in sorted(_inputs(document).items()):
        if name in DIFFERENT_MEANINGS:
            continue
        # a field required in one operation and defaulted in another (a load's mass: the part's
        # own by default in a job) is no disagreement; two different defaults are
        defaults = {repr(d) for _, _, d in uses if d not in (None, "(required)")}
        if len(defaults) > 1:
            disagreements.append(f"{name}: " + "; ".join(f"{where} default {d!r}" for where, _, d in uses))
    assert disagreements == []


def test_the_check_finds_a_disagreement():
    # two schemas naming one parameter with other bounds, as the hose was (0 in the calculators,
    # 0.5 mm in the jobs): found
    document = {"paths": {}, "components": {"schemas": {
        "A": {"properties": {"hose_inner_diameter_mm": {"type": "number", "minimum": 0.0}}},
        "B": {"properties": {"hose_inner_diameter_mm": {"anyOf": [{"type": "number", "minimum": 0.5},
                                                                  {"type": "null"}]}}}}}}
    uses = _inputs(document)["hose_inner_diameter_mm"]
    assert len({tuple(sorted(b.items())) for _, b, _ in uses}) == 2


def test_the_hose_floor_is_the_same_everywhere(document):
    # the README promises ≥ 0.5 mm for every operation (the calculators allowed 0)
    uses = _inputs(document)["hose_inner_diameter_mm"] + _inputs(document)["inner_diameter_mm"]
    assert uses and all(bounds.get("minimum") == 0.5 for _, bounds, _ in uses)

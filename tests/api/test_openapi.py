"""The OpenAPI document as a client generator reads it: every schema under one plain, unique
name. Two request models of one class name in different modules came out as
``gripdb__jobs__schemas__LoadSpec`` / ``service__calculation_schemas__LoadSpec`` with one title,
and openapi-python-client then dropped the models and the grid endpoint that used them."""

from __future__ import annotations

import re


def test_schema_names_and_titles_are_plain_and_unique(client):
    spec = client.get("/openapi.json").json()
    schemas = spec["components"]["schemas"]
    assert [name for name in schemas if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", name) or "__" in name] == []
    titles = [schema.get("title", name) for name, schema in schemas.items()]
    assert sorted(t for t in titles if titles.count(t) > 1) == []
    # the models that collided, each under its own name, and the endpoints using them still declared
    for name in ("LoadSpec", "CalculatorLoad", "GridPressureRange", "PressureRange", "GridReference", "ReferenceSpec"):
        assert name in schemas
    grid = spec["paths"]["/v1/calculations/grid"]["post"]["requestBody"]["content"]["application/json"]["schema"]
    assert grid["$ref"] == "#/components/schemas/GridRequest"

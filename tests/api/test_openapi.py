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


def test_if_match_is_declared_required_on_every_write_to_an_existing_row(client):
    # It was declared optional (anyOf string/null), so a generated client let callers leave it
    # out, and every such call was a 428.
    spec = client.get("/openapi.json").json()
    seen = []
    for path, operations in spec["paths"].items():
        for method, operation in operations.items():
            for param in operation.get("parameters", []):
                if param["in"] == "header" and param["name"] == "If-Match":
                    seen.append((method, path))
                    assert param["required"] is True and param["schema"]["type"] == "string", (method, path)
                    assert "428" in operation["responses"] and "412" in operation["responses"], (method, path)
    assert {m for m, _ in seen} == {"put", "patch", "delete"}
    # three writes × six tables, and the PUT of an ejector's whole curve
    assert ("delete", "/v1/grippers/{row_id}") in seen and len(seen) == 3 * 6 + 1
    assert ("put", "/v1/ejectors/{row_id}/curve") in seen
    # and the service still answers its absence with the 428 the document declares
    gripper = client.get("/v1/grippers").json()["items"][0]
    from tests.conftest import WRITE

    resp = client.patch(f"/v1/grippers/{gripper['id']}", json={"notes": "x"}, headers=WRITE)
    assert resp.status_code == 428 and resp.headers["content-type"].startswith("application/problem+json")

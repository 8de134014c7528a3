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


def _operations(spec):
    return [(method, path, op) for path, ops in spec["paths"].items() for method, op in ops.items()]


def _schemas_in(node):
    """Every JSON-schema object nested in ``node`` (components, parameters, bodies)."""
    if isinstance(node, dict):
        yield node
        for value in node.values():
            yield from _schemas_in(value)
    elif isinstance(node, list):
        for value in node:
            yield from _schemas_in(value)


def test_every_json_answer_is_a_named_model(client):
    # a bare object ({"type": "object"}, additionalProperties) became a dict in a generated client
    spec = client.get("/openapi.json").json()
    for method, path, op in _operations(spec):
        for code, response in op["responses"].items():
            schema = response.get("content", {}).get("application/json", {}).get("schema")
            if schema is None:
                continue
            named = schema.get("$ref") or schema.get("items", {}).get("$ref")
            assert named and named.startswith("#/components/schemas/"), (method, path, code, schema)
    schemas = spec["components"]["schemas"]
    job = schemas["JobOut"]["properties"]
    assert job["result"]["anyOf"][0] == {"$ref": "#/components/schemas/JobResult"}
    assert job["request"]["$ref"] == "#/components/schemas/DimensioningRequest"
    assert job["progress"] == {"$ref": "#/components/schemas/JobProgress"}
    result = schemas["JobResult"]["properties"]
    assert result["configurations"]["items"] == {"$ref": "#/components/schemas/ConfigurationResult"}
    assert schemas["ConfigurationResult"]["properties"]["placement"] == {"$ref": "#/components/schemas/Placement"}
    assert schemas["Provenance"]["properties"]["geometry_parameters"] == {
        "$ref": "#/components/schemas/GeometryParameters"}
    # the models the lead extends with new fields take them without breaking (extra fields allowed)
    for name in ("JobResult", "ConfigurationResult", "ChosenConfiguration", "Provenance", "Savings"):
        assert schemas[name].get("additionalProperties") is True, name


def test_every_problem_response_refers_to_the_one_problem_component(client):
    spec = client.get("/openapi.json").json()
    seen = 0
    for method, path, op in _operations(spec):
        for code, response in op["responses"].items():
            if int(code) >= 400:
                assert response["content"] == {"application/problem+json": {
                    "schema": {"$ref": "#/components/schemas/Problem"}}}, (method, path, code)
                seen += 1
    assert seen > 300
    problem = spec["components"]["schemas"]["Problem"]
    assert set(problem["required"]) == {"type", "title", "status", "detail"}
    assert problem["properties"]["errors"]["items"] == {"$ref": "#/components/schemas/ProblemError"}
    error = spec["components"]["schemas"]["ProblemError"]
    assert {"field", "value", "problem", "limit"} <= set(error["properties"]) and error["required"] == ["field"]
    # the statuses that carry a header declare it
    create = spec["paths"]["/v1/dimensionings"]["post"]["responses"]
    assert set(create["401"]["headers"]) == {"WWW-Authenticate"} and set(create["429"]["headers"]) == {"Retry-After"}
    assert set(spec["paths"]["/readyz"]["get"]["responses"]["503"]["headers"]) == {"Retry-After"}


BINARY = {"type": "string", "format": "binary"}


def test_files_are_declared_as_files_not_json(client):
    spec = client.get("/openapi.json").json()
    files = {"/v1/parts/{part_id}/preview.png": "image/png", "/v1/parts/{part_id}/preview.svg": "image/svg+xml",
             "/v1/dimensionings/{job_id}/report.png": "image/png",
             "/v1/dimensionings/{job_id}/report.svg": "image/svg+xml",
             "/v1/dimensionings/{job_id}/layout.glb": "model/gltf-binary",
             "/v1/dimensionings/{job_id}/layout.stl": "model/stl"}
    for path, media in files.items():
        assert spec["paths"][path]["get"]["responses"]["200"]["content"] == {media: {"schema": BINARY}}, path
    tables = ("grippers", "surface-classes", "holding-factors", "leakage-rates", "ejectors", "ejector-curve-points")
    for table in tables:
        listing = spec["paths"][f"/v1/{table}"]["get"]["responses"]["200"]["content"]
        assert listing["text/csv"] == {"schema": BINARY}
        assert listing["application/json"]["schema"] == {"$ref": f"#/components/schemas/{listing_model(table)}Page"}
        body = spec["paths"][f"/v1/{table}:import"]["post"]["requestBody"]
        assert body == {"required": True, "content": {"text/csv": {"schema": BINARY}}}, table
    events = spec["paths"]["/v1/dimensionings/{job_id}/events"]["get"]["responses"]["200"]["content"]
    assert list(events) == ["text/event-stream"]


def listing_model(table: str) -> str:
    return "".join(part.capitalize() for part in table.split("-")).rstrip("s").replace("Classe", "Class") + "Out"


def test_the_headers_the_service_sends_are_declared(client):
    spec = client.get("/openapi.json").json()

    def headers(method, path, code):
        return set(spec["paths"][path][method]["responses"][code].get("headers", {}))

    assert headers("post", "/v1/dimensionings", "202") == {"Location", "Retry-After"}
    assert headers("get", "/v1/dimensionings/{job_id}", "200") == {"Retry-After"}
    assert headers("get", "/v1/dimensionings/{job_id}/report.png", "200") == {"Gripdb-Stale"}
    assert headers("get", "/v1/dimensionings/{job_id}/report.png", "409") == {"Retry-After"}
    assert headers("get", "/v1/dimensionings/{job_id}/layout.glb", "200") == {"Gripdb-Stale", "Content-Disposition"}
    assert headers("post", "/v1/recalculations", "202") == {"Location"}
    assert headers("post", "/v1/parts", "201") == headers("post", "/v1/parts", "200") == {"Location"}
    assert headers("get", "/v1/grippers", "200") == {"X-Total-Count", "Content-Disposition"}
    assert headers("post", "/v1/grippers", "201") == {"ETag", "Location"}
    for method in ("get", "put", "patch"):
        assert headers(method, "/v1/grippers/{row_id}", "200") == {"ETag"}
    assert headers("get", "/v1/ejectors/{row_id}/curve", "200") == headers("put", "/v1/ejectors/{row_id}/curve",
                                                                            "200") == {"ETag"}


def test_no_nullable_inline_enum_and_every_date_typed(client):
    # anyOf [{enum: …}, {type: null}] (and a nullable inline object) became a ``…Type0`` class per
    # field in a generated client; a named enum ($ref), an optional non-nullable enum or a const does not
    spec = client.get("/openapi.json").json()
    for schema in _schemas_in(spec):
        members = schema.get("anyOf", [])
        if {"type": "null"} in members:
            assert not [m for m in members if "enum" in m], schema
            assert not [m for m in members if m.get("type") == "object"], schema
        for name, prop in schema.get("properties", {}).items() if isinstance(schema.get("properties"), dict) else ():
            if name.endswith("_at") and isinstance(prop, dict):
                assert "date-time" in str(prop), (name, prop)
    assert spec["components"]["schemas"]["JobOut"]["properties"]["created_at"] == {
        "type": "string", "format": "date-time", "title": "Created At"}
    security = spec["components"]["securitySchemes"]
    assert security == {"APIKeyHeader": {"type": "apiKey", "in": "header", "name": "X-API-Key",
                                         "description": security["APIKeyHeader"]["description"]}}

"""Every write route answers malformed bodies with a 4xx problem, never a 500 (docs/engineering.md:
non-finite numbers and wrong types were the 500s seen with these versions)."""

from __future__ import annotations

import re

from tests.conftest import WRITE

BODIES = ['{}', '[]', '"text"', 'null', '{"cup_count": NaN}', '{"cup_count": 1e309}', '{"x": Infinity}',
          '{"cup_count": true, "diameter_mm": "40"}', '{"' + "k" * 5000 + '": 1}', '{{{', '']


def _concrete(path: str) -> str:
    return re.sub(r"\{[^}]+\}", "1", path)


def test_write_routes_answer_junk_with_4xx_problems(client):
    spec = client.get("/openapi.json").json()
    checked = 0
    for path, ops in spec["paths"].items():
        for method in ("post", "put", "patch"):
            if method not in ops:
                continue
            for body in BODIES:
                resp = client.request(method.upper(), _concrete(path), content=body,
                                      headers=WRITE | {"Content-Type": "application/json"})
                if body == "{}" and resp.status_code < 300:
                    continue  # an empty object is a valid request where every field has a default
                assert 400 <= resp.status_code < 500, (method, path, body[:40], resp.status_code, resp.text[:200])
                assert resp.headers["content-type"].startswith("application/problem+json"), (method, path)
                checked += 1
    assert checked > 100


def test_lone_surrogates_and_broken_multipart_are_422s_naming_what_was_wrong(client):
    # "\ud800" is valid JSON text but no UTF-8 string: echoing it in the 422 made the problem
    # document itself fail (500). A multipart body without boundary was an undocumented 400.
    for path, raw in [("/v1/calculations/air-consumption", '{"x": "\\ud800"}'),
                      ("/v1/surface-classes", '{"name": "\\ud800"}'),
                      ("/v1/surface-classes", '{"\\ud800": 1, "name": "ok"}'),
                      ("/v1/grippers", '{"name": {"\\ud800": 1}, "diameter_mm": 30, "internal_volume_cm3": 1}')]:
        resp = client.post(path, content=raw, headers=WRITE | {"Content-Type": "application/json"})
        assert resp.status_code == 422, (path, raw, resp.status_code, resp.text[:200])
        body = resp.json()
        assert body["errors"] and "\\ud800" in resp.text, resp.text        # shown escaped, not lost
    for content_type, raw, field in [("multipart/form-data", b"", "body"),               # no boundary
                                     ("multipart/form-data; boundary=xyz", b"--xyz\r\ngarbage", "file")]:
        resp = client.post("/v1/parts", content=raw, headers=WRITE | {"Content-Type": content_type})
        assert resp.status_code == 422, (content_type, resp.status_code, resp.text[:200])
        assert resp.headers["content-type"].startswith("application/problem+json")
        assert resp.json()["errors"][0]["field"] == field
    assert client.get("/v1/surface-classes").json()["total"] == 6


def test_read_routes_answer_bad_query_values_with_4xx(client):
    for url in ["/v1/grippers?limit=-1", "/v1/grippers?diameter_mm=nan", "/v1/grippers?diameter_mm=abc",
                "/v1/parts/abc", "/v1/parts/1/geometry?diameter_mm=inf", "/v1/dimensionings?status=bogus",
                "/v1/dimensionings/not-a-job", "/v1/ejectors?format=xml"]:
        resp = client.get(url)
        assert 400 <= resp.status_code < 500, (url, resp.status_code, resp.text[:200])


def test_out_of_range_integers_and_malformed_csv(client):
    huge = 2706347155481307994128384
    assert client.get(f"/v1/grippers/{huge}/versions").status_code == 422
    assert client.get("/v1/ejectors", params={"offset": 18738493241747801494307995648}).status_code == 422
    assert client.get("/v1/holding-factors", params={"gripper_id": 2**40}).status_code == 422
    resp = client.post("/v1/holding-factors", json={"surface_class": "plane", "ngoi": 0.9, "gripper_id": 2**65},
                       headers=WRITE)
    assert resp.status_code == 422 and resp.json()["errors"][0]["field"] == "gripper_id"
    resp = client.post("/v1/leakage-rates:import", content=b"9.\xc2\x85\r\xc3\x98f*u]",
                       headers=WRITE | {"Content-Type": "text/csv"})
    assert resp.status_code == 422 and resp.headers["content-type"].startswith("application/problem+json")

"""The access policy (service/policy.py) against the OpenAPI document and the running app: every
operation has a declared policy, every write and compute operation declares and enforces the
X-API-Key, and compute requests are limited per key (rate and concurrency, 429 + Retry-After).

Issue 18: every geometry GET with new parameters, segmentation and placements ran without a key
and without a limit (11 GETs made the database 418 MB; four parallel placements saturated both
cores)."""

from __future__ import annotations

import threading

import pytest
from fastapi.testclient import TestClient

from gripdb.settings import Settings
from service.policy import POLICY, routed_operations, unlisted_routes
from tests.api.test_parts_api import upload
from tests.conftest import API_KEY, WRITE
from tests.meshes import plate, stl_bytes

PROBLEM = "application/problem+json"
COMPUTE_KEY = "compute-key-" + "fedcba9876543210"
#: the only operations that are not GET but need no key: the scalar calculators (one operating
#: point each, nothing stored)
OPEN_POSTS = {("post", "/v1/calculations/air-consumption"), ("post", "/v1/calculations/holding-force")}
GEOMETRY_READS = {("get", "/v1/parts/{part_id}/geometry"), ("get", "/v1/parts/{part_id}/preview.svg"),
                  ("get", "/v1/parts/{part_id}/preview.png")}


def operations(client) -> list[tuple[str, str, dict]]:
    spec = client.app.openapi()
    return [(method, path, op) for path, ops in spec["paths"].items() for method, op in ops.items()]


def test_every_operation_has_a_policy_entry(client):
    ops = operations(client)
    assert len(ops) > 50
    missing = sorted((m.upper(), p) for m, p, _ in ops if (m.upper(), p) not in POLICY)
    assert missing == [], f"operations without an entry in service.policy.POLICY: {missing}"
    assert unlisted_routes(client.app) == []        # routes left out of the document, too
    # and the table names no operation that does not exist (a renamed path would keep a stale entry);
    # the configurator page's routes are routed but not in the document (they are not API operations)
    # the configurator page's two routes are routed but not in the document (not API operations)
    page = {("GET", "/"), ("GET", "/static/{file_path}")}      # service/routers/page.py, open reads
    assert routed_operations(client.app) - {(m.upper(), p) for m, p, _ in ops} == page
    assert all(POLICY[route].key == "none" for route in page)
    assert sorted(set(POLICY) - {(m.upper(), p) for m, p, _ in ops} - page) == []


def test_a_route_missing_from_the_policy_is_found(settings, engine, session_factory):
    """unlisted_routes walks included routers (FastAPI 0.168 nests them in app.routes): a new
    router's operation without an entry is named."""
    from fastapi import APIRouter

    from service.app import create_app

    app = create_app(settings, engine=engine)
    router = APIRouter(prefix="/v1/unlisted")
    router.add_api_route("/thing", lambda: None, methods=["GET"])
    app.include_router(router)
    assert unlisted_routes(app) == [("GET", "/v1/unlisted/thing")]
    assert ("GET", "/v1/unlisted/thing") in routed_operations(app)


def test_the_openapi_document_declares_the_key_on_every_write_and_compute_operation(client):
    spec = client.app.openapi()
    scheme = spec["components"]["securitySchemes"]["APIKeyHeader"]
    assert scheme["type"] == "apiKey" and scheme["in"] == "header" and scheme["name"] == "X-API-Key"
    keyed, open_ = [], []
    for method, path, op in operations(client):
        security = op.get("security")
        if (method, path) in GEOMETRY_READS:
            # open with the stored parameters, a key with new ones: either
            assert security == [{}, {"APIKeyHeader": []}], (method, path)
        elif method != "get" and (method, path) not in OPEN_POSTS:
            # every write and every compute operation: the rule read from the method, not the table
            assert security == [{"APIKeyHeader": []}], (method, path)
            assert {"401", "403"} <= set(op["responses"]), (method, path)
            keyed.append((method, path))
        else:
            assert security is None, (method, path)
            open_.append((method, path))
    assert ("post", "/v1/parts/{part_id}/placements") in keyed and ("post", "/v1/calculations/grid") in keyed
    assert ("post", "/v1/parts/{part_id}/segmentation") in keyed and ("delete", "/v1/grippers/{row_id}") in keyed
    assert ("get", "/v1/parts") in open_
    for path in ("/v1/parts/{part_id}/placements", "/v1/calculations/grid", "/v1/dimensionings"):
        assert "429" in spec["paths"][path]["post"]["responses"]
        assert "Retry-After" in spec["paths"][path]["post"]["responses"]["429"]["headers"]


def _url(path: str) -> str:
    return path.replace("{", "").replace("}", "").replace("part_id", "1").replace("row_id", "1") \
        .replace("job_id", "1").replace("recalculation_id", "1")


def test_every_keyed_operation_answers_401_without_a_key_and_403_with_a_wrong_one(client):
    checked = 0
    for method, path, op in operations(client):
        if op.get("security") != [{"APIKeyHeader": []}]:
            continue
        url = _url(path)
        resp = client.request(method.upper(), url)
        assert resp.status_code == 401, (method, path, resp.text)
        assert resp.headers["content-type"].startswith(PROBLEM) and resp.headers["WWW-Authenticate"] == "ApiKey"
        assert resp.json()["errors"] == [{"field": "X-API-Key", "problem": "missing"}]
        wrong = client.request(method.upper(), url, headers={"X-API-Key": API_KEY + "x"})
        assert wrong.status_code == 403, (method, path, wrong.text)
        checked += 1
    assert checked == len([k for k, v in POLICY.items() if v.key != "none"])


def test_geometry_reads_are_open_with_stored_parameters_and_need_a_key_with_new_ones(client):
    part = upload(client, stl_bytes(plate())).json()["id"]
    for suffix in ("geometry", "preview.svg", "preview.png"):
        url = f"/v1/parts/{part}/{suffix}"
        assert client.get(url, params={"diameter_mm": 40}).status_code == 200
        for name, value in (("pitch_mm", 3.0), ("grip_side", "-z"), ("edge_margin_mm", 4),
                            ("tilt_limit_deg", 20), ("tolerance_zone_mm", 1)):
            resp = client.get(url, params={name: value})
            assert resp.status_code == 401, (suffix, name, resp.text)
        assert client.get(url, params={"pitch_mm": 3.0}, headers=WRITE).status_code == 200


@pytest.fixture
def limited_client(request, engine, session_factory, tmp_path):
    """An app with the limits the test asks for (``@pytest.mark.parametrize`` of rate/concurrency
    through ``request.param``) and a compute key besides the write key."""
    rate, concurrency = request.param
    settings = Settings(data_dir=tmp_path / "data", api_keys=API_KEY, compute_keys=COMPUTE_KEY,
                        database_url="sqlite://", dask_processes=False, dask_workers=2,
                        compute_rate_per_min=rate, compute_concurrency=concurrency)
    from service.app import create_app

    with TestClient(create_app(settings, engine=engine), raise_server_exceptions=False) as c:
        yield c


@pytest.mark.parametrize("limited_client", [(30, 1)], indirect=True)
def test_a_compute_key_computes_but_cannot_write(limited_client):
    client = limited_client
    part = upload(client, stl_bytes(plate())).json()["id"]
    compute = {"X-API-Key": COMPUTE_KEY}
    resp = client.post(f"/v1/parts/{part}/segmentation", json={"cup_count": 3}, headers=compute)
    assert resp.status_code == 200, resp.text
    assert client.get(f"/v1/parts/{part}/geometry", params={"pitch_mm": 3.0}, headers=compute).status_code == 200
    for method, url in (("DELETE", f"/v1/parts/{part}"), ("POST", "/v1/dimensionings"), ("POST", "/v1/grippers")):
        resp = client.request(method, url, headers=compute)
        assert resp.status_code == 403, (url, resp.text)
        assert resp.json()["errors"][0]["problem"] == "a compute key cannot write"


class FakeClock:
    def __init__(self) -> None:
        self.now_s = 1000.0

    def __call__(self) -> float:
        return self.now_s


@pytest.mark.parametrize("limited_client", [(3, 5)], indirect=True)
def test_more_compute_requests_than_the_rate_are_429_with_retry_after(limited_client):
    client = limited_client
    clock = client.app.state.compute_limiter.clock = FakeClock()
    part = upload(client, stl_bytes(plate())).json()["id"]
    url, body = f"/v1/parts/{part}/segmentation", {"cup_count": 3}
    # 3 a minute: a full bucket holds 3 requests, the 4th finds it empty
    for _ in range(3):
        assert client.post(url, json=body, headers=WRITE).status_code == 200
    refused = client.post(url, json=body, headers=WRITE)
    assert refused.status_code == 429 and refused.headers["content-type"].startswith(PROBLEM)
    # one token comes back every 60 / 3 = 20 s
    assert refused.headers["Retry-After"] == "20"
    error = refused.json()["errors"][0]
    assert error == {"field": "X-API-Key", "problem": "rate limit", "retry_after_s": 20,
                     "limit": {"requests_per_minute": 3}}
    assert "GRIPDB_COMPUTE_RATE_PER_MIN" in refused.json()["detail"]
    # another key has its own bucket; reads are not counted
    assert client.post(url, json=body, headers={"X-API-Key": COMPUTE_KEY}).status_code == 200
    assert client.get(f"/v1/parts/{part}", headers=WRITE).status_code == 200
    clock.now_s += 15.0            # 0.75 of a token: still refused, 5 s to go
    again = client.post(url, json=body, headers=WRITE)
    assert again.status_code == 429 and again.headers["Retry-After"] == "5"
    clock.now_s += 5.0
    assert client.post(url, json=body, headers=WRITE).status_code == 200


@pytest.mark.parametrize("limited_client", [(1000, 2)], indirect=True)
def test_one_compute_request_more_than_the_concurrency_is_429(limited_client, monkeypatch):
    from gripdb.parts import geometry as part_geometry

    client = limited_client
    part = upload(client, stl_bytes(plate())).json()["id"]
    real = part_geometry.analysed
    entered, release = threading.Semaphore(0), threading.Event()

    def held(session, part_, params):
        entered.release()
        assert release.wait(30)
        return real(session, part_, params)

    monkeypatch.setattr(part_geometry, "analysed", held)
    url, body = f"/v1/parts/{part}/segmentation", {"cup_count": 3}
    results: list[int] = []

    def call(headers):
        results.append(client.post(url, json=body, headers=headers).status_code)

    running = [threading.Thread(target=call, args=(WRITE,)) for _ in range(2)]
    for t in running:
        t.start()
    for _ in range(2):               # both hold their slot inside the handler
        assert entered.acquire(timeout=30)
    refused = client.post(url, json=body, headers=WRITE)
    assert refused.status_code == 429, refused.text
    assert refused.headers["Retry-After"] == "1"
    error = refused.json()["errors"][0]
    assert error == {"field": "X-API-Key", "problem": "concurrency limit", "value": 3,
                     "limit": {"concurrent_requests": 2}}
    # the limit is the key's: another key still gets in while this one is full
    other = threading.Thread(target=call, args=({"X-API-Key": COMPUTE_KEY},))
    other.start()
    assert entered.acquire(timeout=30)
    release.set()
    for t in (*running, other):
        t.join(60)
    assert sorted(results) == [200, 200, 200]
    # slots are given back, also by a request that failed
    assert client.post(url, json={"cup_count": 0}, headers=WRITE).status_code == 422
    assert client.post(url, json=body, headers=WRITE).status_code == 200
    assert client.app.state.compute_limiter._states[API_KEY].running == 0


@pytest.mark.parametrize("limited_client", [(2, 5)], indirect=True)
def test_keyless_geometry_reads_share_one_limit(limited_client):
    client = limited_client
    clock = client.app.state.compute_limiter.clock = FakeClock()
    part = upload(client, stl_bytes(plate())).json()["id"]
    url = f"/v1/parts/{part}/preview.svg"
    assert [client.get(url).status_code for _ in range(3)] == [200, 200, 429]
    # a key's reads are its own; a wrong key on an open read is the keyless caller
    assert client.get(url, headers=WRITE).status_code == 200
    assert client.get(url, headers={"X-API-Key": "not-a-key-at-all-0000"}).status_code == 429
    clock.now_s += 30.0             # 2 a minute: one token per 30 s
    assert client.get(url).status_code == 200

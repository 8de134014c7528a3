"""Progress a front end can follow (issue 16): the job's stages, its server-sent-event stream,
and Retry-After while it runs."""

from __future__ import annotations

import json

import pytest

from gripdb.models.jobs import JobStage
from tests.api.test_dimensionings_api import job_body, wait_done
from tests.api.test_parts_api import upload
from tests.conftest import WRITE
from tests.meshes import plate, stl_bytes

#: the stages in the order a job passes through them
ORDER = [JobStage.GEOMETRY, JobStage.PLACEMENT, JobStage.GRID, JobStage.REPORT]


def read_events(client, job_id: str, headers: dict | None = None) -> tuple[dict, list[dict]]:
    """(response headers, events) of the job's stream, read to its end: each event's fields (id,
    event, retry) and its parsed data, as an EventSource would (lines ``field: value``, a blank
    line ends an event, ``:`` starts a comment)."""
    events, current = [], {}
    with client.stream("GET", f"/v1/dimensionings/{job_id}/events", headers=headers or {}) as resp:
        assert resp.status_code == 200, resp.read()
        for line in resp.iter_lines():
            if line == "":
                if current:
                    events.append(current)
                current = {}
            elif not line.startswith(":"):
                field, _, value = line.partition(": ")
                current[field] = json.loads(value) if field == "data" else value
        return dict(resp.headers), events


@pytest.fixture
def plate_part(client):
    return upload(client, stl_bytes(plate()), roughness_rz_um=2.0, mass_kg=3.0).json()["id"]


@pytest.fixture
def faster_events(monkeypatch):
    from service.routers import dimensionings

    monkeypatch.setattr(dimensionings, "EVENT_POLL_S", 0.02)


def test_the_event_stream_follows_a_job_to_its_end(client, plate_part, faster_events):
    job_id = client.post("/v1/dimensionings", json=job_body(plate_part), headers=WRITE).json()["id"]
    headers, events = read_events(client, job_id, {"Accept-Encoding": "gzip"})
    assert headers["content-type"].startswith("text/event-stream")
    assert "content-encoding" not in headers          # a stream is never buffered for gzip
    assert [e["event"] for e in events] == ["progress"] * (len(events) - 1) + ["end"]
    assert [int(e["id"]) for e in events] == list(range(1, len(events) + 1))
    assert events[0]["retry"] == "2000" and all("retry" not in e for e in events[1:])
    data = [e["data"] for e in events]
    # every event a change, in the job's order: status, stage, configurations placed
    progress = data[:-1]
    assert all(a != b for a, b in zip(progress, progress[1:]))
    statuses = ["queued", "running", "succeeded"]
    assert [statuses.index(d["status"]) for d in data] == sorted(statuses.index(d["status"]) for d in data)
    stages = [ORDER.index(d["stage"]) for d in data if d["stage"] is not None]
    assert stages == sorted(stages)
    assert [d["done"] for d in data] == sorted(d["done"] for d in data)
    end = data[-1]
    assert end == {"status": "succeeded", "stage": "report", "done": 5, "total": 5, "message": "succeeded",
                   "error": None}
    for d in data:
        if d["stage"] == "placement" and d["status"] == "running":
            assert d["message"] == f"placement {d['done']} of {d['total']}"
    # the stream saw the placements go by (five configurations of seconds each, read every 20 ms)
    assert any(d["stage"] == "placement" for d in data)
    # each event as the OpenAPI document declares it (an object of event, id, retry and data, the
    # data a JobEvent): declared as a bare string, every event broke its schema (found by fuzzing)
    declared = client.get("/openapi.json").json()
    event_schema = declared["paths"]["/v1/dimensionings/{job_id}/events"]["get"]["responses"]["200"]["content"][
        "text/event-stream"]["schema"]
    assert event_schema["properties"]["data"]["contentSchema"] == {"$ref": "#/components/schemas/JobEvent"}
    job_event = declared["components"]["schemas"]["JobEvent"]
    for e in events:
        assert set(event_schema["required"]) <= set(e) <= set(event_schema["properties"]), e
        assert e["event"] in event_schema["properties"]["event"]["enum"]
        assert set(job_event["required"]) <= set(e["data"]) <= set(job_event["properties"]), e
    # a finished job's stream is its state at once, then the end
    _, again = read_events(client, job_id)
    assert [(e["event"], e["data"]) for e in again] == [("progress", end), ("end", end)]


def test_the_engine_records_the_stages_in_order(client, plate_part, monkeypatch):
    from gripdb.jobs import service

    recorded: list[str] = []
    mark = service.mark

    def recording(session, job, **fields):
        if "progress_stage" in fields:
            recorded.append(fields["progress_stage"])
        return mark(session, job, **fields)

    monkeypatch.setattr(service, "mark", recording)
    job = wait_done(client, client.post("/v1/dimensionings", json=job_body(plate_part, cup_counts=[3]),
                                        headers=WRITE).json()["id"])
    assert job["status"] == "succeeded"
    assert recorded == ORDER
    assert job["progress"] == {"done": 3, "total": 3, "stage": "report"}


def test_a_failed_job_ends_the_stream_with_its_error_and_stage(client, plate_part, monkeypatch, faster_events):
    from gripdb.jobs import compute

    def broken(_geometry, spec):
        raise RuntimeError(f"placement exploded for n = {spec['cup_count']}")

    monkeypatch.setattr(compute, "place_configuration", broken)
    job_id = client.post("/v1/dimensionings", json=job_body(plate_part, cup_counts=[3], diameters_mm=[40.0]),
                         headers=WRITE).json()["id"]
    _, events = read_events(client, job_id)
    end = events[-1]
    assert end["event"] == "end" and end["data"]["status"] == "failed"
    assert end["data"]["stage"] == "placement"          # where it stopped
    assert "placement exploded for n = 3" in end["data"]["error"] and end["data"]["message"].startswith("failed: ")


def test_an_unknown_job_has_no_stream(client):
    resp = client.get("/v1/dimensionings/no-such-job/events")
    assert resp.status_code == 404 and resp.headers["content-type"] == "application/problem+json"
    assert resp.json()["errors"][0] == {"field": "id", "value": "no-such-job"}


def test_retry_after_on_the_202_and_while_the_job_runs(client, plate_part):
    resp = client.post("/v1/dimensionings", json=job_body(plate_part), headers=WRITE)
    assert resp.status_code == 202 and resp.headers["Retry-After"] == "2"
    job_id = resp.json()["id"]
    # five placements of seconds each: the first read comes while the job is still to be computed
    running = client.get(f"/v1/dimensionings/{job_id}")
    assert running.json()["status"] in ("queued", "running") and running.headers["Retry-After"] == "2"
    assert client.get(f"/v1/dimensionings/{job_id}/report.png").headers["Retry-After"] == "2"
    wait_done(client, job_id)
    done = client.get(f"/v1/dimensionings/{job_id}")
    assert done.json()["status"] == "succeeded" and "retry-after" not in done.headers
    # a finished job's 202 (its Idempotency-Key again) has nothing to wait for
    again = client.post("/v1/dimensionings", json=job_body(plate_part), headers={**WRITE, "Idempotency-Key": "k1"})
    wait_done(client, again.json()["id"])
    repeat = client.post("/v1/dimensionings", json=job_body(plate_part), headers={**WRITE, "Idempotency-Key": "k1"})
    assert repeat.status_code == 202 and repeat.json()["status"] == "succeeded" and "retry-after" not in repeat.headers

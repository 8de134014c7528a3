"""GET /v1/dimensionings pages, filters and sorts in SQL: only the page's jobs are loaded."""

from __future__ import annotations

import datetime as dt

import pytest
from sqlalchemy import event

from gripdb.jobs import service as job_service
from gripdb.models import Dimensioning, DimensioningResult, Part
from gripdb.provenance import code_version

N_JOBS = 120
BASE = dt.datetime(2026, 12, 1, tzinfo=dt.timezone.utc)


def _plan():
    """Each job's (id, part, status, created_at, stale): None without a result. Jobs 40–43 share one
    created_at (the id breaks the tie)."""
    plan = []
    for i in range(N_JOBS):
        status = ("succeeded", "failed", "queued")[i % 3]
        stale = None if status != "succeeded" else (i % 2 == 1)
        created = BASE + dt.timedelta(seconds=40 if 40 <= i <= 43 else i)
        plan.append((f"job-{i:04d}", "A" if i % 4 < 2 else "B", status, created, stale))
    return plan


@pytest.fixture
def jobs(client, session_factory):
    """The plan stored directly (after the app started: nothing resumes these queued jobs)."""
    with session_factory() as session, session.begin():
        parts = {}
        for name in ("A", "B"):
            part = Part(name=name, sha256=name * 64, file_type="stl", units="mm", size_bytes=1, face_count=1,
                        vertex_count=3, grip_side="auto", summary={})
            session.add(part)
            session.flush()
            parts[name] = part.id
        for job_id, part, status, created, stale in _plan():
            session.add(Dimensioning(id=job_id, part_id=parts[part], status=status, request={"part_id": parts[part]},
                                     request_sha256="0" * 64, revision=1, created_at=created))
            if stale is not None:
                session.flush()
                session.add(DimensioningResult(dimensioning_id=job_id, revision=1, result={},
                                               provenance={"code_version": "0.0.0+old" if stale else code_version(),
                                                           "data_versions": {}, "parameters": {}}))
    return parts


@pytest.fixture
def loaded_jobs():
    """Counts the Dimensioning rows the ORM builds while a request runs."""
    count = []

    def on_load(target, context):
        count.append(target.id)

    event.listen(Dimensioning, "load", on_load)
    yield count
    event.remove(Dimensioning, "load", on_load)


def _expected(part=None, status=None, stale=None, newest_first=False, parts=None):
    rows = [r for r in _plan() if (part is None or parts[r[1]] == part) and (status is None or r[2] == status)
            and (stale is None or bool(r[4]) == stale)]
    rows.sort(key=lambda r: (r[3], r[0]), reverse=newest_first)
    return [r[0] for r in rows]


def _page(client, **params):
    resp = client.get("/v1/dimensionings", params=params)
    assert resp.status_code == 200, resp.text
    return resp.json()


def test_a_page_loads_only_its_own_jobs(client, jobs, loaded_jobs):
    page = _page(client, limit=5, offset=30)
    assert page["total"] == N_JOBS and (page["limit"], page["offset"]) == (5, 30)
    assert [j["id"] for j in page["items"]] == _expected()[30:35]
    assert len(loaded_jobs) == 5             # the whole table was loaded to slice a page of it


def test_filters_count_in_sql(client, jobs, loaded_jobs):
    page = _page(client, part_id=jobs["B"], status="succeeded", limit=4)
    expected = _expected(part=jobs["B"], status="succeeded", parts=jobs)
    assert page["total"] == len(expected) == 20
    assert [j["id"] for j in page["items"]] == expected[:4]
    assert len(loaded_jobs) == 4


def test_newest_first_and_every_page_once(client, jobs, loaded_jobs):
    seen = []
    for offset in range(0, N_JOBS, 25):
        page = _page(client, sort="-created_at", limit=25, offset=offset)
        assert page["total"] == N_JOBS
        seen += [j["id"] for j in page["items"]]
    assert seen == _expected(newest_first=True)
    assert seen[0] == "job-0119" and seen[-1] == "job-0000"
    assert seen.index("job-0043") < seen.index("job-0040")     # equal created_at: by id, descending
    assert len(loaded_jobs) == N_JOBS


@pytest.mark.parametrize("sort", ["created_at", "-created_at"])
@pytest.mark.parametrize("stale", [True, False])
def test_stale_filter_pages_without_loading_other_jobs(client, jobs, loaded_jobs, monkeypatch, sort, stale):
    # batches of 7 ids: the keyset scan crosses batch boundaries, one of them inside the tie at 40
    monkeypatch.setattr(job_service, "STALE_SCAN_BATCH", 7)
    expected = _expected(stale=stale, newest_first=sort.startswith("-"))
    # succeeded jobs are every third; half of them stale: 20 stale, 100 not (no result counts as not)
    assert len(expected) == (20 if stale else 100)
    got = []
    for offset in range(0, len(expected) + 6, 6):
        page = _page(client, stale=str(stale).lower(), sort=sort, limit=6, offset=offset)
        assert page["total"] == len(expected)
        assert all(j["stale"] is (True if stale else j["stale"]) for j in page["items"])
        got += [j["id"] for j in page["items"]]
    assert got == expected
    assert len(loaded_jobs) == len(expected)    # each job built once, on its own page


def test_stale_jobs_carry_their_reasons(client, jobs):
    page = _page(client, stale="true", limit=1)
    (job,) = page["items"]
    assert job["id"] == "job-0003" and job["stale"] is True     # succeeded: i % 3 == 0; stale: i odd
    assert job["stale_reasons"] == [f"code version 0.0.0+old → {code_version()}"]
    fresh = _page(client, stale="false", status="succeeded", limit=1)["items"][0]
    assert fresh["id"] == "job-0000" and fresh["stale"] is False and fresh["stale_reasons"] == []


def test_an_unknown_sort_is_a_422(client):
    resp = client.get("/v1/dimensionings", params={"sort": "status"})
    assert resp.status_code == 422
    assert resp.json()["errors"][0]["field"].endswith("sort")

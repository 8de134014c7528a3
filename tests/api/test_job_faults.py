"""Faults of the job engine with real Dask worker processes: a killed worker, a restarted API."""

from __future__ import annotations

import os
import signal
import time

import pytest
from fastapi.testclient import TestClient

from gripdb.db import make_engine
from service.app import create_app
from tests.api.test_dimensionings_api import job_body, upload, wait_done
from tests.conftest import WRITE
from tests.meshes import plate, stl_bytes


@pytest.fixture
def process_settings(settings):
    return settings.model_copy(update={"dask_processes": True, "dask_workers": 2})


def test_worker_killed_mid_job_still_succeeds(process_settings, engine, session_factory):
    with TestClient(create_app(process_settings, engine=engine)) as client:
        part = upload(client, stl_bytes(plate()), roughness_rz_um=2.0, mass_kg=3.0).json()["id"]
        body = job_body(part, cup_counts=[3, 4, 5, 6], diameters_mm=[30.0, 40.0],
                        ga={"population": 60, "generations": 200, "stall_generations": 200})
        job_id = client.post("/v1/dimensionings", json=body, headers=WRITE).json()["id"]
        job_engine = client.app.state.job_engine
        # generous: two worker processes importing numpy, scipy and trimesh on a loaded 2-core
        # machine took over a minute once (a full-suite run at 2.3× its usual time)
        deadline = time.monotonic() + 240
        while job_engine.cluster is None or len(job_engine.cluster.scheduler_info.get("workers", {})) < 2:
            assert time.monotonic() < deadline, "the cluster did not start"
            time.sleep(0.1)
        # wait until the job is running, then kill a worker process outright
        while (status := client.get(f"/v1/dimensionings/{job_id}").json()["status"]) != "running":
            assert status == "queued", f"the job went {status} before a worker could be killed"
            assert time.monotonic() < deadline, "the job did not start"
            time.sleep(0.05)
        pids = [nanny.pid for nanny in job_engine.cluster.workers.values()]
        os.kill(pids[0], signal.SIGKILL)
        job = wait_done(client, job_id, timeout_s=300)
        assert job["status"] == "succeeded", job["error"]
        assert job["progress"]["done"] == job["progress"]["total"] == 9
        assert job["result"]["best"] is not None


def test_api_restart_resumes_unfinished_job(process_settings, database_url, session_factory):
    engine = make_engine(database_url)
    with TestClient(create_app(process_settings, engine=engine)) as client:
        part = upload(client, stl_bytes(plate()), roughness_rz_um=2.0, mass_kg=3.0).json()["id"]
        body = job_body(part, cup_counts=[3, 4, 5], diameters_mm=[30.0, 40.0],
                        ga={"population": 60, "generations": 200, "stall_generations": 200})
        job_id = client.post("/v1/dimensionings", json=body, headers=WRITE).json()["id"]
    # the API stopped with the job unfinished; its state is in the database
    engine.dispose()
    engine = make_engine(database_url)
    with TestClient(create_app(process_settings, engine=engine)) as client:
        status = client.get(f"/v1/dimensionings/{job_id}").json()["status"]
        job = wait_done(client, job_id, timeout_s=300)
        assert job["status"] == "succeeded", job["error"]
        assert job["progress"]["done"] == job["progress"]["total"] == 7
    engine.dispose()
    assert status in ("queued", "running", "succeeded")

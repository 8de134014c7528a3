"""Faults of the job engine with real Dask worker processes: a killed worker, a restarted API."""

from __future__ import annotations

import os
import signal
import time

import pytest
from fastapi.testclient import TestClient

from gripdb.db import make_engine
from gripdb.models import Dimensioning
from service.app import create_app
from tests.api.test_dimensionings_api import SMALL_GA, job_body, upload, wait_done
from tests.conftest import WRITE
from tests.meshes import plate, stl_bytes


@pytest.fixture
def process_settings(settings):
    return settings.model_copy(update={"dask_processes": True, "dask_workers": 2})


def test_the_only_worker_killed_as_the_job_starts_costs_only_time(process_settings, engine, session_factory):
    # One worker process, killed (SIGKILL) as soon as the job's geometry task is on the scheduler:
    # its nanny starts a new worker, which has to compute everything again from what the
    # scheduler holds. The part's mesh used to be scattered to the workers ahead of that task, and
    # lost with the only worker holding it the job failed ("cancelled for reason: lost
    # dependencies"; with two workers it happened when the kill beat the broadcast's copy).
    one_worker = process_settings.model_copy(update={"dask_workers": 1})
    with TestClient(create_app(one_worker, engine=engine)) as client:
        part = upload(client, stl_bytes(plate()), roughness_rz_um=2.0, mass_kg=3.0).json()["id"]
        # small placements: the kill lands before any of them, which only have to run afterwards
        body = job_body(part, cup_counts=[3, 4, 5, 6], diameters_mm=[30.0, 40.0], ga=SMALL_GA)
        job_id = client.post("/v1/dimensionings", json=body, headers=WRITE).json()["id"]
        job_engine = client.app.state.job_engine

        def geometry_submitted() -> bool:
            cluster = job_engine.cluster            # the API's LocalCluster; its scheduler runs in this process
            return cluster is not None and any(str(key).startswith(f"geometry-{job_id}-")
                                               for key in list(cluster.scheduler.tasks))

        # generous: a worker process importing numpy, scipy and trimesh on a loaded 2-core
        # machine took over a minute once (a full-suite run at 2.3× its usual time)
        deadline = time.monotonic() + 240
        while not geometry_submitted():
            status = client.get(f"/v1/dimensionings/{job_id}").json()["status"]
            assert status in ("queued", "running"), f"the job went {status} before its worker could be killed"
            assert time.monotonic() < deadline, "the job's geometry task was never submitted"
            time.sleep(0.02)
        (pid,) = [nanny.pid for nanny in job_engine.cluster.workers.values()]
        os.kill(pid, signal.SIGKILL)
        assert client.get(f"/v1/dimensionings/{job_id}").json()["progress"]["done"] == 0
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
    with session_factory() as session:
        stopped = session.get(Dimensioning, job_id)
        assert stopped.status in ("queued", "running") and stopped.progress_done < 7, stopped.status
    engine.dispose()
    engine = make_engine(database_url)
    with TestClient(create_app(process_settings, engine=engine)) as client:
        status = client.get(f"/v1/dimensionings/{job_id}").json()["status"]
        job = wait_done(client, job_id, timeout_s=300)
        assert job["status"] == "succeeded", job["error"]
        assert job["progress"]["done"] == job["progress"]["total"] == 7
    engine.dispose()
    assert status in ("queued", "running", "succeeded")

"""A real Dask cluster, as docker-compose.yml runs it: `dask scheduler` and two `dask worker`
processes on 127.0.0.1, the API pointed at it by GRIPDB_DASK_ADDRESS. A worker killed (SIGKILL)
while it runs a placement task costs nothing but time: the job's result equals an undisturbed
run's."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from gripdb.core.geometry.example_part import example_part_stl_bytes
from gripdb.parts.seed import EXAMPLE_MASS_KG, EXAMPLE_ROUGHNESS_RZ_UM
from service.app import create_app
from tests.api.test_dimensionings_api import job_body, upload, wait_done
from tests.conftest import WRITE

ROOT = Path(__file__).resolve().parents[2]
DASK = str(Path(sys.executable).parent / "dask")
#: on a loaded 2-core machine two workers importing numpy, scipy and trimesh took over a minute
START_TIMEOUT_S = 240
JOB_TIMEOUT_S = 400


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def executing_keys(dask_worker) -> list[str]:
    """Run on a worker by ``Client.run``: the keys of the tasks it is executing now."""
    return [str(ts.key) for ts in dask_worker.state.executing]


class Cluster:
    """A scheduler and two workers as separate processes (no nanny: a killed worker stays dead)."""

    def __init__(self, log_dir: Path) -> None:
        self.log_dir = log_dir
        self.scheduler_port = _free_port()
        self.address = f"tcp://127.0.0.1:{self.scheduler_port}"
        self.processes: list[subprocess.Popen] = []
        self.workers: dict[str, subprocess.Popen] = {}

    def _spawn(self, name: str, args: list[str]) -> subprocess.Popen:
        log = open(self.log_dir / f"{name}.log", "wb")
        # the workers import the task functions (gripdb) and this module (executing_keys)
        env = {**os.environ, "PYTHONPATH": str(ROOT)}
        proc = subprocess.Popen([DASK, *args], stdout=log, stderr=subprocess.STDOUT, env=env, cwd=ROOT)
        log.close()
        self.processes.append(proc)
        return proc

    def logs(self) -> str:
        return "\n".join(f"--- {p.name}\n{p.read_text()[-3000:]}" for p in sorted(self.log_dir.glob("*.log")))

    def start(self) -> None:
        self._spawn("scheduler", ["scheduler", "--host", "127.0.0.1", "--port", str(self.scheduler_port),
                                  "--no-dashboard"])
        for name in ("worker-1", "worker-2"):
            port = _free_port()
            self.workers[f"tcp://127.0.0.1:{port}"] = self._spawn(name, [
                "worker", self.address, "--host", "127.0.0.1", "--worker-port", str(port), "--name", name,
                "--no-nanny", "--nthreads", "1", "--no-dashboard", "--death-timeout", "60"])
        from distributed import Client

        deadline = time.monotonic() + START_TIMEOUT_S
        while True:
            assert all(p.poll() is None for p in self.processes), "a Dask process exited:\n" + self.logs()
            try:
                with Client(self.address, timeout=5) as client:
                    client.wait_for_workers(2, timeout=max(1.0, deadline - time.monotonic()))
                    return
            except (OSError, TimeoutError):
                assert time.monotonic() < deadline, "the cluster did not start:\n" + self.logs()
                time.sleep(0.5)

    def stop(self) -> None:
        for proc in self.processes:
            if proc.poll() is None:
                proc.send_signal(signal.SIGKILL)
        for proc in self.processes:
            proc.wait(timeout=30)


@pytest.fixture
def cluster(tmp_path):
    c = Cluster(tmp_path)
    try:
        c.start()
        yield c
    finally:
        c.stop()


def _comparable(job: dict) -> dict:
    """The job's result without what differs between runs by nature (timings, provenance's clock)."""
    return {k: v for k, v in job["result"].items() if k not in ("timings", "provenance")}


# The subject is the Dask side (an external scheduler, a worker lost mid-placement); the job's
# bookkeeping in the database is that of every job, which test_job_faults.py and
# test_dimensionings_api.py run against both backends. PostgreSQL, as docker-compose.yml runs it.
@pytest.mark.one_backend
def test_a_worker_killed_mid_placement_changes_nothing_but_time(settings, engine, session_factory, cluster):
    from distributed import Client

    cluster_settings = settings.model_copy(update={"dask_address": cluster.address, "dask_processes": True})
    with TestClient(create_app(cluster_settings, engine=engine)) as client:
        part = upload(client, example_part_stl_bytes(), filename="door.stl", roughness_rz_um=EXAMPLE_ROUGHNESS_RZ_UM,
                      mass_kg=EXAMPLE_MASS_KG)
        assert part.status_code == 201, part.text
        body = job_body(part.json()["id"], cup_counts=[3, 4, 5], diameters_mm=[30.0, 40.0],
                        ga={"population": 60, "generations": 150, "stall_generations": 150})
        undisturbed_id = client.post("/v1/dimensionings", json=body, headers=WRITE).json()["id"]
        undisturbed = wait_done(client, undisturbed_id, timeout_s=JOB_TIMEOUT_S)
        assert undisturbed["status"] == "succeeded", undisturbed["error"]
        assert client.app.state.job_engine.cluster is None      # the external cluster, no LocalCluster

        job_id = client.post("/v1/dimensionings", json=body, headers=WRITE).json()["id"]
        assert job_id != undisturbed_id
        killed = None
        with Client(cluster.address, timeout=10) as observer:
            deadline = time.monotonic() + JOB_TIMEOUT_S
            while killed is None:
                assert time.monotonic() < deadline, "no placement task of the job ever ran"
                status = client.get(f"/v1/dimensionings/{job_id}").json()["status"]
                assert status in ("queued", "running"), f"the job went {status} before a worker could be killed"
                running = observer.run(executing_keys, on_error="return")
                for address, keys in running.items():
                    if isinstance(keys, list) and any(k.startswith(f"config-{job_id}-") for k in keys):
                        killed = address
                        cluster.workers[address].send_signal(signal.SIGKILL)
                        break
                else:
                    time.sleep(0.05)
            cluster.workers[killed].wait(timeout=30)
            assert cluster.workers[killed].returncode == -signal.SIGKILL
            # the scheduler notices the lost worker and hands its tasks to the other one
            while len(observer.scheduler_info()["workers"]) != 1:
                assert time.monotonic() < deadline, "the scheduler kept the killed worker"
                time.sleep(0.1)
        job = wait_done(client, job_id, timeout_s=JOB_TIMEOUT_S)
    assert job["status"] == "succeeded", job["error"]
    assert job["progress"]["done"] == job["progress"]["total"] == 7      # 3 counts × 2 grippers + reference
    assert job["result"]["best"] is not None and job["result"]["configurations"]
    feasible = [c for c in job["result"]["configurations"] if c["feasible"]]
    # every placed configuration has cells, or none because too few of its perturbed layouts hold
    # (docs/model.md §6.9), and says so
    with_cells = [c for c in feasible if any(any(row) for row in c["grid"]["feasible"])]
    assert with_cells and all("note" in c["robustness"] for c in feasible if c not in with_cells)
    assert job["result"]["best"] == undisturbed["result"]["best"]
    assert [c.get("grid") for c in job["result"]["configurations"]] == \
        [c.get("grid") for c in undisturbed["result"]["configurations"]]
    assert _comparable(job) == _comparable(undisturbed)      # placements, reference, savings too

"""Bounded fuzzing of the real service, a regression guard run by .ci/run after pytest.

Every backend of GRIPDB_TEST_BACKENDS (default sqlite,postgresql) at once, each in a thread of
its own: `gripdb serve` on a free loopback port with a fresh data directory (PostgreSQL: a fresh
database ``gripdb_fuzz_<random>`` on GRIPDB_TEST_PG_URL's server, dropped afterwards), a
90 × 60 mm plate stored as part 1 and a small job on it run to its end (every job_id of the run
is its id), then schemathesis 4.x with every check and the examples,
coverage, fuzzing and stateful phases, GRIPDB_FUZZ_EXAMPLES (default 5) generated cases per
operation and phase, seed GRIPDB_FUZZ_SEED. The per-key compute limits are lifted for the run
(GRIPDB_COMPUTE_RATE_PER_MIN): with the default 30 a minute the geometry, placement, grid and
job routes answered 429 to nearly every case, and their logic went untested.

The amount of work is fixed by that count and the seed, not by the clock (schemathesis'
``--max-time`` repeats fuzzing and stateful testing until the budget is spent); two bounds keep
a regression from hanging or swamping the machine, and either one fails the run:

- GRIPDB_FUZZ_TIMEOUT_S (default 270): wall clock for all backends together, server starts
  included; a schemathesis still running then is killed (the whole run ends within it plus the
  servers' stop, ≤ 30 s, and the database's drop);
- GRIPDB_FUZZ_MEMORY_MB (default 3072): each server process's address space (RLIMIT_AS, so an
  allocation beyond it is a MemoryError, a 500 that schemathesis reports with the request), and
  the resident memory of the server's process tree (its Dask workers included), sampled every
  0.2 s: above it the server is killed. A 2 m cup's preview on a 0.25 mm raster grew the server
  by ≈ 100 MB/s, to 20 GB in one run before it was stopped by hand
  (tests/core/geometry/test_surface_classes.py).

Any failed check (a 5xx, a response that breaks its schema, an undeclared status or content
type, ...), an errored request, a phase that did not run, the clock or the memory bound fails it.
Measured on a 2-core machine shared with other test runs: 6 728 cases a backend, both together
in 132 s at a load of 5 (25 s of it the servers' start and the job), ≈ 120 s of CPU in all (each
server 41 s), servers below 610 MB resident.

    .venv/bin/python .ci/fuzz.py            # both backends
    GRIPDB_TEST_BACKENDS=sqlite GRIPDB_FUZZ_EXAMPLES=3 .venv/bin/python .ci/fuzz.py
    GRIPDB_FUZZ_WORK_DIR=/tmp .venv/bin/python .ci/fuzz.py   # keep the servers' logs and reports
"""

from __future__ import annotations

import contextlib
import os
import re
import secrets
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))     # run as a script from .ci/: the repository's bench and tests packages

from bench.server import serve  # noqa: E402
from tests.meshes import plate, stl_bytes  # noqa: E402

BIN = Path(sys.executable).parent
PG_ADMIN_URL = os.environ.get("GRIPDB_TEST_PG_URL", "postgresql+psycopg://postgres@127.0.0.1:5432/test")
BACKENDS = [b.strip() for b in os.environ.get("GRIPDB_TEST_BACKENDS", "sqlite,postgresql").split(",") if b.strip()]
EXAMPLES = int(os.environ.get("GRIPDB_FUZZ_EXAMPLES", "5"))
TIMEOUT_S = float(os.environ.get("GRIPDB_FUZZ_TIMEOUT_S", "270"))
MEMORY_BYTES = int(float(os.environ.get("GRIPDB_FUZZ_MEMORY_MB", "3072")) * 2**20)
SEED = os.environ.get("GRIPDB_FUZZ_SEED", "20261217")
#: where the servers' data, logs and the reports go (default a temporary directory, removed)
WORK_DIR = os.environ.get("GRIPDB_FUZZ_WORK_DIR")
CONFIG = Path(__file__).resolve().parent / "schemathesis.toml"
#: a response slower than this fails the run (schemathesis' max_response_time). Generous: the
#: coverage phase asks for the smallest pitch and the largest cup, and two backends share 2 cores
MAX_RESPONSE_TIME_S = 60
REQUEST_TIMEOUT_S = 120
MEMORY_SAMPLE_S = 0.2

# Checks left out, by name, and why (docs/model.md and README state the rules they trip on):
EXCLUDED_CHECKS = [
    # ST202 "schema-valid request rejected": the service refuses, by design, requests that the
    # OpenAPI schema cannot express as invalid: a write whose If-Match names another version
    # (412), cross-field rules (rz_max_um > rz_min_um, gripper_ids or diameters_mm, a reference's
    # Δp below ambient: 422), references to rows that do not exist, CSV bodies whose rows break
    # the table's rules. Each is a clear 4xx problem document, which the other checks still test.
    "positive_data_acceptance",
]
#: the phases that must have run (Examples is skipped: the document has no examples)
REQUIRED_PHASES = ("Coverage", "Fuzzing", "Stateful")


def schemathesis_command(schema_url: str, report_dir: Path, *, examples: int = EXAMPLES, seed: str = SEED,
                         config: Path = CONFIG, headers: dict[str, str] | None = None,
                         extra: list[str] | None = None) -> list[str]:
    """The schemathesis run of the guard: every check but ``EXCLUDED_CHECKS``, all four phases,
    ``examples`` cases per operation and phase, one worker, a JUnit report in ``report_dir``."""
    command = [str(BIN / "schemathesis"), "--no-color", "--config-file", str(config),
               "run", schema_url,
               "--checks", "all", "--exclude-checks", ",".join(EXCLUDED_CHECKS),
               "--phases", "examples,coverage,fuzzing,stateful", "--max-examples", str(examples),
               "--seed", seed, "--workers", "1", "--request-timeout", str(REQUEST_TIMEOUT_S),
               "--max-response-time", str(MAX_RESPONSE_TIME_S),
               "--report", "junit", "--report-dir", str(report_dir)]
    for name, value in (headers or {}).items():
        command += ["--header", f"{name}: {value}"]
    return command + (extra or [])


def verdict(returncode: int | None, report: str, required_phases: tuple[str, ...] = REQUIRED_PHASES) -> list[str]:
    """Why a schemathesis run fails the guard (empty: it passed): its exit status, the clock
    (``returncode`` None: killed), or one of ``required_phases`` that did not run."""
    if returncode is None:
        return ["schemathesis did not finish in time and was killed"]
    reasons = [] if returncode == 0 else [f"schemathesis exited with {returncode}"]
    skipped = [phase for phase in required_phases if not re.search(rf"^\s*(✅|❌) {phase}$", report, re.MULTILINE)]
    if skipped:
        reasons.append(f"phases {', '.join(skipped)} did not run")
    return reasons


def run_until(command: list[str], log: Path, deadline: float, cwd: Path) -> int | None:
    """Run ``command`` with its output in ``log``; its exit status, or None when it was still
    running at ``deadline`` (time.monotonic()) and was killed."""
    with open(log, "w") as out:
        run = subprocess.Popen(command, cwd=cwd, stdout=out, stderr=subprocess.STDOUT, text=True)
        try:
            return run.wait(timeout=max(deadline - time.monotonic(), 0.0))
        except subprocess.TimeoutExpired:
            run.kill()
            run.wait()
            return None


class MemoryWatch(threading.Thread):
    """Samples the resident memory of a process and its descendants; kills them all once it
    exceeds ``limit_bytes``. ``peak_bytes`` is the largest sample, ``cpu_s`` the CPU time
    (user + system) the tree had used at the last one: the server's work, whatever the load."""

    def __init__(self, pid: int, limit_bytes: int) -> None:
        super().__init__(daemon=True)
        self.pid, self.limit_bytes = pid, limit_bytes
        self.peak_bytes = 0
        self.cpu_s = 0.0
        self.exceeded = False
        self._stop_event = threading.Event()

    def run(self) -> None:
        import psutil

        try:
            root = psutil.Process(self.pid)
        except psutil.NoSuchProcess:
            return
        while not self._stop_event.wait(MEMORY_SAMPLE_S):
            try:
                tree = [root] + root.children(recursive=True)
                rss, cpu_s = 0, 0.0
                for proc in tree:
                    try:
                        rss += proc.memory_info().rss
                        times = proc.cpu_times()
                        cpu_s += times.user + times.system
                    except psutil.NoSuchProcess:
                        pass
            except psutil.NoSuchProcess:
                return
            self.peak_bytes = max(self.peak_bytes, rss)
            self.cpu_s = max(self.cpu_s, cpu_s)
            if rss > self.limit_bytes:
                self.exceeded = True
                for proc in reversed(tree):
                    try:
                        proc.kill()
                    except psutil.NoSuchProcess:
                        pass
                return

    def stop(self) -> None:
        self._stop_event.set()
        self.join()


@dataclass
class Outcome:
    """One backend's run: why it failed (empty: passed), its report, time and memory."""

    backend: str
    reasons: list[str] = field(default_factory=list)
    report: str = ""
    seconds: float = 0.0
    peak_rss_bytes: int = 0
    server_cpu_s: float = 0.0

    def summary(self) -> str:
        cases = re.search(r"(\d+) generated", self.report)
        what = "passed" if not self.reasons else "FAILED: " + "; ".join(self.reasons)
        return (f"fuzz[{self.backend}]: {what} — {cases.group(1) if cases else '?'} cases in {self.seconds:.0f} s, "
                f"server {self.server_cpu_s:.0f} s of CPU, peak {self.peak_rss_bytes / 2**20:.0f} MB resident")


def _pg_database():
    from sqlalchemy import create_engine, text

    name = f"gripdb_fuzz_{uuid.uuid4().hex[:12]}"
    admin = create_engine(PG_ADMIN_URL, isolation_level="AUTOCOMMIT")
    with admin.connect() as conn:
        conn.execute(text(f'CREATE DATABASE "{name}"'))

    def drop() -> None:
        with admin.connect() as conn:
            conn.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
        admin.dispose()

    return PG_ADMIN_URL.rsplit("/", 1)[0] + f"/{name}", drop


def _upload_plate(port: int, key: str) -> None:
    """Part 1 for the fuzzer: a flat 90 × 60 mm plate of 108 triangles, on which the seeded 30 and
    40 mm cups fit. Small on purpose: the coverage phase asks for its geometry at the 0.25 mm
    pitch floor with each parameter's bounds, each a new analysis of 246 × 366 pixels (120 × 80 mm
    took 1.7 times as long)."""
    import requests

    resp = requests.post(f"http://127.0.0.1:{port}/v1/parts", headers={"X-API-Key": key}, timeout=60,
                         files={"file": ("plate.stl", stl_bytes(plate(90.0, 60.0, 10.0)), "application/octet-stream")},
                         data={"name": "fuzz plate", "units": "mm", "roughness_rz_um": "2.0", "mass_kg": "0.5"})
    if resp.status_code != 201 or resp.json()["id"] != 1:
        raise RuntimeError(f"the fuzzer's part was not stored as part 1: {resp.status_code} {resp.text[:500]}")


#: the job the fuzzer's job routes (results, grids, report, layout, events) read: small, on the plate
FUZZ_JOB = {"part_id": 1, "cup_counts": [3], "diameters_mm": [30.0],
            "reference": {"cup_count": 3, "diameter_mm": 30.0, "target_mbar": 600.0},
            "ga": {"population": 24, "generations": 30, "stall_generations": 10},
            "segmentation_variants": 2, "robustness_samples": 50}


def _finished_job(port: int, key: str, deadline: float) -> str:
    """The id of :data:`FUZZ_JOB`, queued and waited for until it succeeded (or ``deadline``)."""
    import requests

    url = f"http://127.0.0.1:{port}/v1/dimensionings"
    resp = requests.post(url, json=FUZZ_JOB, headers={"X-API-Key": key}, timeout=60)
    if resp.status_code != 202:
        raise RuntimeError(f"the fuzzer's job was not queued: {resp.status_code} {resp.text[:500]}")
    job_id = resp.json()["id"]
    while time.monotonic() < deadline:
        status = requests.get(f"{url}/{job_id}", params={"view": "summary"}, timeout=60).json()["status"]
        if status == "succeeded":
            return job_id
        if status == "failed":
            raise RuntimeError(f"the fuzzer's job {job_id} failed")
        time.sleep(0.5)
    raise RuntimeError(f"the fuzzer's job {job_id} did not finish in time")


def fuzz(backend: str, work: Path, deadline: float) -> Outcome:
    """Schemathesis against a fresh server of ``backend``, finished by ``deadline``."""
    outcome = Outcome(backend)
    started = time.monotonic()
    work.mkdir()
    key = "fuzz-" + secrets.token_hex(16)
    # the face limit keeps the example door (≥ 50 000 faces) out: every geometry request with other
    # parameters analyses the part anew, 2–20 s for the door at the smallest pitch, and the
    # coverage phase alone asks for hundreds; a small plate (_upload_plate) stands in for it
    env = {**os.environ, "GRIPDB_API_KEYS": key, "GRIPDB_DASK_WORKERS": "1", "GRIPDB_MAX_MESH_FACES": "20000",
           "GRIPDB_COMPUTE_RATE_PER_MIN": "1000000"}
    env.pop("GRIPDB_DATABASE_URL", None)
    drop = None
    try:
        if backend == "postgresql":
            env["GRIPDB_DATABASE_URL"], drop = _pg_database()
        elif backend != "sqlite":
            raise ValueError(f"unknown backend {backend}")
        with serve(work / "data", env=env, log=work / "server.log", cwd=work, max_address_space_bytes=MEMORY_BYTES,
                   start_timeout_s=max(deadline - time.monotonic(), 1.0)) as server:
            watch = MemoryWatch(server.process.pid, MEMORY_BYTES)
            watch.start()
            try:
                _upload_plate(server.port, key)
                # every job_id of the run is this finished job's: with ids of its own the fuzzer
                # reached none of the job's routes (404 for each)
                config = work / "schemathesis.toml"
                config.write_text(CONFIG.read_text() + "\n# the fuzz run's job (.ci/fuzz.py)\n[parameters]\n"
                                  f'"path.job_id" = "{_finished_job(server.port, key, deadline)}"\n')
                command = schemathesis_command(f"{server.url}/openapi.json", work / "report", config=config,
                                               headers={"X-API-Key": key})
                returncode = run_until(command, work / "schemathesis.log", deadline, work)
            finally:
                watch.stop()
            outcome.report = (work / "schemathesis.log").read_text()
            outcome.reasons = verdict(returncode, outcome.report)
            server_log = (work / "server.log").read_text(errors="replace")
            if outcome.reasons and "Traceback" in server_log:      # the 500s' tracebacks
                outcome.report += "\n--- server log, from its first traceback (last 6000 characters) ---\n"
                outcome.report += server_log[server_log.index("Traceback"):][-6000:]
            outcome.peak_rss_bytes, outcome.server_cpu_s = watch.peak_bytes, watch.cpu_s
            if watch.exceeded:
                outcome.reasons.append(f"the server's resident memory exceeded {MEMORY_BYTES // 2**20} MB "
                                       "and it was killed (the request is among the last ones of the report)")
    except Exception as exc:      # a server that did not start, a database that could not be made
        outcome.reasons.append(f"{type(exc).__name__}: {exc}")
    finally:
        if drop is not None:
            drop()
        outcome.seconds = time.monotonic() - started
    return outcome


def main() -> int:
    deadline = time.monotonic() + TIMEOUT_S
    print(f"fuzz: {', '.join(BACKENDS)} at once, {EXAMPLES} cases per operation and phase (seed {SEED}), "
          f"within {TIMEOUT_S:g} s and {MEMORY_BYTES // 2**20} MB a server", flush=True)
    with contextlib.ExitStack() as stack:
        if WORK_DIR is None:
            tmp = stack.enter_context(tempfile.TemporaryDirectory(prefix="gripdb-fuzz-"))
        else:
            tmp = tempfile.mkdtemp(prefix="gripdb-fuzz-", dir=WORK_DIR)
            print(f"fuzz: servers' data, logs and reports kept in {tmp}", flush=True)
        outcomes: dict[str, Outcome] = {}

        def one(backend: str) -> None:
            outcomes[backend] = fuzz(backend, Path(tmp) / backend, deadline)

        threads = [threading.Thread(target=one, args=(b,)) for b in BACKENDS]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    for backend in BACKENDS:
        print(f"\n{'=' * 30} {backend} {'=' * 30}\n{outcomes[backend].report}", flush=True)
    for backend in BACKENDS:
        print(outcomes[backend].summary(), flush=True)
    failed = [b for b in BACKENDS if outcomes[b].reasons]
    if failed:
        print(f"fuzz: failed against {', '.join(failed)}", file=sys.stderr)
        return 1
    print(f"fuzz: no failure against {', '.join(BACKENDS)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

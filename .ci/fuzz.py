"""Bounded fuzzing of the real service, a regression guard run by .ci/run after pytest.

For each backend of GRIPDB_TEST_BACKENDS (default sqlite,postgresql): start `gripdb serve` on a
free loopback port with a fresh data directory (PostgreSQL: a fresh database
``gripdb_fuzz_<random>`` on GRIPDB_TEST_PG_URL's server, dropped afterwards), then run
schemathesis 4.x with every check and the examples, coverage, fuzzing and stateful phases,
GRIPDB_FUZZ_EXAMPLES (default 5) generated cases per operation and phase. The amount of work is
fixed by that count and the seed, not by the clock (schemathesis' ``--max-time`` splits a budget
between the phases and skipped fuzzing and stateful testing when coverage took it all on a loaded
machine); GRIPDB_FUZZ_TIMEOUT_S (default 1200) bounds each backend's run (measured: 337 s for
SQLite, 5 553 cases, on a 2-core machine shared with other test runs; PostgreSQL had not finished
the coverage phase after 600 s beside a running test suite). Any failed check (a 5xx,
a response that breaks its schema, an undeclared status or content type, ...), an errored
request or a phase that did not run fails it.

    .venv/bin/python .ci/fuzz.py            # both backends
    GRIPDB_TEST_BACKENDS=sqlite GRIPDB_FUZZ_EXAMPLES=3 .venv/bin/python .ci/fuzz.py
"""

from __future__ import annotations

import os
import re
import secrets
import subprocess
import sys
import tempfile
import uuid
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))     # run as a script from .ci/: the repository's bench and tests packages

from bench.server import serve  # noqa: E402
from tests.meshes import plate, stl_bytes  # noqa: E402

BIN = Path(sys.executable).parent
PG_ADMIN_URL = os.environ.get("GRIPDB_TEST_PG_URL", "postgresql+psycopg://postgres@127.0.0.1:5432/test")
BACKENDS = [b.strip() for b in os.environ.get("GRIPDB_TEST_BACKENDS", "sqlite,postgresql").split(",") if b.strip()]
EXAMPLES = int(os.environ.get("GRIPDB_FUZZ_EXAMPLES", "5"))
TIMEOUT_S = int(os.environ.get("GRIPDB_FUZZ_TIMEOUT_S", "1200"))
SEED = os.environ.get("GRIPDB_FUZZ_SEED", "20261217")
CONFIG = Path(__file__).resolve().parent / "schemathesis.toml"
#: a response slower than this fails the run (schemathesis' max_response_time). Generous: the
#: coverage phase asks for the smallest pitch (0.25 mm: the example part's geometry is a 2 M pixel
#: raster, 15–25 s on a loaded 2-core machine), which is synchronous by design
MAX_RESPONSE_TIME_S = 60
REQUEST_TIMEOUT_S = 120

# Checks left out, by name, and why (docs/model.md and README state the rules they trip on):
EXCLUDED_CHECKS = [
    # ST202 "schema-valid request rejected": the service refuses, by design, requests that the
    # OpenAPI schema cannot express as invalid: a write whose If-Match names another version
    # (412), cross-field rules (rz_max_um > rz_min_um, gripper_ids or diameters_mm, a reference's
    # Δp below ambient: 422), references to rows that do not exist, CSV bodies whose rows break
    # the table's rules. Each is a clear 4xx problem document, which the other checks still test.
    "positive_data_acceptance",
]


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
    """Part 1 for the fuzzer: a flat 120 × 80 mm plate of 192 triangles."""
    import requests

    resp = requests.post(f"http://127.0.0.1:{port}/v1/parts", headers={"X-API-Key": key}, timeout=60,
                         files={"file": ("plate.stl", stl_bytes(plate(120.0, 80.0, 10.0)), "application/octet-stream")},
                         data={"name": "fuzz plate", "units": "mm", "roughness_rz_um": "2.0", "mass_kg": "0.5"})
    if resp.status_code != 201 or resp.json()["id"] != 1:
        raise RuntimeError(f"the fuzzer's part was not stored as part 1: {resp.status_code} {resp.text[:500]}")


def _run_schemathesis(backend: str, work: Path, port: int, key: str) -> int:
    """Schemathesis' exit status against the server on ``port`` (1 when it ran out of time or a
    phase did not run), after storing the fuzzer's part."""
    _upload_plate(port, key)
    command = [str(BIN / "schemathesis"), "--no-color", "--config-file", str(CONFIG),
               "run", f"http://127.0.0.1:{port}/openapi.json",
               "--checks", "all", "--exclude-checks", ",".join(EXCLUDED_CHECKS),
               "--phases", "examples,coverage,fuzzing,stateful", "--max-examples", str(EXAMPLES),
               "--seed", SEED, "--workers", "1", "--request-timeout", str(REQUEST_TIMEOUT_S),
               "--max-response-time", str(MAX_RESPONSE_TIME_S),
               "--header", f"X-API-Key: {key}",
               "--report", "junit", "--report-dir", str(work / "report")]
    print(f"fuzz[{backend}]: {EXAMPLES} cases per operation and phase against http://127.0.0.1:{port} "
          f"(seed {SEED})", flush=True)
    output = work / "schemathesis.log"
    with open(output, "w") as out:
        run = subprocess.Popen(command, cwd=work, stdout=out, stderr=subprocess.STDOUT, text=True)
        try:
            returncode = run.wait(timeout=TIMEOUT_S)
        except subprocess.TimeoutExpired:
            run.kill()
            run.wait()
            returncode = None
    report = output.read_text()
    print(report, flush=True)
    if returncode is None:
        print(f"fuzz[{backend}]: schemathesis did not finish within {TIMEOUT_S} s", file=sys.stderr)
        return 1
    skipped = [phase for phase in ("Coverage", "Fuzzing", "Stateful")
               if not re.search(rf"^\s*(✅|❌) {phase}$", report, re.MULTILINE)]
    if skipped:
        print(f"fuzz[{backend}]: phases {', '.join(skipped)} did not run", file=sys.stderr)
        return 1
    return returncode


def fuzz(backend: str, work: Path) -> int:
    """Schemathesis' exit status against a fresh server of ``backend``."""
    work.mkdir()
    key = "fuzz-" + secrets.token_hex(16)
    # the face limit keeps the example door (≥ 50 000 faces) out: every geometry request with other
    # parameters analyses the part anew, 2–20 s for the door at the smallest pitch, and the
    # coverage phase alone asks for hundreds; a small plate (_upload_plate) stands in for it
    env = {**os.environ, "GRIPDB_API_KEYS": key, "GRIPDB_DASK_WORKERS": "1", "GRIPDB_MAX_MESH_FACES": "20000"}
    env.pop("GRIPDB_DATABASE_URL", None)
    drop = None
    if backend == "postgresql":
        env["GRIPDB_DATABASE_URL"], drop = _pg_database()
    elif backend != "sqlite":
        raise ValueError(f"unknown backend {backend}")
    try:
        with serve(work / "data", env=env, log=work / "server.log", cwd=work) as server:
            return _run_schemathesis(backend, work, server.port, key)
    finally:
        if drop is not None:
            drop()


def main() -> int:
    failed = []
    with tempfile.TemporaryDirectory(prefix="gripdb-fuzz-") as tmp:
        for backend in BACKENDS:
            if fuzz(backend, Path(tmp) / backend) != 0:
                failed.append(backend)
    if failed:
        print(f"fuzz: schemathesis failed against {', '.join(failed)}", file=sys.stderr)
        return 1
    print(f"fuzz: no failure against {', '.join(BACKENDS)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

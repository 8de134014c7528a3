"""The fuzz guard of .ci/run (.ci/fuzz.py) finds what it is there to find: its schemathesis run
fails on a planted 5xx and on a planted response-schema violation and passes the correct twin
(tests/fuzz_planted_app.py); its clock and memory bounds stop what exceeds them."""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

from bench.server import free_port

ROOT = Path(__file__).resolve().parent.parent


def _load_guard():
    spec = importlib.util.spec_from_file_location("ci_fuzz", ROOT / ".ci" / "fuzz.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["ci_fuzz"] = module             # its dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


guard = _load_guard()


@pytest.fixture(scope="module")
def planted(tmp_path_factory):
    """tests/fuzz_planted_app.py served by uvicorn on a free loopback port: its base URL."""
    port = free_port()
    log = tmp_path_factory.mktemp("planted") / "uvicorn.log"
    with open(log, "wb") as out:
        proc = subprocess.Popen([sys.executable, "-m", "uvicorn", "tests.fuzz_planted_app:app", "--host",
                                 "127.0.0.1", "--port", str(port)], cwd=ROOT, stdout=out, stderr=subprocess.STDOUT)
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                with urllib.request.urlopen(url + "/openapi.json", timeout=2):
                    break
            except OSError:
                assert proc.poll() is None and time.monotonic() < deadline, log.read_text()
                time.sleep(0.1)
        yield url
    finally:
        proc.terminate()
        proc.wait(timeout=30)


def _failures(report: str) -> dict[str, str]:
    """The report's FAILURES section: operation → its text."""
    section = report.split("FAILURES", 1)[1].split("SUMMARY", 1)[0] if "FAILURES" in report else ""
    parts = re.split(r"^_+ (GET \S+) _+$", section, flags=re.MULTILINE)
    return dict(zip(parts[1::2], parts[2::2]))


#: the planted API has no links between operations: schemathesis' stateful phase does not apply
PHASES = ("Coverage", "Fuzzing")


def test_the_guard_fails_on_a_planted_5xx_and_schema_violation_and_passes_the_twin(planted, tmp_path):
    log = tmp_path / "schemathesis.log"
    returncode = guard.run_until(guard.schemathesis_command(f"{planted}/openapi.json", tmp_path / "report"),
                                 log, time.monotonic() + 240, tmp_path)
    report = log.read_text()
    assert returncode not in (0, None), report
    assert guard.verdict(returncode, report, PHASES) == [f"schemathesis exited with {returncode}"], report
    failures = _failures(report)
    assert set(failures) == {"GET /server-error/{n}", "GET /schema-violation/{n}"}, report
    assert "Server error" in failures["GET /server-error/{n}"], report
    assert "Response violates schema" in failures["GET /schema-violation/{n}"], report
    assert '"planted: not a number" is not of type "number"' in failures["GET /schema-violation/{n}"], report
    # the correct twin alone passes: the guard does not fail on everything
    log_twin = tmp_path / "twin.log"
    returncode = guard.run_until(guard.schemathesis_command(f"{planted}/openapi.json", tmp_path / "report-twin",
                                                            extra=["--include-path", "/readings/{n}"]),
                                 log_twin, time.monotonic() + 240, tmp_path)
    assert returncode == 0 and guard.verdict(returncode, log_twin.read_text(), PHASES) == [], log_twin.read_text()


def test_a_run_past_the_deadline_is_killed_and_fails(tmp_path):
    started = time.monotonic()
    returncode = guard.run_until([sys.executable, "-c", "import time; time.sleep(60)"], tmp_path / "log",
                                 started + 1.0, tmp_path)
    assert returncode is None and time.monotonic() - started < 10
    assert guard.verdict(None, "") == ["schemathesis did not finish in time and was killed"]


def test_a_phase_that_did_not_run_fails_the_guard():
    report = " ✅  Coverage (in 1s)\n ✅ Coverage\n ✅ Fuzzing\n ⏭  Stateful (server unavailable)\n"
    assert guard.verdict(0, report) == ["phases Stateful did not run"]


def test_a_server_tree_over_the_memory_bound_is_killed(tmp_path):
    # a child that takes 20 MB every 50 ms under a parent that takes nothing: the bound counts both
    grow = "import time\nblocks = []\nwhile True:\n    blocks.append(bytearray(20 * 2**20))\n    time.sleep(0.05)\n"
    parent = subprocess.Popen([sys.executable, "-c", f"import subprocess, sys; subprocess.run([sys.executable, '-c', {grow!r}])"])
    watch = guard.MemoryWatch(parent.pid, 200 * 2**20)
    watch.start()
    try:
        assert parent.wait(timeout=60) != 0          # killed
    finally:
        parent.kill()
        watch.stop()
    assert watch.exceeded and 200 * 2**20 < watch.peak_bytes < 400 * 2**20

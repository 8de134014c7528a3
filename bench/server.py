"""``gripdb serve`` as a subprocess on a free loopback port, for the scripts that drive the real
service over HTTP: the fuzzer (.ci/fuzz.py) and the HTTP benchmarks (bench/bench_calc_http.py,
bench/bench_dimensioning.py).

    with serve(data_dir, env=clean_env(GRIPDB_DASK_WORKERS="2")) as server:
        urllib.request.urlopen(server.url + "/v1/parts")

The server is ready when ``GET /readyz`` answers 200 (migrated, seeded, database reachable); it is
terminated (then killed) when the block ends, even on an error.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
import urllib.request
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

#: a cold start migrates and seeds the database and imports numpy, scipy and trimesh: seconds, and
#: tens of seconds on a 2-core machine shared with a test run
START_TIMEOUT_S = 120
STOP_TIMEOUT_S = 30


@dataclass(frozen=True)
class Server:
    """A running ``gripdb serve``: its base URL, port, data directory and process."""

    url: str
    port: int
    data_dir: Path
    process: subprocess.Popen

    def api_key(self) -> str:
        """The key the server wrote to its data directory on first start (no GRIPDB_API_KEYS)."""
        return (self.data_dir / "api-key").read_text().strip()


def free_port() -> int:
    """A TCP port free on 127.0.0.1 now (the OS's choice; another process could take it first)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def clean_env(**gripdb: str) -> dict[str, str]:
    """This process's environment without any ``GRIPDB_*`` setting of the caller's shell, plus
    ``gripdb`` (e.g. ``GRIPDB_DASK_WORKERS="2"``): a benchmark measures the defaults."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("GRIPDB_")}
    env.update(gripdb)
    return env


def _log_tail(log: Path | None) -> str:
    return "" if log is None or not log.exists() else ":\n" + log.read_text(errors="replace")[-3000:]


def _wait_ready(server: Server, log: Path | None, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while True:
        if server.process.poll() is not None:
            raise RuntimeError(f"gripdb serve exited with {server.process.returncode}{_log_tail(log)}")
        try:
            with urllib.request.urlopen(server.url + "/readyz", timeout=2) as resp:
                if resp.status == 200:
                    return
        except OSError:      # not listening yet, or 503 while the database is not reachable
            pass
        if time.monotonic() > deadline:
            raise RuntimeError(f"gripdb serve was not ready within {timeout_s:g} s{_log_tail(log)}")
        time.sleep(0.2)


@contextmanager
def serve(data_dir: Path | str, *, env: dict[str, str] | None = None, log: Path | None = None,
          log_level: str = "info", cwd: Path | None = None,
          start_timeout_s: float = START_TIMEOUT_S,
          max_address_space_bytes: int | None = None) -> Iterator[Server]:
    """Run ``gripdb serve --data-dir data_dir`` on a free loopback port until the block ends.

    ``env``: the server's environment (default this process's); ``log``: a file for its output
    (default discarded), whose tail a failed start quotes; ``max_address_space_bytes``: the
    server's RLIMIT_AS (Linux), set as it starts and inherited by the processes it starts (its
    Dask workers): an allocation beyond it fails with MemoryError (the fuzzer's memory bound)."""
    data_dir = Path(data_dir)
    port = free_port()
    command = [sys.executable, "-m", "service.cli", "serve", "--host", "127.0.0.1", "--port", str(port),
               "--data-dir", str(data_dir), "--log-level", log_level]
    out = open(log, "wb") if log is not None else subprocess.DEVNULL
    try:
        process = subprocess.Popen(command, stdout=out, stderr=subprocess.STDOUT,
                                   env=os.environ.copy() if env is None else env, cwd=cwd)
    finally:
        if log is not None:
            out.close()   # the child holds its own descriptor
    server = Server(url=f"http://127.0.0.1:{port}", port=port, data_dir=data_dir, process=process)
    try:
        if max_address_space_bytes is not None:
            # from the parent, not a preexec_fn (unsafe when the caller runs threads): the child is
            # still importing, long before the first request or worker process
            import resource

            resource.prlimit(process.pid, resource.RLIMIT_AS, (max_address_space_bytes, max_address_space_bytes))
        _wait_ready(server, log, start_timeout_s)
        yield server
    finally:
        process.terminate()
        try:
            process.wait(timeout=STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(timeout=STOP_TIMEOUT_S)

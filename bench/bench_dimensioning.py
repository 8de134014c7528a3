"""End-to-end dimensioning through the API, and nightly recalculation throughput.

Starts ``gripdb serve`` (embedded SQLite + LocalCluster, 2 workers) on a loopback port in a
fresh data directory (seeded with the example car door), then:

1. the issue-6 job: the example part, n ∈ {3, 4, 5}, d ∈ {30, 40, 50} mm, 8 segmentation
   variants, Δp 300–800 mbar and Δp_min in 10 mbar steps: wall time from POST to succeeded;
2. recalculation: ``POST /v1/recalculations {"scope": "all"}`` over K finished jobs (parts per
   minute with 2 workers).

Run: ``python -m bench.bench_dimensioning [--jobs K]``; prints a table.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
import urllib.request

from bench.server import clean_env, serve


def _call(base: str, method: str, path: str, body=None, key=None, timeout=30):
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(base + path, data=data, method=method)
    req.add_header("Content-Type", "application/json")
    if key:
        req.add_header("X-API-Key", key)
    with urllib.request.urlopen(req, timeout=timeout) as resp:
        return json.loads(resp.read())


def _wait(base: str, job_id: str, timeout_s: float = 600) -> dict:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        job = _call(base, "GET", f"/v1/dimensionings/{job_id}")
        if job["status"] in ("succeeded", "failed"):
            return job
        time.sleep(0.05)
    raise TimeoutError(job_id)


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--jobs", type=int, default=3, help="jobs for the recalculation throughput")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="gripdb-bench-") as data_dir, \
            serve(data_dir, env=clean_env(GRIPDB_DASK_WORKERS="2"), log_level="warning") as server:
        base, key = server.url, server.api_key()
        part = _call(base, "GET", "/v1/parts")["items"][0]
        ejectors = _call(base, "GET", "/v1/ejectors")["total"]      # the job uses every one of them
        body = {"part_id": part["id"], "cup_counts": [3, 4, 5], "diameters_mm": [30.0, 40.0, 50.0],
                "reference": {"cup_count": 3, "diameter_mm": 30.0, "target_mbar": 600.0},
                "pressure_grid": {"target_mbar": {"start": 300, "stop": 800, "step": 10},
                                  "minimum_mbar": {"start": 100, "stop": 790, "step": 10}},
                "process_time_s": 2.0, "segmentation_variants": 8}
        rows = []
        for label, seed in (("first job (cold cluster)", 0), ("second job (warm)", 1)):
            t0 = time.perf_counter()
            job = _call(base, "POST", "/v1/dimensionings", body | {"seed": seed}, key)
            job = _wait(base, job["id"])
            rows.append((label, time.perf_counter() - t0, job["status"]))
        job_ids = [job["id"]]
        for seed in range(2, 2 + max(0, args.jobs - 2)):
            job_ids.append(_wait(base, _call(base, "POST", "/v1/dimensionings", body | {"seed": seed}, key)["id"])["id"])
        t0 = time.perf_counter()
        rec = _call(base, "POST", "/v1/recalculations", {"scope": "all"}, key)
        for job_id in rec["job_ids"]:
            _wait(base, job_id)
        recalc_s = time.perf_counter() - t0
        n = len(rec["job_ids"])
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    print(f"example part: {part['face_count']} faces; grid 51 × 70 (Δp × Δp_min) × {ejectors} ejectors; "
          "9 configurations + reference, 8 variants")
    print(f"{'measurement':<34}{'value':>12}  status")
    for label, seconds, status in rows:
        print(f"{label:<34}{seconds:>10.2f} s  {status}")
    print(f"{'recalculation (' + str(n) + ' jobs, 2 workers)':<34}{recalc_s:>10.2f} s")
    print(f"{'recalculation throughput':<34}{60 * n / recalc_s:>8.1f} parts/min")
    return 0


if __name__ == "__main__":
    sys.exit(main())

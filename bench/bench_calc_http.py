"""Request rate of the calculator endpoints over HTTP on loopback, one uvicorn worker.

Starts ``gripdb serve`` (one uvicorn worker, embedded SQLite, fresh data directory) on a free
loopback port, then drives ``POST /v1/calculations/air-consumption`` (explicit values: the
hand-checked cycle of tests/api/test_calculations.py) from client threads holding keep-alive
connections, at several concurrencies, and a ``POST /v1/calculations/grid`` of a typical size for
scale. The client runs on the same 2 cores as the server, so the figures are a lower bound.

Run: ``python -m bench.bench_calc_http [--seconds 5] [--concurrency 1 4 16]``; prints a table.
Goal (issue 3): ≥ 300 requests/s for air-consumption.
"""

from __future__ import annotations

import argparse
import http.client
import json
import os
import statistics
import sys
import tempfile
import threading
import time

from bench.server import clean_env, serve

AIR = {"cup_count": 4, "dead_volume_cm3": 600.0, "leak_rate_mbar_s": 50.0, "leak_reference_volume_cm3": 150.0,
       "suction_flow_l_min": 60.0, "air_consumption_l_min": 120.0, "target_mbar": 600.0, "minimum_mbar": 500.0,
       "process_time_s": 5.0, "ambient_mbar": 1000.0}


def grid_body(configurations: int = 9) -> dict:
    """The paper's 3 × 3 variants (explicit volumes/leaks) + a reference, Δp 300–800 × Δp_min 100–790 by 10."""
    configs = [{"name": f"{n}x{d}", "diameter_mm": float(d), "cup_count": n, "dead_volume_cm3": 40.0 + 25.0 * n,
                "leak_rate_mbar_s": {30: 20.0, 40: 14.0, 50: 8.0}[d], "leak_reference_volume_cm3": 85.0}
               for n in (3, 4, 5) for d in (30, 40, 50)][:configurations]
    return {"configurations": configs,
            "reference": {"target_mbar": 600.0, "configuration": {"diameter_mm": 30.0, "cup_count": 3,
                                                                  "dead_volume_cm3": 115.0, "leak_rate_mbar_s": 20.0}},
            "target_mbar": {"start": 300.0, "stop": 800.0, "step": 10.0},
            "minimum_mbar": {"start": 100.0, "stop": 790.0, "step": 10.0},
            "process_time_s": 10.0, "suction_flow_l_min": 60.0, "air_consumption_l_min": 90.0, "max_vacuum_mbar": 850.0}


def _post(conn: http.client.HTTPConnection, path: str, payload: bytes, key: str = "") -> tuple[int, bytes]:
    """POST ``payload``; ``key`` is sent as X-API-Key (the grid is a compute operation)."""
    headers = {"Content-Type": "application/json", **({"X-API-Key": key} if key else {})}
    conn.request("POST", path, body=payload, headers=headers)
    resp = conn.getresponse()
    return resp.status, resp.read()


def drive(port: int, path: str, body: dict, concurrency: int, seconds: float, key: str = "") -> dict:
    """``concurrency`` threads, one keep-alive connection each, posting for ``seconds``."""
    payload = json.dumps(body).encode()
    latencies: list[list[float]] = [[] for _ in range(concurrency)]
    errors = [0] * concurrency
    start_gate = threading.Barrier(concurrency + 1)
    stop_at = [0.0]

    def worker(i: int) -> None:
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
        start_gate.wait()
        while time.perf_counter() < stop_at[0]:
            t0 = time.perf_counter()
            status, _ = _post(conn, path, payload, key)
            latencies[i].append(time.perf_counter() - t0)
            errors[i] += status != 200
        conn.close()

    threads = [threading.Thread(target=worker, args=(i,)) for i in range(concurrency)]
    for t in threads:
        t.start()
    stop_at[0] = time.perf_counter() + seconds
    t_start = time.perf_counter()
    start_gate.wait()
    for t in threads:
        t.join()
    elapsed = time.perf_counter() - t_start
    flat = sorted(x for lst in latencies for x in lst)
    return {"path": path, "concurrency": concurrency, "requests": len(flat), "errors": sum(errors),
            "seconds": elapsed, "rate": len(flat) / elapsed,
            "p50_ms": 1e3 * statistics.median(flat), "p99_ms": 1e3 * flat[min(len(flat) - 1, int(0.99 * len(flat)))]}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--concurrency", type=int, nargs="+", default=[1, 4, 16])
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)

    rows = []
    # the per-key compute limits would measure themselves, not the grid
    env = clean_env(GRIPDB_COMPUTE_RATE_PER_MIN="1000000", GRIPDB_COMPUTE_CONCURRENCY="16")
    # a throw-away SQLite data directory
    with tempfile.TemporaryDirectory(prefix="gripdb-bench-http-") as data_dir, \
            serve(data_dir, env=env, log_level="warning") as server:
        port = server.port
        # the answer must be the hand-checked one before anything is timed
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
        status, raw = _post(conn, "/v1/calculations/air-consumption", json.dumps(AIR).encode())
        answer = json.loads(raw)
        assert status == 200 and abs(answer["air_consumption_l"] - 2.0) < 1e-9, raw
        key = server.api_key()
        status, raw = _post(conn, "/v1/calculations/grid", json.dumps(grid_body()).encode(), key)
        assert status == 200, raw
        grid_cells = 10 * 51 * 70
        conn.close()

        drive(port, "/v1/calculations/air-consumption", AIR, 2, 1.0)              # warm-up
        for c in args.concurrency:
            rows.append(drive(port, "/v1/calculations/air-consumption", AIR, c, args.seconds))
        rows.append(drive(port, "/v1/calculations/grid", grid_body(), 2, args.seconds, key))

    print(f"gripdb serve, one uvicorn worker, loopback; nproc {os.cpu_count()}; client threads on the same machine")
    print(f"{'endpoint':40s} {'conc':>5s} {'requests':>9s} {'req/s':>9s} {'p50 ms':>8s} {'p99 ms':>8s} {'errors':>7s}")
    for r in rows:
        print(f"{r['path']:40s} {r['concurrency']:>5d} {r['requests']:>9d} {r['rate']:>9.1f} "
              f"{r['p50_ms']:>8.2f} {r['p99_ms']:>8.2f} {r['errors']:>7d}")
    print(f"(grid request: 10 configurations × 51 targets × 70 minima = {grid_cells:,} cells)")
    best = max(r["rate"] for r in rows if r["path"].endswith("air-consumption"))
    print(f"goal (air-consumption ≥ 300 req/s): {'met' if best >= 300 else 'NOT met'} (best {best:.0f} req/s)")
    if args.json:
        print(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The configurator page in the browser (issue 17 item 6): first meaningful paint and the time
from "upload" to "preview shown" for the example part, measured by the page itself
(``performance`` entries and the marks ``gripdb-ready``, ``gripdb-upload-start`` and
``gripdb-preview-shown`` that service/static/js sets), in Debian's headless chromium.

    .venv/bin/python -m bench.bench_page [--runs 5]

A fresh ``gripdb serve`` (own data directory, SQLite). Goals: page ready ≤ 1 s, preview ≤ 2 s.
The first upload of a fresh service finds the door stored with its default geometry, which the
first start computes while seeding it (gripdb.parts.seed.precompute_example_geometry); the later
ones read the same cache (what a user sees for a part already stored). Baseline, same run: the
same upload and preview.svg over plain HTTP (urllib), so the page's own share is the difference.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
import urllib.request
import uuid
from pathlib import Path

from bench.server import clean_env, serve

CHROMIUM = "/usr/bin/chromium"
GOAL_READY_S = 1.0
GOAL_PREVIEW_S = 2.0


def _http_upload_and_preview(server, door: Path) -> float:
    """Seconds for POST /v1/parts (multipart) + GET preview.svg over plain HTTP."""
    boundary = uuid.uuid4().hex
    body = (f"--{boundary}\r\nContent-Disposition: form-data; name=\"file\"; filename=\"door.stl\"\r\n"
            "Content-Type: application/octet-stream\r\n\r\n").encode() + door.read_bytes() + \
        f"\r\n--{boundary}\r\nContent-Disposition: form-data; name=\"mass_kg\"\r\n\r\n6\r\n--{boundary}\r\n" \
        f"Content-Disposition: form-data; name=\"roughness_rz_um\"\r\n\r\n2\r\n--{boundary}--\r\n".encode()
    start = time.perf_counter()
    request = urllib.request.Request(server.url + "/v1/parts", data=body, method="POST", headers={
        "X-API-Key": server.api_key(), "Content-Type": f"multipart/form-data; boundary={boundary}"})
    with urllib.request.urlopen(request, timeout=300) as response:
        part_id = json.load(response)["id"]
    with urllib.request.urlopen(f"{server.url}/v1/parts/{part_id}/preview.svg", timeout=300) as response:
        response.read()
    return time.perf_counter() - start


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="page loads and warm uploads (default 5)")
    args = parser.parse_args(argv)

    from playwright.sync_api import sync_playwright

    from gripdb.core.geometry.example_part import example_part_stl_bytes

    with tempfile.TemporaryDirectory(prefix="gripdb-bench-page-") as tmp:
        door = Path(tmp) / "example-door.stl"
        door.write_bytes(example_part_stl_bytes())
        door_mb = door.stat().st_size / 1e6
        with serve(Path(tmp) / "data", env=clean_env(GRIPDB_DASK_WORKERS="1")) as server, sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True)
            key = server.api_key()
            ready, paint, previews = [], [], []
            for run in range(args.runs + 1):
                context = browser.new_context(viewport={"width": 1280, "height": 800})
                context.add_init_script(f"sessionStorage.setItem('gripdb.apiKey', {key!r})")
                page = context.new_page()
                page.goto(server.url + "/")
                page.wait_for_selector("body[data-ready=true]")
                fcp = page.evaluate("() => performance.getEntriesByName('first-contentful-paint')[0]?.startTime ?? null")
                mark = page.evaluate("() => performance.getEntriesByName('gripdb-ready')[0].startTime")
                if run:           # the first load also warms the server's Python (imports, first queries)
                    paint.append(fcp / 1000)
                    ready.append(mark / 1000)
                page.get_by_label("Choose a file…").set_input_files(str(door))
                page.get_by_label("Mass, kg", exact=True).fill("6")
                page.get_by_label("Roughness Rz, µm", exact=True).fill("2")
                page.get_by_role("button", name="Upload the part").click()
                page.wait_for_selector("#preview-image", timeout=300_000)
                previews.append(page.evaluate("""() => performance.measure('p', 'gripdb-upload-start',
                    'gripdb-preview-shown').duration""") / 1000)
                context.close()
            browser.close()
            baseline = [_http_upload_and_preview(server, door) for _ in range(args.runs)]

    load = os.getloadavg()[0]
    first, warm = previews[0], previews[1:]
    rows = [
        ("first contentful paint", paint, GOAL_READY_S),
        ("page ready (parts and choices loaded)", ready, GOAL_READY_S),
        ("upload → preview shown, first upload of a new service", [first], GOAL_PREVIEW_S),
        ("upload → preview shown, later uploads", warm, GOAL_PREVIEW_S),
        ("baseline: the same upload + preview.svg over HTTP", baseline, None),
    ]
    print(f"configurator page, example door ({door_mb:.1f} MB STL), {args.runs} runs, headless chromium, load average {load:.1f} on {os.cpu_count()} cores")
    print(f"{'measure':52s} {'median s':>9s} {'min s':>7s} {'max s':>7s} {'goal s':>7s}  met")
    for name, values, goal in rows:
        med = statistics.median(values)
        met = "" if goal is None else ("yes" if med <= goal else "NO")
        print(f"{name:52s} {med:9.3f} {min(values):7.3f} {max(values):7.3f} {'' if goal is None else f'{goal:7.1f}':>7s}  {met}")
    print(f"the page's share of a cached upload → preview: {statistics.median(warm) / statistics.median(baseline):.2f} × "
          "the plain HTTP time")


if __name__ == "__main__":
    main()

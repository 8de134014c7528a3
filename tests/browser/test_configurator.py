"""The configurator page in a real browser (issue 17 item 5), at 1280 × 800 and at 390 × 844:
upload the example part, see its preview, run a small dimensioning with live progress, see the
best configuration and the heat map, the sortable table, the 2-D and 3-D layout and the
downloads, edit a data row with a stale ETag and see the 412 explained with the current values
offered, recalculate the stale result; keyboard reachability and labels checked with axe-core
(no violation of serious or critical impact). The page's figures are checked against the API's
own answers (what the page shows is what the service computed), never against the page itself.

The dimensionings are kept cheap for 2 shared cores: 2 × 2 (n, d) and 2 ejectors on the
desktop, one configuration on the phone, 20 robustness samples."""

from __future__ import annotations

import base64
import json
import re
import urllib.request

from playwright.sync_api import expect

from gripdb.core.geometry.example_part import example_part_stl_bytes
from tests.browser.conftest import AXE, VIEWPORTS, Shots
from tests.meshes import plate, stl_bytes

JOB_TIMEOUT_MS = 300_000


def _get(server, path: str):
    with urllib.request.urlopen(server.url + path, timeout=30) as response:
        return json.load(response), response.headers


def _patch(server, path: str, body: dict) -> dict:
    _, headers = _get(server, path)
    request = urllib.request.Request(server.url + path, data=json.dumps(body).encode(), method="PATCH",
                                     headers={"X-API-Key": server.api_key(), "Content-Type": "application/json",
                                              "If-Match": headers["ETag"]})
    with urllib.request.urlopen(request, timeout=30) as response:
        return json.load(response)


def _open(chromium, server, viewport: str):
    context = chromium.new_context(viewport=VIEWPORTS[viewport], device_scale_factor=1, base_url=server.url,
                                  reduced_motion="reduce")
    page = context.new_page()
    page.set_default_timeout(60_000)
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(server.url + "/")
    page.wait_for_selector("body[data-ready=true]")
    return context, page, errors


def _serious_axe_violations(page) -> list[dict]:
    if not page.evaluate("() => typeof window.axe !== 'undefined'"):
        page.add_script_tag(path=str(AXE))
    violations = page.evaluate("""async () => (await axe.run(document, {resultTypes: ['violations']})).violations
        .map(v => ({id: v.id, impact: v.impact, help: v.help, nodes: v.nodes.slice(0, 5).map(n => n.target.join(' '))}))""")
    return [v for v in violations if v["impact"] in ("serious", "critical")]


def _tab_stops(page, presses: int) -> list[str]:
    """The ids (or labels) of the elements Tab reaches from the top of the page, in order."""
    page.evaluate("() => { document.activeElement && document.activeElement.blur(); window.scrollTo(0, 0); }")
    stops = []
    for _ in range(presses):
        page.keyboard.press("Tab")
        stops.append(page.evaluate("""() => { const e = document.activeElement;
            return e.id || e.getAttribute('aria-label') || e.textContent.trim().slice(0, 40); }"""))
    return stops


def _give_key_when_asked(page, server):
    page.wait_for_selector("#key-dialog[open]")
    page.get_by_label("Key", exact=True).fill(server.api_key())
    page.get_by_role("button", name="Use this key").click()


def _no_horizontal_scroll(page):
    width = page.evaluate("() => document.documentElement.scrollWidth")
    assert width <= page.viewport_size["width"], f"the page is {width} px wide in a {page.viewport_size['width']} px viewport"


def _run_task(page, *, cup_counts: str, diameters: list[int], ejectors: list[int], samples: int = 20):
    page.get_by_label("Cup counts").fill(cup_counts)
    for box in page.locator('input[name="diameters_mm"]').all():
        box.set_checked(int(float(box.get_attribute("value"))) in diameters)
    for box in page.locator('input[name="ejector_ids"]').all():
        box.set_checked(int(box.get_attribute("value")) in ejectors)
    page.get_by_label("Robustness samples").fill(str(samples))
    page.get_by_role("button", name="Run the dimensioning").click()


def _wait_for_progress_then_result(page, shots):
    page.wait_for_selector("#step-job:not([hidden])")
    # the live bar: a progress event moved it (or the small job already ended)
    page.wait_for_function("() => document.querySelector('#job-progress').value > 0 || document.body.dataset.result === 'shown'",
                           timeout=JOB_TIMEOUT_MS)
    shots("progress", locator=page.locator("#step-job"))
    page.wait_for_selector("body[data-result=shown]", timeout=JOB_TIMEOUT_MS)
    assert page.locator("#job-progress").evaluate("e => e.value") == 1
    return page.locator("#job-id").inner_text().strip()


def _check_best_against_the_api(page, server, job_id: str) -> dict:
    job, _ = _get(server, f"/v1/dimensionings/{job_id}?view=summary")
    assert job["status"] == "succeeded"
    best = job["result"]["best"]
    assert best is not None, job["result"]["warnings"]
    card = page.locator("#best").inner_text()
    assert f"{best['cup_count']} × {best['diameter_mm']:g} mm" in card
    assert best["ejector_name"] in card
    assert f"{best['target_mbar']:,.0f} mbar" in card and f"{best['minimum_mbar']:,.0f} mbar" in card
    assert f"{best['air_consumption_l']:.3g}" in card
    assert f"{job['result']['savings']['vs_continuous_percent']:.1f} %" in card
    return job


def _check_heat_map(page, job: dict):
    best = job["result"]["best"]
    canvas = page.locator("#heatmap")
    canvas.scroll_into_view_if_needed()
    # the keyboard: focusing the map puts the cursor on the chosen cell
    canvas.focus()
    tip = page.locator("#heat-tip")
    assert "(the chosen cell)" in tip.inner_text()
    assert f"Δp {best['target_mbar']:,.0f} mbar, Δp_min {best['minimum_mbar']:,.0f} mbar" in tip.inner_text()
    page.keyboard.press("ArrowUp")
    assert "(the chosen cell)" not in tip.inner_text()
    # hovering the top left corner: a low Δp with the highest Δp_min, which is not below it
    box = canvas.bounding_box()
    page.mouse.move(box["x"] + 66, box["y"] + 16)
    assert "not feasible, no hysteresis: Δp_min is not below Δp" in tip.inner_text()
    # the map is drawn: the canvas holds the viridis cells and the greys
    colours = canvas.evaluate("""c => { const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
        const s = new Set(); for (let i = 0; i < d.length; i += 4 * 7) s.add(d[i] << 16 | d[i + 1] << 8 | d[i + 2]); return s.size; }""")
    assert colours > 20


def _check_sorting(page):
    table = page.locator("#config-table")
    table.get_by_role("button", name="n", exact=True).click()
    assert table.locator("th[aria-sort=ascending]").inner_text().startswith("n")
    values = [int(t) for t in table.locator("tbody tr td:nth-child(2)").all_inner_texts()]
    assert values == sorted(values)
    table.get_by_role("button", name="n", exact=True).click()
    values = [int(t) for t in table.locator("tbody tr td:nth-child(2)").all_inner_texts()]
    assert values == sorted(values, reverse=True)


def _check_3d(page, shots, job: dict):
    page.get_by_role("tab", name="3-D view").click()
    page.wait_for_selector("#viewer[data-state=loaded]", timeout=120_000)
    # the part and one mesh per cup (the GLB's own structure: gripdb/reports)
    assert int(page.locator("#viewer").get_attribute("data-meshes")) >= 2
    canvas = page.locator("#viewer canvas")
    distinct = canvas.evaluate("""c => { const t = document.createElement('canvas'); t.width = c.width; t.height = c.height;
        const g = t.getContext('2d'); g.drawImage(c, 0, 0); const d = g.getImageData(0, 0, t.width, t.height).data;
        const s = new Set(); for (let i = 0; i < d.length; i += 4 * 13) s.add(d[i] << 16 | d[i + 1] << 8 | d[i + 2]); return s.size; }""")
    assert distinct > 20, "the 3-D canvas is blank"
    shots("3d-view", locator=page.locator("#layout-3d"))
    # orbiting: a drag changes the picture
    before = canvas.screenshot()
    box = canvas.bounding_box()
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.mouse.down()
    page.mouse.move(box["x"] + box["width"] / 2 + 120, box["y"] + box["height"] / 2 + 40, steps=8)
    page.mouse.up()
    page.wait_for_timeout(400)
    assert canvas.screenshot() != before


def _check_downloads(page, job_id: str):
    hrefs = page.locator("#downloads a").evaluate_all("as => as.map(a => a.getAttribute('href'))")
    base = f"/v1/dimensionings/{job_id}"
    assert hrefs == [f"{base}/report.svg", f"{base}/report.png", f"{base}/layout.glb", f"{base}/layout.stl", base]
    types = {}
    for href in hrefs:
        response = page.request.get(href)
        assert response.status == 200, href
        types[href] = response.headers["content-type"]
    assert types[f"{base}/report.png"] == "image/png" and types[f"{base}/layout.glb"] == "model/gltf-binary"
    assert types[f"{base}/report.svg"].startswith("image/svg+xml") and types[base].startswith("application/json")


def _check_412(page, server, shots, table_label: str, table: str, row_id: int, field: str, theirs: str, mine: str):
    page.get_by_role("link", name="Data tables").click()
    page.get_by_label("Table", exact=True).select_option(label=table_label)
    page.wait_for_selector(f"#data-grid tr[data-id='{row_id}']")
    page.get_by_label("Filter", exact=True).fill("zzz-no-such-text")
    assert "No row matches the filter." in page.locator("#data-grid").inner_text()
    page.get_by_label("Filter", exact=True).fill("")
    page.locator(f"#data-grid tr[data-id='{row_id}'] button").click()
    page.wait_for_selector("#edit-dialog[open]")
    opened = page.locator("#h-edit").inner_text()
    # someone else changes the row meanwhile: the ETag the page holds is stale now
    changed = _patch(server, f"/v1/{table}/{row_id}", {field: theirs})
    page.locator(f"#edit-{field}").fill(mine)
    page.get_by_role("button", name="Save", exact=True).click()
    conflict = page.locator("#edit-conflict")
    conflict.wait_for(state="visible")
    text = conflict.inner_text()
    assert "Someone changed this row while you were editing it" in text and "Nothing was saved" in text
    assert f"the table now has version {changed['version']}" in text
    assert theirs in conflict.locator(".current-value").all_inner_texts()
    shots("412-explained")
    violations = _serious_axe_violations(page)
    assert violations == [], violations
    # the row is as the other writer left it: nothing of ours was written
    assert _get(server, f"/v1/{table}/{row_id}")[0][field] == theirs
    page.get_by_role("button", name="Take the current values").click()
    assert page.locator(f"#edit-{field}").input_value() == theirs
    assert f"version {changed['version']}" in page.locator("#h-edit").inner_text() != opened
    page.locator(f"#edit-{field}").fill(mine)
    page.get_by_role("button", name="Save", exact=True).click()
    page.wait_for_function("() => !document.querySelector('#edit-dialog').open")
    expect(page.locator("#data-message")).to_contain_text(f"now version {changed['version'] + 1}")
    assert _get(server, f"/v1/{table}/{row_id}")[0][field] == mine


def test_the_configurator_at_1280x800(chromium, page_server):
    server = page_server
    context, page, errors = _open(chromium, server, "desktop")
    shots = Shots(page, "desktop")
    shots("start")
    assert _serious_axe_violations(page) == []

    # upload the example part, first with a mass other than the stored part's: the 409 next to the mass
    door = server.data_dir.parent / "example-door.stl"
    door.write_bytes(example_part_stl_bytes())
    page.get_by_label("Choose a file…").set_input_files(str(door))
    page.get_by_label("Mass, kg", exact=True).fill("7")
    page.get_by_label("Roughness Rz, µm", exact=True).fill("2")
    page.get_by_role("button", name="Upload the part").click()
    _give_key_when_asked(page, server)
    mass_problem = page.locator('.field-problem[data-field="mass_kg"]')
    mass_problem.wait_for(state="visible")
    assert mass_problem.inner_text() == "Part 1 (the same bytes) has 6.0 (you gave 7)."
    assert page.get_by_label("Mass, kg", exact=True).get_attribute("aria-invalid") == "true"
    shots("upload-409-next-to-the-field")
    page.get_by_label("Mass, kg", exact=True).fill("6")
    page.get_by_role("button", name="Upload the part").click()
    page.wait_for_selector("#preview-image", timeout=120_000)
    assert mass_problem.is_hidden()
    assert "example car door" in page.locator("#preview-name").inner_text() or "example-door" in page.locator("#preview-name").inner_text()
    shots("preview")

    # a task the service refuses: the 422 is shown next to the cup counts, in plain words
    page.get_by_label("Cup counts").fill("0, 3")
    page.get_by_role("button", name="Run the dimensioning").click()
    cups_problem = page.locator('.field-problem[data-field="cup_counts"]')
    cups_problem.wait_for(state="visible")
    assert cups_problem.inner_text() == "The cup counts #1 must be at least 1 (you gave 0)."
    shots("task-422-next-to-the-field")

    _run_task(page, cup_counts="3, 4", diameters=[30, 40], ejectors=[1, 2])
    job_id = _wait_for_progress_then_result(page, shots)
    assert cups_problem.is_hidden()
    shots("result", full_page=True)
    job = _check_best_against_the_api(page, server, job_id)
    assert page.locator("#config-table tbody tr").count() == len(job["result"]["configurations"]) == 8
    _check_heat_map(page, job)
    shots("heat-map", locator=page.locator("#h-heat").locator(".."))
    _check_sorting(page)
    page.locator("#layout-2d img").wait_for()
    shots("layout-2d", locator=page.locator("#layout-2d"))
    _check_3d(page, shots, job)
    _check_downloads(page, job_id)

    violations = _serious_axe_violations(page)
    assert violations == [], violations
    stops = _tab_stops(page, 160)
    for needed in ("part-file", "part-name", "part-mass", "upload-button", "part-select", "part-use", "task-cups",
                   "ref-p", "run-button", "heat-config", "heatmap", "tab-3d", "viewer"):
        assert needed in stops, f"{needed} is not reachable with Tab: {stops}"
    assert any(s.startswith("Show the heat map of") for s in stops)

    # a data row edited with a stale ETag; the edit also makes the job's result stale
    _check_412(page, server, shots, "Grippers (suction cups)", "grippers", 1, "material", "EPDM", "silicone")
    page.get_by_role("link", name="Past jobs").click()
    row = page.locator(f"#jobs-table tr[data-job='{job_id}']")
    row.wait_for()
    assert "stale" in row.inner_text()
    assert _get(server, f"/v1/dimensionings/{job_id}?view=summary")[0]["stale"] is True
    shots("past-jobs-stale")
    row.get_by_role("button", name="Recalculate the job of", exact=False).click()      # this job only
    page.wait_for_function("() => /Recalculation succeeded/.test(document.querySelector('#jobs-message').textContent)",
                           timeout=JOB_TIMEOUT_MS)
    assert "current" in row.inner_text()
    assert _get(server, f"/v1/dimensionings/{job_id}?view=summary")[0]["stale"] is False
    shots("past-jobs-recalculated")
    row.get_by_role("button").click()
    page.wait_for_selector("#step-result:not([hidden])")
    assert page.locator("#result-stale").is_hidden()

    _check_csv(page, server, shots)
    assert errors == [], errors
    assert page.locator("#global-problem").is_hidden(), page.locator("#global-problem").inner_text()
    context.close()


def _check_csv(page, server, shots):
    """Export the grippers as CSV, change one cell, import it back; a bad file is explained by row
    and column and changes nothing."""
    page.get_by_role("link", name="Data tables").click()
    page.get_by_label("Table", exact=True).select_option(label="Grippers (suction cups)")
    page.wait_for_selector("#data-grid tr[data-id='2']")
    export = page.get_by_role("link", name="Export CSV")
    assert export.get_attribute("href") == "/v1/grippers?format=csv"
    response = page.request.get(export.get_attribute("href"))
    assert response.status == 200 and response.headers["content-type"].startswith("text/csv")
    text = response.text()
    assert int(response.headers["x-total-count"]) == len(text.strip().splitlines()) - 1 == 4
    assert ",SAB 40,SAB,circular,40.0,,4.4,NBR," in text
    changed = server.data_dir.parent / "grippers.csv"
    changed.write_text(text.replace(",SAB 40,SAB,circular,40.0,,4.4,NBR,", ",SAB 40,SAB,circular,40.0,,4.4,FKM,"))
    page.locator("#data-import-file").set_input_files(str(changed))
    expect(page.locator("#data-message")).to_contain_text("Imported grippers.csv: 4 rows, 0 created, 1 updated, 3 unchanged")
    assert _get(server, "/v1/grippers/2")[0]["material"] == "FKM"
    assert "FKM" in page.locator("#data-grid tr[data-id='2']").inner_text()
    bad = server.data_dir.parent / "bad.csv"
    bad.write_text("name,diameter_mm\nSAB 30,abc\n")
    page.locator("#data-import-file").set_input_files(str(bad))
    problem = page.locator("#data-problem")
    problem.wait_for(state="visible")
    assert problem.inner_text().startswith("bad.csv was not imported (nothing changed). Please check the input.")
    text = problem.inner_text()
    assert "Row 2, column diameter_mm: must be a number" in text and "(you gave abc)." in text, text
    assert page.locator("#data-message").inner_text() == ""
    assert _get(server, "/v1/grippers/1")[0]["diameter_mm"] == 30.0
    shots("csv-import-problem")


def test_the_configurator_at_390x844(chromium, page_server):
    server = page_server
    context, page, errors = _open(chromium, server, "phone")
    shots = Shots(page, "phone")
    shots("start", full_page=True)
    _no_horizontal_scroll(page)
    assert _serious_axe_violations(page) == []

    # drag and drop a new part (a 400 × 300 mm plate) onto the drop zone
    encoded = base64.b64encode(stl_bytes(plate())).decode()
    page.evaluate("""encoded => { const bytes = Uint8Array.from(atob(encoded), c => c.charCodeAt(0));
        const transfer = new DataTransfer(); transfer.items.add(new File([bytes], 'plate.stl', {type: 'model/stl'}));
        document.querySelector('#dropzone').dispatchEvent(new DragEvent('drop', {dataTransfer: transfer, bubbles: true, cancelable: true})); }""",
                  encoded)
    assert "plate.stl" in page.locator("#file-chosen").inner_text()
    assert page.get_by_label("Name", exact=True).input_value() == "plate"
    page.get_by_label("Mass, kg", exact=True).fill("1.5")
    page.get_by_role("button", name="Upload the part").click()
    _give_key_when_asked(page, server)
    page.wait_for_selector("#preview-image", timeout=120_000)
    part_id = int(re.search(r"part (\d+)", page.locator("#preview-name").inner_text()).group(1))
    assert _get(server, f"/v1/parts/{part_id}")[0]["name"] == "plate"
    shots("preview", full_page=True)
    _no_horizontal_scroll(page)

    # load mode (case I, the part's 1.5 kg); the plate has no roughness: the service's 422 is shown
    # next to the task's roughness field
    page.get_by_label("A load case").check()
    assert page.locator("#mode-reference").is_hidden() and page.get_by_label("Load case", exact=True).is_visible()
    # the nominal layout only (0 samples, the paper's rule): the robust requirement of a rigid load on
    # this plate's perturbed 3-cup layouts is above any vacuum
    _run_task(page, cup_counts="3", diameters=[30], ejectors=[1], samples=0)
    roughness_problem = page.locator('#task-form .field-problem[data-field="roughness_rz_um"]')
    roughness_problem.wait_for(state="visible")
    assert roughness_problem.inner_text() == "This is required."
    assert "the leakage table is keyed by roughness" in page.locator("#task-form .form-problem").inner_text()
    shots("task-422-roughness", locator=page.locator("#step-task"))
    page.get_by_label("Roughness Rz, µm (empty: the part's)").fill("2")
    page.get_by_role("button", name="Run the dimensioning").click()
    job_id = _wait_for_progress_then_result(page, shots)
    shots("result", full_page=True)
    _no_horizontal_scroll(page)
    job = _check_best_against_the_api(page, server, job_id)
    assert job["part_id"] == part_id and job["result"]["mode"] == "load" and job["request"]["load"]["load_case"] == "I"
    assert job["result"]["savings"]["vs_reference_percent"] is None
    assert "Savings vs the reference\n–" in page.locator("#best").inner_text()
    _check_heat_map(page, job)
    shots("heat-map", locator=page.locator("#h-heat").locator(".."))
    _check_3d(page, shots, job)
    _no_horizontal_scroll(page)
    violations = _serious_axe_violations(page)
    assert violations == [], violations

    _check_412(page, server, shots, "Ejectors", "ejectors", 1, "source", "measured by the lab, 2026",
               "datasheet value")
    _no_horizontal_scroll(page)
    assert errors == [], errors
    assert page.locator("#global-problem").is_hidden(), page.locator("#global-problem").inner_text()
    context.close()

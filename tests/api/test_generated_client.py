"""An integrator's client (issue 16): openapi-python-client generates a client from the OpenAPI
document a running server serves, without a single warning, and a short script drives a whole
job with it by attributes alone: upload a part, queue a job, poll it, read the result, fetch the
grid, the preview, the report and the layout, import a CSV.

Before, the job's result, provenance and request came back as bare dicts, the previews were
declared as JSON (the client called ``.json()`` on PNG bytes), the reports and layouts had no
schema (the generator dropped them), the CSV imports were missing, and 480 of the 582 generated
classes were copies of the problem document.

The generator reads only JSON, text, forms and ``application/octet-stream``; the service's files
are declared under their own media types (``image/png``, ``model/gltf-binary``, ``text/csv``, …)
with a binary schema, so the generator is told to treat those as bytes (``content_type_overrides``,
its documented way). That is the only configuration an integrator needs."""

from __future__ import annotations

import importlib
import io
import os
import socket
import subprocess
import sys
import time

import attrs
import httpx
import pytest

from tests.conftest import API_KEY, wipe
from tests.meshes import plate, stl_bytes

PACKAGE = "gripdb_client"
#: the generator's configuration: files under their media types are bytes; no formatter run
GENERATOR_CONFIG = """\
post_hooks: []
content_type_overrides:
  text/csv: application/octet-stream
  image/png: application/octet-stream
  image/svg+xml: application/octet-stream
  model/gltf-binary: application/octet-stream
  model/stl: application/octet-stream
"""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def server(database_url, engine, tmp_path):
    """``gripdb serve`` in a process of its own on a free port, on this run's database (emptied
    first: the server seeds the default data and the example part as on a first start)."""
    wipe(engine)
    engine.dispose()
    port = _free_port()
    env = {**os.environ, "GRIPDB_DATA_DIR": str(tmp_path / "data"), "GRIPDB_DATABASE_URL": database_url,
           "GRIPDB_API_KEYS": API_KEY, "GRIPDB_DASK_WORKERS": "2", "GRIPDB_DASK_PROCESSES": "false",
           "GRIPDB_COMPUTE_RATE_PER_MIN": "1000", "GRIPDB_COMPUTE_CONCURRENCY": "10"}
    log = open(tmp_path / "server.log", "w")
    proc = subprocess.Popen([sys.executable, "-m", "service.cli", "serve", "--host", "127.0.0.1",
                             "--port", str(port), "--log-level", "warning"], env=env, stdout=log, stderr=log)
    base_url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 60
        while True:
            assert proc.poll() is None, (tmp_path / "server.log").read_text()
            try:
                if httpx.get(base_url + "/readyz", timeout=2).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            assert time.monotonic() < deadline, "the server did not become ready in 60 s"
            time.sleep(0.2)
        yield base_url
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        log.close()
        wipe(engine)


@pytest.fixture
def generated(server, tmp_path):
    """The client package generated from the served document, imported (the generator's output
    is a plain package: on sys.path, not installed)."""
    spec = tmp_path / "openapi.json"
    spec.write_bytes(httpx.get(server + "/openapi.json").content)
    config = tmp_path / "generator.yaml"
    config.write_text(GENERATOR_CONFIG)
    run = subprocess.run([sys.executable, "-m", "openapi_python_client", "generate", "--path", str(spec),
                          "--output-path", str(tmp_path / PACKAGE), "--meta", "none", "--config", str(config),
                          "--fail-on-warning"], capture_output=True, text=True, timeout=120)
    output = run.stdout + run.stderr
    assert run.returncode == 0 and "warning" not in output.lower(), output
    sys.path.insert(0, str(tmp_path))
    try:
        yield importlib.import_module(PACKAGE)
    finally:
        sys.path.remove(str(tmp_path))
        for name in [n for n in sys.modules if n == PACKAGE or n.startswith(PACKAGE + ".")]:
            del sys.modules[name]


def undeclared_fields(value, path="result") -> list[str]:
    """Every field the server sent that the generated models do not declare: the
    ``additional_properties`` of the models that have declared fields (the ones without, such
    as a GeoJSON ``properties`` object, are maps by design)."""
    found = []
    if attrs.has(type(value)):
        declared = [f.name for f in attrs.fields(type(value)) if f.name != "additional_properties"]
        extra = getattr(value, "additional_properties", {})
        if declared and extra:
            found += [f"{path}.{key}" for key in extra]
        for name in declared:
            found += undeclared_fields(getattr(value, name), f"{path}.{name}")
    elif isinstance(value, list):
        for i, item in enumerate(value[:3]):
            found += undeclared_fields(item, f"{path}[{i}]")
    return found


def test_a_generated_client_drives_a_whole_job_by_attributes(generated, server):
    models = importlib.import_module(PACKAGE + ".models")
    types = importlib.import_module(PACKAGE + ".types")

    def operation(name: str):
        return importlib.import_module(f"{PACKAGE}.api.{name}")

    create_part, get_part_geometry, get_part_preview_png = (
        operation(f"parts.{n}") for n in ("create_part", "get_part_geometry", "get_part_preview_png"))
    create_dimensioning, get_dimensioning, get_grid, get_report_png, get_layout_glb = (
        operation(f"dimensionings.{n}") for n in ("create_dimensioning", "get_dimensioning", "get_dimensioning_grid",
                                                  "get_dimensioning_report_png", "get_dimensioning_layout_glb"))
    import_surface_classes = operation("surface_classes.import_surface_classes")

    # the key goes in X-API-Key (the document's apiKey scheme), not Authorization: Bearer
    client = generated.AuthenticatedClient(base_url=server, token=API_KEY, prefix="", auth_header_name="X-API-Key",
                                           raise_on_unexpected_status=True, timeout=httpx.Timeout(60.0))
    with client as c:
        part = create_part.sync(client=c, body=models.BodyCreatePart(
            file=types.File(payload=io.BytesIO(stl_bytes(plate())), file_name="plate.stl"),
            units=models.BodyCreatePartUnits.MM, roughness_rz_um=2.0, mass_kg=3.0, name="plate"))
        assert isinstance(part, models.PartOut) and part.face_count == 2 * 40 * 30
        geometry = get_part_geometry.sync(part.id, client=c, diameter_mm=30.0)
        assert isinstance(geometry, models.PartGeometry)
        # the plate is 400 × 300 mm: its projected area, and its outline as a GeoJSON feature
        assert geometry.projected_area_mm2 == pytest.approx(400 * 300, rel=1e-3)
        assert geometry.outline.type_ == "Feature" and geometry.surface_classes.plane > 0

        request = models.DimensioningRequest(
            part_id=part.id, cup_counts=[3, 4], diameters_mm=[30.0, 40.0],
            reference=models.ReferenceSpec(cup_count=3, diameter_mm=30.0, target_mbar=600.0),
            pressure_grid=models.PressureGrid(target_mbar=models.PressureRange(start=300, stop=800, step=50),
                                              minimum_mbar=models.PressureRange(start=100, stop=750, step=50)),
            process_time_s=5.0, ga=models.GASpec(population=24, generations=30, stall_generations=10),
            segmentation_variants=2, robustness_samples=50)
        queued = create_dimensioning.sync_detailed(client=c, body=request)
        assert queued.status_code == 202 and isinstance(queued.parsed, models.JobOut)
        job_id = queued.parsed.id
        assert queued.headers["Location"] == f"/v1/dimensionings/{job_id}"
        wait_s = int(queued.headers["Retry-After"])
        assert queued.parsed.request.cup_counts == [3, 4] and queued.parsed.request.ga.population == 24

        # poll the summary as Retry-After says (shortened: the test has a budget)
        deadline = time.monotonic() + 120
        while True:
            job = get_dimensioning.sync(job_id, client=c, view=models.ResultView.SUMMARY)
            assert isinstance(job, models.JobOut)
            if job.status in (models.JobStatus.SUCCEEDED, models.JobStatus.FAILED):
                break
            # the tasks exist once the job runs: 2 × 2 candidates and the reference
            assert job.progress.total == (5 if job.status == models.JobStatus.RUNNING else 0)
            assert 0 <= job.progress.done <= job.progress.total
            assert time.monotonic() < deadline, "the job did not finish"
            time.sleep(min(wait_s, 0.5))
        assert job.status == models.JobStatus.SUCCEEDED, job.error
        assert job.progress.stage == models.JobStage.REPORT and job.progress.done == 5
        assert job.created_at.tzinfo is not None and job.finished_at >= job.created_at   # dates are datetimes

        result = job.result
        best = result.best
        assert result.mode == models.JobMode.REFERENCE
        assert best.cup_count in (3, 4) and best.diameter_mm in (30.0, 40.0)
        assert best.minimum_mbar < best.target_mbar and best.hysteresis_mbar == best.target_mbar - best.minimum_mbar
        assert best.ejector_model in (models.EjectorModel.CONSTANT, models.EjectorModel.CURVE)
        assert best.robustness.samples == 50 and 0 <= best.robustness.share <= 1
        assert result.savings.vs_reference_percent == pytest.approx(
            100 * (1 - best.air_consumption_l / result.reference.air_consumption_l))
        assert job.provenance.code_version and job.provenance.seed == 0
        assert job.provenance.parameters.cup_counts == [3, 4]
        assert job.provenance.geometry_parameters.edge_margin_mm == geometry.parameters.edge_margin_mm
        chosen = [i for i, cfg in enumerate(result.configurations) if cfg.feasible and cfg.cup_count == best.cup_count
                  and cfg.diameter_mm == best.diameter_mm and cfg.ejector_id == best.ejector_id]
        assert len(chosen) == 1 and result.configurations[chosen[0]].grid is None     # the summary
        assert len(result.configurations[chosen[0]].placement.cups) == best.cup_count
        assert result.configurations[chosen[0]].placement.cups[0].surface_class == models.SurfaceClass.PLANE
        assert undeclared_fields(job) == []

        # one configuration's grid: the best cell is its least feasible air consumption
        grid = get_grid.sync(job_id, chosen[0], client=c)
        assert isinstance(grid, models.ConfigurationGrid)
        cells = [(air, t, m) for t, row_air, row_ok in zip(grid.target_mbar, grid.air_consumption_l, grid.feasible)
                 for m, air, ok in zip(grid.minimum_mbar, row_air, row_ok) if ok]
        assert min(cells) == (best.air_consumption_l, best.target_mbar, best.minimum_mbar)
        assert all(reason == models.ConfigurationGridReasonItemItem.OK
                   for row_ok, row in zip(grid.feasible, grid.reason) for ok, reason in zip(row_ok, row) if ok)

        # the pictures and the layout, as files
        preview = get_part_preview_png.sync(part.id, client=c)
        report = get_report_png.sync(job_id, client=c)
        glb = get_layout_glb.sync(job_id, client=c)
        for picture in (preview, report):
            assert isinstance(picture, types.File) and picture.payload.read(8) == b"\x89PNG\r\n\x1a\n"
        assert glb.payload.read(4) == b"glTF"

        # a CSV import, its text/csv body sent as a file
        csv = c.get_httpx_client().get("/v1/surface-classes", params={"format": "csv"}).content
        summary = import_surface_classes.sync(
            client=c, body=types.File(payload=io.BytesIO(csv), file_name="surface-classes.csv"),
            mode=models.ImportMode.UPSERT)
        assert isinstance(summary, models.ImportSummary) and summary.unchanged == summary.rows == 6

        # a problem comes back as the one Problem model with typed errors
        missing = get_dimensioning.sync("no-such-job", client=c)
    assert isinstance(missing, models.Problem) and missing.status == 404
    assert missing.errors[0].field == "id" and missing.errors[0].value == "no-such-job"

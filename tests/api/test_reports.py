"""Reports of a dimensioning (figure as SVG/PNG, layout as GLB/STL), checked against the job's
result and against geometry worked out here: cup circles measured in the SVG with its own
scale bar, cylinders measured vertex by vertex in the STL."""

from __future__ import annotations

import io
import re
import uuid
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import trimesh
from PIL import Image

from gripdb.core.geometry.params import GeometryParams
from gripdb.models import Dimensioning, DimensioningResult
from gripdb.reports import layout
from tests.api.test_dimensionings_api import job_body, plate_part, wait_done  # noqa: F401  (plate_part: fixture)
from tests.conftest import WRITE
from tests.meshes import plate

SVG = "{http://www.w3.org/2000/svg}"
PROBLEM = "application/problem+json"
ENDPOINTS = ("report.svg", "report.png", "layout.glb", "layout.stl")
PLATE_FACES = 2 * 40 * 30            # tests.meshes.plate(): 400 × 300 mm in 10 mm squares, two triangles each
SECTIONS = 48                         # the layout's default cylinder resolution
CYLINDER_FACES = 2 * SECTIONS + 2 * SECTIONS   # side: one quad (two triangles) per section; caps: one fan each
CUP_HEIGHT_MM = 20.0


@pytest.fixture
def finished(client, plate_part):  # noqa: F811  (the imported fixture)
    body = job_body(plate_part, cup_counts=[3, 4], diameters_mm=[30.0, 40.0], robustness_samples=0)
    resp = client.post("/v1/dimensionings", json=body, headers=WRITE)
    assert resp.status_code == 202, resp.text
    job = wait_done(client, resp.json()["id"])
    assert job["status"] == "succeeded", job["error"]
    assert job["result"]["best"] is not None
    return job


def chosen(result):
    best = result["best"]
    matches = [c for c in result["configurations"] if c["feasible"] and c["cup_count"] == best["cup_count"]
               and c["gripper_id"] == best["gripper_id"] and c["ejector_id"] == best["ejector_id"]]
    assert len(matches) == 1
    return matches[0]


# ---------------------------------------------------------------------------- SVG measurement
_TOKEN = re.compile(r"[MLCQZz]|-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?")


def path_points(d: str) -> np.ndarray:
    """Segment end points (k, 2) of an SVG path of M/L/C commands (absolute, as matplotlib writes)."""
    tokens, points, i = _TOKEN.findall(d), [], 0
    while i < len(tokens):
        cmd = tokens[i]
        i += 1
        size = {"M": 2, "L": 2, "C": 6, "Q": 4}.get(cmd, 0)
        while size and i < len(tokens) and not tokens[i].isalpha():
            vals = [float(v) for v in tokens[i:i + size]]
            points.append(vals[-2:])
            i += size
    return np.array(points)


def element(root, gid):
    found = root.findall(f".//*[@id='{gid}']")
    assert len(found) == 1, gid
    return found[0]


def test_report_svg_draws_the_best_layout_to_scale(client, finished):
    result = finished["result"]
    cfg = chosen(result)
    cups, d = cfg["placement"]["cups"], result["best"]["diameter_mm"]
    resp = client.get(f"/v1/dimensionings/{finished['id']}/report.svg")
    assert resp.status_code == 200, resp.text
    assert resp.headers["content-type"].startswith("image/svg+xml")
    root = ET.fromstring(resp.content)
    assert root.tag == SVG + "svg"
    ids = [e.get("id") for e in root.iter() if e.get("id")]
    # one circle per cup of the best layout, nothing more
    assert sorted(i for i in ids if re.fullmatch(r"cup-\d+", i)) == sorted(f"cup-{k}" for k in range(1, len(cups) + 1))
    assert len(cups) == result["best"]["cup_count"]
    # scale: the scale bar's length in SVG units against the length its label states in mm
    texts = ["".join(t.itertext()).strip() for t in root.iter(SVG + "text")]
    labels = [float(m.group(1)) for t in texts if (m := re.fullmatch(r"(\d+(?:\.\d+)?) mm", t))]
    assert len(labels) == 1
    bar = path_points(element(root, "scale-bar").find(f".//{SVG}path").get("d"))
    px_per_mm = abs(bar[-1, 0] - bar[0, 0]) / labels[0]
    assert abs(bar[-1, 1] - bar[0, 1]) < 1e-6
    # the centre of mass (frame origin) marker: a <use> at its position
    com = element(root, "center-of-mass").find(f".//{SVG}use")
    origin = np.array([float(com.get("x")), float(com.get("y"))])
    for k, cup in enumerate(cups, start=1):
        pts = path_points(element(root, f"cup-{k}").find(f".//{SVG}path").get("d"))
        if np.allclose(pts[0], pts[-1]):
            pts = pts[:-1]                                          # the closing point repeats the first
        assert len(pts) >= 8
        centre = pts.mean(axis=0)                                   # end points spread evenly round the circle
        radius_px = np.linalg.norm(pts - centre, axis=1)
        assert np.ptp(radius_px) < 0.01 * radius_px.mean()          # a circle ...
        assert 2 * radius_px.mean() / px_per_mm == pytest.approx(d, rel=0.01)   # ... of diameter d
        x_mm, y_mm = (centre - origin) / px_per_mm * np.array([1.0, -1.0])      # SVG y points down
        assert x_mm == pytest.approx(cup["frame_xy_mm"][0], abs=0.5)
        assert y_mm == pytest.approx(cup["frame_xy_mm"][1], abs=0.5)
    # (b) and (c) are there, with units on the axes
    for gid in ("air-consumption", "best-cell", "part-outline"):
        element(root, gid)
    assert any(i.startswith("inadmissible-") for i in ids)
    n_bars = len({(c["cup_count"], c["gripper_id"]) for c in result["configurations"]})
    assert len([i for i in ids if i.startswith("bar-")]) == n_bars == 4
    for label in ("Δp (target vacuum) / mbar", "Δp − Δp_min (hysteresis) / mbar", "x, grip frame / mm",
                  "least air consumption C per cycle / l"):
        assert label in texts
    # deterministic: the same result gives the same document
    assert client.get(f"/v1/dimensionings/{finished['id']}/report.svg").content == resp.content


def test_report_png_decodes(client, finished):
    resp = client.get(f"/v1/dimensionings/{finished['id']}/report.png")
    assert resp.status_code == 200 and resp.headers["content-type"] == "image/png"
    image = Image.open(io.BytesIO(resp.content))
    assert image.format == "PNG"
    width, height = image.size
    assert 1200 <= width <= 4000 and 400 <= height <= 2000 and width > height
    pixels = np.asarray(image.convert("RGB"))
    assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 50      # drawn, not blank


def assert_cylinder(triangles: np.ndarray, position, normal, diameter_mm, height_mm=CUP_HEIGHT_MM, tol=1e-3):
    """A closed cylinder standing on ``position`` with its axis along ``normal`` (unit)."""
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    pts = np.unique(triangles.reshape(-1, 3).round(5), axis=0) - np.asarray(position, float)
    along = pts @ n                                                   # height of each vertex above the surface
    radial = np.linalg.norm(pts - np.outer(along, n), axis=1)         # distance from the axis
    assert along.min() == pytest.approx(0.0, abs=tol) and along.max() == pytest.approx(height_mm, abs=tol)
    assert set(np.round(along / height_mm, 3)) <= {0.0, 1.0}          # every vertex on one of the two caps
    assert radial.max() == pytest.approx(diameter_mm / 2, abs=tol)
    # the cap faces face along the axis, the side faces across it
    fn = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    cos = np.abs(fn @ n) / np.linalg.norm(fn, axis=1)
    assert np.sum(cos > 1 - 1e-4) == 2 * SECTIONS and np.sum(cos < 1e-4) == 2 * SECTIONS


def test_layout_stl_and_glb(client, finished):
    result = finished["result"]
    cups, d = chosen(result)["placement"]["cups"], result["best"]["diameter_mm"]
    resp = client.get(f"/v1/dimensionings/{finished['id']}/layout.stl")
    assert resp.status_code == 200 and resp.headers["content-type"] == "model/stl"
    assert "attachment" in resp.headers["content-disposition"]
    mesh = trimesh.load(io.BytesIO(resp.content), file_type="stl", process=False)
    assert len(mesh.faces) == PLATE_FACES + len(cups) * CYLINDER_FACES
    # the part first, in its original coordinates (the plate as uploaded)
    assert np.allclose(mesh.triangles[:PLATE_FACES], plate().triangles, atol=1e-3)
    for k, cup in enumerate(cups):
        start = PLATE_FACES + k * CYLINDER_FACES
        assert_cylinder(mesh.triangles[start:start + CYLINDER_FACES], cup["position_mm"], cup["normal"], d)
        assert abs(cup["normal"][2]) == pytest.approx(1.0)            # the plate's normal is ±z
    # GLB: a node per piece, vertex data in mm, node scale to glTF metres
    resp = client.get(f"/v1/dimensionings/{finished['id']}/layout.glb")
    assert resp.status_code == 200 and resp.headers["content-type"] == "model/gltf-binary"
    scene = trimesh.load(io.BytesIO(resp.content), file_type="glb", process=False)
    assert sorted(scene.geometry) == sorted(["part"] + [f"cup-{k}" for k in range(1, len(cups) + 1)])
    assert len(scene.geometry["part"].faces) == PLATE_FACES
    for k, cup in enumerate(cups, start=1):
        geom = scene.geometry[f"cup-{k}"]
        assert len(geom.faces) == CYLINDER_FACES
        assert_cylinder(geom.triangles, cup["position_mm"], cup["normal"], d, tol=1e-2)   # float32 buffers
    assert np.allclose(scene.to_geometry().bounds, mesh.bounds / 1000.0, atol=1e-5)


def test_layout_mesh_on_tilted_and_reversed_normals():
    """The cylinder follows any normal, including one opposite to the cylinder's own +z."""
    part = plate(100, 100)
    cups = [{"position_mm": [10.0, -5.0, 0.0], "normal": [1.0, 1.0, 1.0], "surface_class": "plane"},
            {"position_mm": [-20.0, 30.0, 0.0], "normal": [0.0, 0.0, -1.0], "surface_class": "gable"},
            {"position_mm": [0.0, 0.0, 0.0], "normal": [0.0, 0.6, 0.8], "surface_class": None}]
    mesh = layout.layout_mesh(part.vertices, part.faces, cups, 30.0)
    assert len(mesh.faces) == len(part.faces) + 3 * CYLINDER_FACES
    assert np.array_equal(mesh.faces[:len(part.faces)], part.faces)
    for k, cup in enumerate(cups):
        start = len(part.faces) + k * CYLINDER_FACES
        assert_cylinder(mesh.triangles[start:start + CYLINDER_FACES], cup["position_mm"], cup["normal"], 30.0)
    with pytest.raises(ValueError):
        layout.layout_mesh(part.vertices, part.faces, [{"position_mm": [0, 0, 0], "normal": [0, 0, 0]}], 30.0)


# ---------------------------------------------------------------------------- states and errors
def insert_job(client, part_id, status, result=None):
    job_id = str(uuid.uuid4())
    with client.app.state.session_factory() as session, session.begin():
        session.add(Dimensioning(id=job_id, part_id=part_id, status=status, request={}, request_sha256="0" * 64,
                                 error="boom" if status == "failed" else None))
        if result is not None:
            session.flush()
            session.add(DimensioningResult(dimensioning_id=job_id, revision=1, result=result,
                                           provenance={"geometry_parameters": GeometryParams().to_dict()}))
    return job_id


@pytest.mark.parametrize("endpoint", ENDPOINTS)
def test_unknown_job_is_404(client, endpoint):
    resp = client.get(f"/v1/dimensionings/{uuid.uuid4()}/{endpoint}")
    assert resp.status_code == 404
    assert resp.headers["content-type"].startswith(PROBLEM)


@pytest.mark.parametrize("status", ["queued", "running", "failed"])
def test_job_without_result_is_409(client, plate_part, status):  # noqa: F811
    job_id = insert_job(client, plate_part, status)
    for endpoint in ENDPOINTS:
        resp = client.get(f"/v1/dimensionings/{job_id}/{endpoint}")
        assert resp.status_code == 409, (endpoint, resp.text)
        assert resp.headers["content-type"].startswith(PROBLEM)
        body = resp.json()
        assert body["status"] == 409 and body["errors"][0]["problem"] == f"status {status}"
        assert ("not finished" in body["detail"]) == (status != "failed")


def test_result_without_a_feasible_configuration(client, plate_part):  # noqa: F811
    """The figure says so; there is no layout to export (409)."""
    empty = {"mode": "reference", "best": None, "configurations": [], "reference": None,
             "savings": {"vs_reference_percent": None, "vs_continuous_percent": None},
             "warnings": ["no feasible cell: no configuration holds the part within the pressure grid"]}
    job_id = insert_job(client, plate_part, "succeeded", result=empty)
    resp = client.get(f"/v1/dimensionings/{job_id}/report.svg")
    assert resp.status_code == 200, resp.text
    root = ET.fromstring(resp.content)
    texts = " ".join("".join(t.itertext()) for t in root.iter(SVG + "text"))
    assert "No feasible configuration" in texts and "no feasible cell" in texts
    assert not [e for e in root.iter() if re.fullmatch(r"cup-\d+", e.get("id") or "")]
    png = client.get(f"/v1/dimensionings/{job_id}/report.png")
    assert png.status_code == 200 and Image.open(io.BytesIO(png.content)).format == "PNG"
    for endpoint in ("layout.glb", "layout.stl"):
        resp = client.get(f"/v1/dimensionings/{job_id}/{endpoint}")
        assert resp.status_code == 409 and "no feasible configuration" in resp.json()["detail"]


def test_operation_ids(client):
    spec = client.get("/openapi.json").json()
    ops = {op["operationId"]: (path, op) for path, item in spec["paths"].items() for op in item.values()}
    for name, suffix, media in (("get_dimensioning_report_svg", "report.svg", "image/svg+xml"),
                                ("get_dimensioning_report_png", "report.png", "image/png"),
                                ("get_dimensioning_layout_glb", "layout.glb", "model/gltf-binary"),
                                ("get_dimensioning_layout_stl", "layout.stl", "model/stl")):
        path, op = ops[name]
        assert path == "/v1/dimensionings/{job_id}/" + suffix
        assert list(op["responses"]["200"]["content"]) == [media]
        assert {"404", "409"} <= set(op["responses"])


def test_reports_of_a_stale_result_say_so(client, finished):
    # A report saved from a result whose data had changed since looked like a current one.
    job_id = finished["id"]
    for endpoint in ENDPOINTS:
        assert client.get(f"/v1/dimensionings/{job_id}/{endpoint}").headers["Gripdb-Stale"] == "false", endpoint
    root = ET.fromstring(client.get(f"/v1/dimensionings/{job_id}/report.svg").content)
    assert "STALE" not in " ".join("".join(t.itertext()) for t in root.iter(SVG + "text"))
    # change the leakage row of the best configuration's gripper: the result is stale
    gripper_id = finished["result"]["best"]["gripper_id"]
    leak = client.get("/v1/leakage-rates", params={"gripper_id": gripper_id}).json()["items"][0]
    resp = client.patch(f"/v1/leakage-rates/{leak['id']}", json={"leak_rate_mbar_s": leak["leak_rate_mbar_s"] * 2},
                        headers=WRITE | {"If-Match": f'"v{leak["version"]}"'})
    assert resp.status_code == 200, resp.text
    assert client.get(f"/v1/dimensionings/{job_id}").json()["stale"] is True
    for endpoint in ENDPOINTS:
        assert client.get(f"/v1/dimensionings/{job_id}/{endpoint}").headers["Gripdb-Stale"] == "true", endpoint
    root = ET.fromstring(client.get(f"/v1/dimensionings/{job_id}/report.svg").content)
    texts = " ".join("".join(t.itertext()) for t in root.iter(SVG + "text"))
    assert texts.count("STALE") == 2 and f"leakage_rates row {leak['id']}" in texts, texts

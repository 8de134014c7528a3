"""Parts API (issue 4): upload, dedup, geometry, preview, segmentation, bad input."""

from __future__ import annotations

import io
import math

import numpy as np
import pytest
import trimesh

from tests.conftest import WRITE
from tests.meshes import plate, stl_bytes

PROBLEM = "application/problem+json"


def upload(client, data: bytes, filename="plate.stl", **form):
    fields = {"units": "mm", "name": "plate", **{k: str(v) for k, v in form.items()}}
    return client.post("/v1/parts", files={"file": (filename, data, "application/octet-stream")}, data=fields,
                       headers=WRITE)


@pytest.fixture
def plate_id(client):
    resp = upload(client, stl_bytes(plate()), roughness_rz_um=2.0, mass_kg=3.0)
    assert resp.status_code == 201, resp.text
    return resp.json()["id"]


def test_upload_stores_once_and_lists(client, plate_id):
    data = stl_bytes(plate())
    again = upload(client, data)
    assert again.status_code == 200 and again.json()["id"] == plate_id
    import hashlib

    assert again.json()["sha256"] == hashlib.sha256(data).hexdigest()
    assert client.get("/v1/parts").json()["total"] == 1
    got = client.get(f"/v1/parts/{plate_id}").json()
    assert got["face_count"] == 2 * 40 * 30 and got["roughness_rz_um"] == 2.0


def test_upload_needs_a_key(client):
    resp = client.post("/v1/parts", files={"file": ("p.stl", stl_bytes(plate()), "application/octet-stream")},
                       data={"units": "mm"})
    assert resp.status_code == 401


def test_geometry_of_a_flat_plate(client, plate_id):
    doc = client.get(f"/v1/parts/{plate_id}/geometry", params={"diameter_mm": 40}).json()
    # 400 × 300 mm plate: area 120 000 mm², centre of mass at the origin, frame z = ±plate normal
    assert doc["surface_area_mm2"] == pytest.approx(120_000, rel=1e-9)
    assert np.allclose(doc["center_of_mass_mm"], [0, 0, 0], atol=1e-6)
    assert abs(abs(doc["frame"]["axes"][2][2]) - 1) < 1e-9
    assert doc["holes"] == 0
    # feasible centres of d = 40: the plate shrunk by margin + d/2 + tolerance on every side
    e = doc["parameters"]["edge_margin_mm"] + 20 + doc["parameters"]["tolerance_zone_mm"]
    expected = (400 - 2 * e) * (300 - 2 * e)
    assert doc["surface_classes"]["plane"] == pytest.approx(expected, rel=0.05)
    assert doc["outline"]["type"] == "Feature"


def test_no_graspable_area_for_a_huge_cup(client, plate_id):
    resp = client.get(f"/v1/parts/{plate_id}/geometry", params={"diameter_mm": 400})
    assert resp.status_code == 422 and resp.headers["content-type"].startswith(PROBLEM)
    assert resp.json()["errors"][0]["field"] == "diameter_mm"


def test_segmentation_and_placement_on_the_plate(client, plate_id):
    seg = client.post(f"/v1/parts/{plate_id}/segmentation", json={"cup_count": 4, "variants": 2, "diameter_mm": 40}, headers=WRITE)
    assert seg.status_code == 200, seg.text
    body = seg.json()
    assert body["center_of_mass_feasible"] is True
    assert len(body["variants"]) == 2 and body["variants"][0]["center_disc"] is True
    counts = body["variants"][0]["counts"]
    assert max(counts) - min(counts) <= 1
    resp = client.post(f"/v1/parts/{plate_id}/placements", json={"cup_count": 4, "diameter_mm": 40, "seed": 3}, headers=WRITE)
    assert resp.status_code == 200, resp.text
    placed = resp.json()
    assert placed["feasible"] is True and len(placed["cups"]) == 4
    xy = np.array([c["frame_xy_mm"] for c in placed["cups"]])
    limit = np.array([200, 150]) - (5 + 20 + 2) + 2.0  # feasible region + one raster pixel
    assert (np.abs(xy) <= limit).all()
    dist = np.linalg.norm(xy[:, None] - xy[None], axis=-1)[np.triu_indices(4, 1)]
    assert dist.min() >= 40 + 5 - 1e-6
    for cup in placed["cups"]:
        assert cup["surface_class"] == "plane" and cup["ngoi"] == 1.0
        assert abs(cup["position_mm"][2]) < 1e-6 and math.isclose(abs(cup["normal"][2]), 1.0, abs_tol=1e-6)
    again = client.post(f"/v1/parts/{plate_id}/placements", json={"cup_count": 4, "diameter_mm": 40, "seed": 3}, headers=WRITE)
    assert again.json()["cups"] == placed["cups"]


def test_a_user_added_surface_class_does_not_break_placement(client, plate_id):
    # The surface-class table is extensible, but the geometry classifies footprints into the six
    # built-in classes only: an nGOI row for another class made placement a 422 naming a field
    # the request does not have, and dimensioning jobs failed (found by fuzzing).
    assert client.post("/v1/surface-classes", json={"name": "knurled", "description": "test"},
                       headers=WRITE).status_code == 201
    gid = client.get("/v1/grippers", params={"diameter_mm": 40}).json()["items"][0]["id"]
    assert client.post("/v1/holding-factors", json={"gripper_id": gid, "surface_class": "knurled", "ngoi": 0.5},
                       headers=WRITE).status_code == 201
    resp = client.post(f"/v1/parts/{plate_id}/placements", json={"cup_count": 3, "gripper_id": gid, "seed": 3}, headers=WRITE)
    assert resp.status_code == 200, resp.text
    placed = resp.json()
    assert placed["feasible"] is True and {c["surface_class"] for c in placed["cups"]} == {"plane"}
    assert any("knurled" in w and "not used" in w for w in placed["warnings"]), placed["warnings"]


@pytest.mark.parametrize("data, filename, status", [
    (b"", "empty.stl", 422),
    (b"\x00\x01garbage" * 50, "random.ply", 422),
    (b"solid x\nendsolid x\n", "nothing.stl", 422),
    (b"hello", "part.docx", 415),
])
def test_bad_uploads_are_problems_and_store_nothing(client, data, filename, status):
    resp = upload(client, data, filename=filename)
    assert resp.status_code == status, resp.text
    assert resp.headers["content-type"].startswith(PROBLEM)
    assert client.get("/v1/parts").json()["total"] == 0


def test_lying_stl_header_is_rejected(client):
    data = bytearray(stl_bytes(plate()))
    data[80:84] = (10_000_000).to_bytes(4, "little")
    resp = upload(client, bytes(data))
    assert resp.status_code in (413, 422) and resp.headers["content-type"].startswith(PROBLEM)
    assert client.get("/v1/parts").json()["total"] == 0


def test_bad_form_values(client):
    data = stl_bytes(plate())
    assert upload(client, data, roughness_rz_um="nan").status_code == 422
    assert upload(client, data, units="furlong").status_code == 422
    assert upload(client, data, center_of_mass_mm="1,2").status_code == 422
    assert client.get("/v1/parts").json()["total"] == 0


def test_preview_pictures(client, plate_id):
    svg = client.get(f"/v1/parts/{plate_id}/preview.svg", params={"diameter_mm": 40})
    assert svg.status_code == 200 and svg.headers["content-type"].startswith("image/svg+xml")
    import xml.etree.ElementTree as ET

    assert ET.fromstring(svg.text).tag.endswith("svg")
    png = client.get(f"/v1/parts/{plate_id}/preview.png")
    assert png.status_code == 200 and png.content[:8] == b"\x89PNG\r\n\x1a\n"
    assert client.get("/v1/parts/999/preview.svg").status_code == 404


def test_upload_over_the_size_limit_is_413(settings, engine, session_factory):
    from fastapi.testclient import TestClient

    from service.app import create_app

    small = settings.model_copy(update={"max_upload_bytes": 10_000})
    with TestClient(create_app(small, engine=engine)) as c:
        resp = upload(c, stl_bytes(plate()))
        assert resp.status_code == 413 and resp.headers["content-type"].startswith(PROBLEM)
        assert c.get("/v1/parts").json()["total"] == 0


def test_mesh_over_the_face_limit_is_413(settings, engine, session_factory):
    from fastapi.testclient import TestClient

    from service.app import create_app

    few = settings.model_copy(update={"max_mesh_faces": 100})
    with TestClient(create_app(few, engine=engine)) as c:
        resp = upload(c, stl_bytes(plate()))
        assert resp.status_code == 413, resp.text
        assert c.get("/v1/parts").json()["total"] == 0


def test_placement_that_cannot_fit_says_why(client, plate_id):
    resp = client.post(f"/v1/parts/{plate_id}/placements", json={"cup_count": 24, "diameter_mm": 60}, headers=WRITE)
    assert resp.status_code == 200, resp.text
    body = resp.json()
    assert body["feasible"] is False and body["reason"]
    assert client.post(f"/v1/parts/{plate_id}/placements",
                       json={"cup_count": 2, "diameter_mm": 60, "gripper_id": 1}, headers=WRITE).status_code == 422


def test_center_of_mass_is_in_mm_whatever_the_file_units(client):
    # It was read in the file's units: with units=m, "0.05,0.02,0" became 50 mm, 20 mm, and
    # "50,20,0" put the centre of mass 50 m away.
    metres = plate()
    metres.apply_scale(0.001)                       # the 400 x 300 mm plate written in metres
    resp = upload(client, stl_bytes(metres), units="m", center_of_mass_mm="50,20,0")
    assert resp.status_code == 201, resp.text
    assert resp.json()["center_of_mass_mm"] == [50.0, 20.0, 0.0]
    geom = client.get(f"/v1/parts/{resp.json()['id']}/geometry", params={"diameter_mm": 40}).json()
    assert np.allclose(geom["center_of_mass_mm"], [50.0, 20.0, 0.0], atol=1e-9)
    assert geom["surface_area_mm2"] == pytest.approx(400.0 * 300.0, rel=1e-6)   # the mesh itself in mm


def test_rotated_and_translated_upload_gives_the_same_answers(client, plate_id):
    import trimesh.transformations as tf

    moved = plate()
    transform = tf.concatenate_matrices(tf.translation_matrix([250.0, -40.0, 1200.0]),
                                        tf.rotation_matrix(0.7, [1.0, 2.0, 0.5]))
    moved.apply_transform(transform)
    other = upload(client, stl_bytes(moved), roughness_rz_um=2.0).json()["id"]
    a = client.get(f"/v1/parts/{plate_id}/geometry", params={"diameter_mm": 40}).json()
    b = client.get(f"/v1/parts/{other}/geometry", params={"diameter_mm": 40}).json()
    # binary STL stores float32 coordinates: ~1e-4 mm of rounding at 1.2 m from the origin
    assert b["surface_area_mm2"] == pytest.approx(a["surface_area_mm2"], rel=1e-6)
    # the centre of mass moves with the part: the plate's centre (origin) maps to the translation
    assert np.allclose(b["center_of_mass_mm"], [250.0, -40.0, 1200.0], atol=1e-3)
    assert np.allclose(b["frame"]["origin_mm"], b["center_of_mass_mm"], atol=1e-9)
    # the frame's z is the moved plate normal (up to the grip side's sign)
    normal = transform[:3, :3] @ np.array([0.0, 0.0, 1.0])
    assert abs(abs(np.dot(b["frame"]["axes"][2], normal)) - 1) < 1e-9
    assert b["holes"] == a["holes"] == 0
    assert b["surface_classes"]["plane"] == pytest.approx(a["surface_classes"]["plane"], rel=0.02)


def test_concurrent_uploads_of_the_same_bytes_store_one_part(client):
    from concurrent.futures import ThreadPoolExecutor

    data = stl_bytes(plate(200, 150))
    with ThreadPoolExecutor(3) as pool:
        answers = list(pool.map(lambda _: upload(client, data), range(3)))
    assert all(a.status_code in (200, 201) for a in answers)
    assert len({a.json()["id"] for a in answers}) == 1
    assert client.get("/v1/parts").json()["total"] == 1


def test_step_upload_through_cascadio(client):
    from pathlib import Path

    step = Path(__file__).resolve().parent.parent / "core" / "geometry" / "data" / "plate_100x50.step"
    resp = upload(client, step.read_bytes(), filename="plate.step")
    assert resp.status_code == 201, resp.text
    part = resp.json()
    assert part["file_type"] == "step"
    doc = client.get(f"/v1/parts/{part['id']}/geometry").json()
    assert doc["surface_area_mm2"] == pytest.approx(100 * 50, rel=1e-6)
    # a STEP file declares its own unit, which wins over units=: sending another is no conflict
    again = upload(client, step.read_bytes(), filename="plate.step", units="m")
    assert again.status_code == 200 and again.json()["id"] == part["id"], again.text


def test_a_geometry_read_is_answered_when_sqlite_refuses_the_cache_write(settings, tmp_path, monkeypatch):
    # SQLite refuses a transaction that has read and then wants to write while another connection
    # holds the write lock: the cache write of a GET failed it with a 503 (found by fuzzing). The
    # cache is an optimisation: the geometry must still be answered, and cached on a later read.
    # SQLite only by nature (PostgreSQL would make the write wait for the lock), so its own database.
    import sqlite3

    from fastapi.testclient import TestClient

    from gripdb import migrate
    from gripdb.catalog import defaults
    from gripdb.core.geometry import pipeline
    from gripdb.db import make_engine, make_session_factory
    from gripdb.models import GeometryCache
    from service.app import create_app

    path = tmp_path / "locked.sqlite3"
    migrate.upgrade(f"sqlite:///{path}")
    engine = make_engine(f"sqlite:///{path}")
    with make_session_factory(engine)() as session, session.begin():
        defaults.load_defaults(session)
    real_analyse, holder = pipeline.analyse_part, {}

    def analyse_then_lock(*args, **kwargs):
        geometry = real_analyse(*args, **kwargs)
        if "conn" not in holder:                       # another writer takes the lock meanwhile
            conn = sqlite3.connect(path, timeout=0.1, isolation_level=None, check_same_thread=False)
            conn.execute("BEGIN IMMEDIATE")
            conn.execute("UPDATE surface_classes SET description = 'held' WHERE id = (SELECT min(id) FROM surface_classes)")
            holder["conn"] = conn
        return geometry

    with TestClient(create_app(settings, engine=engine), raise_server_exceptions=False) as client:
        part = upload(client, stl_bytes(plate()), roughness_rz_um=2.0, mass_kg=3.0).json()["id"]
        monkeypatch.setattr(pipeline, "analyse_part", analyse_then_lock)
        first = client.get(f"/v1/parts/{part}/geometry", params={"diameter_mm": 30})
        assert first.status_code == 200, first.text
        with make_session_factory(engine)() as session:
            assert session.query(GeometryCache).count() == 0          # the write really was refused
        holder["conn"].execute("ROLLBACK")
        again = client.get(f"/v1/parts/{part}/geometry", params={"diameter_mm": 30})
        assert again.status_code == 200 and again.json() == first.json()
        with make_session_factory(engine)() as session:
            assert session.query(GeometryCache).count() == 1
    engine.dispose()


def test_a_connection_lost_during_the_cache_write_is_a_503_not_a_500(client, plate_id, backend, monkeypatch):
    # The best-effort cache write swallowed every OperationalError; when the connection itself
    # was gone the request then failed at commit with a 500 (review). On PostgreSQL the server
    # side of the request's connection is terminated just before the write. SQLite has no
    # server to lose: there the write on a healthy connection must simply be cached.
    from sqlalchemy import text

    from gripdb.parts import geometry as part_geometry

    real_store = part_geometry.store_geometry_blob

    def store_after_losing_the_connection(session, part, params, blob):
        if backend == "postgresql":
            pid = session.execute(text("SELECT pg_backend_pid()")).scalar_one()
            with client.app.state.engine.connect() as other:
                other.execute(text("SELECT pg_terminate_backend(:pid)"), {"pid": pid})
        return real_store(session, part, params, blob)

    monkeypatch.setattr(part_geometry, "store_geometry_blob", store_after_losing_the_connection)
    resp = client.get(f"/v1/parts/{plate_id}/geometry", params={"diameter_mm": 30, "pitch_mm": 2.5}, headers=WRITE)
    if backend == "postgresql":
        assert resp.status_code == 503, resp.text
        assert resp.headers["Retry-After"] and resp.json()["type"].endswith("database-unavailable")
    else:
        assert resp.status_code == 200, resp.text
    monkeypatch.setattr(part_geometry, "store_geometry_blob", real_store)
    again = client.get(f"/v1/parts/{plate_id}/geometry", params={"diameter_mm": 30, "pitch_mm": 2.5}, headers=WRITE)
    assert again.status_code == 200


def test_a_pitch_below_the_parts_floor_is_422_and_the_default_pitch_is_raised(client):
    # Asked for 0.25 mm, a 1000 × 600 mm panel needs 4000 × 2400 = 9.6 M pixels: the pitch was
    # raised without a word, and every such pitch stored another copy of the same geometry.
    # The floor: W·H ≤ 500 000 pixels with W ≈ 1000/p + 6 (two pad pixels a side, the lattice's
    # first and last), H ≈ 600/p + 6, ±1 pixel: p ≥ 1.1035 mm; the pitch search rounds up to 3
    # digits in steps of 1 %, so the floor it names lies in [1.1035, 1.125].
    panel = upload(client, stl_bytes(plate(width_mm=1000.0, height_mm=600.0, step_mm=50.0))).json()["id"]
    url = f"/v1/parts/{panel}/geometry"
    resp = client.get(url, params={"pitch_mm": 0.25}, headers=WRITE)
    assert resp.status_code == 422, resp.text
    error = resp.json()["errors"][0]
    assert error["field"] == "pitch_mm" and error["value"] == 0.25
    floor = error["limit"]["ge"]
    assert 1.1035 <= floor <= 1.125 and error["limit"]["max_raster_pixels"] == 500_000
    at_floor = client.get(url, params={"pitch_mm": floor}, headers=WRITE).json()
    assert at_floor["pitch_mm"] == floor and at_floor["warnings"] == []
    assert client.get(url, params={"pitch_mm": 2.0}, headers=WRITE).json()["warnings"] == []
    # the default (2 mm) is raised, not refused, on a part too large for it: 2000 × 1500 mm is
    # 750 000 pixels at 2 mm; (2000/p + 6)(1500/p + 6) ≤ 500 000 → p ≥ 2.467 mm
    big = upload(client, stl_bytes(plate(width_mm=2000.0, height_mm=1500.0, step_mm=100.0))).json()["id"]
    doc = client.get(f"/v1/parts/{big}/geometry").json()
    assert doc["parameters"]["pitch_mm"] == 2.0 and 2.467 <= doc["pitch_mm"] <= 2.52
    assert len(doc["warnings"]) == 1 and "pitch_mm raised from 2 to" in doc["warnings"][0]


def _pitch_floor_mm(span_x_mm: float, span_y_mm: float, extra_px: float, max_pixels: int = 500_000) -> float:
    """The pitch p at which (span_x/p + extra)(span_y/p + extra) = max_pixels (a quadratic in p)."""
    a, sx, sy = extra_px, span_x_mm, span_y_mm
    return (a * (sx + sy) + math.sqrt((a * (sx + sy)) ** 2 + 4 * (max_pixels - a * a) * sx * sy)) / (2 * (max_pixels - a * a))


def test_the_example_parts_pitch_floor(client):
    # The door's raster is its bounding box in the PCA frame the geometry reports: the vertices
    # projected on the frame's first two axes, here by numpy. Its floor lies between the pitch at
    # which that box needs 500 000 pixels with 5 and with 7 extra pixels a row and a column
    # (pad and lattice), the upper one raised by the search's 3-digit rounding and 1 % steps.
    from gripdb.core.geometry.example_part import example_part_stl_bytes

    data = example_part_stl_bytes()
    door = upload(client, data, filename="door.stl").json()["id"]
    axes = np.array(client.get(f"/v1/parts/{door}/geometry").json()["frame"]["axes"])
    vertices = trimesh.load(io.BytesIO(data), file_type="stl", process=False).vertices
    projected = vertices @ axes[:2].T
    span_x, span_y = projected.max(axis=0) - projected.min(axis=0)
    assert 990 < max(span_x, span_y) < 1100 and 780 < min(span_x, span_y) < 900     # a 1000 × 800 door
    low, high = _pitch_floor_mm(span_x, span_y, 5), _pitch_floor_mm(span_x, span_y, 7) * 1.02
    for pitch in (0.25, 1.0):
        resp = client.get(f"/v1/parts/{door}/preview.png", params={"pitch_mm": pitch}, headers=WRITE)
        assert resp.status_code == 422, resp.text
        error = resp.json()["errors"][0]
        assert error["field"] == "pitch_mm" and low <= error["limit"]["ge"] <= high, (low, error, high)
        assert f"finest pitch for this part is {error['limit']['ge']:g} mm" in resp.json()["detail"]
    seg = client.post(f"/v1/parts/{door}/segmentation", json={"cup_count": 3, "geometry": {"pitch_mm": 0.5}},
                      headers=WRITE)
    assert seg.status_code == 422 and seg.json()["errors"][0]["field"] == "pitch_mm"


@pytest.mark.parametrize("scale, units, extent", [(1.0, "m", 400_000.0), (1e-4, "mm", 0.04)])
def test_a_part_outside_the_size_range_is_422(client, scale, units, extent):
    # A 400 × 300 mm plate declared in metres (400 m) and one of 0.04 mm: both were stored, and
    # two triangles 1e12 mm apart were a "part" segmented at ±5e11 mm.
    mesh = plate()
    mesh.apply_scale(scale)
    body = upload(client, stl_bytes(mesh), units=units)
    assert body.status_code == 422, body.text
    err = body.json()["errors"][0]
    assert err["field"] == "file" and err["limit"] == {"ge": 0.1, "le": 100_000.0}
    assert err["value"] == pytest.approx(extent, rel=1e-6)
    assert client.get("/v1/parts").json()["total"] == 0


def test_a_far_away_triangle_makes_the_part_422(client):
    far = trimesh.Trimesh(vertices=np.vstack([plate().vertices, [[1e12, 0, 0], [1e12 + 10, 0, 0], [1e12, 10, 0]]]),
                          faces=np.vstack([plate().faces, [[len(plate().vertices) + i for i in range(3)]]]),
                          process=False)
    ascii_stl = trimesh.exchange.stl.export_stl_ascii(far).encode()
    resp = upload(client, ascii_stl, filename="far.stl")
    assert resp.status_code == 422 and resp.json()["errors"][0]["field"] == "file", resp.text


@pytest.mark.parametrize("com", ["1e308,1e308,1e308", "1e9,0,0", "0,0,250", "310,0,0"])
def test_a_center_of_mass_outside_the_part_is_422(client, com):
    # 1e308 was stored; its preview.png was a 500 and its jobs failed ("initial points must be
    # finite"). The plate spans ±200 × ±150 × 0 mm; the slack is a quarter of its 400 mm side.
    resp = upload(client, stl_bytes(plate()), center_of_mass_mm=com)
    assert resp.status_code == 422, resp.text
    err = resp.json()["errors"][0]
    assert err["field"] == "center_of_mass_mm" and err["problem"] == "outside the part's bounding box"
    assert err["limit"]["min"] == pytest.approx([-300.0, -250.0, -100.0]) and \
        err["limit"]["max"] == pytest.approx([300.0, 250.0, 100.0])
    assert client.get("/v1/parts").json()["total"] == 0


def test_a_center_of_mass_off_a_sheet_mesh_is_accepted(client):
    # A surface mesh of a sheet part: the centre of mass of a 10 mm plate lies 5 mm off the
    # z = 0 mesh, outside the mesh's (flat) bounding box; the first bounding-box check refused it.
    resp = upload(client, stl_bytes(plate()), center_of_mass_mm="20,-10,-5")
    assert resp.status_code == 201, resp.text
    assert resp.json()["center_of_mass_mm"] == [20.0, -10.0, -5.0]


def test_a_mass_below_one_milligram_is_422(client):
    resp = upload(client, stl_bytes(plate()), mass_kg=5e-324)
    assert resp.status_code == 422 and resp.json()["errors"][0]["field"] == "mass_kg", resp.text
    assert resp.json()["errors"][0]["limit"] == {"ge": 1e-6}
    assert upload(client, stl_bytes(plate()), mass_kg=0.0005).status_code == 201      # a 0.5 g tablet


def test_a_synchronous_placement_over_its_evaluation_budget_is_422(client, plate_id):
    # 1000 × 1001 × 4 evaluations ran 23 s in the request thread; the schema allowed 160 M (≈ 20 min).
    # The budget is 100 000 (about 2 s): 100 × (249 + 1) × 4 = 100 000 runs, 100 × (250 + 1) × 4 = 100 400 not.
    for generations, evaluations in ((1000, 4_004_000), (250, 100_400)):
        body = {"cup_count": 3, "diameter_mm": 40, "population": 1000 if generations == 1000 else 100,
                "generations": generations, "variants": 4}
        resp = client.post(f"/v1/parts/{plate_id}/placements", json=body, headers=WRITE)
        assert resp.status_code == 422, resp.text
        errors = resp.json()["errors"]
        assert [e["field"] for e in errors] == ["population", "generations", "variants"]
        assert errors[0]["limit"] == {"max_evaluations": 100_000}
        assert f"= {evaluations} GA evaluations" in resp.json()["detail"]
        assert "POST /v1/dimensionings" in resp.json()["detail"]
    at_limit = {"cup_count": 3, "diameter_mm": 40, "population": 100, "generations": 249, "variants": 4}
    assert client.post(f"/v1/parts/{plate_id}/placements", json=at_limit, headers=WRITE).status_code == 200


def test_the_same_bytes_with_other_values_are_a_409_and_the_stored_part_is_kept(client, plate_id):
    # Re-uploading the bytes as units=m with a mass answered 200 with the stored mm part, mass
    # 3 kg: the new values were dropped without a word.
    data = stl_bytes(plate())
    stored = client.get(f"/v1/parts/{plate_id}").json()
    resp = upload(client, data, units="in", mass_kg=4.5, roughness_rz_um=2.0)
    assert resp.status_code == 409, resp.text
    errors = {e["field"]: e for e in resp.json()["errors"]}
    assert set(errors) == {"units", "mass_kg"}                       # roughness 2.0 is what is stored
    assert (errors["units"]["value"], errors["units"]["stored"]) == ("in", "mm")
    assert (errors["mass_kg"]["value"], errors["mass_kg"]["stored"]) == (4.5, 3.0)
    assert client.get(f"/v1/parts/{plate_id}").json() == stored
    same = upload(client, data, mass_kg=3.0, name="another name")     # equal values, other name: the part
    assert same.status_code == 200 and same.json()["id"] == plate_id

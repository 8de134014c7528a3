"""Issue 18 for the measured-data tables, against SQLite and PostgreSQL: text every backend
stores, CSV you can trust (whole, spreadsheet-safe, strict, bulk, one data-set version, busy
writers told to retry), strong If-Match comparison and the headers CORS lets a page read."""

from __future__ import annotations

import csv
import io
import json
import threading
import time

import pytest

from tests.api.test_data_api import PROBLEM, assert_problem
from tests.conftest import WRITE
from tests.meshes import plate, stl_bytes

CSV = WRITE | {"Content-Type": "text/csv"}
GRIPPER = {"name": "NUL 1", "diameter_mm": 20.0, "internal_volume_cm3": 1.0}


def read_csv(text: str) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(text)))


def gripper_rows_csv(count: int, volume_cm3: float, notes: str = "bulk") -> str:
    """``count`` grippers ``B 00000`` … written as a hand-made file (no id/version columns)."""
    lines = ["name,diameter_mm,internal_volume_cm3,notes"]
    lines += [f"B {i:05d},{10 + i % 50}.0,{volume_cm3},{notes}" for i in range(count)]
    return "\r\n".join(lines) + "\r\n"


# --- B: text every backend stores ---------------------------------------------------------------

@pytest.mark.parametrize("path, field", [("/v1/grippers?name=a%00b", "query.name"),
                                         ("/v1/holding-factors?surface_class=pl%00ane", "query.surface_class"),
                                         ("/v1/dimensionings/a%00b", "path.job_id"),
                                         ("/v1/dimensionings/a%00b/results", "path.job_id")])
def test_a_nul_in_a_query_or_path_parameter_is_a_422_naming_it(client, path, field):
    # PostgreSQL answered these unauthenticated GETs with a 500; SQLite answered 200/404
    body = assert_problem(client.get(path), 422)
    assert [e["field"] for e in body["errors"]] == [field]
    assert "U+0000" in body["errors"][0]["problem"] and "\x00" in body["errors"][0]["value"]


@pytest.mark.parametrize("field, text", [("notes", "before\x00after"), ("family", "X\x00"),
                                         ("notes", "\ud800 lone surrogate")])
def test_text_the_database_cannot_store_is_a_422_in_a_json_body_and_nothing_is_stored(client, field, text):
    before = client.get("/v1/grippers").json()
    as_json = WRITE | {"Content-Type": "application/json"}     # json.dumps escapes: "\u0000", "\ud800"
    body = assert_problem(client.post("/v1/grippers", content=json.dumps(GRIPPER | {field: text}), headers=as_json),
                          422)
    assert [e["field"] for e in body["errors"]] == [field]
    assert body["errors"][0]["limit"]["forbidden_characters"].startswith("U+0000")
    gid = before["items"][0]["id"]
    body = assert_problem(client.patch(f"/v1/grippers/{gid}", content=json.dumps({field: text}),
                                       headers=as_json | {"If-Match": '"v1"'}), 422)
    assert [e["field"] for e in body["errors"]] == [field]
    assert client.get("/v1/grippers").json() == before


def test_a_nul_in_a_nested_json_field_is_named_by_its_path(client):
    body = assert_problem(client.post("/v1/dimensionings", json={"part_id": 1, "cup_counts": [3],
                                                                 "diameters_mm": [30],
                                                                 "geometry": {"grip_side": "+z\x00"}},
                                      headers=WRITE), 422)
    assert [e["field"] for e in body["errors"]] == ["geometry.grip_side"]


def test_a_nul_in_a_multipart_form_field_is_a_422_naming_it(client):
    resp = client.post("/v1/parts", files={"file": ("plate.stl", stl_bytes(plate()), "application/octet-stream")},
                       data={"units": "mm", "name": "plate\x00"}, headers=WRITE)
    body = assert_problem(resp, 422)
    assert [e["field"] for e in body["errors"]] == ["name"]
    assert client.get("/v1/parts").json()["total"] == 0


def test_a_nul_in_a_csv_cell_is_a_422_naming_row_and_column(client):
    before = client.get("/v1/grippers").json()
    text = "name,diameter_mm,internal_volume_cm3,notes\r\nNUL 1,20.0,1.0,fine\r\nNUL 2,20.0,1.0,a\x00b\r\n"
    body = assert_problem(client.post("/v1/grippers:import", content=text.encode(), headers=CSV), 422)
    assert (body["errors"][0]["row"], body["errors"][0]["column"]) == (3, "notes")
    assert "U+0000" in body["errors"][0]["problem"]
    assert client.get("/v1/grippers").json() == before


def test_a_database_data_error_is_a_problem_document_not_a_500(app, client, backend):
    """Whatever check misses a value, the database's refusal is a 422 problem. PostgreSQL
    refuses a NUL in a text parameter itself; SQLite refuses nothing, so its DataError is raised
    as the driver would."""
    from fastapi import Depends
    from sqlalchemy import select
    from sqlalchemy.exc import DataError

    from gripdb.models import Gripper
    from service.deps import get_session

    @app.get("/test-only/nul")
    def query_with_a_nul(session=Depends(get_session)):  # noqa: B008 - FastAPI's dependency idiom
        if backend == "sqlite":
            raise DataError("SELECT", {}, ValueError("text fields cannot contain NUL (0x00) bytes"))
        session.execute(select(Gripper).where(Gripper.name == "a\x00b")).all()

    body = assert_problem(client.get("/test-only/nul", headers=WRITE), 422)      # a route outside the policy table
    assert "NUL" in body["detail"] and body["errors"][0]["field"] == "request"


# --- C: CSV you can trust ------------------------------------------------------------------------------

def test_the_csv_export_is_the_whole_table_and_a_replace_of_it_deletes_nothing(client):
    # the export was the first page (100 rows): imported back with mode=replace, it deleted the rest
    resp = client.post("/v1/grippers:import", content=gripper_rows_csv(2000, 1.0), headers=CSV)
    assert resp.status_code == 200 and resp.json()["created"] == 2000, resp.text
    exported = client.get("/v1/grippers", params={"format": "csv"})
    assert exported.status_code == 200 and exported.headers["content-type"].startswith("text/csv")
    assert exported.headers["X-Total-Count"] == "2004"
    assert 'filename="grippers.csv"' in exported.headers["Content-Disposition"]
    rows = read_csv(exported.text)
    assert len(rows) == 2004 and len({r["id"] for r in rows}) == 2004
    assert [int(r["id"]) for r in rows] == sorted(int(r["id"]) for r in rows)
    filtered = read_csv(client.get("/v1/grippers", params={"format": "csv", "diameter_mm": 30}).text)
    assert len(filtered) == 40 + 1          # B i for i % 50 == 20, and SAB 30
    resp = client.post("/v1/grippers:import", params={"mode": "replace"}, content=exported.content, headers=CSV)
    assert resp.status_code == 200, resp.text
    assert {k: resp.json()[k] for k in ("created", "updated", "unchanged", "deleted")} == \
        {"created": 0, "updated": 0, "unchanged": 2004, "deleted": 0}
    body = assert_problem(client.get("/v1/grippers", params={"format": "csv", "limit": 10}), 422)
    assert [e["field"] for e in body["errors"]] == ["limit"]


FORMULA_TEXTS = ["=1+2", "+cmd", "-2+3", "@SUM(A1)", "\tindented", "\rcarriage", "'quoted", "''twice", "'",
                 "plain text", " =spaced"]


def test_formula_cells_are_neutralised_and_the_export_imports_back_unchanged(client):
    made = [client.post("/v1/surface-classes", json={"name": f"f_{i}", "description": text}, headers=WRITE)
            for i, text in enumerate(FORMULA_TEXTS)]
    assert all(r.status_code == 201 for r in made), [r.text for r in made]
    before = client.get("/v1/surface-classes", params={"limit": 1000}).json()
    exported = client.get("/v1/surface-classes", params={"format": "csv"}).text
    cells = {r["name"]: r["description"] for r in read_csv(exported)}
    # OWASP: a leading = + - @ tab or CR gets a ' so a spreadsheet shows text; a leading ' gets
    # one too, so that the import removing one ' is exact
    expected = {"=1+2": "'=1+2", "+cmd": "'+cmd", "-2+3": "'-2+3", "@SUM(A1)": "'@SUM(A1)",
                "\tindented": "'\tindented", "\rcarriage": "'\rcarriage", "'quoted": "''quoted",
                "''twice": "'''twice", "'": "''", "plain text": "plain text", " =spaced": " =spaced"}
    assert {cells[f"f_{i}"] for i in range(len(FORMULA_TEXTS))} == set(expected.values())
    assert [cells[f"f_{i}"] for i in range(len(FORMULA_TEXTS))] == [expected[t] for t in FORMULA_TEXTS]
    resp = client.post("/v1/surface-classes:import", content=exported, headers=CSV)
    assert resp.status_code == 200, resp.text
    assert resp.json()["unchanged"] == len(FORMULA_TEXTS) + 6 and resp.json()["updated"] == 0
    assert client.get("/v1/surface-classes", params={"limit": 1000}).json() == before
    # numbers are no formulas: a number column is written as the number and read as one
    ejectors = read_csv(client.get("/v1/ejectors", params={"format": "csv"}).text)
    assert {r["max_vacuum_mbar"] for r in ejectors} <= {"850.0", "900.0", "800.0", "880.0", "810.6"}
    body = assert_problem(client.post("/v1/grippers:import", headers=CSV,
                                      content="name,diameter_mm,internal_volume_cm3\r\nNEG,20,-5\r\n"), 422)
    assert body["errors"][0]["limit"] == {"ge": 0}          # -5 read as the number −5, below the floor


@pytest.mark.parametrize("text, row, column, words", [
    ("", 1, None, "no header"),
    ('name,diameter_mm,internal_volume_cm3\r\nQ 1,20,1\r\n"Q 2,20,1\r\n', 3, None, "unexpected end of data"),
    ('name,diameter_mm,internal_volume_cm3\r\n"Q 1"x,20,1\r\n', 2, None, "expected after"),
    ("name,diameter_mm,name,internal_volume_cm3\r\nQ 1,20,Q 1,1\r\n", 1, "name", "column given twice"),
    ("name,colour,diameter_mm,internal_volume_cm3,shade\r\nQ 1,red,20,1,dark\r\n", 1, "colour", "unknown column"),
    ("name,diameter_mm,internal_volume_cm3\r\nQ 1,20\r\n", 2, "", "fewer cells (2) than header columns (3)"),
])
def test_malformed_csv_is_a_422_naming_row_and_column_and_changes_nothing(client, text, row, column, words):
    before = client.get("/v1/grippers").json()
    body = assert_problem(client.post("/v1/grippers:import", content=text, headers=CSV), 422)
    first = body["errors"][0]
    assert (first["row"], first["column"]) == (row, column), body
    assert first["field"] == (column or "body")         # the column, or the file as a whole
    assert words in first["problem"]
    if "colour" in text:
        assert [e["column"] for e in body["errors"]] == ["colour", "shade"]      # every unknown one named
    assert client.get("/v1/grippers").json() == before


@pytest.mark.parametrize("bare, row, column, line, char", [
    # line 1 the header, lines 2–3 the first record (a quoted note over two lines)
    ('Q 2,20,1,5" hose', 3, "notes", 4, 11),
    ('Q"2,20,1,hose', 3, "name", 4, 2),
    ('Q 2,20,1, "hose"', 3, "notes", 4, 11),          # a blank before the quote makes the field unquoted
])
def test_a_quote_inside_an_unquoted_field_is_a_422_naming_row_column_and_line(client, bare, row, column, line,
                                                                              char):
    head = 'name,diameter_mm,internal_volume_cm3,notes\r\nQ 1,20,1,"two\r\nlines"\r\n'
    before = client.get("/v1/grippers").json()
    body = assert_problem(client.post("/v1/grippers:import", content=head + bare + "\r\n", headers=CSV), 422)
    first = body["errors"][0]
    assert (first["row"], first["column"], first["line"]) == (row, column, line), body
    assert f"quote inside an unquoted field (line {line}, character {char}," in first["problem"]
    assert first["value"] == bare.split(",")[["name", "diameter_mm", "internal_volume_cm3", "notes"].index(column)]
    assert client.get("/v1/grippers").json() == before
    # the same cells quoted as RFC 4180 asks import, the quote kept
    resp = client.post("/v1/grippers:import", content=head + 'Q 2,20,1,"5"" hose"\r\n', headers=CSV)
    assert resp.status_code == 200 and resp.json()["created"] == 2, resp.text
    assert client.get("/v1/grippers", params={"name": "Q 2"}).json()["items"][0]["notes"] == '5" hose'


def test_media_types_are_compared_case_insensitively(client):
    text = "name,diameter_mm,internal_volume_cm3\r\nMT 1,20,1\r\n"
    resp = client.post("/v1/grippers:import", content=text, headers=WRITE | {"Content-Type": "Text/CSV; Charset=UTF-8"})
    assert resp.status_code == 200 and resp.json()["created"] == 1, resp.text
    body = assert_problem(client.post("/v1/grippers:import", content=text,
                                      headers=WRITE | {"Content-Type": "text/csv; charset=latin-1"}), 415)
    assert body["errors"][0]["field"] == "Content-Type"
    exported = client.get("/v1/grippers", headers={"Accept": "Text/CSV"})
    assert exported.headers["content-type"].startswith("text/csv") and "MT 1" in exported.text


def test_a_bulk_import_is_one_dataset_version_with_every_rows_history(client):
    ds = client.get("/v1/dataset").json()["version"]
    resp = client.post("/v1/grippers:import", content=gripper_rows_csv(2000, 1.0), headers=CSV)
    assert resp.status_code == 200 and resp.json()["created"] == 2000, resp.text
    assert resp.json()["dataset_version"] == ds + 1 == client.get("/v1/dataset").json()["version"]
    first = client.get("/v1/grippers", params={"name": "B 00000"}).json()["items"][0]
    last = client.get("/v1/grippers", params={"name": "B 01999"}).json()["items"][0]
    assert (first["version"], last["version"], last["diameter_mm"]) == (1, 1, 10.0 + 1999 % 50)
    # every row changed: one more data-set version, every row at version 2 with its history
    resp = client.post("/v1/grippers:import", content=gripper_rows_csv(2000, 2.5), headers=CSV)
    assert resp.status_code == 200 and resp.json()["updated"] == 2000, resp.text
    assert resp.json()["dataset_version"] == ds + 2
    history = client.get(f"/v1/grippers/{last['id']}/versions").json()
    assert [(h["version"], h["operation"], h["dataset_version"], h["content"]["internal_volume_cm3"])
            for h in history] == [(1, "create", ds + 1, 1.0), (2, "update", ds + 2, 2.5)]
    row = client.get(f"/v1/grippers/{last['id']}")
    assert row.headers["ETag"] == '"v2"' and row.json()["internal_volume_cm3"] == 2.5
    info = client.get("/v1/dataset").json()["tables"]["grippers"]
    assert info["rows"] == 2004 and info["row_versions"][str(last["id"])] == 2
    # a replace deleting 2 000 rows: one version, each row's last revision a delete
    keep = "name,diameter_mm,internal_volume_cm3,notes\r\nB 00000,10.0,2.5,bulk\r\n"
    resp = client.post("/v1/grippers:import", params={"mode": "replace", "cascade": True}, content=keep, headers=CSV)
    assert resp.status_code == 200, resp.text
    assert {k: resp.json()[k] for k in ("unchanged", "deleted", "dataset_version")} == \
        {"unchanged": 1, "deleted": 2003, "dataset_version": ds + 3}
    history = client.get(f"/v1/grippers/{last['id']}/versions").json()
    assert [(h["version"], h["operation"], h["dataset_version"]) for h in history][-1] == (2, "delete", ds + 3)
    assert client.get("/v1/grippers").json()["total"] == 1
    assert client.get("/v1/holding-factors").json()["total"] == 0      # the SAB rows' went with them
    # nothing changed: no version step
    resp = client.post("/v1/grippers:import", content=keep, headers=CSV)
    assert resp.json()["unchanged"] == 1 and resp.json()["dataset_version"] == ds + 3


def test_bulk_leakage_ranges_may_not_overlap_in_the_table_the_import_leaves(client):
    gid = client.get("/v1/grippers", params={"name": "SAB 30"}).json()["items"][0]["id"]
    before = client.get("/v1/leakage-rates").json()
    # the stored ranges are [0,4) [4,9) [9,14) [14,18): a new [3,5) overlaps two of them
    text = f"gripper_id,rz_min_um,rz_max_um,leak_rate_mbar_s\r\n{gid},18,20,9\r\n{gid},3,5,9\r\n"
    body = assert_problem(client.post("/v1/leakage-rates:import", content=text, headers=CSV), 422)
    assert (body["errors"][0]["row"], body["errors"][0]["column"]) == (3, "rz_min_um")
    assert "overlaps leakage rate" in body["errors"][0]["problem"]
    # two rows of the file overlapping each other: the later row is named, with the earlier
    text = f"gripper_id,rz_min_um,rz_max_um,leak_rate_mbar_s\r\n{gid},18,22,9\r\n{gid},20,24,9\r\n"
    body = assert_problem(client.post("/v1/leakage-rates:import", content=text, headers=CSV), 422)
    assert body["errors"][0]["row"] == 3 and "overlaps row 2" in body["errors"][0]["problem"]
    assert client.get("/v1/leakage-rates").json() == before
    # a replace may move the ranges: only the rows it keeps count
    text = "gripper,rz_min_um,rz_max_um,leak_rate_mbar_s\r\nSAB 30,0,5,7\r\nSAB 30,5,20,8\r\n"
    resp = client.post("/v1/leakage-rates:import", params={"mode": "replace"}, content=text, headers=CSV)
    assert resp.status_code == 200 and resp.json()["created"] == 2 and resp.json()["deleted"] == 16, resp.text


def test_other_writers_are_told_busy_retry_while_the_data_set_is_locked(client, session_factory, monkeypatch):
    """A long import holds the data set's write lock; a writer meanwhile got "database could not
    be reached" after SQLite's 30 s timeout (PostgreSQL: it waited as long as the import)."""
    from gripdb.catalog import rows

    monkeypatch.setattr(rows, "BUSY_WAIT_S", 1)
    holder = session_factory()
    rows.lock_dataset(holder)                  # what import_csv holds until its commit
    try:
        result = {}

        def write():
            start = time.perf_counter()
            result["resp"] = client.post("/v1/grippers", json=GRIPPER, headers=WRITE)
            result["seconds"] = time.perf_counter() - start

        worker = threading.Thread(target=write)
        worker.start()
        worker.join(timeout=20)
        assert not worker.is_alive(), "the writer was not answered while the lock was held"
    finally:
        holder.rollback()
        holder.close()
    body = assert_problem(result["resp"], 503)
    assert result["resp"].headers["Retry-After"] == "1" and "retry" in body["detail"]
    assert result["seconds"] < 10
    assert client.post("/v1/grippers", json=GRIPPER, headers=WRITE).status_code == 201   # free again


# --- D: If-Match and CORS ----------------------------------------------------------------------------

@pytest.mark.parametrize("if_match, status", [('"v1"', 200), ('W/"v1"', 412), ('"v01"', 412), ('"v1 "', 412),
                                              ("*", 200), (' * ', 200), ('*, "v1"', 412), ('"v2", "v1"', 200),
                                              ('W/"v1", "v2"', 412), ("v1", 412)])
def test_if_match_is_a_strong_comparison(client, if_match, status):
    gid = client.post("/v1/grippers", json=GRIPPER, headers=WRITE).json()["id"]
    resp = client.patch(f"/v1/grippers/{gid}", json={"notes": "edited"}, headers=WRITE | {"If-Match": if_match})
    assert resp.status_code == status, resp.text
    assert client.get(f"/v1/grippers/{gid}").json()["notes"] == ("edited" if status == 200 else "")
    if status == 412:
        assert resp.headers["content-type"].startswith(PROBLEM)
        assert resp.json()["errors"][0]["field"] == "If-Match"


def test_cors_exposes_the_headers_a_page_reads(settings, engine, session_factory):
    from fastapi.testclient import TestClient

    from service.app import create_app

    app = create_app(settings.model_copy(update={"cors_origins": "https://page.example"}), engine=engine)
    with TestClient(app) as c:
        resp = c.get("/v1/grippers", headers={"Origin": "https://page.example"})
    assert resp.headers["access-control-allow-origin"] == "https://page.example"
    exposed = {h.strip().lower() for h in resp.headers["access-control-expose-headers"].split(",")}
    assert exposed >= {"etag", "location", "gripdb-stale", "x-total-count", "retry-after", "content-disposition"}

"""The measured-data REST API (issue 2), against SQLite and PostgreSQL."""

from __future__ import annotations

import math
import threading

import pytest

from service.problems import Problem
from tests.conftest import API_KEY, WRITE

PROBLEM = "application/problem+json"

NEW_GRIPPER = {"name": "FSG 80", "family": "FSG", "diameter_mm": 80.0, "internal_volume_cm3": 20.5,
               "material": "silicone"}


def assert_problem(resp, status: int):
    """The body of a problem answer with ``status``, checked against the schema the OpenAPI
    document declares for it (every error entry names its ``field``)."""
    assert resp.status_code == status, resp.text
    assert resp.headers["content-type"].startswith(PROBLEM)
    body = resp.json()
    assert body["status"] == status and body["title"] and body["type"].startswith("https://")
    Problem.model_validate(body)
    return body


def test_default_data_set_is_listed_with_totals_and_filters(client):
    page = client.get("/v1/grippers").json()
    assert page["total"] == 4
    assert sorted(g["diameter_mm"] for g in page["items"]) == [30.0, 40.0, 50.0, 60.0]
    # π·d²/4 for d = 50 mm, computed by hand: 1963.495 mm²
    sab50 = client.get("/v1/grippers", params={"diameter_mm": 50}).json()["items"]
    assert [g["name"] for g in sab50] == ["SAB 50"]
    assert sab50[0]["suction_area_mm2"] == pytest.approx(1963.495, abs=1e-3)
    assert "ILLUSTRATIVE" in sab50[0]["notes"]
    page = client.get("/v1/grippers", params={"limit": 2, "offset": 3}).json()
    assert page["total"] == 4 and len(page["items"]) == 1 and page["offset"] == 3
    assert client.get("/v1/holding-factors").json()["total"] == 24
    hf = client.get("/v1/holding-factors", params={"surface_class": "gable"}).json()
    assert hf["total"] == 4 and {row["ngoi"] for row in hf["items"]} == {0.6}
    leaks = client.get("/v1/leakage-rates", params={"gripper_id": sab50[0]["id"]}).json()["items"]
    assert [(r["rz_min_um"], r["rz_max_um"], r["leak_rate_mbar_s"]) for r in leaks] == [
        (0, 4, 7.2), (4, 9, 8.0), (9, 14, 8.8), (14, 18, 9.6)]
    assert all("ILLUSTRATIVE" in r["source"] for r in leaks)
    ej = client.get("/v1/ejectors", params={"name": "compact-2.5"}).json()["items"][0]
    assert (ej["suction_flow_l_min"], ej["air_consumption_l_min"], ej["max_vacuum_mbar"]) == (116, 180, 850)
    assert client.get("/v1/surface-classes").json()["total"] == 6


def test_writes_need_a_valid_key(client):
    assert_problem(client.post("/v1/grippers", json=NEW_GRIPPER), 401)
    assert_problem(client.post("/v1/grippers", json=NEW_GRIPPER, headers={"X-API-Key": API_KEY + "x"}), 403)
    assert client.get("/v1/grippers").json()["total"] == 4
    resp = client.post("/v1/grippers", json=NEW_GRIPPER, headers=WRITE)
    assert resp.status_code == 201, resp.text
    body = resp.json()
    assert resp.headers["ETag"] == '"v1"' and resp.headers["Location"] == f"/v1/grippers/{body['id']}"
    assert body["shape"] == "circular" and body["suction_area_mm2"] == pytest.approx(math.pi * 40 ** 2)


def test_edit_bumps_version_and_keeps_history(client):
    gid = client.post("/v1/grippers", json=NEW_GRIPPER, headers=WRITE).json()["id"]
    ds_before = client.get("/v1/dataset").json()
    resp = client.patch(f"/v1/grippers/{gid}", json={"internal_volume_cm3": 21.0},
                        headers=WRITE | {"If-Match": '"v1"'})
    assert resp.status_code == 200, resp.text
    assert resp.json()["version"] == 2 and resp.headers["ETag"] == '"v2"'
    assert resp.json()["internal_volume_cm3"] == 21.0 and resp.json()["name"] == "FSG 80"
    history = client.get(f"/v1/grippers/{gid}/versions").json()
    assert [(h["version"], h["operation"], h["content"]["internal_volume_cm3"]) for h in history] == [
        (1, "create", 20.5), (2, "update", 21.0)]
    ds_after = client.get("/v1/dataset").json()
    assert ds_after["version"] == ds_before["version"] + 1
    assert ds_after["content_sha256"] != ds_before["content_sha256"]
    assert ds_after["tables"]["grippers"]["row_versions"][str(gid)] == 2
    # PUT replaces the whole row
    full = NEW_GRIPPER | {"name": "FSG 80 b", "diameter_mm": 79.5}
    resp = client.put(f"/v1/grippers/{gid}", json=full, headers=WRITE | {"If-Match": '"v2"'})
    assert resp.status_code == 200 and resp.json()["internal_volume_cm3"] == 20.5 and resp.json()["version"] == 3


def test_write_preconditions(client):
    gid = client.post("/v1/grippers", json=NEW_GRIPPER, headers=WRITE).json()["id"]
    assert_problem(client.patch(f"/v1/grippers/{gid}", json={"notes": "x"}, headers=WRITE), 428)
    body = assert_problem(client.patch(f"/v1/grippers/{gid}", json={"notes": "x"},
                                       headers=WRITE | {"If-Match": '"v7"'}), 412)
    assert body["errors"][0]["field"] == "If-Match"
    assert_problem(client.delete(f"/v1/grippers/{gid}", headers=WRITE), 428)
    row = client.get(f"/v1/grippers/{gid}").json()
    assert row["version"] == 1 and row["notes"] == ""


@pytest.mark.parametrize("path,body", [("/v1/surface-classes", {"name": "tmp_a"}),
                                       ("/v1/grippers", NEW_GRIPPER)])
def test_a_deleted_rows_id_is_never_handed_out_again(client, path, body):
    # SQLite gives a new row max(id) + 1: after deleting the newest row its id came back, and the
    # history's unique key turned the next create into a 500 (found by fuzzing).
    first = client.post(path, json=body, headers=WRITE)
    assert first.status_code == 201, first.text
    old_id = first.json()["id"]
    assert client.delete(f"{path}/{old_id}", headers=WRITE | {"If-Match": '"v1"'}).status_code == 204
    second = client.post(path, json=body | {"name": body["name"] + "_b"}, headers=WRITE)
    assert second.status_code == 201, second.text
    assert second.json()["id"] > old_id
    assert [(h["version"], h["operation"]) for h in client.get(f"{path}/{old_id}/versions").json()] == [
        (1, "create"), (1, "delete")]
    assert [h["operation"] for h in client.get(f"{path}/{second.json()['id']}/versions").json()] == ["create"]


def test_a_patch_that_leaves_an_invalid_row_is_a_422_and_changes_nothing(client):
    # The patch schema lets each field alone be null or in range; the row after the patch must
    # still be valid: a required field set to null, or rz_max below the stored rz_min, was a 500.
    leak = client.get("/v1/leakage-rates", params={"limit": 1, "offset": 1}).json()["items"][0]
    etag = f'"v{leak["version"]}"'
    body = assert_problem(client.patch(f"/v1/leakage-rates/{leak['id']}", json={"rz_max_um": leak["rz_min_um"] / 2},
                                       headers=WRITE | {"If-Match": etag}), 422)
    assert "rz_max_um" in body["detail"]
    body = assert_problem(client.patch(f"/v1/leakage-rates/{leak['id']}", json={"source": None},
                                       headers=WRITE | {"If-Match": etag}), 422)
    assert body["errors"][0]["field"] == "source"
    sc = client.get("/v1/surface-classes").json()["items"][0]
    body = assert_problem(client.patch(f"/v1/surface-classes/{sc['id']}", json={"description": None},
                                       headers=WRITE | {"If-Match": "*"}), 422)
    assert body["errors"][0]["field"] == "description"
    gr = client.get("/v1/grippers").json()["items"][0]
    body = assert_problem(client.patch(f"/v1/grippers/{gr['id']}", json={"diameter_mm": None},
                                       headers=WRITE | {"If-Match": "*"}), 422)
    assert body["errors"][0]["field"] == "diameter_mm"
    assert client.get(f"/v1/leakage-rates/{leak['id']}").json() == leak
    assert client.get(f"/v1/surface-classes/{sc['id']}").json() == sc
    assert client.get(f"/v1/grippers/{gr['id']}").json() == gr


def test_timestamps_carry_their_offset_after_a_write_and_after_a_read(client, engine, backend):
    # RFC 3339 date-time needs an offset; SQLite keeps none, so a read lost the "Z" a write had.
    # PostgreSQL answers in the session's time zone: it must come back as UTC too.
    import datetime as dt

    from sqlalchemy import event

    if backend == "postgresql":
        @event.listens_for(engine, "connect")
        def _berlin(dbapi_conn, _record):
            with dbapi_conn.cursor() as cur:
                cur.execute("SET TIME ZONE 'Europe/Berlin'")
        engine.dispose()           # new connections, in Berlin time

    created = client.post("/v1/grippers", json=NEW_GRIPPER, headers=WRITE).json()
    read = client.get(f"/v1/grippers/{created['id']}").json()
    listed = [g for g in client.get("/v1/grippers").json()["items"] if g["id"] == created["id"]][0]
    for row in (created, read, listed):
        for key in ("created_at", "updated_at"):
            stamp = dt.datetime.fromisoformat(row[key])
            assert stamp.utcoffset() == dt.timedelta(0), row[key]
    assert dt.datetime.fromisoformat(read["created_at"]) == dt.datetime.fromisoformat(created["created_at"])
    seeded = client.get("/v1/surface-classes").json()["items"][0]      # written by the seeding, read back
    assert dt.datetime.fromisoformat(seeded["created_at"]).utcoffset() == dt.timedelta(0)
    if backend == "postgresql":
        event.remove(engine, "connect", _berlin)
        engine.dispose()


def test_two_writers_one_wins_the_other_gets_412(client):
    gid = client.post("/v1/grippers", json=NEW_GRIPPER, headers=WRITE).json()["id"]
    etag = client.get(f"/v1/grippers/{gid}").headers["ETag"]
    first = client.patch(f"/v1/grippers/{gid}", json={"notes": "writer A"}, headers=WRITE | {"If-Match": etag})
    second = client.patch(f"/v1/grippers/{gid}", json={"notes": "writer B"}, headers=WRITE | {"If-Match": etag})
    assert first.status_code == 200 and second.status_code == 412
    assert client.get(f"/v1/grippers/{gid}").json()["notes"] == "writer A"
    assert [h["content"]["notes"] for h in client.get(f"/v1/grippers/{gid}/versions").json()] == ["", "writer A"]


def test_interleaved_sessions_race_is_caught_by_the_database(session_factory):
    """Both writers read version 1 before either commits: the version-guarded UPDATE lets exactly
    one through, whatever the Python-side check saw."""
    from gripdb.catalog import rows
    from gripdb.catalog.tables import GRIPPERS
    from gripdb.errors import PreconditionFailed

    with session_factory() as s, s.begin():
        gid = rows.create_row(s, GRIPPERS, dict(NEW_GRIPPER, family="", shape="circular", notes="",
                                                   effective_area_mm2=None)).id
    a, b = session_factory(), session_factory()
    row_a, row_b = rows.get_row(a, GRIPPERS, gid), rows.get_row(b, GRIPPERS, gid)
    assert row_a.version == row_b.version == 1
    rows.update_row(a, GRIPPERS, row_a, {"notes": "A"}, 1)
    a.commit()
    with pytest.raises(PreconditionFailed):
        rows.update_row(b, GRIPPERS, row_b, {"notes": "B"}, 1)
    b.rollback()
    a.close(), b.close()
    with session_factory() as s:
        row = rows.get_row(s, GRIPPERS, gid)
        assert (row.version, row.notes) == (2, "A")
        assert [r.content["notes"] for r in rows.history(s, GRIPPERS, gid)] == ["", "A"]


def test_leakage_ranges_must_not_overlap(client):
    gid = client.get("/v1/grippers", params={"name": "SAB 40"}).json()["items"][0]["id"]
    row = {"gripper_id": gid, "rz_min_um": 17.0, "rz_max_um": 25.0, "leak_rate_mbar_s": 20.0}
    body = assert_problem(client.post("/v1/leakage-rates", json=row, headers=WRITE), 409)
    assert {e["field"] for e in body["errors"]} == {"rz_min_um", "rz_max_um"}
    ok = client.post("/v1/leakage-rates", json=row | {"rz_min_um": 18.0}, headers=WRITE)
    assert ok.status_code == 201, ok.text
    assert_problem(client.post("/v1/leakage-rates", json=row | {"rz_min_um": 30.0}, headers=WRITE), 422)
    assert_problem(client.post("/v1/leakage-rates", json=row | {"gripper_id": 9999, "rz_min_um": 18.0},
                               headers=WRITE), 422)


def test_holding_factor_pairs_are_unique_and_bounded(client):
    gid = client.get("/v1/grippers", params={"name": "SAB 40"}).json()["items"][0]["id"]
    dup = {"gripper_id": gid, "surface_class": "plane", "ngoi": 0.95}
    assert_problem(client.post("/v1/holding-factors", json=dup, headers=WRITE), 409)
    body = assert_problem(client.post("/v1/holding-factors", json=dup | {"ngoi": 1.6}, headers=WRITE), 422)
    assert body["errors"][0]["field"] == "ngoi" and body["errors"][0]["limit"] == {"le": 1.5}
    assert_problem(client.post("/v1/holding-factors", json=dup | {"surface_class": "saddle"}, headers=WRITE), 422)
    assert client.post("/v1/surface-classes", json={"name": "saddle"}, headers=WRITE).status_code == 201
    assert client.post("/v1/holding-factors", json=dup | {"surface_class": "saddle", "ngoi": 0.3},
                       headers=WRITE).status_code == 201


def test_delete_referenced_gripper_conflicts_unless_cascade(client):
    g = client.get("/v1/grippers", params={"name": "SAB 30"}).json()["items"][0]
    body = assert_problem(client.delete(f"/v1/grippers/{g['id']}", headers=WRITE | {"If-Match": '"v1"'}), 409)
    assert "holding_factors" in body["detail"]
    assert client.get("/v1/holding-factors", params={"gripper_id": g["id"]}).json()["total"] == 6
    resp = client.delete(f"/v1/grippers/{g['id']}", params={"cascade": True}, headers=WRITE | {"If-Match": '"v1"'})
    assert resp.status_code == 204
    assert_problem(client.get(f"/v1/grippers/{g['id']}"), 404)
    assert client.get("/v1/holding-factors", params={"gripper_id": g["id"]}).json()["total"] == 0
    assert client.get("/v1/leakage-rates", params={"gripper_id": g["id"]}).json()["total"] == 0
    # the deleted content stays retrievable
    history = client.get(f"/v1/grippers/{g['id']}/versions").json()
    assert history[-1]["operation"] == "delete" and history[-1]["content"]["name"] == "SAB 30"


def test_csv_export_import_round_trip(client):
    exported = client.get("/v1/grippers", params={"format": "csv"})
    assert exported.status_code == 200 and exported.headers["content-type"].startswith("text/csv")
    assert client.get("/v1/grippers", headers={"Accept": "text/csv"}).text == exported.text
    lines = exported.text.strip().splitlines()
    assert lines[0].split(",")[:4] == ["id", "version", "name", "family"]
    assert len(lines) == 5
    edited = exported.text.replace("SAB,circular,40.0,,4.4", "SAB,circular,40.0,,4.6")
    assert edited != exported.text
    resp = client.post("/v1/grippers:import", content=edited, headers=WRITE | {"Content-Type": "text/csv"})
    assert resp.status_code == 200, resp.text
    assert resp.json() | {"dataset_version": 0} == {"table": "grippers", "rows": 4, "created": 0, "updated": 1,
                                                    "unchanged": 3, "deleted": 0, "dataset_version": 0}
    sab40 = client.get("/v1/grippers", params={"name": "SAB 40"}).json()["items"][0]
    assert sab40["internal_volume_cm3"] == 4.6 and sab40["version"] == 2


def test_a_tables_own_export_imports_back_unchanged(client):
    # A "\r" inside a text went out unquoted (the writer ended lines with "\n" only) and the
    # import refused the table's own export; the import also trimmed every value, so a text with
    # blanks around it came back changed (and a name ending in a blank was created again: names
    # may no longer end in one).
    made = [client.post("/v1/surface-classes", json={"name": "cr_text", "description": "line 1\rline 2\n"},
                        headers=WRITE),
            client.post("/v1/ejectors", json={"name": "N Z", "suction_flow_l_min": 50.0, "air_consumption_l_min": 90.0,
                                              "max_vacuum_mbar": 800.0, "source": "  measured by hand  "},
                        headers=WRITE)]
    assert all(r.status_code == 201 for r in made), [r.text for r in made]
    for path in ("/v1/surface-classes", "/v1/ejectors", "/v1/grippers", "/v1/holding-factors", "/v1/leakage-rates"):
        before = client.get(path, params={"limit": 500}).json()
        exported = client.get(path, params={"format": "csv"})
        assert exported.status_code == 200, exported.text
        resp = client.post(f"{path}:import", content=exported.content, headers=WRITE | {"Content-Type": "text/csv"})
        assert resp.status_code == 200, (path, resp.text)
        counts = resp.json()
        assert counts["created"] == counts["updated"] == counts["deleted"] == 0, (path, counts)
        assert counts["unchanged"] == before["total"]
        assert client.get(path, params={"limit": 500}).json() == before
    assert client.get("/v1/surface-classes", params={"name": "cr_text"}).json()["items"][0]["description"] == \
        "line 1\rline 2\n"


def test_names_cannot_end_in_a_blank_and_hand_written_csv_blanks_are_dropped(client):
    for name in ("NZ ", " NZ"):
        body = assert_problem(client.post("/v1/ejectors", json={"name": name, "suction_flow_l_min": 50.0,
                                                                "air_consumption_l_min": 90.0, "max_vacuum_mbar": 800.0},
                                          headers=WRITE), 422)
        assert body["errors"][0]["field"] == "name"
    text = "gripper, surface_class, ngoi, source\r\nSAB 30, plane, 0.97,  kept as written \r\n"
    resp = client.post("/v1/holding-factors:import", content=text, headers=WRITE | {"Content-Type": "text/csv"})
    assert resp.status_code == 200, resp.text
    assert resp.json()["updated"] == 1
    gid = client.get("/v1/grippers", params={"name": "SAB 30"}).json()["items"][0]["id"]
    row = client.get("/v1/holding-factors", params={"gripper_id": gid, "surface_class": "plane"}).json()["items"][0]
    assert row["ngoi"] == 0.97 and row["source"] == "  kept as written "


def test_concurrent_creates_all_succeed_with_distinct_ids(client):
    # The id for a new row is read before the INSERT; two creates must not read the same one
    # (on SQLite they did, and one of them got a 409).
    from concurrent.futures import ThreadPoolExecutor

    def create(i):
        return client.post("/v1/surface-classes", json={"name": f"par_{i}"}, headers=WRITE)

    with ThreadPoolExecutor(8) as pool:
        responses = list(pool.map(create, range(48)))
    assert [r.status_code for r in responses] == [201] * 48, [r.text for r in responses if r.status_code != 201][:2]
    ids = [r.json()["id"] for r in responses]
    assert len(set(ids)) == 48
    assert client.get("/v1/surface-classes").json()["total"] == 6 + 48


def test_concurrent_patches_of_one_version_have_exactly_one_winner(client):
    # 20 writers, each based on version 1 (If-Match "v1"), at once: one is applied, the 19 others
    # are 412 problems naming If-Match, and the row and its history hold the winner's value only
    # (issue 18's adversarial session found this by hand; kept as a test).
    from concurrent.futures import ThreadPoolExecutor

    gid = client.post("/v1/grippers", json=NEW_GRIPPER, headers=WRITE).json()["id"]
    barrier = threading.Barrier(20)

    def patch(i):
        barrier.wait()
        return client.patch(f"/v1/grippers/{gid}", json={"internal_volume_cm3": 30.0 + i},
                            headers=WRITE | {"If-Match": '"v1"'})

    with ThreadPoolExecutor(20) as pool:
        responses = list(pool.map(patch, range(20)))
    statuses = sorted(r.status_code for r in responses)
    assert statuses == [200] + [412] * 19, [r.text for r in responses if r.status_code not in (200, 412)][:2]
    winner = next(r.json() for r in responses if r.status_code == 200)
    for lost in (r for r in responses if r.status_code == 412):
        assert assert_problem(lost, 412)["errors"][0]["field"] == "If-Match"
    stored = client.get(f"/v1/grippers/{gid}").json()
    assert stored["version"] == 2 and stored["internal_volume_cm3"] == winner["internal_volume_cm3"]
    history = client.get(f"/v1/grippers/{gid}/versions").json()
    assert [(h["version"], h["content"]["internal_volume_cm3"]) for h in history] == [
        (1, 20.5), (2, winner["internal_volume_cm3"])]


def test_csv_with_gripper_names_and_replace_mode(client):
    csv_text = ("gripper,surface_class,ngoi,source\n"
                "SAB 30,plane,0.97,lab 2026\n"
                "SAB 30,gable,0.55,lab 2026\n")
    resp = client.post("/v1/holding-factors:import", params={"mode": "replace"}, content=csv_text,
                       headers=WRITE | {"Content-Type": "text/csv"})
    assert resp.status_code == 200, resp.text
    assert resp.json()["updated"] == 2 and resp.json()["deleted"] == 22
    rows = client.get("/v1/holding-factors").json()["items"]
    assert sorted((r["surface_class"], r["ngoi"]) for r in rows) == [("gable", 0.55), ("plane", 0.97)]


CSV = WRITE | {"Content-Type": "text/csv"}


def edit_csv(text: str, edit, columns: list[str] | None = None) -> str:
    """``text`` with ``edit(row)`` applied to every row (a dict of cells), written with ``columns``
    (default the file's own), as a spreadsheet user would."""
    import csv
    import io

    rows = list(csv.DictReader(io.StringIO(text)))
    for row in rows:
        edit(row)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns or list(rows[0]), lineterminator="\r\n", extrasaction="ignore")
    writer.writeheader()
    writer.writerows(rows)
    return buf.getvalue()


def test_importing_an_old_export_over_a_newer_row_is_a_412_and_changes_nothing(client):
    # The import ignored the export's version column: an old export silently reverted the newer
    # values of a row ("updated": 1), where the JSON API answers 412.
    old_export = client.get("/v1/ejectors", params={"format": "csv"}).text
    stale = client.get("/v1/ejectors", params={"name": "compact-2.5"}).json()["items"][0]
    resp = client.patch(f"/v1/ejectors/{stale['id']}", json={"air_consumption_l_min": 190.0},
                        headers=WRITE | {"If-Match": '"v1"'})
    assert resp.status_code == 200 and resp.json()["version"] == 2, resp.text
    before = client.get("/v1/ejectors").json()
    ds_before = client.get("/v1/dataset").json()["version"]

    # row 2 (compact-1.0, still at version 1) is a valid edit; row 4 is the stale compact-2.5
    def bigger_first(row):
        if row["name"] == "compact-1.0":
            row["air_consumption_l_min"] = "50.0"

    edited = edit_csv(old_export, bigger_first)
    body = assert_problem(client.post("/v1/ejectors:import", content=edited, headers=CSV), 412)
    assert body["errors"] == [{"field": "version", "row": 4, "column": "version", "value": 1, "problem": body["errors"][0]["problem"]}]
    assert "version 2, not 1" in body["errors"][0]["problem"]
    assert "row 4" in body["detail"] and "'version'" in body["detail"]
    assert client.get("/v1/ejectors").json() == before          # compact-1.0 kept its 45 l/min
    assert client.get("/v1/dataset").json()["version"] == ds_before

    # a blank version cell, or no version column, is the upsert by name it always was
    blanked = edit_csv(edited, lambda row: row.update(version=""))
    resp = client.post("/v1/ejectors:import", content=blanked, headers=CSV)
    assert resp.status_code == 200, resp.text
    # compact-1.0 edited, compact-2.5 reverted; compact-1.5 and compact-1.5-curve as they were
    assert (resp.json()["updated"], resp.json()["unchanged"]) == (2, 2)
    rows = {r["name"]: r for r in client.get("/v1/ejectors").json()["items"]}
    assert rows["compact-1.0"]["air_consumption_l_min"] == 50.0 and rows["compact-1.0"]["version"] == 2
    assert rows["compact-2.5"]["air_consumption_l_min"] == 180.0 and rows["compact-2.5"]["version"] == 3
    # (the valve columns stay: a column left out is its default, null, which would change every row)
    no_column = edit_csv(old_export, lambda _row: None, columns=[
        "name", "suction_flow_l_min", "air_consumption_l_min", "max_vacuum_mbar", "switching_time_s",
        "min_hysteresis_mbar", "max_switching_hz", "source"])
    resp = client.post("/v1/ejectors:import", content=no_column, headers=CSV)
    assert resp.status_code == 200 and resp.json()["updated"] == 1, resp.text   # compact-1.0 back to 45
    # a fresh export (versions current) imports an edit
    fresh = client.get("/v1/ejectors", params={"format": "csv"}).text
    resp = client.post("/v1/ejectors:import", content=fresh.replace("180.0", "181.0"), headers=CSV)
    assert resp.status_code == 200 and resp.json()["updated"] == 1, resp.text


def test_an_import_row_whose_id_belongs_to_another_row_is_a_409_and_changes_nothing(client):
    # The import matched by name only: a row renamed in the export (id kept) was created as a
    # second row beside the old one, and an id belonging to another row went unnoticed.
    export = client.get("/v1/ejectors", params={"format": "csv"}).text
    ids = {r["name"]: r["id"] for r in client.get("/v1/ejectors").json()["items"]}
    before = client.get("/v1/ejectors").json()

    def swap(row):
        row["id"] = str(ids["compact-1.5"] if row["name"] == "compact-1.0" else row["id"])

    body = assert_problem(client.post("/v1/ejectors:import", content=edit_csv(export, swap), headers=CSV), 409)
    assert (body["errors"][0]["row"], body["errors"][0]["column"], body["errors"][0]["value"]) == \
        (2, "id", ids["compact-1.5"])
    assert f"has id {ids['compact-1.0']}, not {ids['compact-1.5']}" in body["detail"]

    def rename(row):
        if row["name"] == "compact-1.5":
            row["name"], row["suction_flow_l_min"] = "compact-1.5 b", "61.0"

    body = assert_problem(client.post("/v1/ejectors:import", content=edit_csv(export, rename), headers=CSV), 409)
    assert (body["errors"][0]["row"], body["errors"][0]["column"]) == (3, "id")
    assert "name='compact-1.5'" in body["detail"] and "name='compact-1.5 b'" in body["detail"]
    assert client.get("/v1/ejectors").json() == before
    # a blank id creates the renamed row as a new one, as before
    blank = edit_csv(export, lambda row: (rename(row), row.update(id="")))
    resp = client.post("/v1/ejectors:import", content=blank, headers=CSV)
    assert resp.status_code == 200 and resp.json()["created"] == 1, resp.text
    # an id that is not a whole number
    body = assert_problem(client.post("/v1/ejectors:import", content=export.replace(f"\r\n{ids['compact-1.0']},",
                                                                                    "\r\nx1,"), headers=CSV), 422)
    assert (body["errors"][0]["row"], body["errors"][0]["column"]) == (2, "id")
    assert body["errors"][0]["limit"] == {"ge": 1, "le": 2**31 - 1}      # PostgreSQL's integer


def test_a_holding_factor_moved_to_another_surface_class_under_its_id_is_a_409(client):
    # Holding factors are matched by gripper and surface class: a row whose surface class was
    # edited in the export was created as a new row beside the old one.
    assert client.post("/v1/surface-classes", json={"name": "saddle"}, headers=WRITE).status_code == 201
    export = client.get("/v1/holding-factors", params={"format": "csv"}).text
    first = client.get("/v1/holding-factors").json()["items"][0]

    def move(row):
        if row["id"] == str(first["id"]):
            row["surface_class"] = "saddle"

    body = assert_problem(client.post("/v1/holding-factors:import", content=edit_csv(export, move), headers=CSV), 409)
    assert (body["errors"][0]["row"], body["errors"][0]["column"], body["errors"][0]["value"]) == \
        (2, "id", first["id"])
    assert f"surface_class='{first['surface_class']}'" in body["detail"] and "surface_class='saddle'" in body["detail"]
    assert client.get("/v1/holding-factors").json()["total"] == 24


def test_replace_import_of_grippers_deletes_referencing_rows_only_with_cascade(client):
    # The replace was refused for referenced grippers with "pass cascade=true", which the
    # import did not accept.
    export = client.get("/v1/grippers", params={"format": "csv"}).text
    kept = [line for line in export.splitlines(keepends=True) if ",SAB 50," not in line and ",SAB 60," not in line]
    assert len(kept) == 3
    ids = {g["name"]: g["id"] for g in client.get("/v1/grippers").json()["items"]}
    body = assert_problem(client.post("/v1/grippers:import", params={"mode": "replace"}, content="".join(kept),
                                      headers=CSV), 422)
    assert f"gripper {ids['SAB 50']}" in body["detail"] and "cascade=true" in body["detail"]
    assert client.get("/v1/grippers").json()["total"] == 4
    assert client.get("/v1/holding-factors").json()["total"] == 24
    assert client.get("/v1/leakage-rates").json()["total"] == 16
    assert_problem(client.post("/v1/grippers:import", params={"cascade": True}, content="".join(kept),
                               headers=CSV), 422)                       # nothing to cascade in an upsert
    resp = client.post("/v1/grippers:import", params={"mode": "replace", "cascade": True}, content="".join(kept),
                       headers=CSV)
    assert resp.status_code == 200, resp.text
    assert {k: resp.json()[k] for k in ("created", "updated", "unchanged", "deleted")} == \
        {"created": 0, "updated": 0, "unchanged": 2, "deleted": 2}
    assert sorted(g["name"] for g in client.get("/v1/grippers").json()["items"]) == ["SAB 30", "SAB 40"]
    for path, per_gripper in (("/v1/holding-factors", 6), ("/v1/leakage-rates", 4)):
        rows = client.get(path, params={"limit": 500}).json()["items"]
        assert sorted(r["gripper_id"] for r in rows) == sorted([ids["SAB 30"], ids["SAB 40"]] * per_gripper), path
    # the other tables untouched: 4 ejectors (three constant, compact-1.5-curve) with its 9 curve points
    assert client.get("/v1/surface-classes").json()["total"] == 6 and client.get("/v1/ejectors").json()["total"] == 4
    assert client.get("/v1/ejector-curve-points").json()["total"] == 9
    assert client.get(f"/v1/grippers/{ids['SAB 60']}/versions").json()[-1]["operation"] == "delete"


@pytest.mark.parametrize("bad_cell, column, limit", [("abc", "internal_volume_cm3", None),
                                                     ("nan", "internal_volume_cm3", None),
                                                     ("-3", "internal_volume_cm3", {"ge": 0}),
                                                     ("10001", "internal_volume_cm3", {"le": 10000})])
def test_bad_csv_row_changes_nothing(client, bad_cell, column, limit):
    before = client.get("/v1/grippers", params={"format": "csv"}).text
    ds_before = client.get("/v1/dataset").json()["version"]
    csv_text = ("name,family,diameter_mm,internal_volume_cm3\n"
                "NEW 20,X,20.0,1.0\n"
                "SAB 30,SAB,30.0,2.5\n"
                f"NEW 25,X,25.0,{bad_cell}\n")
    body = assert_problem(client.post("/v1/grippers:import", content=csv_text,
                                      headers=WRITE | {"Content-Type": "text/csv"}), 422)
    assert body["errors"][0]["row"] == 4 and body["errors"][0]["column"] == column
    assert body["errors"][0].get("limit") == limit        # the bound broken, as the JSON API gives it
    assert "row 4" in body["detail"]
    assert client.get("/v1/grippers", params={"format": "csv"}).text == before
    assert client.get("/v1/dataset").json()["version"] == ds_before


def test_csv_import_rejects_unknown_columns_and_wrong_type(client):
    body = assert_problem(client.post("/v1/ejectors:import", content="name,colour\nx,red\n",
                                      headers=WRITE | {"Content-Type": "text/csv"}), 422)
    assert body["errors"][0]["column"] == "colour"
    assert_problem(client.post("/v1/ejectors:import", content="name\nx\n",
                               headers=WRITE | {"Content-Type": "application/json"}), 415)
    assert_problem(client.post("/v1/ejectors:import", content="name\nx\n", headers={"Content-Type": "text/csv"}), 401)


@pytest.mark.parametrize("raw, field", [
    ('{"name": "X", "diameter_mm": NaN, "internal_volume_cm3": 1}', "diameter_mm"),
    ('{"name": "X", "diameter_mm": Infinity, "internal_volume_cm3": 1}', "diameter_mm"),
    ('{"name": "X", "diameter_mm": -Infinity, "internal_volume_cm3": 1}', "diameter_mm"),
    ('{"name": "X", "diameter_mm": 1e309, "internal_volume_cm3": 1}', "diameter_mm"),
    ('{"name": "X", "diameter_mm": true, "internal_volume_cm3": 1}', "diameter_mm"),
    ('{"name": "X", "diameter_mm": "1.5", "internal_volume_cm3": 1}', "diameter_mm"),
    ('{"name": "X", "diameter_mm": 30, "internal_volume_cm3": 1, "colour": "red"}', "colour"),
    ('{"name": "X", "diameter_mm": 0, "internal_volume_cm3": 1}', "diameter_mm"),
    ('{"name": "X", "internal_volume_cm3": 1}', "diameter_mm"),
    ('{"name": "X", "diameter_mm": 30, "internal_volume_cm3": 1, "shape": "oval"}', "shape"),
])
def test_bad_json_is_a_422_problem_naming_the_field(client, raw, field):
    resp = client.post("/v1/grippers", content=raw, headers=WRITE | {"Content-Type": "application/json"})
    body = assert_problem(resp, 422)
    assert field in {e["field"] for e in body["errors"]}
    assert client.get("/v1/grippers").json()["total"] == 4


def test_malformed_json_and_oversized_body(client):
    body = assert_problem(client.post("/v1/grippers", content="{not json", headers=WRITE | {
        "Content-Type": "application/json"}), 422)
    assert body["errors"]
    # JSON cut short: the body is named, the character position given (it was the "field")
    body = assert_problem(client.post("/v1/grippers", content='{"a":1', headers=WRITE | {
        "Content-Type": "application/json"}), 422)
    assert body["errors"][0]["field"] == "body" and body["errors"][0]["position"] == 6
    huge = '{"name": "X", "notes": "' + "a" * 2_000_000 + '", "diameter_mm": 30, "internal_volume_cm3": 1}'
    body = assert_problem(client.post("/v1/grippers", content=huge, headers=WRITE | {
        "Content-Type": "application/json"}), 413)
    assert body["errors"][0]["limit"]["max_bytes"] == 1_000_000


def test_a_body_that_is_not_utf8_is_a_422_naming_the_body(client):
    # FastAPI answers an undecodable body with an undocumented 400 (found by schemathesis).
    body = assert_problem(client.post("/v1/surface-classes", content=b"\xff\xfe{", headers=WRITE | {
        "Content-Type": "application/json"}), 422)
    assert body["errors"] == [{"field": "body", "problem": "not decodable as JSON (UTF-8)", "code": "json_invalid"}]
    assert client.get("/v1/surface-classes").json()["total"] == 6


def test_405_names_every_method_of_the_resource(client):
    # Starlette named only the first matching route's methods (RFC 9110 wants all of them).
    resp = client.request("OPTIONS", "/v1/grippers")
    assert_problem(resp, 405)
    assert resp.headers["Allow"] == "GET, POST"
    gid = client.get("/v1/grippers").json()["items"][0]["id"]
    resp = client.post(f"/v1/grippers/{gid}", json={})
    assert_problem(resp, 405)
    assert resp.headers["Allow"] == "DELETE, GET, PATCH, PUT"
    assert client.delete("/v1/parts").headers["Allow"] == "GET, POST"


def test_openapi_declares_the_problem_documents_the_service_sends(client):
    spec = client.get("/openapi.json").json()
    assert "HTTPValidationError" not in spec["components"]["schemas"]
    for path, operations in spec["paths"].items():
        for method, operation in operations.items():
            for code, response in operation["responses"].items():
                if code.startswith(("4", "5")):
                    assert list(response["content"]) == [PROBLEM], (method, path, code)
    # and what is declared is what comes back: a 422 of a path parameter
    resp = client.get("/v1/grippers/0")
    assert_problem(resp, 422)
    assert "422" in spec["paths"]["/v1/grippers/{row_id}"]["get"]["responses"]


def test_unknown_row_and_route_are_problems(client):
    assert_problem(client.get("/v1/ejectors/9999"), 404)
    assert_problem(client.get("/v1/nothing-here"), 404)
    assert_problem(client.get("/v1/ejectors", params={"limit": 0}), 422)


def test_health_and_readiness(client, backend):
    assert client.get("/healthz").json()["status"] == "ok"
    ready = client.get("/readyz").json()
    assert ready["status"] == "ready" and ready["database"] == backend


def test_openapi_has_stable_unique_operation_ids(client):
    spec = client.get("/openapi.json").json()
    ids = [op["operationId"] for path in spec["paths"].values() for op in path.values()]
    assert len(ids) == len(set(ids))
    for expected in ["list_grippers", "get_gripper", "create_gripper", "replace_gripper", "update_gripper",
                     "delete_gripper", "import_grippers", "list_leakage_rates", "create_holding_factor",
                     "get_dataset", "get_health", "get_readiness"]:
        assert expected in ids
    assert client.get("/docs").status_code == 200


def test_restart_keeps_the_data(database_url, settings, session_factory):
    from fastapi.testclient import TestClient

    from gripdb.db import make_engine
    from service.app import create_app

    for attempt in range(2):
        engine = make_engine(database_url)
        with TestClient(create_app(settings, engine=engine)) as c:
            if attempt == 0:
                assert c.post("/v1/ejectors", json={"name": "big-one", "suction_flow_l_min": 200.0,
                                                    "air_consumption_l_min": 300.0, "max_vacuum_mbar": 900.0},
                              headers=WRITE).status_code == 201
            else:
                rows = c.get("/v1/ejectors", params={"name": "big-one"}).json()["items"]
                assert [r["suction_flow_l_min"] for r in rows] == [200.0]
        engine.dispose()


def test_unknown_query_parameters_are_a_422_naming_them(client):
    # A misspelt filter was ignored: /v1/grippers?nmae=SAB 30 answered with every gripper.
    body = assert_problem(client.get("/v1/grippers", params={"nmae": "SAB 30"}), 422)
    assert body["errors"] == [{"field": "nmae", "value": "SAB 30", "problem": "unknown query parameter",
                               "limit": {"allowed": ["diameter_mm", "family", "format", "limit", "name", "offset"]}}]
    assert "nmae" in body["detail"]
    # the declared ones still work, on every kind of operation
    assert client.get("/v1/grippers", params={"name": "SAB 30"}).json()["total"] == 1
    assert client.get("/v1/holding-factors", params={"surface_class": "plane", "limit": 2}).status_code == 200
    row = client.get("/v1/ejectors").json()["items"][0]
    assert_problem(client.get(f"/v1/ejectors/{row['id']}", params={"verbose": "1"}), 422)
    assert_problem(client.delete(f"/v1/ejectors/{row['id']}", params={"cascde": "true"},
                                 headers=WRITE | {"If-Match": f'"v{row["version"]}"'}), 422)
    assert client.get(f"/v1/ejectors/{row['id']}").status_code == 200          # nothing was deleted
    assert_problem(client.post("/v1/calculations/air-consumption", params={"debug": "1"}, json={}), 422)


@pytest.mark.parametrize("path, body, field, limit", [
    ("/v1/grippers", {"name": "dust", "diameter_mm": 7e-127, "internal_volume_cm3": 1.0}, "diameter_mm", {"ge": 0.1}),
    ("/v1/grippers", {"name": "dust", "diameter_mm": 30.0, "effective_area_mm2": 1e-300, "internal_volume_cm3": 1.0},
     "effective_area_mm2", {"ge": 0.005}),
    ("/v1/ejectors", {"name": "none", "suction_flow_l_min": 5e-324, "air_consumption_l_min": 10.0,
                      "max_vacuum_mbar": 800.0}, "suction_flow_l_min", {"ge": 0.001}),
    ("/v1/ejectors", {"name": "none", "suction_flow_l_min": 50.0, "air_consumption_l_min": 2.2e-308,
                      "max_vacuum_mbar": 800.0}, "air_consumption_l_min", {"ge": 0.001}),
    ("/v1/ejectors", {"name": "none", "suction_flow_l_min": 50.0, "air_consumption_l_min": 10.0,
                      "max_vacuum_mbar": 1e-9}, "max_vacuum_mbar", {"ge": 1}),
])
def test_rows_below_physical_floors_are_refused(client, path, body, field, limit):
    # Fuzzing stored a gripper of 7e-127 mm and an ejector of 5e-324 l/min ("> 0" was the only
    # bound); every calculation using them underflowed, some into a 500.
    total = client.get(path).json()["total"]
    problem = assert_problem(client.post(path, json=body, headers=WRITE), 422)
    assert [(e["field"], e["limit"]) for e in problem["errors"]] == [(field, limit)]
    assert client.get(path).json()["total"] == total


def test_an_ngoi_below_its_floor_is_refused(client):
    gripper = client.get("/v1/grippers").json()["items"][0]
    assert client.post("/v1/surface-classes", json={"name": "felt"}, headers=WRITE).status_code == 201
    body = {"gripper_id": gripper["id"], "surface_class": "felt", "ngoi": 5e-324}
    problem = assert_problem(client.post("/v1/holding-factors", json=body, headers=WRITE), 422)
    assert [(e["field"], e["limit"]) for e in problem["errors"]] == [("ngoi", {"ge": 0.001})]
    assert client.post("/v1/holding-factors", json=body | {"ngoi": 0.001}, headers=WRITE).status_code == 201

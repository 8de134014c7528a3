"""Ejector curves in the data tables (issue 13, docs/model.md §8.1): the ejector-curve-points table,
the curve inline in the ejector, PUT of a whole curve, CSV round trips, the valve columns, and the
jobs' snapshot and staleness; against SQLite and PostgreSQL."""

from __future__ import annotations

import csv
import io

import pytest

from tests.api.test_data_api import assert_problem
from tests.api.test_dimensionings_api import job_body, wait_done
from tests.api.test_parts_api import upload
from tests.conftest import WRITE
from tests.meshes import plate, stl_bytes

CSV = WRITE | {"Content-Type": "text/csv"}
P_N = 1013.25
#: the Pneumax shape of docs/model.md §8.1, Nl/s at 0, 10, …, 80 % of p_n
SHAPE_NL_S = [10.9, 5.7, 3.8, 2.5, 1.4, 1.1, 0.8, 0.48, 0.0]


@pytest.fixture
def plate_part(client):
    resp = upload(client, stl_bytes(plate()), roughness_rz_um=2.0, mass_kg=3.0)
    assert resp.status_code == 201
    return resp.json()["id"]


def ejector(client, name: str) -> dict:
    items = client.get("/v1/ejectors", params={"name": name}).json()["items"]
    assert len(items) == 1, items
    return items[0]


def new_ejector(client, name: str = "lab ejector") -> dict:
    resp = client.post("/v1/ejectors", json={"name": name, "suction_flow_l_min": 40.0, "air_consumption_l_min": 70.0,
                                             "max_vacuum_mbar": 800.0, "source": "our lab"}, headers=WRITE)
    assert resp.status_code == 201, resp.text
    return resp.json()


def add_point(client, ejector_id: int, vacuum: float, flow: float):
    return client.post("/v1/ejector-curve-points", headers=WRITE,
                       json={"ejector_id": ejector_id, "vacuum_mbar": vacuum, "suction_flow_nl_min": flow})


def pairs(curve: list[dict] | None) -> list[tuple[float, float]] | None:
    return None if curve is None else [(p["vacuum_mbar"], p["suction_flow_nl_min"]) for p in curve]


def read_csv(text: str) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(text)))


def write_csv(rows: list[dict[str, str]], columns: list[str]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\r\n", extrasaction="ignore")
    writer.writeheader()
    writer.writerows(rows)
    return buf.getvalue()


# --- the default data set -----------------------------------------------------------------------------

def test_the_default_curve_ejector_shows_the_scaled_pneumax_curve_inline(client):
    curved = ejector(client, "compact-1.5-curve")
    # §8.1 by hand: Δp_j = j·10 % of 1013.25 mbar, Q_j = 60 Nl/min · shape_j / 10.9 (to 1e-3)
    expected = [(round(j * 0.1 * P_N, 3), round(60.0 * q / 10.9, 3)) for j, q in enumerate(SHAPE_NL_S)]
    assert expected[1] == (101.325, 31.376) and expected[-1] == (810.6, 0.0)
    got = pairs(curved["curve"])
    assert [v for v, _ in got] == pytest.approx([v for v, _ in expected], abs=1e-9)
    assert [q for _, q in got] == pytest.approx([q for _, q in expected], abs=1e-9)
    assert curved["curve_complete"] is True
    assert (curved["suction_flow_l_min"], curved["air_consumption_l_min"], curved["max_vacuum_mbar"]) == (60, 90, 810.6)
    assert "ILLUSTRATIVE" in curved["source"]
    # the same, one ejector at a time, and its points are rows of their own table, marked illustrative
    assert client.get(f"/v1/ejectors/{curved['id']}").json() == curved
    points = client.get("/v1/ejector-curve-points", params={"ejector_id": curved["id"]}).json()
    assert points["total"] == 9 and all("ILLUSTRATIVE" in p["source"] for p in points["items"])
    # the valve defaults of §8.4 on every default ejector; the constant ones have no curve
    for e in client.get("/v1/ejectors").json()["items"]:
        assert (e["switching_time_s"], e["min_hysteresis_mbar"], e["max_switching_hz"]) == (0.010, 10.0, 2.0)
        if e["name"] != "compact-1.5-curve":
            assert e["curve"] is None and e["curve_complete"] is None


# --- the valve columns ----------------------------------------------------------------------------------

def test_valve_columns_are_nullable_and_bounded(client):
    made = new_ejector(client)
    assert (made["switching_time_s"], made["min_hysteresis_mbar"], made["max_switching_hz"]) == (None, None, None)
    for field, value, limit in (("switching_time_s", -0.001, {"ge": 0.0}), ("switching_time_s", 10.5, {"le": 10.0}),
                                ("min_hysteresis_mbar", -1.0, {"ge": 0.0}),
                                ("min_hysteresis_mbar", 1013.25, {"lt": 1013.25}),
                                ("max_switching_hz", 0.0, {"gt": 0.0}), ("max_switching_hz", 1001.0, {"le": 1000.0})):
        body = assert_problem(client.patch(f"/v1/ejectors/{made['id']}", json={field: value},
                                           headers=WRITE | {"If-Match": '"v1"'}), 422)
        assert body["errors"][0]["field"] == field and body["errors"][0]["limit"] == limit, body
    resp = client.patch(f"/v1/ejectors/{made['id']}", json={"switching_time_s": 0.0, "max_switching_hz": 5.0},
                        headers=WRITE | {"If-Match": '"v1"'})
    assert resp.status_code == 200 and (resp.json()["switching_time_s"], resp.json()["max_switching_hz"]) == (0.0, 5.0)
    # null switches a rule off again
    resp = client.patch(f"/v1/ejectors/{made['id']}", json={"max_switching_hz": None}, headers=WRITE | {"If-Match": '"v2"'})
    assert resp.status_code == 200 and resp.json()["max_switching_hz"] is None
    # in CSV a blank cell is null, and the export imports back unchanged
    exported = client.get("/v1/ejectors", params={"format": "csv"}).text
    row = next(r for r in read_csv(exported) if r["name"] == "lab ejector")
    assert (row["switching_time_s"], row["min_hysteresis_mbar"], row["max_switching_hz"]) == ("0.0", "", "")
    resp = client.post("/v1/ejectors:import", content=exported, headers=CSV)
    assert resp.status_code == 200 and resp.json()["unchanged"] == 5 and resp.json()["updated"] == 0, resp.text


# --- rows of the curve table ------------------------------------------------------------------------------

def test_curve_points_are_versioned_rows_with_etags(client):
    eid = new_ejector(client)["id"]
    first = add_point(client, eid, 0.0, 40.0)
    assert first.status_code == 201 and first.headers["ETag"] == '"v1"', first.text
    assert first.headers["Location"] == f"/v1/ejector-curve-points/{first.json()['id']}"
    last = add_point(client, eid, 500.0, 0.0).json()
    assert pairs(client.get(f"/v1/ejectors/{eid}").json()["curve"]) == [(0.0, 40.0), (500.0, 0.0)]
    # a stale If-Match changes nothing
    pid = first.json()["id"]
    assert_problem(client.patch(f"/v1/ejector-curve-points/{pid}", json={"suction_flow_nl_min": 35.0},
                                headers=WRITE | {"If-Match": '"v7"'}), 412)
    assert client.get(f"/v1/ejector-curve-points/{pid}").json()["suction_flow_nl_min"] == 40.0
    resp = client.patch(f"/v1/ejector-curve-points/{pid}", json={"suction_flow_nl_min": 35.0},
                        headers=WRITE | {"If-Match": '"v1"'})
    assert resp.status_code == 200 and resp.headers["ETag"] == '"v2"' and resp.json()["version"] == 2
    history = client.get(f"/v1/ejector-curve-points/{pid}/versions").json()
    assert [(h["operation"], h["content"]["suction_flow_nl_min"]) for h in history] == [("create", 40.0),
                                                                                        ("update", 35.0)]
    # a second point at the same vacuum: the natural key
    assert_problem(add_point(client, eid, 500.0, 0.0), 409)
    # delete: If-Match required; the curve left is one point, not usable, and says so
    assert_problem(client.delete(f"/v1/ejector-curve-points/{last['id']}", headers=WRITE), 428)
    assert client.delete(f"/v1/ejector-curve-points/{last['id']}", headers=WRITE | {"If-Match": '"v1"'}).status_code == 204
    shown = client.get(f"/v1/ejectors/{eid}").json()
    assert pairs(shown["curve"]) == [(0.0, 35.0)] and shown["curve_complete"] is False
    curve = client.get(f"/v1/ejectors/{eid}/curve").json()
    assert curve["curve_complete"] is False
    assert curve["problems"] == [{"field": "ejector-curve-points", "value": 1, "problem": "too few points",
                                  "limit": {"min_items": 2}}]
    # the ejector is referenced by its points: deleted only with them
    etag = client.get(f"/v1/ejectors/{eid}").headers["ETag"]
    body = assert_problem(client.delete(f"/v1/ejectors/{eid}", headers=WRITE | {"If-Match": etag}), 409)
    assert "ejector_curve_points" in body["detail"]
    resp = client.delete(f"/v1/ejectors/{eid}", params={"cascade": True}, headers=WRITE | {"If-Match": etag})
    assert resp.status_code == 204
    assert client.get("/v1/ejector-curve-points", params={"ejector_id": eid}).json()["total"] == 0
    assert_problem(add_point(client, eid, 0.0, 40.0), 422)         # no such ejector


def test_a_row_write_keeps_the_order_between_its_neighbours(client):
    eid = new_ejector(client)["id"]
    assert add_point(client, eid, 0.0, 40.0).status_code == 201
    assert add_point(client, eid, 500.0, 0.0).status_code == 201
    other = new_ejector(client, "second")["id"]
    before = client.get("/v1/dataset").json()["version"]
    # more flow than at the vacuum below: flow would increase with vacuum
    body = assert_problem(add_point(client, eid, 250.0, 45.0), 422)
    assert body["errors"][0] == {"field": "suction_flow_nl_min", "value": 45.0, "limit": {"le": 40.0},
                                 "problem": body["errors"][0]["problem"]}
    # less than at the vacuum above (the curve built from the top down)
    assert add_point(client, eid, 400.0, 10.0).status_code == 201
    body = assert_problem(add_point(client, eid, 300.0, 5.0), 422)
    assert body["errors"][0]["limit"] == {"ge": 10.0}
    # nothing sucked at 0 mbar (on another ejector: 0 mbar is taken here)
    body = assert_problem(add_point(client, other, 0.0, 0.0), 422)
    assert body["errors"][0]["limit"] == {"gt": 0.0}
    # a flow below 0 or a vacuum at p_n are bounds of the row itself
    body = assert_problem(add_point(client, other, 100.0, -1.0), 422)
    assert body["errors"][0]["field"] == "suction_flow_nl_min" and body["errors"][0]["limit"] == {"ge": 0.0}
    body = assert_problem(add_point(client, other, 1013.25, 0.0), 422)
    assert body["errors"][0]["field"] == "vacuum_mbar" and body["errors"][0]["limit"] == {"lt": 1013.25}
    assert client.get("/v1/dataset").json()["version"] == before + 1     # the 400 mbar point only
    # a PATCH is judged as the row it leaves: 45 Nl/min at 400 mbar is above the 40 at 0 mbar
    point = client.get("/v1/ejector-curve-points", params={"ejector_id": eid}).json()["items"][-1]
    assert point["vacuum_mbar"] == 400.0
    body = assert_problem(client.patch(f"/v1/ejector-curve-points/{point['id']}", json={"suction_flow_nl_min": 45.0},
                                       headers=WRITE | {"If-Match": '"v1"'}), 422)
    assert body["errors"][0]["limit"] == {"le": 40.0}
    assert pairs(client.get(f"/v1/ejectors/{eid}").json()["curve"]) == [(0.0, 40.0), (400.0, 10.0), (500.0, 0.0)]


# --- PUT of a whole curve ---------------------------------------------------------------------------------

def put_curve(client, eid: int, points: list[tuple[float, float]], if_match: str | None = "*"):
    headers = WRITE | ({"If-Match": if_match} if if_match is not None else {})
    return client.put(f"/v1/ejectors/{eid}/curve", headers=headers,
                      json={"curve": [{"vacuum_mbar": v, "suction_flow_nl_min": q} for v, q in points]})


@pytest.mark.parametrize("points, field, value, limit", [
    # not starting at 0 mbar
    ([(10.0, 40.0), (500.0, 0.0)], "curve.0.vacuum_mbar", 10.0, {"eq": 0.0}),
    # vacuum not strictly increasing
    ([(0.0, 40.0), (300.0, 20.0), (300.0, 10.0), (500.0, 0.0)], "curve.2.vacuum_mbar", 300.0, {"gt": 300.0}),
    # flow increasing with vacuum
    ([(0.0, 40.0), (300.0, 20.0), (400.0, 25.0), (500.0, 0.0)], "curve.2.suction_flow_nl_min", 25.0, {"le": 20.0}),
    # the last point (the maximum vacuum) with flow left
    ([(0.0, 40.0), (300.0, 20.0), (500.0, 5.0)], "curve.2.suction_flow_nl_min", 5.0, {"eq": 0.0}),
    # one point is no curve
    ([(0.0, 40.0)], "curve", 1, {"min_items": 2}),
])
def test_put_curve_names_the_point_of_each_broken_rule_and_stores_nothing(client, points, field, value, limit):
    curved = ejector(client, "compact-1.5-curve")
    before = client.get("/v1/dataset").json()
    body = assert_problem(put_curve(client, curved["id"], points), 422)
    assert body["errors"][0]["field"] == field and body["errors"][0]["value"] == value, body
    assert body["errors"][0]["limit"] == limit
    assert client.get(f"/v1/ejectors/{curved['id']}").json()["curve"] == curved["curve"]
    assert client.get("/v1/dataset").json() == before


def test_put_curve_schema_errors_name_the_point_too(client):
    eid = ejector(client, "compact-1.0")["id"]
    body = assert_problem(put_curve(client, eid, [(0.0, 40.0), (500.0, -2.0)]), 422)
    assert body["errors"][0]["field"] == "curve.1.suction_flow_nl_min" and body["errors"][0]["limit"] == {"ge": 0.0}
    assert client.get(f"/v1/ejectors/{eid}").json()["curve"] is None


def test_put_curve_replaces_the_whole_curve_as_one_dataset_version(client):
    curved = ejector(client, "compact-1.5-curve")
    eid = curved["id"]
    old_points = {p["vacuum_mbar"]: p for p in
                  client.get("/v1/ejector-curve-points", params={"ejector_id": eid}).json()["items"]}
    got = client.get(f"/v1/ejectors/{eid}/curve")
    etag = got.headers["ETag"]
    assert got.json()["curve"] == curved["curve"] and got.json()["curve_complete"] is True and etag.startswith('"c')
    new = [(0.0, 55.0), (405.3, 7.706), (700.0, 0.0)]
    assert_problem(put_curve(client, eid, new, if_match=None), 428)
    assert_problem(put_curve(client, eid, new, if_match='"c0000000000000000"'), 412)
    ds = client.get("/v1/dataset").json()["version"]
    resp = put_curve(client, eid, new, if_match=etag)
    assert resp.status_code == 200, resp.text
    assert pairs(resp.json()["curve"]) == new and resp.headers["ETag"] not in (etag, None)
    assert pairs(client.get(f"/v1/ejectors/{eid}").json()["curve"]) == new
    assert client.get("/v1/dataset").json()["version"] == ds + 1
    # matched by vacuum: the 0 and 405.3 mbar rows keep their ids (updated: a new flow, and the body's
    # source "" for the illustrative one), the seven others are deleted, 700 mbar is created; all at
    # that one data-set version
    rows = {p["vacuum_mbar"]: p for p in client.get("/v1/ejector-curve-points", params={"ejector_id": eid}).json()["items"]}
    assert rows[0.0]["id"] == old_points[0.0]["id"] and rows[0.0]["version"] == 2
    assert rows[405.3]["id"] == old_points[405.3]["id"] and rows[405.3]["version"] == 2
    assert rows[405.3]["source"] == "" and rows[405.3]["updated_at"] != old_points[405.3]["updated_at"]
    assert rows[700.0]["id"] not in {p["id"] for p in old_points.values()}
    deleted = old_points[810.6]["id"]
    history = client.get(f"/v1/ejector-curve-points/{deleted}/versions").json()
    assert [h["operation"] for h in history] == ["create", "delete"] and history[-1]["dataset_version"] == ds + 1
    # the old ETag no longer matches: a second writer that read the old curve is refused
    assert_problem(put_curve(client, eid, [(0.0, 50.0), (600.0, 0.0)], if_match=etag), 412)
    # the same curve again changes nothing, not even the data-set version
    again = put_curve(client, eid, new, if_match=resp.headers["ETag"])
    assert again.status_code == 200 and again.headers["ETag"] == resp.headers["ETag"]
    assert client.get("/v1/dataset").json()["version"] == ds + 1
    # [] removes the curve
    gone = put_curve(client, eid, [], if_match=resp.headers["ETag"])
    assert gone.status_code == 200 and gone.json()["curve"] is None
    assert client.get(f"/v1/ejectors/{eid}").json()["curve"] is None
    assert client.get("/v1/ejector-curve-points", params={"ejector_id": eid}).json()["total"] == 0
    assert_problem(put_curve(client, 999_999, new), 404)


def test_a_row_write_changes_the_curve_etag(client):
    eid = ejector(client, "compact-1.5-curve")["id"]
    etag = client.get(f"/v1/ejectors/{eid}/curve").headers["ETag"]
    point = client.get("/v1/ejector-curve-points", params={"ejector_id": eid}).json()["items"][0]
    resp = client.patch(f"/v1/ejector-curve-points/{point['id']}", json={"source": "re-measured"},
                        headers=WRITE | {"If-Match": '"v1"'})
    assert resp.status_code == 200
    assert client.get(f"/v1/ejectors/{eid}/curve").headers["ETag"] != etag
    assert_problem(put_curve(client, eid, [(0.0, 50.0), (600.0, 0.0)], if_match=etag), 412)


# --- CSV ----------------------------------------------------------------------------------------------------

def test_csv_round_trip_by_name_and_by_id_gives_the_same_curve(client):
    curved = ejector(client, "compact-1.5-curve")
    eid = curved["id"]
    exported = client.get("/v1/ejector-curve-points", params={"format": "csv"}).text
    rows = read_csv(exported)
    assert list(rows[0]) == ["id", "version", "ejector_id", "ejector", "vacuum_mbar", "suction_flow_nl_min", "source"]
    assert {r["ejector"] for r in rows} == {"compact-1.5-curve"} and len(rows) == 9
    # the export imports back unchanged
    resp = client.post("/v1/ejector-curve-points:import", content=exported, headers=CSV)
    assert resp.status_code == 200 and resp.json()["unchanged"] == 9, resp.text
    for columns in (["ejector", "vacuum_mbar", "suction_flow_nl_min", "source"],          # by name
                    ["ejector_id", "vacuum_mbar", "suction_flow_nl_min", "source"]):      # by id
        removed = put_curve(client, eid, [])
        assert removed.status_code == 200 and removed.json()["curve"] is None
        resp = client.post("/v1/ejector-curve-points:import", content=write_csv(rows, columns), headers=CSV)
        assert resp.status_code == 200, resp.text
        assert resp.json()["created"] == 9
        assert client.get(f"/v1/ejectors/{eid}").json()["curve"] == curved["curve"], columns
    # a name beside an id of another ejector is a mistake, not one of them taken silently
    other = ejector(client, "compact-1.0")["id"]
    mixed = [r | {"ejector_id": str(other)} for r in rows]
    body = assert_problem(client.post("/v1/ejector-curve-points:import", headers=CSV,
                                      content=write_csv(mixed, ["ejector_id", "ejector", "vacuum_mbar",
                                                                "suction_flow_nl_min"])), 422)
    assert body["errors"][0]["row"] == 2 and body["errors"][0]["column"] == "ejector"
    body = assert_problem(client.post("/v1/ejector-curve-points:import", headers=CSV,
                                      content="ejector,vacuum_mbar,suction_flow_nl_min\r\nnone such,0,10\r\n"), 422)
    assert body["errors"][0]["column"] == "ejector" and "no ejector of that name" in body["errors"][0]["problem"]


@pytest.mark.parametrize("lines, row, column, limit", [
    # not starting at 0 mbar
    (["10,40", "500,0"], 2, "vacuum_mbar", {"eq": 0.0}),
    # flow increasing (the rows in any order: the curve is the rows ordered by vacuum)
    (["0,40", "500,0", "400,25", "300,20"], 4, "suction_flow_nl_min", {"le": 20.0}),
    # the last point with flow left
    (["0,40", "500,5"], 3, "suction_flow_nl_min", {"eq": 0.0}),
    # one point is no curve: named by the ejector's first row
    (["0,40"], 2, "ejector_id", {"min_items": 2}),
])
def test_a_csv_import_refuses_an_invalid_curve_naming_the_row(client, lines, row, column, limit):
    new_ejector(client)
    text = "ejector,vacuum_mbar,suction_flow_nl_min\r\n" + "".join(f"lab ejector,{line}\r\n" for line in lines)
    before = client.get("/v1/dataset").json()
    body = assert_problem(client.post("/v1/ejector-curve-points:import", content=text, headers=CSV), 422)
    error = body["errors"][0]
    assert (error["row"], error["column"], error.get("limit")) == (row, column, limit), body
    assert "nothing was imported" in body["detail"]
    assert client.get("/v1/dataset").json() == before


def test_a_csv_import_is_judged_with_the_stored_points_it_keeps(client):
    eid = ejector(client, "compact-1.5-curve")["id"]
    # upsert: a point between the stored 101.325 mbar (31.376 Nl/min) and 202.65 mbar ones
    text = "ejector,vacuum_mbar,suction_flow_nl_min\r\ncompact-1.5-curve,150,40\r\n"
    body = assert_problem(client.post("/v1/ejector-curve-points:import", content=text, headers=CSV), 422)
    assert (body["errors"][0]["row"], body["errors"][0]["column"]) == (2, "suction_flow_nl_min")
    assert body["errors"][0]["limit"] == {"le": 31.376}
    ok = "ejector,vacuum_mbar,suction_flow_nl_min\r\ncompact-1.5-curve,150,25\r\n"
    resp = client.post("/v1/ejector-curve-points:import", content=ok, headers=CSV)
    assert resp.status_code == 200 and resp.json()["created"] == 1, resp.text
    assert client.get(f"/v1/ejectors/{eid}").json()["curve_complete"] is True
    # replace: the file is every curve; one without its 0 mbar point is refused
    rows = [r for r in read_csv(client.get("/v1/ejector-curve-points", params={"format": "csv"}).text)
            if r["vacuum_mbar"] != "0.0"]
    body = assert_problem(client.post("/v1/ejector-curve-points:import", params={"mode": "replace"}, headers=CSV,
                                      content=write_csv(rows, list(rows[0]))), 422)
    assert body["errors"][0]["column"] == "vacuum_mbar" and body["errors"][0]["limit"] == {"eq": 0.0}
    assert client.get("/v1/ejector-curve-points", params={"ejector_id": eid}).json()["total"] == 10


# --- the repository function and the jobs -------------------------------------------------------------------

def test_the_repository_gives_the_curve_checked(session_factory):
    from gripdb.catalog import rows
    from gripdb.catalog.tables import EJECTOR_CURVE_POINTS
    from gripdb.errors import InvalidInput
    from gripdb.models import Ejector
    from gripdb.repositories import data as repo

    with session_factory() as session, session.begin():
        by_name = {e.name: e for e in session.query(Ejector)}
        vacuum, flow = repo.ejector_curve(session, by_name["compact-1.5-curve"].id)
        assert vacuum == pytest.approx([round(j * 0.1 * P_N, 3) for j in range(9)])
        assert flow == pytest.approx([round(60.0 * q / 10.9, 3) for q in SHAPE_NL_S])
        plain = by_name["compact-1.0"]
        assert repo.ejector_curve(session, plain.id) is None
        assert repo.ejector_snapshot(plain, None)["curve"] is None
        for v, q in ((0.0, 30.0), (300.0, 12.0)):          # a curve still being built: no maximum yet
            last = rows.create_row(session, EJECTOR_CURVE_POINTS, {"ejector_id": plain.id, "vacuum_mbar": v,
                                                                    "suction_flow_nl_min": q, "source": ""})
        with pytest.raises(InvalidInput) as caught:
            repo.ejector_curve(session, plain.id, field="ejector_ids[0]")
        error = caught.value.errors[0]
        assert error["field"] == "ejector_ids[0]" and error["value"] == plain.id
        assert error["point"]["field"] == f"ejector-curve-points/{last.id}.suction_flow_nl_min"
        assert error["point"]["value"] == 12.0 and error["limit"] == {"eq": 0.0}


def test_a_job_records_the_curve_and_goes_stale_when_a_used_point_changes(client, plate_part):
    curved, plain = ejector(client, "compact-1.5-curve"), ejector(client, "compact-1.0")
    small = {"cup_counts": [3], "diameters_mm": [40.0], "reference": None, "load": {"mass_kg": 3.0, "load_case": "I"}}
    with_curve = client.post("/v1/dimensionings", json=job_body(plate_part, ejector_ids=[curved["id"]], **small),
                             headers=WRITE).json()["id"]
    without = client.post("/v1/dimensionings", json=job_body(plate_part, ejector_ids=[plain["id"]], **small),
                          headers=WRITE).json()["id"]
    job = wait_done(client, with_curve)
    assert job["status"] == "succeeded", job["error"]
    assert wait_done(client, without)["stale"] is False and job["stale"] is False
    points = client.get("/v1/ejector-curve-points", params={"ejector_id": curved["id"]}).json()["items"]
    prov = job["provenance"]
    assert prov["data_versions"]["ejector_curve_points"] == {str(p["id"]): 1 for p in points}
    assert prov["illustrative_rows"]["ejector_curve_points"] == sorted(p["id"] for p in points)
    from gripdb.models import Dimensioning

    with client.app.state.session_factory() as session:
        snapshot = session.get(Dimensioning, with_curve).snapshot
    entry = snapshot["ejectors"][0]
    assert entry["curve"] == [[p["vacuum_mbar"], p["suction_flow_nl_min"]] for p in points]
    assert (entry["switching_time_s"], entry["min_hysteresis_mbar"], entry["max_switching_hz"]) == (0.01, 10.0, 2.0)

    # a changed point of the used curve: stale, naming it; the job without a curve is not
    middle = points[4]
    resp = client.patch(f"/v1/ejector-curve-points/{middle['id']}", json={"suction_flow_nl_min": 7.0},
                        headers=WRITE | {"If-Match": '"v1"'})
    assert resp.status_code == 200, resp.text
    job = client.get(f"/v1/dimensionings/{with_curve}").json()
    assert job["stale"] is True and job["stale_reasons"] == [f"ejector_curve_points row {middle['id']} changed (v1 → v2)"]
    assert client.get(f"/v1/dimensionings/{without}").json()["stale"] is False
    # a point added to the curve of the other job's ejector: that job is stale, this one says nothing more
    added = add_point(client, plain["id"], 0.0, 30.0).json()["id"]
    job = client.get(f"/v1/dimensionings/{without}").json()
    assert job["stale_reasons"] == [f"ejector_curve_points rows [{added}] added for ejector {plain['id']}"]
    assert len(client.get(f"/v1/dimensionings/{with_curve}").json()["stale_reasons"]) == 1
    # a deleted point
    resp = client.delete(f"/v1/ejector-curve-points/{points[1]['id']}", headers=WRITE | {"If-Match": '"v1"'})
    assert resp.status_code == 204
    assert f"ejector_curve_points row {points[1]['id']} was deleted" in \
        client.get(f"/v1/dimensionings/{with_curve}").json()["stale_reasons"]

    # submitting over an incomplete curve (compact-1.0 has one point now) is a 422 naming both
    total = client.get("/v1/dimensionings").json()["total"]
    body = assert_problem(client.post("/v1/dimensionings", json=job_body(plate_part, ejector_ids=[plain["id"]],
                                                                          **small), headers=WRITE), 422)
    assert body["errors"][0]["field"] == "ejector_ids[0]" and body["errors"][0]["value"] == plain["id"]
    assert body["errors"][0]["point"]["field"] == "ejector-curve-points"          # one point: too few
    assert client.get("/v1/dimensionings").json()["total"] == total

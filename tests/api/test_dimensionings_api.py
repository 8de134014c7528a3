"""Dimensioning jobs end to end (issue 6) on a flat plate: fast, with answers checked from the
returned grids and from the paper's equations written out here."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from tests.api.test_parts_api import upload
from tests.conftest import WRITE
from tests.meshes import plate, stl_bytes

SMALL_GA = {"population": 24, "generations": 30, "stall_generations": 10}


def job_body(part_id, **over):
    body = {"part_id": part_id, "cup_counts": [3, 4], "diameters_mm": [30.0, 40.0],
            "reference": {"cup_count": 3, "diameter_mm": 30.0, "target_mbar": 600.0},
            "pressure_grid": {"target_mbar": {"start": 300, "stop": 800, "step": 50},
                              "minimum_mbar": {"start": 100, "stop": 750, "step": 50}},
            "process_time_s": 5.0, "ga": SMALL_GA, "segmentation_variants": 2, "robustness_samples": 50}
    body.update(over)
    return body


def wait_done(client, job_id, timeout_s=180):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        job = client.get(f"/v1/dimensionings/{job_id}").json()
        if job["status"] in ("succeeded", "failed"):
            return job
        time.sleep(0.2)
    raise AssertionError(f"job {job_id} did not finish: {job}")


@pytest.fixture
def plate_part(client):
    resp = upload(client, stl_bytes(plate()), roughness_rz_um=2.0, mass_kg=3.0)
    assert resp.status_code == 201
    return resp.json()["id"]


def test_job_end_to_end(client, plate_part):
    # the hoses' volume only (the paper's model of them): the cell below is checked by an independent
    # implementation of §4/§8; the hoses' resistance (§9) is checked by
    # test_hose_size_is_a_dimension_and_the_year_is_counted and tests/api/test_one_calculation.py
    resp = client.post("/v1/dimensionings", json=job_body(plate_part, hose={"resistance": False}), headers=WRITE)
    assert resp.status_code == 202, resp.text
    assert resp.headers["Location"] == f"/v1/dimensionings/{resp.json()['id']}"
    job = wait_done(client, resp.json()["id"])
    assert job["status"] == "succeeded", job["error"]
    assert job["progress"] == {"done": 5, "total": 5, "stage": "report"}
    result = job["result"]
    best = result["best"]
    # the best is the least air consumption over every feasible cell of every returned grid
    cells = []
    for cfg in result["configurations"]:
        if not cfg["feasible"]:
            continue
        g = cfg["grid"]
        for ti, t in enumerate(g["target_mbar"]):
            for mi, m in enumerate(g["minimum_mbar"]):
                if g["feasible"][ti][mi]:
                    assert m < t and m >= cfg["required_minimum_mbar"] - 1e-9
                    cells.append((g["air_consumption_l"][ti][mi], cfg, t, m))
                else:
                    assert g["air_consumption_l"][ti][mi] is None and g["reason"][ti][mi] != "ok"
    assert cells
    least = min(c[0] for c in cells)
    assert best["air_consumption_l"] == pytest.approx(least, rel=1e-12)
    chosen = [c for c in cells if c[0] == least][0]
    cfg = chosen[1]
    assert (best["cup_count"], best["diameter_mm"], best["target_mbar"], best["minimum_mbar"]) == (
        cfg["cup_count"], cfg["diameter_mm"], chosen[2], chosen[3])
    # the same cell by the independent implementation of §4/§8 (quadrature where the ejector has a
    # curve, the paper's equations written out otherwise, plus one t_sw per switch-on), from the
    # returned V and L_sys and the ejector table
    from gripdb.core.pneumatics import EjectorCurve
    from tests.core.test_ejector_model import independent

    ej = client.get(f"/v1/ejectors/{best['ejector_id']}").json()
    case = dict(dead_volume_cm3=cfg["dead_volume_cm3"], system_leak_rate_mbar_s=cfg["system_leak_rate_mbar_s"],
                air_consumption_l_min=ej["air_consumption_l_min"], target_mbar=best["target_mbar"],
                minimum_mbar=best["minimum_mbar"], process_time_s=5.0, ambient_mbar=1013.25, evacuation_factor=1.3,
                max_vacuum_mbar=ej["max_vacuum_mbar"], switching_time_s=ej["switching_time_s"] or 0.0,
                min_hysteresis_mbar=ej["min_hysteresis_mbar"] or 0.0, max_switching_hz=ej["max_switching_hz"])
    if ej["curve"]:
        case["ejector_curve"] = EjectorCurve(np.array([p["vacuum_mbar"] for p in ej["curve"]]),
                                             np.array([p["suction_flow_nl_min"] for p in ej["curve"]]))
    else:
        case["suction_flow_l_min"] = ej["suction_flow_l_min"]
    reason, t_on, _ = independent(case)
    assert reason == "ok"
    assert best["air_consumption_l"] == pytest.approx(ej["air_consumption_l_min"] / 60.0 * t_on, rel=1e-6)
    # savings are consistent with the returned numbers
    ref = result["reference"]
    assert result["savings"]["vs_reference_percent"] == pytest.approx(
        100 * (1 - best["air_consumption_l"] / ref["air_consumption_l"]))
    assert result["savings"]["vs_continuous_percent"] == pytest.approx(
        100 * (1 - best["air_consumption_l"] / (ej["air_consumption_l_min"] / 60 * 5.0)))
    # reference mode: k = Σ nGOI·A / Σ_ref nGOI·A0 on a plane (nGOI 1): n d² / (3 · 30²)
    k_expected = cfg["cup_count"] * cfg["diameter_mm"] ** 2 / (3 * 30.0 ** 2)
    assert cfg["oversizing_factor"] == pytest.approx(k_expected, rel=1e-9)
    assert cfg["required_minimum_mbar"] == pytest.approx(600.0 / k_expected, rel=1e-9)
    # every cup of the best layout lies on the plate, inside the margins
    geometry = client.get(f"/v1/parts/{plate_part}/geometry", params={"diameter_mm": best["diameter_mm"]}).json()
    e = geometry["parameters"]["edge_margin_mm"] + best["diameter_mm"] / 2 + geometry["parameters"]["tolerance_zone_mm"]
    for cup in cfg["placement"]["cups"]:
        x, y = cup["frame_xy_mm"]
        assert abs(x) <= 200 - e + 2 and abs(y) <= 150 - e + 2
    # provenance says what the result was computed from
    prov = job["provenance"]
    assert prov["mesh_sha256"] == client.get(f"/v1/parts/{plate_part}").json()["sha256"]
    assert prov["illustrative_data"] is True and "ILLUSTRATIVE" in prov["data_note"]
    assert set(prov["data_versions"]) == {"grippers", "holding_factors", "leakage_rates", "ejectors",
                                          "ejector_curve_points"}
    assert prov["code_version"] and prov["seed"] == 0
    assert job["stale"] is False


def test_idempotency_key(client, plate_part):
    body = job_body(plate_part, cup_counts=[3], diameters_mm=[40.0])
    headers = WRITE | {"Idempotency-Key": "door-42"}
    first = client.post("/v1/dimensionings", json=body, headers=headers)
    second = client.post("/v1/dimensionings", json=body, headers=headers)
    assert first.status_code == second.status_code == 202
    assert first.json()["id"] == second.json()["id"]
    other = client.post("/v1/dimensionings", json=body | {"process_time_s": 9.0}, headers=headers)
    assert other.status_code == 422 and other.json()["errors"][0]["field"] == "Idempotency-Key"
    assert client.get("/v1/dimensionings").json()["total"] == 1
    wait_done(client, first.json()["id"])


@pytest.mark.parametrize("over, field", [
    ({"roughness_rz_um": 50.0}, "roughness_rz_um"),
    ({"diameters_mm": [33.0]}, "diameters_mm[0]"),
    ({"ejector_ids": [999]}, "ejector_ids[0]"),
    ({"part_id": 999}, "part_id"),
    ({"reference": None, "load": None}, "reference"),       # and "load": the rule names both
    ({"load": {"mass_kg": 3.0, "acceleration_m_s2": -9.81}}, "load.acceleration_m_s2"),
    ({"load": {"mass_kg": 3.0, "load_case": "I", "load_angle_deg": 30.0}}, "load.load_angle_deg"),
    ({"load": {"load_case": "I"}, "reference": None, "part_id": "PART_WITHOUT_MASS"}, "load.mass_kg"),
    ({"pressure_grid": {"target_mbar": {"start": 300, "stop": 400, "step": 50},
                        "minimum_mbar": {"start": 500, "stop": 600, "step": 50}}}, "pressure_grid.minimum_mbar.start"),
    ({"process_time_s": float("inf")}, "process_time_s"),
    # repeated choices: one task row per (n, gripper), so a repeat failed the job with raw SQL
    ({"diameters_mm": [40.0, 40.0]}, "diameters_mm"),
    ({"diameters_mm": None, "gripper_ids": [2, 2]}, "gripper_ids"),
    ({"ejector_ids": [1, 1]}, "ejector_ids"),
    ({"cup_counts": [3, 3]}, "cup_counts"),
    # (2 × 2 + 1 reference) configurations × 4 ejectors × 1000 × 999 pressures: 2·10⁷ cells > 10⁶
    ({"pressure_grid": {"target_mbar": {"start": 1, "stop": 1000, "step": 1},
                        "minimum_mbar": {"start": 1, "stop": 999, "step": 1}}}, "pressure_grid"),
    # below the physical floors: accepted before, and "best" results computed from them
    ({"reference": {"cup_count": 3, "diameter_mm": 30.0, "target_mbar": 5e-324}}, "reference.target_mbar"),
    ({"load": {"mass_kg": 5e-324, "load_case": "I"}}, "load.mass_kg"),
    ({"hose": {"inner_diameter_mm": 5e-324}}, "hose.inner_diameter_mm"),
])
def test_impossible_requests_are_422_now(client, plate_part, over, field):
    import json as _json

    if over.get("part_id") == "PART_WITHOUT_MASS":
        resp = upload(client, stl_bytes(plate(200, 200)), roughness_rz_um=2.0)
        over = over | {"part_id": resp.json()["id"]}
    raw = _json.dumps(job_body(plate_part) | over).replace("Infinity", "1e309")
    resp = client.post("/v1/dimensionings", content=raw, headers=WRITE | {"Content-Type": "application/json"})
    assert resp.status_code in (404, 422), resp.text
    assert resp.headers["content-type"].startswith("application/problem+json")
    fields = {e.get("field") for e in resp.json().get("errors", [])}
    assert field in fields or any(f and f.startswith(field) for f in fields), fields
    assert client.get("/v1/dimensionings").json()["total"] == 0


def test_stale_after_leakage_change_and_recalculation_keeps_old(client, plate_part):
    body = job_body(plate_part, cup_counts=[3], diameters_mm=[40.0])
    job_id = client.post("/v1/dimensionings", json=body, headers=WRITE).json()["id"]
    first = wait_done(client, job_id)
    assert first["status"] == "succeeded" and first["stale"] is False
    assert client.get("/v1/dimensionings", params={"stale": True}).json()["total"] == 0
    sab40 = client.get("/v1/grippers", params={"name": "SAB 40"}).json()["items"][0]["id"]
    leak = client.get("/v1/leakage-rates", params={"gripper_id": sab40}).json()["items"][0]
    resp = client.patch(f"/v1/leakage-rates/{leak['id']}", json={"leak_rate_mbar_s": 28.0},
                        headers=WRITE | {"If-Match": f'"v{leak["version"]}"'})
    assert resp.status_code == 200
    stale = client.get("/v1/dimensionings", params={"stale": True}).json()
    assert [j["id"] for j in stale["items"]] == [job_id]
    assert any("leakage_rates" in r for r in stale["items"][0]["stale_reasons"])
    rec = client.post("/v1/recalculations", json={"scope": "stale"}, headers=WRITE)
    assert rec.status_code == 202 and rec.json()["job_ids"] == [job_id]
    second = wait_done(client, job_id)
    assert second["status"] == "succeeded" and second["revision"] == 2 and second["stale"] is False
    status = client.get(rec.headers["Location"]).json()
    assert status["status"] == "succeeded" and status["done"] == status["total"] == 1
    history = client.get(f"/v1/dimensionings/{job_id}/results").json()
    assert [h["revision"] for h in history] == [1, 2]
    old_cfg = history[0]["result"]["configurations"][0]
    new_cfg = history[1]["result"]["configurations"][0]
    # inverse scaling: L_sys = n · L_ref · V_ref / V — the new leak is 28 / 12.6 times the old
    assert new_cfg["system_leak_rate_mbar_s"] / old_cfg["system_leak_rate_mbar_s"] == pytest.approx(28.0 / 12.6)
    # idempotent: nothing is stale now, a second recalculation does no work
    again = client.post("/v1/recalculations", json={"scope": "stale"}, headers=WRITE).json()
    assert again["job_ids"] == [] and again["status"] == "succeeded"
    # nothing to do finishes when it is created, not before (it said so, by a few µs)
    assert again["finished_at"] == again["created_at"]
    assert client.get(f"/v1/dimensionings/{job_id}").json()["revision"] == 2


def test_recalculation_of_named_jobs_only(client, plate_part):
    # two jobs on the same data; both go stale with one leakage rate; naming one recalculates that
    # one only (the other stays stale at revision 1); an unknown id is a 422 naming its index and
    # queues nothing; a current job named with scope stale is left as it is
    ids = [client.post("/v1/dimensionings", json=job_body(plate_part, cup_counts=[n], diameters_mm=[40.0]),
                       headers=WRITE).json()["id"] for n in (3, 4)]
    for job_id in ids:
        assert wait_done(client, job_id)["status"] == "succeeded"
    sab40 = client.get("/v1/grippers", params={"name": "SAB 40"}).json()["items"][0]["id"]
    leak = client.get("/v1/leakage-rates", params={"gripper_id": sab40}).json()["items"][0]
    assert client.patch(f"/v1/leakage-rates/{leak['id']}", json={"leak_rate_mbar_s": 28.0},
                        headers=WRITE | {"If-Match": f'"v{leak["version"]}"'}).status_code == 200
    unknown = client.post("/v1/recalculations", json={"job_ids": [ids[0], "no-such-job"]}, headers=WRITE)
    assert unknown.status_code == 422
    assert [(e["field"], e["value"]) for e in unknown.json()["errors"]] == [("job_ids[1]", "no-such-job")]
    assert all(client.get(f"/v1/dimensionings/{j}").json()["revision"] == 1 for j in ids)
    assert client.post("/v1/recalculations", json={"job_ids": []}, headers=WRITE).status_code == 422
    rec = client.post("/v1/recalculations", json={"scope": "stale", "job_ids": [ids[1]]}, headers=WRITE)
    assert rec.status_code == 202 and rec.json()["job_ids"] == [ids[1]]
    assert wait_done(client, ids[1])["revision"] == 2
    first, second = (client.get(f"/v1/dimensionings/{j}").json() for j in ids)
    assert (first["revision"], first["stale"]) == (1, True)
    assert (second["revision"], second["stale"]) == (2, False)
    again = client.post("/v1/recalculations", json={"scope": "stale", "job_ids": [ids[1]]}, headers=WRITE).json()
    assert again["job_ids"] == [] and again["status"] == "succeeded"


def rigid_required_mbar(cups, area_mm2, force_n):
    """docs/model.md §1 rigid distribution, solved here independently: F_i = A(α + βx·x_i + βy·y_i)
    with ΣF_i = F and Σ F_i x_i = Σ F_i y_i = 0 (load at the centre of mass, the frame origin)."""
    xy = np.array([c["frame_xy_mm"] for c in cups])
    ngoi = np.array([c["ngoi"] for c in cups])
    basis = np.column_stack([np.ones(len(xy)), xy])            # (n, 3): 1, x, y
    system = area_mm2 * basis.T @ basis                        # rows: Σ F, Σ F x, Σ F y
    coef = np.linalg.solve(system, np.array([force_n, 0.0, 0.0]))
    forces = area_mm2 * basis @ coef
    assert forces.sum() == pytest.approx(force_n)
    return float(np.max(forces / (ngoi * area_mm2)) * 1e4)     # N/mm² → mbar


def test_load_mode_with_rigid_distribution(client, plate_part):
    # 4 and 5 cups: layouts spread in both directions (3 cups on this plate come out almost on a
    # line through the centre of mass, where the rigid model is ill-conditioned)
    body = job_body(plate_part, cup_counts=[4, 5], diameters_mm=[40.0], reference=None,
                    load={"mass_kg": 3.0, "acceleration_m_s2": 5.0, "load_case": "I", "safety_factor": 1.5})
    job = wait_done(client, client.post("/v1/dimensionings", json=body, headers=WRITE).json()["id"])
    assert job["status"] == "succeeded", job["error"]
    result = job["result"]
    # load case I: F = m (g + a) S = 3 · 14.81 · 1.5 = 66.645 N
    assert result["required_force_n"] == pytest.approx(66.645)
    area = math.pi * 40.0 ** 2 / 4
    for cfg in result["configurations"]:
        assert cfg["required_minimum_mbar"] == pytest.approx(
            rigid_required_mbar(cfg["placement"]["cups"], area, 66.645), rel=1e-6)
        assert cfg["unbalanced_moment_nmm"] == 0.0
        robustness = cfg["robustness"]
        assert robustness["holding_rule"] == "rigid" and robustness["samples"] == 50
        assert 0.0 <= robustness["share"] <= robustness["feasible_share"] <= 1.0
    assert result["reference"] is None and result["savings"]["vs_reference_percent"] is None
    assert result["best"]["minimum_mbar"] >= result["best"]["required_minimum_mbar"]


def entry_leak_rate(result: dict, best: dict) -> float:
    """L_sys of the best configuration's entry (mbar/s)."""
    entry = next(e for e in result["configurations"] if e["feasible"] and e["cup_count"] == best["cup_count"]
                 and e["gripper_id"] == best["gripper_id"] and e["ejector_id"] == best["ejector_id"])
    return entry["system_leak_rate_mbar_s"]


def test_example_part_with_the_default_data(client, settings):
    """The issue's end-to-end check on the shipped example part (car-door-like panel)."""
    from gripdb.parts.seed import seed_example_part

    seed_example_part(settings, client.app.state.session_factory, quiet=True)
    part = client.get("/v1/parts").json()["items"][0]
    body = job_body(part["id"], cup_counts=[3, 4, 5], diameters_mm=[30.0, 40.0, 50.0], segmentation_variants=2)
    job = wait_done(client, client.post("/v1/dimensionings", json=body, headers=WRITE).json()["id"], 600)
    assert job["status"] == "succeeded", job["error"]
    result = job["result"]
    best = result["best"]
    assert best is not None
    feasible = [(g["air_consumption_l"][ti][mi], cfg)
                for cfg in result["configurations"] if cfg["feasible"]
                for g in [cfg["grid"]]
                for ti in range(len(g["target_mbar"])) for mi in range(len(g["minimum_mbar"]))
                if g["feasible"][ti][mi]]
    least, cfg = min(feasible, key=lambda t: t[0])
    assert best["air_consumption_l"] == least
    # every cup of the best layout is a feasible centre of the graspable area for its diameter
    from gripdb.core.geometry import pipeline
    from gripdb.parts import geometry as part_geometry
    from gripdb.parts import service as parts

    with client.app.state.session_factory() as session:
        stored = parts.get_part(session, part["id"])
        geom = part_geometry.analysed(session, stored, part_geometry.params_for(stored, {}))
    feasible_mask = pipeline.feasible_centres(geom, best["diameter_mm"])
    ij = geom.raster.to_index(np.array([c["frame_xy_mm"] for c in cfg["placement"]["cups"]]))
    assert feasible_mask[ij[:, 0], ij[:, 1]].all()
    assert result["savings"]["vs_reference_percent"] == pytest.approx(
        100 * (1 - best["air_consumption_l"] / result["reference"]["air_consumption_l"]))
    # docs/model.md §8.4: the recommended cell is one a valve can run: the default ejectors' hysteresis
    # floor and pulse-rate ceiling hold (the paper's model chose a 10 mbar hysteresis at ~7 Hz here)
    ejector = client.get(f"/v1/ejectors/{best['ejector_id']}").json()
    assert ejector["min_hysteresis_mbar"] == 10.0 and ejector["max_switching_hz"] == 2.0
    assert best["target_mbar"] - best["minimum_mbar"] >= ejector["min_hysteresis_mbar"]
    assert best["switching_frequency_hz"] is None or best["switching_frequency_hz"] <= ejector["max_switching_hz"]
    if best["switching_frequency_hz"] is not None:
        assert best["switching_frequency_hz"] == pytest.approx(
            1.0 / (best["reevacuation_time_s"] + (best["target_mbar"] - best["minimum_mbar"])
                   / entry_leak_rate(result, best)), rel=1e-9)
    # docs/model.md §6.9: the best configuration holds in at least min_robustness (default 95 %)
    # of its own perturbed placements; each configuration's cells start at its robust Δp_req, or it
    # has none and says why
    robustness = best["robustness"]
    assert robustness["min_robustness"] == 0.95 and robustness["share"] >= 0.95
    assert best["minimum_mbar"] >= robustness["required_minimum_mbar_robust"] - 1e-9
    for entry in result["configurations"] + result["reference_configurations"]:
        if not entry["feasible"]:
            continue
        block, g = entry["robustness"], entry["grid"]
        cells = [m for row in g["feasible"] for m, ok in zip(g["minimum_mbar"], row) if ok]
        if block["required_minimum_mbar_robust"] is None:
            assert cells == [] and "fewer than the 95 % asked" in block["note"]
        else:
            assert all(m >= max(block["required_minimum_mbar_robust"], entry["required_minimum_mbar"]) - 1e-9
                       for m in cells)
            assert entry["best_cell"] is None or block["share"] >= 0.95


def test_a_task_that_raises_fails_the_job_with_the_reason(client, plate_part, monkeypatch):
    from gripdb.jobs import compute

    def broken(_geometry, spec):
        raise RuntimeError(f"placement exploded for n = {spec['cup_count']}")

    # the test cluster runs its workers as threads of this process, so the patch reaches them
    monkeypatch.setattr(compute, "place_configuration", broken)
    job_id = client.post("/v1/dimensionings", json=job_body(plate_part, cup_counts=[3], diameters_mm=[40.0]),
                         headers=WRITE).json()["id"]
    job = wait_done(client, job_id)
    assert job["status"] == "failed"
    assert "placement exploded for n = 3" in job["error"]
    assert job["result"] is None


def test_a_part_with_jobs_cannot_be_deleted(client, plate_part):
    job_id = client.post("/v1/dimensionings", json=job_body(plate_part, cup_counts=[3], diameters_mm=[40.0]),
                         headers=WRITE).json()["id"]
    wait_done(client, job_id)
    resp = client.delete(f"/v1/parts/{plate_part}", headers=WRITE)
    assert resp.status_code == 409 and resp.headers["content-type"].startswith("application/problem+json")
    assert client.get(f"/v1/parts/{plate_part}").status_code == 200
    assert client.get(f"/v1/dimensionings/{job_id}").json()["status"] == "succeeded"
    other = upload(client, stl_bytes(plate(200, 100)), roughness_rz_um=1.0).json()["id"]
    assert client.get(f"/v1/parts/{other}/geometry").status_code == 200      # fills the cache
    assert client.delete(f"/v1/parts/{other}", headers=WRITE).status_code == 204
    assert client.get(f"/v1/parts/{other}").status_code == 404


def test_a_declared_computation_change_makes_results_stale(client, plate_part, monkeypatch):
    from gripdb import provenance
    from gripdb.jobs import service as job_service

    job_id = client.post("/v1/dimensionings", json=job_body(plate_part, cup_counts=[3], diameters_mm=[40.0]),
                         headers=WRITE).json()["id"]
    job = wait_done(client, job_id)
    declared = f"{provenance.GEOMETRY_VERSION}.{provenance.MODEL_VERSION}"
    assert job["provenance"]["code_version"] == declared and job["stale"] is False
    assert job["provenance"]["package_version"] == provenance.package_version()
    # the model version bumped (what a change of the computation does): stale, saying why
    monkeypatch.setattr(job_service, "code_version", lambda: f"{provenance.GEOMETRY_VERSION}.m999")
    stale = client.get(f"/v1/dimensionings/{job_id}").json()
    assert stale["stale"] is True and any("code version" in r for r in stale["stale_reasons"])


def test_jobs_fill_and_reuse_the_geometry_cache(client, plate_part):
    from sqlalchemy import func, select

    from gripdb.models import GeometryCache

    def cached():
        with client.app.state.session_factory() as session:
            return session.execute(select(func.count()).select_from(GeometryCache)).scalar_one()

    assert cached() == 0
    body = job_body(plate_part, cup_counts=[3], diameters_mm=[40.0])
    first = wait_done(client, client.post("/v1/dimensionings", json=body, headers=WRITE).json()["id"])
    assert cached() == 1
    second = wait_done(client, client.post("/v1/dimensionings", json=body | {"seed": 1}, headers=WRITE).json()["id"])
    assert cached() == 1
    # the synchronous endpoints read the same entry: the geometry the job placed on
    doc = client.get(f"/v1/parts/{plate_part}/geometry").json()
    assert doc["surface_area_mm2"] == pytest.approx(120_000)
    assert first["status"] == second["status"] == "succeeded"
    # the same geometry, so the same placement for the same seed
    again = wait_done(client, client.post("/v1/dimensionings", json=body | {"process_time_s": 6.0},
                                          headers=WRITE).json()["id"])
    assert again["result"]["configurations"][0]["placement"]["cups"] == \
        first["result"]["configurations"][0]["placement"]["cups"]


def test_list_filters_by_part_and_status(client, plate_part):
    other = upload(client, stl_bytes(plate(300, 200)), roughness_rz_um=2.0).json()["id"]
    body = job_body(plate_part, cup_counts=[3], diameters_mm=[40.0])
    a = client.post("/v1/dimensionings", json=body, headers=WRITE).json()["id"]
    b = client.post("/v1/dimensionings", json=body | {"part_id": other}, headers=WRITE).json()["id"]
    wait_done(client, a), wait_done(client, b)
    assert [j["id"] for j in client.get("/v1/dimensionings", params={"part_id": other}).json()["items"]] == [b]
    done = client.get("/v1/dimensionings", params={"status": "succeeded"}).json()
    assert done["total"] == 2 and all(j["result"] is None for j in done["items"])  # pages carry no results
    assert client.get("/v1/dimensionings", params={"status": "queued"}).json()["total"] == 0
    page = client.get("/v1/dimensionings", params={"limit": 1, "offset": 1}).json()
    assert page["total"] == 2 and [j["id"] for j in page["items"]] == [b]


def test_concurrent_posts_with_one_idempotency_key_make_one_job(client, plate_part):
    from concurrent.futures import ThreadPoolExecutor

    body = job_body(plate_part, cup_counts=[3], diameters_mm=[40.0])
    headers = WRITE | {"Idempotency-Key": "concurrent-1"}
    with ThreadPoolExecutor(4) as pool:
        answers = list(pool.map(lambda _: client.post("/v1/dimensionings", json=body, headers=headers), range(4)))
    assert [a.status_code for a in answers] == [202] * 4, [a.text for a in answers]
    assert len({a.json()["id"] for a in answers}) == 1
    assert client.get("/v1/dimensionings").json()["total"] == 1
    wait_done(client, answers[0].json()["id"])


def test_an_added_ejector_makes_jobs_over_every_ejector_stale(client, plate_part):
    every = client.post("/v1/dimensionings", json=job_body(plate_part, cup_counts=[3], diameters_mm=[40.0]),
                        headers=WRITE).json()["id"]
    first_ejector = client.get("/v1/ejectors").json()["items"][0]["id"]
    chosen = client.post("/v1/dimensionings", json=job_body(plate_part, cup_counts=[3], diameters_mm=[40.0],
                                                            ejector_ids=[first_ejector]), headers=WRITE).json()["id"]
    assert wait_done(client, every)["stale"] is False and wait_done(client, chosen)["stale"] is False
    resp = client.post("/v1/ejectors", json={"name": "big one", "suction_flow_l_min": 900.0,
                                             "air_consumption_l_min": 5.0, "max_vacuum_mbar": 900.0,
                                             "source": "our lab"}, headers=WRITE)
    assert resp.status_code == 201, resp.text
    added = resp.json()["id"]
    job = client.get(f"/v1/dimensionings/{every}").json()
    assert job["stale"] is True
    assert job["stale_reasons"] == [f"ejectors rows [{added}] added (the job uses every ejector)"]
    assert client.get(f"/v1/dimensionings/{chosen}").json()["stale"] is False
    assert [j["id"] for j in client.get("/v1/dimensionings", params={"stale": True}).json()["items"]] == [every]


def test_illustrative_data_is_judged_on_every_row_used(client, plate_part):
    first_ejector = client.get("/v1/ejectors").json()["items"][0]["id"]
    body = job_body(plate_part, cup_counts=[3], diameters_mm=[40.0], reference=None, ejector_ids=[first_ejector],
                    load={"mass_kg": 3.0, "load_case": "I"})
    prov = wait_done(client, client.post("/v1/dimensionings", json=body, headers=WRITE).json()["id"])["provenance"]
    assert prov["illustrative_data"] is True
    assert set(prov["illustrative_rows"]) == {"grippers", "holding_factors", "leakage_rates", "ejectors"}
    # the gripper measured in one's own lab: its nGOI, leakage and ejector rows are still the defaults
    sab40 = client.get("/v1/grippers", params={"name": "SAB 40"}).json()["items"][0]
    resp = client.patch(f"/v1/grippers/{sab40['id']}", json={"notes": "measured in our lab"},
                        headers=WRITE | {"If-Match": f'"v{sab40["version"]}"'})
    assert resp.status_code == 200
    prov = wait_done(client, client.post("/v1/dimensionings", json=body, headers=WRITE).json()["id"])["provenance"]
    assert prov["illustrative_data"] is True and prov["data_note"]
    assert "grippers" not in prov["illustrative_rows"] and prov["illustrative_rows"]["ejectors"] == [first_ejector]


def test_a_job_resumed_under_other_code_places_those_configurations_again(client, plate_part, settings, engine,
                                                                         session_factory):
    from fastapi.testclient import TestClient
    from sqlalchemy import select

    from gripdb.models import Dimensioning, DimensioningTask
    from gripdb.provenance import code_version
    from service.app import create_app

    job_id = client.post("/v1/dimensionings", json=job_body(plate_part, cup_counts=[3, 4], diameters_mm=[40.0]),
                         headers=WRITE).json()["id"]
    assert wait_done(client, job_id)["status"] == "succeeded"
    # As if the API had stopped mid-job and been upgraded: one configuration was placed by the old
    # code (marked by an absurd dead volume), the job is still running.
    with session_factory() as session, session.begin():
        job = session.get(Dimensioning, job_id)
        job.status, job.finished_at = "running", None
        task = session.execute(select(DimensioningTask).where(DimensioningTask.dimensioning_id == job_id,
                                                              DimensioningTask.role == "candidate",
                                                              DimensioningTask.cup_count == 4)).scalars().one()
        task.result = dict(task.result, code_version="0.0.0+000000000000", dead_volume_cm3=9.9e6)
    with TestClient(create_app(settings, engine=engine), raise_server_exceptions=False) as restarted:
        job = wait_done(restarted, job_id)
    assert job["status"] == "succeeded", job["error"]
    assert job["provenance"]["task_code_versions"] == [code_version()] and job["stale"] is False
    volumes = {c["cup_count"]: c["dead_volume_cm3"] for c in job["result"]["configurations"] if c["feasible"]}
    assert volumes[4] < 1000.0           # placed again, not the old task's result


def test_cross_field_rules_name_their_fields(client, plate_part):
    # A rule across fields ("give exactly one of gripper_ids or diameters_mm") came out as the
    # field "body", pointing at nothing a client could highlight.
    both = job_body(plate_part, gripper_ids=[1])
    resp = client.post("/v1/dimensionings", json=both, headers=WRITE)
    assert resp.status_code == 422, resp.text
    errors = resp.json()["errors"]
    assert [(e["field"], e.get("value")) for e in errors] == [("gripper_ids", [1]), ("diameters_mm", [30.0, 40.0])]
    assert errors[0]["problem"] == "give exactly one of gripper_ids or diameters_mm"
    ref = job_body(plate_part, reference={"cup_count": 3, "target_mbar": 600.0})
    fields = [e["field"] for e in client.post("/v1/dimensionings", json=ref, headers=WRITE).json()["errors"]]
    assert fields == ["reference.gripper_id", "reference.diameter_mm"]
    grid = job_body(plate_part, pressure_grid={"target_mbar": {"start": 600, "stop": 500, "step": 50}})
    fields = [e["field"] for e in client.post("/v1/dimensionings", json=grid, headers=WRITE).json()["errors"]]
    assert fields == ["pressure_grid.target_mbar.stop", "pressure_grid.target_mbar.start"]
    placement = client.post(f"/v1/parts/{plate_part}/placements", json={"cup_count": 3}, headers=WRITE)
    assert [e["field"] for e in placement.json()["errors"]] == ["gripper_id", "diameter_mm"]
    assert client.get("/v1/dimensionings").json()["total"] == 0


def test_a_reversed_roughness_range_names_its_column(client):
    gripper = client.get("/v1/grippers").json()["items"][0]
    body = {"gripper_id": gripper["id"], "rz_min_um": 50.0, "rz_max_um": 40.0, "leak_rate_mbar_s": 1.0}
    resp = client.post("/v1/leakage-rates", json=body, headers=WRITE)
    assert resp.status_code == 422
    assert [(e["field"], e["value"]) for e in resp.json()["errors"]] == [("rz_max_um", 40.0), ("rz_min_um", 50.0)]
    csv_text = f"gripper_id,rz_min_um,rz_max_um,leak_rate_mbar_s\n{gripper['id']},50,40,1\n"
    resp = client.post("/v1/leakage-rates:import", content=csv_text, headers=WRITE | {"Content-Type": "text/csv"})
    assert resp.status_code == 422 and resp.json()["errors"][0]["column"] == "rz_max_um", resp.text


def test_a_stored_request_broken_by_a_newer_rule_fails_its_recalculation_in_words(client, plate_part):
    # A job accepted before a floor was added (a 0.3 mm hose) failed its recalculation with a
    # pydantic traceback text; it must say which rule and keep the earlier result.
    from gripdb.models import Dimensioning

    job_id = client.post("/v1/dimensionings", json=job_body(plate_part, cup_counts=[3], diameters_mm=[40.0]),
                         headers=WRITE).json()["id"]
    assert wait_done(client, job_id)["status"] == "succeeded"
    with client.app.state.session_factory() as session, session.begin():
        job = session.get(Dimensioning, job_id)
        job.request = job.request | {"hose": {**job.request["hose"], "inner_diameter_mm": 0.3}}
    assert client.post("/v1/recalculations", json={"scope": "all"}, headers=WRITE).status_code == 202
    failed = wait_done(client, job_id)
    assert failed["status"] == "failed" and failed["revision"] == 2
    assert "no longer passes this version's rules" in failed["error"]
    assert "hose.inner_diameter_mm" in failed["error"] and "Traceback" not in failed["error"]
    assert [r["revision"] for r in client.get(f"/v1/dimensionings/{job_id}/results").json()] == [1]


def test_hose_size_is_a_dimension_and_the_year_is_counted(client, plate_part):
    """Issue 14: three hose sizes compared on one placement each; annual figures by hand."""
    operation = {"cycles_per_hour": 200.0, "hours_per_year": 3000.0, "grippers": 2, "price_per_kwh": 0.2,
                 "currency": "EUR", "co2_kg_per_kwh": 0.35}
    body = job_body(plate_part, cup_counts=[4], diameters_mm=[40.0], hose_inner_diameters_mm=[4.0, 6.0, 8.0],
                    operation=operation, ejector_ids=[client.get("/v1/ejectors").json()["items"][1]["id"]])
    job = wait_done(client, client.post("/v1/dimensionings", json=body, headers=WRITE).json()["id"])
    assert job["status"] == "succeeded", job["error"]
    result = job["result"]
    entries = [e for e in result["configurations"] if e["feasible"]]
    assert sorted(e["hose_inner_diameter_mm"] for e in entries) == [4.0, 6.0, 8.0]
    # one placement serves all three sizes (the GA is not run per hose): same cups, one task
    assert len({tuple(map(tuple, (c["frame_xy_mm"] for c in e["placement"]["cups"]))) for e in entries}) == 1
    assert job["progress"]["total"] == 2                              # the candidate and the reference
    # a thinner hose holds less air (§2): V grows with d², by the hoses' length · π/4 · Δ(d²)
    by_size = {e["hose_inner_diameter_mm"]: e for e in entries}
    assert by_size[4.0]["dead_volume_cm3"] < by_size[6.0]["dead_volume_cm3"] < by_size[8.0]["dead_volume_cm3"]
    best = result["best"]
    assert best["hose_inner_diameter_mm"] in (4.0, 6.0, 8.0)
    assert best["distributor_vacuum_mbar"] >= best["target_mbar"] and best["hose_pressure_loss_mbar"] >= 0.0
    # §10 by hand: 200 · 3000 · 2 = 1.2 M cycles a year
    cycles = 200.0 * 3000.0 * 2
    air_m3 = best["air_consumption_l"] * cycles / 1000.0
    year = best["per_year"]
    assert year["air_m3"] == pytest.approx(air_m3, rel=1e-12)
    assert year["energy_kwh"] == pytest.approx(air_m3 * 0.11, rel=1e-12)
    assert year["cost"] == pytest.approx(air_m3 * 0.11 * 0.2, rel=1e-12) and year["currency"] == "EUR"
    assert year["co2_kg"] == pytest.approx(air_m3 * 0.11 * 0.35, rel=1e-12)
    saved = best["savings_per_year"]
    ref_air = result["reference"]["air_consumption_l"]
    assert saved["vs_reference"]["air_m3"] == pytest.approx((ref_air - best["air_consumption_l"]) * cycles / 1000.0,
                                                            rel=1e-9)
    assert saved["vs_continuous"]["air_m3"] == pytest.approx(
        (best["continuous_air_consumption_l"] - best["air_consumption_l"]) * cycles / 1000.0, rel=1e-9)
    for e in entries:
        assert e["per_year"]["air_m3"] == pytest.approx(e["best_cell"]["air_consumption_l"] * cycles / 1000.0,
                                                        rel=1e-12)
    # the reference design keeps its one hose (hose.inner_diameter_mm, default 6 mm)
    assert [e["hose_inner_diameter_mm"] for e in result["reference_configurations"]] == [6.0]


def test_a_pitch_below_the_parts_floor_is_422_at_submission(client, plate_part):
    # A job asking for a pitch finer than the part allows was accepted and failed when it ran.
    # The 400 × 300 mm plate's raster: (400/p + 6)(300/p + 6) ≤ 500 000 pixels, ±1 pixel a row and
    # a column (pad and lattice), the search's 3-digit rounding and 1 % steps on top:
    # p ≥ 0.496 mm, so 0.25 mm is refused and names that floor.
    from tests.api.test_parts_api import _pitch_floor_mm

    low, high = _pitch_floor_mm(400.0, 300.0, 5), _pitch_floor_mm(400.0, 300.0, 7) * 1.02
    assert 0.49 < low < high < 0.51
    resp = client.post("/v1/dimensionings", json=job_body(plate_part, geometry={"pitch_mm": 0.25}), headers=WRITE)
    assert resp.status_code == 422, resp.text
    assert resp.headers["content-type"].startswith("application/problem+json")
    error = resp.json()["errors"][0]
    assert error["field"] == "geometry.pitch_mm" and error["value"] == 0.25
    assert low <= error["limit"]["ge"] <= high and error["limit"]["max_raster_pixels"] == 500_000, error
    assert f"finest pitch for this part is {error['limit']['ge']:g} mm" in resp.json()["detail"]
    assert client.get("/v1/dimensionings").json()["total"] == 0
    # the geometry endpoint refuses the same pitch with the same floor: one rule
    geometry = client.get(f"/v1/parts/{plate_part}/geometry", params={"pitch_mm": 0.25}, headers=WRITE)
    assert geometry.status_code == 422 and geometry.json()["errors"][0]["limit"] == error["limit"]
    # an asked pitch above the floor is accepted and runs at that pitch
    resp = client.post("/v1/dimensionings", json=job_body(plate_part, cup_counts=[3], diameters_mm=[40.0],
                                                          geometry={"pitch_mm": 2.5}), headers=WRITE)
    assert resp.status_code == 202, resp.text
    job = wait_done(client, resp.json()["id"])
    assert job["status"] == "succeeded", job["error"]
    assert job["result"]["provenance"]["geometry_parameters"]["pitch_mm"] == 2.5


def test_validation_problems_say_what_is_allowed_in_words(client, plate_part):
    # the problem documents echoed pydantic ("Input should be greater than or equal to 1") in the
    # errors and only the field names in the detail; a name rule was explained by its regular expression
    body = job_body(plate_part, cup_counts=[0, 3], load={"load_case": "I", "safety_factor": 0.5},
                    operation={"cycles_per_hour": 10, "hours_per_year": 100, "currency": "eur"}, seed=True)
    resp = client.post("/v1/dimensionings", json=body, headers=WRITE)
    assert resp.status_code == 422, resp.text
    problem = resp.json()
    by_field = {e["field"]: e for e in problem["errors"]}
    assert by_field["cup_counts.0"]["problem"] == "must be at least 1" and by_field["cup_counts.0"]["limit"] == {"ge": 1}
    assert by_field["load.safety_factor"]["problem"] == "must be at least 1"
    assert by_field["operation.currency"]["problem"] == "must be three capital letters (an ISO 4217 code such as EUR)"
    assert by_field["seed"]["problem"] == "must be a whole number (not text, not true/false)"
    for words in ("cup_counts.0 must be at least 1", "load.safety_factor must be at least 1",
                  "operation.currency must be three capital letters"):
        assert words in problem["detail"], problem["detail"]
    missing = client.post("/v1/dimensionings", json={"part_id": plate_part, "diameters_mm": [30.0],
                                                     "reference": {"cup_count": 3, "diameter_mm": 30.0,
                                                                   "target_mbar": 600.0}, "bogus": 1}, headers=WRITE)
    by_field = {e["field"]: e["problem"] for e in missing.json()["errors"]}
    assert by_field == {"cup_counts": "is required", "bogus": "is not a field here (misspelt, or belongs elsewhere)"}
    for text in (problem["detail"], missing.json()["detail"], str(problem["errors"])):
        assert "Input should" not in text and "^[" not in text
    bad_name = client.post("/v1/surface-classes", json={"name": "Flat Top"}, headers=WRITE)
    assert bad_name.status_code == 422, bad_name.text
    (error,) = bad_name.json()["errors"]
    assert error["problem"] == "must be lower-case letters a–z, digits and _, starting with a letter"
    from tests.api.test_data_api import NEW_GRIPPER

    bad_gripper = client.post("/v1/grippers", json=NEW_GRIPPER | {"name": "SAB 30 "}, headers=WRITE)
    assert bad_gripper.status_code == 422, bad_gripper.text
    (error,) = bad_gripper.json()["errors"]
    assert error["field"] == "name" and error["problem"] == (
        "must be letters A–Z, a–z, digits and the signs space _ . - / +, starting with a letter or digit and not "
        "ending in a space")

"""The calculators and the jobs compute through one calculation path (gripdb.calculation): the same
configuration gives the same numbers whichever way it is asked. A finished job's placed
configurations are sent to the grid calculator as explicit configurations (the job's cup
positions, nGOI per cup, dead volume, gripper and ejector rows); its required minimum, oversizing
factor and every cell must come back as the job computed them. The jobs judge the nominal layout
alone here (``min_robustness`` 0): a calculator has no placement to perturb (docs/model.md §6.9)."""

from __future__ import annotations

import pytest

from tests.api.test_dimensionings_api import job_body, wait_done
from tests.api.test_parts_api import upload
from tests.conftest import WRITE
from tests.meshes import plate, stl_bytes

LOAD = {"mass_kg": 3.0, "acceleration_m_s2": 5.0, "load_case": "I", "safety_factor": 1.5}


@pytest.fixture
def plate_part(client):
    resp = upload(client, stl_bytes(plate()), roughness_rz_um=2.0, mass_kg=3.0)
    assert resp.status_code == 201
    return resp.json()["id"]


def _first_ejector(client) -> int:
    # by the table, not 1: PostgreSQL hands out new ids after the fixture empties the tables
    return client.get("/v1/ejectors").json()["items"][0]["id"]


def _explicit(entry: dict) -> dict:
    cups = entry["placement"]["cups"]
    return {"gripper_id": entry["gripper_id"], "positions_mm": [c["frame_xy_mm"] for c in cups],
            "ngoi": [c["ngoi"] for c in cups], "dead_volume_cm3": entry["dead_volume_cm3"],
            "ejector_id": entry["ejector_id"]}


def _axes(grid: dict) -> dict:
    def axis(values):
        return {"start": values[0], "stop": values[-1], "step": values[1] - values[0]}

    return {"target_mbar": axis(grid["target_mbar"]), "minimum_mbar": axis(grid["minimum_mbar"])}


def _same_cells(job_entry: dict, calculated: dict) -> None:
    grid = job_entry["grid"]
    assert any(any(row) for row in grid["feasible"]), "a comparison of nothing but infeasible cells proves little"
    assert calculated["feasible"] == grid["feasible"]
    assert calculated["reason"] == grid["reason"]
    for job_row, calc_row in zip(grid["air_consumption_l"], calculated["air_consumption_l"]):
        assert [v is None for v in calc_row] == [v is None for v in job_row]
        assert [v for v in calc_row if v is not None] == pytest.approx([v for v in job_row if v is not None],
                                                                       rel=1e-12, abs=0.0)
    assert calculated["dead_volume_cm3"] == job_entry["dead_volume_cm3"]
    assert calculated["system_leak_rate_mbar_s"] == pytest.approx(job_entry["system_leak_rate_mbar_s"], rel=1e-12)
    assert calculated["required_minimum_mbar"] == pytest.approx(job_entry["required_minimum_mbar"], rel=1e-12)


@pytest.mark.parametrize("resistance", [True, False])
def test_load_mode_job_and_grid_calculator_agree(client, plate_part, resistance):
    # with the hoses' resistance (docs/model.md §9) and without it (the paper's model)
    body = job_body(plate_part, cup_counts=[3, 4], diameters_mm=[40.0], reference=None, load=LOAD,
                    ejector_ids=[_first_ejector(client)], min_robustness=0.0, hose={"resistance": resistance})
    job = wait_done(client, client.post("/v1/dimensionings", json=body, headers=WRITE).json()["id"])
    assert job["status"] == "succeeded", job["error"]
    entries = [e for e in job["result"]["configurations"] if e["feasible"]]
    assert len(entries) == 2
    grid = entries[0]["grid"]
    request = {"configurations": [_explicit(e) for e in entries], "load": LOAD, "distribution": "rigid",
               "roughness_rz_um": 2.0, "process_time_s": body["process_time_s"], "hose_resistance": resistance,
               **_axes(grid)}
    resp = client.post("/v1/calculations/grid", json=request, headers=WRITE)
    assert resp.status_code == 200, resp.text
    answer = resp.json()
    assert answer["required_force_n"] == pytest.approx(job["result"]["required_force_n"], rel=1e-12)
    for entry, calculated in zip(entries, answer["configurations"]):
        _same_cells(entry, calculated)
    best = job["result"]["best"]
    assert (answer["best"]["target_mbar"], answer["best"]["minimum_mbar"]) == (best["target_mbar"],
                                                                             best["minimum_mbar"])
    assert answer["best"]["air_consumption_l"] == pytest.approx(best["air_consumption_l"], rel=1e-12)
    assert entries[answer["best"]["configuration"]]["cup_count"] == best["cup_count"]


def test_reference_mode_job_and_grid_calculator_agree(client, plate_part):
    body = job_body(plate_part, cup_counts=[4], diameters_mm=[40.0], ejector_ids=[_first_ejector(client)],
                    min_robustness=0.0)
    job = wait_done(client, client.post("/v1/dimensionings", json=body, headers=WRITE).json()["id"])
    assert job["status"] == "succeeded", job["error"]
    (entry,) = [e for e in job["result"]["configurations"] if e["feasible"]]
    (reference,) = job["result"]["reference_configurations"]
    request = {"configurations": [_explicit(entry)],
               "reference": {"configuration": _explicit(reference), "target_mbar": body["reference"]["target_mbar"]},
               "roughness_rz_um": 2.0, "process_time_s": body["process_time_s"], "hose_resistance": True,
               **_axes(entry["grid"])}
    resp = client.post("/v1/calculations/grid", json=request, headers=WRITE)
    assert resp.status_code == 200, resp.text
    answer = resp.json()
    _same_cells(entry, answer["configurations"][0])
    _same_cells(reference, answer["reference"])
    assert answer["configurations"][0]["oversizing_factor"] == pytest.approx(entry["oversizing_factor"], rel=1e-12)
    job_savings = job["result"]["savings"]
    assert answer["savings_vs_reference_percent"] == pytest.approx(job_savings["vs_reference_percent"], rel=1e-12)
    assert answer["savings_vs_continuous_percent"] == pytest.approx(job_savings["vs_continuous_percent"], rel=1e-12)

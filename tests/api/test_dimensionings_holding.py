"""A dimensioning job in load mode under a load in the grip plane (issue 15, docs/model.md §11),
end to end: the centre of mass's depth from the part, every configuration held by §11 with the
perturbed layouts judged by their own LP, and the nominal requirement equal to what the holding
calculator answers for the same cups and load (one rule, whichever way it is asked)."""

from __future__ import annotations

import pytest

from tests.api.test_dimensionings_api import job_body, wait_done
from tests.api.test_parts_api import upload
from tests.conftest import WRITE
from tests.meshes import plate, stl_bytes


def test_a_lateral_load_on_a_part_whose_centre_of_mass_lies_below_it(client):
    # the flat plate (z = 0) with its centre of mass declared 50 mm off it: h = 50 mm for any layout
    resp = upload(client, stl_bytes(plate()), roughness_rz_um=2.0, mass_kg=3.0, center_of_mass_mm="0,0,-50")
    assert resp.status_code == 201, resp.text
    load = {"mass_kg": 3.0, "acceleration_vector_m_s2": [6.0, 0.0, 0.0], "safety_factor": 1.5,
            "friction_coefficient": 0.5}
    body = job_body(resp.json()["id"], cup_counts=[4], diameters_mm=[40.0], reference=None, load=load,
                    robustness_samples=20)
    job = wait_done(client, client.post("/v1/dimensionings", json=body, headers=WRITE).json()["id"])
    assert job["status"] == "succeeded", job["error"]
    result = job["result"]
    assert result["best"] is not None and result["best"]["holding"]["binding"] in ("falling_off", "slipping")
    for cfg in result["configurations"]:
        holding = cfg["holding"]
        assert holding["holding_model"] == "section_11"
        assert abs(holding["center_of_mass_depth_mm"]) == pytest.approx(50.0, abs=1e-6)
        assert cfg["robustness"]["holding_rule"] == "section_11"
        cups = [{"diameter_mm": 40.0, "ngoi": c["ngoi"], "position_mm": c["frame_xy_mm"]}
                for c in cfg["placement"]["cups"]]
        answer = client.post("/v1/calculations/holding-force", json={
            **load, "cups": cups, "center_of_mass_mm": [0.0, 0.0, -holding["center_of_mass_depth_mm"]]}).json()
        assert cfg["required_minimum_mbar"] == pytest.approx(answer["required_vacuum_mbar"], rel=1e-9)
        assert holding["binding"] == answer["binding"]

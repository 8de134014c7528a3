"""Jobs in load mode hold by docs/model.md §11 (issue 15): the centre of mass's depth below the grip
plane peels, friction binds, and perturbed layouts are judged by their own §11 requirement.
Checked against hand-derived numbers on three cups of 1000 mm² on a circle of 100 mm about the
centre of mass (angles 90°, 210°, 330°: x = 0, −86.60, +86.60 mm; Σ A x² = 1.5·A·R²)."""

from __future__ import annotations

import math

import numpy as np

import pytest

from gripdb.jobs import compute
from tests.test_job_compute import EJECTOR, config, triangle

G0 = 9.81
M, A, S, MU = 3.0, 5.0, 1.5, 0.5


def request(minimum_mbar: float, min_robustness: float = 0.0) -> dict:
    # load case II: g along z, a along the grip frame's x axis
    return {"min_robustness": min_robustness,
            "load": {"mass_kg": M, "acceleration_m_s2": A, "load_case": "II", "safety_factor": S,
                     "friction_coefficient": MU},
            "reference": None,
            "pressure_grid": {"target_mbar": {"start": 700.0, "stop": 900.0, "step": 100.0},
                              "minimum_mbar": {"start": minimum_mbar, "stop": minimum_mbar, "step": 50.0}},
            "process_time_s": 5.0, "ambient_mbar": 1013.25, "evacuation_factor": 1.3}


def placed(depth_mm: float, samples=None) -> dict:
    return config(triangle(), samples) | {"center_of_mass_depth_mm": depth_mm}


def peel_share_n(depth_mm: float) -> float:
    # s_i = S·(m g/3 + A·Q_x·x_i/(1.5·A·R²)), Q_x = S·h·m·a: the cup at x = +86.60 mm carries the most
    return S * (M * G0 / 3 + depth_mm * M * A * 100 * math.cos(math.pi / 6) / (1.5 * 100 ** 2))


def test_shallow_centre_of_mass_slips_as_schmalz_case_two():
    # h = 100: falling off needs 10·s = 277.05 mbar; friction Σ μ N ≥ S m a (x is a polygon vertex,
    # the torsion balances with T_top = ΣT/3) needs S m (g + a/μ)/(3 A) = 297.15 mbar: slipping binds
    result = compute.assemble(request(400.0), [EJECTOR], [placed(100.0)], None, mass_kg=M)
    (entry,) = result["configurations"]
    assert entry["required_minimum_mbar"] == pytest.approx(S * M * (G0 + A / MU) / 3000 * 1e4, rel=1e-7)
    assert entry["holding"]["binding"] == "slipping" and entry["holding"]["holding_model"] == "section_11"
    assert entry["holding"]["falling_off_vacuum_mbar"] == pytest.approx(peel_share_n(100.0) * 10, rel=1e-9)
    assert entry["holding"]["center_of_mass_depth_mm"] == 100.0
    assert result["best"]["holding"]["binding"] == "slipping"


def test_deep_centre_of_mass_peels_the_leading_cup():
    # h = 300: s = 1.5·(9.81 + 25.98) = 53.685 N → 536.85 mbar, above the slipping 297.15 mbar
    result = compute.assemble(request(600.0), [EJECTOR], [placed(300.0)], None, mass_kg=M)
    (entry,) = result["configurations"]
    assert entry["required_minimum_mbar"] == pytest.approx(peel_share_n(300.0) * 10, rel=1e-9)
    assert entry["holding"]["binding"] == "falling_off" and entry["holding"]["binding_cup"] == 2
    assert result["best"]["holding"]["binding_cup"] == 2
    # the same layout at Δp_min 500 mbar no longer holds
    low = compute.assemble(request(500.0), [EJECTOR], [placed(300.0)], None, mass_kg=M)
    assert low["best"] is None


def two_layouts() -> dict:
    """Robustness samples of two perturbed layouts, both the planned triangle: one on nGOI 1 everywhere,
    one whose leading cup (x = +86.60 mm) fell onto nGOI 0.5."""
    xy = [list(p) for p in triangle()]
    return {"samples": 2, "tolerance_mm": 2.0, "feasible_share": 1.0, "sample_feasible": [True, True],
            "sample_capacity_mm2": [3000.0, 2500.0], "sample_rigid_mbar_per_n": [1.0, 1.0],
            "sample_positions_mm": [xy, xy], "sample_ngoi": [[1.0, 1.0, 1.0], [1.0, 1.0, 0.5]]}


def test_perturbed_layouts_are_judged_by_their_own_section_11_requirement():
    # two perturbed layouts: the planned one (536.85 mbar) and one whose leading cup fell onto nGOI 0.5
    # (its share needs 53.685 N / 0.05 N/mbar = 1073.7 mbar): at Δp_min 600 mbar one of two holds
    samples = two_layouts()
    result = compute.assemble(request(600.0), [EJECTOR], [placed(300.0, samples)], None, mass_kg=M)
    (entry,) = result["configurations"]
    assert entry["robustness"]["holding_rule"] == "section_11"
    assert entry["robustness"]["share"] == 0.5
    # asked to hold in both (min_robustness 1), the requirement is the second layout's 1073.7 mbar: none
    strict = compute.assemble(request(600.0, min_robustness=1.0), [EJECTOR], [placed(300.0, samples)], None,
                              mass_kg=M)
    assert strict["configurations"][0]["robustness"]["required_minimum_mbar_robust"] == pytest.approx(
        peel_share_n(300.0) / 0.05, rel=1e-7)
    assert strict["best"] is None


def test_a_placement_task_computes_the_section_11_samples_and_the_assembly_takes_them_for_its_load():
    # what task_spec's section_11 does on a worker: the perturbed layouts' §11 Δp_req stored with the
    # load they are for. The assembly takes them for that load only (a planted value shows which
    # was used), and recomputes them for another load (the hand value 1073.7 mbar of the test above)
    samples = two_layouts()
    body = request(600.0, min_robustness=1.0)
    key = compute.section_11_key(body["load"], M)
    planted = samples | {"sample_section_11_mbar": [100.0, 200.0], "sample_section_11_key": key}
    taken = compute.assemble(body, [EJECTOR], [placed(300.0, planted)], None, mass_kg=M)
    assert taken["configurations"][0]["robustness"]["required_minimum_mbar_robust"] == pytest.approx(200.0)
    other = planted | {"sample_section_11_key": compute.section_11_key(body["load"], 2 * M)}
    redone = compute.assemble(body, [EJECTOR], [placed(300.0, other)], None, mass_kg=M)
    assert redone["configurations"][0]["robustness"]["required_minimum_mbar_robust"] == pytest.approx(
        peel_share_n(300.0) / 0.05, rel=1e-7)


def test_a_job_task_spec_carries_the_load_only_in_load_mode():
    from gripdb.jobs import service
    from gripdb.jobs.schemas import DimensioningRequest

    class Task:
        gripper_id, cup_count = 1, 3

    snapshot = {"grippers": {"1": {"id": 1}}, "part": {"mass_kg": 7.0}}
    loaded = DimensioningRequest.model_validate(
        {"part_id": 1, "cup_counts": [3], "diameters_mm": [40.0], "load": {"lateral_acceleration_m_s2": 5.0}}
    ).model_dump(mode="json")
    spec = service.task_spec(loaded, snapshot, Task())
    assert spec["section_11"] == {"load": loaded["load"], "mass_kg": 7.0}          # the part's mass
    referenced = DimensioningRequest.model_validate(
        {"part_id": 1, "cup_counts": [3], "diameters_mm": [40.0],
         "reference": {"cup_count": 3, "diameter_mm": 30.0, "target_mbar": 600.0}}).model_dump(mode="json")
    assert "section_11" not in service.task_spec(referenced, snapshot, Task())


def test_a_vertical_load_is_judged_as_before():
    # load case I: no in-plane load, the depth does not matter and §1's rigid rule per newton still judges
    body = request(400.0) | {"load": {"mass_kg": M, "acceleration_m_s2": A, "load_case": "I", "safety_factor": S}}
    samples = {"samples": 1, "tolerance_mm": 2.0, "feasible_share": 1.0, "sample_feasible": [True],
               "sample_capacity_mm2": [3000.0], "sample_rigid_mbar_per_n": [1e4 / 3000.0]}
    (entry,) = compute.assemble(body, [EJECTOR], [placed(300.0, samples)], None, mass_kg=M)["configurations"]
    assert entry["required_minimum_mbar"] == pytest.approx(M * (G0 + A) * S / 3000 * 1e4, rel=1e-9)
    assert entry["robustness"]["holding_rule"] == "rigid"
    assert entry["holding"]["binding"] == "falling_off"


@pytest.mark.parametrize("center_of_mass_mm, depth_mm", [(None, 10.0), ((0.0, 0.0, -5.0), 15.0)])
def test_the_depth_of_the_centre_of_mass_comes_from_the_mesh(center_of_mass_mm, depth_mm):
    # a closed 400 × 300 × 20 mm box gripped on its top face: its centre of mass (the box's centre)
    # is 10 mm below the face; the caller's centre of mass 5 mm lower is 15 mm below it
    import trimesh

    from gripdb.core.geometry import pipeline
    from gripdb.core.geometry.params import GeometryParams

    box = trimesh.creation.box(extents=(400.0, 300.0, 20.0))
    params = GeometryParams(grip_side="+z", center_of_mass_mm=center_of_mass_mm)
    geometry = pipeline.analyse_part(np.asarray(box.vertices), np.asarray(box.faces), params)
    cups = np.array([[-100.0, -60.0], [100.0, -60.0], [0.0, 80.0]])
    assert compute.center_of_mass_depth_mm(geometry, cups) == pytest.approx(depth_mm, abs=1e-6)

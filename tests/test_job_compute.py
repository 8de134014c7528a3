"""The dimensioning answer (gripdb.jobs.compute.assemble) on configurations built by hand, so the
holding rules can be checked against numbers worked out here: a layout that tilts holds at no
vacuum, and the robustness of a rigid layout is judged by the rigid Δp_req of each perturbed
layout, not by its summed capacity."""

from __future__ import annotations

import math

import pytest

from gripdb.jobs import compute

AREA_MM2 = 1000.0
# load case I: F = m (g + a) S = 3 · (9.81 + 5) · 1.5 = 66.645 N
FORCE_N = 66.645
EJECTOR = {"id": 1, "name": "E", "suction_flow_l_min": 60.0, "air_consumption_l_min": 120.0,
           "max_vacuum_mbar": 900.0}


def request(minimum_mbar: float) -> dict:
    return {"load": {"mass_kg": 3.0, "acceleration_m_s2": 5.0, "load_case": "I", "safety_factor": 1.5,
                     "distribution": "rigid"},
            "reference": None,
            "pressure_grid": {"target_mbar": {"start": 600.0, "stop": 800.0, "step": 100.0},
                              "minimum_mbar": {"start": minimum_mbar, "stop": minimum_mbar, "step": 50.0}},
            "process_time_s": 5.0, "ambient_mbar": 1013.25, "evacuation_factor": 1.3}


def config(xy, samples=None) -> dict:
    cups = [{"frame_xy_mm": list(p), "ngoi": 1.0} for p in xy]
    return {"cup_count": len(xy), "gripper_id": 7, "diameter_mm": 35.7, "feasible": True, "reason": None,
            "placement": {"cups": cups}, "dead_volume_cm3": 100.0, "system_leak_rate_mbar_s": 5.0,
            "capacity_mm2": len(xy) * AREA_MM2, "area_mm2": AREA_MM2, "robustness_samples": samples}


def test_two_cups_beside_the_centre_of_mass_tilt_and_hold_nowhere():
    # Cups at (±100, 20): their line passes 20 mm from the centre of mass (the origin), so
    # 66.645 N · 20 mm = 1332.9 N·mm cannot be carried; the force balance alone would ask
    # 66.645 / 2 / 1000 mm² · 1e4 = 333.225 mbar, which is not enough at any vacuum.
    result = compute.assemble(request(500.0), [EJECTOR], [config([(-100.0, 20.0), (100.0, 20.0)])], None,
                              mass_kg=3.0)
    assert result["required_force_n"] == pytest.approx(FORCE_N)
    (entry,) = result["configurations"]
    assert entry["unbalanced_moment_nmm"] == pytest.approx(FORCE_N * 20.0, rel=1e-9)
    assert entry["required_minimum_mbar"] == pytest.approx(333.225, rel=1e-9)
    assert not any(any(row) for row in entry["grid"]["feasible"])
    assert {r for row in entry["grid"]["reason"] for r in row} == {"below_required_minimum"}
    assert result["best"] is None
    assert any("1333 N·mm" in w and "tilts" in w for w in result["warnings"])


def test_two_cups_through_the_centre_of_mass_hold():
    # The same cups on y = 0: nothing unbalanced, Δp_req = 333.225 mbar ≤ Δp_min = 500.
    result = compute.assemble(request(500.0), [EJECTOR], [config([(-100.0, 0.0), (100.0, 0.0)])], None,
                              mass_kg=3.0)
    (entry,) = result["configurations"]
    assert entry["unbalanced_moment_nmm"] == 0.0
    assert all(all(row) for row in entry["grid"]["feasible"])
    assert result["best"] is not None and result["warnings"] == []


def triangle(radius_mm=100.0):
    return [(radius_mm * math.cos(a), radius_mm * math.sin(a)) for a in (math.pi / 2, 7 * math.pi / 6, 11 * math.pi / 6)]


def test_rigid_robustness_judges_each_perturbed_layout_by_its_own_rigid_requirement():
    # Three cups on a circle about the centre of mass share F equally:
    # Δp_req = F / (3 · 1000 mm²) · 1e4 = 222.15 mbar, 3.3333 mbar per newton.
    # Two perturbed layouts, both feasible: one unchanged, one whose first cup fell onto
    # nGOI 0.5 (6.6667 mbar/N: that cup needs 444.3 mbar). At Δp_min = 300 mbar the first
    # holds and the second does not: share 1/2. (The capacity rule would pass both:
    # 2.5 · 300 = 750 ≥ 3 · 222.15 = 666.45.)
    samples = {"samples": 2, "tolerance_mm": 2.0, "feasible_share": 1.0, "sample_feasible": [True, True],
               "sample_capacity_mm2": [3 * AREA_MM2, 2.5 * AREA_MM2],
               "sample_rigid_mbar_per_n": [1e4 / (3 * AREA_MM2), 2e4 / (3 * AREA_MM2)]}
    result = compute.assemble(request(300.0), [EJECTOR], [config(triangle(), samples)], None, mass_kg=3.0)
    (entry,) = result["configurations"]
    assert entry["required_minimum_mbar"] == pytest.approx(FORCE_N / 3 / AREA_MM2 * 1e4, rel=1e-9)
    assert entry["robustness"]["holding_rule"] == "rigid"
    assert entry["robustness"]["share"] == 0.5
    assert entry["robustness"]["feasible_share"] == 1.0
    # a perturbed layout that tilts (stored as null) never holds
    samples["sample_rigid_mbar_per_n"] = [1e4 / (3 * AREA_MM2), None]
    result = compute.assemble(request(350.0), [EJECTOR], [config(triangle(), samples)], None, mass_kg=3.0)
    assert result["configurations"][0]["robustness"]["share"] == 0.5


def test_sum_distribution_keeps_the_capacity_rule():
    # Same samples under the sum rule: Δp_req = 222.15 mbar as well (equal shares), and the
    # second layout holds by capacity (750 ≥ 666.45): share 1.
    samples = {"samples": 2, "tolerance_mm": 2.0, "feasible_share": 1.0, "sample_feasible": [True, True],
               "sample_capacity_mm2": [3 * AREA_MM2, 2.5 * AREA_MM2],
               "sample_rigid_mbar_per_n": [1e4 / (3 * AREA_MM2), 2e4 / (3 * AREA_MM2)]}
    body = request(300.0)
    body["load"]["distribution"] = "sum"
    result = compute.assemble(body, [EJECTOR], [config(triangle(), samples)], None, mass_kg=3.0)
    robustness = result["configurations"][0]["robustness"]
    assert robustness["holding_rule"] == "capacity" and robustness["share"] == 1.0

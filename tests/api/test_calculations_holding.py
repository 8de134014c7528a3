"""Holding under a general load, jaws and contacts over HTTP (issue 15, docs/model.md §11), against
hand-derived numbers and the vendors' (Schmalz) formulas, on SQLite and PostgreSQL."""

from __future__ import annotations

import math

import pytest

from tests.conftest import WRITE

URL = "/v1/calculations"
PROBLEM = "application/problem+json"
G0 = 9.81
CORNERS = [[100.0, 50.0], [-100.0, 50.0], [-100.0, -50.0], [100.0, -50.0]]
A40 = math.pi * 40.0 ** 2 / 4          # 1256.637 mm²


def hold(client, body):
    resp = client.post(f"{URL}/holding-force", json=body)
    assert resp.status_code == 200, resp.text
    return resp.json()


def problem_fields(resp, status: int = 422) -> list[str]:
    assert resp.status_code == status, resp.text
    assert resp.headers["content-type"].startswith(PROBLEM)
    return [e.get("field") for e in resp.json().get("errors", [])]


# --- presets: Schmalz's cases I–III for cups around the centre of mass -----------------------

@pytest.mark.parametrize("case, expected_n", [
    ("I", 10 * (G0 + 5.0) * 1.5),                 # m (g + a) S = 222.15 N
    ("II", 10 * (G0 + 5.0 / 0.5) * 1.5),          # m (g + a/μ) S = 297.15 N
    ("III", 10 / 0.5 * (G0 + 5.0) * 1.5),         # (m/μ)(g + a) S = 444.3 N
])
def test_presets_reduce_to_schmalz(client, case, expected_n):
    body = {"mass_kg": 10.0, "acceleration_m_s2": 5.0, "load_case": case, "safety_factor": 1.5,
            "friction_coefficient": 0.5, "cups": [{"diameter_mm": 40.0, "position_mm": p} for p in CORNERS]}
    out = hold(client, body)
    assert out["required_force_n"] == pytest.approx(expected_n, rel=1e-9)
    # the §11 vacuum of four d40 cups: Σ V = Δp · 4 · 1256.637 mm² · 1e-4 equals the formula
    assert out["required_vacuum_mbar"] == pytest.approx(expected_n * 1e4 / (4 * A40), rel=1e-7)
    assert out["vacuum_force_n"] == pytest.approx(expected_n, rel=1e-7)
    assert out["holding_model"] == "section_11"
    assert out["binding"] == ("falling_off" if case == "I" else "slipping")
    friction = [c["friction_force_n"] for c in out["cups"]]
    if case == "I":
        assert friction == [[0.0, 0.0]] * 4
    else:
        # T along the preset's in-plane direction (x for II, y for III), all of it carried
        axis = 0 if case == "II" else 1
        in_plane = 10 * 5.0 if case == "II" else 10 * (G0 + 5.0)
        assert sum(t[axis] for t in friction) == pytest.approx(1.5 * in_plane, rel=1e-7)


def test_case_one_schmalz_example_unchanged(client):
    # 61.33 kg · (9.81 + 5) · 1.5 = 1362.446 N (Schmalz: 1363 N) over four d60 cups: 1204.667 mbar, as §1 gave
    body = {"mass_kg": 61.33, "acceleration_m_s2": 5.0, "load_case": "I", "safety_factor": 1.5,
            "cups": [{"diameter_mm": 60.0, "position_mm": p} for p in CORNERS]}
    out = hold(client, body)
    assert out["required_vacuum_mbar"] == pytest.approx(1204.667, rel=1e-6)
    assert out["binding"] == "falling_off" and out["binding_cup"] in range(4)


# --- peel and torsion by hand ----------------------------------------------------------------

def test_lateral_acceleration_on_a_deep_centre_of_mass_peels(client):
    # two d50 cups (1963.495 mm², 0.1963495 N/mbar) at x = ±60; 5 kg accelerated 8 m/s² along +x,
    # centre of mass 200 mm below the grip plane: M_y = −h·m·a = −8000 N·mm.
    # s_+ = S1·(m g/2 + h m a/(2·60)) = 1.5·(24.525 + 66.667) = 136.788 N → Δp = 696.66 mbar (cup 1 lifts).
    # With the centre of mass in the grip plane slipping binds: 2·c·Δp = S2·m a/μ + S1·m g → 526.89 mbar.
    area = math.pi * 50.0 ** 2 / 4
    body = {"mass_kg": 5.0, "acceleration_vector_m_s2": [8.0, 0.0, 0.0], "safety_falling_off": 1.5,
            "safety_sliding": 2.0, "friction_coefficient": 0.6, "center_of_mass_mm": [0.0, 0.0, -200.0],
            "cups": [{"diameter_mm": 50.0, "position_mm": [-60.0, 0.0]}, {"diameter_mm": 50.0, "position_mm": [60.0, 0.0]}]}
    deep = hold(client, body)
    s_plus = 1.5 * (5 * G0 / 2 + 200 * 5 * 8 / 120)
    assert deep["required_vacuum_mbar"] == pytest.approx(s_plus * 1e4 / area, rel=1e-7)
    assert deep["binding"] == "falling_off" and deep["binding_cup"] == 1
    assert deep["cups"][1]["normal_load_n"] == pytest.approx(s_plus, rel=1e-9)
    assert deep["cups"][1]["pressing_force_n"] == pytest.approx(0.0, abs=1e-6)
    assert deep["load_model"] == "vectors"
    flat = hold(client, {**body, "center_of_mass_mm": [0.0, 0.0, 0.0]})
    assert flat["required_vacuum_mbar"] == pytest.approx((2 * 5 * 8 / 0.6 + 1.5 * 5 * G0) * 1e4 / (2 * area), rel=1e-7)
    assert flat["binding"] == "slipping"
    assert deep["required_vacuum_mbar"] > flat["required_vacuum_mbar"]


def test_lateral_search_reports_the_worst_direction(client):
    # four cups on a square of half-width 50 mm, COM 150 mm deep, lateral up to 10 m/s²: the peel share
    # of the corner cup s = S1·(m g/4 + h m a·50√2/(4·50²)) is largest along a diagonal (45°, 135°, …)
    area = math.pi * 40.0 ** 2 / 4
    square = [[50.0, 50.0], [-50.0, 50.0], [-50.0, -50.0], [50.0, -50.0]]
    body = {"mass_kg": 4.0, "lateral_acceleration_m_s2": 10.0, "safety_factor": 1.5, "friction_coefficient": 0.5,
            "center_of_mass_mm": [0.0, 0.0, -150.0], "cups": [{"diameter_mm": 40.0, "position_mm": p} for p in square]}
    out = hold(client, body)
    s_corner = 1.5 * (4 * G0 / 4 + 150 * 4 * 10 * 50 * math.sqrt(2) / (4 * 50 ** 2))
    assert out["required_vacuum_mbar"] == pytest.approx(s_corner * 1e4 / area, rel=1e-7)
    assert out["worst_direction_deg"] in (45.0, 135.0, 225.0, 315.0)
    assert out["binding"] == "falling_off"


def test_lateral_on_two_cups_in_a_line_is_infeasible_and_says_why(client):
    # sideways across their line, the deep centre of mass tilts the part about that line
    body = {"mass_kg": 2.0, "lateral_acceleration_m_s2": 5.0, "center_of_mass_mm": [0.0, 0.0, -50.0],
            "cups": [{"diameter_mm": 40.0, "position_mm": [-60.0, 0.0]}, {"diameter_mm": 40.0, "position_mm": [60.0, 0.0]}]}
    out = hold(client, body)
    assert out["holdable"] is False and out["binding"] is None
    assert "tilt" in out["infeasible"] and out["unbalanced_moment_nmm"] > 0
    assert all(c["pressing_force_n"] is None for c in out["cups"])


def test_torsion_on_two_cups_side_by_side_slips(client):
    # COM at (30, 0, 0) on the line of two d40 cups at x = ±80, a = 6 m/s² along y: torsion e·m·a.
    # T_2y = S2 m a (1 + e/L)/2, s_2 = S1 m g (1 + e/L)/2 → Δp = (1 + e/L)(S1 m g + S2 m a/μ)/(2 c)
    body = {"mass_kg": 4.0, "acceleration_vector_m_s2": [0.0, 6.0, 0.0], "safety_falling_off": 1.5,
            "safety_sliding": 2.0, "friction_coefficient": 0.5, "center_of_mass_mm": [30.0, 0.0, 0.0],
            "cups": [{"diameter_mm": 40.0, "position_mm": [-80.0, 0.0]}, {"diameter_mm": 40.0, "position_mm": [80.0, 0.0]}]}
    out = hold(client, body)
    expected = (1 + 30 / 80) * (1.5 * 4 * G0 + 2.0 * 4 * 6 / 0.5) / (2 * A40 * 1e-4)
    assert out["required_vacuum_mbar"] == pytest.approx(expected, rel=1e-7)
    assert out["binding"] == "slipping" and out["binding_cup"] is None
    assert out["cups"][1]["friction_force_n"][1] == pytest.approx(2.0 * 4 * 6 * (1 + 30 / 80) / 2, rel=1e-6)


@pytest.mark.parametrize("over, field", [
    ({"acceleration_vector_m_s2": [0, 0, 1], "load_case": "I"}, "load_case"),
    ({"acceleration_vector_m_s2": [0, 0, 1], "acceleration_m_s2": 3.0}, "acceleration_m_s2"),
    ({"acceleration_vector_m_s2": [0, 0, 1], "safety_factor": 1.5, "safety_sliding": 2.0}, "safety_sliding"),
    ({"acceleration_vector_m_s2": [0, 0, -9.81]}, "acceleration_vector_m_s2"),          # a = g: nothing to hold
    ({"acceleration_vector_m_s2": [0, 0]}, "acceleration_vector_m_s2"),
    ({"lateral_acceleration_m_s2": -1.0}, "lateral_acceleration_m_s2"),
    ({"gravity_vector_m_s2": [0, 0, -1e3]}, "gravity_vector_m_s2.2"),
])
def test_vector_form_422(client, over, field):
    body = {"mass_kg": 10.0, "cups": [{"diameter_mm": 40.0, "position_mm": p} for p in CORNERS], **over}
    fields = problem_fields(client.post(f"{URL}/holding-force", json=body))
    assert any(f == field or (f or "").startswith(field) for f in fields), fields


def test_many_cups_under_an_in_plane_load_is_a_422_naming_the_limit(client):
    from gripdb.parameters import MAX_SECTION_11_CUPS

    cups = [{"diameter_mm": 10.0, "position_mm": [20.0 * (i % 20), 20.0 * (i // 20)]} for i in range(MAX_SECTION_11_CUPS + 1)]
    resp = client.post(f"{URL}/holding-force", json={"mass_kg": 1.0, "load_case": "II", "cups": cups})
    assert "cups" in problem_fields(resp)


# --- jaws --------------------------------------------------------------------------------------

def test_jaw_force_equation_two_by_hand(client):
    # F_res = 2 kg · (9.81 + 5) = 29.62 N; S = 2, μ = 0.3, α = 10°:
    # 2·(0.3·cos 10° − sin 10°) = 2·(0.295442 − 0.173648) = 0.243588 → F_G = 59.24 / 0.243588 = 243.197 N
    body = {"mass_kg": 2.0, "acceleration_m_s2": 5.0, "safety_factor": 2.0, "friction_coefficient": 0.3,
            "jaw_angle_deg": 10.0}
    resp = client.post(f"{URL}/jaw-force", json=body, headers=WRITE)
    assert resp.status_code == 200, resp.text
    out = resp.json()
    assert out["resultant_force_n"] == pytest.approx(29.62)
    assert out["gripping_force_n"] == pytest.approx(243.197, rel=1e-5)
    assert out["holdable"] is True and out["reason"] is None
    parallel = client.post(f"{URL}/jaw-force", json={**body, "jaw_angle_deg": 0.0}, headers=WRITE).json()
    assert parallel["gripping_force_n"] == pytest.approx(2 * 29.62 / (2 * 0.3), rel=1e-9)    # 98.733 N


def test_jaw_force_too_steep_for_friction(client):
    # 0.3·cos 20° = 0.2819 < sin 20° = 0.3420
    out = client.post(f"{URL}/jaw-force", json={"mass_kg": 2.0, "friction_coefficient": 0.3, "jaw_angle_deg": 20.0},
                      headers=WRITE).json()
    assert out["holdable"] is False and out["gripping_force_n"] is None
    assert out["friction_margin"] == pytest.approx(0.3 * math.cos(math.radians(20)) - math.sin(math.radians(20)))
    assert "sin α" in out["reason"]


def test_jaw_force_needs_a_key_and_bounds(client):
    assert client.post(f"{URL}/jaw-force", json={"mass_kg": 1.0}).status_code == 401
    assert "jaw_angle_deg" in problem_fields(client.post(f"{URL}/jaw-force", json={"mass_kg": 1.0, "jaw_angle_deg": 90},
                                                         headers=WRITE))


# --- contacts ----------------------------------------------------------------------------------

def test_three_finger_grasp_of_a_cylinder_by_hand(client):
    # vertical cylinder r = 40 mm, three fingers at 0°, 120°, 240°, normals radial inward, weight only:
    # each finger carries S m g/3 upward by friction ≤ μ F_G → F_G = S m g/(3 μ) = 2·3·9.81/1.2 = 49.05 N
    contacts = []
    for deg in (0.0, 120.0, 240.0):
        c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
        contacts.append({"position_mm": [40 * c, 40 * s, 0.0], "normal": [-c, -s, 0.0], "friction_coefficient": 0.4})
    resp = client.post(f"{URL}/contact-forces", json={"mass_kg": 3.0, "safety_factor": 2.0, "contacts": contacts},
                       headers=WRITE)
    assert resp.status_code == 200, resp.text
    out = resp.json()
    assert out["gripping_force_n"] == pytest.approx(2 * 3 * G0 / (3 * 0.4), rel=1e-7)
    for contact in out["contacts"]:
        assert contact["force_n"][2] == pytest.approx(2 * 3 * G0 / 3, rel=1e-6)
        assert contact["friction_utilisation"] == pytest.approx(1.0, rel=1e-6)
    assert out["binding_contact"] in (0, 1, 2)
    assert out["load_force_n"] == pytest.approx([0.0, 0.0, 3 * G0])


def test_parallel_jaws_as_contacts_agree_with_equation_two(client):
    body = {"mass_kg": 2.0, "acceleration_vector_m_s2": [0.0, 0.0, 5.0], "safety_factor": 2.0,
            "contacts": [{"position_mm": [30.0, 0.0, 0.0], "normal": [-1.0, 0.0, 0.0], "friction_coefficient": 0.3},
                         {"position_mm": [-30.0, 0.0, 0.0], "normal": [1.0, 0.0, 0.0], "friction_coefficient": 0.3}]}
    out = client.post(f"{URL}/contact-forces", json=body, headers=WRITE).json()
    assert out["gripping_force_n"] == pytest.approx(2 * 2 * (G0 + 5) / (2 * 0.3), rel=1e-7)


def test_contacts_that_cannot_hold_say_why(client):
    # one finger pressing along x: no F_G balances Σ f_x = 0, so nothing carries the weight
    body = {"mass_kg": 1.0, "contacts": [{"position_mm": [-30.0, 0.0, 0.0], "normal": [1.0, 0.0, 0.0]}]}
    out = client.post(f"{URL}/contact-forces", json=body, headers=WRITE).json()
    assert out["holdable"] is False and out["gripping_force_n"] is None and out["reason"]
    assert out["contacts"] == [{"force_n": None, "normal_force_n": None, "tangential_force_n": None,
                                "friction_utilisation": None}]
    zero = {**body, "contacts": [{"position_mm": [0.0, 0.0], "normal": [0.0, 0.0, 0.0]}]}
    assert "contacts.0.normal" in problem_fields(client.post(f"{URL}/contact-forces", json=zero, headers=WRITE))


def test_readme_example(client):
    # README: four d40 cups at (±100, ±50), 4 kg, centre of mass 200 mm deep, lateral up to 10 m/s²:
    # J = A·diag(4·100², 4·50²), so the corner cup's share is
    # s = 1.5·(m g/4 + h m a (cos θ/400 + sin θ/200)), largest of the 16 directions at 67.5° → 81.628 N
    body = {"mass_kg": 4, "lateral_acceleration_m_s2": 10, "center_of_mass_mm": [0, 0, -200],
            "safety_falling_off": 1.5, "safety_sliding": 2, "friction_coefficient": 0.5,
            "cups": [{"diameter_mm": 40, "position_mm": p} for p in CORNERS]}
    out = hold(client, body)
    theta = math.radians(67.5)
    s = 1.5 * (4 * G0 / 4 + 200 * 4 * 10 * (math.cos(theta) / 400 + math.sin(theta) / 200))
    assert out["required_vacuum_mbar"] == pytest.approx(s * 1e4 / A40, rel=1e-7)
    assert round(out["required_vacuum_mbar"], 1) == 649.6
    assert out["binding"] == "falling_off" and out["binding_cup"] == 0 and out["worst_direction_deg"] == 67.5
    flat = hold(client, {**body, "center_of_mass_mm": [0, 0, 0]})
    # Σ μ N ≥ S2 m a (every searched direction a polygon vertex): 4 c Δp = 2·40/0.5 + 1.5·39.24
    assert flat["required_vacuum_mbar"] == pytest.approx((2 * 40 / 0.5 + 1.5 * 4 * G0) * 1e4 / (4 * A40), rel=1e-7)
    assert round(flat["required_vacuum_mbar"], 1) == 435.4 and flat["binding"] == "slipping"


def test_the_grid_calculator_holds_by_section_11_as_the_holding_calculator(client):
    # load case II (4 kg, a = 3 m/s² along x) on two d40 cups at x = ±60, the centre of mass 100 mm deep:
    # falling off s_+ = S·(m g/2 + h m a/120) = 1.5·(19.62 + 10) = 44.43 N → 353.56 mbar; slipping
    # 2 c Δp = S m a/μ + S m g = 36 + 58.86 N → 377.44 mbar binds. The grid calculator asks the same.
    positions = [[-60.0, 0.0], [60.0, 0.0]]
    load = {"mass_kg": 4.0, "acceleration_m_s2": 3.0, "load_case": "II", "safety_factor": 1.5,
            "friction_coefficient": 0.5}
    held = hold(client, {**load, "center_of_mass_mm": [0.0, 0.0, -100.0],
                         "cups": [{"diameter_mm": 40.0, "position_mm": p} for p in positions]})
    expected = (1.5 * 4 * 3 / 0.5 + 1.5 * 4 * G0) * 1e4 / (2 * A40)
    assert held["required_vacuum_mbar"] == pytest.approx(expected, rel=1e-7) and held["binding"] == "slipping"
    body = {"configurations": [{"diameter_mm": 40.0, "positions_mm": positions, "dead_volume_cm3": 200.0,
                                "leak_rate_mbar_s": 5.0}],
            "load": load, "center_of_mass_mm": [0.0, 0.0, -100.0],
            "target_mbar": {"start": 500.0, "stop": 700.0, "step": 100.0},
            "minimum_mbar": {"start": 400.0, "stop": 600.0, "step": 100.0}, "process_time_s": 5.0,
            "suction_flow_l_min": 60.0, "air_consumption_l_min": 120.0, "max_vacuum_mbar": 800.0}
    resp = client.post(f"{URL}/grid", json=body, headers=WRITE)
    assert resp.status_code == 200, resp.text
    assert resp.json()["configurations"][0]["required_minimum_mbar"] == pytest.approx(expected, rel=1e-7)

"""The calculator endpoints (issue 3) against hand-derived numbers, on SQLite and PostgreSQL.

The hand cycle (as in tests/core/test_pneumatics.py): V = 600 cm³, S = 60 l/min = 1 l/s,
k_ev = 1.3 → τ = 0.78 s; p_a = 1000 mbar; Δp = 600, Δp_min = 500 mbar;
t_E = 0.78·ln(1000/400) = 0.7147068 s, t_R = 0.78·ln(500/400) = 0.1740520 s, L_sys = 50 mbar/s →
t_L = 2 s; C_EJ = 120 l/min = 2 l/s; at t_P = 5 s: x = 1, y = 1, z = 0.6391267, t_on = 5 − 2·2 = 1 s,
C = 2 l. Four cups at 50 mbar/s measured with 150 cm³ give L_sys = 4·50·150/600 = 50 mbar/s.
"""

from __future__ import annotations

import pytest

from tests.conftest import WRITE

PROBLEM = "application/problem+json"
URL = "/v1/calculations"

HAND = dict(cup_count=4, dead_volume_cm3=600.0, leak_rate_mbar_s=50.0, leak_reference_volume_cm3=150.0,
            suction_flow_l_min=60.0, air_consumption_l_min=120.0, max_vacuum_mbar=900.0, target_mbar=600.0,
            minimum_mbar=500.0, process_time_s=5.0, ambient_mbar=1000.0)


def air(client, **over):
    return client.post(f"{URL}/air-consumption", json={**HAND, **over})


def problem_fields(resp, status: int = 422) -> list[str]:
    assert resp.status_code == status, resp.text
    assert resp.headers["content-type"].startswith(PROBLEM)
    return [e.get("field") for e in resp.json().get("errors", [])]


def gripper_id(client, diameter_mm: float) -> int:
    return client.get("/v1/grippers", params={"diameter_mm": diameter_mm}).json()["items"][0]["id"]


def ejector_id(client, name: str) -> int:
    return client.get("/v1/ejectors", params={"name": name}).json()["items"][0]["id"]


# --- POST /air-consumption --------------------------------------------------------------------

def test_air_consumption_hand_cycle(client):
    resp = air(client)
    assert resp.status_code == 200, resp.text
    body = resp.json()
    assert body["feasible"] is True and body["reason"] == "ok"
    assert body["system_leak_rate_mbar_s"] == pytest.approx(50.0)
    assert body["evacuation_time_s"] == pytest.approx(0.7147068, rel=1e-6)
    assert body["reevacuation_time_s"] == pytest.approx(0.1740520, rel=1e-6)
    assert body["leak_phase_time_s"] == pytest.approx(2.0)
    assert (body["full_cycles"], body["leak_fraction"]) == (1, 1.0)
    assert body["reevacuation_fraction"] == pytest.approx(0.6391267, rel=1e-6)
    assert body["ejector_on_time_s"] == pytest.approx(1.0, rel=1e-9)
    assert body["air_consumption_l"] == pytest.approx(2.0, rel=1e-9)
    assert body["continuous_air_consumption_l"] == pytest.approx(10.0)    # 2 l/s · 5 s
    assert "energy_wh" not in body                                        # not asked


def test_air_consumption_defaults_ambient_and_leak_reference_volume(client):
    # HAND without ambient_mbar and leak_reference_volume_cm3: p_a = 1013.25 mbar, 50 mbar/s per
    # cup at 85 cm³ → L_sys = 4·50·85/600 = 28.333333 mbar/s; t_L = 100/28.333333 = 3.5294118 s;
    # t_E = 1.3·0.6 l·ln(1013.25/413.25)/1 l/s = 0.6995551 s; t_R = 0.78·ln(513.25/413.25) = 0.1690340 s;
    # t_P − t_E = 4.3004449 = 1·(t_L + t_R) + 0.6019991, Δt < t_L (Eq. 8) → x = 1, y = 0.1705664, z = 0;
    # t_on = t_E + t_R = 0.8685892 s; C = 2 l/s · t_on = 1.7371783 l; continuous 2 l/s · 5 s = 10 l.
    body = {k: v for k, v in HAND.items() if k not in ("ambient_mbar", "leak_reference_volume_cm3")}
    resp = client.post(f"{URL}/air-consumption", json=body)
    assert resp.status_code == 200, resp.text
    out = resp.json()
    assert out["system_leak_rate_mbar_s"] == pytest.approx(28.333333, rel=1e-7)
    assert out["evacuation_time_s"] == pytest.approx(0.6995551, rel=1e-6)
    assert out["reevacuation_time_s"] == pytest.approx(0.1690340, rel=1e-6)
    assert out["leak_phase_time_s"] == pytest.approx(3.5294118, rel=1e-7)
    assert (out["full_cycles"], out["reevacuation_fraction"]) == (1, 0.0)
    assert out["leak_fraction"] == pytest.approx(0.1705664, rel=1e-6)
    assert out["ejector_on_time_s"] == pytest.approx(0.8685892, rel=1e-6)
    assert out["air_consumption_l"] == pytest.approx(1.7371783, rel=1e-6)
    assert out["continuous_air_consumption_l"] == pytest.approx(10.0)


def test_target_at_the_ejector_maximum_is_feasible_and_above_it_is_not(client):
    # The ejector's maximum is reachable (Δp ≤ Δp_max), in the scalar and the grid alike.
    # Grid cell (650, 500) of the hand request (V 600 cm³, S 1 l/s, p_a 1000, L_sys 50, t_P 5):
    # t_E = 0.78·ln(1000/350) = 0.8188613 s, t_R = 0.78·ln(500/350) = 0.2782065 s, t_L = 150/50 = 3 s;
    # 5 − t_E = 4.1811387 = 1·(t_L + t_R) + 0.9029323 < t_L → x = 1, z = 0; t_on = 1.0970677 s;
    # C = 2.1941354 l.
    at_max = air(client, max_vacuum_mbar=650.0, target_mbar=650.0).json()
    assert at_max["feasible"] is True and at_max["reason"] == "ok"
    over = air(client, max_vacuum_mbar=650.0, target_mbar=650.5).json()
    assert over["feasible"] is False and over["reason"] == "above_ejector_max"
    out = client.post(f"{URL}/grid", json=hand_grid_request(
        target_mbar={"start": 500.0, "stop": 800.0, "step": 150.0}), headers=WRITE).json()
    assert out["target_mbar"] == [500.0, 650.0, 800.0]
    cand = out["configurations"][0]
    assert cand["feasible"][1] == [True, True, True]            # Δp_min 400, 500, 600 all below 650
    assert cand["air_consumption_l"][1][1] == pytest.approx(2.1941354, rel=1e-6)
    assert cand["ejector_on_time_s"][1][1] == pytest.approx(1.0970677, rel=1e-6)
    assert cand["reason"][2] == ["above_ejector_max"] * 3


def test_air_consumption_energy_when_asked(client):
    # 2.0 l = 0.002 m³ at 0.11 kWh/m³ = 0.22 Wh
    body = air(client, air_specific_energy_kwh_per_m3=0.11).json()
    assert body["energy_wh"] == pytest.approx(0.22)


def test_air_consumption_schmalz_evacuation(client):
    # 0.564 l · ln(1013/400) · 1.3 / (6.95 m³/h = 1.930556 l/s) = 0.6812945 / 1.930556 = 0.3529008 s
    body = air(client, cup_count=1, dead_volume_cm3=564.0, leak_rate_mbar_s=0.0, suction_flow_l_min=6950.0 / 60.0,
               target_mbar=613.0, ambient_mbar=1013.0, process_time_s=10.0).json()
    assert body["evacuation_time_s"] == pytest.approx(0.3529008, rel=1e-6)
    # no leak: C = C_E = 2 l/s · 0.3529008 s = 0.7058015 l, no cycles
    assert body["air_consumption_l"] == pytest.approx(0.7058015, rel=1e-6)
    assert body["full_cycles"] == 0 and body["leak_phase_time_s"] is None


def test_air_consumption_from_tables(client):
    # SAB 50 at Rz 5 µm: 8.0 mbar/s at 85 cm³ (default data set); 3 cups, V = 170 cm³:
    # L_sys = 3·8·85/170 = 12 mbar/s.  Ejector compact-1.5: S = 60 l/min = 1 l/s, C_EJ = 90 l/min = 1.5 l/s.
    # τ = 1.3·0.17/1 = 0.221 s; t_E = 0.221·ln 2.5 = 0.2025003 s; t_R = 0.221·ln 1.25 = 0.0493147 s;
    # t_L = 100/12 = 8.3333 s.  t_P = 10: 9.7974997/8.3826481 → x = 1, Δt = 1.4148517 < t_L,
    # y = 0.1697822, z = 0;  Eq. 10: t_E + t_R = 0.2518150 s. The default compact-1.5 carries the valve
    # defaults of docs/model.md §8.4: N_p = x = 1 pulse, so t_sw = 10 ms is paid twice (the evacuation and
    # the pulse): t_on = 0.2518150 + 0.02 = 0.2718150 s;  C = 1.5 · 0.2718150 = 0.4077225 l. Its pulse
    # rate 1/(t_L + t_R) = 0.119 Hz is under f_max = 2 Hz and its hysteresis 100 mbar over h_min = 10.
    body = {"cup_count": 3, "dead_volume_cm3": 170.0, "gripper_id": gripper_id(client, 50), "roughness_rz_um": 5.0,
            "ejector_id": ejector_id(client, "compact-1.5"), "target_mbar": 600.0, "minimum_mbar": 500.0,
            "process_time_s": 10.0, "ambient_mbar": 1000.0}
    resp = client.post(f"{URL}/air-consumption", json=body)
    assert resp.status_code == 200, resp.text
    out = resp.json()
    assert out["system_leak_rate_mbar_s"] == pytest.approx(12.0)
    assert out["evacuation_time_s"] == pytest.approx(0.2025003, rel=1e-6)
    assert out["full_cycles"] == 1 and out["reevacuation_fraction"] == 0.0
    assert out["leak_fraction"] == pytest.approx(0.1697822, rel=1e-6)
    assert out["pulses"] == 1 and out["ejector"]["switching_time_s"] == 0.010
    assert out["ejector_on_time_s"] == pytest.approx(0.2718150, rel=1e-6)
    assert out["air_consumption_l"] == pytest.approx(0.4077225, rel=1e-6)
    assert out["continuous_air_consumption_l"] == pytest.approx(15.0)      # 1.5 l/s · 10 s


def test_air_consumption_linear_scaling(client):
    # 4 cups at 20 mbar/s (85 cm³), V = 680: linear 20·(680/4)/85 = 40; inverse 4·20·85/680 = 10
    linear = air(client, leak_rate_mbar_s=20.0, leak_reference_volume_cm3=85.0, dead_volume_cm3=680.0,
                 leak_scaling="linear").json()
    inverse = air(client, leak_rate_mbar_s=20.0, leak_reference_volume_cm3=85.0, dead_volume_cm3=680.0).json()
    assert linear["system_leak_rate_mbar_s"] == pytest.approx(40.0)
    assert inverse["system_leak_rate_mbar_s"] == pytest.approx(10.0)


@pytest.mark.parametrize("over, reason, null_fields", [
    ({"process_time_s": 0.5}, "target_not_reached_in_process_time", ["air_consumption_l", "full_cycles"]),
    ({"minimum_mbar": 600.0}, "minimum_not_below_target", ["air_consumption_l", "reevacuation_time_s"]),
    ({"max_vacuum_mbar": 550.0}, "above_ejector_max", ["evacuation_time_s", "air_consumption_l"]),
])
def test_infeasible_points_are_200_with_reason(client, over, reason, null_fields):
    resp = air(client, **over)
    assert resp.status_code == 200, resp.text
    body = resp.json()
    assert body["feasible"] is False and body["reason"] == reason
    assert all(body[f] is None for f in null_fields)
    assert body["continuous_air_consumption_l"] == pytest.approx(2.0 * over.get("process_time_s", 5.0))


@pytest.mark.parametrize("over, field", [
    ({"target_mbar": 1000.0}, "target_mbar"),                 # Δp = p_a: zero absolute pressure
    ({"target_mbar": 1500.0}, "target_mbar"),
    ({"dead_volume_cm3": -5.0}, "dead_volume_cm3"),
    ({"minimum_mbar": -1.0}, "minimum_mbar"),
    ({"cup_count": 0}, "cup_count"),
    ({"target_mbar": "600"}, "target_mbar"),                  # strict: no strings for numbers
    ({"target_mbar": True}, "target_mbar"),
    ({"cup_count": 4.0}, "cup_count"),
    ({"leak_scaling": "quadratic"}, "leak_scaling"),
    ({"colour": "red"}, "colour"),                            # extra fields are refused
    ({"gripper_id": 1}, "gripper_id"),                        # both leak_rate and gripper
    ({"suction_flow_l_min": None}, "suction_flow_l_min"),     # no ejector at all
    ({"ejector_id": 1}, "suction_flow_l_min"),                # ejector id and values
    ({"max_vacuum_mbar": 1000.0}, "max_vacuum_mbar"),         # an ejector cannot pull below 0 mbar absolute
    ({"dead_volume_cm3": 5e-324}, "dead_volume_cm3"),         # L_sys = 4·50·150/V overflows: the volume is named
    ({"leak_scaling": "linear", "leak_reference_volume_cm3": 5e-324}, "leak_reference_volume_cm3"),
    ({"suction_flow_l_min": 5e-324}, "suction_flow_l_min"),  # > 0 in l/min, 0 in l/s: was a ZeroDivisionError (500)
])
def test_impossible_or_malformed_input_is_422_naming_the_field(client, over, field):
    assert field in problem_fields(air(client, **over))


def test_unknown_ejector_and_uncovered_roughness(client):
    no_ejector = {**HAND, "suction_flow_l_min": None, "air_consumption_l_min": None, "max_vacuum_mbar": None,
                  "ejector_id": 999_999}
    assert "ejector_id" in problem_fields(client.post(f"{URL}/air-consumption", json=no_ejector))
    # Rz 20 µm: the default ranges stop at 18 µm, no extrapolation
    table = {**HAND, "leak_rate_mbar_s": None, "gripper_id": gripper_id(client, 50), "roughness_rz_um": 20.0}
    del table["leak_reference_volume_cm3"]
    assert "roughness_rz_um" in problem_fields(client.post(f"{URL}/air-consumption", json=table))
    table["gripper_id"], table["roughness_rz_um"] = 999_999, 5.0
    assert "gripper_id" in problem_fields(client.post(f"{URL}/air-consumption", json=table))


@pytest.mark.parametrize("raw", ['NaN', 'Infinity', '-Infinity', '1e309'])
def test_non_finite_numbers_are_422_not_500(client, raw):
    text = ('{"cup_count": 4, "dead_volume_cm3": %s, "leak_rate_mbar_s": 50.0, "suction_flow_l_min": 60.0, '
            '"air_consumption_l_min": 120.0, "target_mbar": 600.0, "minimum_mbar": 500.0, "process_time_s": 5.0}' % raw)
    resp = client.post(f"{URL}/air-consumption", content=text, headers={"content-type": "application/json"})
    assert "dead_volume_cm3" in problem_fields(resp)


# --- POST /holding-force ----------------------------------------------------------------------

CORNERS = [[100.0, 50.0], [-100.0, 50.0], [-100.0, -50.0], [100.0, -50.0]]


def test_holding_force_load_case_one(client):
    # 61.33 kg · (9.81 + 5) · 1.5 = 1362.446 N (Schmalz: 1363 N); F_res = 61.33 · 14.81 = 908.2973 N.
    # Four d60 cups (2827.433 mm²) symmetric about the load: Δp_req = 1362.446e4 / 11309.73 = 1204.667 mbar,
    # more than the atmosphere can give.
    body = {"mass_kg": 61.33, "acceleration_m_s2": 5.0, "load_case": "I", "safety_factor": 1.5,
            "cups": [{"diameter_mm": 60.0, "position_mm": p} for p in CORNERS]}
    resp = client.post(f"{URL}/holding-force", json=body)
    assert resp.status_code == 200, resp.text
    out = resp.json()
    assert out["required_force_n"] == pytest.approx(1362.446, rel=1e-6)
    assert abs(out["required_force_n"] - 1363.0) < 1.0
    assert out["resultant_force_n"] == pytest.approx(908.2973, rel=1e-6)
    assert out["load_model"] == "load_case_I" and out["distribution"] == "rigid"
    assert [c["force_n"] for c in out["cups"]] == pytest.approx([1362.446 / 4] * 4, rel=1e-6)
    assert out["required_vacuum_mbar"] == pytest.approx(1204.667, rel=1e-6)
    assert out["holdable"] is False and any("not below ambient" in w for w in out["warnings"])


def test_holding_force_off_centre_rigid_by_hand(client):
    # F = 20 kg · (10 + 0) · 1 = 200 N at (25, 0) on four d40 cups at (±100, ±50):
    # F_i = F·(1/4 + 25·x_i/40000) → 62.5 N right, 37.5 N left; Δp_req = 62.5e4/1256.637 = 497.359 mbar
    body = {"mass_kg": 20.0, "acceleration_m_s2": 0.0, "gravity_m_s2": 10.0, "load_case": "I", "safety_factor": 1.0,
            "center_of_mass_mm": [25.0, 0.0], "cups": [{"diameter_mm": 40.0, "position_mm": p} for p in CORNERS]}
    out = client.post(f"{URL}/holding-force", json=body).json()
    assert [c["force_n"] for c in out["cups"]] == pytest.approx([62.5, 37.5, 37.5, 62.5])
    assert out["required_vacuum_mbar"] == pytest.approx(497.359, rel=1e-6)
    assert out["governing_cup"] in (0, 3) and out["holdable"] is True and out["warnings"] == []


def test_holding_force_sum_rule_with_surface_class(client):
    # 10 kg · 10 m/s² · 1 = 100 N on two SAB 50 on a gable (nGOI 0.6, default data set):
    # Δp_req = 100e4 / (2 · 0.6 · 1963.495) = 424.413 mbar
    g50 = gripper_id(client, 50)
    body = {"mass_kg": 10.0, "acceleration_m_s2": 0.0, "gravity_m_s2": 10.0, "load_case": "I", "safety_factor": 1.0,
            "cups": [{"gripper_id": g50, "surface_class": "gable"}] * 2}
    out = client.post(f"{URL}/holding-force", json=body).json()
    assert out["distribution"] == "sum"
    assert out["required_vacuum_mbar"] == pytest.approx(424.413, rel=1e-6)
    assert [c["ngoi"] for c in out["cups"]] == [0.6, 0.6]


def test_holding_force_equation_one(client):
    # β = 90°: F = 10 · |10 + 0| · 2 · sin 90° / 0.5 = 400 N
    body = {"mass_kg": 10.0, "acceleration_m_s2": 0.0, "gravity_m_s2": 10.0, "load_angle_deg": 90.0,
            "safety_sliding": 2.0, "friction_coefficient": 0.5, "cups": [{"diameter_mm": 50.0}]}
    out = client.post(f"{URL}/holding-force", json=body).json()
    assert out["load_model"] == "equation_1"
    assert out["required_force_n"] == pytest.approx(400.0)


def test_holding_force_collinear_cups_report_tilt(client):
    # two cups on the x axis, load 200 N at (0, 30): 100 N each, 6000 N·mm unbalanced
    body = {"mass_kg": 20.0, "acceleration_m_s2": 0.0, "gravity_m_s2": 10.0, "load_case": "I", "safety_factor": 1.0,
            "center_of_mass_mm": [0.0, 30.0],
            "cups": [{"diameter_mm": 40.0, "position_mm": [100.0, 0.0]}, {"diameter_mm": 40.0, "position_mm": [-100.0, 0.0]}]}
    out = client.post(f"{URL}/holding-force", json=body).json()
    assert out["unbalanced_moment_nmm"] == pytest.approx(6000.0)
    assert out["holdable"] is False and any("tilt" in w for w in out["warnings"])


@pytest.mark.parametrize("over, field", [
    ({"cups": [{"diameter_mm": 40.0, "gripper_id": 1}]}, "cups.0.diameter_mm"),
    ({"cups": [{"diameter_mm": 40.0, "surface_class": "plane"}]}, "cups.0.surface_class"),
    ({"cups": [{"diameter_mm": 40.0, "position_mm": [0.0, 0.0]}, {"diameter_mm": 40.0}]}, "cups.1.position_mm"),
    ({"distribution": "rigid"}, "cups.0.position_mm"),
    ({"load_angle_deg": 10.0}, "load_angle_deg"),             # Eq. 1 factor with a load case
    ({"mass_kg": 0.0}, "mass_kg"),
    ({"load_case": None, "acceleration_m_s2": -9.81}, "acceleration_m_s2"),   # g + a = 0: nothing to hold
    ({"cups": [{"diameter_mm": 0.01}]}, "cups.0.diameter_mm"),
    ({"cups": []}, "cups"),
    ({"load_case": "II", "friction_coefficient": 1e-147}, "friction_coefficient"),   # μ ≥ 0.01
    ({"load_case": None, "safety_sliding": 0.5}, "safety_sliding"),                  # a safety factor ≥ 1
    # two d 40 cups 10 mm apart overlap (radii need 40 mm); the second one is named
    ({"cups": [{"diameter_mm": 40.0, "position_mm": [0.0, 0.0]}, {"diameter_mm": 40.0, "position_mm": [10.0, 0.0]}]},
     "cups.1.position_mm"),
    ({"cups": [{"diameter_mm": 0.1, "ngoi": 5e-324}]}, "cups.0.ngoi"),   # nGOI·A underflows: was a 500
])
def test_holding_force_422(client, over, field):
    body = {"mass_kg": 10.0, "load_case": "I", "cups": [{"diameter_mm": 40.0}], **over}
    assert field in problem_fields(client.post(f"{URL}/holding-force", json=body))


def test_holding_force_far_load_with_tiny_friction_is_422_not_500(client):
    # The reviewer's case: F = m·|g + a|·S/μ with μ = 1e-147 made the moment overflow (a 500).
    body = {"mass_kg": 10.0, "load_case": "II", "safety_factor": 1.5, "friction_coefficient": 1e-147,
            "center_of_mass_mm": [1e5, 1e5], "cups": [{"diameter_mm": 40.0, "position_mm": [0.0, 0.0]}]}
    assert "friction_coefficient" in problem_fields(client.post(f"{URL}/holding-force", json=body))


def test_touching_cups_are_allowed_and_a_centre_of_mass_without_positions_is_a_warning(client):
    touching = {"mass_kg": 10.0, "load_case": "I",
                "cups": [{"diameter_mm": 40.0, "position_mm": [0.0, 0.0]}, {"diameter_mm": 40.0, "position_mm": [40.0, 0.0]}]}
    assert client.post(f"{URL}/holding-force", json=touching).status_code == 200
    unused = {"mass_kg": 10.0, "load_case": "I", "center_of_mass_mm": [30.0, 0.0], "cups": [{"diameter_mm": 40.0}] * 2}
    out = client.post(f"{URL}/holding-force", json=unused).json()
    assert out["distribution"] == "sum" and any("center_of_mass_mm is not used" in w for w in out["warnings"])


def test_holding_force_ungraspable_surface_class(client):
    body = {"mass_kg": 10.0, "load_case": "I", "cups": [{"gripper_id": gripper_id(client, 50), "surface_class": "saddle"}]}
    assert "cups.0.surface_class" in problem_fields(client.post(f"{URL}/holding-force", json=body))


# --- POST /grid -------------------------------------------------------------------------------

def hand_grid_request(**over):
    # Reference: 2 × d40, nGOI 1, holding at Δp_ref = 500 mbar; candidate: 4 × d40 → k = 2 → Δp_req = 250.
    # Both: V = 600 cm³ and L_sys = 50 mbar/s (4·50·150/600, 2·50·300/600), S = 1 l/s, C_EJ = 2 l/s,
    # ejector max 650 mbar, p_a = 1000, t_P = 5 s.
    return {"configurations": [{"name": "4x40", "diameter_mm": 40.0, "cup_count": 4, "dead_volume_cm3": 600.0,
                                "leak_rate_mbar_s": 50.0, "leak_reference_volume_cm3": 150.0}],
            "reference": {"target_mbar": 500.0,
                          "configuration": {"diameter_mm": 40.0, "cup_count": 2, "dead_volume_cm3": 600.0,
                                            "leak_rate_mbar_s": 50.0, "leak_reference_volume_cm3": 300.0}},
            "target_mbar": {"start": 500.0, "stop": 700.0, "step": 100.0},
            "minimum_mbar": {"start": 400.0, "stop": 600.0, "step": 100.0},
            "process_time_s": 5.0, "suction_flow_l_min": 60.0, "air_consumption_l_min": 120.0,
            "max_vacuum_mbar": 650.0, "ambient_mbar": 1000.0, **over}


def test_grid_reference_mode_by_hand(client):
    resp = client.post(f"{URL}/grid", json=hand_grid_request(air_specific_energy_kwh_per_m3=0.1), headers=WRITE)
    assert resp.status_code == 200, resp.text
    out = resp.json()
    # the route serialises without re-validating (speed): the body must still fit its schema
    from service.calculation_schemas import GridResponse
    GridResponse.model_validate(out)
    assert out["target_mbar"] == [500.0, 600.0, 700.0] and out["minimum_mbar"] == [400.0, 500.0, 600.0]
    # F_req = 500 mbar · 2 · 1256.637 mm² · 1e-4 = 125.6637 N
    assert out["required_force_n"] == pytest.approx(125.6637, rel=1e-6)
    cand, ref = out["configurations"][0], out["reference"]
    assert cand["oversizing_factor"] == pytest.approx(2.0) and cand["required_minimum_mbar"] == pytest.approx(250.0)
    assert ref["oversizing_factor"] == pytest.approx(1.0) and ref["required_minimum_mbar"] == pytest.approx(500.0)
    ok, nb, mx, rq = "ok", "minimum_not_below_target", "above_ejector_max", "below_required_minimum"
    assert cand["reason"] == [[ok, nb, nb], [ok, ok, nb], [mx, mx, mx]]
    assert ref["reason"] == [[rq, nb, nb], [rq, ok, nb], [mx, mx, mx]]
    # Cell (500, 400): t_E = 0.78·ln 2 = 0.5406548, t_R = 0.78·ln 1.2 = 0.1422108, t_L = 100/50 = 2;
    #   4.4593452 / 2.1422108 → x = 2, Δt = 0.1749236 < 2 → z = 0; t_on = t_E + 2·t_R = 0.8250764 s; C = 1.6501529 l
    # Cell (600, 400): t_E = 0.7147068, t_R = 0.78·ln 1.5 = 0.3162628, t_L = 4; x = 0, Δt = 4.2852932 ≥ 4
    #   → y = 1; t_on = 5 − 4 = 1 s; C = 2 l.   Cell (600, 500): the hand cycle, C = 2 l.
    c = cand["air_consumption_l"]
    assert c[0][0] == pytest.approx(1.6501529, rel=1e-6)
    assert c[1][0] == pytest.approx(2.0, rel=1e-9) and c[1][1] == pytest.approx(2.0, rel=1e-9)
    assert c[0][1] is None and c[2] == [None, None, None]
    assert cand["ejector_on_time_s"][0][0] == pytest.approx(0.8250764, rel=1e-6)
    assert cand["feasible"] == [[True, False, False], [True, True, False], [False, False, False]]
    # under the required minimum: no air figure, but the on-time is still drawn (Fig. 11 style)
    assert ref["air_consumption_l"][0][0] is None
    assert ref["ejector_on_time_s"][0][0] == pytest.approx(0.8250764, rel=1e-6)
    assert ref["ejector_on_time_s"][0][1] is None
    # best: the candidate at (500, 400); the reference's own best is (600, 500) at 2 l
    best, ref_best = out["best"], out["reference_best"]
    assert (best["configuration"], best["name"], best["target_mbar"], best["minimum_mbar"]) == (0, "4x40", 500.0, 400.0)
    assert best["air_consumption_l"] == pytest.approx(1.6501529, rel=1e-6)
    assert best["energy_wh"] == pytest.approx(0.16501529, rel=1e-6)               # 1.65 l · 0.1 kWh/m³
    assert (ref_best["configuration"], ref_best["target_mbar"], ref_best["minimum_mbar"]) == (-1, 600.0, 500.0)
    # savings: 1 − 1.6501529/2 = 17.49236 %; vs continuous 1 − 1.6501529/(2 l/s · 5 s) = 83.49847 %
    assert out["savings_vs_reference_percent"] == pytest.approx(17.49236, rel=1e-5)
    assert out["savings_vs_continuous_percent"] == pytest.approx(83.49847, rel=1e-6)


def load_mode_grid(client, configurations: list[dict], **extra) -> dict:
    """A grid request in load mode: 10 kg at 10 m/s² (load case I, safety 1: 100 N), Rz 5 µm,
    ejector compact-1.5, Δp 300–800 and Δp_min 200–750 mbar in 50 mbar steps, t_P 10 s."""
    return {"configurations": configurations,
            "load": {"mass_kg": 10.0, "acceleration_m_s2": 0.0, "gravity_m_s2": 10.0, "load_case": "I",
                     "safety_factor": 1.0},
            "roughness_rz_um": 5.0, "ejector_id": ejector_id(client, "compact-1.5"),
            "target_mbar": {"start": 300.0, "stop": 800.0, "step": 50.0},
            "minimum_mbar": {"start": 200.0, "stop": 750.0, "step": 50.0}, "process_time_s": 10.0, **extra}


def test_grid_load_mode_from_tables_and_positions(client):
    # 3 × SAB 50 (8.7 cm³ each) at (±100, 0) and (0, 100), distributor at the origin: each hose
    # 100 + 100 mm · 28.27433 mm² = 5.654867 cm³ → V = 40 + 3·(8.7 + 5.654867) = 83.064600 cm³.
    # Rz 5 µm: 8.0 mbar/s at 85 cm³ → L_sys = 3·8·85/83.0646 = 24.559198 mbar/s.
    # Load 10 kg · 10 m/s² · 1 = 100 N at the origin, which lies on the line of cups 1 and 2:
    # rigid → 50 N, 50 N, 0 N; Δp_req = 50e4/1963.495 = 254.6479 mbar (plane, nGOI 1).
    body = load_mode_grid(client, [{"gripper_id": gripper_id(client, 50), "surface_class": "plane",
                                    "positions_mm": [[100.0, 0.0], [-100.0, 0.0], [0.0, 100.0]]}])
    resp = client.post(f"{URL}/grid", json=body, headers=WRITE)
    assert resp.status_code == 200, resp.text
    out = resp.json()
    cfg = out["configurations"][0]
    assert cfg["cup_count"] == 3 and cfg["distribution"] == "rigid"
    assert cfg["dead_volume_cm3"] == pytest.approx(83.064600, rel=1e-6)
    assert cfg["system_leak_rate_mbar_s"] == pytest.approx(24.559198, rel=1e-6)
    assert cfg["required_minimum_mbar"] == pytest.approx(254.6479, rel=1e-6)
    assert cfg["pushed_cups"] == [] and cfg["unbalanced_moment_nmm"] == pytest.approx(0.0, abs=1e-6)
    assert (cfg["suction_flow_l_min"], cfg["air_consumption_l_min"], cfg["max_vacuum_mbar"]) == (60.0, 90.0, 850.0)
    assert out["reference"] is None and out["savings_vs_reference_percent"] is None
    # every feasible cell has Δp_min ≥ 254.6 → the first minimum column (200, 250) is never feasible
    assert not any(row[0] or row[1] for row in cfg["feasible"])
    best = out["best"]
    assert best["minimum_mbar"] >= 254.6479 and best["target_mbar"] > best["minimum_mbar"]
    # the best cell is the least air among the feasible cells of the returned grid
    values = [v for row in cfg["air_consumption_l"] for v in row if v is not None]
    assert best["air_consumption_l"] == min(values)


def test_grid_configuration_that_tilts_is_infeasible_everywhere(client):
    # Two SAB 50 at (±100, 0), load 100 N at (0, 30) beside their line: 100 N · 30 mm = 3000 N·mm
    # cannot be carried, so no vacuum holds the part; a third cup at (0, 100) carries it.
    two = {"gripper_id": gripper_id(client, 50), "surface_class": "plane", "positions_mm": [[100.0, 0.0], [-100.0, 0.0]]}
    three = dict(two, positions_mm=[[100.0, 0.0], [-100.0, 0.0], [0.0, 100.0]])
    body = load_mode_grid(client, [two, three], center_of_mass_mm=[0.0, 30.0])
    resp = client.post(f"{URL}/grid", json=body, headers=WRITE)
    assert resp.status_code == 200, resp.text
    tilting, holding = resp.json()["configurations"]
    assert tilting["unbalanced_moment_nmm"] == pytest.approx(3000.0, rel=1e-9)
    # force balance alone: 50 N per cup, 50e4 / 1963.495 = 254.6479 mbar
    assert tilting["required_minimum_mbar"] == pytest.approx(254.6479, rel=1e-6)
    assert tilting["best"] is None and not any(any(row) for row in tilting["feasible"])
    below = {r for row in tilting["reason"] for r in row} - {"minimum_not_below_target"}
    assert below == {"below_required_minimum"}
    assert holding["unbalanced_moment_nmm"] == 0.0 and holding["best"] is not None
    assert resp.json()["best"]["configuration"] == 1


@pytest.mark.parametrize("over, field", [
    ({"target_mbar": {"start": 100.0, "stop": 1000.0, "step": 100.0}}, "target_mbar.stop"),   # = ambient
    ({"target_mbar": {"start": 0.0, "stop": 600.0, "step": 100.0}}, "target_mbar.start"),
    ({"minimum_mbar": {"start": 0.0, "stop": 900.0, "step": 0.01}}, "minimum_mbar.step"),        # > 2001 points
    ({"target_mbar": {"start": 1.0, "stop": 900.0, "step": 1.0},
      "minimum_mbar": {"start": 0.0, "stop": 800.0, "step": 1.0}}, "target_mbar"),               # > 100 000 cells
    ({"load": {"mass_kg": 1.0}}, "reference"),                                                   # both modes
    ({"reference_index": 0}, "reference_index"),
    ({"suction_flow_l_min": None}, "suction_flow_l_min"),
    ({"max_vacuum_mbar": 1000.0}, "max_vacuum_mbar"),                                           # = ambient
    ({"reference": {"target_mbar": 1000.0, "configuration": {
        "diameter_mm": 40.0, "cup_count": 2, "dead_volume_cm3": 600.0, "leak_rate_mbar_s": 50.0}}},
     "reference.target_mbar"),
    ({"target_mbar": {"start": 100.0, "stop": 900.0, "step": 1e-310}}, "target_mbar.step"),  # inf points: was a 500
    ({"configurations": [{"name": "4x0.1", "diameter_mm": 0.1, "ngoi": 5e-324, "cup_count": 4,
                          "dead_volume_cm3": 600.0, "leak_rate_mbar_s": 50.0}]}, "configurations.0.ngoi"),
])
def test_grid_422(client, over, field):
    fields = problem_fields(client.post(f"{URL}/grid", json=hand_grid_request(**over), headers=WRITE))
    assert field in fields


def test_grid_cell_limit_names_the_limit(client):
    resp = client.post(f"{URL}/grid", json=hand_grid_request(target_mbar={"start": 1.0, "stop": 900.0, "step": 1.0},
                                                             minimum_mbar={"start": 0.0, "stop": 800.0, "step": 1.0}), headers=WRITE)
    error = resp.json()["errors"][0]
    assert error["limit"] == {"max_cells": 100_000}


def test_grid_configuration_errors_name_the_nested_field(client):
    req = hand_grid_request()
    req["configurations"][0]["ejector_id"] = 999_999
    assert "configurations.0.ejector_id" in problem_fields(client.post(f"{URL}/grid", json=req, headers=WRITE))
    req = hand_grid_request()
    req["configurations"][0]["ngoi"] = [1.0, 1.0]                         # 4 cups
    assert "configurations.0.ngoi" in problem_fields(client.post(f"{URL}/grid", json=req, headers=WRITE))
    req = hand_grid_request()
    req["configurations"][0].update(positions_mm=[[0.0, 0.0]] * 3)        # cup_count 4
    assert "configurations.0.cup_count" in problem_fields(client.post(f"{URL}/grid", json=req, headers=WRITE))
    req = hand_grid_request()
    req["configurations"][0] = {"gripper_id": gripper_id(client, 50), "cup_count": 3, "dead_volume_cm3": 100.0}
    assert "roughness_rz_um" in problem_fields(client.post(f"{URL}/grid", json=req, headers=WRITE))       # no roughness given
    req["roughness_rz_um"] = 30.0
    assert "roughness_rz_um" in problem_fields(client.post(f"{URL}/grid", json=req, headers=WRITE))       # no row covers it
    req["roughness_rz_um"] = 5.0
    req["configurations"][0]["leak_reference_volume_cm3"] = 85.0      # the table row has its own
    assert "configurations.0.leak_reference_volume_cm3" in problem_fields(client.post(f"{URL}/grid", json=req, headers=WRITE))
    req = hand_grid_request()
    del req["configurations"][0]["cup_count"]
    req["configurations"][0]["positions_mm"] = [[0.0, 0.0], [100.0, 0.0], [100.0, 30.0], [0.0, 100.0]]  # d 40: 2 and 3 overlap
    assert "configurations.0.positions_mm.2" in problem_fields(client.post(f"{URL}/grid", json=req, headers=WRITE))


def test_grid_infeasible_everywhere_is_200(client):
    # t_P = 0.1 s: no target is reached in time anywhere
    out = client.post(f"{URL}/grid", json=hand_grid_request(process_time_s=0.1), headers=WRITE).json()
    assert out["best"] is None and out["savings_vs_continuous_percent"] is None
    assert all(not f for row in out["configurations"][0]["feasible"] for f in row)


def test_outputs_are_finite_json(client):
    # the response parses with a strict parser: no NaN/Infinity tokens anywhere
    import json

    for resp in (air(client), client.post(f"{URL}/grid", json=hand_grid_request(), headers=WRITE)):
        assert resp.status_code == 200, resp.text
        json.loads(resp.text, parse_constant=lambda token: pytest.fail(f"non-finite {token} in response"))


def test_operation_ids(client):
    paths = client.get("/openapi.json").json()["paths"]
    assert paths[f"{URL}/air-consumption"]["post"]["operationId"] == "calculate_air_consumption"
    assert paths[f"{URL}/holding-force"]["post"]["operationId"] == "calculate_holding_force"
    assert paths[f"{URL}/grid"]["post"]["operationId"] == "calculate_grid"
    assert "422" in paths[f"{URL}/grid"]["post"]["responses"]


def test_a_copy_of_the_reference_needs_exactly_its_vacuum(client):
    # Δp_req = Δp_ref / k with k = 1 is 600 mbar exactly; the round trip through F_req gave
    # 600.0000000000001, and the copy's own (650, 600) cell was "below_required_minimum".
    same = {"diameter_mm": 30.0, "cup_count": 4, "dead_volume_cm3": 50.0, "leak_rate_mbar_s": 1.0}
    body = hand_grid_request(configurations=[dict(same, name="copy")],
                             reference={"target_mbar": 600.0, "configuration": same},
                             target_mbar={"start": 650.0, "stop": 650.0, "step": 10.0},
                             minimum_mbar={"start": 590.0, "stop": 610.0, "step": 10.0}, max_vacuum_mbar=900.0)
    out = client.post(f"{URL}/grid", json=body, headers=WRITE).json()
    copy = out["configurations"][0]
    assert copy["oversizing_factor"] == 1.0 and copy["required_minimum_mbar"] == 600.0
    assert copy["reason"] == [["below_required_minimum", "ok", "ok"]]
    assert out["reference"]["required_minimum_mbar"] == 600.0


def test_a_reference_that_holds_nothing_is_named(client):
    # A reference of 0.1 nm cups: nGOI·A·Δp_ref underflows to 0 N, and the 422 named
    # configurations.0.required_force_n, a field of another configuration that does not exist.
    # (with the floors on nGOI and Δp_ref the cup's own area underflows first, and is named)
    tiny = {"diameter_mm": 1e-160, "cup_count": 2, "dead_volume_cm3": 600.0, "leak_rate_mbar_s": 50.0}
    body = hand_grid_request(reference={"target_mbar": 500.0, "configuration": tiny})
    fields = problem_fields(client.post(f"{URL}/grid", json=body, headers=WRITE))
    assert fields and all(f.startswith("reference.configuration") for f in fields), fields
    low = hand_grid_request()
    low["reference"]["target_mbar"] = 0.5
    assert problem_fields(client.post(f"{URL}/grid", json=low, headers=WRITE)) == ["reference.target_mbar"]


def test_a_value_failing_a_union_is_one_error_under_its_own_field(client):
    # nGOI may be a number or a list: 2.0 failed both members and came out as two errors,
    # configurations.0.ngoi.constrained-float and configurations.0.ngoi.list[constrained-float].
    body = hand_grid_request()
    body["configurations"][0]["ngoi"] = 2.0
    resp = client.post(f"{URL}/grid", json=body, headers=WRITE)
    errors = [e for e in resp.json()["errors"] if e["field"].startswith("configurations.0.ngoi")]
    assert [(e["field"], e["value"], e["limit"]) for e in errors] == [("configurations.0.ngoi", 2.0, {"le": 1.5})]

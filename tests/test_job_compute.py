"""The dimensioning answer (gripdb.jobs.compute.assemble) on configurations built by hand, so the
holding rules can be checked against numbers worked out here: a layout that tilts holds at no
vacuum, and the robustness of a rigid layout is judged by the rigid Δp_req of each perturbed
layout, not by its summed capacity."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gripdb.calculation import model
from gripdb.jobs import compute

AREA_MM2 = 1000.0
# load case I: F = m (g + a) S = 3 · (9.81 + 5) · 1.5 = 66.645 N
FORCE_N = 66.645
EJECTOR = {"id": 1, "name": "E", "suction_flow_l_min": 60.0, "air_consumption_l_min": 120.0,
           "max_vacuum_mbar": 900.0}


def request(minimum_mbar: float, min_robustness: float = 0.0) -> dict:
    """A load-mode request with one Δp_min; ``min_robustness`` 0 judges the nominal layout alone,
    so the holding rules are checked without the robust requirement unless a test asks for it."""
    return {"min_robustness": min_robustness,
            "load": {"mass_kg": 3.0, "acceleration_m_s2": 5.0, "load_case": "I", "safety_factor": 1.5,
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


# --- the robust requirement (docs/model.md §6.9) ------------------------------------------------

NOMINAL_MBAR = FORCE_N / 3 / AREA_MM2 * 1e4          # 222.15 mbar: three equal shares of 66.645 N
#: a fixed shuffle of 0..19, so no test depends on the samples arriving sorted
ORDER = [7, 13, 2, 19, 0, 11, 5, 16, 9, 3, 18, 1, 14, 6, 10, 17, 4, 12, 8, 15]


def test_the_quantile_is_the_least_vacuum_holding_in_that_share():
    # 20 values 10, 20, …, 200 mbar: at least 95 % (19 of 20) hold at the 19th, 190 mbar;
    # half at the 10th; 51 % needs 11 of 20 (10.2 rounded up); all at the 20th; any share
    # above 0 at least one, the least.
    values = np.array([10.0 * (k + 1) for k in ORDER])
    assert model.quantile_requirement_mbar(values, 0.95) == 190.0
    assert model.quantile_requirement_mbar(values, 0.5) == 100.0
    assert model.quantile_requirement_mbar(values, 0.51) == 110.0
    assert model.quantile_requirement_mbar(values, 1.0) == 200.0
    assert model.quantile_requirement_mbar(values, 0.01) == 10.0
    # q·K in floats is 55.000000000000007: still the 55th of 100, not the 56th
    assert model.quantile_requirement_mbar(np.arange(1.0, 101.0), 0.55) == 55.0
    # two of 20 (those needing 200 and 100 mbar) now hold at no vacuum: 95 % is out of reach,
    # 90 % is the 18th, the largest of 10…190 without 100
    values[[ORDER.index(19), ORDER.index(9)]] = np.inf
    assert model.quantile_requirement_mbar(values, 0.95) == math.inf
    assert model.quantile_requirement_mbar(values, 0.9) == 190.0
    assert model.quantile_requirement_mbar(values, 0.85) == 180.0


def rigid_samples(factors, feasible=None) -> dict:
    """Perturbed layouts of :func:`triangle` whose rigid Δp_req is 222.15 mbar × factor (None:
    the layout tilts)."""
    per_n = [None if f is None else 1e4 / (3 * AREA_MM2) * f for f in factors]
    return {"samples": len(factors), "tolerance_mm": 2.0, "feasible_share": 1.0,
            "sample_feasible": feasible or [True] * len(factors),
            "sample_capacity_mm2": [3 * AREA_MM2] * len(factors), "sample_rigid_mbar_per_n": per_n}


def minima_request(min_robustness: float) -> dict:
    body = request(200.0, min_robustness)
    body["pressure_grid"]["minimum_mbar"] = {"start": 200.0, "stop": 400.0, "step": 10.0}
    return body


def cells_at(entry: dict, minimum_mbar: float) -> tuple[list[bool], list[str]]:
    g = entry["grid"]
    j = g["minimum_mbar"].index(minimum_mbar)
    return [row[j] for row in g["feasible"]], [row[j] for row in g["reason"]]


def test_the_grid_asks_the_min_robustness_quantile_of_the_perturbed_requirements():
    # Twenty perturbed layouts need 222.15 · (1 + k/100) mbar, k = 0…19. At 95 % the requirement
    # is the 19th, k = 18: 222.15 · 1.18 = 262.137 mbar, so Δp_min = 260 fails and 270 holds;
    # the nominal 222.15 is still reported.
    factors = [1 + k / 100 for k in ORDER]
    result = compute.assemble(minima_request(0.95), [EJECTOR], [config(triangle(), rigid_samples(factors))], None,
                              mass_kg=3.0)
    (entry,) = result["configurations"]
    robust = NOMINAL_MBAR * 1.18
    assert entry["required_minimum_mbar"] == pytest.approx(NOMINAL_MBAR, rel=1e-9)
    block = entry["robustness"]
    assert block["min_robustness"] == 0.95
    assert block["required_minimum_mbar_nominal"] == pytest.approx(NOMINAL_MBAR, rel=1e-9)
    assert block["required_minimum_mbar_robust"] == pytest.approx(robust, rel=1e-9)
    assert cells_at(entry, 260.0) == ([False] * 3, ["below_required_minimum"] * 3)
    assert all(cells_at(entry, 270.0)[0])
    for row_feasible, row_minima in zip(entry["grid"]["feasible"], [entry["grid"]["minimum_mbar"]] * 3):
        assert all(m >= robust for m, ok in zip(row_minima, row_feasible) if ok)
    # the share achieved, counted here from the factors at the chosen Δp_min
    best = result["best"]
    expected = sum(NOMINAL_MBAR * f <= best["minimum_mbar"] for f in factors) / 20
    assert best["robustness"]["share"] == expected >= 0.95


def test_min_robustness_0_is_the_nominal_layout_alone():
    factors = [1 + k / 100 for k in ORDER]
    result = compute.assemble(minima_request(0.0), [EJECTOR], [config(triangle(), rigid_samples(factors))], None,
                              mass_kg=3.0)
    (entry,) = result["configurations"]
    assert entry["robustness"]["required_minimum_mbar_robust"] is None
    assert cells_at(entry, 220.0)[1] == ["below_required_minimum"] * 3 and all(cells_at(entry, 230.0)[0])
    # the share is reported all the same: at Δp_min = 230 mbar the layouts with
    # 222.15 · (1 + k/100) ≤ 230, k ≤ 3, hold: 4 of 20
    best = result["best"]
    assert best["minimum_mbar"] == 230.0 and best["robustness"]["share"] == 0.2


def test_the_nominal_layout_is_the_floor():
    # perturbed layouts that all need less (222.15 · (1 − k/100)): their 95 % quantile, the 19th
    # smallest (k = 1, 219.93 mbar), is below the nominal requirement, which stands
    factors = [1 - k / 100 for k in ORDER]
    result = compute.assemble(minima_request(0.95), [EJECTOR], [config(triangle(), rigid_samples(factors))], None,
                              mass_kg=3.0)
    (entry,) = result["configurations"]
    assert entry["robustness"]["required_minimum_mbar_robust"] == pytest.approx(NOMINAL_MBAR * 0.99, rel=1e-9)
    assert cells_at(entry, 220.0)[1] == ["below_required_minimum"] * 3 and all(cells_at(entry, 230.0)[0])


def test_layouts_that_leave_the_part_or_tilt_hold_nowhere():
    # of twenty layouts one leaves the admissible centres and one tilts: 18 of 20 hold somewhere,
    # 90 %, so 95 % is out of reach at any vacuum (the configuration is infeasible, and says why),
    # while 90 % asks the largest of the 18 finite ones, k = 19: 222.15 · 1.19 = 264.3585 mbar
    factors = [1 + k / 100 for k in range(20)]
    factors[7] = None
    feasible = [k != 3 for k in range(20)]
    samples = rigid_samples(factors, feasible)
    result = compute.assemble(minima_request(0.95), [EJECTOR], [config(triangle(), samples)], None, mass_kg=3.0)
    (entry,) = result["configurations"]
    assert result["best"] is None
    assert {r for row in entry["grid"]["reason"] for r in row} == {"below_required_minimum"}
    assert entry["robustness"]["required_minimum_mbar_robust"] is None and entry["robustness"]["share"] is None
    assert "only 90.0 % of the 20 perturbed layouts" in entry["robustness"]["note"]
    assert entry["robustness"]["share_at_any_vacuum"] == 0.9 and entry["robustness"]["feasible_share"] == 0.95
    assert any("candidate 3 × 35.7 mm (90.0 %)" in w and "fewer than the 95 %" in w for w in result["warnings"])
    result = compute.assemble(minima_request(0.9), [EJECTOR], [config(triangle(), samples)], None, mass_kg=3.0)
    (entry,) = result["configurations"]
    assert entry["robustness"]["required_minimum_mbar_robust"] == pytest.approx(NOMINAL_MBAR * 1.19, rel=1e-9)
    assert cells_at(entry, 260.0)[1] == ["below_required_minimum"] * 3 and all(cells_at(entry, 270.0)[0])
    assert result["best"]["robustness"]["share"] == 0.9


def test_the_capacity_rule_takes_the_quantile_of_the_capacity_ratio():
    # sum rule: a perturbed layout with Σ nGOI·A = 3000 mm² · (1 − k/100) needs
    # 222.15 / (1 − k/100) mbar; at 95 %, k = 18: 222.15 / 0.82 = 270.9146 mbar
    capacity = [3 * AREA_MM2 * (1 - k / 100) for k in ORDER]
    samples = rigid_samples([1.0] * 20) | {"sample_capacity_mm2": capacity}
    body = minima_request(0.95)
    body["load"]["distribution"] = "sum"
    (entry,) = compute.assemble(body, [EJECTOR], [config(triangle(), samples)], None, mass_kg=3.0)["configurations"]
    assert entry["robustness"]["holding_rule"] == "capacity"
    assert entry["robustness"]["required_minimum_mbar_robust"] == pytest.approx(NOMINAL_MBAR / 0.82, rel=1e-9)
    assert cells_at(entry, 270.0)[1] == ["below_required_minimum"] * 3 and all(cells_at(entry, 280.0)[0])


def test_unsampled_configurations_say_that_min_robustness_was_not_applied():
    result = compute.assemble(request(500.0, 0.95), [EJECTOR], [config([(-100.0, 0.0), (100.0, 0.0)])], None,
                              mass_kg=3.0)
    assert result["configurations"][0]["robustness"] is None
    assert result["warnings"] == ["candidate 2 × 35.7 mm: not sampled (robustness_samples = 0), so judged by the "
                                  "nominal layout alone; min_robustness = 0.95 is not applied"]


# --- the axes' edges (docs/model.md §5) ---------------------------------------------------------

def edge_result(target_stop_mbar: float, max_vacuum_mbar: float = 900.0, minimum_start_mbar: float = 300.0):
    # two cups through the centre of mass holding 4.4 kg: F = 4.4 · 14.81 · 1.5 = 97.746 N,
    # Δp_req = 97.746 / 2000 mm² · 1e4 = 488.73 mbar, so the threshold is 490 (the minimum
    # axis's top) and the target just above it, 500 mbar
    body = request(300.0)
    body["load"]["mass_kg"] = 4.4
    body["pressure_grid"] = {"target_mbar": {"start": 300.0, "stop": target_stop_mbar, "step": 20.0},
                             "minimum_mbar": {"start": minimum_start_mbar, "stop": 490.0, "step": 10.0}}
    return compute.assemble(body, [EJECTOR | {"max_vacuum_mbar": max_vacuum_mbar}],
                            [config([(-100.0, 0.0), (100.0, 0.0)])], None, mass_kg=4.4)


def test_a_best_cell_on_the_top_of_a_cut_target_axis_is_warned_about():
    cut = edge_result(500.0)
    assert (cut["best"]["target_mbar"], cut["best"]["minimum_mbar"]) == (500.0, 490.0)
    assert cut["best"]["required_minimum_mbar"] == pytest.approx(488.73, rel=1e-9)
    (warning,) = cut["warnings"]
    assert "top of the requested target axis" in warning and "stops at 500 mbar" in warning
    assert "ejector reaches 900 mbar" in warning and "Δp = 500 mbar, Δp_min = 490 mbar" in warning
    # the same cell inside a wider axis, or at the ejector's own maximum: the physics chose it
    assert edge_result(900.0)["warnings"] == [] and edge_result(900.0)["best"]["target_mbar"] == 500.0
    assert edge_result(500.0, max_vacuum_mbar=500.0)["warnings"] == []
    # one step more (520 mbar) would still be within an ejector reaching 520 mbar, not 519
    assert len(edge_result(500.0, max_vacuum_mbar=520.0)["warnings"]) == 1
    assert edge_result(500.0, max_vacuum_mbar=519.0)["warnings"] == []


def test_a_threshold_on_the_bottom_of_the_minimum_axis_above_the_requirement_is_warned_about():
    # 2 kg: F = 2 · 14.81 · 1.5 = 44.43 N, Δp_req = 44.43 / 2000 mm² · 1e4 = 222.15 mbar. Over
    # 5 s with 5 mbar/s of leak the widest hysteresis wins, so a minimum axis from 300 mbar
    # stops the threshold at 300 while 230…290 hold too (and 230 is what the wider axis picks)
    def answer(minimum_start_mbar):
        body = minima_request(0.0)
        body["load"]["mass_kg"] = 2.0
        body["pressure_grid"]["minimum_mbar"] = {"start": minimum_start_mbar, "stop": 400.0, "step": 10.0}
        result = compute.assemble(body, [EJECTOR], [config([(-100.0, 0.0), (100.0, 0.0)])], None, mass_kg=2.0)
        return result["best"], [w for w in result["warnings"] if "minimum axis" in w]

    best, (warning,) = answer(300.0)
    assert best["minimum_mbar"] == 300.0
    assert "bottom of the requested minimum axis" in warning and "starts at 300 mbar" in warning
    assert "Δp_req = 222.1 mbar" in warning
    # from 230 mbar one step lower (220) would no longer hold: the requirement, not the axis, stops it
    best, warnings = answer(230.0)
    assert best["minimum_mbar"] == 230.0 and warnings == []
    assert answer(200.0) == (best, [])


# --- a perturbed cup on the graspable area (docs/model.md §6.9) ---------------------------------

def test_cups_on_the_border_of_their_centres_stay_on_the_part_within_the_tolerance(monkeypatch):
    # The 400 × 300 mm plate (frame origin at its centre), 40 mm cups, margin 5 mm, tolerance
    # zone 2 mm: the GA's centres keep 5 + 20 + 2 = 27 mm from the edges, a perturbed cup's
    # footprint must keep 25 mm. Three cups on the last raster column / row of the GA's centres
    # (towards +x, −x and +y), moved by σ = 2 mm per axis: cup i stays while its error towards its
    # edge e_i rounds to a pixel still ≥ 25 mm inside, e_i < b_i + pitch/2 with b_i the distance
    # to the last such pixel centre, so the share is Π Φ((b_i + pitch/2) / σ), about 0.81; judged
    # by the GA's 27 mm again (b_i = 0) it would be Φ(1/2)³ ≈ 0.33.
    from dataclasses import replace

    from scipy.stats import norm

    from gripdb.core.geometry import analyse_part
    from gripdb.core.geometry.params import GeometryParams
    from tests.meshes import plate

    mesh = plate()
    geometry = analyse_part(np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces),
                            GeometryParams(pitch_mm=2.0, edge_margin_mm=5.0, tolerance_zone_mm=2.0))
    pitch = geometry.pitch_mm
    x0, y0 = geometry.raster.origin_mm
    height, width = geometry.raster.shape
    xs, ys = x0 + pitch * np.arange(width), y0 + pitch * np.arange(height)

    def last(centres, edge_mm, clearance_mm):
        """The pixel centre nearest to the edge that keeps more than the clearance from it."""
        inside = centres[np.abs(edge_mm - centres) > clearance_mm + 1e-6]
        return inside[np.argmin(np.abs(edge_mm - inside))]

    cups, reach = [], []
    for centres, edge, axis in ((xs, 200.0, 0), (xs, -200.0, 0), (ys, 150.0, 1)):
        placed, footprint = last(centres, edge, 27.0), last(centres, edge, 25.0)
        other = (xs if axis else ys)[np.argmin(np.abs(xs if axis else ys))]     # the centre line
        cups.append((placed, other) if axis == 0 else (other, placed))
        reach.append(abs(footprint - placed) + pitch / 2)
    expected = float(np.prod(norm.cdf(np.array(reach) / 2.0)))
    assert 0.75 < expected < 0.9 and all(r == pytest.approx(pitch * 1.5) for r in reach)

    real = compute.place_cups

    def at_the_border(*args, **kwargs):
        result = real(*args, **kwargs)
        return replace(result, cups_xy_mm=np.array(cups), ngoi=np.ones(3), surface_class=np.zeros(3, dtype=np.int8))

    monkeypatch.setattr(compute, "place_cups", at_the_border)
    spec = {"cup_count": 3, "seed": 0, "variants": 1, "leak_scaling": "inverse",
            "gripper": {"id": 1, "diameter_mm": 40.0, "area_mm2": math.pi * 400.0, "internal_volume_cm3": 4.4,
                        "ngoi_by_class": {"plane": 1.0}, "leak_rate_mbar_s": 12.6, "leak_reference_volume_cm3": 85.0},
            "ga": {"population": 8, "generations": 2, "stall_generations": 2, "weights": [1.0, 1.0, 1.0],
                   "clearance_mm": 5.0, "r_max_mm": None},
            "hose": {"inner_diameter_mm": 6.0, "extra_length_mm": 100.0, "distributor_volume_cm3": 40.0,
                     "fitting_volume_cm3": 0.0},
            "robustness_samples": 4000, "placement_tolerance_mm": 2.0}
    samples = compute.place_configuration(geometry, spec)["robustness_samples"]
    # 4000 samples: a standard error of at most 0.008
    assert samples["feasible_share"] == pytest.approx(expected, abs=0.03)
    assert np.mean(samples["sample_feasible"]) == samples["feasible_share"]
    # every layout that stays feasible keeps its full nGOI under each cup (the plate is plane)
    kept = np.array(samples["sample_feasible"])
    assert np.allclose(np.array(samples["sample_capacity_mm2"])[kept], 3 * math.pi * 400.0)


# --- the moment tolerance and an unplaceable reference (issue 16, item 5) -------------------------------

def test_a_moment_below_the_load_tolerance_is_balanced():
    # Two cups at (±100, 2e-7 mm): the centre of mass lies 2e-7 mm off their line, an unbalanced
    # moment of 66.645 N · 2e-7 mm = 1.3e-5 N·mm (the GA's two-cup layouts left such residues and
    # were refused as tilting). Below F·1 µm it is balanced: the layout holds as if on the line,
    # Δp_req = 66.645 N / (2 · 1000 mm²) · 1e4 = 333.225 mbar.
    result = compute.assemble(request(500.0), [EJECTOR], [config([(-100.0, 2e-7), (100.0, 2e-7)])], None,
                              mass_kg=3.0)
    (entry,) = result["configurations"]
    assert entry["unbalanced_moment_nmm"] == 0.0
    assert entry["required_minimum_mbar"] == pytest.approx(333.225, rel=1e-6)
    assert result["best"] is not None and result["warnings"] == []


def test_a_moment_above_the_load_tolerance_still_tilts():
    # 0.01 mm off the line: 66.645 N · 0.01 mm = 0.66645 N·mm, ten times the tolerance F·1 µm
    result = compute.assemble(request(500.0), [EJECTOR], [config([(-100.0, 0.01), (100.0, 0.01)])], None,
                              mass_kg=3.0)
    (entry,) = result["configurations"]
    assert entry["unbalanced_moment_nmm"] == pytest.approx(FORCE_N * 0.01, rel=1e-6)
    assert result["best"] is None


def reference_request(minimum_mbar: float) -> dict:
    """Reference mode: 3 cups at Δp_ref = 600 mbar, the sum rule (the mode's default)."""
    body = request(minimum_mbar)
    body["load"] = None
    body["reference"] = {"cup_count": 3, "diameter_mm": 20.0, "target_mbar": 600.0}
    return body


def unplaced_reference(plane_ngoi=0.9) -> dict:
    # an area of 300 mm² per cup; its GA found no feasible layout on the part
    return {"cup_count": 3, "gripper_id": 9, "diameter_mm": 20.0, "feasible": False,
            "reason": "no feasible layout", "placement": {"cups": []}, "area_mm2": 300.0, "plane_ngoi": plane_ngoi}


def test_an_unplaceable_reference_still_says_what_must_be_held_and_the_candidates_are_ranked():
    # F_req = Δp_ref · n0 · nGOI_plane · A0 = 600 mbar · 3 · 0.9 · 300 mm² · 1e-4 N/(mbar·mm²) = 48.6 N.
    # The candidate (two cups of 1000 mm², nGOI 1, sum rule) then needs
    # Δp_req = 48.6 N / (2 · 1000 mm²) · 1e4 = 243 mbar: held at Δp_min = 250, not at 200.
    result = compute.assemble(reference_request(250.0), [EJECTOR], [config([(-100.0, 0.0), (100.0, 0.0)])],
                              unplaced_reference(), mass_kg=None)
    assert result["mode"] == "reference"
    assert result["required_force_n"] == pytest.approx(48.6, rel=1e-12)
    (entry,) = result["configurations"]
    assert entry["required_minimum_mbar"] == pytest.approx(243.0, rel=1e-12)
    # k = Σ nGOI·A / Σ_ref nGOI·A0 = 2000 / 810
    assert entry["oversizing_factor"] == pytest.approx(2000.0 / 810.0, rel=1e-12)
    assert result["best"] is not None and result["best"]["minimum_mbar"] == 250.0
    assert result["reference"] is None
    assert result["savings"]["vs_reference_percent"] is None
    best = result["best"]
    continuous = 100.0 * (1.0 - best["air_consumption_l"] / best["continuous_air_consumption_l"])
    assert result["savings"]["vs_continuous_percent"] == pytest.approx(continuous, rel=1e-9)
    (ref,) = result["reference_configurations"]
    assert ref["role"] == "reference" and ref["feasible"] is False and ref["reason"] == "no feasible layout"
    (warning,) = [w for w in result["warnings"] if "reference design" in w]
    assert "could not be placed" in warning and "48.6 N" in warning and "continuous suction only" in warning
    held_nowhere = compute.assemble(reference_request(200.0), [EJECTOR], [config([(-100.0, 0.0), (100.0, 0.0)])],
                                    unplaced_reference(), mass_kg=None)
    assert held_nowhere["best"] is None


def test_an_unplaceable_reference_without_a_plane_row_counts_nominal_ngoi_1():
    # 600 · 3 · 1.0 · 300 · 1e-4 = 54 N
    result = compute.assemble(reference_request(300.0), [EJECTOR], [config([(-100.0, 0.0), (100.0, 0.0)])],
                              unplaced_reference(plane_ngoi=None), mass_kg=None)
    assert result["required_force_n"] == pytest.approx(54.0, rel=1e-12)
    assert result["best"] is not None


def test_an_unplaceable_reference_in_load_mode_is_listed_and_warned_about():
    result = compute.assemble(request(500.0), [EJECTOR], [config([(-100.0, 0.0), (100.0, 0.0)])],
                              unplaced_reference(), mass_kg=3.0)
    assert result["required_force_n"] == pytest.approx(FORCE_N)        # the load's, not the reference's
    assert result["best"] is not None and result["savings"]["vs_reference_percent"] is None
    assert [r["feasible"] for r in result["reference_configurations"]] == [False]
    assert any("could not be placed" in w for w in result["warnings"])

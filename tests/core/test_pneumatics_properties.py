"""Properties of the cycle model (hypothesis): finiteness, monotonicity, grid = scalar, best cell."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from gripdb.core import pneumatics as pn

AMBIENT = 1013.25

volumes = st.floats(1.0, 5000.0)                                   # cm³
leaks = st.one_of(st.just(0.0), st.floats(1e-3, 500.0))            # mbar/s
flows = st.floats(1.0, 2000.0)                                     # l/min
consumptions = st.floats(1.0, 2000.0)                              # l/min
process_times = st.floats(0.01, 3600.0)                            # s
targets = st.floats(1.0, AMBIENT - 1.0)                            # mbar
fractions = st.floats(0.0, 0.999)


@st.composite
def operating_points(draw):
    target = draw(targets)
    return dict(dead_volume_cm3=draw(volumes), system_leak_rate_mbar_s=draw(leaks),
                suction_flow_l_min=draw(flows), air_consumption_l_min=draw(consumptions),
                target_mbar=target, minimum_mbar=target * draw(fractions),
                process_time_s=draw(process_times), ambient_mbar=AMBIENT)


def _close(a: float, b: float, rel: float = 1e-9, abs_: float = 1e-12) -> bool:
    return math.isclose(a, b, rel_tol=rel, abs_tol=abs_)


@settings(max_examples=400, deadline=None)
@given(point=operating_points())
def test_results_finite_and_consistent_with_eq6(point):
    r = pn.evaluate_cycle(**point)
    numbers = [v for v in (r.system_leak_rate_mbar_s, r.evacuation_time_s, r.reevacuation_time_s,
                           r.leak_phase_time_s, r.leak_fraction, r.reevacuation_fraction,
                           r.ejector_on_time_s, r.air_consumption_l, r.continuous_air_consumption_l)
               if v is not None]
    assert all(math.isfinite(v) for v in numbers)
    assert r.reason in pn.REASONS and r.feasible == (r.reason == "ok")
    if not r.feasible:
        return
    assert r.full_cycles >= 0 and 0.0 <= r.leak_fraction <= 1.0 and 0.0 <= r.reevacuation_fraction <= 1.0
    assert r.reevacuation_fraction == 0.0 or r.leak_fraction == 1.0           # Eq. 8 xor Eq. 9
    # The ejector runs at least for the evacuation and never longer than the process.
    assert r.evacuation_time_s <= r.ejector_on_time_s <= point["process_time_s"] * (1 + 1e-12)
    assert r.air_consumption_l <= r.continuous_air_consumption_l * (1 + 1e-12)
    if r.leak_phase_time_s is not None:
        # Eq. 6: the phases add up to the process time.
        total = (r.evacuation_time_s + r.leak_phase_time_s * (r.full_cycles + r.leak_fraction)
                 + r.reevacuation_time_s * (r.full_cycles + r.reevacuation_fraction))
        assert _close(total, point["process_time_s"], rel=1e-9)
        # Eq. 10 as written, from the returned x and z: t_on = t_E + (x + z)·t_R (the core forms
        # it as max(x·t_R, hold − (x + 1)·t_L) without z; both must agree to rounding of t_P).
        literal = r.evacuation_time_s + (r.full_cycles + r.reevacuation_fraction) * r.reevacuation_time_s
        assert _close(r.ejector_on_time_s, literal, rel=1e-9, abs_=1e-12 * point["process_time_s"])
    else:
        assert r.ejector_on_time_s == r.evacuation_time_s                      # L = 0: no re-evacuation


@settings(max_examples=400, deadline=None)
@given(point=operating_points(), extra=st.floats(0.0, 1000.0))
def test_consumption_non_decreasing_in_process_time(point, extra):
    short = pn.evaluate_cycle(**point)
    long = pn.evaluate_cycle(**{**point, "process_time_s": point["process_time_s"] + extra})
    assume(short.feasible)
    assert long.feasible
    assert long.air_consumption_l >= short.air_consumption_l * (1 - 1e-12)


@settings(max_examples=400, deadline=None)
@given(point=operating_points(), more_leak=st.floats(0.0, 500.0))
def test_consumption_non_decreasing_in_leak_rate(point, more_leak):
    low = pn.evaluate_cycle(**point)
    high = pn.evaluate_cycle(**{**point, "system_leak_rate_mbar_s": point["system_leak_rate_mbar_s"] + more_leak})
    assume(low.feasible)
    if not high.feasible:
        # more leak can only fail the leak equilibrium (docs/model.md §8.3): the constant model's
        # Δp_reach = p_a − L_sys·τ, τ = k_ev·V/S, falls to the target or below
        tau_s = pn.DEFAULT_EVACUATION_FACTOR * point["dead_volume_cm3"] / 1000.0 / (point["suction_flow_l_min"] / 60.0)
        assert high.reason == "leak_exceeds_suction"
        assert point["target_mbar"] >= AMBIENT - high.system_leak_rate_mbar_s * tau_s * (1 + 1e-12)
        return
    assert high.air_consumption_l >= low.air_consumption_l * (1 - 1e-12)


@st.composite
def grids(draw):
    k = draw(st.integers(1, 4))
    configs = dict(
        dead_volume_cm3=np.array(draw(st.lists(volumes, min_size=k, max_size=k))),
        system_leak_rate_mbar_s=np.array(draw(st.lists(leaks, min_size=k, max_size=k))),
        suction_flow_l_min=np.array(draw(st.lists(flows, min_size=k, max_size=k))),
        air_consumption_l_min=np.array(draw(st.lists(consumptions, min_size=k, max_size=k))),
        process_time_s=np.array(draw(st.lists(process_times, min_size=k, max_size=k))),
        max_vacuum_mbar=np.array(draw(st.lists(st.one_of(st.just(math.inf), targets), min_size=k, max_size=k))),
        required_minimum_mbar=np.array(draw(st.lists(st.floats(0.0, AMBIENT), min_size=k, max_size=k))),
    )
    axis = st.lists(st.floats(0.0, AMBIENT - 1.0), min_size=1, max_size=6, unique=True)
    target = np.array([t for t in draw(axis) if t > 0] or [500.0])
    minimum = np.array(draw(axis))
    return dict(configs, target_mbar=target, minimum_mbar=minimum, ambient_mbar=AMBIENT)


@settings(max_examples=300, deadline=None)
@given(spec=grids(), block=st.sampled_from([1, 7, pn.DEFAULT_BLOCK_CELLS]), workers=st.sampled_from([1, 2]))
def test_grid_cell_equals_scalar_evaluation(spec, block, workers):
    grid = pn.evaluate_grid(**spec, block_cells=block, workers=workers)
    per_config = ("dead_volume_cm3", "system_leak_rate_mbar_s", "suction_flow_l_min", "air_consumption_l_min",
                  "process_time_s", "max_vacuum_mbar", "required_minimum_mbar")
    for c in range(grid.shape[0]):
        for t, target in enumerate(spec["target_mbar"]):
            for m, minimum in enumerate(spec["minimum_mbar"]):
                r = pn.evaluate_cycle(**{name: float(spec[name][c]) for name in per_config},
                                      target_mbar=float(target), minimum_mbar=float(minimum),
                                      ambient_mbar=AMBIENT)
                assert pn.REASONS[grid.reason[c, t, m]] == r.reason
                assert bool(grid.feasible[c, t, m]) == r.feasible
                if r.air_consumption_l is None:
                    assert np.isnan(grid.air_consumption_l[c, t, m])
                    continue
                assert _close(grid.air_consumption_l[c, t, m], r.air_consumption_l)
                assert _close(grid.ejector_on_time_s[c, t, m], r.ejector_on_time_s)
                # x alone may differ by one where (t_P − t_E)/period lands on an integer within
                # rounding (np.log vs math.log); x + y and x + z are continuous there.
                assert _close(grid.full_cycles[c, t, m] + grid.leak_fraction[c, t, m],
                              r.full_cycles + r.leak_fraction, abs_=1e-9)
                assert _close(grid.full_cycles[c, t, m] + grid.reevacuation_fraction[c, t, m],
                              r.full_cycles + r.reevacuation_fraction, abs_=1e-9)
        assert _close(grid.continuous_air_consumption_l[c],
                      spec["air_consumption_l_min"][c] / 60.0 * spec["process_time_s"][c])


@settings(max_examples=300, deadline=None)
@given(spec=grids())
def test_best_cell_is_least_consumption_among_feasible(spec):
    grid = pn.evaluate_grid(**spec)
    best = pn.best_cell(grid)
    feasible_values = [(grid.air_consumption_l[idx], idx) for idx in np.ndindex(grid.shape) if grid.feasible[idx]]
    if not feasible_values:
        assert best is None
        return
    least, first = min(feasible_values, key=lambda pair: pair[0])    # min keeps the first of ties
    assert best.air_consumption_l == least
    assert (best.configuration, best.target_index, best.minimum_index) == tuple(int(i) for i in first)
    assert grid.feasible[best.configuration, best.target_index, best.minimum_index]


# The whole domain the air-consumption endpoint accepts (service/calculation_schemas.py), not only
# the realistic one above: every point is either a finite answer or an InvalidInput naming a field.
@st.composite
def api_domain_points(draw):
    ambient = draw(st.floats(100.0, 2000.0))
    target = draw(st.floats(0.0, ambient, exclude_min=True, exclude_max=True))
    return dict(dead_volume_cm3=draw(st.floats(1e-300, 1e7)), cup_leak=draw(st.floats(0.0, 1e5)),
                reference_volume=draw(st.floats(1e-300, 1e7)), cups=draw(st.integers(1, 1000)),
                scaling=draw(st.sampled_from(["inverse", "linear"])),
                suction_flow_l_min=draw(st.floats(1e-3, 1e5)), air_consumption_l_min=draw(st.floats(1e-3, 1e5)),
                target_mbar=target, minimum_mbar=draw(st.floats(0.0, ambient, exclude_max=True)),
                process_time_s=draw(st.floats(1e-300, 1e7)), ambient_mbar=ambient,
                evacuation_factor=draw(st.floats(1e-300, 10.0)))


@settings(max_examples=600, deadline=None)
@given(point=api_domain_points())
def test_whole_api_domain_is_finite_or_invalid_input(point):
    from gripdb.errors import InvalidInput
    try:
        leak = pn.system_leak_rate_mbar_s(point["cup_leak"], point["dead_volume_cm3"], cup_count=point["cups"],
                                          reference_volume_cm3=point["reference_volume"], scaling=point["scaling"])
        r = pn.evaluate_cycle(dead_volume_cm3=point["dead_volume_cm3"], system_leak_rate_mbar_s=leak,
                              suction_flow_l_min=point["suction_flow_l_min"],
                              air_consumption_l_min=point["air_consumption_l_min"], target_mbar=point["target_mbar"],
                              minimum_mbar=point["minimum_mbar"], process_time_s=point["process_time_s"],
                              ambient_mbar=point["ambient_mbar"], evacuation_factor=point["evacuation_factor"])
    except InvalidInput as exc:
        assert exc.errors and all(e.get("field") for e in exc.errors)
        return
    values = [v for v in (r.system_leak_rate_mbar_s, r.evacuation_time_s, r.reevacuation_time_s, r.leak_phase_time_s,
                          r.leak_fraction, r.reevacuation_fraction, r.ejector_on_time_s, r.air_consumption_l,
                          r.continuous_air_consumption_l) if v is not None]
    assert all(math.isfinite(v) for v in values), r
    assert r.reason in pn.REASONS

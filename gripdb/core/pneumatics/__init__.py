"""Leakage, evacuation and the compressed-air cycle of a vacuum gripping system.

docs/model.md §3–§5, reconstructing paper Eqs. 4–10 (Gabriel et al., Machines 2021, 9(8):149).

Units at the interface (the API's): pressures and pressure differences in mbar (Δp is vacuum below
ambient ``p_a``), dead volume in cm³, flows in l/min (normal litres), leak rates in mbar/s, times in
s, air in normal litres (l). Internally volumes go to litres (``/1000``) and flows to l/s (``/60``)
so that ``V[l] / S[l/s]`` is in seconds.

The cycle (one configuration, one operating point Δp, Δp_min)::

    t_E = k_ev · V · ln(p_a / (p_a − Δp)) / S                   initial evacuation          (4)
    C_E = C_EJ · t_E                                                                         (5)
    t_R = k_ev · V · ln((p_a − Δp_min) / (p_a − Δp)) / S        one re-evacuation
    t_L = (Δp − Δp_min) / L_sys                                 one leakage phase (ejector off)
    t_P = t_E + t_L·(x + y) + t_R·(x + z)                                                    (6)
    Δt  = (t_P − t_E) mod (t_L + t_R),  x = floor((t_P − t_E) / (t_L + t_R))                 (7)
    Δt < t_L :  y = Δt / t_L,  z = 0                                                         (8)
    else     :  y = 1,         z = (Δt − t_L) / t_R                                          (9)
    C   = C_EJ · (t_E + (x + z)·t_R)                                                        (10)
    t_on = C / C_EJ   (ejector operating time)

Edge cases (docs/model.md §4, §8.5), as reason codes rather than exceptions, because they are valid
questions with a "no" answer:

=====  ======================================  ==============================================
code   reason                                  meaning
=====  ======================================  ==============================================
0      ``ok``                                  feasible
1      ``minimum_not_below_target``            Δp_min ≥ Δp (to 1e-6 mbar): no hysteresis, not a
                                               cell of the grid (continuous suction is the
                                               separate baseline)
2      ``above_ejector_max``                   Δp above the ejector's maximum vacuum
3      ``leak_exceeds_suction``                Δp ≥ Δp_reach: the suction never outruns the leak
                                               there (§8.3)
4      ``hysteresis_below_minimum``            Δp − Δp_min < h_min of the controller (§8.4)
5      ``target_not_reached_in_process_time``  t_P ≤ t_E: the target is never reached in time
6      ``switching_too_frequent``              1/(t_L + t_R) > f_max (§8.4)
7      ``below_required_minimum``              Δp_min < Δp_req: the part is not held safely
                                               throughout the leak phase (docs/model.md §5)
=====  ======================================  ==============================================

When several apply, the lowest code > 0 wins (§8.5's order). Codes 1, 2, 3 and 5 leave the cycle
undefined (``None`` in the scalar result, NaN in the grid: :data:`UNDEFINED_CYCLE_REASONS`); under
4, 6 and 7 the cycle is computed (the paper draws such cells, transparent, in its Fig. 11) but the
cell is not feasible. ``L_sys = 0`` is no edge case for feasibility: no re-evacuation, ``C = C_E``
(plus one t_sw), ``x = y = z = 0`` and the leak phase is endless (``leak_phase_time_s`` None in the
scalar result). The ejector curves and valve rules of §8 are in :mod:`gripdb.core.pneumatics.curve`.

Input that is physically impossible (Δp ≥ p_a, negative volume, flow ≤ 0, non-finite numbers...)
raises :class:`gripdb.core.errors.InvalidInput` naming the argument, which uses the API's field names.
"""

from gripdb.core.pneumatics.choice import BestCell, GridChoice, best_cell, choose_best, savings_fraction
from gripdb.core.pneumatics.common import (CM3_PER_L, DEFAULT_AMBIENT_MBAR, DEFAULT_EVACUATION_FACTOR,
                                           DEFAULT_LEAK_REFERENCE_VOLUME_CM3, MIN_LEAK_RATE_MBAR_S,
                                           PRESSURE_RESOLUTION_MBAR, REASONS, S_PER_MIN, UNDEFINED_CYCLE_REASONS,
                                           LeakScaling)
from gripdb.core.pneumatics.curve import (NORMAL_PRESSURE_MBAR, EjectorCurve, constant_curve,
                                          leak_throughput_ncm3_s, reachable_vacuum_mbar, validate_curve)
from gripdb.core.pneumatics.cycle import CycleResult, cycle_point, evaluate_cycle
from gripdb.core.pneumatics.grid import (DEFAULT_BLOCK_CELLS, GRID_BUFFERS, CycleGrid, evaluate_grid,
                                         pressure_axis_mbar, pressure_axis_points)
from gripdb.core.pneumatics.leakage import system_leak_rate_mbar_s

__all__ = ["BestCell", "CM3_PER_L", "CycleGrid", "CycleResult", "DEFAULT_AMBIENT_MBAR", "DEFAULT_BLOCK_CELLS",
           "DEFAULT_EVACUATION_FACTOR", "DEFAULT_LEAK_REFERENCE_VOLUME_CM3", "EjectorCurve", "GRID_BUFFERS",
           "GridChoice", "LeakScaling", "MIN_LEAK_RATE_MBAR_S", "NORMAL_PRESSURE_MBAR", "PRESSURE_RESOLUTION_MBAR",
           "REASONS", "S_PER_MIN", "UNDEFINED_CYCLE_REASONS", "best_cell", "choose_best", "constant_curve",
           "cycle_point", "evaluate_cycle", "evaluate_grid", "leak_throughput_ncm3_s", "pressure_axis_mbar",
           "pressure_axis_points", "reachable_vacuum_mbar", "savings_fraction", "system_leak_rate_mbar_s",
           "validate_curve"]

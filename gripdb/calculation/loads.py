"""What must be held in load mode (docs/model.md §1): one input model and one function, shared by
the calculators and the dimensioning jobs so both read a handling task the same way."""

from __future__ import annotations

from pydantic import Field

from gripdb.core import holding
from gripdb.core.holding import (DEFAULT_ACCELERATION_M_S2, DEFAULT_FRICTION_COEFFICIENT, DEFAULT_SAFETY_FACTOR,
                                 DEFAULT_SAFETY_FALLING_OFF, DEFAULT_SAFETY_SLIDING, STANDARD_GRAVITY_M_S2, LoadCase)
from gripdb.errors import invalid
from gripdb.parameters import MassKg, StrictInput, nullable_enum


class HandlingLoad(StrictInput):
    """A Schmalz load case, or seed 000 Eq. 1 (mass is added by the models that use it).

    With ``load_case``: ``safety_factor`` S and (cases II, III) ``friction_coefficient`` μ.
    Without: ``F = m·|g + a|·(S1·cos β + S2·sin β / μ)`` with ``safety_falling_off`` S1 (1.5),
    ``safety_sliding`` S2 (2.0), ``load_angle_deg`` β (0) and μ.
    """

    acceleration_m_s2: float = Field(DEFAULT_ACCELERATION_M_S2, ge=-1000.0, le=1000.0,
                                     description="along gravity; 25 m/s² = emergency stop (Seegräber)")
    gravity_m_s2: float = Field(STANDARD_GRAVITY_M_S2, gt=0.0, le=100.0)
    load_case: nullable_enum(LoadCase) = None
    safety_factor: float | None = Field(None, ge=1.0, le=100.0, description=f"S of the load cases (default {DEFAULT_SAFETY_FACTOR})")
    # μ ≥ 0.01: below any real cup-on-part friction (lubricated steel ≈ 0.05), and what keeps
    # F = m·g·S/μ and its moments far from overflowing; a safety factor below 1 is none.
    friction_coefficient: float = Field(DEFAULT_FRICTION_COEFFICIENT, ge=0.01, le=5.0, description="μ")
    safety_falling_off: float | None = Field(None, ge=1.0, le=100.0, description=f"S1 of Eq. 1 (default {DEFAULT_SAFETY_FALLING_OFF})")
    safety_sliding: float | None = Field(None, ge=1.0, le=100.0, description=f"S2 of Eq. 1 (default {DEFAULT_SAFETY_SLIDING})")
    load_angle_deg: float | None = Field(None, ge=0.0, le=90.0, description="β of Eq. 1 (default 0)")


def required_force_n(load: HandlingLoad, mass_kg: float) -> tuple[float, float, str]:
    """(F_req N, F_res = m·|g + a| N, which model: ``load_case_I``… or ``equation_1``)."""
    resultant_n = mass_kg * abs(load.gravity_m_s2 + load.acceleration_m_s2)
    if not resultant_n > 0.0:
        raise invalid("acceleration_m_s2", "the acceleration cancels gravity: there is no load to hold",
                       value=load.acceleration_m_s2, problem="g + a = 0")
    if load.load_case is not None:
        for name in ("safety_falling_off", "safety_sliding", "load_angle_deg"):
            if getattr(load, name) is not None:
                raise invalid(name, f"{name} belongs to Eq. 1, not to load_case {load.load_case}")
        force = holding.required_force_load_case_n(
            mass_kg, load_case=load.load_case, acceleration_m_s2=load.acceleration_m_s2,
            safety_factor=DEFAULT_SAFETY_FACTOR if load.safety_factor is None else load.safety_factor,
            friction_coefficient=load.friction_coefficient, gravity_m_s2=load.gravity_m_s2)
        return force, resultant_n, f"load_case_{load.load_case}"
    if load.safety_factor is not None:
        raise invalid("safety_factor", "safety_factor belongs to load_case; Eq. 1 uses safety_falling_off "
                                        "and safety_sliding")
    force = holding.required_force_general_n(
        mass_kg, acceleration_m_s2=load.acceleration_m_s2,
        safety_falling_off=DEFAULT_SAFETY_FALLING_OFF if load.safety_falling_off is None else load.safety_falling_off,
        safety_sliding=DEFAULT_SAFETY_SLIDING if load.safety_sliding is None else load.safety_sliding,
        load_angle_deg=0.0 if load.load_angle_deg is None else load.load_angle_deg,
        friction_coefficient=load.friction_coefficient, gravity_m_s2=load.gravity_m_s2)
    return force, resultant_n, "equation_1"


class CalculatorLoad(HandlingLoad):
    """What must be held (load mode): the part's mass and a handling load."""

    mass_kg: MassKg

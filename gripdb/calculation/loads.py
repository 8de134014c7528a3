"""What must be held in load mode (docs/model.md §1, §11): one input model and the functions that
read it, shared by the calculators and the dimensioning jobs so both read a handling task the same
way."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydantic import Field

from gripdb.core import grip_forces, holding
from gripdb.core.grip_forces import Wrench
from gripdb.core.holding import (DEFAULT_ACCELERATION_M_S2, DEFAULT_FRICTION_COEFFICIENT, DEFAULT_SAFETY_FACTOR,
                                 DEFAULT_SAFETY_FALLING_OFF, DEFAULT_SAFETY_SLIDING, STANDARD_GRAVITY_M_S2, LoadCase)
from gripdb.errors import invalid
from gripdb.parameters import (AccelerationVectorM_S2, FrictionCoefficient, GravityVectorM_S2, LateralAccelerationM_S2, MassKg, SafetyFactor,
                               StrictInput, nullable_enum)

#: The grip frame's gravity for a horizontal gripper above the part (docs/model.md §11).
DEFAULT_GRAVITY_VECTOR_M_S2 = (0.0, 0.0, -STANDARD_GRAVITY_M_S2)
#: The vector form's fields; any of them given selects it (docs/model.md §11).
VECTOR_FIELDS = ("acceleration_vector_m_s2", "gravity_vector_m_s2", "lateral_acceleration_m_s2")


class HandlingLoad(StrictInput):
    """A Schmalz load case, seed 000 Eq. 1, or the load as vectors (mass is added by the models
    that use it).

    With ``load_case``: ``safety_factor`` S and (cases II, III) ``friction_coefficient`` μ.
    Without: ``F = m·|g + a|·(S1·cos β + S2·sin β / μ)`` with ``safety_falling_off`` S1 (1.5),
    ``safety_sliding`` S2 (2.0), ``load_angle_deg`` β (0) and μ.
    As vectors (docs/model.md §11; any of ``acceleration_vector_m_s2``, ``gravity_vector_m_s2``,
    ``lateral_acceleration_m_s2``): F_c = m·(a − g) in the grip frame, ``safety_factor`` S for both
    or S1, S2 (default 1.5, 2.0); with ``lateral_acceleration_m_s2`` the worst of 16 in-plane
    directions of that acceleration added to a.
    """

    acceleration_m_s2: float = Field(DEFAULT_ACCELERATION_M_S2, ge=-1000.0, le=1000.0,
                                     description="along gravity; 25 m/s² = emergency stop (Seegräber)")
    gravity_m_s2: float = Field(STANDARD_GRAVITY_M_S2, gt=0.0, le=100.0)
    load_case: nullable_enum(LoadCase) = None
    safety_factor: SafetyFactor | None = Field(
        None, description=f"S of the load cases (default {DEFAULT_SAFETY_FACTOR}); with the load as vectors S for "
                          "both S1 and S2")
    # a safety factor below 1 is none (μ's floor: gripdb.parameters.FrictionCoefficient)
    friction_coefficient: FrictionCoefficient = DEFAULT_FRICTION_COEFFICIENT
    safety_falling_off: float | None = Field(None, ge=1.0, le=100.0, description=f"S1 of Eq. 1 (default {DEFAULT_SAFETY_FALLING_OFF})")
    safety_sliding: float | None = Field(None, ge=1.0, le=100.0, description=f"S2 of Eq. 1 (default {DEFAULT_SAFETY_SLIDING})")
    load_angle_deg: float | None = Field(None, ge=0.0, le=90.0, description="β of Eq. 1 (default 0)")
    acceleration_vector_m_s2: AccelerationVectorM_S2 | None = Field(
        None, description="the part's acceleration in the grip frame (docs/model.md §11; default [0, 0, 0] "
                          "when another vector field is given)")
    gravity_vector_m_s2: GravityVectorM_S2 | None = Field(
        None, description="gravity in the grip frame (default [0, 0, -9.81]: gripper horizontal above the part)")
    lateral_acceleration_m_s2: LateralAccelerationM_S2 | None = None


def is_vector_form(load: HandlingLoad) -> bool:
    """The load is given as vectors (docs/model.md §11), not as a load case or Eq. 1."""
    return any(getattr(load, name) is not None for name in VECTOR_FIELDS)


@dataclass(frozen=True)
class LoadReading:
    """A handling load read for docs/model.md §11, independent of where the centre of mass is.

    forces_n : (K, 3) what the cups must supply, F_c, N: one load, or K = 16 directions of a lateral
               acceleration; directions_deg : their directions (None: one load, no search)
    safety_falling_off S1, safety_sliding S2, friction_coefficient μ
    required_force_n : the scalar F_req of §1 (load cases, Eq. 1; for vectors its generalisation
                       max_k S1·|F_z| + S2·|F_xy|/μ, Eq. 1 with F_res cos β = F_z, F_res sin β = |F_xy|)
    load_model : load_case_I… | equation_1 | vectors
    """

    forces_n: np.ndarray
    directions_deg: list[float] | None
    safety_falling_off: float
    safety_sliding: float
    friction_coefficient: float
    required_force_n: float
    resultant_force_n: float
    load_model: str

    @property
    def in_plane(self) -> bool:
        """Some load lies in the grip plane: friction must carry it (an LP per layout)."""
        return bool(np.any(self.forces_n[:, :2] != 0.0))

    def wrenches(self, center_of_mass_mm: Sequence[float]) -> list[Wrench]:
        """The loads at the centre of mass c (3,) mm, its z = −h: M_c = c × F_c (§11)."""
        c = np.zeros(3)
        c[: len(center_of_mass_mm)] = center_of_mass_mm
        return [Wrench(f.copy(), np.cross(c, f)) for f in self.forces_n]


def _explicit(load: HandlingLoad, name: str) -> bool:
    """A scalar-form field given a value other than its default. Not "set" (``model_fields_set``):
    a stored request comes back with every default written out."""
    value = getattr(load, name)
    return value is not None and value != type(load).model_fields[name].default


def read_load(load: HandlingLoad, mass_kg: float) -> LoadReading:
    """The load of docs/model.md §11 from any of the three forms.

    Presets (a Decision: the direction the vendors' formulas leave open is the grip frame's x axis,
    a polygon vertex, so the answers are theirs exactly for cups around the centre of mass):
    I g and a along z, F_c = (0, 0, m(g + a)); II g along z, a along x, F_c = (m a, 0, m g);
    III g and a in the plane along y, F_c = (0, m(g + a), 0); S1 = S2 = S.
    Eq. 1: F_c = m|g + a|·(sin β, 0, cos β) with S1, S2. Vectors: F_c = m·(a − g).
    """
    force, resultant, model = required_force_n(load, mass_kg)
    mu = load.friction_coefficient
    directions: list[float] | None = None
    if load.load_case is not None:
        s1 = s2 = DEFAULT_SAFETY_FACTOR if load.safety_factor is None else load.safety_factor
        g, a = load.gravity_m_s2, load.acceleration_m_s2
        forces = np.array([{"I": [0.0, 0.0, mass_kg * (g + a)], "II": [mass_kg * a, 0.0, mass_kg * g],
                            "III": [0.0, mass_kg * (g + a), 0.0]}[load.load_case]])
    elif not is_vector_form(load):
        s1 = DEFAULT_SAFETY_FALLING_OFF if load.safety_falling_off is None else load.safety_falling_off
        s2 = DEFAULT_SAFETY_SLIDING if load.safety_sliding is None else load.safety_sliding
        beta = math.radians(0.0 if load.load_angle_deg is None else load.load_angle_deg)
        forces = np.array([[resultant * math.sin(beta), 0.0, resultant * math.cos(beta)]])
    else:
        s1, s2 = _vector_safeties(load)
        a = np.zeros(3) if load.acceleration_vector_m_s2 is None else np.array(load.acceleration_vector_m_s2, float)
        g = np.array(DEFAULT_GRAVITY_VECTOR_M_S2 if load.gravity_vector_m_s2 is None else load.gravity_vector_m_s2,
                     dtype=float)
        if load.lateral_acceleration_m_s2:
            wrenches = grip_forces.lateral_wrenches(mass_kg, a, g, np.zeros(3), load.lateral_acceleration_m_s2)
            directions = [float(np.degrees(t)) for t in grip_forces.DIRECTIONS_RAD]
        else:
            wrenches = [grip_forces.load_wrench(mass_kg, a, g, np.zeros(3))]
        forces = np.array([w.force_n for w in wrenches])
    return LoadReading(forces, directions, float(s1), float(s2), float(mu), force, resultant, model)


def _vector_safeties(load: HandlingLoad) -> tuple[float, float]:
    if load.safety_factor is not None:
        for name in ("safety_falling_off", "safety_sliding"):
            if getattr(load, name) is not None:
                raise invalid(name, "give safety_factor (S for both) or safety_falling_off + safety_sliding, "
                                    "not both", value=getattr(load, name))
        return load.safety_factor, load.safety_factor
    return (DEFAULT_SAFETY_FALLING_OFF if load.safety_falling_off is None else load.safety_falling_off,
            DEFAULT_SAFETY_SLIDING if load.safety_sliding is None else load.safety_sliding)


def _vector_required_force_n(load: HandlingLoad, mass_kg: float) -> tuple[float, float, str]:
    """F_req and F_res of the vector form (max over the searched directions)."""
    for name in ("load_case", "load_angle_deg", "acceleration_m_s2", "gravity_m_s2"):
        if _explicit(load, name):
            raise invalid(name, f"{name} belongs to the scalar form; with the load as vectors give "
                                "acceleration_vector_m_s2 and gravity_vector_m_s2", value=getattr(load, name))
    s1, s2 = _vector_safeties(load)
    a = np.zeros(3) if load.acceleration_vector_m_s2 is None else np.array(load.acceleration_vector_m_s2, float)
    g = np.array(DEFAULT_GRAVITY_VECTOR_M_S2 if load.gravity_vector_m_s2 is None else load.gravity_vector_m_s2, float)
    if load.lateral_acceleration_m_s2:
        forces = [w.force_n for w in grip_forces.lateral_wrenches(mass_kg, a, g, np.zeros(3),
                                                                  load.lateral_acceleration_m_s2)]
    else:
        forces = [mass_kg * (a - g)]
    resultant = max(float(np.linalg.norm(f)) for f in forces)
    if not resultant > 0.0:
        raise invalid("acceleration_vector_m_s2", "the acceleration equals gravity: there is no load to hold",
                      value=load.acceleration_vector_m_s2, problem="a − g = 0")
    force = max(s1 * abs(float(f[2])) + s2 * float(np.hypot(f[0], f[1])) / load.friction_coefficient
                for f in forces)
    return force, resultant, "vectors"


def required_force_n(load: HandlingLoad, mass_kg: float) -> tuple[float, float, str]:
    """(F_req N, F_res = m·|g + a| N, which model: ``load_case_I``… , ``equation_1`` or ``vectors``)."""
    if is_vector_form(load):
        return _vector_required_force_n(load, mass_kg)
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

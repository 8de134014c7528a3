"""Holding force: what one cup can hold, what the part needs, and how the load is shared.

docs/model.md §1. Units throughout: pressure differences Δp in mbar (vacuum below ambient), areas in
mm², lengths in mm, forces in N, mass in kg, accelerations in m/s², angles in degrees.

``1 mbar = 100 Pa`` and ``1 mm² = 1e-6 m²``, hence ``F[N] = Δp[mbar] · A[mm²] · 1e-4`` and the
inverse ``Δp[mbar] = F[N] · 1e4 / A[mm²]``.

Functions are free functions on arrays (numpy broadcasting) unless a docstring says otherwise.
Physically impossible input raises :class:`gripdb.errors.InvalidInput` naming the argument, so
the service can pass the error straight to the client.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from gripdb.core.errors import InvalidInput

#: Standard gravity used by the vendors' load-case formulas (Schmalz uses 9.81 m/s²).
STANDARD_GRAVITY_M_S2 = 9.81
#: Acceleration to assume when nothing better is known: emergency stop (Seegräber, seed 000 §3.1).
DEFAULT_ACCELERATION_M_S2 = 25.0
#: S of the vendors' load cases and S1, S2 of seed 000 Eq. 1 (S2 > S1: sliding is the worse failure).
DEFAULT_SAFETY_FACTOR = 1.5
DEFAULT_SAFETY_FALLING_OFF = 1.5
DEFAULT_SAFETY_SLIDING = 2.0
#: μ of dry metal, the vendors' default.
DEFAULT_FRICTION_COEFFICIENT = 0.5
#: mbar·mm² → N.
MBAR_MM2_TO_N = 1e-4

LoadCase = Literal["I", "II", "III"]
LOAD_CASES: tuple[str, ...] = ("I", "II", "III")
Distribution = Literal["sum", "rigid"]

# When the rigid layout counts as singular (see rigid_load_distribution_n), both ratios of
# squared lengths: a principal axis of the cup layout is "not carried" when its second moment is
# at most _SINGULAR_RTOL × the largest one (rms width ≤ 1e-6 × rms length: cups on a line), and
# both are when the largest is at most _SINGULAR_RTOL × ΣA·ℓ², ℓ the largest |coordinate| (rms
# spread ≤ 1e-6 ℓ: coincident cups). 1e-12 is ~4500 ulp: well above the rounding an exactly
# collinear or coincident layout shows after eigh (≈ 1e-16 of the largest eigenvalue), far below
# any layout a placement produces on purpose.
_SINGULAR_RTOL = 1e-12
# A cup share more negative than this fraction of the total counts as "pushed".
_PUSHED_RTOL = 1e-9
# An unbalanced moment up to this fraction of F·(1 + ℓ) (ℓ the largest |coordinate|, mm) is
# rounding, not tilt: exactly collinear cups with the load on their line leave ~1e-13 of it.
_UNBALANCED_RTOL = 1e-9
#: A moment up to F·(this length), mm, is balanced, not tilt: the load point that far off the
#: cups' line (1 µm) is below the accuracy of any centre of mass and placement (the raster pitch is
#: ≥ 0.25 mm, the placement tolerance σ 2 mm) and of a cup's lip, which carries it; a GA layout of
#: two cups symmetric about the centre of mass was refused as tilting on 2·10⁻⁵ N·mm.
UNBALANCED_OFFSET_TOLERANCE_MM = 1e-3


# --------------------------------------------------------------------------------------------
# Forces of a cup
# --------------------------------------------------------------------------------------------

def cup_area_mm2(diameter_mm: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Nominal suction area ``A = π d² / 4`` of a round cup.

    diameter_mm : float or (...) array, mm  ->  same shape, mm².
    """
    d = np.asarray(diameter_mm, dtype=np.float64)
    area: npt.NDArray[np.float64] = np.pi * d * d / 4.0
    return area


def theoretical_force_n(vacuum_mbar: npt.ArrayLike, area_mm2: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Theoretical holding force ``F_th = Δp · A`` (docs/model.md §1), in N.

    vacuum_mbar : float or array, mbar;  area_mm2 : float or array, mm²  (broadcast together).
    Check: 600 mbar on d = 60 mm (2827.4 mm²) gives 169.6 N.
    """
    force: npt.NDArray[np.float64] = (np.asarray(vacuum_mbar, dtype=np.float64)
                                      * np.asarray(area_mm2, dtype=np.float64) * MBAR_MM2_TO_N)
    return force


def achievable_force_n(vacuum_mbar: npt.ArrayLike, area_mm2: npt.ArrayLike, ngoi: npt.ArrayLike
                       ) -> npt.NDArray[np.float64]:
    """Achievable force on the real object ``F = nGOI · Δp · A`` (docs/model.md §1), in N.

    ngoi : dimensionless gripper-object interaction factor (1 = manufacturer's value).
    All arguments broadcast together.
    """
    return np.asarray(ngoi, dtype=float) * theoretical_force_n(vacuum_mbar, area_mm2)


# --------------------------------------------------------------------------------------------
# Required force, load mode
# --------------------------------------------------------------------------------------------

def _require_positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    value = float(value)
    if not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
        raise InvalidInput(
            f"{name} must be {'non-negative' if allow_zero else 'positive'} and finite",
            errors=[{"field": name, "value": value, "limit": {"ge" if allow_zero else "gt": 0}}],
        )
    return value


def required_force_load_case_n(mass_kg: float, *, load_case: LoadCase,
                               acceleration_m_s2: float = DEFAULT_ACCELERATION_M_S2,
                               safety_factor: float = DEFAULT_SAFETY_FACTOR,
                               friction_coefficient: float = DEFAULT_FRICTION_COEFFICIENT,
                               gravity_m_s2: float = STANDARD_GRAVITY_M_S2) -> float:
    """Required holding force from the vendors' (Schmalz) load cases, in N.

    - ``"I"``   cup horizontal, load vertical:   ``F = m·(g + a)·S``
    - ``"II"``  cup horizontal, load horizontal: ``F = m·(g + a/μ)·S``
    - ``"III"`` cup vertical, load vertical:     ``F = (m/μ)·(g + a)·S``

    ``friction_coefficient`` μ is used by cases II and III only (0.5 dry metal, 0.1–0.3 oiled,
    0.6 rough). ``safety_factor`` S ≥ 1.5 for smooth dense parts, ≥ 2 for rough, oily or
    critical ones; values below 1 are rejected (they would under-dimension by design).
    Check: 61.33 kg, a = 5 m/s², S = 1.5, case I → 61.33·14.81·1.5 = 1362.4 N (Schmalz: 1363 N).
    """
    m = _require_positive("mass_kg", mass_kg)
    a = _require_positive("acceleration_m_s2", acceleration_m_s2, allow_zero=True)
    g = _require_positive("gravity_m_s2", gravity_m_s2)
    s = _require_positive("safety_factor", safety_factor)
    if s < 1.0:
        raise InvalidInput("safety_factor below 1 under-dimensions the gripper",
                           errors=[{"field": "safety_factor", "value": s, "limit": {"ge": 1}}])
    if load_case == "I":
        return m * (g + a) * s
    mu = _require_positive("friction_coefficient", friction_coefficient)
    if load_case == "II":
        return m * (g + a / mu) * s
    if load_case == "III":
        return (m / mu) * (g + a) * s
    raise InvalidInput(f"unknown load case {load_case!r}",
                       errors=[{"field": "load_case", "value": load_case,
                                "problem": f"one of {', '.join(LOAD_CASES)}"}])


def required_force_general_n(mass_kg: float, *, acceleration_m_s2: float = DEFAULT_ACCELERATION_M_S2,
                             safety_falling_off: float = DEFAULT_SAFETY_FALLING_OFF,
                             safety_sliding: float = DEFAULT_SAFETY_SLIDING, load_angle_deg: float = 0.0,
                             friction_coefficient: float = DEFAULT_FRICTION_COEFFICIENT,
                             gravity_m_s2: float = STANDARD_GRAVITY_M_S2) -> float:
    """Required holding force after Monkman (seed 000 Eq. 1), in N.

    ``F_req = F_res · (S1·cos β + S2·sin β / μ)``, ``F_res = m·|g + a|`` with the acceleration
    taken along gravity (the worst case the scalar form can express). β = ``load_angle_deg`` is
    the angle between the resultant load and the cup normal (0° = pure pull-off, 90° = pure
    shear), S1 = ``safety_falling_off``, S2 = ``safety_sliding`` (S2 > S1 in the source; not
    enforced, a caller may have reasons), μ = ``friction_coefficient``. seed 000 writes the left
    side as ``Δp·A·η``; here the efficiency η is carried per cup by nGOI instead.
    """
    m = _require_positive("mass_kg", mass_kg)
    a = float(acceleration_m_s2)
    if not math.isfinite(a):
        raise InvalidInput("acceleration_m_s2 must be finite",
                           errors=[{"field": "acceleration_m_s2", "value": a, "problem": "not finite"}])
    g = _require_positive("gravity_m_s2", gravity_m_s2)
    s1 = _require_positive("safety_falling_off", safety_falling_off)
    s2 = _require_positive("safety_sliding", safety_sliding)
    mu = _require_positive("friction_coefficient", friction_coefficient)
    beta = float(load_angle_deg)
    if not (math.isfinite(beta) and 0.0 <= beta <= 90.0):
        raise InvalidInput("load_angle_deg must lie in [0, 90] degrees",
                           errors=[{"field": "load_angle_deg", "value": beta, "limit": {"ge": 0, "le": 90}}])
    beta_rad = math.radians(beta)
    resultant_n = m * abs(g + a)
    return resultant_n * (s1 * math.cos(beta_rad) + s2 * math.sin(beta_rad) / mu)


# --------------------------------------------------------------------------------------------
# Reference mode
# --------------------------------------------------------------------------------------------

def reference_required_force_n(reference_vacuum_mbar: float, reference_ngoi: npt.ArrayLike,
                               reference_area_mm2: npt.ArrayLike) -> float:
    """Force the reference configuration holds at Δp_ref: ``F_req = Δp_ref · Σ_ref nGOI·A0`` (N).

    reference_ngoi, reference_area_mm2 : (n0,) arrays or scalars broadcast to the reference cups.
    """
    capacity = np.sum(np.asarray(reference_ngoi, float) * np.asarray(reference_area_mm2, float))
    return float(reference_vacuum_mbar) * float(capacity) * MBAR_MM2_TO_N


def oversizing_factor(ngoi: npt.ArrayLike, area_mm2: npt.ArrayLike, reference_ngoi: npt.ArrayLike,
                      reference_area_mm2: npt.ArrayLike) -> float:
    """Oversizing factor ``k = Σ nGOI_i·A_i / Σ_ref nGOI·A0`` (docs/model.md §1, a Decision).

    ngoi, area_mm2 : (n,) per cup of the configuration (or scalars, broadcast);
    reference_ngoi, reference_area_mm2 : (n0,) per cup of the reference (or scalars).
    Doubling the cup count at equal nGOI and area gives k = 2, as the paper says.
    """
    capacity = float(np.sum(np.asarray(ngoi, float) * np.asarray(area_mm2, float)))
    reference = float(np.sum(np.asarray(reference_ngoi, float) * np.asarray(reference_area_mm2, float)))
    if not (math.isfinite(reference) and reference > 0):
        raise InvalidInput("the reference configuration holds nothing (Σ nGOI·A ≤ 0)",
                           errors=[{"field": "reference", "value": reference, "limit": {"gt": 0}}])
    return capacity / reference


def reference_required_vacuum_mbar(reference_vacuum_mbar: npt.ArrayLike, oversizing: npt.ArrayLike
                                   ) -> npt.NDArray[np.float64]:
    """Lowest admissible vacuum in reference mode: ``Δp_req = Δp_ref / k`` (mbar).

    Broadcasts over arrays of oversizing factors (one per configuration).
    """
    k = np.asarray(oversizing, dtype=float)
    with np.errstate(divide="ignore"):
        return np.where(k > 0, np.asarray(reference_vacuum_mbar, float) / np.where(k > 0, k, 1.0), np.inf)


# --------------------------------------------------------------------------------------------
# Load distribution and the required vacuum
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class LoadShare:
    """How the required force is shared among the cups and which vacuum that needs.

    cup_forces_n : (n,) float           normal load on each cup, N (sum = required force)
    cup_required_vacuum_mbar : (n,)     vacuum at which cup i just holds its share, mbar
                                        (negative where the cup is pushed, see ``pushed``)
    required_vacuum_mbar : float        ``Δp_req = max_i`` of the above, mbar
    governing_cup : int                 index of the cup that sets Δp_req
    pushed : (n,) bool                  cups whose share is negative: the rigid body presses them
                                        onto the part instead of pulling; they hold nothing and
                                        the configuration relies on the others (reported, not an error)
    unbalanced_moment_nmm : float       magnitude of the part of the load moment the cups cannot
                                        carry by normal forces (collinear or single cups with the
                                        load point off their line), N·mm; 0 for a well-posed layout
    distribution : "sum" | "rigid"
    """

    cup_forces_n: np.ndarray
    cup_required_vacuum_mbar: np.ndarray
    required_vacuum_mbar: float
    governing_cup: int
    pushed: np.ndarray
    unbalanced_moment_nmm: float
    distribution: str

    @property
    def tilts(self) -> bool:
        """The layout cannot carry the load's moment: the part is not held at any vacuum."""
        return self.unbalanced_moment_nmm > 0.0


def _cup_arrays(area_mm2: npt.ArrayLike, ngoi: npt.ArrayLike, n: int | None = None
                ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    area = np.atleast_1d(np.asarray(area_mm2, dtype=float))
    g = np.atleast_1d(np.asarray(ngoi, dtype=float))
    if n is None:
        n = max(area.size, g.size)
    try:
        area = np.broadcast_to(area, (n,)).astype(float)
        g = np.broadcast_to(g, (n,)).astype(float)
    except ValueError:
        raise InvalidInput("per-cup arrays disagree in length",
                           errors=[{"field": "cups", "value": [int(area.size), int(g.size)],
                                    "problem": "area and nGOI need one value per cup"}]) from None
    if n == 0:
        raise InvalidInput("a configuration needs at least one cup",
                           errors=[{"field": "cups", "value": 0, "limit": {"ge": 1}}])
    if not np.all(np.isfinite(area)) or np.any(area <= 0):
        raise InvalidInput("cup areas must be positive and finite",
                           errors=[{"field": "area_mm2", "value": area.tolist(), "limit": {"gt": 0}}])
    if not np.all(np.isfinite(g)) or np.any(g <= 0):
        # A cup with nGOI 0 holds nothing on this surface: the configuration is ungraspable there.
        raise InvalidInput("nGOI must be positive and finite for every cup (0 = not graspable)",
                           errors=[{"field": "ngoi", "value": g.tolist(), "limit": {"gt": 0}}])
    if np.any(g * area <= 0):
        # each positive, the product underflowed (nGOI 5e-324 on a 0.1 mm cup): it divides F_req
        cup = int(np.flatnonzero(g * area <= 0)[0])
        raise InvalidInput(f"nGOI·area of cup {cup} is too small to hold anything (it underflows to 0 mm²)",
                           errors=[{"field": "ngoi", "cup_index": cup, "value": float(g[cup]),
                                    "problem": "nGOI·area underflows; nGOI this small holds nothing"}])
    return area, g


def rigid_load_distribution_n(required_force_n: float, area_mm2: npt.ArrayLike, positions_mm: npt.ArrayLike,
                              load_point_mm: npt.ArrayLike = (0.0, 0.0)) -> tuple[npt.NDArray[np.float64], float]:
    """Normal load per cup for a rigid gripper body on cups of stiffness ∝ area (docs/model.md §1).

    ``F_i = A_i·(α + β·(p_i − p̄))`` with ``p̄ = Σ A_i p_i / Σ A_i`` the area centroid of the cups.
    In that frame the force balance decouples from the moments:

    - force:   ``Σ F_i = F``                          →  ``α = F / Σ A_i``
    - moments about the load point ``c``: ``Σ F_i (p_i − c) = 0``  →  ``J β = F (c − p̄)``,
      with ``J = Σ A_i (p_i − p̄)(p_i − p̄)ᵀ`` the 2×2 area second moment of the cup layout.

    (Equivalent to the ``α + β_x x_i + β_y y_i`` form of docs/model.md with the origin moved.)
    **Singular layouts**, by a criterion on the layout alone (scale-, rotation- and, for rank 1,
    translation-free): with ``λ_1 ≥ λ_2`` the eigenvalues of J, an axis is not carried when
    ``λ_2 ≤ 10⁻¹² λ_1`` (rms width of the layout across its long axis ≤ 10⁻⁶ of its rms length:
    cups on a line, rank 1), and none is when ``λ_1 ≤ 10⁻¹² ΣA·ℓ²``, ℓ the largest |coordinate|
    (spread ≤ 10⁻⁶ of the coordinates' size: one cup or coincident cups, rank 0). Any other layout
    is solved exactly, however thin: three cups 1 µm off a line are three points that fix the
    plane, and force and both moments balance to rounding (the shares may be large and of both
    signs; the caller sees them as pushed cups). Singular layouts are solved
    with the pseudo-inverse ``β = J⁺ F (c − p̄)``: the force balance still holds exactly, the moment
    component the layout can carry is balanced, and the component about an axis the cups cannot
    react (the load point off the line of collinear cups, or off a single cup) is returned as
    ``unbalanced_moment_nmm`` instead of being silently spread. A non-zero value means the part
    would tilt on the cups' lips: no vacuum holds it (``LoadShare.tilts``). A residue up to
    ``F·(1 µm + 10⁻⁹ (1 + ℓ))`` — the load point within 1 µm of the cups' line
    (:data:`UNBALANCED_OFFSET_TOLERANCE_MM`), or rounding — is balanced: returned as exactly 0.

    required_force_n : float, N
    area_mm2 : (n,) mm² (or scalar, broadcast)
    positions_mm : (n, 2) or (n, 3) cup centres, mm; only x, y (the grip plane) are used
    load_point_mm : (2,) or (3,) the centre of mass projected into the grip plane, mm
    Returns ``(cup_forces_n (n,), unbalanced_moment_nmm)``.
    """
    positions = np.asarray(positions_mm, dtype=float)
    if positions.ndim != 2 or positions.shape[1] not in (2, 3) or positions.shape[0] == 0:
        raise InvalidInput("cup positions must be an (n, 2) or (n, 3) array with n ≥ 1",
                           errors=[{"field": "positions_mm", "value": list(positions.shape),
                                    "problem": "shape (n, 2) or (n, 3)"}])
    if not np.all(np.isfinite(positions)):
        raise InvalidInput("cup positions must be finite",
                           errors=[{"field": "positions_mm", "problem": "not finite"}])
    force = _require_positive("required_force_n", required_force_n)
    area, _ = _cup_arrays(area_mm2, 1.0, positions.shape[0])
    load_point = np.asarray(load_point_mm, dtype=float).reshape(-1)[:2]
    if load_point.shape != (2,) or not np.all(np.isfinite(load_point)):
        raise InvalidInput("the load point must be a finite (x, y) or (x, y, z)",
                           errors=[{"field": "center_of_mass_mm", "problem": "finite 2 or 3 vector"}])
    forces, unbalanced = _rigid_forces(force, area, positions[None, :, :2], load_point)
    return forces[0], float(unbalanced[0])


def _rigid_forces(force: float | np.ndarray, area: np.ndarray, xy: np.ndarray, load_point: np.ndarray | None,
                  first_moment: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """:func:`rigid_load_distribution_n` for S layouts of the same cups at once (no validation).

    force : N; area : (n,) mm²; xy : (S, n, 2) mm; load_point : (2,) mm.
    Or, for a load that is not one force at a point (docs/model.md §11: the normal force S1·F_z
    and the tilting moments, F_z possibly 0 or negative), ``first_moment`` (2,) N·mm, the
    ``Σ F_i·(x_i, y_i)`` the shares must have (= S1·(−M_y, M_x)), with ``load_point`` None;
    then ``force`` may be (S,) and ``first_moment`` (S, 2), one load per layout.
    Returns ``(forces (S, n) N, unbalanced (S,) N·mm)``; an unbalanced moment within the tolerance
    (≤ |F|·(10⁻³ mm + 10⁻⁹ (1 + ℓ)), with a first moment + 10⁻⁹ |first moment|) is returned as 0,
    so "> 0" means the part tilts.
    """
    total_area = float(area.sum())
    centroid = np.einsum("n,snk->sk", area, xy) / total_area          # (S, 2)
    u = xy - centroid[:, None, :]                         # (S, n, 2) offsets from the area centroid
    second_moment = np.einsum("n,sni,snj->sij", area, u, u)           # (S, 2, 2)
    if first_moment is None:
        assert load_point is not None
        moment_needed = force * (load_point[None, :] - centroid)      # (S, 2) the right side J β must match
    else:
        first_moment = np.broadcast_to(np.asarray(first_moment, dtype=float), centroid.shape)
        moment_needed = first_moment - np.broadcast_to(np.asarray(force, dtype=float), centroid.shape[:1])[:, None] * centroid

    # Principal axes of each layout; the rank decision on the eigenvalues (criterion above).
    eigval, eigvec = np.linalg.eigh(second_moment)        # ascending: eigval[:, 1] is the long axis
    length_sq = (xy * xy).sum(axis=-1).max(axis=-1)       # (S,)
    spread = eigval[:, 1] > _SINGULAR_RTOL * total_area * length_sq
    carried = spread[:, None] & (eigval > _SINGULAR_RTOL * eigval[:, 1:])   # (S, 2) axes the layout can react
    w = np.einsum("sni,sij->snj", u, eigvec)              # (S, n, 2) offsets in the principal frame
    load_w = np.einsum("si,sij->sj", moment_needed, eigvec)           # (S, 2) F·(c − p̄), principal frame
    # Moment about the axes the layout cannot react: its size in N·mm (hypot: no overflow).
    off_axis = np.where(carried, 0.0, load_w)
    unbalanced = np.hypot(off_axis[:, 0], off_axis[:, 1])
    tolerance = np.abs(force) * (UNBALANCED_OFFSET_TOLERANCE_MM + _UNBALANCED_RTOL * (1.0 + np.sqrt(length_sq)))
    if first_moment is not None:
        tolerance = tolerance + _UNBALANCED_RTOL * np.hypot(first_moment[..., 0], first_moment[..., 1])
    unbalanced = np.where(unbalanced > tolerance, unbalanced, 0.0)

    # Solve [Σf = F, Σ f·w = F·(c − p̄)] (force, and moments about the centroid) for the
    # coefficients (α, b) of f_i = A_i (α + w_i·b), b only on the carried axes: a column of an
    # axis not carried is zero and its equation b = 0 (a 1 on the diagonal), which is the reduced
    # system padded to 3 × 3 so all layouts solve at once. In the principal frame the system is
    # nearly diagonal, but its small eigenvalue carries a relative error of ~eps·λ_1/λ_2 from eigh
    # (4·10⁻⁶ for a layout 10⁻⁵ wide), so two steps of iterative refinement with the balances
    # recomputed from the forces bring them to rounding.
    s_count, n = xy.shape[0], xy.shape[1]
    basis = np.concatenate([np.ones((s_count, n, 1)), np.where(carried[:, None, :], w, 0.0)], axis=-1)  # (S, n, 3)
    system = np.einsum("n,sni,snj->sij", area, basis, basis)          # Σ A φφᵀ, (S, 3, 3)
    system[:, 1, 1] += ~carried[:, 0]
    system[:, 2, 2] += ~carried[:, 1]
    totals = np.broadcast_to(np.asarray(force, dtype=float), (s_count,))[:, None]
    rhs = np.concatenate([totals, np.where(carried, load_w, 0.0)], axis=-1)  # (S, 3)
    coef = np.linalg.solve(system, rhs[..., None])[..., 0]
    for _ in range(2):                                              # refinement: residual from f
        forces = area * np.einsum("sni,si->sn", basis, coef)
        residual = rhs - np.einsum("sni,sn->si", basis, forces)
        coef = coef + np.linalg.solve(system, residual[..., None])[..., 0]
    return area * np.einsum("sni,si->sn", basis, coef), unbalanced


def load_share(required_force_n: float, area_mm2: npt.ArrayLike, ngoi: npt.ArrayLike, *,
               distribution: Distribution = "rigid", positions_mm: npt.ArrayLike | None = None,
               load_point_mm: npt.ArrayLike = (0.0, 0.0)) -> LoadShare:
    """Share ``required_force_n`` among the cups and derive the required vacuum Δp_req (docs/model.md §1).

    - ``"sum"``: every cup at the same vacuum, ``Δp_req = F_req / Σ nGOI_i·A_i`` (paper's rule);
      cup i then carries ``F_req · nGOI_i A_i / Σ nGOI·A``.
    - ``"rigid"``: :func:`rigid_load_distribution_n`, then ``Δp_req = max_i F_i / (nGOI_i·A_i)``
      (every cup must hold its own share: ``F_i ≤ nGOI_i·Δp·A_i``). Needs ``positions_mm``.
      With the load at the centroid of identical cups it reduces to the sum rule.

    required_force_n : float, N (> 0)
    area_mm2, ngoi : (n,) per cup, or scalars broadcast to the n cups of ``positions_mm``
    positions_mm : (n, 2) or (n, 3), mm — required for ``"rigid"``
    load_point_mm : (2,) or (3,) centre of mass projected into the grip plane, mm (default origin:
                    the PCA frame's origin is the centre of mass)
    """
    force = _require_positive("required_force_n", required_force_n)
    n = None if positions_mm is None else int(np.shape(positions_mm)[0])
    area, g = _cup_arrays(area_mm2, ngoi, n)
    capacity = g * area                                        # (n,) mm², nGOI-weighted area

    if distribution == "sum":
        vacuum = force / float(capacity.sum()) / MBAR_MM2_TO_N
        forces = force * capacity / capacity.sum()
        per_cup = np.full(area.shape, vacuum)
        return LoadShare(forces, per_cup, float(vacuum), 0, np.zeros(area.shape, bool), 0.0, "sum")
    if distribution != "rigid":
        raise InvalidInput(f"unknown distribution {distribution!r}",
                           errors=[{"field": "distribution", "value": distribution,
                                    "problem": "one of sum, rigid"}])
    if positions_mm is None:
        raise InvalidInput("the rigid load distribution needs the cup positions",
                           errors=[{"field": "positions_mm", "problem": "required for distribution 'rigid'"}])
    forces, unbalanced = rigid_load_distribution_n(force, area, positions_mm, load_point_mm)
    per_cup = forces / capacity / MBAR_MM2_TO_N
    governing = int(np.argmax(per_cup))
    # "Pushed" with a relative tolerance: a cup whose ideal share is exactly zero (the load point
    # on the far edge of the layout) must not be flagged because of a rounding error.
    pushed = forces < -_PUSHED_RTOL * force
    return LoadShare(forces, per_cup, float(per_cup[governing]), governing, pushed, unbalanced, "rigid")


def rigid_required_vacuum_mbar(required_force_n: float, area_mm2: npt.ArrayLike, ngoi: npt.ArrayLike,
                               positions_mm: npt.ArrayLike, load_point_mm: npt.ArrayLike = (0.0, 0.0)
                               ) -> npt.NDArray[np.float64]:
    """Δp_req of the rigid distribution for S layouts of the same n cups at once (e.g. the
    perturbed placements of docs/model.md §6.9): ``max_i F_i / (nGOI_i·A_i)`` per layout, as
    :func:`load_share` with ``"rigid"``, and ``inf`` where the layout tilts (cannot carry the
    load's moment, so no vacuum holds the part).

    required_force_n : float, N (> 0); area_mm2 : scalar or (n,) mm²
    ngoi : (S, n) or (n,) nGOI per cup of each layout (≥ 0; 0 where a perturbed cup left the
           graspable surface: that cup holds nothing, so a layout that loads it is not held, inf)
    positions_mm : (S, n, 2) mm; load_point_mm : (2,) mm
    Returns (S,) mbar.
    """
    force = _require_positive("required_force_n", required_force_n)
    xy = np.asarray(positions_mm, dtype=float)
    if xy.ndim != 3 or xy.shape[1] == 0 or xy.shape[2] != 2 or not np.all(np.isfinite(xy)):
        raise InvalidInput("layouts must be a finite (S, n, 2) array with n ≥ 1",
                           errors=[{"field": "positions_mm", "value": list(xy.shape), "problem": "finite (S, n, 2)"}])
    area, _ = _cup_arrays(area_mm2, 1.0, xy.shape[1])
    g = np.broadcast_to(np.asarray(ngoi, dtype=float), xy.shape[:2])
    if not np.all(np.isfinite(g)) or np.any(g < 0):
        raise InvalidInput("nGOI must be finite and ≥ 0 for every cup",
                           errors=[{"field": "ngoi", "limit": {"ge": 0}}])
    forces, unbalanced = _rigid_forces(force, area, xy, np.asarray(load_point_mm, dtype=float)[:2])
    with np.errstate(divide="ignore", invalid="ignore"):
        per_cup = np.where(g > 0, forces / (g * area), np.where(forces > 0, np.inf, -np.inf))
    vacuum = per_cup.max(axis=-1) / MBAR_MM2_TO_N
    return np.where(unbalanced > 0.0, np.inf, vacuum)

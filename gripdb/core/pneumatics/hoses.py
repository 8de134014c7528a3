"""Hoses that throttle: one hose's flow (docs/model.md §9.1) and the ejector seen through them (§9.2).

Units at the interface (the API's): absolute pressures p and pressure differences Δp in mbar, hose
inner diameters and lengths in mm, flows in Nl/min, leak throughputs in Ncm³/s. Internally SI:
pressures in Pa (``× 100``), normal flows in m³/s (``/ 60000``), so that §9.1 holds as written.

**One hose (§9.1).** Isothermal, quasi-steady, Darcy–Weisbach without the acceleration term::

    p_up² − p_dn² = f(Re)·(ℓ/d)·ρ_n·p_n·(Q/A)²,   A = π d²/4,   Re = ρ_n·Q·d/(A·μ) = c·Q

Re does not depend on the pressure (the mass flow ρ_n·Q is the same at every cross-section), so the
right side is a function of Q alone and X = p_up² − p_dn² (Pa²) fixes Q. With the two laws of
f = max(64/Re, 0.3164·Re^(−1/4)):

- laminar, f = 64/(c·Q): X = 64·(ℓ/d)·ρ_n·p_n·Q/(c·A²) = 256·μ·ℓ·p_n·Q/(π·d⁴), linear in Q, so
  ``Q_lam = α·X``, α = π·d⁴/(256·μ·ℓ·p_n) (the compressible Hagen–Poiseuille law);
- Blasius, f = 0.3164·(c·Q)^(−1/4): X = 0.3164·c^(−1/4)·(ℓ/d)·ρ_n·p_n·Q^(7/4)/A², so
  ``Q_turb = (β·X)^(4/7)``, β = A²·d·c^(1/4)/(0.3164·ℓ·ρ_n·p_n).

X(Q) = max(X_lam(Q), X_turb(Q)) is the maximum of two increasing functions, so its inverse is the
minimum of their inverses: **Q = min(α·X, (β·X)^(4/7))**, in closed form, no iteration. The two meet
where 64/Re = 0.3164·Re^(−1/4), Re* = (64/0.3164)^(4/3) ≈ 1190 (:data:`TRANSITION_REYNOLDS`): laminar
below (small X, where α·X is the smaller), Blasius above. A hose of zero length has no resistance:
α = β = ∞, Q = ∞ for any X > 0 (see :class:`Hoses` for what the system makes of it).

**The system (§9.2).** n hoses in parallel between the cups (all at the gripper pressure
p = p_a − Δp, lumped) and the distributor (p_e = p_a − Δp_e) on which the ejector sucks
Q(Δp_e). All hoses share X = p² − p_e², so they act as one: G(X) = Σ_i min(α_i·X, (β_i·X)^(4/7)),
increasing and concave in X. The distributor vacuum solves the flow balance::

    G(p² − p_e²) = Q(p_a − p_e),   Δp_e ∈ [Δp, Δp_max]

whose left side rises and right side falls with Δp_e: one root (at Δp_e = Δp the hoses pass
nothing, at Δp_max the ejector sucks nothing). Q_eff(Δp) = Q(Δp_e) replaces Q in §8.3.

The effective curve is tabulated **along Δp_e** rather than Δp: for a given Δp_e the ejector's flow
Q(Δp_e) is read off its curve, X = G⁻¹(Q) follows (Newton in log X, below) and the gripper's
pressure is p = √(p_e² + X). Each point (Δp, Q_eff) is thereby exact to rounding without a root
search per point, and the kinks of Q_eff (the curve's breakpoints, each hose's laminar–turbulent
transition, the leak equilibrium) are points of the table by construction.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gripdb.core.errors import InvalidInput
from gripdb.core.pneumatics.common import CM3_PER_L, S_PER_MIN, FloatArray, limit, scalar
from gripdb.core.pneumatics.curve import NORMAL_PRESSURE_MBAR, EjectorCurve, reachable_vacuum_mbar
from gripdb.core.volume import DEFAULT_EXTRA_HOSE_LENGTH_MM, hose_lengths_mm

#: Density of air at p_n and 20 °C, kg/m³ (docs/model.md §8, common notation): ρ_n, so that R·T = p_n/ρ_n.
AIR_NORMAL_DENSITY_KG_M3 = 1.204
#: Dynamic viscosity of air at 20 °C, Pa·s (independent of pressure at these pressures).
AIR_DYNAMIC_VISCOSITY_PA_S = 1.81e-5
#: f = 64/Re, laminar pipe flow.
LAMINAR_FRICTION_CONSTANT = 64.0
#: f = 0.3164·Re^(−1/4), Blasius, hydraulically smooth tube.
BLASIUS_COEFFICIENT = 0.3164
#: Where 64/Re = 0.3164·Re^(−1/4): f = max of the two is continuous there (≈ 1190).
TRANSITION_REYNOLDS = (LAMINAR_FRICTION_CONSTANT / BLASIUS_COEFFICIENT) ** (4.0 / 3.0)
PA_PER_MBAR = 100.0
M_PER_MM = 1e-3
#: 1 Nl/min in normal m³/s.
M3_S_PER_NL_MIN = 1.0 / (CM3_PER_L * S_PER_MIN)
#: The Blasius law's exponents: X ∝ Q^(7/4), so Q ∝ X^(4/7).
_TURBULENT_EXPONENT = 4.0 / 7.0
#: Newton steps of :meth:`_System.inverse_pa2` (its docstring derives why 5 reach rounding).
_NEWTON_STEPS = 5
#: An interval of :func:`effective_curve` is cut into at most this many parts per round.
_MAX_PARTS = 64
#: :func:`effective_curve` holds Q_eff − q relative to rtol down to this fraction of Q_eff(0).
_FLOOR_FRACTION = 1e-3
#: The flow balance's root is bracketed to this·(1 + Δp_max) mbar (1e-12: far below any gauge).
_ROOT_TOLERANCE = 1e-12
_ROOT_ITERATIONS = 400

#: :func:`effective_curve` refines its table until linear interpolation between its points is within
#: this fraction of Q_eff − q at every interval's midpoint; 1e-4 gives evacuation times within
#: ~1e-4 relative of adaptive quadrature (tests/core/test_hoses.py asks 1e-3).
DEFAULT_EFFECTIVE_CURVE_RTOL = 1e-4
#: At most this many points in an effective curve (refinement stops there; never reached in the tests,
#: whose curves need 30–250 points).
MAX_EFFECTIVE_CURVE_POINTS = 4096


def _pa(mbar: FloatArray) -> FloatArray:
    return mbar * PA_PER_MBAR


def _coefficients(inner_diameter_mm: FloatArray, length_mm: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(α, β) of §9.1 in SI, shapes broadcast: Q_lam = α·X, Q_turb = (β·X)^(4/7), X in Pa², Q in m³/s.

    α = π·d⁴/(256·μ·ℓ·p_n),  β = A²·d·c^(1/4)/(0.3164·ℓ·ρ_n·p_n),  c = Re/Q = ρ_n·d/(A·μ).
    Both ∞ for ℓ = 0 (no resistance).
    """
    d = inner_diameter_mm * M_PER_MM
    length = length_mm * M_PER_MM
    p_n = NORMAL_PRESSURE_MBAR * PA_PER_MBAR
    area = np.pi * d * d / 4.0
    c = AIR_NORMAL_DENSITY_KG_M3 * d / (area * AIR_DYNAMIC_VISCOSITY_PA_S)
    with np.errstate(divide="ignore"):
        alpha = np.pi * d**4 / (4.0 * LAMINAR_FRICTION_CONSTANT * AIR_DYNAMIC_VISCOSITY_PA_S * length * p_n)
        beta = area**2 * d * c**0.25 / (BLASIUS_COEFFICIENT * length * AIR_NORMAL_DENSITY_KG_M3 * p_n)
    return np.asarray(alpha, dtype=float), np.asarray(beta, dtype=float)


def _flow_m3_s(x_pa2: FloatArray, alpha: FloatArray, beta: FloatArray) -> FloatArray:
    """Q = min(α·X, (β·X)^(4/7)), normal m³/s, for X ≥ 0 (Pa²); 0 at X = 0 even when ℓ = 0."""
    with np.errstate(invalid="ignore"):            # ∞·0 for ℓ = 0 at X = 0: replaced by 0
        q = np.minimum(alpha * x_pa2, (beta * x_pa2) ** _TURBULENT_EXPONENT)
    return np.where(x_pa2 > 0.0, q, 0.0)


def hose_flow_nl_min(p_up_mbar_abs: npt.ArrayLike, p_dn_mbar_abs: npt.ArrayLike, inner_diameter_mm: npt.ArrayLike,
                     length_mm: npt.ArrayLike) -> float | FloatArray:
    """Normal flow through one hose, Nl/min, from §9.1 solved for Q (docs/model.md §9.1).

    p_up_mbar_abs, p_dn_mbar_abs : absolute pressures at the two ends, mbar (≥ 0);
    inner_diameter_mm : d (> 0);  length_mm : ℓ (≥ 0). All broadcast together (any shapes); a
    float when all are scalars.
    ``Q = sign(X)·min(α·|X|, (β·|X|)^(4/7))``, X = p_up² − p_dn² (Pa²), α and β as in the module's
    docstring: the laminar or the Blasius law, whichever gives the larger friction factor. Positive
    from ``up`` to ``dn``, negative when p_dn > p_up, 0 when equal. A hose of zero length passes ±∞
    for any pressure difference (no resistance).
    """
    p_up = limit("p_up_mbar_abs", p_up_mbar_abs, ge=0.0)
    p_dn = limit("p_dn_mbar_abs", p_dn_mbar_abs, ge=0.0)
    d = limit("inner_diameter_mm", inner_diameter_mm, gt=0.0)
    length = limit("length_mm", length_mm, ge=0.0)
    # p_up² − p_dn² as (p_up − p_dn)·(p_up + p_dn): exact sign and no cancellation for small drops
    x = _pa(p_up - p_dn) * _pa(p_up + p_dn)
    alpha, beta = _coefficients(d, length)
    q = np.sign(x) * _flow_m3_s(np.abs(x), alpha, beta) / M3_S_PER_NL_MIN
    return float(q) if q.ndim == 0 else q


def hose_pressure_drop_mbar(flow_nl_min: npt.ArrayLike, p_up_mbar_abs: npt.ArrayLike,
                            inner_diameter_mm: npt.ArrayLike, length_mm: npt.ArrayLike) -> float | FloatArray:
    """Pressure lost in one hose, p_up − p_dn (mbar), at normal flow Q (docs/model.md §9.1).

    flow_nl_min : Q ≥ 0, Nl/min;  p_up_mbar_abs : absolute pressure upstream, mbar (≥ 0);
    inner_diameter_mm : d (> 0);  length_mm : ℓ (≥ 0). Broadcast, any shapes; a float for scalars.
    §9.1 forwards: X = p_up² − p_dn² = max(Q/α, (Q^(7/4))/β) (the larger friction factor), then
    p_up − p_dn = X/(p_up + p_dn), p_dn = √(p_up² − X). NaN where X > p_up²: the hose cannot pass
    that flow even into a perfect vacuum. 0 for ℓ = 0 or Q = 0.
    The inverse of :func:`hose_flow_nl_min` (tests, and the vendors' checks of §9.1).
    """
    q = limit("flow_nl_min", flow_nl_min, ge=0.0) * M3_S_PER_NL_MIN
    p_up = _pa(limit("p_up_mbar_abs", p_up_mbar_abs, ge=0.0))
    alpha, beta = _coefficients(limit("inner_diameter_mm", inner_diameter_mm, gt=0.0),
                                limit("length_mm", length_mm, ge=0.0))
    x = np.maximum(q / alpha, q**1.75 / beta)
    with np.errstate(invalid="ignore", divide="ignore"):
        p_dn = np.sqrt(p_up * p_up - x)             # NaN where x > p_up²
        drop = np.where(x > 0.0, x / (p_up + p_dn), 0.0) / PA_PER_MBAR
    drop = np.where(p_up * p_up - x >= 0.0, drop, np.nan)
    return float(drop) if drop.ndim == 0 else drop


# --- the system of §9.2 -----------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class Hoses:
    """The n hoses of a configuration, one per cup, in parallel (docs/model.md §9.2).

    inner_diameter_mm : (n,) d_i, mm (> 0);  length_mm : (n,) ℓ_i, mm (≥ 0). Either may be given
    as a scalar (the same for every hose) when the other fixes n; n ≥ 1. Read-only arrays.
    Zero length means no resistance: a hose of ℓ = 0 in parallel short-circuits the others, the
    system passes any flow at X = 0 and :func:`effective_curve` returns the ejector's own curve.
    A configuration without hoses (the API's ``hoses`` omitted) is the same: callers then use the
    curve itself and do not build a :class:`Hoses` (an empty set raises: it would connect nothing).
    The hoses' volume is not here: it is in the configuration's dead volume (§2), lumped at p.
    """

    inner_diameter_mm: FloatArray
    length_mm: FloatArray

    def __post_init__(self) -> None:
        d = np.atleast_1d(limit("hoses.inner_diameter_mm", self.inner_diameter_mm, gt=0.0))
        length = np.atleast_1d(limit("hoses.length_mm", self.length_mm, ge=0.0))
        if d.ndim != 1 or length.ndim != 1 or (d.size != length.size and 1 not in (d.size, length.size)):
            raise InvalidInput("hoses need one inner diameter and one length per cup",
                               errors=[{"field": "hoses", "value": [list(d.shape), list(length.shape)],
                                        "problem": "inner_diameter_mm and length_mm of equal length"}])
        n = max(d.size, length.size)
        if n == 0:
            raise InvalidInput("a set of hoses needs at least one hose",
                               errors=[{"field": "hoses", "value": 0, "limit": {"min_items": 1}}])
        for name, value in (("inner_diameter_mm", d), ("length_mm", length)):
            arr = np.broadcast_to(value, (n,)).astype(float)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def count(self) -> int:
        """n, the number of hoses."""
        return int(self.length_mm.size)

    @property
    def free(self) -> bool:
        """True when a hose of zero length makes the system resistance-free (Q_eff = Q)."""
        return bool(np.any(self.length_mm == 0.0))


def hoses_from_layout(cup_positions_mm: npt.ArrayLike, inner_diameter_mm: npt.ArrayLike, *,
                      distributor_position_mm: npt.ArrayLike | None = None,
                      extra_hose_length_mm: float = DEFAULT_EXTRA_HOSE_LENGTH_MM) -> Hoses:
    """The hoses of one placed layout: ℓ_i = L_extra + ‖P_i − P_dist‖ (docs/model.md §2, §9).

    cup_positions_mm : (n, 2) or (n, 3) cup centres, mm;  inner_diameter_mm : d, mm, scalar or (n,);
    distributor_position_mm, extra_hose_length_mm : as :func:`gripdb.core.volume.hose_lengths_mm`
    (whose lengths these are, the same as the dead volume counts).
    """
    positions = np.asarray(cup_positions_mm, dtype=float)
    if positions.ndim != 2:
        raise InvalidInput("one layout: cup positions of shape (n, 2) or (n, 3)",
                           errors=[{"field": "positions_mm", "value": list(positions.shape),
                                    "problem": "shape (n, 2) or (n, 3)"}])
    lengths = hose_lengths_mm(positions, distributor_position_mm, extra_hose_length_mm=extra_hose_length_mm)
    return Hoses(inner_diameter_mm=np.asarray(inner_diameter_mm, dtype=float), length_mm=lengths)


class _System:
    """G(X) = Σ_i min(α_i·X, (β_i·X)^(4/7)) of n hoses in parallel, and its inverse (ℓ_i > 0 for all i).

    Hose i is laminar while X ≤ X_i* = (β_i^(4/7)/α_i)^(7/3) (where its two laws meet) and Blasius
    above. With the X_i* sorted, k = #{i : X_i* < X} hoses are turbulent, so on each of the n + 1
    pieces between them G is one smooth function, ``G(X) = a_k·X + b_k·X^(4/7)`` with a_k the
    laminar hoses' Σ α_i and b_k the turbulent ones' Σ β_i^(4/7): a search and two terms per
    point whatever n, in numpy (vectors of X) and in plain floats (one X, :meth:`flow_scalar`).

    x_star : (n,) X_i* sorted, Pa²;  flow_star : (n,) G(X_i*), m³/s (increasing);
    lam : (n+1,) a_k, m³/(s·Pa²);  turb : (n+1,) b_k, m³/(s·Pa^(8/7)).
    """

    def __init__(self, hoses: Hoses) -> None:
        alpha, beta = _coefficients(hoses.inner_diameter_mm, hoses.length_mm)
        beta_4_7 = beta**_TURBULENT_EXPONENT
        order = np.argsort((beta_4_7 / alpha) ** (7.0 / 3.0), kind="stable")
        alpha, beta_4_7 = alpha[order], beta_4_7[order]
        self.x_star: FloatArray = (beta_4_7 / alpha) ** (7.0 / 3.0)
        # a_k = Σ_{j ≥ k} α_j (the hoses still laminar), b_k = Σ_{j < k} β_j^(4/7) (those turbulent)
        self.lam: FloatArray = np.concatenate([np.cumsum(alpha[::-1])[::-1], [0.0]])
        self.turb: FloatArray = np.concatenate([[0.0], np.cumsum(beta_4_7)])
        # G(X_i*) by the piece below X_i* (k = i): continuous, so either side's formula
        k = np.arange(self.x_star.size)
        self.flow_star: FloatArray = self.lam[k] * self.x_star + self.turb[k] * self.x_star**_TURBULENT_EXPONENT
        self._x_star_list = self.x_star.tolist()
        self._lam_list = self.lam.tolist()
        self._turb_list = self.turb.tolist()

    def flow_m3_s(self, x_pa2: FloatArray) -> FloatArray:
        """G(X), normal m³/s, for X ≥ 0 (Pa², any shape)."""
        k = np.searchsorted(self.x_star, x_pa2)
        return np.asarray(self.lam[k] * x_pa2 + self.turb[k] * np.maximum(x_pa2, 0.0) ** _TURBULENT_EXPONENT,
                          dtype=float)

    def flow_scalar(self, x_pa2: float) -> float:
        """G(X) for one X ≥ 0 in plain floats (the same piecewise formula as :meth:`flow_m3_s`)."""
        k = bisect.bisect_left(self._x_star_list, x_pa2)
        return float(self._lam_list[k] * x_pa2 + self._turb_list[k] * x_pa2**_TURBULENT_EXPONENT)

    def inverse_pa2(self, flow_m3_s: FloatArray) -> FloatArray:
        """X = G⁻¹(Q), Pa², for Q ≥ 0 m³/s (any shape; 0 for Q = 0).

        The piece k from the sorted G(X_i*), then a_k·X + b_k·X^(4/7) = Q by Newton on u = ln X.
        There F(u) = ln(a·e^u + b·e^(4u/7)) − ln Q is increasing and convex (a log-sum-exp of lines)
        with slope in [4/7, 1], so Newton started right of the root stays right of it and converges
        monotonically and quadratically (error e → ≤ 0.04·e²). The start, X_0 = min(Q/a, (Q/b)^(7/4)),
        is right of the root (each term alone is ≤ Q) and within a factor 2^(7/4) of it (the larger
        term is ≥ Q/2): |e_0| ≤ 1.22, then ≤ 0.06, 1.3e-4, 7e-10, 2e-20: :data:`_NEWTON_STEPS` = 5.
        A piece with b = 0 or a = 0 is one power law, solved exactly by the first step.
        """
        k = np.searchsorted(self.flow_star, flow_m3_s)
        a, b = self.lam[k], self.turb[k]
        positive = flow_m3_s > 0.0
        q = np.where(positive, flow_m3_s, 1.0)
        log_q = np.log(q)
        with np.errstate(divide="ignore"):
            u = np.minimum(log_q - np.log(a), 1.75 * (log_q - np.log(b)))
        for _ in range(_NEWTON_STEPS):
            lam = a * np.exp(u)
            turb = b * np.exp(_TURBULENT_EXPONENT * u)
            total = lam + turb
            u = u - (np.log(total) - log_q) * total / (lam + _TURBULENT_EXPONENT * turb)
        return np.where(positive, np.exp(u), 0.0)


def _check_curve_below_ambient(curve: EjectorCurve, ambient_mbar: float) -> float:
    pa = scalar("ambient_mbar", limit("ambient_mbar", ambient_mbar, gt=0.0))
    if curve.max_vacuum_mbar > pa:
        raise InvalidInput("the ejector's maximum vacuum exceeds the ambient pressure",
                           errors=[{"field": "ejector_curve", "value": curve.max_vacuum_mbar,
                                    "problem": "maximum vacuum above ambient_mbar", "limit": {"le": pa}}])
    return pa


def _balance_pa2(ambient_mbar: float, gripper_vacuum_mbar: FloatArray | float,
                 distributor_vacuum_mbar: FloatArray | float) -> FloatArray | float:
    """X = p² − p_e² (Pa²) as (Δp_e − Δp)·(2·p_a − Δp − Δp_e)·100²: exact near Δp_e = Δp."""
    return ((distributor_vacuum_mbar - gripper_vacuum_mbar) * PA_PER_MBAR
            * (2.0 * ambient_mbar - gripper_vacuum_mbar - distributor_vacuum_mbar) * PA_PER_MBAR)


def _distributor_vacuum(system: _System, curve: EjectorCurve, ambient_mbar: float,
                        vacuum_mbar: FloatArray) -> FloatArray:
    """(A,) Δp_e solving G(p² − p_e²) = Q(Δp_e) for Δp (A,) in [0, Δp_max].

    h(Δp_e) = G(p² − p_e²) − Q(Δp_e) rises strictly on [Δp, Δp_max] (p_e falls, Q does not rise),
    h(Δp) = −Q(Δp) ≤ 0 and h(Δp_max) = G(p² − p_e,max²) ≥ 0: the bracket always holds the one root.
    The Illinois variant of regula falsi on that bracket (superlinear, ~10 steps; the bracket is
    kept, so it cannot diverge), every fourth step a bisection (a guaranteed halving, in case the
    false position crawls along a kink), until the bracket is below 1e-12·(1 + Δp_max) mbar.
    """
    vac, flow = curve.vacuum_mbar, curve.suction_flow_nl_min * M3_S_PER_NL_MIN

    def h(t: FloatArray) -> FloatArray:
        return system.flow_m3_s(np.asarray(_balance_pa2(ambient_mbar, vacuum_mbar, t))) - np.interp(t, vac, flow)

    lo = vacuum_mbar.copy()
    hi = np.full(vacuum_mbar.shape, curve.max_vacuum_mbar)
    h_lo, h_hi = h(lo), h(hi)
    tolerance = _ROOT_TOLERANCE * (1.0 + curve.max_vacuum_mbar)
    side = np.zeros(lo.shape)                          # which end moved last: −1 lo, +1 hi
    for step in range(_ROOT_ITERATIONS):
        open_ = (hi - lo > tolerance) & (h_lo < 0.0) & (h_hi > 0.0)
        if not open_.any():
            break
        with np.errstate(invalid="ignore", divide="ignore"):
            false_position = lo - h_lo * (hi - lo) / (h_hi - h_lo)
        mid = lo + 0.5 * (hi - lo)
        inside = (false_position > lo) & (false_position < hi)
        t = mid if step % 4 == 3 else np.where(inside, false_position, mid)
        h_t = h(t)
        up = open_ & (h_t > 0.0)                       # the root is below t: t is the new hi
        down = open_ & (h_t <= 0.0)
        # Illinois: an end kept twice in a row has its value halved, so the next false position moves it
        h_lo = np.where(up & (side == 1.0), 0.5 * h_lo, h_lo)
        h_hi = np.where(down & (side == -1.0), 0.5 * h_hi, h_hi)
        hi, h_hi = np.where(up, t, hi), np.where(up, h_t, h_hi)
        lo, h_lo = np.where(down, t, lo), np.where(down, h_t, h_lo)
        side = np.where(up, 1.0, np.where(down, -1.0, side))
    # an end where h vanishes is the root itself; else the bracket's middle
    return np.asarray(np.where(h_lo == 0.0, lo, np.where(h_hi == 0.0, hi, lo + 0.5 * (hi - lo))), dtype=float)


def _distributor_vacuum_at_rest(system: _System, curve: EjectorCurve, ambient_mbar: float) -> float:
    """Δp_e at Δp = 0 (p = p_a), the same root as :func:`_distributor_vacuum`, in plain floats.

    One number, so Python floats (~1 µs a step) rather than numpy calls (~5 µs each): Illinois on
    h(t) = G(p_a² − p_e²) − Q(t) with a bisection every fourth step, to the same tolerance.
    """
    vac: list[float] = curve.vacuum_mbar.tolist()
    flow: list[float] = (curve.suction_flow_nl_min * M3_S_PER_NL_MIN).tolist()

    def h(t: float) -> float:
        j = min(max(bisect.bisect_right(vac, t) - 1, 0), len(vac) - 2)
        q = flow[j] + (flow[j + 1] - flow[j]) * ((t - vac[j]) / (vac[j + 1] - vac[j]))
        return system.flow_scalar(float(_balance_pa2(ambient_mbar, 0.0, t))) - q

    lo, hi = 0.0, curve.max_vacuum_mbar
    h_lo, h_hi = h(lo), h(hi)
    tolerance = _ROOT_TOLERANCE * (1.0 + hi)
    side = 0
    for step in range(_ROOT_ITERATIONS):
        if not (hi - lo > tolerance and h_lo < 0.0 < h_hi):
            break
        t = lo - h_lo * (hi - lo) / (h_hi - h_lo)
        if step % 4 == 3 or not lo < t < hi:
            t = lo + 0.5 * (hi - lo)
        h_t = h(t)
        if h_t > 0.0:
            if side == 1:
                h_lo *= 0.5
            hi, h_hi, side = t, h_t, 1
        else:
            if side == -1:
                h_hi *= 0.5
            lo, h_lo, side = t, h_t, -1
    return lo if h_lo == 0.0 else hi if h_hi == 0.0 else lo + 0.5 * (hi - lo)


def _gripper_vacuum_mbar(system: _System, ambient_mbar: float, distributor_vacuum_mbar: FloatArray,
                         flow_m3_s: FloatArray) -> FloatArray:
    """(A,) Δp at which the hoses pass ``flow_m3_s`` (A,) into a distributor at Δp_e (A,), mbar.

    X = G⁻¹(Q), p = √(p_e² + X); returned as Δp = Δp_e − X/(p + p_e) (the loss p − p_e formed
    without cancelling p against p_e, so a small loss keeps its digits).
    """
    x = system.inverse_pa2(flow_m3_s)
    p_e = (ambient_mbar - distributor_vacuum_mbar) * PA_PER_MBAR
    p = np.sqrt(p_e * p_e + x)
    with np.errstate(invalid="ignore", divide="ignore"):
        loss = np.where(x > 0.0, x / (p + p_e), 0.0)
    return np.asarray(distributor_vacuum_mbar - loss / PA_PER_MBAR, dtype=float)


@dataclass(frozen=True)
class HoseOperatingPoint:
    """The hoses' state at gripper vacuum Δp (docs/model.md §9.2); the shape of Δp (floats for a scalar).

    distributor_vacuum_mbar : Δp_e, the vacuum at the distributor (the ejector), mbar
    hose_pressure_loss_mbar : Δp_e − Δp = p − p_e, mbar (≥ 0)
    effective_suction_flow_nl_min : Q_eff(Δp) = Q(Δp_e), the flow the hoses pass, Nl/min
    NaN above the ejector's maximum vacuum.
    """

    distributor_vacuum_mbar: float | FloatArray
    hose_pressure_loss_mbar: float | FloatArray
    effective_suction_flow_nl_min: float | FloatArray


def hose_operating_point(curve: EjectorCurve, hoses: Hoses, ambient_mbar: float,
                         vacuum_mbar: npt.ArrayLike) -> HoseOperatingPoint:
    """Distributor vacuum, hose loss and effective suction at gripper vacuum Δp (docs/model.md §9.2).

    curve : the ejector's characteristic (the constant model: :func:`constant_curve`);
    hoses : the configuration's hoses;  ambient_mbar : p_a (≥ the curve's Δp_max);
    vacuum_mbar : Δp ≥ 0, mbar, any shape.
    Δp_e from the flow balance G(p² − p_e²) = Q(Δp_e) by a bracketed root search at each Δp (not
    from the table of :func:`effective_curve`): what the calculator answers at its target. Hoses
    of zero length (:attr:`Hoses.free`): Δp_e = Δp, loss 0, Q_eff = Q(Δp).
    """
    pa = _check_curve_below_ambient(curve, ambient_mbar)
    target = limit("vacuum_mbar", vacuum_mbar, ge=0.0)
    flat = np.atleast_1d(target).ravel()
    inside = flat <= curve.max_vacuum_mbar
    clipped = np.where(inside, flat, 0.0)
    dist = clipped.copy() if hoses.free else _distributor_vacuum(_System(hoses), curve, pa, clipped)
    flow = np.interp(dist, curve.vacuum_mbar, curve.suction_flow_nl_min)
    values = [np.where(inside, v, np.nan).reshape(target.shape) for v in (dist, dist - clipped, flow)]
    out = [float(v) if v.ndim == 0 else v for v in values]
    return HoseOperatingPoint(distributor_vacuum_mbar=out[0], hose_pressure_loss_mbar=out[1],
                              effective_suction_flow_nl_min=out[2])


def effective_curve(curve: EjectorCurve, hoses: Hoses, ambient_mbar: float, *, leak_ncm3_s: float = 0.0,
                    max_target_mbar: float | None = None, rtol: float = DEFAULT_EFFECTIVE_CURVE_RTOL,
                    max_points: int = MAX_EFFECTIVE_CURVE_POINTS) -> EjectorCurve:
    """The ejector as the cups see it through the hoses, Q_eff(Δp), as an :class:`EjectorCurve` (§9.2).

    curve : the ejector's own characteristic Q(Δp_e) (the constant model: :func:`constant_curve`);
    hoses : the configuration's hoses;  ambient_mbar : p_a (≥ Δp_max);
    leak_ncm3_s : the configuration's leak q (Ncm³/s, ≥ 0; 0 if unknown), which only guides the table;
    max_target_mbar : the highest Δp the caller will integrate to (the ejector's stated maximum
    vacuum, the grid's highest target; default Δp_max): intervals beyond it are not refined, which
    saves most points of the constant model's curve, whose Δp_max is p_a;
    rtol : accuracy of the table (> 0), relative to Q_eff − q;  max_points : its size limit (≥ 2).

    Returns points (Δp_k, Q_eff,k), k = 0…K, from (0, Q_eff(0)) to (Δp_max, 0) (at Δp_max the ejector
    sucks nothing, so the hoses pass nothing and p_e = p), linear in between like any curve, so
    :func:`cumulative_time_s`, :func:`reachable_vacuum_mbar` and the grid's ``ejector_curves`` use it
    unchanged. Hoses of zero length (:attr:`Hoses.free`): the curve itself.

    The table, along the distributor vacuum t = Δp_e (see the module docstring): points at t_0 (the
    distributor vacuum at Δp = 0, a root search), at the curve's breakpoints, at each hose's
    laminar–Blasius transition, at the leak equilibrium Δp_reach of the curve (where Q_eff = q: the
    same Δp_e as without hoses) and at Δp_max, each mapped exactly to (Δp(t), Q(t)). Between these
    Q_eff is smooth. Then, in rounds, each new interval's midpoint (in t) is computed exactly and
    compared with the table's linear interpolation there; an interval that misses by more than
    rtol·(Q_eff − q) (rtol·Q_eff beyond the leak equilibrium) is cut into m equal parts in t,
    m = ⌈√(2·miss/allowed)⌉ (the error of linear interpolation falls as the square of the width),
    and its parts are checked in the next round. So 1/(Q_eff − q), hence every §8.3 time, is
    within ≈ rtol relative of the exact one wherever Q_eff − q ≥ 1e-3·Q_eff(0); closer to the leak
    equilibrium (or to a maximum vacuum at p_a, where Q_eff vanishes quadratically) the table is
    within rtol·1e-3·Q_eff(0) absolute. The default needs 15–150 points (tests/core/test_hoses.py,
    docs/model.md §9.4); when ``max_points`` would be exceeded the refinement stops where it is.
    """
    pa = _check_curve_below_ambient(curve, ambient_mbar)
    q_leak = scalar("leak_ncm3_s", limit("leak_ncm3_s", leak_ncm3_s, ge=0.0)) * S_PER_MIN / CM3_PER_L   # Nl/min
    tol = scalar("rtol", limit("rtol", rtol, gt=0.0))
    if not (isinstance(max_points, int) and max_points >= 2):
        raise InvalidInput("max_points must be an integer ≥ 2",
                           errors=[{"field": "max_points", "value": max_points, "limit": {"ge": 2}}])
    top = math.inf if max_target_mbar is None else scalar("max_target_mbar",
                                                          limit("max_target_mbar", max_target_mbar, ge=0.0))
    if hoses.free:
        return curve
    system = _System(hoses)
    vac, flow = curve.vacuum_mbar, curve.suction_flow_nl_min
    dp_max = curve.max_vacuum_mbar
    t0 = _distributor_vacuum_at_rest(system, curve, pa)

    def point(t: FloatArray) -> tuple[FloatArray, FloatArray]:
        q = np.interp(t, vac, flow)                                       # Nl/min, exact at breakpoints
        return _gripper_vacuum_mbar(system, pa, t, q * M3_S_PER_NL_MIN), q

    # where Q_eff has kinks: the curve's breakpoints, where a hose changes regime, where Q_eff = q
    kinks = np.concatenate([vac, np.interp(system.flow_star / M3_S_PER_NL_MIN, flow[::-1], vac[::-1]),
                            [reachable_vacuum_mbar(curve, leak_ncm3_s)]])
    t = np.unique(np.concatenate([[t0], kinks[(kinks > t0) & (kinks < dp_max)], [dp_max]]))
    dp, q = point(t)
    # Where Q_eff − q is below this the table is held to rtol·floor absolute instead: near a zero
    # of Q_eff that is quadratic (Δp_max = p_a, the constant model's curve: p_e → 0 and
    # Q_eff ∝ (p_a − Δp)²) no interval adjacent to it ever meets a relative test.
    floor = _FLOOR_FRACTION * float(q[0])
    check = np.arange(t.size - 1)                                            # intervals [t_i, t_i+1] to check
    while check.size:
        t_mid = 0.5 * (t[check] + t[check + 1])
        dp_mid, q_mid = point(t_mid)
        width = dp[check + 1] - dp[check]
        with np.errstate(invalid="ignore", divide="ignore"):
            q_lin = q[check] + (q[check + 1] - q[check]) * ((dp_mid - dp[check]) / width)
        allowed = tol * np.maximum(np.where(q_mid > q_leak, q_mid - q_leak, q_mid), floor)
        miss = np.abs(q_lin - q_mid)
        cut = (miss > allowed) & (t_mid > t[check]) & (t_mid < t[check + 1]) & (width > 0.0) & (dp[check] < top)
        if not cut.any():
            break
        with np.errstate(divide="ignore"):
            parts = np.minimum(np.ceil(np.sqrt(2.0 * miss[cut] / allowed[cut])), _MAX_PARTS).astype(np.intp)
        parts = np.maximum(parts, 2)
        if t.size + int((parts - 1).sum()) > max_points:
            break
        left = check[cut]
        # the m − 1 inner points of each cut interval, in order: t_l + (t_r − t_l)·j/m, j = 1…m−1
        owner = np.repeat(np.arange(left.size), parts - 1)
        j = np.arange(owner.size) - np.repeat(np.cumsum(parts - 1) - (parts - 1), parts - 1) + 1
        t_new = t[left][owner] + (t[left + 1] - t[left])[owner] * (j / parts[owner])
        dp_new, q_new = point(t_new)
        where = left[owner] + 1
        t, dp, q = np.insert(t, where, t_new), np.insert(dp, where, dp_new), np.insert(q, where, q_new)
        # the new intervals: each inserted point's own and the one before the first of its interval
        inserted = where + np.arange(where.size)
        check = np.unique(np.concatenate([inserted - 1, inserted]))
    # Δp(t_0) = 0 to the root's tolerance and Δp(Δp_max) = Δp_max (X = 0): set exactly. Δp(t)
    # rises strictly with t (p_e falls, X does not rise); a point rounding onto its neighbour is dropped.
    dp[0], dp[-1] = 0.0, dp_max
    keep = np.concatenate([[True], np.diff(dp) > 0.0])
    return EjectorCurve(dp[keep], np.minimum.accumulate(q[keep]))


__all__ = ["AIR_DYNAMIC_VISCOSITY_PA_S", "AIR_NORMAL_DENSITY_KG_M3", "BLASIUS_COEFFICIENT",
           "DEFAULT_EFFECTIVE_CURVE_RTOL", "HoseOperatingPoint", "Hoses", "LAMINAR_FRICTION_CONSTANT",
           "MAX_EFFECTIVE_CURVE_POINTS", "TRANSITION_REYNOLDS", "effective_curve", "hose_flow_nl_min",
           "hose_operating_point", "hose_pressure_drop_mbar", "hoses_from_layout"]

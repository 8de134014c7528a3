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

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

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
IntArray = npt.NDArray[np.intp]
#: The Blasius law's exponents: X ∝ Q^(7/4), so Q ∝ X^(4/7).
_TURBULENT_EXPONENT = 4.0 / 7.0
#: Newton steps of :meth:`_Batch.inverse_pa2` (its docstring derives why 5 reach rounding).
_NEWTON_STEPS = 5
#: An interval of :func:`effective_curves` is cut into at most this many parts per round.
_MAX_PARTS = 64
#: Secant steps for the table's first point, Δp(t) = 0 (:func:`_at_rest`).
_SECANT_STEPS = 4
#: :func:`effective_curves` holds Q_eff − q relative to rtol down to this fraction of the ejector's Q(0).
_FLOOR_FRACTION = 1e-3
#: The flow balance's root is bracketed to this·(1 + Δp_max) mbar (1e-12: far below any gauge).
_ROOT_TOLERANCE = 1e-12
_ROOT_ITERATIONS = 400

#: :func:`effective_curves` refines its table until linear interpolation between its points is within
#: this fraction of Q_eff − q at every interval's midpoint; 1e-4 gives evacuation times within
#: ~1e-4 relative of adaptive quadrature (tests/core/test_hoses.py asks 1e-3).
DEFAULT_EFFECTIVE_CURVE_RTOL = 1e-4
#: At most this many points in an effective curve (refinement stops there; never reached in the tests,
#: whose curves need 10–190 points at the default rtol).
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
    _free: bool = field(init=False, repr=False, default=False)

    def __post_init__(self) -> None:
        d = np.atleast_1d(limit("hoses.inner_diameter_mm", self.inner_diameter_mm, gt=0.0))
        length = np.atleast_1d(limit("hoses.length_mm", self.length_mm, ge=0.0))
        if d.size == 0 or length.size == 0:
            raise InvalidInput("a set of hoses needs at least one hose",
                               errors=[{"field": "hoses", "value": 0, "limit": {"min_items": 1}}])
        if d.ndim != 1 or length.ndim != 1 or (d.size != length.size and 1 not in (d.size, length.size)):
            raise InvalidInput("hoses need one inner diameter and one length per cup",
                               errors=[{"field": "hoses", "value": [list(d.shape), list(length.shape)],
                                        "problem": "inner_diameter_mm and length_mm of equal length"}])
        n = max(d.size, length.size)
        for name, value in (("inner_diameter_mm", d), ("length_mm", length)):
            arr = np.broadcast_to(value, (n,)).astype(float)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "_free", bool(np.any(self.length_mm == 0.0)))

    @property
    def count(self) -> int:
        """n, the number of hoses."""
        return int(self.length_mm.size)

    @property
    def free(self) -> bool:
        """True when a hose of zero length makes the system resistance-free (Q_eff = Q)."""
        return self._free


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


class _Batch:
    """K configurations' hose systems G_k and ejector curves Q_k as padded arrays (docs/model.md §9.2).

    The hoses of configuration k: G_k(X) = Σ_i min(α_i·X, (β_i·X)^(4/7)). Hose i is laminar while
    X ≤ X_i* = (β_i^(4/7)/α_i)^(7/3) (where its two laws meet) and Blasius above. With the X_i*
    sorted, j = #{i : X_i* < X} hoses are turbulent, so on each of the n + 1 pieces between them
    G is one smooth function, ``G(X) = a_j·X + b_j·X^(4/7)``, a_j the laminar hoses' Σ α_i and b_j
    the turbulent ones' Σ β_i^(4/7): a count and two terms per point.

    x_star : (K, n) X_i* sorted, Pa² (+inf pads);  flow_star : (K, n) G(X_i*), m³/s (+inf pads);
    lam, turb : (K, n+1) a_j, b_j (SI);  vac, flow : (K, P) the curves' Δp_j (mbar, +inf pads) and
    Q_j (Nl/min, −inf pads);  last : (K,) P_k − 1, the index of each curve's Δp_max.
    Every method takes ``cfg`` (N,), the configuration of each of N points.
    """

    def __init__(self, curves: list[EjectorCurve], hoses: list[Hoses]) -> None:
        k, n = len(hoses), max(h.count for h in hoses)
        d = np.ones((k, n))
        length = np.ones((k, n))
        real = np.zeros((k, n), dtype=bool)
        for i, h in enumerate(hoses):
            d[i, :h.count], length[i, :h.count], real[i, :h.count] = h.inner_diameter_mm, h.length_mm, True
        alpha, beta = _coefficients(d, length)
        beta_4_7 = np.where(real, beta**_TURBULENT_EXPONENT, 0.0)
        alpha = np.where(real, alpha, 0.0)
        with np.errstate(invalid="ignore", divide="ignore"):
            x_star = np.where(real, (beta_4_7 / alpha) ** (7.0 / 3.0), np.inf)
        order = np.argsort(x_star, axis=1, kind="stable")
        x_star = np.take_along_axis(x_star, order, 1)
        alpha, beta_4_7 = np.take_along_axis(alpha, order, 1), np.take_along_axis(beta_4_7, order, 1)
        zero = np.zeros((k, 1))
        # a_j = Σ_{i ≥ j} α_i (the hoses still laminar), b_j = Σ_{i < j} β_i^(4/7) (those turbulent)
        self.lam: FloatArray = np.concatenate([np.cumsum(alpha[:, ::-1], axis=1)[:, ::-1], zero], axis=1)
        self.turb: FloatArray = np.concatenate([zero, np.cumsum(beta_4_7, axis=1)], axis=1)
        self.x_star: FloatArray = x_star
        with np.errstate(invalid="ignore"):          # G(X_i*) by the piece below X_i* (continuous)
            star = self.lam[:, :n] * x_star + self.turb[:, :n] * x_star**_TURBULENT_EXPONENT
        self.flow_star: FloatArray = np.where(np.isfinite(x_star), star, np.inf)
        p = max(c.vacuum_mbar.size for c in curves)
        self.vac: FloatArray = np.full((k, p), np.inf)
        self.flow: FloatArray = np.full((k, p), -np.inf)
        for i, c in enumerate(curves):
            self.vac[i, :c.vacuum_mbar.size], self.flow[i, :c.vacuum_mbar.size] = c.vacuum_mbar, c.suction_flow_nl_min
        self.last = np.array([c.vacuum_mbar.size - 1 for c in curves], dtype=np.intp)

    def forward_m3_s(self, cfg: IntArray, x_pa2: FloatArray) -> FloatArray:
        """(N,) G(X), normal m³/s, for X (N,) ≥ 0 Pa²."""
        j = np.count_nonzero(self.x_star[cfg] < x_pa2[:, None], axis=1)
        return np.asarray(self.lam[cfg, j] * x_pa2 + self.turb[cfg, j] * np.maximum(x_pa2, 0.0) ** _TURBULENT_EXPONENT,
                          dtype=float)

    def inverse_pa2(self, cfg: IntArray, flow_m3_s: FloatArray) -> FloatArray:
        """(N,) X = G⁻¹(Q), Pa², for Q (N,) ≥ 0 m³/s (0 for Q = 0).

        The piece j from the sorted G(X_i*), then a_j·X + b_j·X^(4/7) = Q by Newton on u = ln X.
        There F(u) = ln(a·e^u + b·e^(4u/7)) − ln Q is increasing and convex (a log-sum-exp of lines)
        with slope in [4/7, 1] and F'' ≤ (3/7)²/4, so Newton started right of the root stays right
        of it and converges monotonically, e → ≤ 0.04·e². The start X_0 = min(Q/a, (Q/b)^(7/4)) is
        right of the root (each term alone is ≤ Q) and within 2^(7/4) of it (the larger term is
        ≥ Q/2): |e_0| ≤ 1.22, then ≤ 0.06, 1.3e-4, 7e-10, 2e-20: :data:`_NEWTON_STEPS` = 5. A piece
        with b = 0 or a = 0 is one power law, solved exactly by the first step.
        """
        j = np.count_nonzero(self.flow_star[cfg] < flow_m3_s[:, None], axis=1)
        a, b = self.lam[cfg, j], self.turb[cfg, j]
        positive = flow_m3_s > 0.0
        log_q = np.log(np.where(positive, flow_m3_s, 1.0))
        with np.errstate(divide="ignore"):
            u = np.minimum(log_q - np.log(a), 1.75 * (log_q - np.log(b)))
        for _ in range(_NEWTON_STEPS):
            lam = a * np.exp(u)
            turb = b * np.exp(_TURBULENT_EXPONENT * u)
            total = lam + turb
            u = u - (np.log(total) - log_q) * total / (lam + _TURBULENT_EXPONENT * turb)
        return np.where(positive, np.exp(u), 0.0)

    def segment(self, cfg: IntArray, t: FloatArray) -> IntArray:
        """(N,) index j of the curve segment [Δp_j, Δp_j+1] holding t (N,) (the last one at Δp_max)."""
        j = np.count_nonzero(self.vac[cfg] <= t[:, None], axis=1) - 1
        return np.asarray(np.clip(j, 0, self.last[cfg] - 1), dtype=np.intp)

    def curve_nl_min(self, cfg: IntArray, seg: IntArray, t: FloatArray) -> FloatArray:
        """(N,) Q(t), Nl/min, in segment ``seg`` (N,): the weighted mean of its ends, exact at both."""
        lo, hi = self.vac[cfg, seg], self.vac[cfg, seg + 1]
        return np.asarray((self.flow[cfg, seg] * (hi - t) + self.flow[cfg, seg + 1] * (t - lo)) / (hi - lo),
                          dtype=float)

    def gripper_vacuum_mbar(self, cfg: IntArray, ambient_mbar: float, distributor_vacuum_mbar: FloatArray,
                            flow_nl_min: FloatArray) -> FloatArray:
        """(N,) Δp at which the hoses pass Q (Nl/min) into a distributor at Δp_e (both (N,)), mbar.

        X = G⁻¹(Q), p = √(p_e² + X); returned as Δp = Δp_e − X/(p + p_e) (the loss p − p_e formed
        without cancelling p against p_e, so a small loss keeps its digits). For Δp_e below the
        balance at Δp = 0 the result is negative (p > p_a): :func:`effective_curves` cuts it off.
        """
        x = self.inverse_pa2(cfg, flow_nl_min * M3_S_PER_NL_MIN)
        p_e = (ambient_mbar - distributor_vacuum_mbar) * PA_PER_MBAR
        p = np.sqrt(p_e * p_e + x)
        with np.errstate(invalid="ignore", divide="ignore"):
            loss = np.where(x > 0.0, x / (p + p_e), 0.0)
        return np.asarray(distributor_vacuum_mbar - loss / PA_PER_MBAR, dtype=float)

    def distributor_vacuum_mbar(self, cfg: IntArray, ambient_mbar: float, vacuum_mbar: FloatArray) -> FloatArray:
        """(N,) Δp_e solving G(p² − p_e²) = Q(Δp_e) for Δp (N,) in [0, Δp_max] (docs/model.md §9.2).

        h(Δp_e) = G(p² − p_e²) − Q(Δp_e) rises strictly on [Δp, Δp_max] (p_e falls, Q does not rise),
        h(Δp) = −Q(Δp) ≤ 0 and h(Δp_max) = G(p² − p_e,max²) ≥ 0: the bracket always holds the one
        root. The Illinois variant of regula falsi on it (superlinear, ~10 steps; the bracket is
        kept, so it cannot diverge), every fourth step a bisection (a guaranteed halving, in case
        the false position crawls along a kink), until the bracket is below 1e-12·(1 + Δp_max) mbar.
        X = p² − p_e² is formed as (Δp_e − Δp)·(2·p_a − Δp − Δp_e), exact near Δp_e = Δp.
        """
        def h(t: FloatArray) -> FloatArray:
            x = (t - vacuum_mbar) * PA_PER_MBAR * (2.0 * ambient_mbar - vacuum_mbar - t) * PA_PER_MBAR
            return self.forward_m3_s(cfg, x) - self.curve_nl_min(cfg, self.segment(cfg, t), t) * M3_S_PER_NL_MIN

        lo = vacuum_mbar.copy()
        hi = self.vac[cfg, self.last[cfg]]
        h_lo, h_hi = h(lo), h(hi)
        tolerance = _ROOT_TOLERANCE * (1.0 + hi)
        side = np.zeros(lo.shape)                      # which end moved last: −1 lo, +1 hi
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
            up = open_ & (h_t > 0.0)                   # the root is below t: t is the new hi
            down = open_ & (h_t <= 0.0)
            # Illinois: an end kept twice in a row has its value halved, so the next false position moves it
            h_lo = np.where(up & (side == 1.0), 0.5 * h_lo, h_lo)
            h_hi = np.where(down & (side == -1.0), 0.5 * h_hi, h_hi)
            hi, h_hi = np.where(up, t, hi), np.where(up, h_t, h_hi)
            lo, h_lo = np.where(down, t, lo), np.where(down, h_t, h_lo)
            side = np.where(up, 1.0, np.where(down, -1.0, side))
        # an end where h vanishes is the root itself; else the bracket's middle
        return np.asarray(np.where(h_lo == 0.0, lo, np.where(h_hi == 0.0, hi, lo + 0.5 * (hi - lo))), dtype=float)

    def transitions_mbar(self) -> FloatArray:
        """(K, n) the distributor vacuum t at which each hose changes regime: Q(t) = G(X_i*) (inf: none).

        Q is non-increasing: the segment j with Q_j ≥ G(X_i*) > Q_j+1, interpolated linearly in it
        (a flat segment at exactly that flow has no change within it; its ends are points anyway).
        """
        k, n = self.flow_star.shape
        star = self.flow_star / M3_S_PER_NL_MIN                          # Nl/min
        j = np.count_nonzero(self.flow[:, None, :] >= star[:, :, None], axis=2) - 1       # (K, n)
        inside = (j >= 0) & (j < self.last[:, None]) & np.isfinite(star)
        j = np.clip(j, 0, np.maximum(self.last[:, None] - 1, 0))
        rows = np.arange(k)[:, None]
        q_lo, q_hi = self.flow[rows, j], self.flow[rows, j + 1]
        t_lo, t_hi = self.vac[rows, j], self.vac[rows, j + 1]
        with np.errstate(invalid="ignore", divide="ignore"):
            t = t_lo + (q_lo - star) / (q_lo - q_hi) * (t_hi - t_lo)
        return np.where(inside & (q_lo > q_hi), t, np.inf)


def _check_curve_below_ambient(curve: EjectorCurve, ambient_mbar: float, field: str = "ejector_curve") -> None:
    if curve.max_vacuum_mbar > ambient_mbar:
        raise InvalidInput("the ejector's maximum vacuum exceeds the ambient pressure",
                           errors=[{"field": field, "value": curve.max_vacuum_mbar,
                                    "problem": "maximum vacuum above ambient_mbar", "limit": {"le": ambient_mbar}}])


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
    pa = scalar("ambient_mbar", limit("ambient_mbar", ambient_mbar, gt=0.0))
    _check_curve_below_ambient(curve, pa)
    target = limit("vacuum_mbar", vacuum_mbar, ge=0.0)
    flat = np.atleast_1d(target).ravel()
    inside = flat <= curve.max_vacuum_mbar
    clipped = np.where(inside, flat, 0.0)
    if hoses.free:
        dist = clipped.copy()
    else:
        dist = _Batch([curve], [hoses]).distributor_vacuum_mbar(np.zeros(flat.size, dtype=np.intp), pa, clipped)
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
    rtol : accuracy of the table (> 0), relative to Q_eff − q;  max_points : its size limit (≥ 3).

    Returns points (Δp_k, Q_eff,k), k = 0…K, from (0, Q_eff(0)) to (Δp_max, 0) (at Δp_max the ejector
    sucks nothing, so the hoses pass nothing and p_e = p), linear in between like any curve, so
    :func:`cumulative_time_s`, :func:`reachable_vacuum_mbar` and the grid's ``ejector_curves`` use it
    unchanged. Hoses of zero length (:attr:`Hoses.free`): the curve itself. One configuration of
    :func:`effective_curves`, which says how the table is made.
    """
    return effective_curves([curve], [hoses], ambient_mbar, leak_ncm3_s=leak_ncm3_s,
                            max_target_mbar=max_target_mbar, rtol=rtol, max_points=max_points)[0]


def _at_rest(batch: _Batch, ambient_mbar: float, seg: IntArray, t_lo: FloatArray, t_hi: FloatArray,
             dp_lo: FloatArray, dp_hi: FloatArray) -> FloatArray:
    """(K,) Q_eff(0), Nl/min: the ejector's flow where Δp(t) = 0, t in [t_lo, t_hi] (K,) of one segment.

    Δp(t_lo) ≤ 0 < Δp(t_hi) and Δp is smooth in between (the kinks are points of the table), and
    the interval is already one in which the table is linear to rtol: :data:`_SECANT_STEPS` secant
    steps from its ends reach Δp(t) = 0 to ~1e-12 mbar, so the first point, too, lies on Q_eff.
    """
    cfg = np.arange(t_lo.size)
    t_a, t_b, d_a, d_b = t_lo, t_hi, dp_lo, dp_hi
    for _ in range(_SECANT_STEPS):
        with np.errstate(invalid="ignore", divide="ignore"):
            t_c = np.clip(t_b - d_b * (t_b - t_a) / (d_b - d_a), t_lo, t_hi)
        t_c = np.where(np.isfinite(t_c) & (d_b != d_a), t_c, t_b)
        d_c = batch.gripper_vacuum_mbar(cfg, ambient_mbar, t_c, batch.curve_nl_min(cfg, seg, t_c))
        t_a, d_a, t_b, d_b = t_b, d_b, t_c, d_c
    return batch.curve_nl_min(cfg, seg, t_b)


def _per_configuration(name: str, value: npt.ArrayLike | None, k: int, default: float) -> FloatArray:
    arr = np.asarray(default if value is None else value, dtype=float)
    if arr.ndim > 1 or (arr.ndim == 1 and arr.size not in (1, k)):
        raise InvalidInput(f"{name} must be a scalar or one value per configuration",
                           errors=[{"field": name, "value": list(arr.shape), "problem": f"scalar or ({k},)"}])
    return np.broadcast_to(limit(name, arr, ge=0.0, allow_inf=True), (k,)).astype(float)


def effective_curves(curves: Sequence[EjectorCurve], hoses: Sequence[Hoses], ambient_mbar: float, *,
                     leak_ncm3_s: npt.ArrayLike = 0.0, max_target_mbar: npt.ArrayLike | None = None,
                     rtol: float = DEFAULT_EFFECTIVE_CURVE_RTOL,
                     max_points: int = MAX_EFFECTIVE_CURVE_POINTS) -> list[EjectorCurve]:
    """:func:`effective_curve` for K configurations at once: (K,) curves and hoses → K curves (§9.2).

    curves, hoses : (K,) each, configuration k's ejector curve and hoses;  ambient_mbar : p_a;
    leak_ncm3_s, max_target_mbar : scalars or (K,) (see :func:`effective_curve`);  rtol, max_points :
    as there, per configuration. The same tables as K calls of :func:`effective_curve` (the work is
    on flat arrays of all configurations' points, so numpy's per-call cost is paid once per round
    rather than once per configuration).

    How the table is made, along the distributor vacuum t = Δp_e (see the module docstring), for
    each configuration:
    1. points at t = 0, at the curve's breakpoints, at each hose's laminar–Blasius transition, at
       the leak equilibrium Δp_reach of the curve (where Q_eff = q: the same Δp_e as without
       hoses) and at Δp_max, each mapped exactly to (Δp(t), Q(t)). Between them Q_eff is smooth.
       (Δp(0) < 0: the distributor at ambient would mean a gripper above it; cut off in 3.)
    2. In rounds, each new interval's midpoint (in t) is computed exactly and compared with the
       table's linear interpolation there; an interval that misses by more than
       rtol·(Q_eff − q) (rtol·Q_eff beyond the leak equilibrium; never below
       rtol·1e-3·Q(0)) and reaches above Δp = 0 and starts below ``max_target_mbar`` is cut into m
       equal parts in t, m = ⌈√(2·miss/allowed)⌉ (linear interpolation's error falls as the square
       of the width); its parts are checked in the next round. So 1/(Q_eff − q), hence every §8.3
       time, is within ≈ rtol relative of the exact one wherever Q_eff − q ≥ 1e-3·Q(0); closer to
       the leak equilibrium (or to a maximum vacuum at p_a, where Q_eff vanishes quadratically)
       the table is within rtol·1e-3·Q(0) absolute.
    3. The first point is (0, Q_eff(0)), from a few secant steps on Δp(t) = 0 in the interval where
       Δp(t) crosses 0, the last (Δp_max, 0) exactly; the table's points lie on Q_eff to rounding.
    The default rtol needs 10–190 points per configuration (docs/model.md §9.4); refinement
    stops for a configuration whose next round would exceed ``max_points``.
    """
    if len(curves) != len(hoses):
        raise InvalidInput("one curve per set of hoses",
                           errors=[{"field": "hoses", "value": len(hoses), "problem": f"{len(curves)} sets"}])
    k_all = len(curves)
    pa = scalar("ambient_mbar", limit("ambient_mbar", ambient_mbar, gt=0.0))
    tol = scalar("rtol", limit("rtol", rtol, gt=0.0))
    if isinstance(max_points, bool) or not isinstance(max_points, int) or max_points < 3:
        raise InvalidInput("max_points must be an integer ≥ 3",
                           errors=[{"field": "max_points", "value": max_points, "limit": {"ge": 3}}])
    leaks = _per_configuration("leak_ncm3_s", leak_ncm3_s, k_all, 0.0)
    if not np.all(np.isfinite(leaks)):
        raise InvalidInput("leak_ncm3_s must be finite", errors=[{"field": "leak_ncm3_s", "problem": "not finite"}])
    tops_all = _per_configuration("max_target_mbar", max_target_mbar, k_all, math.inf)
    for one in curves:
        _check_curve_below_ambient(one, pa)
    out: list[EjectorCurve] = list(curves)
    which = [i for i, h in enumerate(hoses) if not h.free]             # the others: the curve itself
    if not which:
        return out
    batch = _Batch([curves[i] for i in which], [hoses[i] for i in which])
    k = len(which)
    q_leak = leaks[which] * S_PER_MIN / CM3_PER_L                                   # Nl/min
    top = tops_all[which]
    floor = _FLOOR_FRACTION * batch.flow[:, 0]
    rows = np.arange(k)
    dp_max = batch.vac[rows, batch.last]

    # 1. the points where Q_eff has kinks, per configuration; +inf marks "none" and sorts last
    reach = np.asarray(reachable_vacuum_mbar([curves[i] for i in which], leaks[which]), dtype=float)
    inner = np.where(np.arange(batch.vac.shape[1]) < batch.last[:, None], batch.vac, np.inf)
    candidates = np.concatenate([np.zeros((k, 1)), inner, batch.transitions_mbar(), reach[:, None],
                                 dp_max[:, None]], axis=1)
    candidates = np.where((candidates >= 0.0) & (candidates <= dp_max[:, None]), candidates, np.inf)
    candidates = np.sort(candidates, axis=1)
    repeated = np.concatenate([np.zeros((k, 1), dtype=bool), candidates[:, 1:] == candidates[:, :-1]], axis=1)
    valid = np.isfinite(candidates) & ~repeated
    cfg = np.nonzero(valid)[0]                                            # row-major: sorted by (cfg, t)
    t = candidates[valid]
    seg = batch.segment(cfg, t)
    q = batch.curve_nl_min(cfg, seg, t)
    dp = batch.gripper_vacuum_mbar(cfg, pa, t, q)

    # 2. refine: intervals are consecutive points of one configuration
    check = np.flatnonzero(cfg[:-1] == cfg[1:])
    while check.size:
        c = cfg[check]
        t_mid = 0.5 * (t[check] + t[check + 1])
        q_mid = batch.curve_nl_min(c, seg[check], t_mid)
        dp_mid = batch.gripper_vacuum_mbar(c, pa, t_mid, q_mid)
        width = dp[check + 1] - dp[check]
        with np.errstate(invalid="ignore", divide="ignore"):
            q_lin = q[check] + (q[check + 1] - q[check]) * ((dp_mid - dp[check]) / width)
        allowed = tol * np.maximum(np.where(q_mid > q_leak[c], q_mid - q_leak[c], q_mid), floor[c])
        miss = np.abs(q_lin - q_mid)
        cut = ((miss > allowed) & (t_mid > t[check]) & (t_mid < t[check + 1]) & (width > 0.0)
               & (dp[check + 1] > 0.0) & (dp[check] < top[c]))
        if not cut.any():
            break
        with np.errstate(divide="ignore", invalid="ignore"):
            parts = np.ceil(np.sqrt(2.0 * miss[cut] / allowed[cut]))
        parts = np.clip(np.nan_to_num(parts, nan=2.0), 2, _MAX_PARTS).astype(np.intp)
        # a configuration whose table would outgrow max_points stops refining
        grow = np.bincount(c[cut], weights=parts - 1, minlength=k) + np.bincount(cfg, minlength=k)
        allowed_cfg = grow <= max_points
        keep = allowed_cfg[c[cut]]
        left, parts = check[cut][keep], parts[keep]
        if not left.size:
            break
        # the m − 1 inner points of each cut interval, in order: t_l + (t_r − t_l)·i/m, i = 1…m−1
        owner = np.repeat(np.arange(left.size), parts - 1)
        first = np.cumsum(parts - 1) - (parts - 1)
        i = np.arange(owner.size) - first[owner] + 1
        t_new = t[left][owner] + (t[left + 1] - t[left])[owner] * (i / parts[owner])
        c_new, seg_new = cfg[left][owner], seg[left][owner]
        q_new = batch.curve_nl_min(c_new, seg_new, t_new)
        dp_new = batch.gripper_vacuum_mbar(c_new, pa, t_new, q_new)
        where = left[owner] + 1
        t, dp, q = np.insert(t, where, t_new), np.insert(dp, where, dp_new), np.insert(q, where, q_new)
        cfg, seg = np.insert(cfg, where, c_new), np.insert(seg, where, seg_new)
        # the new intervals: each inserted point's own and the one before it
        inserted = where + np.arange(where.size)
        check = np.unique(np.concatenate([inserted - 1, inserted]))

    # 3. per configuration: start at Δp = 0, end exactly at (Δp_max, 0)
    bounds = np.searchsorted(cfg, np.arange(k + 1))
    # the first point above Δp = 0 (never the first of a configuration: Δp(0) = −loss < 0)
    above = bounds[:-1] + np.maximum([np.argmax(dp[bounds[r]:bounds[r + 1]] > 0.0) for r in range(k)], 1)
    q_start = _at_rest(batch, pa, seg[above - 1], t[above - 1], t[above], dp[above - 1], dp[above])
    for r, i in enumerate(which):
        vac_k = np.concatenate([[0.0], dp[above[r]:bounds[r + 1]]])
        flow_k = np.concatenate([[q_start[r]], q[above[r]:bounds[r + 1]]])
        vac_k[-1], flow_k[-1] = dp_max[r], 0.0                             # X = 0 there: p = p_e
        # Δp(t) rises strictly with t (p_e falls, X does not rise); a point rounding onto its neighbour goes
        strict = np.concatenate([[True], vac_k[1:] > vac_k[:-1]])
        out[i] = EjectorCurve(vac_k[strict], np.minimum.accumulate(flow_k[strict]))
    return out


__all__ = ["AIR_DYNAMIC_VISCOSITY_PA_S", "AIR_NORMAL_DENSITY_KG_M3", "BLASIUS_COEFFICIENT",
           "DEFAULT_EFFECTIVE_CURVE_RTOL", "HoseOperatingPoint", "Hoses", "LAMINAR_FRICTION_CONSTANT",
           "MAX_EFFECTIVE_CURVE_POINTS", "TRANSITION_REYNOLDS", "effective_curve", "effective_curves",
           "hose_flow_nl_min", "hose_operating_point", "hose_pressure_drop_mbar", "hoses_from_layout"]

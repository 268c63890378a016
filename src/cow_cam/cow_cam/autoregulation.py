"""McConnell & Payne iterative autoregulation at every outlet (Eq 5, 5b, 6), vectorised.

Units: mmHg, mL, mL/s, mmHg·s/mL. The paper's Eq 5 is garbled; the form implemented here is the
one of docs/model.md ("CAM"), derived as follows. Each outlet drains through arterioles (R_sa,
volume V_sa) then veins (R_v) to P_v. The capillary pressure is P_c = P_v + Q R_v and the
mid-arteriolar pressure P̄ = (P_out + P_c)/2. Relative to the baseline state (Q_0, P_0, with
P_0 = P_v + Q_0 (R_sa,0 + R_v)):

    V_sa = V_sa,0 + C_a,k (P̄_k − P_ic) − C_a,0 (P̄_0 − P_ic)                     (volume)
    R_sa V_sa² = R_sa,0 V_sa,0²,   R_sa = (P_out,k − P_v − Q_{k−1} R_v)/Q_{k−1}    (Poiseuille)

so that, with 2V_sa = C_a,k (P_out,k − 2P_ic + P_v + Q_{k−1}R_v) − C_a,0 (2P_out,0 − 2P_ic −
Q_0 R_sa,0) + 2V_sa,0,

    f(P_out,k) = [(P_out,k − P_v − Q_{k−1} R_v)/Q_{k−1}] · (2V_sa)² − 4 R_sa,0 V_sa,0² = 0   (Eq 5)

The compliance follows the flow error (Eq 5b, constriction with the physical '−' sign):

    C_a = C_a,0 + ½ΔC_a⁺ tanh[(2G_q/ΔC_a⁺)(1 − Q/Q_0)]      Q < Q_0   (dilation)
    C_a = C_a,0 − ½ΔC_a⁻ tanh[(2G_q/ΔC_a⁻)(Q/Q_0 − 1)]      Q > Q_0   (constriction)

On the branch V_sa > 0, P_out > P_v + Q R_v, f is increasing in P_out, so the root is unique and
bracketed: the solver below is a vectorised safeguarded Newton/bisection over all outlets.
Without autoregulation (CAM off, or an 'impaired' territory) the bed is the fixed resistance
R_sa,0 + R_v to P_v. An outlet that no blood can reach (``cut_off``: behind an occlusion with no
collateral) keeps that fixed bed too: it carries no flow, Eq 5 has no root at Q = 0, and the
bed is linear, so its flow enters the Eq 6 iteration undamped.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cow_interfaces.errors import ConfigError, NumericalError
from cow_cam.options import CamOptions


def compliance(q, q0, beds):
    """Eq 5b: arteriolar compliance C_a from the flow error, mL/mmHg (vectorised)."""
    x = q / q0
    dil = beds.C_a0 + 0.5 * beds.dC_plus * np.tanh(
        2.0 * beds.G_q / np.maximum(beds.dC_plus, 1e-300) * (1.0 - x))
    con = beds.C_a0 - 0.5 * beds.dC_minus * np.tanh(
        2.0 * beds.G_q / np.maximum(beds.dC_minus, 1e-300) * (x - 1.0))
    return np.where(x < 1.0, dil, con)


def compliance_derivative(q, q0, beds):
    """dC_a/dQ of Eq 5b (both branches give −(G_q/Q_0) sech²(·), continuous at Q_0)."""
    x = q / q0
    arg = np.where(x < 1.0, 2.0 * beds.G_q / np.maximum(beds.dC_plus, 1e-300) * (1.0 - x),
                   2.0 * beds.G_q / np.maximum(beds.dC_minus, 1e-300) * (x - 1.0))
    return -(beds.G_q / q0) / np.cosh(arg) ** 2


def baseline_pressure(q0, beds):
    """P_0 = P_v + Q_0 (R_sa,0 + R_v): the outlet pressure of the baseline state."""
    return beds.P_v + q0 * (beds.R_sa0 + beds.R_v)


def _volume_terms(p, q, c, q0, p0, beds):
    """(x, y, 2V_sa): arteriolar drop, 2(P̄ − P_ic), twice the arteriolar volume."""
    x = p - beds.P_v - q * beds.R_v
    y = p - 2.0 * beds.P_ic + beds.P_v + q * beds.R_v
    k = beds.C_a0 * (2.0 * p0 - 2.0 * beds.P_ic - q0 * beds.R_sa0) - 2.0 * beds.V_sa0
    return x, y, c * y - k


def eq5_residual(p, q, c, q0, p0, beds):
    """f(P_out) of Eq 5."""
    x, _, w = _volume_terms(p, q, c, q0, p0, beds)
    return x / q * w ** 2 - 4.0 * beds.R_sa0 * beds.V_sa0 ** 2


def solve_outlet_pressure(q, q0, p0, beds, c=None, tol=1e-12, max_iter=200):
    """Root of Eq 5 for every outlet at flows q (mL/s) → P_out (mmHg).

    Raises NumericalError naming the first outlet without a root (q ≤ 0, C_a ≤ 0)."""
    q = np.asarray(q, dtype=float)
    c = compliance(q, q0, beds) if c is None else c
    bad = ~((q > 0) & (c > 0) & np.isfinite(q))
    if np.any(bad):
        j = int(np.flatnonzero(bad)[0])
        raise NumericalError(f"CAM: outlet {j} has no Eq 5 root (Q = {q[j]:.4g} mL/s, "
                             f"C_a = {c[j]:.4g} mL/mmHg; both must be > 0)")
    # lower end of the valid branch: arteriolar drop > 0 and volume > 0
    k = beds.C_a0 * (2.0 * p0 - 2.0 * beds.P_ic - q0 * beds.R_sa0) - 2.0 * beds.V_sa0
    p_x0 = beds.P_v + q * beds.R_v
    p_v0 = (k / c) + 2.0 * beds.P_ic - beds.P_v - q * beds.R_v
    lo = np.maximum(p_x0, p_v0)
    # upper end: double the excess over lo until f > 0
    hi = lo + np.maximum(1.0, q * (beds.R_sa0 + beds.R_v))
    for _ in range(200):
        f_hi = eq5_residual(hi, q, c, q0, p0, beds)
        if np.all(f_hi > 0):
            break
        hi = np.where(f_hi > 0, hi, lo + 2.0 * (hi - lo))
    else:
        j = int(np.flatnonzero(~(eq5_residual(hi, q, c, q0, p0, beds) > 0))[0])
        raise NumericalError(f"CAM: no bracket for the Eq 5 root at outlet {j}")
    p = 0.5 * (lo + hi)
    for _ in range(max_iter):
        x, y, w = _volume_terms(p, q, c, q0, p0, beds)
        f = x / q * w ** 2 - 4.0 * beds.R_sa0 * beds.V_sa0 ** 2
        lo = np.where(f < 0, p, lo)
        hi = np.where(f > 0, p, hi)
        dfdp = w ** 2 / q + 2.0 * x / q * w * c
        step = np.where(dfdp > 0, f / np.where(dfdp > 0, dfdp, 1.0), 0.0)
        p_new = p - step
        outside = ~((p_new > lo) & (p_new < hi)) | (dfdp <= 0)
        p_new = np.where(outside, 0.5 * (lo + hi), p_new)
        done = np.abs(p_new - p) <= tol * np.maximum(1.0, np.abs(p))
        p = p_new
        if np.all(done):
            break
    else:
        raise NumericalError("CAM: Eq 5 root finder did not converge")
    return p


def outlet_pressure_slope(p, q, c, q0, p0, beds):
    """dP_out/dQ along the Eq 5 root including C_a(Q): implicit differentiation of f = 0."""
    x, y, w = _volume_terms(p, q, c, q0, p0, beds)
    dc = compliance_derivative(q, q0, beds)
    f_p = w ** 2 / q + 2.0 * x / q * w * c
    f_q = (-beds.R_v * q - x) / q ** 2 * w ** 2 + 2.0 * x / q * w * (dc * y + c * beds.R_v)
    return -f_q / f_p


@dataclass
class CamUpdate:
    """One Eq 5 update of every outlet, given the flows of the previous network solve."""

    p_out: np.ndarray       # P_out,k, mmHg
    slope: np.ndarray       # dP_out/dQ at q (Newton linearisation), mmHg·s/mL
    resistance: np.ndarray  # instantaneous bed resistance R_sa + R_v, mmHg·s/mL
    q: np.ndarray           # Q_{k−1}: the linearisation point, mL/s
    compliance: np.ndarray  # C_a,k, mL/mmHg
    volume: np.ndarray      # V_sa, mL
    r_sa: np.ndarray        # R_sa, mmHg·s/mL


class Autoregulation:
    """All outlets' beds; :meth:`update` is one application of Eq 5 for given flows."""

    def __init__(self, beds, q0, enabled=True, cut_off=None):
        self.beds = beds
        self.q0 = np.asarray(q0, dtype=float)
        if self.q0.shape != (len(beds),) or np.any(~(self.q0 > 0)):
            raise NumericalError("CAM: set-point flows Q_0 must be > 0 for every outlet")
        self.p0 = baseline_pressure(self.q0, beds)
        self.cut_off = (np.zeros(len(beds), bool) if cut_off is None
                        else np.asarray(cut_off, bool))
        self.active = np.asarray(~beds.impaired, bool) & bool(enabled) & ~self.cut_off
        # the outlets whose bed has an Eq 5 (C_a > 0); a fixed outlet model (an external
        # carotid's bed, cow_cam.territories.fixed_bed) has none and stays on its fixed law
        has_eq5 = np.asarray(beds.C_a0) > 0
        self.eq5 = np.flatnonzero(has_eq5)
        if np.any(self.active & ~has_eq5):
            j = int(np.flatnonzero(self.active & ~has_eq5)[0])
            raise ConfigError(f"cam: territory {beds.territory[j]}: C_a0 = 0 leaves Eq 5 "
                              f"without a root (outlet {j}); it must be > 0")

    def unperfused(self, q, p_outlet) -> np.ndarray:
        """The live outlets whose state leaves no room for the bed: an outlet pressure not above
        the venous pressure P_v and no forward flow (a mask)."""
        return (~(np.asarray(p_outlet) > self.beds.P_v) & ~(np.asarray(q) > 0)
                & ~self.cut_off)

    def fixed(self, q) -> CamUpdate:
        """The baseline bed R_sa,0 + R_v (no autoregulation)."""
        b = self.beds
        r = b.R_bed0
        return CamUpdate(b.P_v + q * r, r.copy(), r.copy(), q, b.C_a0.copy(), b.V_sa0.copy(),
                         b.R_sa0.copy())

    def update(self, q) -> CamUpdate:
        q = np.asarray(q, dtype=float)
        out = self.fixed(q)
        if not np.any(self.active):
            return out
        e = self.eq5
        b = self.beds.take(e)
        q0, p0 = self.q0[e], self.p0[e]
        q = np.where(self.cut_off, self.q0, q)[e]  # cut off: Eq 5 at Q_0 there, not used
        c = compliance(q, q0, b)
        p = solve_outlet_pressure(q, q0, p0, b, c)
        slope = outlet_pressure_slope(p, q, c, q0, p0, b)
        r_sa = (p - b.P_v - q * b.R_v) / q
        _, _, w = _volume_terms(p, q, c, q0, p0, b)
        a = self.active[e]
        out.p_out[e] = np.where(a, p, out.p_out[e])
        out.slope[e] = np.where(a, np.maximum(slope, 1e-6 * b.R_bed0), out.slope[e])
        out.r_sa[e] = np.where(a, r_sa, out.r_sa[e])
        out.resistance = out.r_sa + self.beds.R_v
        out.compliance[e] = np.where(a, c, out.compliance[e])
        out.volume[e] = np.where(a, 0.5 * w, out.volume[e])
        return out


#: the scenario's cam section at its defaults: the iteration's defaults are its options' (one
#: place for each, cow_cam.options)
_CAM = CamOptions()


#: network solves in a row an outlet may be without pressure head and forward flow before the
#: CAM gives up on it (Eq6Iteration.check_state)
UNPERFUSED_STEPS = 5


class Eq6Iteration:
    """The outlet-pressure iteration of Eq 6, one step per network solve.

    Step k receives the outlet flows Q_N the network obtained with the previous bed law, picks
    the next linearisation point Q_k = Q_{k−1} + θ (Q_N − Q_{k−1}) with θ ≤ 1 limiting the
    relative flow change to ``trust`` (a trust region: the Eq 5 curve P(Q) is S-shaped, steep
    at Q_0 and flat on either side, and undamped Newton can cycle), applies Eq 5 at Q_k and
    returns the bed law linearised there. Converged when max |P_out,k − P_out,k−1| < ε (Eq 6)
    with an undamped step."""

    def __init__(self, auto: Autoregulation, tolerance=_CAM.tolerance_mmHg,
                 max_iterations=_CAM.max_iterations, trust=_CAM.trust_region,
                 first_at_zero_flow=False):
        if not tolerance > 0:
            raise ValueError("tolerance must be > 0")
        self.auto = auto
        self.tolerance = tolerance
        self.max_iterations = int(max_iterations)
        # fixed beds are linear: the first network solve is exact, no damping needed
        self.trust = trust if np.any(auto.active) else np.inf
        self.k = 0
        self.q = auto.q0.copy()
        # the first bed law: Eq 5 at Q_0, or the fixed beds at Q_0 — or, when Q_0 is not known
        # yet (set-point mode: the run that determines it), at zero flow, where P_outlet is the
        # venous pressure P_v (linear beds: the same law at any point, and a pressure that is
        # one: the bed law at Q = 1 mL/s gave 220–833 mmHg on the mmHg topic)
        self.last = (auto.update(self.q) if np.any(auto.active) else
                     auto.fixed(np.zeros_like(self.q) if first_at_zero_flow else self.q))
        self.residual = np.inf
        self.converged = False
        self.unperfused_for = np.zeros(len(self.q), np.int64)

    def check_state(self, q_network, p_outlet):
        """The network's outlet state must leave room for the bed (Autoregulation.unperfused).
        An outlet without it for ``UNPERFUSED_STEPS`` network solves in a row cannot be
        perfused: a one-line NumericalError names the territory (a state the run reached, not
        its input). Fewer is a passing state of the Newton linearisation — the law of the last
        step evaluated far from its point, e.g. after an occlusion, or behind a stenosis that
        leaves an outlet under a hundredth of the median outlet's flow (it drew −3·10⁻⁴ mL/s
        at −12 mmHg for two solves, then converged to +6·10⁻⁴ mL/s at 12 mmHg) — which the
        trust region keeps away from the linearisation point, and is left to the next step."""
        bad = self.auto.unperfused(q_network, p_outlet)
        self.unperfused_for = np.where(bad, self.unperfused_for + 1, 0)
        if np.any(self.unperfused_for >= UNPERFUSED_STEPS):
            j = int(np.argmax(self.unperfused_for))
            b = self.auto.beds
            raise NumericalError(f"cam: territory {b.territory[j]}: venous pressure "
                                 f"P_v = {b.P_v[j]:g} mmHg is not below the outlet pressure "
                                 f"{float(p_outlet[j]):.4g} mmHg and no blood flows in (outlet "
                                 f"{j}, {UNPERFUSED_STEPS} network solves in a row)")

    def initial(self) -> CamUpdate:
        """Bed law of iteration 0, linearised at the set-points Q_0."""
        return self.last

    def step(self, q_network) -> CamUpdate:
        q_network = np.asarray(q_network, dtype=float)
        if q_network.shape != self.q.shape or not np.all(np.isfinite(q_network)):
            raise NumericalError("CAM: outlet flows of the network have the wrong shape or "
                                 "are not finite")
        cut = self.auto.cut_off
        live = ~cut
        rel = np.max(np.abs(q_network[live] / self.q[live] - 1.0), initial=0.0)
        theta = min(1.0, self.trust / rel) if rel > 0 else 1.0
        self.theta = theta
        q = self.q + theta * (q_network - self.q)
        # cut-off outlets: fixed beds without flow, undamped, round-off clipped
        q = np.where(cut, np.maximum(q_network, 0.0), q)
        if np.any((q <= 0) & live):
            j = int(np.flatnonzero((q <= 0) & live)[0])
            raise NumericalError(f"CAM: outlet {j} flow {q[j]:.4g} mL/s is not positive; Eq 5 "
                                 f"needs forward flow")
        new = self.auto.update(q)
        diff = np.abs(new.p_out - self.last.p_out)
        self.residual = float(np.max(diff))
        self.worst_outlet = int(np.argmax(diff))
        self.k += 1
        self.q = q
        self.last = new
        self.converged = bool(self.residual < self.tolerance and theta == 1.0)
        return new

"""Time-varying elastance of the four chambers (Eq 4, Appendix A Eq B1–B2, Table A1).

    P_cm = (E_A e(t) + E_B)(V_cm − V_0) + S_v dV_cm/dt,   S_v = 0.0005 s/mL · P_cm     (Eq 4)

With S_v proportional to P, the chamber pressure is P = E(t)(V − V₀) / (1 − k dV/dt),
k = 0.0005 s/mL (mmHg, mL, s).

Ventricles (Eq B2), with τ_vcp the contraction and τ_vrp the relaxation duration:
    e_v = ½[1 − cos(π t/τ_vcp)]                 0 ≤ t ≤ τ_vcp
        = ½[1 + cos(π (t − τ_vcp)/τ_vrp)]       τ_vcp < t ≤ τ_vcp + τ_vrp
        = 0                                     otherwise
Atria (Eq B1), contraction from t_ac for τ_acp, relaxation from t_ar for τ_arp, wrapping
around the end of the cycle τ:
    e_a = ½{1 + cos[π (t + τ − t_ar)/τ_arp]}    0 ≤ t ≤ t_ar + τ_arp − τ
        = 0                                     t_ar + τ_arp − τ < t ≤ t_ac
        = ½{1 − cos[π (t − t_ac)/τ_acp]}        t_ac < t ≤ t_ac + τ_acp
        = ½{1 + cos[π (t − t_ar)/τ_arp]}        t_ac + τ_acp < t ≤ τ
Times are those of Table A1 for τ = 1 s and scale with the period.
"""
from __future__ import annotations

import math

from numba import njit


@njit(cache=True)
def e_ventricle(t, tau, t_cp, t_rp):
    t = t % tau
    if t <= t_cp:
        return 0.5 * (1.0 - math.cos(math.pi * t / t_cp))
    if t <= t_cp + t_rp:
        return 0.5 * (1.0 + math.cos(math.pi * (t - t_cp) / t_rp))
    return 0.0


@njit(cache=True)
def e_atrium(t, tau, t_ac, t_cp, t_ar, t_rp):
    t = t % tau
    if t <= t_ar + t_rp - tau:
        return 0.5 * (1.0 + math.cos(math.pi * (t + tau - t_ar) / t_rp))
    if t <= t_ac:
        return 0.0
    if t <= t_ac + t_cp:
        return 0.5 * (1.0 - math.cos(math.pi * (t - t_ac) / t_cp))
    return 0.5 * (1.0 + math.cos(math.pi * (t - t_ar) / t_rp))

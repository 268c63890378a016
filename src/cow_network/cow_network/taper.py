"""Tapered segments: a radius that varies along the centreline (docs/network-format.md).

A segment's radius profile is a list of knots (s, r) — distance from its 'from' node and
radius, both in m — with r linear in s between them; a uniform segment is [(0, r), (L, r)].

Eq 1 integrated over the taper (Poiseuille in each cross-section):

    R = (8μ/π) ∫₀ᴸ dx / r(x)⁴,   and on a linear piece from (s₀, r₀) to (s₁, r₁)
    ∫ dx / r⁴ = (s₁ − s₀) (r₀² + r₀r₁ + r₁²) / (3 r₀³ r₁³)

(the closed form of (s₁ − s₀)(r₀⁻³ − r₁⁻³)/(3(r₁ − r₀)), without its 0/0 at r₀ = r₁, where it
is (s₁ − s₀)/r⁴). Units: m, Pa·s → mmHg·s/mL."""
from __future__ import annotations

import numpy as np

from cow_interfaces.units import ML_M3, MMHG_PA


def inverse_fourth_integral(knots) -> float:
    """∫ dx / r(x)⁴ over a piecewise-linear profile [(s, r)], m⁻³."""
    s = np.array([k[0] for k in knots], float)
    r = np.array([k[1] for k in knots], float)
    r0, r1, ds = r[:-1], r[1:], np.diff(s)
    return float(np.sum(ds * (r0 * r0 + r0 * r1 + r1 * r1) / (3.0 * r0 ** 3 * r1 ** 3)))


def tapered_resistance(knots, viscosity) -> float:
    """Eq 1 integrated over the taper, mmHg·s/mL."""
    return 8.0 * viscosity / np.pi * inverse_fourth_integral(knots) * ML_M3 / MMHG_PA


def radius_at(knots, x):
    """r(x) of the profile (x in m, clipped to the segment)."""
    s = np.array([k[0] for k in knots], float)
    r = np.array([k[1] for k in knots], float)
    return np.interp(x, s, r)


def equivalent_radius(knots) -> float:
    """The uniform radius with the same Eq 1 resistance over the same length."""
    length = knots[-1][0] - knots[0][0]
    return float((length / inverse_fourth_integral(knots)) ** 0.25)


def half_angle_deg(knots) -> float:
    """The steepest wall angle of the profile, atan(|Δr|/Δs) of its steepest piece, degrees (0
    for a uniform segment): the half-angle of the diffuser (or nozzle) the taper is."""
    s = np.array([k[0] for k in knots], float)
    r = np.array([k[1] for k in knots], float)
    return float(np.degrees(np.arctan(np.max(np.abs(np.diff(r)) / np.diff(s)))))

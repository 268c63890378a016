"""Tube laws of the 1D model (Eq 8, third line) and what the scheme needs from them.
SI units (Pa, m², m/s, kg/m³).

law 0 — the paper's (linear in A):   P = P_ref + β (A − A_0),          β = 4√π E h / (3 A_0^{3/2})
law 1 — the standard √A law:         P = P_ref + β (√A − √A_0)/A_0,   β = 4√π E h / 3

with P_ref = P_e + P_0. For each law:

* pressure p(A), its inverse area(P);
* wave speed c = √(A/ρ · dP/dA):  law 0: √(β A/ρ);  law 1: √(β √A / (2 ρ A_0));
* the flux term B(A) = (1/ρ) ∫ A dP/dA dA of the conservative momentum equation (up to a constant)
  ∂Q/∂t + ∂/∂x (Q²/A + B) = −(8πμ/ρ) Q/A:
  law 0: β A²/(2ρ);  law 1: β A^{3/2}/(3 ρ A_0);
* the Riemann-invariant function Φ(A) = ∫_{A_0}^{A} c/A' dA' (W± = u ± Φ):
  law 0: 2√(β/ρ) (√A − √A_0);  law 1: 4 (c(A) − c(A_0)).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

PAPER = 0
SQRT = 1
LAWS = {"paper": PAPER, "sqrt": SQRT}


def beta(law: int, youngs_modulus, wall_thickness, area0):
    """β of the chosen law (vectorised)."""
    e_h = np.asarray(youngs_modulus) * np.asarray(wall_thickness)
    if law == PAPER:
        return 4.0 * math.sqrt(math.pi) * e_h / (3.0 * np.asarray(area0) ** 1.5)
    return 4.0 * math.sqrt(math.pi) * e_h / 3.0


# The compiled laws are plain numba functions, not inline="always": the kernels call them from
# dozens of places, and numba's IR inlining copied their IR into every one (a 1D compile of
# ~120 s on a clean cache, ~60 % of it in copy.deepcopy of IR, against ~36 s now). LLVM inlines
# them into the kernels all the same: the same IEEE operations, the same bits (checked on every
# shipped scenario and the 1D benchmark cases), and no measurable change of the kernels' speed.
@njit(cache=True, error_model="numpy")
def pressure(law, a, a0, b, p_ref):
    if law == 0:
        return p_ref + b * (a - a0)
    return p_ref + b * (math.sqrt(a) - math.sqrt(a0)) / a0


@njit(cache=True, error_model="numpy")
def compliance(law, a0, b):
    """The constant of the inverse tube law: 1/β in m²/Pa (law 0: A = A₀ + (P − P_ref)/β) or
    A₀/β in m/Pa (law 1: √A = √A₀ + (P − P_ref) A₀/β)."""
    return 1.0 / b if law == 0 else a0 / b


@njit(cache=True, error_model="numpy")
def area_c(law, p, a0, cmp, p_ref):
    """Inverse tube law with the compliance cmp = compliance(law, a0, β) given (a compiled
    time loop computes it once per segment instead of dividing every step); clipped at a small
    positive area (a collapsed tube is a failure the caller detects, not a NaN)."""
    if law == 0:
        a = a0 + (p - p_ref) * cmp
    else:
        s = math.sqrt(a0) + (p - p_ref) * cmp
        a = s * s if s > 0.0 else 0.0
    return a if a > 1e-6 * a0 else 1e-6 * a0


@njit(cache=True, error_model="numpy")
def area(law, p, a0, b, p_ref):
    """Inverse tube law A(P)."""
    return area_c(law, p, a0, compliance(law, a0, b), p_ref)


@njit(cache=True, error_model="numpy")
def shift_areas(law, a, a0, b, dp):
    """Every node's area moved to its tube law at P(A) + ΔP (arrays per node, in place): the
    laws' P(A) and A(P) above, node by node."""
    for i in range(a.shape[0]):
        a[i] = area(law, pressure(law, a[i], a0[i], b[i], 0.0) + dp[i], a0[i], b[i], 0.0)


@njit(cache=True, error_model="numpy")
def dpda(law, a, a0, b):
    if law == 0:
        return b
    return b / (2.0 * a0 * math.sqrt(a))


@njit(cache=True, error_model="numpy")
def wave_speed(law, a, a0, b, rho):
    if law == 0:
        return math.sqrt(b * a / rho)
    return math.sqrt(b * math.sqrt(a) / (2.0 * rho * a0))


@njit(cache=True, error_model="numpy")
def flux_b(law, a, a0, b, rho):
    """B(A) up to an additive constant (only its differences enter the scheme)."""
    if law == 0:
        return b * (a * a) / (2.0 * rho)
    return b * (a * math.sqrt(a)) / (3.0 * rho * a0)


@njit(cache=True, error_model="numpy")
def phi(law, a, a0, b, rho):
    if law == 0:
        return 2.0 * math.sqrt(b / rho) * (math.sqrt(a) - math.sqrt(a0))
    return 4.0 * (wave_speed(law, a, a0, b, rho) - wave_speed(law, a0, a0, b, rho))


@njit(cache=True, error_model="numpy")
def area_from_phi(law, f, a0, b, rho):
    """Inverse of Φ (used by the junction and flow boundary conditions)."""
    if law == 0:
        s = math.sqrt(a0) + f / (2.0 * math.sqrt(b / rho))
        return s * s if s > 0.0 else 1e-6 * a0
    c0 = wave_speed(law, a0, a0, b, rho)
    c = c0 + f / 4.0
    if c <= 0.0:
        return 1e-6 * a0
    # c = sqrt(b sqrt(A)/(2 rho a0))  →  sqrt(A) = 2 rho a0 c² / b
    s = 2.0 * rho * a0 * c * c / b
    return s * s

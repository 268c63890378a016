"""Young–Tsai stenosis (Eq 11–12), as reformulated by Liang et al. 2011.

Pressure drop across a stenosis of length L_s and throat diameter D_s in a vessel of healthy
diameter D_0 (areas A_0, A_s):

    ΔP = K_v μ / (A_0 D_0) · Q + K_t ρ / (2 A_0²) · (A_0/A_s − 1)² · |Q| Q  [+ K_u ρ L_s / A_0 · dQ/dt]

    K_v = 32 (0.83 L_s + 1.64 D_s) A_0² / (D_0 A_s²),  K_t = 1.52,  K_u = 1.2     (Eq 11)
    R_s = (D_0 − D_s) / D_0 · 100 %                                              (Eq 12)

The stenosis is inserted in its segment as the *excess* drop over the healthy vessel,
ΔP_s(Q; D_s) − ΔP_s(Q; D_0): it vanishes at R_s = 0 (so a 0 % stenosis reproduces the healthy run
exactly) and grows monotonically with R_s. The healthy part of the segment keeps its Poiseuille
(or 1D, Eq 9) resistance. See docs/model.md for the derivation.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cow_interfaces.errors import ConfigError
from cow_interfaces.units import MMHG_PA, ML_M3

K_T = 1.52
K_U = 1.2
MAX_SEVERITY_PCT = 99.0


@dataclass(frozen=True)
class Stenosis:
    segment: str            # segment id or label
    severity_pct: float     # R_s, Eq 12
    length: float           # L_s, m

    def __post_init__(self):
        if not (0.0 <= self.severity_pct <= MAX_SEVERITY_PCT):
            raise ConfigError(f"stenosis on '{self.segment}': severity {self.severity_pct} % "
                              f"outside 0-{MAX_SEVERITY_PCT:g} %")
        if not (self.length > 0):
            raise ConfigError(f"stenosis on '{self.segment}': length must be > 0")


def severity_from_diameters(d0, ds):
    """Eq 12: R_s = (D_0 − D_s)/D_0 · 100 %."""
    return (d0 - ds) / d0 * 100.0


def throat_diameter(d0, severity_pct):
    """Inverse of Eq 12."""
    return d0 * (1.0 - severity_pct / 100.0)


def young_tsai_coefficients(radius, length_s, severity_pct, density, viscosity):
    """(a, b) of ΔP = a Q + b |Q| Q for the full Young–Tsai element (Eq 11), mmHg, mL/s."""
    d0 = 2.0 * radius
    ds = throat_diameter(d0, severity_pct)
    a0 = np.pi * d0 ** 2 / 4.0
    a_s = np.pi * ds ** 2 / 4.0
    k_v = 32.0 * (0.83 * length_s + 1.64 * ds) * a0 ** 2 / (d0 * a_s ** 2)
    a_si = k_v * viscosity / (a0 * d0)                            # Pa·s/m³
    b_si = K_T * density / (2.0 * a0 ** 2) * (a0 / a_s - 1.0) ** 2  # Pa·s²/m⁶
    a = a_si * ML_M3 / MMHG_PA
    b = b_si * ML_M3 ** 2 / MMHG_PA
    return a, b


def excess_coefficients(radius, length_s, severity_pct, density, viscosity):
    """(a, b) of the excess drop ΔP_s(Q; D_s) − ΔP_s(Q; D_0) inserted in the segment."""
    a_s, b_s = young_tsai_coefficients(radius, length_s, severity_pct, density, viscosity)
    a_0, _ = young_tsai_coefficients(radius, length_s, 0.0, density, viscosity)
    return a_s - a_0, b_s


def inertance(radius, length_s, density):
    """K_u ρ L_s / A_0 in mmHg·s²/mL (the optional inertial term of Eq 11)."""
    a0 = np.pi * radius ** 2
    return K_U * density * length_s / a0 * ML_M3 / MMHG_PA


def effective_resistance(a, b, q):
    """Eq 11 as a resistance: R_eff(Q) = ΔP/Q = a + b |Q|."""
    return a + b * np.abs(q)

"""The network model the network node drives: 0D solves with outlet bed laws from the CAM,
flow-dependent stenosis resistances, and the 0D–1D resistance update.

Units: mmHg, mL/s, mmHg·s/mL; waveforms are sampled uniformly over one cardiac cycle.

A solve has two parts (docs/model.md, "0D solve"):

1. the cycle-mean problem, where the CAM's bed law enters linearised (P_j = P_out,j +
   dP/dQ_j (Q_j − Q_lin,j): one Newton step of the Eq 6 iteration) and every stenosed segment
   carries its Eq 11 resistance, solved by Newton on ΔP_s = a Q + b |Q| Q;
2. the pulsatile problem for all samples of the cycle at once, with each outlet a resistance
   R_bed,j (the bed's instantaneous resistance) to the pressure that reproduces the mean
   solution, and each stenosis at its secant resistance a + b|Q̄| (Eq 11 as R_eff(Q̄)).

Because both problems are linear with the same matrix structure, the mean of the pulsatile
solution equals the mean solution exactly.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cow_interfaces.errors import ConfigError, NumericalError
from cow_interfaces.options import build
from cow_network.options import StenosisOptions
from cow_network.stenosis import Stenosis, excess_coefficients
from cow_network.zerod import (ZeroDNetwork, segment_resistances, solve_periodic,
                               windkessel_impedance)


@dataclass
class BedLaw:
    """Outlet boundary condition sent by the CAM node (one entry per outlet)."""

    p_out: np.ndarray        # P_out,k, mmHg
    slope: np.ndarray        # dP_out/dQ at q_lin, mmHg·s/mL
    resistance: np.ndarray   # instantaneous bed resistance, mmHg·s/mL
    q_lin: np.ndarray        # linearisation flow, mL/s
    compliance: np.ndarray | None = None   # the bed's arteriolar compliance C_a, mL/mmHg

    @classmethod
    def fixed(cls, p_v, resistance, q_lin=None, compliance=None):
        r = np.asarray(resistance, float)
        q = np.ones_like(r) if q_lin is None else np.asarray(q_lin, float)
        c = None if compliance is None else np.asarray(compliance, float)
        return cls(np.asarray(p_v, float) + r * q, r.copy(), r.copy(), q, c)


@dataclass
class MeanState:
    flow: np.ndarray          # (segments,) mL/s
    pressure: np.ndarray      # (nodes,) mmHg
    outlet_flow: np.ndarray   # (outlets,)
    outlet_pressure: np.ndarray
    inflow: float
    resistance: np.ndarray    # effective segment resistances incl. stenoses (secant)
    stenosis_iterations: int
    residual: float


@dataclass
class CycleState:
    flow: np.ndarray          # (segments, nt)
    pressure: np.ndarray      # (nodes, nt)
    outlet_flow: np.ndarray   # (outlets, nt)
    inflow: np.ndarray        # (nt,)
    residual: float


class NetworkModel:
    def __init__(self, net, stenoses=()):
        self.net = net
        self.zerod = ZeroDNetwork(net)
        self.base_resistance = segment_resistances(net)       # Eq 1
        self.resistance = self.base_resistance.copy()          # updated by Eq 9
        self.seg_index = net.segment_index
        self.sink_nodes = np.array([net.node_index[k.node] for k in net.sinks])
        #: (outlet index, model) of the outlets with a three-element Windkessel
        self.windkessels = [(j, k.model) for j, k in enumerate(net.sinks)
                            if k.model is not None and k.model["kind"] == "windkessel"]
        self.stenoses = []
        for st in stenoses:
            if not net.has_segment(st.segment):
                raise net.unknown_segment(st.segment, "stenosis")
            seg = net.segment(st.segment)
            if seg.model in ("occluded", "collateral"):
                raise ConfigError(f"stenosis on '{seg.name}': the segment is "
                                  f"{'occluded' if seg.model == 'occluded' else 'a collateral'}")
            if st.length > seg.length:
                raise ConfigError(f"stenosis on '{seg.name}': length {st.length * 1e3:.3g} mm "
                                  f"exceeds the segment length {seg.length * 1e3:.3g} mm")
            a, b = excess_coefficients(seg.radius, st.length, st.severity_pct, net.density,
                                       net.viscosity)
            self.stenoses.append((self.seg_index[seg.id], a, b))

    @property
    def n_outlets(self):
        return len(self.net.sinks)

    def stenosis_extra(self, q_mean):
        """Secant stenosis resistances a + b|Q̄| (Eq 11) added to the segment resistances."""
        extra = np.zeros_like(self.resistance)
        for i, a, b in self.stenoses:
            extra[i] += a + b * abs(q_mean[i])
        return extra

    def mean_inlets(self, nt=None):
        """The prescribed inflows' cycle means (P_in, Q_in) as loads of the mean solve: the
        mean of the nt samples the cycle solve uses (so the two agree), or (nt None) of the
        waveforms; None without prescribed inflows."""
        zd = self.zerod
        if not zd.has_inlets:
            return None
        return tuple(np.array([c.mean(nt) for _, c in group]).reshape(-1, 1)
                     for group in (zd.p_inlets, zd.q_inlets))

    def solve_mean(self, p_aortic_mean: float, bed: BedLaw, q_guess=None, tol=1e-10,
                   max_iter=100, nt=None) -> MeanState:
        """Cycle-mean solve with the linearised bed law and Newton on the stenoses; ``nt``: the
        samples per cycle of the cycle solve to come (the prescribed inflows' means)."""
        intercept = bed.p_out - bed.slope * bed.q_lin
        inlets = self.mean_inlets(nt)
        q = np.zeros(len(self.resistance)) if q_guess is None else np.array(q_guess, float)
        it = 0
        for it in range(1, max_iter + 1):
            r = self.resistance.copy()
            offsets = np.zeros_like(r)
            for i, a, b in self.stenoses:       # ΔP = aQ + b|Q|Q linearised at q[i]
                r[i] += a + 2.0 * b * abs(q[i])
                offsets[i] = -b * abs(q[i]) * q[i]
            self.zerod.factor(r, bed.slope)
            sol = self.zerod.solve(np.array([p_aortic_mean]), intercept,
                                   offsets if self.stenoses else None, inlets)
            q_new = sol.flow[:, 0]
            if not self.stenoses:
                q = q_new
                break
            change = np.max(np.abs(q_new - q)) / max(np.max(np.abs(q_new)), 1e-12)
            q = q_new
            if change < tol:
                break
        else:
            raise NumericalError(f"network: stenosis Newton iteration did not converge in "
                                 f"{max_iter} iterations")
        r_eff = self.resistance + self.stenosis_extra(q)
        return MeanState(q, sol.pressure[:, 0], sol.outlet_flow[:, 0],
                         sol.pressure[self.sink_nodes, 0], float(sol.inflow[0]), r_eff, it,
                         sol.residual)

    def solve_cycle(self, p_aortic: np.ndarray, bed: BedLaw, mean: MeanState,
                    period: float | None = None) -> CycleState:
        """Pulsatile solve of all samples at once, consistent with ``mean``. Outlets with a
        three-element Windkessel (the network file's outlet model) make the beds frequency
        dependent: the cycle is then solved harmonic by harmonic (zerod.solve_periodic; the
        mean is the same), which needs the cardiac ``period`` (s)."""
        r_bed = np.asarray(bed.resistance, float)
        intercept = mean.outlet_pressure - r_bed * mean.outlet_flow
        inlets = self.zerod.inlet_loads(len(p_aortic)) if self.zerod.has_inlets else None
        if self.windkessels:
            if not period:
                raise ConfigError("network: Windkessel outlets need the cycle's period")
            nt = len(p_aortic)
            omega = 2.0 * np.pi * np.fft.rfftfreq(nt, d=period / nt)
            z = np.repeat(r_bed[:, None].astype(complex), len(omega), axis=1)
            for j, m in self.windkessels:
                z[j] = windkessel_impedance(m["R1"], m["C"], m["R2"], omega)
            sol = solve_periodic(self.zerod, mean.resistance, p_aortic, z, intercept, inlets)
        else:
            self.zerod.factor(mean.resistance, r_bed)
            sol = self.zerod.solve(p_aortic, intercept, inlets=inlets)
        return CycleState(sol.flow, sol.pressure, sol.outlet_flow, sol.inflow, sol.residual)

    def update_resistance(self, r_eff_1d, gamma, mask=None):
        """Eq 9: R^{n+1} = (1 − γ) R^n + γ R^eff for the 1D segments (mask)."""
        if not 0.0 < gamma <= 1.0:
            raise ConfigError(f"oned.gamma must be in (0, 1] (got {gamma})")
        r_new = self.resistance.copy()
        m = np.ones_like(r_new, bool) if mask is None else mask
        r_new[m] = (1.0 - gamma) * self.resistance[m] + gamma * r_eff_1d[m]
        if not np.all(np.isfinite(r_new) & (r_new > 0)):
            bad = int(np.flatnonzero(~(np.isfinite(r_new) & (r_new > 0)))[0])
            raise NumericalError(f"network: Eq 9 update gave an invalid resistance in "
                                 f"segment '{self.net.segments[bad].name}'")
        self.resistance = r_new


def parse_stenoses(items, where="stenosis"):
    """The stenoses of a scenario — its ``stenosis`` list (mappings or typed
    cow_network.options.StenosisOptions) — as the model's Stenosis objects (L_s in m)."""
    if items is None:
        return []
    if isinstance(items, (str, bytes, dict)) or not hasattr(items, "__iter__"):
        raise ConfigError(f"{where}: must be a list")
    out = []
    for i, it in enumerate(items):
        w = f"{where}[{i}]"
        opt = it if isinstance(it, StenosisOptions) else build(StenosisOptions, w, it)
        try:
            out.append(Stenosis(opt.segment, opt.severity_pct, opt.length_mm * 1e-3))
        except ConfigError as exc:
            raise ConfigError(f"{w}: {exc}") from None
    return out

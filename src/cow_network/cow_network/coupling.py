"""0D–1D coupling (Section 2.1.4): the 0D nodal pressures drive every 1D segment over one cycle;
the segments' effective resistances update the 0D network (Eq 9); J_n measures how much two
consecutive cycles differ (Eq 10).

* Eq 9:  R^{n+1} = (1 − γ) R^n + γ R^{eff,n},  R^eff = ∫₀ˡ 8πμ/A(x,t)² dx, averaged over the
  cycle (the 0D network is resistive, so one resistance per segment and cycle: the network
  matrix is factorised once per cycle).
* Eq 10: J_n = (1/|N|) Σ_ω [max_t |Q_ω^n − Q_ω^{n−1}| / max_t |Q_ω^{n−1}|
                            + max_t |A_ω^n − A_ω^{n−1}| / max_t |A_ω^{n−1}|],
  with Q_ω, A_ω at each segment's middle node. Segments that carry almost no flow (a
  communicating artery of a symmetric circle) would make the flow ratio 0/0: the denominator is
  floored at 10⁻³ of the largest segment flow of the network.
* Reference state: with ``reference: initial`` (default), P_0 of the tube law is the 0D pressure
  of the segment at the start of the first coupled cycle, so the paper's initial condition
  A(x, 0) = A_0, Q = 0 is in equilibrium with the imposed pressure; ``reference: network`` uses
  the network file's reference pressure.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cow_interfaces.units import MMHG_PA, ML_M3, RES_MMHG_S_ML
from cow_network import oned_kernel as K
from cow_network.conversions import waveform_array
from cow_network.oned import OneDSolver
from cow_network.options import OneDOptions, oned_options

Q_FLOOR = 1e-3


@dataclass
class CouplingResult:
    cycle: int
    J: float
    r_eff: np.ndarray          # (segments,) mmHg·s/mL of the 1D segments (nan for 0D ones)
    mass_error: float          # max over segments |∫Q_in − ∫Q_out| / ∫|Q_in| over the cycle
    steps: int
    cell_steps: int
    wall_s: float
    cycle_data: object


class OneDCoupling:
    """The Eq 9–10 coupling of a network model's 1D segments (typed options:
    cow_network.options.OneDOptions): ``oned.mode: segments``."""

    mode = "segments"

    def __init__(self, model, opts):
        """``opts``: the typed 1D options, or their mapping (a configure command's)."""
        if not isinstance(opts, OneDOptions):
            opts = oned_options(opts)
        net = model.net
        self.opts = opts
        self.gamma = opts.gamma
        self.reference = opts.reference
        self.mask = np.array([s.model == "1d" for s in net.segments])
        self.idx = np.flatnonzero(self.mask)
        segs = [net.segments[i] for i in self.idx]
        self.solver = OneDSolver(
            [s.length for s in segs], [s.radius for s in segs], [s.youngs_modulus for s in segs],
            [net.wall_thickness(s) for s in segs], net.density, net.viscosity,
            opts.tube_law, opts.dx_max_mm * 1e-3, opts.min_cells, opts.cfl,
            [s.name for s in segs], tapers=[s.radii for s in segs])
        nidx = net.node_index
        self.lrow = np.array([nidx[s.a] for s in segs])
        self.rrow = np.array([nidx[s.b] for s in segs])
        # the Eq 11 excess of a stenosed segment sits at its distal end in the 1D model
        pos = {int(i): k for k, i in enumerate(self.idx)}
        for i, a, b in model.stenoses:
            if i in pos:
                self.solver.sa[pos[i]] = a * RES_MMHG_S_ML
                self.solver.sb[pos[i]] = b * MMHG_PA / ML_M3 ** 2
        self.previous = None
        self.cycle = 0
        self.history = []

    #: the 1D solver's state that carries from one coupled cycle to the next
    SOLVER_STATE = ("A", "Q", "p_ref", "wk", "wk_state", "sa", "sb", "cycles")
    PREVIOUS = ("samples", "r_eff", "v_in", "v_mid", "v_out", "steps")

    def state(self) -> dict:
        prev = self.previous
        return {"solver": {k: getattr(self.solver, k) for k in self.SOLVER_STATE},
                "cycle": self.cycle, "history": list(self.history),
                "previous": None if prev is None else {k: getattr(prev, k)
                                                       for k in self.PREVIOUS}}

    def restore(self, state: dict):
        from cow_network.oned import OneDCycle

        for k in self.SOLVER_STATE:
            cur = getattr(self.solver, k)
            v = state["solver"][k]
            setattr(self.solver, k, np.array(v, dtype=cur.dtype) if isinstance(cur, np.ndarray)
                    else type(cur)(v))
        self.cycle = int(state["cycle"])
        self.history = list(state["history"])
        prev = state["previous"]
        self.previous = None if prev is None else OneDCycle(
            **{k: np.asarray(prev[k]) for k in self.PREVIOUS}, cell_steps=0, wall_s=0.0)

    def run_cycle(self, model, node_pressure_mmhg, period, segment_flow_ml_s=None
                  ) -> CouplingResult:
        """One 1D cycle driven by the 0D cycle: every segment by the node pressures at its two
        ends — a tapered one, given the 0D segment flows, by its inflow Q(t) at the end its
        mean flow enters (its inlet, or its outlet if the flow runs against its direction)
        and the pressure at the other end (with a pressure at both ends a widening taper has
        no state once the drop exceeds its Bernoulli recovery's maximum, R²/(4k) of
        ΔP = RQ − kQ², k = ρ/2 (1/A_in² − 1/A_out²): the flow runs away) — then the Eq 9
        update."""
        p = np.asarray(node_pressure_mmhg, float) * MMHG_PA
        nt = p.shape[1]
        solver = self.solver
        ltype, rtype, lrow, rrow, qtab = None, None, self.lrow, self.rrow, None
        tapered = np.flatnonzero(solver.tap)
        if segment_flow_ml_s is not None and tapered.size:
            q = np.asarray(segment_flow_ml_s, float)[self.idx[tapered]] * ML_M3
            back = q.mean(axis=1) < 0.0            # the flow enters at the outlet
            ltype = np.full(solver.n_seg, K.P_TYPE)
            rtype = np.full(solver.n_seg, K.P_TYPE)
            ltype[tapered[~back]] = K.Q_TYPE
            rtype[tapered[back]] = K.Q_TYPE
            lrow, rrow = self.lrow.copy(), self.rrow.copy()
            lrow[tapered[~back]] = np.flatnonzero(~back)
            rrow[tapered[back]] = np.flatnonzero(back)
            qtab = q
        if self.cycle == 0:
            if self.reference == "initial":
                solver.set_reference_pressure(0.5 * (p[self.lrow, 0] + p[self.rrow, 0]))
                solver.set_state_from_pressure(solver.p_ref)
            else:
                solver.set_reference_pressure(model.net.reference_pressure)
                solver.reset_state()
        cyc = solver.run_cycle(period, nt, p, lrow, rrow, ltype=ltype, rtype=rtype, qtab=qtab)
        self.cycle += 1
        r_eff = np.full(len(model.resistance), np.nan)
        r_eff[self.idx] = cyc.r_eff / RES_MMHG_S_ML
        full = model.resistance.copy()
        full[self.idx] = r_eff[self.idx]
        model.update_resistance(full, self.gamma, self.mask)
        J = self._j(cyc)
        self.previous = cyc
        scale = np.maximum(np.abs(cyc.v_in), Q_FLOOR * np.max(np.abs(cyc.v_in)) + 1e-300)
        mass = float(np.max(np.abs(cyc.v_in - cyc.v_out) / scale))
        res = CouplingResult(self.cycle, J, r_eff, mass, int(cyc.steps.sum()), cyc.cell_steps,
                             cyc.wall_s, cyc)
        self.history.append(J)
        return res

    def wave_speeds(self):
        return self.solver.wave_speeds()

    def waveforms(self, cyc) -> np.ndarray:
        """/cow/network/oned_waveforms of a cycle (cow_network.conversions.waveform_array)."""
        areas = cyc.samples[:, 0::2]
        return waveform_array(self.solver.pressures(areas), areas, cyc.samples[:, 1::2])

    def _j(self, cyc) -> float:
        """Eq 10 against the previous cycle (the first cycle against the initial state)."""
        if self.previous is None:
            q_prev = np.zeros_like(cyc.q_mid)
            a_prev = np.repeat(self.solver.a0[:, None], cyc.a_mid.shape[1], axis=1)
        else:
            q_prev, a_prev = self.previous.q_mid, self.previous.a_mid
        return eq10(cyc.q_mid, cyc.a_mid, q_prev, a_prev)


def eq10(q_mid, a_mid, q_prev, a_prev) -> float:
    """Eq 10: J_n = mean over the 1D segments of max_t|Q^n − Q^{n−1}|/max_t|Q^{n−1}| +
    max_t|A^n − A^{n−1}|/max_t|A^{n−1}| at their middle nodes (segments × samples, any
    consistent units), the flow's denominator floored at Q_FLOOR of the largest flow."""
    q_floor = Q_FLOOR * max(np.max(np.abs(q_mid)), np.max(np.abs(q_prev)), 1e-300)
    dq = np.max(np.abs(q_mid - q_prev), axis=1) / np.maximum(
        np.max(np.abs(q_prev), axis=1), q_floor)
    da = np.max(np.abs(a_mid - a_prev), axis=1) / np.max(np.abs(a_prev), axis=1)
    return float(np.mean(dq + da))

"""``oned.mode: network`` in the Fig. 2 loop: the coupled 1D network (cow_network.oned_network)
is the network node's pulsatile solve, and the 0D network its cycle-mean surrogate.

Each outer iteration:

1. the CAM's fixed point (Eq 6) runs against the 0D cycle-mean solve, as in the per-segment
   mode — the 0D network with each 1D segment's resistance taken from the coupled network's
   last cycle (below), so that it answers the beds as the network does in the mean;
2. :meth:`NetworkCoupling.cycle` runs the coupled network with the heart's P_ao(t) at the root
   and every outlet the Windkessel of the CAM's new bed law (R₁ + R₂ its instantaneous
   resistance, C its compliance, P* its intercept: the mean law is Eq 5–6's), from the last
   cycle's state (warm start), until two consecutive cycles agree to
   ``oned.periodic_tolerance`` (at most ``oned.cycles_max``). The warm start is shifted first
   by the change of the cycle means the new bed law asks: the 0D mean solve under the new law
   less the 0D mean solve under the last cycles' law at the same resistances (Eq 9's, after the
   last update), ΔP̄ per node and ΔQ̄ per segment and outlet
   (:meth:`cow_network.oned_network.OneDNetwork.shift_means`) — without it the first cycle
   after an update carried the whole change of the means as a transient (baseline: the
   periodic change of that cycle 1.3 against 0.04 with it). Before each cycle every
   Windkessel's compliance pressure is shifted by the mean it lacks: at the periodic state its
   cycle mean is P* + R₂ Q̄, so the shift P* + (R₁ + R₂)Q̄ − P̄_node (the last cycle's means) is 0
   there — without it the beds' RC times of seconds would take tens of cycles to settle;
3. :meth:`NetworkCoupling.couple` is Eq 9 with the network's own mean law: per 1D segment the
   secant resistance R = ΔP̄/Q̄ of its last cycle (cycle-mean pressures of its end nodes over
   its cycle-mean flow; a segment carrying less than 10⁻³ of the largest flow, or with a drop
   against its flow, keeps Eq 9's ∫8πμ/A² dx), relaxed by γ. With it the 0D mean solve
   reproduces the network's cycle means at the periodic state, exactly: the junctions
   conserve mass and share their node's pressure (total or static), the lumped elements' and
   Windkessels' mean laws are their resistances. J_n (Eq 10) compares the middle nodes' Q(t), A(t) of two
   consecutive outer iterations.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cow_interfaces.errors import ContractError
from cow_interfaces.units import ML_M3, MMHG_PA
from cow_network.conversions import waveform_array
from cow_network.coupling import Q_FLOOR, eq10
from cow_network.model import CycleState
from cow_network.network import split_weights
from cow_network.oned_network import COMPLIANCE_SI, OneDNetwork

#: Alastruey et al. 2007 (J Biomech 40:1794), Table 1: the peripheral compliance of the
#: terminal Windkessel that feeds each kind of territory (the last three letters of its
#: name), m³/Pa: ACA at A2, MCA, PCA at P2, the external carotid; the cerebellum and the
#: ophthalmic, which the model has not, take their beds' Table A2 rows' (PCA, ACA)
ALASTRUEY_COMPLIANCE_SI = {"ACA": 8.2e-11, "MCA": 1.16e-10, "PCA": 6.2e-11, "ECA": 1.27e-10,
                           "CER": 6.2e-11, "OPH": 8.2e-11}


@dataclass
class NetworkResult:
    """What :meth:`NetworkCoupling.couple` returns (the per-segment mode's CouplingResult's
    fields, and the network's): J_n, the cycles run this outer iteration, the mass figures."""

    cycle: int                 # outer iterations coupled so far
    J: float
    r_eff: np.ndarray          # (segments,) the resistances handed to the 0D network
    mass_error: float          # max over 1D segments |∫Q_in − ∫Q_out| / ∫|Q_in| (last cycle)
    junction_balance: float    # largest relative nodal mass imbalance of any step
    cycles: int                # network cycles of this outer iteration
    periodic_change: float     # cycle-to-cycle change of its last cycle
    steps: int
    cell_steps: int
    wall_s: float
    cycle_data: object         # the last NetworkCycle


class NetworkCoupling:
    """The coupled network of a network model under typed 1D options (``mode: network``)."""

    mode = "network"

    def __init__(self, model, opts):
        self.network = OneDNetwork(model, opts)
        self.opts = opts
        self.gamma = opts.gamma
        self.idx = np.array(self.network.seg_1d, np.int64)
        self.mask = np.zeros(len(model.net.segments), bool)
        self.mask[self.idx] = True
        self.started = False
        self.last = None               # the last cycle run
        self.previous = None           # the last cycle of the previous outer iteration
        self.outer = 0                 # outer iterations coupled
        self.history = []
        self.cycles_run = 0
        self.change = np.inf
        self.wall = 0.0
        self.cell_steps = 0
        self.steps = 0
        self.law = None                # (P̄_ao, bed law, samples) of the last cycles run
        self.reference = None          # their 0D cycle means at the resistances of Eq 9 since

    # ---- the beds ------------------------------------------------------------------------
    def beds(self, model, bed, mean):
        """(R₁, C, R₂, P*) per outlet (mmHg·s/mL, mL/mmHg, mmHg·s/mL, mmHg) of the bed law and
        the cycle-mean state: the CAM's bed R₁ + R₂ = its instantaneous resistance, P* the
        intercept of its mean law through the mean state; a fixed model of the file as given."""
        net = model.net
        r_bed = np.asarray(bed.resistance, float)
        p_star = mean.outlet_pressure - r_bed * mean.outlet_flow
        r1 = np.minimum(self.network.z_c, self.opts.r1_max_fraction * r_bed)
        c = self.compliance(model, bed)
        r2 = r_bed - r1
        for j, k in enumerate(net.sinks):
            m = k.model
            if m is None:
                continue
            if m["kind"] == "windkessel":
                r1[j], c[j], r2[j] = m["R1"], m["C"], m["R2"]
            else:
                r1[j], c[j], r2[j] = 0.0, 0.0, r_bed[j]
        return r1, c, r2, p_star

    def compliance(self, model, bed) -> np.ndarray:
        """Each outlet's Windkessel compliance, mL/mmHg: the CAM's C_a of the bed law
        (``bed_compliance: cam``) or Alastruey 2007's territory compliance split by r³."""
        if self.opts.bed_compliance == "cam":
            if bed.compliance is None:
                raise ContractError("network: oned.bed_compliance cam: the bed law has no "
                                    "compliances (topic /cow/cam/outlet_compliance)")
            return np.asarray(bed.compliance, float).copy()
        net = model.net
        out = np.zeros(len(net.sinks))
        terr = [k.territory for k in net.sinks]
        radii = np.array([net.outlet_radius(k) for k in net.sinks])
        for t in set(terr):
            rows = [j for j, x in enumerate(terr) if x == t]
            c_si = ALASTRUEY_COMPLIANCE_SI[t[1:]]
            out[rows] = c_si / COMPLIANCE_SI * split_weights(radii[rows])
        return out

    # ---- one outer iteration's pulsatile solve ---------------------------------------------
    def cycle(self, model, p_aortic, bed, mean, period) -> CycleState:
        """The network's periodic state under the bed law (see the module docstring); the
        0D-shaped result of its last cycle (segment flows, node pressures, outlet flows, the
        cerebral inflow; every mean the cycle integral's)."""
        net1d = self.network
        r1, c, r2, p_star = self.beds(model, bed, mean)
        dp = None
        if not self.started:
            net1d.initialize(mean.pressure, mean.flow, mean.outlet_flow, r1)
            self.started = True
        elif self.reference is not None:
            ref = self.reference
            dp = net1d.shift_means(mean.pressure - ref.pressure, mean.flow - ref.flow,
                                   mean.outlet_flow - ref.outlet_flow)
            self.reference = None      # once: the state has the new law's means now
        self.law = (float(np.mean(p_aortic)), bed, len(p_aortic))
        self.cycles_run, self.wall, self.cell_steps, self.steps = 0, 0.0, 0, 0
        prev, change = None, np.inf
        for _ in range(self.opts.cycles_max):
            if self.last is not None:
                self._shift_compliances(r1, c, r2, p_star, period, dp)
                dp = None
            cyc = net1d.run_cycle(period, p_aortic, r1, c, r2, p_star)
            self.cycles_run += 1
            self.wall += cyc.wall_s
            self.cell_steps += cyc.cell_steps
            self.steps += cyc.steps
            self.last = cyc
            if prev is not None:
                change = periodic_change(prev, cyc)
                if change < self.opts.periodic_tolerance:
                    break
            prev = cyc
        self.change = change
        return self.cycle_state(model, self.last, period)

    def _shift_compliances(self, r1, c, r2, p_star, period, dp=None):
        """Every Windkessel's compliance pressure set to the periodic state of its RC under the
        last cycle's node pressure P(t): C dP_c/dt = (P − P_c)/R₁ − (P_c − P*)/R₂, i.e.
        dP_c/dt = −P_c/τ + g(t), τ = C R₁R₂/(R₁ + R₂), g = (P/R₁ + P*/R₂)/C — integrated exactly
        over the samples (g linear between them) from 0, y(T), so that P_c(0) = y(T)/(1 −
        e^{−T/τ}). The node's pressure follows the arteries upstream more than the bed, so
        the next cycles settle fast; at the periodic state P_c is unchanged by this. dp (Pa
        per node): the change of the means the state was just shifted by, added to P(t)."""
        net1d, cyc = self.network, self.last
        has_c = (np.asarray(c) > 0.0) & (np.asarray(r1) > 0.0)
        if not has_c.any():
            return
        r1, c, r2 = (np.asarray(x, float)[has_c] for x in (r1, c, r2))
        p = cyc.pressure_all[net1d.out_node[has_c]]          # (outlets, nt) mmHg
        if dp is not None:
            p = p + (dp[net1d.out_node[has_c]] / MMHG_PA)[:, None]
        nt = p.shape[1]
        h = period / nt
        tau = c * r1 * r2 / (r1 + r2)
        g = (p / r1[:, None] + (np.asarray(p_star, float)[has_c] / r2)[:, None]) / c[:, None]
        e = np.exp(-h / tau)
        y = np.zeros(len(tau))
        for k in range(nt):
            g0, g1 = g[:, k], g[:, (k + 1) % nt]
            y = y * e + tau * (g1 - g0 * e) - tau * tau * (g1 - g0) / h * (1.0 - e)
        net1d.out_pc[has_c] = y / (1.0 - np.exp(-period / tau)) * MMHG_PA

    def cycle_state(self, model, cyc, period) -> CycleState:
        """A network cycle as the 0D cycle's result: per segment its flow (a 1D segment's at
        its middle node, a lumped element's), per node its pressure, per outlet its flow, the
        flow drawn from the aortic node; the samples shifted so that their means are the cycle
        integrals (a mean of samples would alias the scheme's steep waves)."""
        net1d = self.network
        nt = cyc.pressure.shape[1]
        flow = np.zeros((len(model.net.segments), nt))
        for j, i in enumerate(net1d.seg_1d):
            q = cyc.seg[j, 3]
            flow[i] = q + (cyc.v_seg[j, 1] / period - q.mean())
        el_flow = cyc.element + (cyc.v_el / period - cyc.element.mean(axis=1))[:, None]
        for k, i in enumerate(net1d.element_of):
            if i >= 0 and k >= net1d.n_stenosis_elements:   # a lumped segment's flow
                flow[i] = el_flow[k]
        out = cyc.outlet + (cyc.v_out / period - cyc.outlet.mean(axis=1))[:, None]
        inflow = np.zeros(nt)
        ao = model.net.aortic_node
        if ao is not None:
            a = model.net.node_index[ao]
            inflow = (el_flow[net1d.el_a == a].sum(axis=0)
                      - el_flow[net1d.el_b == a].sum(axis=0))
        return CycleState(flow, cyc.pressure, out, inflow, cyc.balance)

    # ---- Eq 9 and Eq 10 --------------------------------------------------------------------
    def couple(self, model, period) -> NetworkResult:
        """Eq 9 with the secant resistances of the last cycle; J_n (Eq 10) against the
        previous outer iteration's last cycle (the first against the initial state)."""
        cyc = self.last
        net1d = self.network
        self.outer += 1
        idx = model.net.node_index
        q_bar = cyc.v_seg[:, 1] / period
        r_eff = np.full(len(model.resistance), np.nan)
        floor = Q_FLOOR * max(np.max(np.abs(q_bar)), 1e-300)
        p_full = cyc.p_mean_all
        for j, i in enumerate(net1d.seg_1d):
            s = model.net.segments[i]
            dp = p_full[idx[s.a]] - p_full[net1d.end_node[2 * j + 1]]
            r = dp / q_bar[j] if abs(q_bar[j]) >= floor else np.nan
            r_eff[i] = r if np.isfinite(r) and r > 0 else cyc.r_eff[j]
        full = model.resistance.copy()
        full[self.idx] = r_eff[self.idx]
        model.update_resistance(full, self.gamma, self.mask)
        if self.law is not None:        # the next outer iteration's warm start (cycle)
            p_mean, bed, nt = self.law
            ref = model.solve_mean(p_mean, bed, nt=nt)
            self.reference = _Means(ref.pressure, ref.flow, ref.outlet_flow)
        q_mid, a_mid = cyc.seg[:, 3], cyc.seg[:, 2]
        if self.previous is None:
            q_prev = np.zeros_like(q_mid)
            a_prev = np.repeat(net1d.solver.a0[:, None] * 1e6, q_mid.shape[1], axis=1)
        else:
            q_prev, a_prev = self.previous.seg[:, 3], self.previous.seg[:, 2]
        J = eq10(q_mid, a_mid, q_prev, a_prev)
        self.previous = cyc
        self.history.append(J)
        v_in, v_out = cyc.v_seg[:, 0], cyc.v_seg[:, 2]
        scale = np.maximum(np.abs(v_in), Q_FLOOR * np.max(np.abs(v_in)) + 1e-300)
        mass = float(np.max(np.abs(v_in - v_out) / scale))
        return NetworkResult(self.outer, J, r_eff, mass, cyc.balance, self.cycles_run,
                             float(self.change), self.steps, self.cell_steps, self.wall, cyc)

    def wave_speeds(self):
        return self.network.solver.wave_speeds()

    def waveforms(self, cyc) -> np.ndarray:
        """/cow/network/oned_waveforms of a network cycle."""
        areas = cyc.seg[:, 0::2] * 1e-6
        return waveform_array(self.network.solver.pressures(areas), areas,
                              cyc.seg[:, 1::2] * ML_M3)

    # ---- checkpoints -------------------------------------------------------------------------
    def state(self) -> dict:
        return {"network": self.network.state(), "started": self.started, "outer": self.outer,
                "history": list(self.history),
                "previous": None if self.previous is None else
                {"seg": self.previous.seg},
                "reference": None if self.reference is None else vars(self.reference),
                "last_pressure": None if self.last is None else self.last.pressure_all}

    def restore(self, state: dict):
        self.network.restore(state["network"])
        self.started = bool(state["started"])
        self.outer = int(state["outer"])
        self.history = list(state["history"])
        prev = state["previous"]
        self.previous = None if prev is None else _Restored(seg=np.asarray(prev["seg"]))
        ref = state.get("reference")
        self.reference = None if ref is None else _Means(
            *(np.asarray(ref[k], float) for k in ("pressure", "flow", "outlet_flow")))
        last = state.get("last_pressure")
        self.last = None if last is None else _Restored(pressure_all=np.asarray(last, float))


@dataclass
class _Means:
    """The 0D cycle means of the last cycles' bed law at the resistances Eq 9 gave since (mmHg
    per node, mL/s per segment and outlet): the next bed law's 0D means less these are the
    change its warm start shifts the network by."""

    pressure: np.ndarray
    flow: np.ndarray
    outlet_flow: np.ndarray


@dataclass
class _Restored:
    """What a checkpoint keeps of a network cycle: the segments' samples Eq 10 compares (of the
    previous outer iteration's last cycle) or every kernel node's pressure over the cycle, mmHg,
    that the compliances' warm start reads (of the last cycle run)."""

    seg: np.ndarray | None = None
    pressure_all: np.ndarray | None = None


def periodic_change(a, b) -> float:
    """How much two consecutive network cycles differ: the larger of max |ΔP|/max |P| over the
    nodes and of the 1D segments' largest max_t|ΔQ_mid| / max_t|Q_mid| (floored as Eq 10's)."""
    dp = np.max(np.abs(b.pressure - a.pressure)) / max(np.max(np.abs(a.pressure)), 1e-300)
    qa, qb = a.seg[:, 3], b.seg[:, 3]
    floor = Q_FLOOR * max(np.max(np.abs(qa)), 1e-300)
    dq = np.max(np.max(np.abs(qb - qa), axis=1) / np.maximum(np.max(np.abs(qa), axis=1),
                                                             floor))
    return float(max(dp, dq))

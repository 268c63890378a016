"""The coupled 1D network (``oned.mode: network``): the paper's Fig. 1 — every 1D segment of the
network coupled to its neighbours at each branch point through their characteristics, the
heart's P_ao(t) at the root, a three-element Windkessel at every outlet — one model marched on
one time step (cow_network.network_kernel). SI units inside; mmHg, mL/s, mm² at the edges.

What is what in the network:

* **1D segments**: the segments of model ``1d`` (or ``network_model: 1d`` in the file — the
  common and external carotids of the default network, 0D in the per-segment mode) at least
  ``oned.lumped_below_mm`` long and tapered at most ``oned.taper_max_angle_deg`` (wall
  half-angle), each resolved by cells of at most ``oned.dx_max_mm`` (two at
  least): a wave crosses from one to the next at the junctions, so the resolution along the
  network is what matters, not ten cells in a 3 mm communicating artery.
* **Lumped elements**, coupled at the same time step (cow_network.network_kernel): the 0D
  segments — the aortic coupling at the root, collaterals, an inlet's proximal resistance —
  and the 1D segments shorter than ``lumped_below_mm`` (a segment shorter than one cell cannot
  be resolved) or tapered more steeply (a diffuser that steep separates: the 1D model's full
  pressure recovery is not there; :func:`lumped_notes` says which before the run), each its
  resistance (Eq 1, or the file's) and inertance ρl/A; a stenosis
  (Eq 11, the excess over the healthy vessel) at the distal end of its segment as its own
  element between the segment's end and the node. The arch, brachiocephalic trunk and
  subclavians stay 0D at the root: they carry only the cerebral share of their flow here (the
  rest of the body is in the heart model's systemic loop), so as 1D vessels their waves would
  be those of vessels carrying a tenth of their flow.
* **Outlets**: R₁ the characteristic impedance ρc₀/A₀ of the terminal segment at the outlet
  (at most ``r1_max_fraction`` of the bed), C the bed's compliance, R₂ the rest of the bed's
  resistance, to the pressure P* that makes the cycle-mean law the CAM's (Eq 5–6): Q̄ =
  (P̄ − P*)/(R₁ + R₂). Fixed outlet models (resistance, Windkessel) are taken as given.
* **Nodes**: where two or more branches meet, the node's pressure is a total pressure
  P + ρu²/2, continuous into every end (``oned.junction: total``: energy is conserved at the
  junction, a thinner end's higher kinetic pressure paid for by its static pressure), or the
  static pressure is (``static``, as svOneDSolver's joints); every end's area is
  its tube law at its static pressure, and the node's mass balance holds at every step.
  Elsewhere — an outlet, the root — the pressure is static. The aortic node's
  pressure is the heart's P_ao(t) (linear between the exchange's samples), a flow inlet adds
  its Q_in(t), a pressure inlet is a known pressure behind its proximal resistance.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from cow_interfaces.errors import ConfigError, NumericalError
from cow_interfaces.units import ML_M3, MMHG_PA, RES_MMHG_S_ML
from cow_network import network_kernel as NK
from cow_network import oned_kernel as K
from cow_network.oned import OneDSolver
from cow_network.taper import half_angle_deg
from cow_network.tube_law import compliance, shift_areas, wave_speed

#: m³/Pa per mL/mmHg
COMPLIANCE_SI = ML_M3 / MMHG_PA


#: the failure message's advice with static-pressure junctions: static continuity creates
#: kinetic energy where a branch enters a thinner end (docs/validation.md, "Junctions"), and on
#: networks of thin, short segments it ran away in cycle 1 where total pressure converged
STATIC_HINT = ("; oned.junction static creates energy where a branch enters a thinner end: "
               "oned.junction total conserves it")


def network_model(seg) -> str:
    """A segment's model in the coupled network: the file's ``network_model``, else its
    ``model``."""
    return seg.network_model or seg.model


def lumped_reason(seg, opts) -> tuple[str, str] | None:
    """Why a segment of 1D model is a lumped element of the coupled network, and what would
    resolve it in 1D (None: it is resolved in 1D): shorter than ``oned.lumped_below_mm``, or
    tapered more steeply than ``oned.taper_max_angle_deg`` (a diffuser that steep separates,
    where the 1D model would recover the full ρQ²(1/A_thin² − 1/A_wide²)/2)."""
    if seg.length < opts.lumped_below_mm * 1e-3:
        return (f"{seg.length * 1e3:.3g} mm long, below oned.lumped_below_mm "
                f"{opts.lumped_below_mm:g}", "lower oned.lumped_below_mm")
    if seg.radii is not None:
        angle = half_angle_deg(seg.radii)
        if angle > opts.taper_max_angle_deg:
            return (f"tapered at a {angle:.3g}° wall half-angle (radius "
                    f"{seg.radii[0][1] * 1e3:.3g} to {seg.radii[-1][1] * 1e3:.3g} mm over "
                    f"{seg.length * 1e3:.3g} mm), above oned.taper_max_angle_deg "
                    f"{opts.taper_max_angle_deg:g}", "raise oned.taper_max_angle_deg")
    return None


def lumped_notes(net, opts) -> list[str]:
    """What ``oned.mode: network`` does not resolve in 1D, one line per segment, for the run
    to say before it starts: which segment, why, and what to change."""
    notes = []
    for s in net.segments:
        if s.model == "occluded" or network_model(s) != "1d":
            continue
        why = lumped_reason(s, opts)
        if why is not None:
            name = f"'{s.id}'" + (f" ({s.label})" if s.label and s.label != s.id else "")
            notes.append(f"oned.mode network: segment {name} is {why[0]}: it is a lumped "
                         f"element (R + L) of the coupled network, without waves of its own; "
                         f"to resolve it in 1D, {why[1]}")
    return notes


@dataclass
class NetworkCycle:
    """One period of the coupled network: samples (model units) and cycle integrals."""

    seg: np.ndarray          # (1D segments, 6, nt): A mm², Q mL/s at inlet, middle, outlet
    pressure: np.ndarray     # (nodes, nt) mmHg at every network node (file order)
    element: np.ndarray      # (elements, nt) mL/s
    outlet: np.ndarray       # (outlets, nt) mL/s
    v_seg: np.ndarray        # (1D segments, 3) ∫Q dt at inlet, middle, outlet, mL
    v_el: np.ndarray         # (elements,) ∫q dt, mL
    v_out: np.ndarray        # (outlets,) ∫q dt, mL
    p_mean: np.ndarray       # (nodes,) cycle-mean pressure, mmHg
    p_mean_all: np.ndarray   # the same of every node of the kernel (virtual ones too)
    pressure_all: np.ndarray  # (every node of the kernel, nt) mmHg
    r_eff: np.ndarray        # (1D segments,) cycle mean of ∫8πμ/A² dx, mmHg·s/mL
    balance: float           # largest relative nodal mass imbalance of any step
    steps: int
    cell_steps: int
    wall_s: float


class OneDNetwork:
    """The coupled network of a network model (cow_network.model.NetworkModel) under typed 1D
    options (cow_network.options.OneDOptions)."""

    def __init__(self, model, opts):
        net = model.net
        self.net, self.opts = net, opts
        self._classify(net, opts)
        self._build_solver(net, opts)
        index = self._nodes_and_elements(model)
        self._outlets(index)
        self._connectivity()
        self._kernel_tables()
        # state
        nn = len(self.node_ids)
        self.pn = np.zeros(nn)
        self.el_q = np.zeros(len(self.el_a))
        self.out_pc = np.zeros(len(self.out_node))
        self.out_q = np.zeros(len(self.out_node))
        self.cycles = 0

    def _classify(self, net, opts):
        """Which segments are resolved in 1D (seg_1d) and which are lumped elements (elements;
        lumped_why: the 1D ones among them, and why)."""
        self.seg_1d, self.elements = [], []      # indices into net.segments
        self.lumped_why = {}                     # 1D segments coupled as elements: why
        for i, s in enumerate(net.segments):
            if s.model == "occluded":
                continue
            why = lumped_reason(s, opts) if network_model(s) == "1d" else ("0d", "")
            if why is None:
                self.seg_1d.append(i)
            else:
                self.elements.append(i)
                if why[0] != "0d":
                    self.lumped_why[i] = why[0]

    def _build_solver(self, net, opts):
        """The 1D segments' solver (one global step: ``one_step``)."""
        segs = [net.segments[i] for i in self.seg_1d]
        rho, mu = net.density, net.viscosity
        if not segs:
            raise ConfigError(f"oned.mode network: network '{net.name}' has no segment of 1D "
                              f"model at least {opts.lumped_below_mm:g} mm long")
        self.solver = OneDSolver(
            [s.length for s in segs], [s.radius for s in segs], [s.youngs_modulus for s in segs],
            [net.wall_thickness(s) for s in segs], rho, mu, opts.tube_law,
            opts.dx_max_mm * 1e-3, 2, opts.cfl, [s.name for s in segs],
            tapers=[s.radii for s in segs], one_step=True)

    def _nodes_and_elements(self, model):
        """The kernel's nodes (the network's, a virtual one at each stenosed 1D segment's
        distal end, one behind each pressure inlet's R_p), every end's node, the lumped
        elements (R, L, B), the known pressures and inflows. Returns the node index."""
        net, rho = self.net, self.net.density
        # a 0 % stenosis has no excess (Eq 11–12 at R_s = 0): no element, whose zero resistance
        # and inertance would join its two nodes with nothing to solve them by
        stenosis = {i: (a, b) for i, a, b in model.stenoses if a != 0.0 or b != 0.0}
        segs = [net.segments[i] for i in self.seg_1d]
        # nodes: the network's, then one virtual node per stenosed 1D segment's distal end
        self.node_ids = list(net.nodes)
        index = {n: k for k, n in enumerate(self.node_ids)}
        end_node = np.empty(2 * len(segs), np.int64)
        el_a, el_b, el_r, el_l, el_bq, self.element_of = [], [], [], [], [], []
        for j, (i, s) in enumerate(zip(self.seg_1d, segs)):
            end_node[2 * j] = index[s.a]
            if i in stenosis:
                a, b = stenosis[i]
                index[f"{s.id}#stenosis"] = len(self.node_ids)
                self.node_ids.append(f"{s.id}#stenosis")
                end_node[2 * j + 1] = index[f"{s.id}#stenosis"]
                el_a.append(end_node[2 * j + 1])
                el_b.append(index[s.b])
                el_r.append(a * RES_MMHG_S_ML)
                el_l.append(0.0)
                el_bq.append(b * MMHG_PA / ML_M3 ** 2)
                self.element_of.append(i)
            else:
                end_node[2 * j + 1] = index[s.b]
        for i in self.elements:
            s = net.segments[i]
            a, b = stenosis.get(i, (0.0, 0.0))
            el_a.append(index[s.a])
            el_b.append(index[s.b])
            el_r.append((model.base_resistance[i] + a) * RES_MMHG_S_ML)
            el_l.append(rho * s.length / (math.pi * s.radius ** 2))
            el_bq.append(b * MMHG_PA / ML_M3 ** 2)
            self.element_of.append(i)
        self.n_stenosis_elements = len(self.element_of) - len(self.elements)
        # known pressures: the aortic node (row 0), the pressure inlets (a node of their own
        # behind R_p); flow inlets
        nn = len(self.node_ids)
        known = np.zeros(nn, bool)
        p_row = np.full(nn, -1, np.int64)
        q_row = np.full(nn, -1, np.int64)
        self.p_inlets, self.q_inlets = [], []
        if net.aortic_node is not None:
            known[index[net.aortic_node]] = True
            p_row[index[net.aortic_node]] = 0
        for sid, cond in net.inflow.items():
            node = index[net.inlet_node(sid)]
            if cond.kind == "flow":
                q_row[node] = len(self.q_inlets)
                self.q_inlets.append(cond)
            else:
                self.node_ids.append(f"{sid}#inlet")
                known = np.append(known, True)
                p_row = np.append(p_row, 1 + len(self.p_inlets))
                q_row = np.append(q_row, -1)
                el_a.append(len(self.node_ids) - 1)
                el_b.append(node)
                el_r.append(cond.r_proximal * RES_MMHG_S_ML)
                el_l.append(0.0)
                el_bq.append(0.0)
                self.element_of.append(-1)
                self.p_inlets.append(cond)
        nn = len(self.node_ids)
        self.known, self.p_row, self.q_row = known, p_row, q_row
        self.end_node = end_node
        self.el_a, self.el_b = np.array(el_a, np.int64), np.array(el_b, np.int64)
        self.el_r, self.el_l = np.array(el_r, float), np.array(el_l, float)
        self.el_bq = np.array(el_bq, float)
        return index

    def _outlets(self, index):
        """Each outlet's node and the characteristic impedance ρc₀/A₀ of its terminal 1D
        segment (z_c, mmHg·s/mL; 0 for a 0D one)."""
        net, sv, rho = self.net, self.solver, self.net.density
        self.out_node = np.array([index[k.node] for k in net.sinks], np.int64)
        self.z_c = np.zeros(len(net.sinks))     # characteristic impedance, mmHg·s/mL
        pos_1d = {i: j for j, i in enumerate(self.seg_1d)}
        for o, k in enumerate(net.sinks):
            seg = net.terminal_segment(k.node)
            i = net.segment_index[seg.id]
            if i in pos_1d:
                j = pos_1d[i]
                e = 1 if seg.b == k.node else 0
                lo = sv.lo[j] + (sv.n[j] - 1 if e == 1 else 0)
                a0, b = sv.node_a0[lo], sv.node_b[lo]
                c0 = wave_speed(sv.law, a0, a0, b, rho)
                self.z_c[o] = rho * c0 / a0 / RES_MMHG_S_ML

    def _connectivity(self):
        """Adjacency (CSR: the ends and elements at each node), the groups of unknown-pressure
        nodes the kernel solves together, and which ends take a total pressure."""
        nn, end_node, known = len(self.node_ids), self.end_node, self.known
        q_row, opts = self.q_row, self.opts
        # adjacency (CSR) and the components of unknown-pressure nodes joined by elements
        ends_at = [[] for _ in range(nn)]
        for k, node in enumerate(end_node):
            ends_at[node].append(k)
        els_at = [[] for _ in range(nn)]
        for e, (a, b) in enumerate(zip(self.el_a, self.el_b)):
            els_at[a].append(e)
            els_at[b].append(e)
        self.end_ptr = np.cumsum([0] + [len(x) for x in ends_at]).astype(np.int64)
        self.end_ids = np.array([k for x in ends_at for k in x], np.int64)
        self.el_ptr = np.cumsum([0] + [len(x) for x in els_at]).astype(np.int64)
        self.el_ids = np.array([e for x in els_at for e in x], np.int64)
        active = np.zeros(nn, bool)
        active[end_node] = True
        active[self.el_a] = True
        active[self.el_b] = True
        active[self.out_node] = True
        active[q_row >= 0] = True
        parent = list(range(nn))

        def root(x):
            while parent[x] != x:
                parent[x] = parent[parent[x]]
                x = parent[x]
            return x
        for a, b in zip(self.el_a, self.el_b):
            if not known[a] and not known[b]:
                parent[root(a)] = root(b)
        comps = {}
        for i in range(nn):
            if active[i] and not known[i]:
                comps.setdefault(root(i), []).append(i)
        groups = sorted(comps.values(), key=lambda g: g[0])
        # the junctions of segment ends alone are solved together (network_kernel)
        simple = [g[0] for g in groups if len(g) == 1 and not els_at[g[0]]]
        groups = [g for g in groups if not (len(g) == 1 and not els_at[g[0]])]
        self.s_nodes = np.array(simple, np.int64)
        self.s_ptr = np.cumsum([0] + [len(ends_at[i]) for i in simple]).astype(np.int64)
        self.s_end = np.array([k for i in simple for k in ends_at[i]], np.int64)
        # total-pressure continuity where two or more branches (ends, elements) meet at a
        # node of unknown pressure (oned.junction total); static elsewhere (an outlet's
        # Windkessel, the root's P_ao, a flow inlet take the end's static pressure)
        branches = np.array([len(ends_at[i]) + len(els_at[i]) for i in range(nn)])
        joint = (branches >= 2) & ~known
        self.end_tot = (joint[end_node] if opts.junction == "total"
                        else np.zeros(len(end_node), bool)).astype(float)
        self.comp_ptr = np.cumsum([0] + [len(g) for g in groups]).astype(np.int64)
        self.comp_nodes = np.array([i for g in groups for i in g], np.int64)
        self.pos = np.zeros(nn, np.int64)
        for g in groups:
            for p, i in enumerate(g):
                self.pos[i] = p

    def _kernel_tables(self):
        """The tube-law parameters of every end (rows oned_kernel.END) and the marching groups'
        node ranges."""
        sv = self.solver
        self.par = _end_table(sv)
        g_lo, g_hi, g_tap = [], [], []
        for g in range(len(sv.group_ptr) - 1):
            members = sv.order[sv.group_ptr[g]:sv.group_ptr[g + 1]]
            g_lo.append(int(min(sv.lo[s] for s in members)))
            g_hi.append(int(max(sv.lo[s] + sv.n[s] - 1 for s in members)))
            g_tap.append(int(sv.tap[members[0]]))
        self.g_lo, self.g_hi = np.array(g_lo, np.int64), np.array(g_hi, np.int64)
        self.g_tap = np.array(g_tap, np.int64)

    # ---- state -----------------------------------------------------------------------------
    def at_rest(self, p_mmhg):
        """The network at rest: every node at ``p_mmhg``, no flow anywhere, every Windkessel
        charged to it (:meth:`initialize` with uniform pressure and no flow)."""
        net = self.net
        self.initialize(np.full(len(net.nodes), float(p_mmhg)), np.zeros(len(net.segments)),
                        np.zeros(len(net.sinks)), np.zeros(len(net.sinks)))

    def initialize(self, node_pressure_mmhg, segment_flow_ml_s, outlet_flow_ml_s, r1_mmhg):
        """The state of the cycle-mean 0D solution: node pressures, each 1D segment at the
        mean pressure of its ends with its mean flow (the tube law's P_0 there with
        ``reference: initial``, so A = A₀), the elements' flows, each Windkessel's compliance
        pressure at P̄ − R₁ Q̄."""
        nn0 = len(self.net.nodes)
        p = np.asarray(node_pressure_mmhg, float) * MMHG_PA
        q = np.asarray(segment_flow_ml_s, float) * ML_M3
        self.pn[:nn0] = p
        for k, e in enumerate(self.element_of):
            if k < self.n_stenosis_elements:     # a stenosis: its node at the segment's end
                s = self.net.segments[e]
                self.pn[self.el_a[k]] = p[self.net.node_index[s.b]]
            if e >= 0:
                self.el_q[k] = q[e]
        sv = self.solver
        idx = self.net.node_index
        p_seg = np.array([0.5 * (p[idx[self.net.segments[i].a]] + p[idx[self.net.segments[i].b]])
                          for i in self.seg_1d])
        if self.opts.reference == "initial":
            sv.set_reference_pressure(p_seg)
        else:
            sv.set_reference_pressure(self.net.reference_pressure)
        sv.set_state_from_pressure(p_seg)
        for j, i in enumerate(self.seg_1d):
            sv.Q[sv.segment_slice(j)] = q[i]
        q_out = np.asarray(outlet_flow_ml_s, float) * ML_M3
        self.out_q[:] = q_out
        self.out_pc[:] = self.pn[self.out_node] - np.asarray(r1_mmhg) * RES_MMHG_S_ML * q_out

    def shift_means(self, dp_node_mmhg, dq_segment_ml_s, dq_outlet_ml_s) -> np.ndarray:
        """The state moved by a change of its cycle means (a warm start under a new bed law):
        every node's pressure by its ΔP̄ (a stenosis' node by its segment's end node's), each
        1D segment's areas to the tube law at P + ΔP̄ (ΔP̄ linear between its end nodes') and
        its flow by its ΔQ̄, the elements' and outlets' flows by theirs. mmHg, mL/s. Returns
        ΔP̄ of every node of the network, Pa."""
        nn0 = len(self.net.nodes)
        dp = np.zeros(len(self.pn))
        dp[:nn0] = np.asarray(dp_node_mmhg, float) * MMHG_PA
        for k in range(self.n_stenosis_elements):
            dp[self.el_a[k]] = dp[self.el_b[k]]
        dq = np.asarray(dq_segment_ml_s, float) * ML_M3
        self.pn += dp
        sv = self.solver
        dp_nodes = np.empty(len(sv.A))
        for j, i in enumerate(self.seg_1d):
            sl = sv.segment_slice(j)
            dp_nodes[sl] = np.linspace(dp[self.end_node[2 * j]], dp[self.end_node[2 * j + 1]],
                                       sv.n[j])
            sv.Q[sl] += dq[i]
        shift_areas(sv.law, sv.A, sv.node_a0, sv.node_b, dp_nodes)
        for k, e in enumerate(self.element_of):
            if e >= 0:
                self.el_q[k] += dq[e]
        self.out_q += np.asarray(dq_outlet_ml_s, float) * ML_M3
        return dp

    STATE = ("pn", "el_q", "out_pc", "out_q", "cycles")
    SOLVER_STATE = ("A", "Q", "p_ref")

    def state(self) -> dict:
        """A copy of the state (the kernel changes the live arrays in place)."""
        return {**{k: np.copy(v) if isinstance(v := getattr(self, k), np.ndarray) else v
                   for k in self.STATE},
                **{f"solver_{k}": np.copy(getattr(self.solver, k)) for k in self.SOLVER_STATE}}

    def restore(self, state: dict):
        for k in self.STATE:
            cur = getattr(self, k)
            setattr(self, k, np.array(state[k], dtype=cur.dtype) if isinstance(cur, np.ndarray)
                    else type(cur)(state[k]))
        for k in self.SOLVER_STATE:
            getattr(self.solver, k)[...] = np.asarray(state[f"solver_{k}"])

    # ---- one period ------------------------------------------------------------------------
    def run_cycle(self, period, p_root_mmhg, r1, c, r2, p_v) -> NetworkCycle:
        """One period with the root at P_ao(t) (mmHg, nt samples, linear between them; the
        samples' count sets nt) and every outlet a Windkessel R₁–C–R₂ to P* (mmHg·s/mL,
        mL/mmHg, mmHg; C = 0: a resistance R₁ + R₂)."""
        sv = self.solver
        p_root = np.asarray(p_root_mmhg, float) * MMHG_PA
        nt = p_root.shape[0]
        ptab = np.vstack([p_root] + [c_.samples(nt) * MMHG_PA for c_ in self.p_inlets])
        qtab = (np.vstack([c_.samples(nt) * ML_M3 for c_ in self.q_inlets])
                if self.q_inlets else np.zeros((1, nt)))
        ns, nn, ne, no = sv.n_seg, len(self.node_ids), len(self.el_a), len(self.out_node)
        seg_s = np.zeros((ns, 6, nt))
        node_s = np.zeros((nn, nt))
        el_s = np.zeros((ne, nt))
        out_s = np.zeros((no, nt))
        v_seg, v_el, v_out = np.zeros((ns, 3)), np.zeros(ne), np.zeros(no)
        p_int, rint = np.zeros(nn), np.zeros(ns)
        balance = np.zeros(1)
        steps = np.zeros(1, np.int64)
        status = np.zeros(2, np.int64)
        t0 = time.perf_counter()
        NK.run_network(sv.A, sv.Q, sv.inv, sv.node_idx, sv.node_cb, sv.node_a0, sv.node_b,
                       sv.lo, sv.n, sv.dx, sv.p_ref, self.g_lo, self.g_hi, self.g_tap,
                       self.par, self.end_node, self.end_tot, sv.law, sv.rho, sv.kr, sv.cfl, float(period),
                       nt, self.pn, self.known, self.p_row, ptab, self.q_row, qtab,
                       self.s_nodes, self.s_ptr, self.s_end, self.comp_ptr, self.comp_nodes, self.pos, self.end_ptr, self.end_ids,
                       self.el_ptr, self.el_ids, self.el_a, self.el_b, self.el_r, self.el_l,
                       self.el_bq, self.el_q, self.out_node,
                       np.asarray(r1, float) * RES_MMHG_S_ML,
                       np.asarray(c, float) * COMPLIANCE_SI,
                       np.asarray(r2, float) * RES_MMHG_S_ML,
                       np.asarray(p_v, float) * MMHG_PA, self.out_pc, self.out_q, seg_s,
                       node_s, el_s, out_s, v_seg, v_el, v_out, p_int, rint, balance, steps,
                       status)
        wall = time.perf_counter() - t0
        if status[0] != K.OK:
            self.cycles += 1
            hint = STATIC_HINT if self.opts.junction == "static" else ""
            if status[0] == K.BAD_AREA:
                raise NumericalError(f"1D network: segment '{sv.names[status[1]]}': "
                                     f"non-positive area or non-finite flow in cycle "
                                     f"{self.cycles}{hint}")
            node = self.node_ids[status[1]]
            raise NumericalError(f"1D network: node '{node}': no pressure satisfies its "
                                 f"junction's mass balance (Newton, {self.describe(status[1])}) "
                                 f"in cycle {self.cycles}{hint}")
        self.cycles += 1
        seg_s[:, 0::2] *= 1e6                  # m² → mm²
        seg_s[:, 1::2] /= ML_M3                # m³/s → mL/s
        nn0 = len(self.net.nodes)
        return NetworkCycle(seg_s, node_s[:nn0] / MMHG_PA, el_s / ML_M3, out_s / ML_M3,
                            v_seg / ML_M3, v_el / ML_M3, v_out / ML_M3,
                            p_int[:nn0] / period / MMHG_PA, p_int / period / MMHG_PA,
                            node_s / MMHG_PA,
                            rint / period / RES_MMHG_S_ML,
                            float(balance[0]), int(steps[0]),
                            int(steps[0] * sv.total_cells), wall)

    def describe(self, i) -> str:
        """What meets at node i, with its pressure now: for an error message."""
        ends = [f"{self.solver.names[k // 2]} ({'outlet' if k % 2 else 'inlet'})"
                for k in self.end_ids[self.end_ptr[i]:self.end_ptr[i + 1]]]
        return (f"P = {self.pn[i] / MMHG_PA:.4g} mmHg; ends: {', '.join(ends) or 'none'}"
                + (", an outlet" if i in set(self.out_node.tolist()) else ""))

    @property
    def total_cells(self) -> int:
        return self.solver.total_cells


def _end_table(sv) -> np.ndarray:
    """par[row, end, segment] (rows oned_kernel.END) of every end of a solver's segments: the
    end node's A₀, β, compliance, √(β/ρ), √A₀ and its neighbour's A₀, β."""
    par = np.empty((len(K.END), 2, sv.n_seg))
    for s in range(sv.n_seg):
        for end, ge, gn in ((0, sv.lo[s], sv.lo[s] + 1),
                            (1, sv.lo[s] + sv.n[s] - 1, sv.lo[s] + sv.n[s] - 2)):
            a0, b = sv.node_a0[ge], sv.node_b[ge]
            par[K.E_A0, end, s], par[K.E_B, end, s] = a0, b
            par[K.E_CMP, end, s] = compliance(sv.law, a0, b)
            par[K.E_KC, end, s], par[K.E_SQ0, end, s] = math.sqrt(b / sv.rho), math.sqrt(a0)
            par[K.N_A0, end, s], par[K.N_B, end, s] = sv.node_a0[gn], sv.node_b[gn]
    return par


def warm_up():
    """Load the compiled network kernel (numba cache) with a few steps of the default network
    at rest (cow_coordinator.warm)."""
    from cow_network.build import default_network_path
    from cow_network.loader import load_network
    from cow_network.model import NetworkModel
    from cow_network.options import oned_options

    model = NetworkModel(load_network(default_network_path()), [])
    nw = OneDNetwork(model, oned_options({"mode": "network"}))
    nw.at_rest(90.0)
    ones = np.ones(len(nw.out_node))
    nw.run_cycle(0.005, np.full(5, 90.0), nw.z_c, 0.01 * ones, 10.0 * ones, 10.0 * ones)

"""1D Navier–Stokes solver over many segments (Eq 8), SI units inside.

All segments live in one flat array of nodes with per-segment offsets; one compiled call
advances every segment over a cardiac period (:mod:`cow_network.oned_kernel`).

Time step. The scheme is explicit, so a segment's step obeys its CFL limit
Δt ≤ CFL·Δx/max(|u| + c). Segments are coupled only through the 0D nodal pressures, so they need
not share a step (local time stepping): they march in groups of segments with similar limits
(their reference steps Δx/c(A₀) within GROUP_SPREAD of each other, at most GROUP_CELLS cells),
each group on the smallest limit of its members, rescanned every few steps. One group is one
loop over its nodes per step, so the per-step overhead of a loop is shared by its segments
(intracranial segments are short: ten cells is common). The paper's Δt = 5·10⁻⁴ s
with Δx = 1 mm would be a Courant number of ~10 at the c ≈ 15–25 m/s of intracranial arteries,
beyond the explicit limit; we keep the paper's Δx ≤ 1 mm and ≥ 10 cells per segment and let the
CFL condition set Δt (~3·10⁻⁵ s at Δx = 1 mm). Boundary waveforms are sampled at the exchange
rate (``nt`` per cycle) and interpolated linearly in time.

Tapered segments. A segment given a radius profile (:mod:`cow_network.taper`) has its reference
area A₀(x) = π r(x)² at every node, its wall thickness h(x) = h · r(x)/r̄ (h/r constant along
the taper; r̄ the equivalent radius) and so its β(x); its momentum equation is stepped with
the pressure gradient of Eq 8 as written (``oned_kernel._lw_sweep``: a tube at rest stays at
rest), and each end node and its neighbour use their own A₀ and β in the boundary conditions
and junctions. Tapered segments march in groups of their own.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numba
import numpy as np

from cow_interfaces.errors import ConfigError, NumericalError
from cow_network import oned_kernel as K
from cow_network.taper import radius_at
from cow_network.tube_law import LAWS, PAPER, area, beta, wave_speed

GROUP_CELLS = 256       # cells per marching group at most (several groups per core)
GROUP_SPREAD = 1.10     # a group's reference steps are within 10 % of its smallest
LINE = 8                # float64 per 64-byte cache line
SEGMENT_COST_CELLS = 10  # a segment's end-node updates cost about as much as ten cells


def _line_aligned(n, value):
    """A float64 array of n values starting on a cache-line boundary."""
    buf = np.full(n + LINE, value)
    off = (-buf.ctypes.data // 8) % LINE
    return buf[off:off + n]


def cfl_groups(dt_ref, cells, max_cells=GROUP_CELLS, spread=GROUP_SPREAD, kind=None):
    """Marching groups: the segments sorted by reference step dt_ref; consecutive ones join a
    group while their dt_ref is within ``spread`` of its smallest and it has at most
    ``max_cells`` cells (a longer segment is a group alone); segments of different ``kind``
    (e.g. tapered or not) never share a group. Returns (order, ptr, cost): group g is
    order[ptr[g]:ptr[g+1]], the groups sorted by their cost per period cost[g]
    (:func:`group_cost` / step), the largest first."""
    kind = np.zeros(len(dt_ref), np.int64) if kind is None else np.asarray(kind)
    by_dt = np.argsort(dt_ref, kind="stable")
    by_dt = by_dt[np.argsort(kind[by_dt], kind="stable")]
    groups, cur, cur_cells = [], [], 0
    for s in by_dt:
        if cur and (dt_ref[s] > spread * dt_ref[cur[0]] or cur_cells + cells[s] > max_cells
                    or kind[s] != kind[cur[0]]):
            groups.append(cur)
            cur, cur_cells = [], 0
        cur.append(int(s))
        cur_cells += int(cells[s])
    if cur:
        groups.append(cur)
    cost = [group_cost(cells[g]) / dt_ref[g[0]] for g in groups]
    by_cost = np.argsort(cost, kind="stable")[::-1]
    groups = [groups[i] for i in by_cost]
    order = np.array([s for g in groups for s in g], np.int64)
    ptr = np.cumsum([0] + [len(g) for g in groups]).astype(np.int64)
    return order, ptr, np.asarray(cost)[by_cost]


def group_cost(cells):
    """Relative cost of one step of a group with these segments' cell counts: its cells plus
    a fixed part per segment worth about ten cells (the end-node updates)."""
    return float(np.sum(cells) + SEGMENT_COST_CELLS * len(cells))


def share_out(costs, workers):
    """Groups (costliest first) dealt to ``workers`` threads, each to the least loaded so far
    (longest-processing-time rule). Returns (groups, ptr): worker k marches
    groups[ptr[k]:ptr[k+1]]."""
    load = np.zeros(workers)
    mine = [[] for _ in range(workers)]
    for g in np.argsort(costs, kind="stable")[::-1]:
        k = int(np.argmin(load))
        mine[k].append(int(g))
        load[k] += costs[g]
    ptr = np.cumsum([0] + [len(m) for m in mine]).astype(np.int64)
    return np.array([g for m in mine for g in m], np.int64), ptr


def flux_coefficient(law, a0, b, rho):
    """cb of the flux term B(A) = cb A² (law 0: cb = β/(2ρ)) or cb A^{3/2} (law 1:
    cb = β/(3ρA₀)) — :func:`cow_network.tube_law.flux_b`. Vectorised."""
    return b / (2.0 * rho) if law == PAPER else b / (3.0 * rho * a0)


@dataclass
class OneDCycle:
    samples: np.ndarray     # (segments, 6, nt): A m², Q m³/s at x = 0, the middle node, x = L
    r_eff: np.ndarray       # (segments,) cycle mean of ∫ 8πμ/A² dx, Pa·s/m³
    v_in: np.ndarray        # (segments,) ∫ Q_in dt over the cycle (every step), m³
    v_mid: np.ndarray       # (segments,) ∫ Q dt at the middle node
    v_out: np.ndarray       # (segments,) ∫ Q_out dt
    steps: np.ndarray       # (segments,) time steps taken
    cell_steps: int
    wall_s: float

    @property
    def q_in(self):
        return self.samples[:, 1]

    @property
    def q_mid(self):
        return self.samples[:, 3]

    @property
    def q_out(self):
        return self.samples[:, 5]

    @property
    def a_mid(self):
        return self.samples[:, 2]


class OneDSolver:
    """Segments of lengths (m), radii (m; a tapered one's equivalent radius), Young's moduli
    (Pa), wall thicknesses (m), with blood density (kg/m³) and viscosity (Pa·s); ``tapers``:
    per segment None or its radius profile [(s m, r m)] (the reference area follows it)."""

    def __init__(self, lengths, radii, youngs_modulus, wall_thickness, density, viscosity,
                 law="paper", dx_max=1e-3, min_cells=10, cfl=0.9, names=None, tapers=None,
                 one_step=False):
        """``one_step``: every segment marches on one global step (a network coupled at its
        junctions): the node arrays hold two groups only, the uniform segments and the
        tapered ones, each swept in one loop."""
        if law not in LAWS:
            raise ConfigError(f"oned.tube_law must be one of {', '.join(LAWS)} (got {law!r})")
        self.names = list(names) if names is not None else [str(i) for i in range(len(lengths))]
        L = np.asarray(lengths, float)
        r = np.asarray(radii, float)
        self.n_seg = len(L)
        self.law = LAWS[law]
        self.rho = float(density)
        self.mu = float(viscosity)
        self.kr = 8.0 * math.pi * self.mu / self.rho
        self.cfl = float(cfl)
        cells = np.maximum(int(min_cells), np.ceil(L / dx_max - 1e-9).astype(np.int64))
        self.dx = L / cells
        self.n = (cells + 1).astype(np.int64)
        E = np.asarray(youngs_modulus, float) * np.ones(self.n_seg)
        h = np.asarray(wall_thickness, float) * np.ones(self.n_seg)
        tapers = [None] * self.n_seg if tapers is None else list(tapers)
        self.tap = np.array([t is not None for t in tapers], np.int64)
        # per segment node values of A₀ and β (uniform: the segment's, as one value)
        self.a0 = math.pi * r ** 2
        self.b = beta(self.law, E, h, self.a0)
        seg_a0, seg_b = list(self.a0), list(self.b)
        for s, knots in enumerate(tapers):
            if knots is not None:
                rx = radius_at(knots, np.arange(self.n[s]) * self.dx[s])
                seg_a0[s] = math.pi * rx ** 2
                seg_b[s] = beta(self.law, E[s], h[s] * rx / r[s], seg_a0[s])
                mid = (self.n[s] - 1) // 2      # the node the cycle samples A at
                self.a0[s], self.b[s] = seg_a0[s][mid], seg_b[s][mid]
        # the marching groups, each one consecutive range of nodes (lo: first node of a segment)
        c0 = np.array([max(wave_speed(self.law, a, a, b, self.rho) for a, b in
                           zip(np.atleast_1d(a0s), np.atleast_1d(bs)))
                       for a0s, bs in zip(seg_a0, seg_b)])
        self.order, self.group_ptr, self.group_cost = cfl_groups(
            self.dx / c0, cells, *((2 ** 62, math.inf) if one_step else ()), kind=self.tap)
        self.lo = np.empty(self.n_seg, np.int64)
        total = 0
        for g in range(len(self.group_ptr) - 1):
            # each group starts on a cache line of its own: threads marching neighbouring
            # groups do not write to one line (the gap nodes are never part of a segment)
            total = -(-total // LINE) * LINE
            for s in self.order[self.group_ptr[g]:self.group_ptr[g + 1]]:
                self.lo[s] = total
                total += int(self.n[s])
        # per node: 1/Δx, the flux coefficient cb (B = cb A² or cb A^{3/2}), A₀ and β; gap
        # nodes: r = 0, cb = 0, A = A₀ = β = 1, Q = 0 (a junction network sweeps over them)
        self.node_idx, self.node_cb = _line_aligned(total, 0.0), _line_aligned(total, 0.0)
        self.node_a0, self.node_b = _line_aligned(total, 1.0), _line_aligned(total, 1.0)
        self.A, self.Q = _line_aligned(total, 1.0), _line_aligned(total, 0.0)
        self.inv = _line_aligned(total, 1.0)            # scratch: 1/A at t_n, per node
        for s in range(self.n_seg):
            sl = self.segment_slice(s)
            cb = flux_coefficient(self.law, seg_a0[s], seg_b[s], self.rho)
            self.node_idx[sl] = 1.0 / self.dx[s]
            self.node_cb[sl], self.node_a0[sl], self.node_b[sl] = cb, seg_a0[s], seg_b[s]
        self.p_ref = np.zeros(self.n_seg)
        self.sa = np.zeros(self.n_seg)
        self.sb = np.zeros(self.n_seg)
        self.reset_state()
        self.wk = np.zeros((self.n_seg, 4))
        self.wk_state = np.zeros(self.n_seg)
        self.cycles = 0

    @property
    def total_nodes(self):
        return int(self.n.sum())

    @property
    def total_cells(self):
        return int((self.n - 1).sum())

    def set_reference_pressure(self, p_ref):
        self.p_ref = np.asarray(p_ref, float) * np.ones(self.n_seg)

    def reset_state(self):
        """A = A₀(x), Q = 0 in every segment."""
        for s in range(self.n_seg):
            self.A[self.segment_slice(s)] = self.node_a0[self.segment_slice(s)]
            self.Q[self.segment_slice(s)] = 0.0

    def set_state_from_pressure(self, p):
        """A(x) at pressure p (per segment), Q = 0."""
        p = np.asarray(p, float) * np.ones(self.n_seg)
        for s in range(self.n_seg):
            sl = self.segment_slice(s)
            if self.tap[s]:
                self.A[sl] = [area(self.law, p[s], a0, b, self.p_ref[s])
                              for a0, b in zip(self.node_a0[sl], self.node_b[sl])]
            else:
                self.A[sl] = area(self.law, p[s], self.a0[s], self.b[s], self.p_ref[s])
        self.Q[:] = 0.0

    def segment_slice(self, s):
        return slice(self.lo[s], self.lo[s] + self.n[s])

    def run_cycle(self, period, nt, ptab, lrow, rrow, ltype=None, rtype=None, qtab=None):
        """Advance every segment over one period, each driven by its own ends (segments joined
        at junctions are the coupled network's: cow_network.oned_network).

        ptab: (rows, nt) boundary pressures in Pa; lrow/rrow: the row of each segment's inlet and
        outlet; ltype/rtype: boundary types (default pressure); qtab: (rows, nt) flows, m³/s."""
        ns = self.n_seg
        ltype = np.zeros(ns, np.int64) if ltype is None else np.asarray(ltype, np.int64)
        rtype = np.zeros(ns, np.int64) if rtype is None else np.asarray(rtype, np.int64)
        ptab = np.ascontiguousarray(ptab, dtype=float)
        qtab = np.zeros((1, nt)) if qtab is None else np.ascontiguousarray(qtab, dtype=float)
        samples = np.zeros((ns, 6, nt))
        rint, vin, vmid, vout = np.zeros(ns), np.zeros(ns), np.zeros(ns), np.zeros(ns)
        steps = np.zeros(ns, np.int64)
        status = np.zeros(ns, np.int64)
        t0 = time.perf_counter()
        nodes = (self.A, self.Q, self.inv, self.node_idx, self.node_cb, self.node_a0, self.node_b)
        common = (self.lo, self.n, self.dx, self.tap, self.p_ref,
                  self.law, self.rho, self.kr, self.cfl, float(period), int(nt), ltype,
                  np.asarray(lrow, np.int64), rtype, np.asarray(rrow, np.int64), ptab, qtab,
                  self.wk, self.wk_state, self.sa, self.sb)
        results = (samples, rint, vin, vmid, vout, steps, status)
        mine, ptr = share_out(self.group_cost, numba.get_num_threads())
        K.run_independent(*nodes, self.order, self.group_ptr, mine, ptr, *common, *results)
        wall = time.perf_counter() - t0
        if np.any(status != K.OK):
            s = int(np.flatnonzero(status != K.OK)[0])
            what = {K.BAD_AREA: "non-positive area or non-finite flow",
                    K.BAD_BC: "no boundary state satisfies the boundary condition"}[int(status[s])]
            raise NumericalError(f"1D solver: segment '{self.names[s]}': {what} in cycle "
                                 f"{self.cycles + 1}")
        self.cycles += 1
        return OneDCycle(samples, rint / period, vin, vmid, vout, steps,
                         int(np.sum(steps * (self.n - 1))), wall)

    def wave_speeds(self) -> np.ndarray:
        """c₀ (m/s) of every segment: the tube law's wave speed at the reference area of its
        middle node."""
        mid = self.lo + (self.n - 1) // 2
        a0, b = self.node_a0[mid], self.node_b[mid]
        return np.array([wave_speed(self.law, x, x, y, self.rho) for x, y in zip(a0, b)])

    def place_nodes(self) -> np.ndarray:
        """(segments, 3) node indices of every segment's inlet, middle and outlet node (the
        places of OneDCycle.samples)."""
        return np.column_stack([self.lo, self.lo + (self.n - 1) // 2, self.lo + self.n - 1])

    def pressures(self, areas) -> np.ndarray:
        """The tube law's pressure (Pa) of areas (segments, 3, nt; m²) at the inlet, middle and
        outlet node of every segment (a tapered segment's own A₀, β there)."""
        nodes = self.place_nodes()
        a0, b = self.node_a0[nodes][:, :, None], self.node_b[nodes][:, :, None]
        p_ref = self.p_ref[:, None, None]
        if self.law == PAPER:
            return p_ref + b * (areas - a0)
        return p_ref + b * (np.sqrt(areas) - np.sqrt(a0)) / a0


def warm_up():
    """Load the compiled kernels (numba cache) with a few steps of one short vessel."""
    s = OneDSolver([0.01], [1.5e-3], [1.0e6], [3.0e-4], 1060.0, 3.5e-3)
    p = np.full((2, 5), 1.2e4)
    p[0] += 100.0
    s.set_reference_pressure(1.2e4)
    s.set_state_from_pressure(1.2e4)
    s.run_cycle(0.005, 5, p, [0], [1])

"""The coupled 1D network (cow_network.oned_network, network_kernel) alone: at every junction of
every sample, mass conservation and the pressure condition (total or static, oned.junction),
energy conserved at total-pressure junctions, rest stays rest, and what it lumps."""
import math

import numpy as np
import pytest

from cow_cam.territories import outlet_beds
from cow_heart.prescribed import PrescribedHeart
from cow_interfaces.errors import ConfigError
from cow_network.build import default_network_path
from cow_network.loader import load_network
from cow_network.model import NetworkModel
from cow_network.oned_network import OneDNetwork, lumped_notes
from cow_network.options import oned_options
from cow_network.taper import equivalent_radius

MMHG = 133.322387415


def network(junction, net=None, **opts):
    net = net or load_network(default_network_path())
    return OneDNetwork(NetworkModel(net, []), oned_options(
        {"mode": "network", "junction": junction, "dx_max_mm": 2.0, **opts}))


def run(nw, cycles=2, nt=100):
    """``cycles`` periods from rest at 90 mmHg with the root at a prescribed P_ao(t) and every
    outlet a Windkessel (R₁ its Z₀, C 0.01 mL/mmHg, R₂ the rest of its bed): the last one."""
    net = nw.net
    beds = outlet_beds([k.territory for k in net.sinks],
                       [net.terminal_segment(k.node).radius for k in net.sinks])
    p_ao = PrescribedHeart(None, 1.0, nt).p_ao
    nw.at_rest(90.0)
    r2 = beds.R_bed0 - nw.z_c
    for _ in range(cycles):
        cyc = nw.run_cycle(1.0, p_ao, nw.z_c, np.full(len(net.sinks), 0.01), r2, beds.P_v)
    return cyc


def junction_errors(nw, cyc):
    """Over every sample and every node of unknown pressure where segment ends meet: the
    largest |Σ flows in| / Σ |flows| (ends, elements, outlet), the largest departure (mmHg)
    of each end's static (or, at a total-pressure end, total) pressure from the node's, and
    the largest |Σ σ Q (P + ρu²/2)| / Σ |…| of the ends (the energy flux)."""
    sv = nw.solver
    rho = nw.net.density
    area = cyc.seg[:, [0, 4]] * 1e-6               # (segments, {inlet, outlet}, nt), m²
    flow = cyc.seg[:, [1, 5]] * 1e-6
    p_static = sv.pressures(cyc.seg[:, 0::2] * 1e-6)[:, [0, 2]]     # Pa
    u = flow / area
    head = p_static + 0.5 * rho * u * u
    mass = pres = energy = 0.0
    out_of = {int(n): j for j, n in enumerate(nw.out_node)}
    for i in range(len(nw.node_ids)):
        ks = nw.end_ids[nw.end_ptr[i]:nw.end_ptr[i + 1]]
        if nw.known[i] or len(ks) == 0:
            continue
        tot = np.zeros(cyc.seg.shape[2])
        mag = np.zeros_like(tot)
        e_tot, e_mag = np.zeros_like(tot), np.zeros_like(tot)
        p_node = cyc.pressure_all[i] * MMHG
        for k in ks:
            s, e = k // 2, k % 2
            sign = 1.0 if e == 1 else -1.0
            q = sign * flow[s, e] * 1e6
            tot += q
            mag += abs(q)
            e_tot += q * head[s, e]
            e_mag += abs(q * head[s, e])
            own = head[s, e] if nw.end_tot[k] else p_static[s, e]
            pres = max(pres, float(np.max(np.abs(own - p_node))) / MMHG)
        for t in nw.el_ids[nw.el_ptr[i]:nw.el_ptr[i + 1]]:
            q = cyc.element[t] if nw.el_b[t] == i else -cyc.element[t]
            tot += q
            mag += abs(q)
        if i in out_of:
            tot -= cyc.outlet[out_of[i]]
            mag += abs(cyc.outlet[out_of[i]])
        mass = max(mass, float(np.max(np.abs(tot) / mag)))
        if len(ks) >= 2 and not nw.el_ptr[i + 1] - nw.el_ptr[i] and i not in out_of:
            energy = max(energy, float(np.max(np.abs(e_tot) / e_mag)))
    return mass, pres, energy


@pytest.fixture(scope="module")
def cycles():
    out = {}
    for junction in ("total", "static"):
        nw = network(junction)
        out[junction] = (nw, run(nw))
    return out


@pytest.mark.parametrize("junction", ["total", "static"])
def test_every_junction_conserves_mass_and_its_pressure_condition(cycles, junction):
    """The default network (1D at Δx 2 mm, the carotids' and vertebrals' branch points, the
    Circle, the stenosis-free 0D links as lumped elements): at every one of 100 samples of a
    pulsatile cycle, mass is conserved at every node to 10⁻⁶ of its flows and every end meets
    its node's pressure — its total pressure where two or more branches meet (oned.junction
    total), its static pressure otherwise — to 10⁻⁶ mmHg."""
    nw, cyc = cycles[junction]
    mass, pres, _ = junction_errors(nw, cyc)
    assert mass < 1e-6
    assert pres < 1e-6
    assert cyc.balance < 1e-6
    meet = [i for i in range(len(nw.node_ids)) if not nw.known[i]
            and (nw.end_ptr[i + 1] - nw.end_ptr[i]) + (nw.el_ptr[i + 1] - nw.el_ptr[i]) >= 2]
    assert len(meet) > 10
    flagged = {int(nw.end_node[k]) for k in np.flatnonzero(nw.end_tot)}
    assert flagged == (set(meet) & set(nw.end_node.tolist()) if junction == "total" else set())


def test_total_pressure_junctions_conserve_the_energy_flux(cycles):
    """Σ σQ(P + ρu²/2) over the ends of a junction is H Σ σQ = 0 with total-pressure
    continuity; static continuity creates or destroys the difference of the kinetic terms
    (larger, by orders of magnitude, than the total's rounding)."""
    _, e_total = junction_errors(*cycles["total"])[1:]
    _, e_static = junction_errors(*cycles["static"])[1:]
    assert e_total < 1e-6
    assert e_static > 100 * e_total


def test_both_junctions_give_the_same_mean_flows_within_a_percent(cycles):
    """The kinetic pressure is ~1 % of the drops that set the mean flows."""
    q = {j: cycles[j][1].v_seg[:, 1] for j in cycles}
    big = np.abs(q["static"]) > 0.05 * np.max(np.abs(q["static"]))
    assert np.max(np.abs(q["total"][big] / q["static"][big] - 1)) < 0.01


def test_rest_stays_at_rest():
    """Uniform pressure everywhere (root, beds' P_v), no flow: the network stays there."""
    nw = network("total")
    net = nw.net
    nw.at_rest(80.0)
    ones = np.ones(len(net.sinks))
    cyc = nw.run_cycle(0.2, np.full(20, 80.0), nw.z_c, 0.01 * ones, 5.0 * ones, 80.0 * ones)
    assert np.max(np.abs(cyc.seg[:, 1::2])) < 1e-9
    assert np.max(np.abs(cyc.pressure_all - 80.0)) < 1e-9


def steep(net, factor):
    """The default network with its RMCA tapered linearly by ``factor`` end to end (its Eq 1
    resistance kept): returns the segment."""
    s = next(s for s in net.segments if s.label == "RMCA")
    r_in = s.radius * 2 / (1 + factor)
    s.radii = [(0.0, r_in), (s.length, factor * r_in)]
    s.radius = equivalent_radius(s.radii)
    return s


def test_a_steep_taper_and_a_short_segment_are_lumped_and_said():
    net = load_network(default_network_path())
    s = steep(net, 3.0)                              # a steep diffuser
    short = next(x for x in net.segments if x.label == "ACoA")
    short.length = 0.5e-3
    opts = oned_options({"mode": "network"})
    notes = lumped_notes(net, opts)
    text = "\n".join(notes)
    assert len(notes) == 2
    assert "ACoA" in text and "0.5 mm long" in text and "lower oned.lumped_below_mm" in text
    assert "RMCA" in text and "raise oned.taper_max_angle_deg" in text
    nw = OneDNetwork(NetworkModel(net, []), opts)
    assert set(nw.lumped_why) == {net.segments.index(s), net.segments.index(short)}
    loose = oned_options({"mode": "network", "taper_max_angle_deg": 90.0})
    assert len(lumped_notes(net, loose)) == 1


def test_a_network_without_1d_segments_long_enough_is_refused():
    net = load_network(default_network_path())
    for s in net.segments:
        s.length = min(s.length, 0.05)
    with pytest.raises(ConfigError, match="no segment of 1D model at least 100 mm long"):
        OneDNetwork(NetworkModel(net, []), oned_options({"mode": "network",
                                                         "lumped_below_mm": 100.0}))


def test_angle_of_a_linear_taper():
    from cow_network.taper import half_angle_deg
    assert half_angle_deg([(0.0, 1e-3), (10e-3, 2e-3)]) == pytest.approx(
        math.degrees(math.atan(0.1)))
    assert half_angle_deg([(0.0, 2e-3), (5e-3, 2e-3), (10e-3, 1.5e-3)]) == pytest.approx(
        math.degrees(math.atan(0.1)))


def test_alastruey_bed_compliances_split_each_territory_by_r_cubed():
    """``oned.bed_compliance: alastruey2007``: each territory's peripheral compliance of
    Alastruey et al. 2007 (Table 1) over its outlets, by r³ (mL/mmHg); the CAM's C_a is
    required otherwise."""
    from cow_interfaces.errors import ContractError
    from cow_network.model import BedLaw
    from cow_network.network_coupling import (ALASTRUEY_COMPLIANCE_SI, COMPLIANCE_SI,
                                              NetworkCoupling)

    net = load_network(default_network_path())
    model = NetworkModel(net, [])
    coupling = NetworkCoupling(model, oned_options({"mode": "network",
                                                    "bed_compliance": "alastruey2007"}))
    n = len(net.sinks)
    law = BedLaw.fixed(np.full(n, 5.0), np.full(n, 100.0))
    c = coupling.compliance(model, law)
    terr = [k.territory for k in net.sinks]
    radii = np.array([net.outlet_radius(k) for k in net.sinks])
    for t in set(terr):
        rows = [j for j, x in enumerate(terr) if x == t]
        assert c[rows].sum() == pytest.approx(ALASTRUEY_COMPLIANCE_SI[t[1:]] / COMPLIANCE_SI,
                                              rel=1e-12)
        w = radii[rows] ** 3
        assert np.allclose(c[rows] / c[rows].sum(), w / w.sum(), rtol=1e-12)
    cam = NetworkCoupling(model, oned_options({"mode": "network"}))
    with pytest.raises(ContractError, match="outlet_compliance"):
        cam.compliance(model, law)


def _node_pressures(sv):
    """The tube law's pressure (Pa) at every node of the solver's arrays (the paper's law)."""
    assert sv.law == 0
    return np.repeat(sv.p_ref, sv.n) + sv.node_b * (sv.A - sv.node_a0)


def test_a_shift_of_the_means_moves_every_pressure_and_flow_by_it():
    """OneDNetwork.shift_means (the warm start under a new bed law): each node's pressure by
    its ΔP̄, every 1D node's tube-law pressure by ΔP̄ linear between its segment's end nodes',
    its flow by the segment's ΔQ̄, the outlets' flows by theirs."""
    nw = network("total")
    net, sv = nw.net, nw.solver
    nw.at_rest(90.0)
    rng = np.random.default_rng(3)
    dp = rng.uniform(-5.0, 5.0, len(net.nodes))
    dq = rng.uniform(-1.0, 1.0, len(net.segments))
    dq_out = rng.uniform(-0.5, 0.5, len(net.sinks))
    p0, q0, pn0, out0 = _node_pressures(sv), sv.Q.copy(), nw.pn.copy(), nw.out_q.copy()
    moved = nw.shift_means(dp, dq, dq_out)
    assert np.allclose(moved[:len(net.nodes)], dp * MMHG, rtol=0, atol=1e-9)
    assert np.allclose(nw.pn - pn0, moved, rtol=0, atol=1e-9)
    p1 = _node_pressures(sv)
    for j, i in enumerate(nw.seg_1d):
        sl = sv.segment_slice(j)
        ends = moved[nw.end_node[2 * j]], moved[nw.end_node[2 * j + 1]]
        assert np.allclose(p1[sl] - p0[sl], np.linspace(*ends, sv.n[j]), rtol=0, atol=1e-6)
        assert np.allclose(sv.Q[sl] - q0[sl], dq[i] * 1e-6, rtol=0, atol=1e-18)
    assert np.allclose(nw.out_q - out0, dq_out * 1e-6, rtol=0, atol=1e-18)


class _Beds:
    """The default network's beds as fixed laws (Table A2), and the root's P_ao(t): one outer
    iteration of NetworkCoupling (its cycles, Eq 9's update) under the resting beds, then
    ``mean(factor)``: the 0D means of the beds ``factor`` times as resistive."""

    def __init__(self):
        self.net = load_network(default_network_path())
        self.beds = outlet_beds([k.territory for k in self.net.sinks],
                                [self.net.terminal_segment(k.node).radius
                                 for k in self.net.sinks])
        self.p_ao = PrescribedHeart(None, 1.0, 100).p_ao

    def law(self, factor=1.0):
        from cow_network.model import BedLaw

        return BedLaw.fixed(self.beds.P_v, factor * self.beds.R_bed0)

    def mean(self, model, law):
        return model.solve_mean(float(self.p_ao.mean()), law, nt=100)

    def coupled_once(self, opts):
        from cow_network.network_coupling import NetworkCoupling

        model = NetworkModel(self.net, [])
        nc = NetworkCoupling(model, opts)
        law = self.law()
        nc.cycle(model, self.p_ao, law, self.mean(model, law), 1.0)
        nc.couple(model, 1.0)
        return model, nc


def test_the_warm_start_after_a_new_bed_law_is_closer_to_periodic():
    """NetworkCoupling.cycle after Eq 9's update and a new bed law (every bed 15 % more
    resistive): the first cycle from the state shifted by the change of the 0D means is
    several times closer to the new periodic state than the first cycle from the last state as
    it is (node pressures, relative to the largest), and it gets there in no more cycles."""
    import dataclasses

    b = _Beds()
    opts = oned_options({"mode": "network", "dx_max_mm": 2.0, "bed_compliance": "alastruey2007"})
    first, periodic, cycles = {}, {}, {}
    for shifted in (True, False):
        model, nc = b.coupled_once(opts)
        if not shifted:
            nc.reference = None
        law = b.law(1.15)
        mean = b.mean(model, law)
        nc.opts = dataclasses.replace(opts, cycles_max=1)
        first[shifted] = nc.cycle(model, b.p_ao, law, mean, 1.0).pressure
        nc.opts = opts
        periodic[shifted] = nc.cycle(model, b.p_ao, law, mean, 1.0).pressure
        cycles[shifted] = 1 + nc.cycles_run
    scale = np.max(np.abs(periodic[True]))
    assert np.max(np.abs(periodic[True] - periodic[False])) < 1e-3 * scale
    err = {k: np.max(np.abs(first[k] - periodic[True])) / scale for k in first}
    assert err[True] < 0.3 * err[False], err
    assert cycles[True] <= cycles[False], cycles


def test_a_restored_coupling_continues_bit_for_bit(tmp_path):
    """A checkpoint between outer iterations (NetworkCoupling.state through a checkpoint file,
    restored into a new coupling of the same model) keeps what the warm start reads — the
    reference means, the last cycle's pressures: the next cycle under a new bed law is the
    uninterrupted one's, bit for bit."""
    from cow_interfaces import checkpoint
    from cow_network.network_coupling import NetworkCoupling

    b = _Beds()
    opts = oned_options({"mode": "network", "dx_max_mm": 2.0, "bed_compliance": "alastruey2007",
                         "cycles_max": 2})
    model, nc = b.coupled_once(opts)
    assert nc.reference is not None
    twin = NetworkModel(b.net, [])
    twin.resistance = model.resistance.copy()
    back = NetworkCoupling(twin, opts)
    path = checkpoint.save(str(tmp_path / "network.npz"), nc.state())
    back.restore(checkpoint.load(path))
    held = nc.network.state()                   # a state kept in memory is a copy: the
    kept = {k: np.copy(v) for k, v in held.items()}     # cycles below leave it as it was
    law = b.law(1.15)
    out = [c.cycle(m, b.p_ao, law, b.mean(m, law), 1.0) for c, m in ((nc, model), (back, twin))]
    assert np.array_equal(out[0].pressure, out[1].pressure)
    assert np.array_equal(out[0].flow, out[1].flow)
    assert not np.array_equal(nc.network.pn, kept["pn"])
    assert all(np.array_equal(held[k], kept[k]) for k in kept)


def test_a_zero_percent_stenosis_is_no_element():
    """A 0 % stenosis (Eq 11–12's excess vanishes) adds no lumped element — one of zero
    resistance and inertance would leave its two nodes singular (it failed in cycle 1) — and
    the network runs as without it, bit for bit; a 50 % one is an element at the segment's
    end."""
    from cow_network.stenosis import Stenosis

    net = load_network(default_network_path())
    cycles = {}
    for sev in (None, 0.0, 50.0):
        stenoses = [] if sev is None else [Stenosis("RICA", sev, 5e-3)]
        nw = OneDNetwork(NetworkModel(net, stenoses), oned_options(
            {"mode": "network", "junction": "total", "dx_max_mm": 2.0}))
        assert nw.n_stenosis_elements == (1 if sev else 0)
        cycles[sev] = run(nw, cycles=1)
    assert np.array_equal(cycles[0.0].seg, cycles[None].seg)
    assert not np.array_equal(cycles[50.0].seg, cycles[None].seg)

"""0D solve (Eq 1, 2, 7): a hand-solved network, all samples at once, mass conservation."""
import numpy as np
import pytest

from cow_network.build import default_network_path
from cow_network.loader import load_network, parse_network
from cow_network.model import BedLaw, NetworkModel
from cow_network.zerod import ZeroDNetwork, poiseuille_resistance, segment_resistances


def test_poiseuille_eq1():
    # 8 μ L / (π r⁴) with μ = 0.0045 Pa·s, L = 0.1 m, r = 2 mm → 7.1620e7 Pa·s/m³
    r = poiseuille_resistance(0.1, 0.002, 0.0045)
    assert r == pytest.approx(8 * 0.0045 * 0.1 / (np.pi * 0.002 ** 4) / 1.33322387415e8, rel=1e-12)
    assert r == pytest.approx(0.537192, rel=1e-5)


def three_segment():
    doc = {"format": "cowsim.network/1", "name": "three",
           "units": {"length": "mm", "radius": "mm", "pressure": "mmHg"},
           "aortic_node": "AO", "nodes": [{"id": n} for n in ("AO", "J", "o1", "o2")],
           "segments": [
               {"id": "s1", "from": "AO", "to": "J", "length": 10, "radius": 1, "resistance": 2.0},
               {"id": "s2", "from": "J", "to": "o1", "length": 10, "radius": 1, "resistance": 4.0},
               {"id": "s3", "from": "J", "to": "o2", "length": 10, "radius": 1, "resistance": 6.0}],
           "sources": ["s1"],
           "sinks": [{"node": "o1", "territory": "RMCA"}, {"node": "o2", "territory": "LMCA"}]}
    return parse_network(doc, "three")


def test_hand_solved_three_segments():
    # P_ao = 100; outlets: beds of 10 and 20 mmHg·s/mL to 5 mmHg.
    # Node J: (100 − P)/2 = (P − 5)/14 + (P − 5)/26  ⇒  P_J = 9200/111 mmHg.
    z = ZeroDNetwork(three_segment())
    z.factor([2.0, 4.0, 6.0], [10.0, 20.0])
    sol = z.solve(np.array([100.0]), np.array([5.0, 5.0]))
    pj = 9200.0 / 111.0
    assert sol.pressure[1, 0] == pytest.approx(pj, rel=1e-13)
    q1, q2 = (pj - 5) / 14, (pj - 5) / 26
    assert sol.flow[:, 0] == pytest.approx([(100 - pj) / 2, q1, q2], rel=1e-13)
    assert sol.outlet_flow[:, 0] == pytest.approx([q1, q2], rel=1e-13)
    assert sol.pressure[2, 0] == pytest.approx(5 + 10 * q1, rel=1e-13)
    assert sol.inflow[0] == pytest.approx(q1 + q2, rel=1e-13)


def test_all_samples_at_once_equal_one_by_one():
    z = ZeroDNetwork(three_segment())
    z.factor([2.0, 4.0, 6.0], [10.0, 20.0])
    p = 90 + 30 * np.sin(np.linspace(0, 2 * np.pi, 50, endpoint=False))
    batch = z.solve(p, np.array([5.0, 5.0]))
    for k in (0, 17, 49):
        one = z.solve(p[k:k + 1], np.array([5.0, 5.0]))
        assert np.allclose(batch.flow[:, k], one.flow[:, 0], rtol=1e-14, atol=0)


def test_mass_conserved_on_default_network():
    net = load_network(default_network_path())
    model = NetworkModel(net)
    r = segment_resistances(net)
    beds = np.linspace(50, 400, len(net.sinks))
    law = BedLaw.fixed(np.full(len(beds), 5.0), beds)
    p = 96 + 20 * np.sin(np.linspace(0, 2 * np.pi, 100, endpoint=False))
    mean = model.solve_mean(float(p.mean()), law)
    cyc = model.solve_cycle(p, law, mean)
    assert cyc.residual < 1e-10 and mean.residual < 1e-10
    # independent check: nodal balance from the flows
    idx = net.node_index
    bal = np.zeros((len(idx), p.size))
    for i, s in enumerate(net.segments):
        bal[idx[s.a]] -= cyc.flow[i]
        bal[idx[s.b]] += cyc.flow[i]
    for j, k in enumerate(net.sinks):
        bal[idx[k.node]] -= cyc.outlet_flow[j]
    bal[idx[net.aortic_node]] += cyc.inflow
    assert np.max(np.abs(bal)) / np.max(np.abs(cyc.flow)) < 1e-10
    # the mean of the pulsatile solution is the mean solution
    assert np.allclose(cyc.flow.mean(axis=1), mean.flow, rtol=1e-10, atol=1e-12)
    assert r.min() > 0

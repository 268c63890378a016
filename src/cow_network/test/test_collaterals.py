"""Pial collaterals and occlusion in the network model (cow_network.collaterals, the variant
edit 'occlude'): a hand-solved network with one anastomosis, the grade's resistance (Eq 1 in
parallel), the border zones of the default network, occlusion as zero conductance."""
import math

import numpy as np
import pytest

from cow_interfaces.errors import ConfigError
from cow_network.build import default_network_path, network_for
from cow_network.options import anatomy_options
from cow_network.collaterals import (GRADES, add_collaterals, border_links, parse_collaterals,
                                     zone_resistance)
from cow_network.conversions import sinks_payload
from cow_network.loader import load_network, parse_network
from cow_network.model import BedLaw, NetworkModel
from cow_network.variants import apply_variant
from cow_network.zerod import ZeroDNetwork, poiseuille_resistance


def aca_mca():
    """AO → J (R 2), J → o1 (R 4, an ACA outlet), J → o2 (R 6, an MCA outlet)."""
    doc = {"format": "cowsim.network/1", "name": "two-territories",
           "units": {"length": "mm", "radius": "mm", "pressure": "mmHg"},
           "aortic_node": "AO",
           "nodes": [{"id": "AO", "xyz": [0, 0, 0]}, {"id": "J", "xyz": [0, 10, 0]},
                     {"id": "o1", "xyz": [-5, 20, 0]}, {"id": "o2", "xyz": [5, 20, 0]}],
           "segments": [
               {"id": "s1", "from": "AO", "to": "J", "length": 10, "radius": 1, "resistance": 2.0},
               {"id": "s2", "from": "J", "to": "o1", "length": 10, "radius": 1, "resistance": 4.0},
               {"id": "s3", "from": "J", "to": "o2", "length": 10, "radius": 1,
                "resistance": 6.0}],
           "sources": ["s1"],
           "sinks": [{"node": "o1", "territory": "RACA"}, {"node": "o2", "territory": "RMCA"}]}
    return parse_network(doc, "two-territories")


def test_zone_resistance_is_eq1_in_parallel_and_falls_with_grade():
    mu, length = 0.0045, 0.02
    for g, (n, d_mm) in GRADES.items():
        r = zone_resistance(g, length, mu)
        if n == 0:
            assert r == math.inf
        else:
            assert r == pytest.approx(poiseuille_resistance(length, d_mm / 2e3, mu) / n,
                                      rel=1e-12)
    rs = [zone_resistance(g, length, mu) for g in sorted(GRADES)]
    assert all(a > b for a, b in zip(rs, rs[1:]))          # conductance grows with the grade


def test_hand_solved_network_with_one_anastomosis():
    # s3 occluded: the MCA outlet o2 is fed only through the anastomosis from o1.
    # Beds: o1 10, o2 20 mmHg·s/mL to 5 mmHg; P_ao = 100. Unknowns P_J, P_1, P_2:
    #   (100 − P_J)/2 = (P_J − P_1)/4
    #   (P_J − P_1)/4 = (P_1 − 5)/10 + (P_1 − P_2)/R_c
    #   (P_1 − P_2)/R_c = (P_2 − 5)/20
    net = apply_variant(aca_mca(), [{"occlude": "s3"}])
    net = add_collaterals(net, parse_collaterals({"grade": 3}))
    assert [s.model for s in net.segments] == ["1d", "1d", "occluded", "collateral"]
    rc = zone_resistance(3, 0.02, net.viscosity)
    col = net.segments[-1]
    assert (col.a, col.b, col.resistance) == ("o1", "o2", pytest.approx(rc, rel=1e-12))
    g = 1.0 / rc
    A = np.array([[0.5 + 0.25, -0.25, 0.0],
                  [-0.25, 0.25 + 0.1 + g, -g],
                  [0.0, -g, g + 0.05]])
    b = np.array([50.0, 0.5, 0.25])
    pj, p1, p2 = np.linalg.solve(A, b)
    z = ZeroDNetwork(net)
    z.factor([2.0, 4.0, 6.0, rc], [10.0, 20.0])
    sol = z.solve(np.array([100.0]), np.array([5.0, 5.0]))
    idx = net.node_index
    assert sol.pressure[[idx["J"], idx["o1"], idx["o2"]], 0] == pytest.approx([pj, p1, p2],
                                                                           rel=1e-12)
    assert sol.flow[2, 0] == 0.0                                  # the occluded segment
    assert sol.flow[3, 0] == pytest.approx((p1 - p2) / rc, rel=1e-12)
    assert sol.outlet_flow[1, 0] == pytest.approx(sol.flow[3, 0], rel=1e-12)
    assert sol.inflow[0] == pytest.approx(sol.outlet_flow[:, 0].sum(), rel=1e-12)
    assert sol.residual < 1e-12


def test_grade_zero_or_absent_leaves_the_network_unchanged():
    net = load_network(default_network_path())
    assert add_collaterals(net, parse_collaterals(None)) is net
    assert add_collaterals(net, parse_collaterals({"grade": 0})) is net
    same = network_for(anatomy_options({"network": default_network_path()}))
    assert [(s.id, s.model, s.resistance) for s in same.segments] == \
        [(s.id, s.model, s.resistance) for s in net.segments]


def test_default_network_border_zones():
    net = load_network(default_network_path())
    links = border_links(net)
    zones = {z for z, *_ in links}
    assert zones == {"RACA-RMCA", "RPCA-RMCA", "LACA-LMCA", "LPCA-LMCA"}
    terr = {k.node: k.territory for k in net.sinks}
    for zone, a, b, share in links:
        up, mca = zone.split("-")
        assert (terr[a], terr[b]) == (up, mca)
        n = sum(1 for z, *_ in links if z == zone)
        assert share == pytest.approx(1.0 / n)
    # the zone's conductance is shared by its links: the links of a zone in parallel give R_zone
    withc = add_collaterals(net, parse_collaterals({"grade": 2}))
    cols = [s for s in withc.segments if s.model == "collateral"]
    assert len(cols) == len(links)
    zone = [s for s in cols if s.label.startswith("LMA_RACA-RMCA_")]
    assert 1.0 / sum(1.0 / s.resistance for s in zone) == pytest.approx(
        zone_resistance(2, 0.02, net.viscosity), rel=1e-12)


def test_explicit_links_and_errors():
    net = aca_mca()
    out = add_collaterals(net, parse_collaterals({"grade": 1, "links": [{"from": "o1",
                                                                         "to": "o2"}]}))
    assert out.segments[-1].resistance == pytest.approx(zone_resistance(1, 0.02, net.viscosity))
    for spec, msg in (({"grade": 5}, "grade"), ({"grade": 2, "width": 1}, "unknown field"),
                      ({"grade": 2, "length_mm": 0}, "length_mm"),
                      ({"grade": 2, "links": [{"from": "o1"}]}, r"links\[0\]"),
                      ("good", "mapping")):
        with pytest.raises(ConfigError, match=msg):
            parse_collaterals(spec)
    with pytest.raises(ConfigError, match="not an outlet"):
        add_collaterals(net, parse_collaterals({"grade": 1, "links": [{"from": "J",
                                                                       "to": "o2"}]}))
    lone = parse_network({**_doc_one_territory()}, "one")
    with pytest.raises(ConfigError, match="border zone"):
        add_collaterals(lone, parse_collaterals({"grade": 2}))


def _doc_one_territory():
    return {"format": "cowsim.network/1", "name": "one",
            "units": {"length": "mm", "radius": "mm", "pressure": "mmHg"},
            "aortic_node": "AO", "nodes": [{"id": n} for n in ("AO", "o1")],
            "segments": [{"id": "s1", "from": "AO", "to": "o1", "length": 10, "radius": 1}],
            "sources": ["s1"], "sinks": [{"node": "o1", "territory": "RMCA"}]}


def test_occlusion_cuts_off_and_is_reported():
    net = apply_variant(aca_mca(), [{"occlude": "s3"}])
    assert net.cut_off_sinks() == [1]
    assert sinks_payload(net)[1]["cut_off"] is True and "cut_off" not in sinks_payload(net)[0]
    fed = add_collaterals(net, parse_collaterals({"grade": 1}))
    assert fed.cut_off_sinks() == []
    # a stenosis cannot sit on an occluded segment; an occlusion may not strand a node
    from cow_network.model import parse_stenoses
    with pytest.raises(ConfigError, match="occluded"):
        NetworkModel(net, parse_stenoses([{"segment": "s3", "severity_pct": 50}]))
    with pytest.raises(ConfigError, match="neither inflow nor an outlet"):
        apply_variant(_chain(), [{"occlude": "a"}, {"occlude": "b"}])
    with pytest.raises(ConfigError, match="not in network"):
        apply_variant(aca_mca(), [{"occlude": "nope"}])


def _chain():
    return parse_network({"format": "cowsim.network/1", "name": "chain",
                          "units": {"length": "mm", "radius": "mm", "pressure": "mmHg"},
                          "aortic_node": "AO", "nodes": [{"id": n} for n in
                                                         ("AO", "J", "K", "L", "o1", "o2")],
                          "segments": [
                              {"id": "s", "from": "AO", "to": "J", "length": 10, "radius": 1},
                              {"id": "a", "from": "J", "to": "K", "length": 10, "radius": 1},
                              {"id": "b", "from": "K", "to": "L", "length": 10, "radius": 1},
                              {"id": "c", "from": "J", "to": "o1", "length": 10, "radius": 1},
                              {"id": "d", "from": "L", "to": "o2", "length": 10, "radius": 1},
                              {"id": "e", "from": "J", "to": "L", "length": 12, "radius": 1}],
                          "sources": ["s"],
                          "sinks": [{"node": "o1", "territory": "RMCA"},
                                    {"node": "o2", "territory": "LMCA"}]}, "chain")


def test_mass_balance_with_collaterals_on_the_default_network():
    net = load_network(default_network_path())
    net = add_collaterals(apply_variant(net, [{"occlude": "RMCA"}]),
                          parse_collaterals({"grade": 3}))
    model = NetworkModel(net)
    n = model.n_outlets
    bed = BedLaw.fixed(np.full(n, 5.0), np.full(n, 40.0))
    mean = model.solve_mean(95.0, bed)
    assert mean.residual < 1e-12
    i = net.segment_index[net.segment("RMCA").id]
    assert mean.flow[i] == 0.0
    assert np.all(mean.outlet_flow > 0)                 # every MCA outlet fed through the LMAs
    assert mean.inflow == pytest.approx(mean.outlet_flow.sum(), rel=1e-10)

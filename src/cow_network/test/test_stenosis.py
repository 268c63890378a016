"""Young–Tsai stenosis (Eq 11–12) in the 0D network and the 1D segments."""
import numpy as np
import pytest
from scipy.optimize import brentq

from cow_cam.territories import outlet_beds
from cow_network.build import default_network_path
from cow_network.coupling import OneDCoupling
from cow_network.loader import load_network, parse_network
from cow_network.model import BedLaw, NetworkModel, parse_stenoses
from cow_network.stenosis import (Stenosis, excess_coefficients, severity_from_diameters,
                                  throat_diameter, young_tsai_coefficients)
from cow_interfaces.errors import ConfigError
from cow_interfaces.units import MMHG_PA, ML_M3

RHO, MU = 1050.0, 0.0045


@pytest.fixture(scope="module")
def net():
    return load_network(default_network_path())


def law_for(net):
    b = outlet_beds([k.territory for k in net.sinks],
                    [net.terminal_segment(k.node).radius for k in net.sinks])
    return BedLaw.fixed(b.P_v, b.R_bed0)


def test_eq11_eq12_formulas():
    r, ls, sev = 1.0e-3, 5e-3, 60.0
    d0 = 2 * r
    ds = throat_diameter(d0, sev)
    assert severity_from_diameters(d0, ds) == pytest.approx(sev)
    a0, a_s = np.pi * d0 ** 2 / 4, np.pi * ds ** 2 / 4
    kv = 32 * (0.83 * ls + 1.64 * ds) * a0 ** 2 / (d0 * a_s ** 2)
    a, b = young_tsai_coefficients(r, ls, sev, RHO, MU)
    assert a == pytest.approx(kv * MU / (a0 * d0) * ML_M3 / MMHG_PA)
    assert b == pytest.approx(1.52 * RHO / (2 * a0 ** 2) * (a0 / a_s - 1) ** 2
                              * ML_M3 ** 2 / MMHG_PA)
    # the viscous term is Poiseuille through the equivalent throat length 0.83 Ls + 1.64 Ds
    la = 0.83 * ls + 1.64 * ds
    assert a == pytest.approx(8 * np.pi * MU * la / a_s ** 2 * ML_M3 / MMHG_PA)


def test_zero_severity_equals_healthy_run(net):
    law = law_for(net)
    healthy = NetworkModel(net).solve_mean(96.0, law)
    zero = NetworkModel(net, [Stenosis("RP1", 0.0, 2.5e-3)]).solve_mean(96.0, law)
    assert np.array_equal(healthy.flow, zero.flow)
    a, b = excess_coefficients(1e-3, 2.5e-3, 0.0, RHO, MU)
    assert a == 0.0 and b == 0.0


def test_effective_resistance_grows_with_severity(net):
    seg = net.segment("RP1")
    q = 0.8
    prev = -1.0
    for sev in np.arange(0, 100, 1.0):
        a, b = excess_coefficients(seg.radius, 2.5e-3, min(sev, 99.0), RHO, MU)
        r = a + b * q
        assert r > prev or (sev == 0 and r == 0.0)
        prev = r


def test_newton_matches_direct_root():
    """A single path AO → s (stenosed) → outlet: flow from the scalar equation directly."""
    doc = {"format": "cowsim.network/1", "name": "one",
           "units": {"length": "mm", "radius": "mm", "pressure": "mmHg"},
           "aortic_node": "AO", "nodes": [{"id": "AO"}, {"id": "J"}, {"id": "o"}],
           "segments": [{"id": "in", "from": "AO", "to": "J", "length": 50, "radius": 2},
                        {"id": "s", "from": "J", "to": "o", "length": 20, "radius": 1}],
           "sources": ["in"], "sinks": [{"node": "o", "territory": "RMCA"}]}
    net = parse_network(doc, "one")
    st = Stenosis("s", 85.0, 5e-3)
    model = NetworkModel(net, [st])
    law = BedLaw.fixed(np.array([5.0]), np.array([40.0]))
    q = model.solve_mean(100.0, law).flow[1]
    r_lin = model.base_resistance.sum() + 40.0
    a, b = excess_coefficients(1e-3, 5e-3, 85.0, net.density, net.viscosity)
    direct = brentq(lambda x: 100.0 - 5.0 - r_lin * x - (a + b * abs(x)) * x, 1e-9, 10.0,
                    xtol=1e-14)
    assert q == pytest.approx(direct, rel=1e-9)


@pytest.mark.parametrize("sev", [50.0, 90.0, 99.0])
def test_stable_to_99_percent_with_1d(net, sev):
    model = NetworkModel(net, [Stenosis("RP1", sev, 2.5e-3)])
    law = law_for(net)
    p = 96 + 20 * np.sin(np.linspace(0, 2 * np.pi, 100, endpoint=False))
    coupling = OneDCoupling(model, {"gamma": 0.5})
    for _ in range(3):
        mean = model.solve_mean(float(p.mean()), law)
        cyc = model.solve_cycle(p, law, mean)
        res = coupling.run_cycle(model, cyc.pressure, 1.0)
    assert np.all(np.isfinite(cyc.flow)) and np.all(np.isfinite(model.resistance))
    assert np.all(res.cycle_data.a_mid > 0)
    i = net.segment_index["RP1"]
    healthy = NetworkModel(net).solve_mean(96.0, law).flow[i]
    assert 0 <= mean.flow[i] < healthy


@pytest.mark.parametrize("item, problem", [
    ({"segment": "RP1", "severity_pct": 120}, r"'severity_pct' = 120 outside 0\.\.99"),
    ({"segment": "RP1", "severity_pct": -5}, r"'severity_pct' = -5 outside 0\.\.99"),
    ({"segment": "RP1", "severity_pct": 50, "length_mm": 0}, r"'length_mm' = 0 outside"),
    ({"segment": "RP1"}, "field 'severity_pct' is required"),
    ({"segment": "RP1", "severity_pct": "70%"}, r"'severity_pct' must be a number \(got '70%'\)"),
    ({"segment": "RP1", "severity_pct": 50, "shape": "round"},
     r"unknown field 'shape' \(valid: segment, severity_pct, length_mm\)"),
    ({"segment": "RP1", "severity": 50}, r"unknown field 'severity' \(did you mean "
                                         r"'severity_pct'\? valid"),
    ({"severity_pct": 50}, "field 'segment' is required"),
])
def test_bad_stenosis_entries(item, problem):
    with pytest.raises(ConfigError, match=problem) as e:
        parse_stenoses([item], "scenario.yaml: stenosis")
    assert str(e.value).startswith("scenario.yaml: stenosis[0]: ")


def test_stenosis_longer_than_segment(net):
    with pytest.raises(ConfigError, match="exceeds the segment length"):
        NetworkModel(net, [Stenosis("ACoA", 50.0, 10e-3)])
    with pytest.raises(ConfigError, match="not in network"):
        NetworkModel(net, [Stenosis("NOPE", 50.0, 1e-3)])

"""Inflow conditions per source (cow_network.inlets): a prescribed flow (Neumann) and a
prescribed pressure behind a proximal resistance (Robin) against their analytic answers, the
mean and cycle solves in agreement, a Windkessel outlet harmonic by harmonic, waveform files,
and the one-line errors of bad conditions."""
import json

import numpy as np
import pytest

from cow_interfaces.errors import ConfigError
from cow_network.inlets import InletCondition
from cow_network.loader import load_network, parse_network, self_contained, to_document
from cow_network.model import BedLaw, NetworkModel
from cow_network.zerod import ZeroDNetwork, solve_periodic, windkessel_impedance

R1, R2, R_OUT, P_V = 0.4, 0.6, 50.0, 5.0      # mmHg·s/mL, mmHg
NT = 64


def chain(inflow, aortic=None, fmt="cowsim.network/2"):
    """IN → (source RICA, R1) → M → (RMCA, R2) → O, the outlet, the source's inflow given."""
    return {"format": fmt, "name": "chain",
            "units": {"length": "mm", "radius": "mm", "pressure": "mmHg"},
            "aortic_node": aortic,
            "nodes": [{"id": "IN"}, {"id": "M"}, {"id": "O"}],
            "segments": [{"id": "S1", "from": "IN", "to": "M", "length": 20, "radius": 2,
                          "label": "RICA", "resistance": R1},
                         {"id": "S2", "from": "M", "to": "O", "length": 20, "radius": 1.5,
                          "label": "RMCA", "resistance": R2}],
            "sources": [{"segment": "RICA", "inflow": inflow}],
            "sinks": [{"node": "O", "territory": "RMCA"}]}


def pulse(nt=NT, mean=4.0):
    t = np.arange(nt) / nt
    return mean * (1 + 0.5 * np.sin(2 * np.pi * t) + 0.2 * np.cos(6 * np.pi * t))


def samples(values, period=0.8):
    return [[i * period / len(values), float(v)] for i, v in enumerate(values)]


def solve_chain(doc):
    net = parse_network(doc)
    zd = ZeroDNetwork(net)
    zd.factor([R1, R2], [R_OUT])
    return net, zd, zd.solve(np.zeros(NT), [P_V], inlets=zd.inlet_loads(NT))


def test_prescribed_flow_is_a_neumann_condition():
    q = pulse()
    net, zd, sol = solve_chain(chain({"kind": "flow", "samples": samples(q), "unit": "mL/s"}))
    assert net.aortic_node is None and zd.aortic is None
    # the waveform enters as given (time-normalised: NT samples of a 0.8 s cycle on NT phases)
    np.testing.assert_allclose(sol.flow, np.vstack([q, q]), rtol=1e-12)
    p_in = sol.pressure[net.node_index["IN"]]
    np.testing.assert_allclose(p_in, P_V + (R1 + R2 + R_OUT) * q, rtol=1e-12)
    assert sol.residual < 1e-12 and not np.any(sol.inflow)


def test_prescribed_pressure_behind_a_proximal_resistance():
    p = 90.0 + 20.0 * np.sin(2 * np.pi * np.arange(NT) / NT)
    r_p = 2.0
    net, zd, sol = solve_chain(chain({"kind": "pressure", "samples": samples(p),
                                      "unit": "mmHg", "R_proximal": r_p}))
    np.testing.assert_allclose(sol.flow[0], (p - P_V) / (r_p + R1 + R2 + R_OUT), rtol=1e-12)
    assert sol.residual < 1e-12


def test_units_and_time_normalisation():
    # mL/min, a closed cycle (the last sample repeats the first at t = T), a 1.2 s period
    t = np.linspace(0.0, 1.2, 7)
    v = 240.0 + 60.0 * np.sin(2 * np.pi * t / 1.2)
    net = parse_network(chain({"kind": "flow", "unit": "mL/min", "period_s": 1.2,
                               "samples": [[a, b] for a, b in zip(t, v)]}))
    c = net.inflow["S1"]
    assert c.period == 1.2 and len(c.t) == 6
    np.testing.assert_allclose(c.samples(6), v[:-1] / 60.0, rtol=1e-12)
    assert c.mean() == pytest.approx(4.0, rel=1e-12)          # trapezoid over the cycle
    # a constant value
    net = parse_network(chain({"kind": "flow", "value": 3.0, "unit": "mL/s"}))
    assert np.all(net.inflow["S1"].samples(5) == 3.0)


def test_mean_solve_agrees_with_the_cycle():
    q = pulse()
    net = parse_network(chain({"kind": "flow", "samples": samples(q), "unit": "mL/s"}))
    model = NetworkModel(net)
    bed = BedLaw.fixed([P_V], [R_OUT])
    mean = model.solve_mean(0.0, bed, nt=NT)
    cyc = model.solve_cycle(np.zeros(NT), bed, mean, 0.8)
    np.testing.assert_allclose(cyc.flow.mean(axis=1), mean.flow, rtol=1e-12)
    np.testing.assert_allclose(cyc.pressure.mean(axis=1), mean.pressure, rtol=1e-12)
    assert mean.flow[0] == pytest.approx(q.mean(), rel=1e-12)


def test_flow_into_a_windkessel_harmonic_by_harmonic():
    wk = {"kind": "windkessel", "R1": 5.0, "C": 0.02, "R2": 45.0}
    doc = chain({"kind": "flow", "samples": samples(pulse()), "unit": "mL/s"})
    doc["sinks"][0]["model"] = wk
    net = parse_network(doc)
    zd = ZeroDNetwork(net)
    period = 0.8
    omega = 2 * np.pi * np.fft.rfftfreq(NT, d=period / NT)
    z = windkessel_impedance(5.0, 0.02, 45.0, omega)[None, :]
    loads = zd.inlet_loads(NT)
    sol = solve_periodic(zd, [R1, R2], np.zeros(NT), z, [P_V], loads)
    qh = np.fft.rfft(loads[1][0])
    ph = np.fft.rfft(sol.pressure[net.node_index["IN"]])
    expect = qh * (R1 + R2 + z[0])
    expect[0] += P_V * NT
    np.testing.assert_allclose(ph, expect, rtol=1e-10, atol=1e-9)
    assert sol.residual < 1e-10


def test_mixed_sources_heart_and_prescribed():
    """AO feeds LICA through a coupling segment; RICA has its own flow; both meet at M."""
    doc = {"format": "cowsim.network/2", "name": "mixed",
           "units": {"length": "mm", "radius": "mm", "pressure": "mmHg"},
           "aortic_node": "AO",
           "nodes": [{"id": n} for n in ("AO", "L0", "IN", "M", "O")],
           "segments": [{"id": "C", "from": "AO", "to": "L0", "length": 50, "radius": 3,
                         "model": "0d", "resistance": 0.1},
                        {"id": "L", "from": "L0", "to": "M", "length": 20, "radius": 2,
                         "label": "LICA", "resistance": 0.5},
                        {"id": "R", "from": "IN", "to": "M", "length": 20, "radius": 2,
                         "label": "RICA", "resistance": 0.5},
                        {"id": "D", "from": "M", "to": "O", "length": 20, "radius": 1.5,
                         "label": "RMCA", "resistance": 1.0}],
           "sources": ["LICA", {"segment": "RICA", "inflow": {"kind": "flow", "value": 1.0,
                                                               "unit": "mL/s"}}],
           "sinks": [{"node": "O", "territory": "RMCA"}]}
    net = parse_network(doc)
    zd = ZeroDNetwork(net)
    zd.factor([0.1, 0.5, 0.5, 1.0], [R_OUT])
    sol = zd.solve(np.array([100.0]), [P_V], inlets=zd.inlet_loads(1))
    q_heart = (100.0 - P_V - (R_OUT + 1.0) * 1.0) / (0.1 + 0.5 + R_OUT + 1.0)
    assert q_heart > 0 and sol.inflow[0] == pytest.approx(q_heart, rel=1e-12)
    assert sol.flow[2, 0] == pytest.approx(1.0, rel=1e-12)
    assert sol.outlet_flow[0, 0] == pytest.approx(1.0 + q_heart, rel=1e-12)
    assert net.inflow_kinds() == {"LICA": "heart", "RICA": "flow"}


def test_waveform_file_round_trip(tmp_path):
    q = pulse(40)
    with open(tmp_path / "ica.csv", "w") as f:
        f.write("# PC-MRI, right ICA\nt_s,q_ml_min\n")
        for i, v in enumerate(q):
            f.write(f"{i * 0.025},{v * 60.0}\n")
    doc = chain({"kind": "flow", "waveform": "ica.csv"})
    path = tmp_path / "net.json"
    path.write_text(json.dumps(doc))
    net = load_network(str(path))
    c = net.inflow["S1"]
    assert c.origin == str(tmp_path / "ica.csv") and c.period == pytest.approx(1.0)
    np.testing.assert_allclose(c.samples(40), q, rtol=1e-12)
    # inline for a node elsewhere, and through to_document, the same condition
    inline = self_contained(doc, net)
    assert inline["sources"][0]["inflow"]["samples"]
    for again in (parse_network(inline).inflow["S1"],
                  parse_network(to_document(net)).inflow["S1"]):
        assert isinstance(again, InletCondition)
        np.testing.assert_allclose(again.samples(40), c.samples(40), rtol=1e-12)


FLOW = {"kind": "flow", "value": 2.0, "unit": "mL/s"}


@pytest.mark.parametrize("edit, problem", [
    (lambda d: d["sources"][0].update(inflow={"kind": "jet"}), "'kind' must be one of"),
    (lambda d: d["sources"][0].update(inflow={**FLOW, "typo": 1}), "unknown field 'typo'"),
    (lambda d: d["sources"][0].update(inflow={"kind": "flow", "unit": "mL/s"}),
     "exactly one of"),
    (lambda d: d["sources"][0].update(inflow={**FLOW, "unit": "L/h"}), "'unit' must be one of"),
    (lambda d: d["sources"][0].update(inflow={**FLOW, "R_proximal": 1.0}),
     "for kind 'pressure' only"),
    (lambda d: d["sources"][0].update(inflow={"kind": "pressure", "value": 90,
                                              "unit": "mmHg"}), "needs 'R_proximal'"),
    (lambda d: d["sources"][0].update(inflow={**FLOW, "value": -1.0}), "must be > 0"),
    (lambda d: d["sources"][0].update(inflow={"kind": "flow", "unit": "mL/s",
                                              "samples": [[0, 1], [0.1, 2], [0.5, 3]]}),
     "not uniform in time"),
    (lambda d: d["sources"][0].update(inflow={"kind": "heart"}), "aortic_node"),
    (lambda d: d.update(aortic_node="M"), "no source uses the heart"),
    (lambda d: d.update(format="cowsim.network/1"), "needs format cowsim.network/2"),
    (lambda d: d["sources"][0].update(extra=1), "unknown field 'extra' (valid: inflow, segment)"),
])
def test_bad_conditions_are_one_line_errors(edit, problem):
    doc = chain(dict(FLOW))
    edit(doc)
    with pytest.raises(ConfigError) as exc:
        parse_network(doc, "net.json")
    msg = str(exc.value)
    assert "\n" not in msg and msg.startswith("net.json") and problem in msg, msg


def test_inlet_must_be_an_end():
    doc = chain(dict(FLOW))
    doc["nodes"].append({"id": "X"})
    doc["segments"].append({"id": "S3", "from": "X", "to": "IN", "length": 5, "radius": 2,
                            "resistance": 0.1})
    doc["sinks"].append({"node": "X", "territory": "RMCA"})
    with pytest.raises(ConfigError, match="'from' node 'IN', which must be an end"):
        parse_network(doc, "net.json")


@pytest.mark.parametrize("content, problem", [
    ("t_s,q_ml_s\n0,1\nx,2\n", "line 3: two numbers expected"),
    ("time,q\n0,1\n0.5,2\n", "header must be t_s and one of"),
    ("t_s,p_mmhg\n0,90\n0.5,95\n", "column p_mmhg is a pressure"),
    ("t_s,q_ml_s\n0,1\n", "needs 2 to"),
])
def test_bad_waveform_files(tmp_path, content, problem):
    (tmp_path / "w.csv").write_text(content)
    path = tmp_path / "net.json"
    path.write_text(json.dumps(chain({"kind": "flow", "waveform": "w.csv"})))
    with pytest.raises(ConfigError) as exc:
        load_network(str(path))
    assert problem in str(exc.value) and "\n" not in str(exc.value)

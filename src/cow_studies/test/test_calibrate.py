"""Calibration (issue 16.3): targets made by the model from known parameters are recovered to
< 1 %; a deliberately unidentifiable parameter is reported; bad targets and parameters are
one-line errors; the written scenario runs as it is."""
import os

import numpy as np
import pytest

from cow_coordinator.api import simulate
from cow_network.build import network_document
from cow_coordinator.scenario import load_scenario
from cow_network.loader import to_document
from cow_studies import calibrate as C

TRUTH = {"territory_demand:RMCA": 1.25, "territory_demand:LACA": 0.85,
         "inlet_resistance:RVA": 0.8, "radius:RP1": 1.1}


@pytest.fixture(scope="module")
def scen():
    return load_scenario("baseline", oned={"enabled": False}, inversion={"enabled": False})


@pytest.fixture(scope="module")
def targets(scen, tmp_path_factory):
    """Flows of the model at TRUTH (mL/min and shares), SD 1 %."""
    _, _, net = network_document(scen.network, scen.path)
    doc = to_document(net)
    params = C.parameters(list(TRUTH), doc)
    res = simulate(scen.replace(network=C.apply(doc, params, list(TRUTH.values()))))
    flows = {s: q for s, q in zip(res.segments["label"], res.segments["mean_flow_ml_s"]) if s}
    summ = dict(res.summary, _sources=["RICA", "LICA", "RVA", "LVA"])
    path = tmp_path_factory.mktemp("cal") / "targets.csv"
    rows = [("RICA", "mL/min"), ("LICA", "mL/min"), ("RVA", "%"), ("LVA", "%"),
            ("RMCA", "mL/min"), ("LMCA", "mL/min"), ("RA2", "mL/min"), ("LA2", "mL/min"),
            ("RP1", "mL/s"), ("LACA", "%"), ("tCBF", "mL/min")]
    with open(path, "w") as f:
        f.write("target,value,sd,unit\n")
        for name, unit in rows:
            v = C.Target(name, 0, 1, unit).model(summ, flows)
            f.write(f"{name},{v:.12g},{0.01 * abs(v):.6g},{unit}\n")
    return str(path)


def test_known_parameters_are_recovered(scen, targets, tmp_path):
    cal = C.calibrate(scen, targets, list(TRUTH))
    for p, v in zip(cal.parameters, cal.values):
        assert v == pytest.approx(TRUTH[p.name], rel=0.01), p.name
    assert all(cal.identifiable) and not cal.warnings
    assert np.all(np.abs(cal.z) < 0.05) and np.all(cal.se > 0)
    assert 1 <= cal.condition_number < 1e4
    C.write(cal, str(tmp_path))
    for name in ("scenario.yaml", "network.json", "parameters.csv", "targets.csv",
                 "calibration.json"):
        assert os.path.getsize(tmp_path / name) > 0, name
    # the calibrated scenario runs as it is and gives the targets' flows
    again = simulate(str(tmp_path / "scenario.yaml"))
    assert again.converged
    assert again.vessels.loc["RMCA", "mean_flow_ml_s"] * 60 == pytest.approx(
        float(open(targets).read().split("RMCA,")[1].split(",")[0]), rel=1e-3)


def test_an_unidentifiable_parameter_is_named(scen, targets):
    # the A2 radius and the ACA tree's length act in series: the targets see their sum only
    cal = C.calibrate(scen, targets, ["territory_demand:RMCA", "radius:RA2",
                                      "distal_length_ratio:RACA"], max_evaluations=40)
    ok = dict(zip([p.name for p in cal.parameters], cal.identifiable))
    assert ok == {"territory_demand:RMCA": True, "radius:RA2": False,
                  "distal_length_ratio:RACA": False}
    assert any("radius:RA2, distal_length_ratio:RACA cannot be told apart" in w
               for w in cal.warnings)
    assert cal.condition_number > 1e5


def test_more_parameters_than_targets_is_underdetermined_whatever_the_cost(scen, tmp_path):
    """Issue 32.7: six parameters fitted to four targets reach a cost of ~0 along a family of
    parameter sets. The fit says so (J's rank 4 of 6), and no parameter of a direction J
    misses, nor one whose relative standard error exceeds RSE_MAX, is called identifiable;
    their standard errors are infinite (null in calibration.json)."""
    import json

    base = simulate(scen)
    path = tmp_path / "targets.csv"
    with open(path, "w") as f:
        f.write("target,value,sd,unit\n")
        for lab in ("RICA", "LICA", "RMCA", "RA2"):
            q = 60 * base.vessels.loc[lab, "mean_flow_ml_s"]
            f.write(f"{lab},{q * 1.03:.6g},{0.02 * q:.6g},mL/min\n")
    cal = C.calibrate(scen, str(path), ["inlet_resistance", "territory_demand:RMCA+LMCA",
                                        "territory_demand:RACA+LACA"], max_evaluations=4)
    assert len(cal.parameters) == 6 and cal.rank <= 4
    assert cal.singular_values.shape == (6,) and cal.singular_values[-1] == 0.0
    assert any(w.startswith("underdetermined: 6 parameters against 4 targets (J has rank")
               for w in cal.warnings)
    assert sum(cal.identifiable) <= cal.rank
    for p, ok, se, rse in zip(cal.parameters, cal.identifiable, cal.se, cal.rse):
        if ok:
            assert np.isfinite(se) and rse <= C.RSE_MAX, p.name
    assert not np.all(np.isfinite(cal.se))
    C.write(cal, str(tmp_path / "out"))
    doc = json.load(open(tmp_path / "out" / "calibration.json"))
    assert doc["rank"] == cal.rank and len(doc["singular_values"]) == 6
    assert any(p["se"] is None and not p["identifiable"] for p in doc["parameters"])


def test_a_parameter_of_large_relative_error_is_not_identifiable():
    """The relative standard error decides, not the fit: a well-conditioned J whose second
    parameter's SE is 80 % of its value."""
    params = [C.Parameter("a", "radius", "A", 1.0, 0.1, 10.0, "mm", False),
              C.Parameter("b", "radius", "B", 1.0, 0.1, 10.0, "mm", False)]
    J = np.array([[10.0, 0.0], [0.0, 1.25], [0.0, 0.0]])
    got = C.identifiability(J, params, np.array([1.0, 1.0]))
    assert got["rank"] == 2 and got["identifiable"] == [True, False]
    assert got["rse"][1] == pytest.approx(0.8)
    assert any("b is not identified by these targets: relative standard error 80 %" in w
               for w in got["warnings"])


@pytest.mark.parametrize("content, problem", [
    ("target,value,sd,unit\nNOSUCH,1,1,mL/min\n", "target 'NOSUCH' is neither a segment"),
    ("target,value,sd,unit\nRMCA,1,1,L/h\n", "unit 'L/h' not one of"),
    ("target,value,sd,unit\nRMCA,1,0,mL/min\n", "sd > 0"),
    ("target,value,sd,unit\ntCBF,1,1,%\n", "tCBF has no share"),
    ("name,value\nRMCA,1\n", "header must be target,value,sd,unit"),
])
def test_bad_targets_are_named(scen, tmp_path, content, problem):
    f = tmp_path / "t.csv"
    f.write_text(content)
    with pytest.raises(C.CalibrationError, match=problem) as err:
        C.calibrate(scen, str(f), ["territory_demand:RMCA"])
    assert str(err.value).startswith(str(f))


@pytest.mark.parametrize("spec, problem", [
    ("speed_of_light", "unknown parameter 'speed_of_light'"),
    ("radius:NOSUCH", "segment 'NOSUCH' is not in network"),
    ("territory_demand:RFOO", "'RFOO' is not a territory of the network"),
    ("inlet_resistance:BA", "'BA' is not a source"),
    ("radius", "radius needs a segment label"),
])
def test_bad_parameters_are_named(scen, targets, spec, problem):
    with pytest.raises(C.CalibrationError, match=problem):
        C.calibrate(scen, targets, [spec])


def test_a_prescribed_pressure_calibrates_its_proximal_resistance(tmp_path):
    """With measured pressures at the inlets (no heart coupling), inlet_resistance is each
    pressure's R_proximal; a prescribed flow has none to fit."""
    import json

    from cow_network.build import default_network_path

    with open(default_network_path()) as f:
        doc = json.load(f)
    drop = {s["id"] for s in doc["segments"] if s.get("model") == "0d"}
    doc["segments"] = [s for s in doc["segments"] if s["id"] not in drop]
    used = {s["from"] for s in doc["segments"]} | {s["to"] for s in doc["segments"]}
    doc["nodes"] = [n for n in doc["nodes"] if n["id"] in used]
    doc["sinks"] = [k for k in doc["sinks"] if k["node"] in used]   # the ECAs' beds go too
    doc.update(format="cowsim.network/2", aortic_node=None)
    pressure = lambda r_p: {"kind": "pressure", "value": 95.0, "unit": "mmHg", "R_proximal": r_p}
    doc["sources"] = [{"segment": "RICA", "inflow": pressure(1.0)},
                      {"segment": "LICA", "inflow": pressure(1.0)},
                      {"segment": "RVA", "inflow": {"kind": "flow", "value": 1.5, "unit": "mL/s"}},
                      {"segment": "LVA", "inflow": {"kind": "flow", "value": 1.5, "unit": "mL/s"}}]
    scen = load_scenario("baseline", network=doc, oned={"enabled": False},
                         inversion={"enabled": False}, cam={"enabled": False})
    truth = dict(doc, sources=[{"segment": "RICA", "inflow": pressure(2.5)}] + doc["sources"][1:])
    res = simulate(scen.replace(network=truth))
    q = dict(zip(res.segments["label"], res.segments["mean_flow_ml_s"]))
    path = tmp_path / "targets.csv"
    path.write_text("target,value,sd,unit\n"
                    f"RICA,{q['RICA'] * 60:.12g},1,mL/min\nLICA,{q['LICA'] * 60:.12g},1,mL/min\n")
    cal = C.calibrate(scen, str(path), ["inlet_resistance:RICA"])
    assert cal.values[0] == pytest.approx(2.5, rel=0.01)
    src = cal.network["sources"][0]
    assert src["inflow"]["R_proximal"] == pytest.approx(2.5, rel=0.01)
    assert not any(s["id"].startswith("prox_") for s in cal.network["segments"])
    with pytest.raises(C.CalibrationError, match="source RVA has a prescribed flow"):
        C.parameters(["inlet_resistance:RVA"], doc)
    # the family without a key skips the flow inlets
    assert [p.name for p in C.parameters(["inlet_resistance"], doc)] == [
        "inlet_resistance:RICA", "inlet_resistance:LICA"]

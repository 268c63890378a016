"""Inflow conditions per source on the default anatomy, end to end (in-process loop, the full
model): a network whose four sources carry their own waveforms (PC-MRI-like flows from a CSV
file, a constant flow, a pressure behind a proximal resistance) runs with no aortic node; a
network with one prescribed source beside three heart-fed ones shares the load."""
import json

import numpy as np
import pytest

import cowsim
from cow_network.build import default_network_path


def default_doc():
    with open(default_network_path()) as f:
        return json.load(f)


def drop_segments(doc, ids):
    doc["segments"] = [s for s in doc["segments"] if s["id"] not in ids]
    used = {s["from"] for s in doc["segments"]} | {s["to"] for s in doc["segments"]}
    doc["nodes"] = [n for n in doc["nodes"] if n["id"] in used]
    doc["sinks"] = [k for k in doc["sinks"] if k["node"] in used]   # the ECAs' beds go too
    return doc


def ica_waveform(path, mean_ml_s=4.2, n=50):
    """A PC-MRI-like ICA curve (systolic peak, dicrotic notch), mL/min, one cycle of 0.9 s."""
    t = np.arange(n) / n
    q = mean_ml_s * (1 + 0.55 * np.sin(2 * np.pi * t) + 0.2 * np.sin(4 * np.pi * t + 0.5))
    with open(path, "w") as f:
        f.write("t_s,q_ml_min\n")
        for a, b in zip(t * 0.9, q * 60.0):
            f.write(f"{a:.6f},{b:.9f}\n")
    return q


def prescribed_run(tmp, **overrides):
    """The default anatomy with every source prescribed (module docstring), its run directory
    under ``tmp``; (Result, the ICA curve's samples)."""
    q_ica = ica_waveform(tmp / "ica.csv")
    doc = default_doc()
    coupling = [s["id"] for s in doc["segments"] if s.get("model") == "0d"]
    drop_segments(doc, coupling)
    doc["format"] = "cowsim.network/2"
    doc["aortic_node"] = None
    ica = {"kind": "flow", "waveform": str(tmp / "ica.csv")}
    doc["sources"] = [{"segment": "RICA", "inflow": ica}, {"segment": "LICA", "inflow": ica},
                      {"segment": "RVA", "inflow": {"kind": "flow", "value": 90.0,
                                                    "unit": "mL/min"}},
                      {"segment": "LVA", "inflow": {"kind": "pressure", "value": 92.0,
                                                    "unit": "mmHg", "R_proximal": 40.0}}]
    res = cowsim.simulate("baseline", out=str(tmp / "run"), figures=False, network=doc,
                          **overrides)
    return res.raise_for_status(), q_ica


@pytest.fixture(scope="module")
def prescribed(tmp_path_factory):
    """The default 1D model, the coupled network."""
    return prescribed_run(tmp_path_factory.mktemp("inflow"))


def _curve(q_ica, nt):
    """The ICA curve at the heart's nt samples of its 1 s cycle (the curve's 0.9 s
    time-normalised to it)."""
    return np.interp(np.arange(nt) / nt * 0.9, np.append(np.arange(50) / 50 * 0.9, 0.9),
                     np.append(q_ica, q_ica[0]))


def test_every_source_prescribed(prescribed):
    """In the coupled network the prescribed curve is the flow at the ICA's inlet end; the
    reported vessel flows are the 1D segments' middles over the last cycle, which differ from
    their inlets' by the volume the segment stored over it (the cycle is periodic to
    oned.periodic_tolerance: 4·10⁻⁸ of an ICA's mean, measured); the total cerebral flow is the CAM's
    outlet state on the 0D surrogate, equal to the vessels' to the outer loop's tolerance
    (docs/validation.md)."""
    res, q_ica = prescribed
    v = res.vessels["mean_flow_ml_s"]
    assert res.converged
    assert v["RICA"] == pytest.approx(q_ica.mean(), rel=1e-6)
    assert v["LICA"] == pytest.approx(q_ica.mean(), rel=1e-6)
    assert v["RVA"] == pytest.approx(1.5, rel=1e-6)
    assert 0 < v["LVA"] < (92.0 - 5.0) / 40.0           # behind R_p, against the circle
    # the ICA's inlet flow is the measured curve, time-normalised to the heart's 1 s cycle;
    # at its middle the wave has moved on
    inlet = res.waveforms.oned_waveform("RICA")["Q"]
    expect = _curve(q_ica, len(inlet["inlet"]))
    np.testing.assert_allclose(inlet["inlet"], expect, rtol=1e-6)
    assert np.max(np.abs(inlet["middle"] - expect)) > 1e-3 * np.ptp(expect)
    s = res.summary
    assert s["total_cerebral_flow_ml_s"] == pytest.approx(
        sum(v[k] for k in ("RICA", "LICA", "RVA", "LVA")), rel=1e-3)
    assert s["heart"]["cerebral_inflow_ml_s"] == 0.0      # the heart feeds no source
    assert s["mass_residual"] < 1e-6
    inlet = s["boundary_conditions"]["inlet"]
    assert inlet["aortic_node"] is None
    assert {k: c["kind"] for k, c in inlet["inflow"].items()} == {
        "RICA": "flow", "LICA": "flow", "RVA": "flow", "LVA": "pressure"}
    assert inlet["inflow"]["RVA"]["mean"] == pytest.approx(1.5)
    assert "prescribed inflow at every source" in s["model"]["description"]
    # the CAM still acts: the territories are fed what the inlets bring
    terr = res.territories["mean_flow_ml_s"]
    assert terr.sum() == pytest.approx(s["total_cerebral_flow_ml_s"], rel=1e-6)


def test_every_source_prescribed_per_segment(tmp_path):
    """The per-segment mode (``oned.mode: segments``): the 0D network carries the prescribed
    curves exactly, the inlet segment's flow at every sample and every mean."""
    res, q_ica = prescribed_run(tmp_path, oned={"mode": "segments"})
    v = res.vessels["mean_flow_ml_s"]
    assert v["RICA"] == pytest.approx(q_ica.mean(), rel=1e-9)
    assert v["LICA"] == pytest.approx(q_ica.mean(), rel=1e-9)
    assert v["RVA"] == pytest.approx(1.5, rel=1e-9)
    assert 0 < v["LVA"] < (92.0 - 5.0) / 40.0
    flow, _ = res.waveforms.segment("RICA")
    np.testing.assert_allclose(flow, _curve(q_ica, len(flow)), rtol=1e-6)
    s = res.summary
    assert s["total_cerebral_flow_ml_s"] == pytest.approx(sum(v[k] for k in
                                                          ("RICA", "LICA", "RVA", "LVA")))
    assert s["mass_residual"] < 1e-9


def test_the_run_directory_reruns_and_records_the_waveforms(prescribed):
    """The run directory's scenario.yaml runs again to the same flows, bit for bit; the
    topology (and summary.json's boundary conditions) carry each waveform's samples in mL/s."""
    res, q_ica = prescribed
    again = cowsim.simulate(res.out + "/scenario.yaml", figures=False).raise_for_status()
    assert again.summary["vessels"] == res.summary["vessels"]
    with open(res.out + "/topology.json") as f:
        topo = json.load(f)
    src = {s["label"]: s["inflow"] for s in topo["sources"]}
    assert [v for _, v in src["RICA"]["samples"]] == pytest.approx(list(q_ica), rel=1e-9)
    assert src["RICA"]["period_s"] == pytest.approx(0.9)


def test_one_prescribed_source_beside_the_heart():
    doc = drop_segments(default_doc(), {"RCCA", "RECA"})   # the right ICA's coupling
    doc["format"] = "cowsim.network/2"
    doc["sources"] = [{"segment": "RICA", "inflow": {"kind": "flow", "value": 4.5,
                                                     "unit": "mL/s"}},
                      "LICA", "RVA", "LVA"]
    res = cowsim.simulate("baseline", network=doc, oned={"enabled": False},
                          inversion={"enabled": False}).raise_for_status()
    v = res.vessels["mean_flow_ml_s"]
    assert v["RICA"] == pytest.approx(4.5, rel=1e-9)
    heart_fed = v["LICA"] + v["RVA"] + v["LVA"] + res.record.label_flows()["LECA"]
    # the heart's last cycle was driven by the previous outer iteration's inflow: equal to the
    # outer loop's tolerance
    assert res.heart["cerebral_inflow_ml_s"] == pytest.approx(heart_fed, rel=5e-3)
    assert "prescribed inflow at RICA (flow)" in res.summary["model"]["description"]

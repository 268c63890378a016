"""The Python API (docs/python-api.md): the page's worked example runs as written, and the
API's edges — bad input, failures, tables."""
import os
import re

import numpy as np
import pytest

import cowsim
from cowtest import ROOT

# one test runs over ROS 2: its tests hold the machine-load lock (tests/conftest.py)
pytestmark = pytest.mark.ros


def _blocks():
    with open(os.path.join(ROOT, "docs", "python-api.md"), encoding="utf-8") as f:
        return re.findall(r"```python\n(.*?)```", f.read(), re.S)


def test_the_worked_example_runs(capsys):
    blocks = _blocks()
    assert len(blocks) >= 4
    ns = {}
    for code in blocks:
        exec(compile(code, "docs/python-api.md", "exec"), ns)      # noqa: S102
    out = capsys.readouterr().out
    assert "complete, CAM on, 1D on (coupled network), closed-loop heart, inversion on" in out
    assert "reversed:" in out and "RPCoA_reversed" in out


def test_bad_input_raises_one_line_config_errors():
    with pytest.raises(cowsim.ConfigError, match="scenario 'nope': not found"):
        cowsim.simulate("nope")
    with pytest.raises(cowsim.ConfigError, match="unknown field 'cam.enabeld'"):
        cowsim.simulate("baseline", cam={"enabeld": False})
    with pytest.raises(cowsim.ConfigError, match="transport must be one of"):
        cowsim.simulate("baseline", transport="carrier-pigeon")
    with pytest.raises(cowsim.ConfigError, match="segment 'NOSUCH' is not in network"):
        cowsim.simulate("baseline", stenosis=[{"segment": "NOSUCH", "severity_pct": 50}])


def test_a_failed_run_is_a_result_not_an_exception():
    r = cowsim.simulate("fetal_pca", cam={"max_iterations": 1}, oned={"enabled": False},
                        inversion={"enabled": False})
    assert r.status == "failed" and not r.converged and not r.ok and r.summary is None
    assert r.message.startswith("phase cam_update: CAM did not converge in 1 iterations")
    with pytest.raises(RuntimeError, match="has no results"):
        r.vessels
    with pytest.raises(RuntimeError, match="failed"):
        r.raise_for_status()


def test_not_converged_has_results_and_says_so():
    r = cowsim.simulate("baseline", outer={"max_iterations": 1}, inversion={"enabled": False},
                        oned={"tolerance": 1e-12})
    assert r.status == "not_converged" and r.ok and r.summary["status"] == "not_converged"
    assert "did not converge in 1 outer iterations" in r.message
    assert len(r.vessels) > 0


def test_tables_and_waveforms_agree_with_the_summary(tmp_path):
    r = cowsim.simulate("baseline", oned={"enabled": False}, out=str(tmp_path / "run"))
    s = r.summary
    for label, row in r.vessels.iterrows():
        assert row["mean_flow_ml_s"] == s["vessels"][label]["mean_flow_ml_s"]
    seg = r.segments
    assert seg.loc[seg["label"] == "RMCA", "mean_flow_ml_s"].iloc[0] == \
        s["vessels"]["RMCA"]["mean_flow_ml_s"]
    brain = ~r.territories.index.isin(["RECA", "LECA"])        # the ECAs' beds are not CBF
    assert np.isclose(r.territories["mean_flow_ml_s"][brain].sum(),
                      s["total_cerebral_flow_ml_s"], rtol=1e-12)
    assert np.allclose(r.attribution.sum(axis=1), 1.0)
    w = r.waveforms
    assert w.flow_ml_s.shape == (len(seg), len(w.time_s)) == w.pressure_mmHg.shape
    assert np.allclose(w.flow_ml_s.mean(axis=1), seg["mean_flow_ml_s"], rtol=0, atol=1e-12)
    assert w.units == {"time": "s", "flow": "mL/s", "pressure": "mmHg", "area": "mm^2",
                       "velocity": "cm/s"}
    assert w.midpoint_segments == [] and w.midpoint_flow_ml_s is None       # 1D off
    # the run directory: the files of `cow run` without the recording
    for name in ("summary.json", "flows.csv", "resistances.csv", "scenario.yaml",
                 "paths.csv", "attribution.csv"):
        assert os.path.getsize(os.path.join(r.out, name)) > 0, name
    assert not os.path.exists(os.path.join(r.out, "run.mcap"))
    again = cowsim.simulate(os.path.join(r.out, "scenario.yaml"))
    assert again.summary["vessels"] == s["vessels"]     # the written scenario re-runs the run


def test_a_result_saves_and_loads_with_the_same_numbers(tmp_path):
    """Issue 32.9: the run directory is the format — waveforms.parquet beside summary.json;
    ``cowsim.load_result`` gives back the summary, the tables and every waveform (the 1D ones
    too) bit for bit; ``Result.save`` writes a run made without ``out``."""
    opts = dict(oned={"dx_max_mm": 5.0}, inversion={"enabled": False})
    r = cowsim.simulate("baseline", out=str(tmp_path / "run"), **opts)
    back = cowsim.load_result(r.out)
    assert back.status == r.status and back.summary == r.summary
    assert back.transport == "inprocess" and back.out == r.out
    w, v = r.waveforms, back.waveforms
    for name in ("time_s", "flow_ml_s", "pressure_mmHg", "node_pressure_mmHg", "oned"):
        assert np.array_equal(getattr(w, name), getattr(v, name)), name
    assert w.oned_segments == v.oned_segments and len(v.oned_segments) > 10
    assert back.segments.equals(r.segments)
    assert back.vessels.equals(r.vessels) and back.zarrinkoob.equals(r.zarrinkoob)
    # a run without a directory: saved from its record, the same summary
    bare = cowsim.simulate("baseline", **opts)
    out = bare.save(str(tmp_path / "saved"))
    again = cowsim.load_result(out)
    assert again.summary["vessels"] == bare.summary["vessels"]
    assert np.array_equal(again.waveforms.oned, bare.waveforms.oned)
    assert os.path.exists(os.path.join(out, "figures", "network_flow.png"))
    # a copy of a loaded result
    copy = cowsim.load_result(back.save(str(tmp_path / "copy")))
    assert copy.summary == r.summary
    with pytest.raises(cowsim.ConfigError, match="no such run directory"):
        cowsim.load_result(str(tmp_path / "nothing"))
    os.remove(os.path.join(r.out, "waveforms.parquet"))
    with pytest.raises(cowsim.ConfigError, match=r"waveforms\.parquet: no such file"):
        cowsim.load_result(r.out)


def test_the_1d_midpoint_waveforms_carry_the_0d_flow_and_give_the_velocities():
    """Issue 18: with 1D on, each 1D segment's middle node Q(t), A(t) over the last 1D cycle
    (/cow/network/oned_waveforms): its cycle-mean flow is the converged 0D flow of the segment
    (the coupling's fixed point, to its J tolerance), its area near the reference πr², and
    the summary's velocities are Q/A there. In the per-segment mode, where the 0D cycle drives
    each 1D segment (the coupled network's waveforms are its own: tests of
    src/cow_network/test/test_oned_network.py and docs/validation.md)."""
    r = cowsim.simulate("baseline", oned={"mode": "segments"})
    assert r.converged, r.message
    w, topo = r.waveforms, r.record.topology
    oned = [s for s in topo["segments"] if s["model"] == "1d"]
    assert w.midpoint_segments == [s["id"] for s in oned] and len(oned) > 10
    assert w.midpoint_flow_ml_s.shape == w.midpoint_area_mm2.shape == (len(oned),
                                                                        len(w.time_s))
    q0d = {i: q.mean() for i, q in zip(w.segments, w.flow_ml_s)}
    big = max(abs(v) for v in q0d.values())
    for k, s in enumerate(oned):
        assert abs(w.midpoint_flow_ml_s[k].mean() - q0d[s["id"]]) < 0.02 * big, s["id"]
        a0 = np.pi * s["radius_mm"] ** 2
        assert 0.7 * a0 < w.midpoint_area_mm2[k].min() <= w.midpoint_area_mm2[k].max() < 1.5 * a0
    k = w.midpoint_segments.index(next(s["id"] for s in oned if s.get("label") == "RMCA"))
    v = w.midpoint_flow_ml_s[k] / (w.midpoint_area_mm2[k] * 1e-2)
    got = r.summary["waveforms"]["RMCA"]
    assert got["v_mean_cm_s"] == pytest.approx(v.mean(), rel=1e-12)
    assert got["pi"] == pytest.approx((v.max() - v.min()) / v.mean(), rel=1e-12)
    # the wall's compliance smooths the resistive 0D waveform: a lower PI than the 0D cycle's
    q = w.segment("RMCA")[0]
    assert got["pi"] < (q.max() - q.min()) / q.mean()


def test_simulate_over_ros_gives_the_in_process_numbers(tmp_path):
    scen = cowsim.load_scenario("fetal_pca", oned={"enabled": False})
    ros = cowsim.simulate(scen, transport="ros", out=str(tmp_path / "ros"), figures=False)
    inproc = cowsim.simulate(scen)
    assert ros.converged and ros.transport == "ros" and inproc.transport == "inprocess"
    assert ros.summary["run"]["mode"] == "processes"
    assert os.path.getsize(os.path.join(ros.out, "run.mcap")) > 0
    for key in ("vessels", "territories", "communicating", "zarrinkoob", "attribution"):
        assert ros.summary[key] == inproc.summary[key], key
    assert np.array_equal(ros.waveforms.flow_ml_s, inproc.waveforms.flow_ml_s)

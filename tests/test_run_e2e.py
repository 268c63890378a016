"""End to end over ROS 2: the baseline scenario with every node in its own process, its outputs
and recording, and the same scenario in one process giving identical numbers."""
import json
import os
import signal
import subprocess
import time

import numpy as np
import pytest

from cowtest import COW, ROOT, alive as _alive, children_of as _children_of, cow, load_summary
from cow_bag.mcap_io import bag_info, deserialize, read_messages
from cow_heart.parameters import EF_RANGE
from cow_interfaces import arrays
from cow_interfaces.labels import COMMUNICATING, SEGMENTS

# one worker runs the module: its module-scoped runs are made once
pytestmark = [pytest.mark.ros, pytest.mark.xdist_group("run_e2e")]

LONG_RUN = os.path.join(ROOT, "tests", "data", "long_run.yaml")
PHYSICS_KEYS = ("vessels", "zarrinkoob", "communicating", "territories", "J", "cam_iterations",
                "total_cerebral_flow_ml_s", "cam_setpoints", "converged", "outer_iterations")


@pytest.fixture(scope="module")
def baseline_runs(tmp_path_factory):
    """`cow run baseline`, every node in its own process, figures on (the same run in one
    process and in process: tests/test_shipped_scenarios_e2e.py)."""
    multi = str(tmp_path_factory.mktemp("baseline") / "multi")
    return multi, cow("run", "baseline", "--out", multi, "--quiet")


def test_spawned_node_processes_give_the_forked_runs_numbers(baseline_runs, tmp_path):
    # cow run forks its node processes (cow_coordinator.launcher); COWSIM_SPAWN=1 starts each
    # as a fresh `python -m cow_<pkg>.node` instead — the same run either way
    multi, _ = baseline_runs
    spawned = str(tmp_path / "spawned")
    p = cow("run", "baseline", "--out", spawned, "--quiet", "--no-figures",
            env={"COWSIM_SPAWN": "1"})
    assert p.returncode == 0, p.stderr
    a, b = load_summary(multi), load_summary(spawned)
    nodes = ("heart", "network", "cam", "inversion", "recorder")
    assert a["run"]["node_start"] == {n: "forked" for n in nodes}
    assert b["run"]["node_start"] == {n: "spawned" for n in nodes}
    for key in PHYSICS_KEYS + ("attribution",):
        assert a[key] == b[key], key
    pids = [a["processes"][n] for n in nodes]
    assert len(set(pids + [a["processes"]["coordinator"]])) == len(nodes) + 1


def test_baseline_multiprocess_summary(baseline_runs):
    out, proc = baseline_runs
    assert proc.returncode == 0, proc.stderr
    s = load_summary(out)
    assert s["schema"] == "cowsim.summary/1" and s["scenario"] == "baseline"
    assert s["network"] == "default" and s["condition"] == "complete" and s["cam"] is True
    assert s["converged"] is True and s["outer_iterations"] >= 1 and isinstance(s["J"], list)
    assert set(SEGMENTS) <= set(s["vessels"])
    assert all(np.isfinite(v["mean_flow_ml_s"]) for v in s["vessels"].values())
    z = s["zarrinkoob"]
    assert z["condition"] == "complete" and len(z["rows"]) == 10
    for row in z["rows"].values():
        assert set(row) >= {"model_pct", "mean_pct", "sd_pct", "within"}
    assert set(s["communicating"]) == set(COMMUNICATING)
    # the closed-loop heart ran in its own process and reports at rest
    h = s["heart"]
    assert s["heart_mode"] == "model" and h["mode"] == "model"
    assert 4.5 <= h["cardiac_output_l_min"] <= 6.0
    assert 105 <= h["aortic_systolic_mmHg"] <= 135 and 65 <= h["aortic_diastolic_mmHg"] <= 90
    assert h["aortic_diastolic_mmHg"] < h["aortic_mean_mmHg"] < h["aortic_systolic_mmHg"]
    assert EF_RANGE[0] <= h["lv_ejection_fraction"] <= EF_RANGE[1]
    assert h["cycles_to_periodic"] <= 15
    assert os.path.getsize(os.path.join(out, "figures", "heart.png")) > 10000
    # the inversion ran after convergence: attributions per territory sum to one
    assert set(s["attribution"]) == {"RACA", "LACA", "RMCA", "LMCA", "RPCA", "LPCA"}
    for terr, row in s["attribution"].items():
        assert set(row) == {"RICA", "LICA", "RVA", "LVA"}
        assert abs(sum(row.values()) - 1.0) < 1e-9, terr
    inv = s["inversion"]
    assert inv["paths"] >= inv["active_paths"] > 0 and inv["residual_rel"] < 1e-2
    for name in ("paths.csv", "attribution.csv"):
        assert os.path.getsize(os.path.join(out, name)) > 100
    assert set(s["timing_s"]) >= {"total", "heart", "network_0d", "network_1d", "cam",
                                  "inversion", "transport"}
    # the coupled network's cycles (the default) are the 1D model's time, not the 0D solve's
    t = s["timing_s"]
    assert t["network_1d"] > 0.5 * t["total"] and t["network_0d"] < 0.2 * t["network_1d"]
    # every node ran in its own process
    pids = s["processes"]
    names = ("coordinator", "heart", "network", "cam", "inversion", "recorder")
    assert set(pids) >= set(names)
    assert len({pids[n] for n in names}) == len(names)
    # ... and none is left running
    for name, pid in pids.items():
        assert not _alive(pid), f"{name} (pid {pid}) still running"
    # the printed table names the output directory and the comparison
    assert out in proc.stdout and "Zarrinkoob comparison" in proc.stdout
    # ... and the coupling the run used (the default)
    assert "(complete, CAM on, 1D on (coupled network), heart model)" in proc.stdout


def _recorded_balance(out):
    """From a run's recording: each node's Σ Q_in − Σ Q_out at every sample, the recorded
    segment flows, the topology and the nodes that are neither the aorta nor an outlet."""
    topo, flow = None, None
    for topic, typ, _, data in read_messages(os.path.join(out, "run.mcap")):
        msg = deserialize(typ, data)
        if topic == "/cow/network/topology":
            topo = json.loads(msg.data)
        elif topic == "/cow/network/segment_flow":
            flow = arrays.from_msg(topic, msg)
    q = flow.values
    idx = {n["id"]: i for i, n in enumerate(topo["nodes"])}
    bal = np.zeros((len(idx), q.shape[1]))
    for i, seg in enumerate(topo["segments"]):
        bal[idx[seg["from"]]] -= q[i]
        bal[idx[seg["to"]]] += q[i]
    ends = {idx[topo["aortic_node"]]} | {idx[k["node"]] for k in topo["sinks"]}
    inner = [i for i in range(len(idx)) if i not in ends]
    return bal, q, topo, idx, inner


def test_mass_conservation_from_recorded_flows(baseline_runs):
    """The default, the coupled 1D network: its recorded flows are the network's cycle (the 1D
    segments' at their middle), and a compliant segment stores volume within the cycle, so the
    nodes balance in the cycle means (the per-segment mode's 0D cycle balances at every
    sample: test_the_per_segment_mode_over_ros_gives_the_in_process_numbers)."""
    out, _ = baseline_runs
    bal, q, topo, idx, inner = _recorded_balance(out)
    mean = bal.mean(axis=1)
    assert np.max(np.abs(mean[inner])) / np.max(np.abs(q)) < 1e-8
    assert np.max(np.abs(bal[inner])) / np.max(np.abs(q)) > 1e-3     # storage in the cycle
    # what enters at the aorta leaves through the outlets, over the cycle
    sink_in = sum(mean[idx[k["node"]]] for k in topo["sinks"])
    assert -mean[idx[topo["aortic_node"]]] == pytest.approx(sink_in, rel=1e-6)
    s = load_summary(out)
    assert s["mass_residual"] == pytest.approx(np.max(np.abs(mean[inner])) /
                                               np.max(np.abs(q.mean(axis=1))), rel=1e-6)
    assert s["mass_residual"] < 1e-8


def test_recorded_outlet_pressures_are_outlet_pressures(baseline_runs):
    """Every /cow/cam/outlet_pressure message of the recording (mmHg) lies between the venous
    pressure and the aortic pressure: the first one of each outer iteration too (issue 18)."""
    out, _ = baseline_runs
    p_out, p_ao = [], []
    for topic, typ, _, data in read_messages(os.path.join(out, "run.mcap")):
        if topic == "/cow/cam/outlet_pressure":
            p_out.append(arrays.from_msg(topic, deserialize(typ, data)).values)
        elif topic == "/cow/heart/aortic_pressure":
            p_ao.append(arrays.from_msg(topic, deserialize(typ, data)).values)
    assert len(p_out) >= 2 * load_summary(out)["outer_iterations"]
    assert min(v.min() for v in p_out) >= 5.0 - 1e-9          # P_v of Table A2
    assert max(v.max() for v in p_out) < max(v.max() for v in p_ao)


def test_mcap_contents(baseline_runs):
    from mcap.reader import make_reader

    out, _ = baseline_runs
    path = os.path.join(out, "run.mcap")
    with open(path, "rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        schemas = {s.name: s for s in summary.schemas.values()}
        assert set(schemas) == {"std_msgs/msg/Float64MultiArray", "std_msgs/msg/String"}
        assert all(s.encoding == "ros2msg" for s in schemas.values())
        assert "MSG: std_msgs/MultiArrayLayout" in schemas["std_msgs/msg/Float64MultiArray"].data.decode()
        assert all(c.message_encoding == "cdr" for c in summary.channels.values())
    info = bag_info(path)
    assert not info.truncated
    counts = {t: c.count for t, c in info.channels.items()}
    s = load_summary(out)
    n_outer, cam_k = s["outer_iterations"], sum(s["cam_iterations"])
    expect = {"/cow/network/topology": 1, "/cow/heart/aortic_pressure": n_outer,
              "/cow/heart/metrics": n_outer, "/cow/network/outlet_state": cam_k,
              "/cow/cam/outlet_pressure": cam_k + n_outer, "/cow/cam/outlet_bed": cam_k + n_outer,
              "/cow/network/segment_flow": n_outer, "/cow/network/node_pressure": n_outer,
              "/cow/network/cerebral_inflow": n_outer,
              "/cow/network/segment_resistance": n_outer,
              "/cow/inversion/path_flow": 1, "/cow/inversion/attribution": 1,
              "/cow/inversion/paths": 1}
    for topic, n in expect.items():
        assert counts.get(topic) == n, (topic, counts.get(topic), n)
    for node in ("heart", "network", "cam", "inversion", "recorder"):
        assert counts.get(f"/cow/{node}/status", 0) >= 2
    assert counts["/cow/coordinator/command"] >= 8 and counts["/cow/coordinator/status"] >= 1
    # every message deserialises with rclpy and decodes against the contract
    for topic, typ, _, data in read_messages(path):
        msg = deserialize(typ, data)
        if topic in arrays.ARRAY_TOPICS:
            arrays.from_msg(topic, msg)


def test_figure_and_flows_csv(baseline_runs):
    out, _ = baseline_runs
    assert os.path.getsize(os.path.join(out, "figures", "network_flow.png")) > 10000
    import csv

    with open(os.path.join(out, "flows.csv"), newline="") as f:
        reader = csv.DictReader(f)
        rows = list(reader)
    assert reader.fieldnames[:5] == ["segment", "label", "from", "to", "mean_flow_ml_s"]
    from cow_network.build import default_network_path
    from cow_network.loader import load_network
    assert len(rows) == len(load_network(default_network_path()).segments)
    # the baseline is its own reference: no direction change anywhere
    assert all(r["direction_change_vs_baseline"] == "false" for r in rows)


def _start(args, tmp):
    env = dict(os.environ, COWSIM_WORKSPACE=os.path.join(ROOT, "ros2_ws"))
    return subprocess.Popen([COW, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env, cwd=ROOT)


def test_ctrl_c_leaves_readable_mcap_and_no_processes(tmp_path):
    out = str(tmp_path / "interrupted")
    proc = _start(["run", LONG_RUN, "--out", out, "--quiet", "--no-figures"], tmp_path)
    deadline = time.time() + 60
    kids = []
    while time.time() < deadline:
        kids = kids or _children_of(proc.pid)
        log = os.path.join(out, "logs", "network.log")
        if os.path.exists(os.path.join(out, "run.mcap")) and kids and os.path.exists(log):
            time.sleep(4.0)
            break
        time.sleep(0.1)
    kids = _children_of(proc.pid) or kids
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[0] == "cow: error: interrupted"
    assert "Traceback" not in err
    info = bag_info(os.path.join(out, "run.mcap"))
    assert info.messages > 0
    time.sleep(0.5)
    assert kids and not any(_alive(k) for k in kids)


def test_the_per_segment_mode_over_ros_gives_the_in_process_numbers(tmp_path):
    """``oned.mode: segments`` (the paper's coupling; the default is the coupled network, run
    over every transport by tests/test_shipped_scenarios_e2e.py) with every node in its own
    process: every number — summary, waveforms — is the in-process run's, bit for bit, the 1D
    waveforms are recorded; and its 0D cycle conserves mass at every node at every sample."""
    import cowsim

    scen = os.path.join(ROOT, "tests", "data", "segments_mode.yaml")
    out = str(tmp_path / "ros")
    p = cow("run", scen, "--out", out, "--quiet", "--no-figures")
    assert p.returncode == 0, p.stderr
    assert "1D on (per segment)" in p.stdout.splitlines()[0]
    ros = cowsim.load_result(out)
    here = cowsim.simulate(scen)
    for key in (*PHYSICS_KEYS, "waveforms", "mass_residual"):
        assert ros.summary[key] == here.summary[key], key
    assert np.array_equal(ros.waveforms.oned, here.waveforms.oned)
    channels = bag_info(os.path.join(out, "run.mcap")).channels
    assert channels["/cow/network/oned_waveforms"].count > 0
    bal, q, topo, idx, inner = _recorded_balance(out)
    assert np.max(np.abs(bal[inner])) / np.max(np.abs(q)) < 1e-10
    sink_in = sum(bal[idx[k["node"]]] for k in topo["sinks"])
    assert np.allclose(-bal[idx[topo["aortic_node"]]], sink_in, rtol=1e-10)
    assert ros.summary["mass_residual"] < 1e-10

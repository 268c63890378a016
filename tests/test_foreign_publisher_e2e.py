"""A foreign publisher on a run's domain (issue 7.1): wrong shapes, NaN, a wrong protocol
version, a wrong unit label, stale and duplicate request ids, broken commands — while a run is
going on. Every node that gets one logs it and publishes an error status naming the topic and
keeps serving; the run finishes with the numbers of an undisturbed run and lists the rejected
inputs as warnings."""
import json
import os
import subprocess
import sys
import textwrap

import pytest

from cowtest import COW, ROOT, cow, load_summary, record_figure
from cow_bag.mcap_io import deserialize, read_messages
from cow_interfaces.dds import ros_env

# a flood of bad messages into a run: load-sensitive like the fault tests, so it never runs
# beside the concurrency test (same group: one worker, one after the other)
pytestmark = [pytest.mark.ros, pytest.mark.xdist_group("faults_and_load")]
PHYSICS = ("vessels", "zarrinkoob", "communicating", "territories", "J", "cam_iterations",
           "total_cerebral_flow_ml_s", "converged", "outer_iterations", "attribution")

FOREIGN = textwrap.dedent('''
    import json, sys, time
    import rclpy
    from std_msgs.msg import Float64MultiArray, String
    from cow_interfaces import arrays, qos
    from cow_interfaces import topics as T

    rclpy.init()
    node = rclpy.create_node("intruder")
    def pub(topic, cls):
        return node.create_publisher(cls, topic, qos.profile(topic))
    p_ao = pub(T.AORTIC_PRESSURE.name, Float64MultiArray)
    p_state = pub(T.OUTLET_STATE.name, Float64MultiArray)
    p_inflow = pub(T.CEREBRAL_INFLOW.name, Float64MultiArray)
    p_press = pub(T.OUTLET_PRESSURE.name, Float64MultiArray)
    p_cmd = pub(T.COMMAND.name, String)

    def bad_shape():        # 3 samples where the run uses 100, a future request id
        return arrays.to_msg(T.AORTIC_PRESSURE.name, [90.0, 95.0, 100.0], 900001, period=1.0)
    def nan():
        m = arrays.to_msg(T.OUTLET_STATE.name, [[1.0, 80.0]] * 42, 900002)
        d = list(m.data); d[5] = float("nan"); m.data = d
        return m
    def version():
        m = arrays.to_msg(T.CEREBRAL_INFLOW.name, [8.0] * 100, 900003, period=1.0)
        m.layout.dim[-1].label = m.layout.dim[-1].label.replace("cowsim/1", "cowsim/7")
        return m
    def unit():
        m = arrays.to_msg(T.OUTLET_PRESSURE.name, [60.0] * 42, 900004)
        m.layout.dim[-1].label = m.layout.dim[-1].label.replace("unit=mmHg", "unit=Pa")
        return m
    def stale():            # well formed, request id 1 long answered: cached, never used
        return arrays.to_msg(T.OUTLET_PRESSURE.name, [60.0] * 42, 1)
    def command(text):
        return String(data=text)

    print("ready", flush=True)
    end = time.time() + float(sys.argv[1])
    sent = 0
    while time.time() < end:
        p_ao.publish(bad_shape()); p_state.publish(nan()); p_inflow.publish(version())
        p_press.publish(unit()); p_press.publish(stale()); p_press.publish(stale())
        p_cmd.publish(command("{not json"))
        p_cmd.publish(command(json.dumps({"version": 99, "target": "cam", "phase": "init"})))
        p_cmd.publish(command(json.dumps({"version": 1, "target": "cam", "phase": "init"})))
        sent += 9
        rclpy.spin_once(node, timeout_sec=0.05)
    print(sent)
''')


def test_foreign_bad_messages_are_rejected_and_the_run_completes(tmp_path):
    clean = str(tmp_path / "clean")
    p = cow("run", "baseline", "--out", clean, "--quiet", "--no-figures")
    assert p.returncode == 0, p.stderr
    from domain_coordinator import domain_id
    with domain_id() as did:
        # the intruder joins the way any cowsim tool does (the run's discovery profile)
        env = ros_env(did)
        env["COWSIM_WORKSPACE"] = os.path.join(ROOT, "ros2_ws")
        intruder = subprocess.Popen([sys.executable, "-c", FOREIGN, "25"], env=env,
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        # the run starts once the intruder publishes: a run takes a few seconds, and a fresh
        # interpreter on a loaded machine can take as long to start
        assert intruder.stdout.readline().strip() == "ready", intruder.stderr.read()
        out = str(tmp_path / "attacked")
        run = subprocess.run([COW, "run", "baseline", "--out", out, "--quiet", "--no-figures",
                              "--domain", str(did)], env=env, capture_output=True, text=True,
                             timeout=600)
        intruder.kill()
        intruder.communicate()
    assert run.returncode == 0, run.stderr
    a, b = load_summary(clean), load_summary(out)
    for key in PHYSICS:
        assert a[key] == b[key], key                        # the result is unaffected
    errors = {}
    for topic, typ, _, data in read_messages(os.path.join(out, "run.mcap")):
        if topic.endswith("/status") and not topic.startswith("/cow/coordinator"):
            body = json.loads(deserialize(typ, data).data)
            if body.get("state") == "error" and body.get("error"):
                errors.setdefault(body["node"], set()).add(body["error"])
    text = {n: " | ".join(sorted(e)) for n, e in errors.items()}
    assert "/cow/heart/aortic_pressure" in text["network"] and "100" in text["network"]
    assert "/cow/network/outlet_state" in text["cam"] and "non-finite" in text["cam"]
    assert "/cow/network/cerebral_inflow" in text["heart"]
    assert "/cow/cam/outlet_pressure" in text["network"]
    assert "/cow/coordinator/command" in text["cam"]
    assert all("\n" not in e for es in errors.values() for e in es)
    assert b.get("warnings"), "the rejected inputs are listed in summary.json"
    record_figure("foreign_publisher", {"rejections_by_node": {n: len(e) for n, e in
                                                               errors.items()},
                                        "examples": {n: sorted(e)[:3] for n, e in
                                                     errors.items()},
                                        "result_identical": True})

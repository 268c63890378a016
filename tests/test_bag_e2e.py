"""Recording tools against a real short run (issue 5): info, export, truncation, replay with
timing, recording a replay at full speed, component re-testing, live monitoring, Foxglove."""
import json
import os
import signal
import socket
import subprocess
import time

import numpy as np
import pytest

from cowtest import COW, ROOT, cow, record_figure
from cow_bag.mcap_io import bag_info, deserialize, read_messages
from cow_interfaces import arrays

# one worker runs the module: its module-scoped runs are made once
pytestmark = [pytest.mark.ros, pytest.mark.xdist_group("bag")]
SHORT = os.path.join(ROOT, "tests", "data", "short_fetal.yaml")
LIVE = os.path.join(ROOT, "tests", "data", "live_run.yaml")


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("bag") / "run")
    proc = cow("run", SHORT, "--out", out, "--quiet", "--no-figures")
    assert proc.returncode == 0, proc.stderr
    return out, os.path.join(out, "run.mcap")


def free_domain():
    from domain_coordinator import domain_id
    cm = domain_id()
    return cm, cm.__enter__()


def test_info_and_export(recording, tmp_path):
    _, mcap = recording
    p = cow("bag", "info", mcap)
    assert p.returncode == 0 and "profile:   ros2" in p.stdout and "complete:  yes" in p.stdout
    assert "/cow/network/segment_flow" in p.stdout and "std_msgs/msg/Float64MultiArray" in p.stdout
    csv_path = str(tmp_path / "flow.csv")
    p = cow("bag", "export", mcap, "--topic", "/cow/network/segment_flow", "--csv", csv_path)
    assert p.returncode == 0, p.stderr
    with open(csv_path) as f:
        header = f.readline().strip().split(",")
        n = sum(1 for _ in f)
    assert header == ["log_time_ns", "request_id", "iteration", "segment", "segment_label",
                      "time", "value[mL/s]"]
    # one row per segment and sample of every message (the run has two conditions, baseline
    # anatomy then the fetal variant with one segment fewer)
    sizes = [arrays.from_msg("/cow/network/segment_flow", deserialize(typ, d)).values.size
             for _, typ, _, d in read_messages(mcap, ["/cow/network/segment_flow"])]
    assert len(sizes) == bag_info(mcap).channels["/cow/network/segment_flow"].count
    assert n == sum(sizes) and len(set(sizes)) == 2
    # the label column names each index by the topology of its condition (issue 20)
    import csv
    with open(csv_path) as f:
        rows = list(csv.DictReader(f))
    topo = [json.loads(deserialize(typ, d).data) for _, typ, _, d in
            read_messages(mcap, ["/cow/network/topology"])][0]
    names = {str(i): s.get("label") or s["id"] for i, s in enumerate(topo["segments"])}
    first = rows[0]["iteration"]
    assert all(r["segment_label"] == names[r["segment"]] for r in rows
               if r["iteration"] == first)
    assert {"RICA", "BA", "ACoA"} <= {r["segment_label"] for r in rows}


def test_truncated_recording_is_readable(recording, tmp_path):
    _, mcap = recording
    cut = str(tmp_path / "cut.mcap")
    with open(mcap, "rb") as f:
        data = f.read()
    with open(cut, "wb") as f:
        f.write(data[: int(len(data) * 0.6)])
    p = cow("bag", "info", cut)
    assert p.returncode == 0 and "truncated" in p.stdout
    info = bag_info(cut)
    assert info.truncated and 0 < info.messages < bag_info(mcap).messages


@pytest.mark.parametrize("args, problem", [
    (["bag", "info", "/no/such.mcap"], "file not found"),
    (["bag", "export", "RUN", "--topic", "/cow/nope", "--csv", "/tmp/x.csv"], "not in the recording"),
    (["bag", "retest", "RUN", "--node", "bogus"], "not a model node"),
    (["topic", "list", "--domain", "231"], "no cowsim run found"),
])
def test_bad_input_one_line(recording, args, problem):
    _, mcap = recording
    p = cow(*[mcap if a == "RUN" else a for a in args])
    assert p.returncode != 0 and problem in p.stderr
    assert p.stderr.count("\n") == 1 and "Traceback" not in p.stderr


def _record_a_replay(mcap, did, out, rate):
    """`cow bag record` while `cow bag play` replays ``mcap``: (play output, recorded counts)."""
    rec = subprocess.Popen([COW, "bag", "record", "--out", out, "--domain", str(did)],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # the recorder's subscriptions exist once it says so (a loaded machine takes a while to
    # start it); the player then waits for them to match before it sends anything
    deadline = time.time() + 120
    line = ""
    while "recording domain" not in line:
        assert rec.poll() is None and time.time() < deadline, "the recorder did not start"
        line = rec.stderr.readline()
    p = cow("bag", "play", mcap, "--domain", str(did), "--rate", rate)
    assert p.returncode == 0, p.stderr
    # Ctrl-C as soon as the player is done: every message is acknowledged by the recorder's
    # readers by then, and the recorder takes what they hold before it closes the file
    rec.send_signal(signal.SIGINT)
    rec.communicate(timeout=30)
    return p.stdout, {t: c.count for t, c in bag_info(out).channels.items()}


def _span(path, topic):
    """Seconds between the first and the last message of ``topic`` in a recording."""
    t = [log for _, _, log, _ in read_messages(path, [topic])]
    return (max(t) - min(t)) / 1e9


def test_replay_timing_and_full_speed_recording(recording, tmp_path):
    """A replay loses nothing, as fast as possible and at the recorded rate, and at the
    recorded rate it takes (at least) the recording's own time. Its timing error — the
    player's own p99 — is a goal of the benchmark (`cow bench --only replay`), recorded here
    (build/reliability/replay_timing.json) but not asserted: on a shared, loaded machine a
    sample of the scheduler is not the player's error."""
    _, mcap = recording
    original = {t: c.count for t, c in bag_info(mcap).channels.items()}
    cm, did = free_domain()
    try:
        _, got = _record_a_replay(mcap, did, str(tmp_path / "fast.mcap"), "0")
        for topic, n in original.items():
            assert got.get(topic, 0) >= n, ("fast", topic, got.get(topic), n)
        timed = str(tmp_path / "timed.mcap")
        out, got = _record_a_replay(mcap, did, timed, "1")
        for topic, n in original.items():
            assert got.get(topic, 0) >= n, ("timed", topic, got.get(topic), n)
        assert "player's own p99" in out and "p50" in out
        # original timing: the coordinator's commands arrive spread as they were sent (a
        # loaded machine can only stretch them); the recorder's own heartbeats are left out
        span = _span(timed, "/cow/coordinator/command")
        recorded = _span(mcap, "/cow/coordinator/command")
        assert recorded > 1.0 and span >= 0.95 * recorded, (span, recorded)
        record_figure("replay_timing", {"output": out, "commands_span_s": round(span, 3),
                                        "recorded_commands_span_s": round(recorded, 3)})
    finally:
        cm.__exit__(None, None, None)


@pytest.mark.parametrize("node", ["cam", "network", "heart", "inversion"])
def test_retest_unchanged_node_passes(recording, node):
    _, mcap = recording
    p = cow("bag", "retest", mcap, "--node", node, timeout=600)
    assert p.returncode == 0, p.stderr
    assert f"retest {node}:" in p.stdout and "all within" in p.stdout


def test_retest_detects_a_perturbed_parameter(recording):
    _, mcap = recording
    p = cow("bag", "retest", mcap, "--node", "cam", "--override",
            "territories.RPCA.G_q=0.3", timeout=600)
    assert p.returncode == 1
    assert "first difference" in p.stderr and "/cow/cam/" in p.stderr


@pytest.fixture
def live_run(tmp_path, monkeypatch):
    out = str(tmp_path / "live")
    # a registry of its own: the tools below find this run without --domain, and not a run
    # that the other test worker happens to start meanwhile (the newest run wins)
    monkeypatch.setenv("COWSIM_RUNTIME_DIR", str(tmp_path / "runtime"))
    env = dict(os.environ, COWSIM_WORKSPACE=os.path.join(ROOT, "ros2_ws"))
    proc = subprocess.Popen([COW, "run", LIVE, "--out", out, "--quiet", "--no-figures"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    # the nodes are up (their logs exist), so the run is in the registry; what it publishes
    # the tools wait for themselves (test_live_monitoring, the Foxglove client)
    deadline = time.time() + 60
    while time.time() < deadline:
        if os.path.exists(os.path.join(out, "logs", "network.log")):
            break
        time.sleep(0.2)
    yield proc, out
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=60)


def test_live_monitoring(live_run):
    # no --domain: the tools find the running run in the registry; the list is asked again
    # until the nodes, just started, publish their topics (a loaded machine: up to 60 s)
    deadline = time.time() + 60
    while True:
        p = cow("topic", "list")
        listed = p.returncode == 0 and all(t in p.stdout for t in (
            "/cow/network/topology", "/cow/coordinator/command"))
        if listed or time.time() > deadline:
            break
        time.sleep(0.5)
    assert listed, (p.returncode, p.stdout, p.stderr)
    p = cow("topic", "echo", "/cow/network/convergence", "--once", "--timeout", "60")
    assert p.returncode == 0, p.stderr
    assert "field{n[1],J[1]" in p.stdout
    p = cow("topic", "echo", "/cow/network/outlet_state", "--once", "--field", "Q",
            "--timeout", "60")
    assert p.returncode == 0 and "field Q" in p.stdout
    p = cow("topic", "hz", "/cow/network/status", "--window", "2")
    assert p.returncode == 0 and "Hz" in p.stdout
    rate = float(p.stdout.split("average rate")[1].split("Hz")[0])
    # 4 Hz heartbeats, plus the event-driven ones (acknowledgements, busy/idle changes: a few
    # per outer iteration, and this run makes several iterations a second); a loaded machine
    # delays heartbeats, so the lower bound is loose
    assert 1.0 < rate < 100.0
    p = cow("node", "list")
    assert p.returncode == 0 and "cow_network" in p.stdout and "cow_coordinator" in p.stdout
    p = cow("status")
    assert p.returncode == 0 and "coordinator: phase" in p.stdout and "network" in p.stdout
    p = cow("topic", "echo", "/cow/not/a/topic", "--once", "--timeout", "2")
    assert p.returncode == 2 and "unknown" in p.stderr


def _free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


async def _foxglove_client(port, subprotocol, wanted, alive=lambda: True, timeout=240, need=1):
    """Connect offering only ``subprotocol``, subscribe to the ``wanted`` topics ({id:
    topic}) as they are advertised, and return (channels by topic, {subscription id: payload
    of its first message}) once ``need`` subscriptions have had a message; an AssertionError
    that says what came (ops, channels, subscriptions) if that takes over ``timeout`` s."""
    import asyncio

    import websockets

    ws, start = None, time.time()
    while ws is None:                      # the server starts slowly on a loaded machine
        assert alive(), "the Foxglove server exited"
        assert time.time() - start < 120, "the server never listened"
        try:
            ws = await websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=[subprotocol])
        except OSError:
            await asyncio.sleep(0.2)
    assert ws.subprotocol == subprotocol
    channels, subscribed, got, ops = {}, set(), {}, {}
    deadline = time.time() + timeout                  # generous: the machine may be loaded
    async with ws:
        while True:
            try:
                msg = await asyncio.wait_for(ws.recv(), timeout=max(deadline - time.time(), 0))
            except TimeoutError:
                break
            if isinstance(msg, str):
                body = json.loads(msg)
                ops[body.get("op")] = ops.get(body.get("op"), 0) + 1
                if body.get("op") == "advertise":
                    for ch in body["channels"]:
                        channels[ch["topic"]] = ch
                new = [{"id": i, "channelId": channels[t]["id"]} for i, t in wanted.items()
                       if t in channels and i not in subscribed]
                if new:
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
                    subscribed |= {s["id"] for s in new}
            elif msg[0] == 1:                              # message data
                sub_id = int.from_bytes(msg[1:5], "little")
                assert sub_id in subscribed
                got.setdefault(sub_id, msg[13:])
                if len(got) >= need:
                    return channels, got
    raise AssertionError(f"only {len(got)} of {need} subscriptions had a message in {timeout} s "
                         f"(text messages {ops}, {len(channels)} channels advertised, "
                         f"subscribed {sorted(subscribed)} of {sorted(wanted)})")


def _ended(proc, signum=signal.SIGINT, timeout=30):
    """Stop ``proc`` (``signum``, then SIGKILL after ``timeout`` s) and return what it printed
    (stdout, stderr)."""
    if proc.poll() is None:
        proc.send_signal(signum)
    try:
        return proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.communicate()


@pytest.mark.parametrize("subprotocol", ["foxglove.websocket.v1", "foxglove.sdk.v1"])
def test_foxglove_websocket_client(live_run, subprotocol):
    """A Foxglove client of either protocol name — foxglove.websocket.v1 (Lichtblick, older
    Foxglove Studio, the ws-protocol libraries) or foxglove.sdk.v1 (Foxglove today) — gets the
    run's topics as CDR with their ros2msg schemas. It subscribes to the network's outlet state
    and to its heartbeat: the outlet state comes in bursts, once per outer iteration (on a
    loaded machine an iteration may take long), the heartbeat steadily at 4 Hz, so the test
    waits for data, not for a phase."""
    import asyncio

    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Float64MultiArray, String

    port = _free_port()
    bridge = subprocess.Popen([COW, "foxglove", "--port", str(port), "--duration", "600"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wanted = {7: "/cow/network/outlet_state", 8: "/cow/network/status"}
    failure = None
    try:
        channels, got = asyncio.run(
            _foxglove_client(port, subprotocol, wanted, lambda: bridge.poll() is None))
    except Exception as exc:  # noqa: BLE001 — reported below with what the bridge said
        failure = exc
    finally:
        out, err = _ended(bridge)
    if failure is not None:             # a failure says where it stopped
        run, run_out = live_run
        from cow_interfaces.runs import running
        state = (f"running (registered on domains {[r['domain_id'] for r in running()]})"
                 if run.poll() is None else f"exited {run.returncode}")
        logs = os.path.join(run_out, "logs")
        tails = {}
        for name in sorted(os.listdir(logs)) if os.path.isdir(logs) else ():
            with open(os.path.join(logs, name), errors="replace") as f:
                tails[name] = f.read()[-400:]
        raise AssertionError(
            f"{type(failure).__name__}: {failure}; bridge (exit {bridge.returncode}) stdout "
            f"{out!r} stderr {err[-2000:]!r}; the run {state}, the ends of its logs "
            f"{tails}") from failure
    (sub_id, payload), = got.items()
    ch = channels["/cow/network/outlet_state"]
    assert ch["encoding"] == "cdr" and ch["schemaEncoding"] == "ros2msg"
    assert ch["schemaName"] == "std_msgs/msg/Float64MultiArray"
    assert channels["/cow/network/status"]["schemaName"] == "std_msgs/msg/String"
    if sub_id == 7:
        dec = arrays.from_msg("/cow/network/outlet_state",
                              deserialize_message(payload, Float64MultiArray))
        assert dec.values.shape[1] == 2 and np.all(dec.values[:, 0] > 0)
    else:
        beat = json.loads(deserialize_message(payload, String).data)
        assert beat["node"] == "network" and beat["pid"] > 0
    assert "foxglove.sdk.v1 and foxglove.websocket.v1" in err
    assert bridge.returncode == 0 and "forwarded" in out


def _serve_to_a_client(args, port, wanted):
    """Run `cow ARGS` (a command serving Foxglove on ``port`` that ends by itself), receive a
    message on every ``wanted`` topic with a foxglove.websocket.v1 client, and return
    (channels, {subscription id: payload}, the command's stdout, its stderr) once it exited
    with 0."""
    import asyncio

    proc = subprocess.Popen([COW, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        channels, got = asyncio.run(_foxglove_client(port, "foxglove.websocket.v1", wanted,
                                                     lambda: proc.poll() is None,
                                                     need=len(wanted)))
        out, err = proc.communicate(timeout=600)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err
    return channels, got, out, err


def test_bag_play_serves_a_recording_to_foxglove(recording):
    """`cow bag play FILE --foxglove PORT`: no ROS; the recording's messages go to the client
    that subscribed, byte for byte as recorded, with the network's 3D scene beside them, and
    the command ends when they are served."""
    _, mcap = recording
    port = _free_port()
    topics = ["/cow/network/topology", "/cow/network/segment_flow"]
    channels, got, out, _ = _serve_to_a_client(
        ["bag", "play", mcap, "--foxglove", str(port), "--rate", "0", "--topics", *topics,
         "--wait", "120"], port, {3: "/cow/network/segment_flow", 4: "/cow/scene/network"})
    recorded = [d for _, _, _, d in read_messages(mcap, ["/cow/network/segment_flow"])]
    assert got[3] == bytes(recorded[0])                    # the first message, as recorded
    assert channels["/cow/network/segment_flow"]["schemaName"] == \
        "std_msgs/msg/Float64MultiArray"
    # the network as a 3D scene, built from the recording's topology and flows
    assert channels["/cow/scene/network"]["schemaName"] == "foxglove.SceneUpdate"
    assert b"RICA" in got[4] and b"ACoA" in got[4]
    n = sum(1 for _ in read_messages(mcap, topics))
    assert f"served {n} messages to Foxglove" in out


def test_run_with_foxglove_serves_the_scene_and_the_circle_flows(tmp_path):
    """`cow run … --foxglove PORT`: the bridge inside the run serves the derived topics too —
    the network as a 3D scene and the Circle of Willis flows by label, which the shipped layout
    plots (ros2_ws/config/foxglove/cowsim_default.json)."""
    port = _free_port()
    channels, got, _, err = _serve_to_a_client(
        ["run", SHORT, "--out", str(tmp_path / "run"), "--quiet", "--no-figures", "--foxglove",
         str(port)], port, {1: "/cow/scene/network", 2: "/cow/scene/cow_flows"})
    assert f"Foxglove WebSocket server on ws://127.0.0.1:{port}" in err    # even --quiet
    assert channels["/cow/scene/network"]["schemaName"] == "foxglove.SceneUpdate"
    assert channels["/cow/scene/cow_flows"]["encoding"] == "json"
    flows = json.loads(got[2])
    assert {"RICA", "LICA", "BA", "ACoA"} <= set(flows)
    assert flows["RICA"] > 0 and flows["BA"] > 0          # inflow arteries carry forward flow

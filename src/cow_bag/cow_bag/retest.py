"""`cow bag retest FILE.mcap --node NAME`: test one node against a recorded run.

Only the named node is started (its own process, a fresh ROS domain). The harness plays the
coordinator and the other nodes from the recording: it publishes, in recorded order and as
recorded (raw CDR), every message on the node's input topics and every command addressed to it,
waits for each command's acknowledgement, and compares what the node publishes for that request
with the recorded outputs of the same request id — arrays elementwise within
|Δ| ≤ atol + rtol·|recorded|, JSON recursively (floats within the same tolerance; wall-clock
fields ignored). Exit 0 when everything matches; otherwise the first differing message is named.
``--override path=value`` changes a parameter of the node's configure command (a JSON value
at a dotted path inside ``params``), e.g. to see a deliberate change detected."""
from __future__ import annotations

import json
import os
import sys
import time

import numpy as np

from cow_bag.mcap_io import deserialize, read_messages
from cow_interfaces import arrays, jsonmsg
from cow_interfaces.errors import ConfigError, CowError
from cow_interfaces import registry
from cow_interfaces.topics import ARRAY_TOPICS, COMMAND, node_status_topic, topic_spec

IGNORED_KEYS = {"version", "request_id", "wall_s", "timing_s", "uptime_s", "pid", "seq"}


class Mismatch(CowError):
    pass


def node_io(name):
    """(inputs, outputs) of a model node, from the registry."""
    if name not in registry.MODEL_NODES:
        raise ConfigError(f"--node {name!r}: not a model node (use one of "
                          f"{', '.join(registry.MODEL_NODES)})")
    sp = registry.spec(name)
    return tuple(sp.inputs), tuple(sp.outputs)


def _override(cmd, overrides):
    params = cmd.setdefault("params", {})
    for item in overrides or ():
        if "=" not in item:
            raise ConfigError(f"--override {item!r}: use path=value (value in JSON)")
        path, raw = item.split("=", 1)
        try:
            value = json.loads(raw)
        except ValueError:
            value = raw
        cur = params
        keys = path.split(".")
        for k in keys[:-1]:
            cur = cur.setdefault(k, {})
            if not isinstance(cur, dict):
                raise ConfigError(f"--override {item!r}: {k} is not a mapping")
        cur[keys[-1]] = value


def _compare_json(a, b, rtol, atol, where):
    if isinstance(a, dict) and isinstance(b, dict):
        keys = (set(a) | set(b)) - IGNORED_KEYS
        for k in sorted(keys):
            if k not in a or k not in b:
                return f"{where}.{k}: present in only one"
            d = _compare_json(a[k], b[k], rtol, atol, f"{where}.{k}")
            if d:
                return d
        return None
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return f"{where}: {len(a)} vs {len(b)} entries"
        for i, (x, y) in enumerate(zip(a, b)):
            d = _compare_json(x, y, rtol, atol, f"{where}[{i}]")
            if d:
                return d
        return None
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        if abs(a - b) > atol + rtol * abs(a):
            return f"{where}: recorded {a!r}, replayed {b!r}"
        return None
    return None if a == b else f"{where}: recorded {a!r}, replayed {b!r}"


def compare(topic, recorded_msg, replayed_msg, rtol, atol):
    if topic in ARRAY_TOPICS:
        a = arrays.from_msg(topic, recorded_msg).values
        b = arrays.from_msg(topic, replayed_msg).values
        if a.shape != b.shape:
            return f"shape {a.shape} recorded, {b.shape} replayed"
        bad = np.abs(b - a) > atol + rtol * np.abs(a)
        if np.any(bad):
            idx = tuple(int(i) for i in np.argwhere(bad)[0])
            return (f"element {list(idx)}: recorded {a[idx]!r}, replayed {b[idx]!r} "
                    f"(|Δ| {abs(b[idx] - a[idx]):.3g})")
        return None
    return _compare_json(jsonmsg.from_msg(topic, recorded_msg),
                         jsonmsg.from_msg(topic, replayed_msg), rtol, atol, "")


#: commands that carry no model computation to compare: stopping, resending, and the
#: checkpoints of `cow run --resume` (they write files of the original run's directory)
NOT_REPLAYED = ("shutdown", "republish", "checkpoint", "restore")


def retest(path, node_name, rtol=1e-9, atol=1e-12, overrides=None, timeout=120.0,
           stream=sys.stderr):
    """Returns (commands run, messages compared); raises Mismatch on the first difference."""
    from std_msgs.msg import String

    from cow_bag.bagtools import _rclpy_session
    from cow_bag.mcap_io import message_class
    from cow_coordinator.launcher import Launcher, clean_shared_memory, ros_env
    from cow_coordinator.node import CoordinatorNode, republish_command
    from cow_interfaces import qos

    inputs, outputs = node_io(node_name)
    records = list(read_messages(path))
    if not records:
        raise ConfigError(f"{path}: no messages")
    cmds, recorded_out = [], {}
    for topic, typ, _, data in records:
        if topic == COMMAND.name:
            body = jsonmsg.from_msg(topic, deserialize(typ, data))
            if body.get("target") in (node_name, "all") and body.get("phase") not in (
                    NOT_REPLAYED):
                cmds.append(body)
        elif topic in outputs:
            msg = deserialize(typ, data)
            rid = (arrays.from_msg(topic, msg).request_id if topic in ARRAY_TOPICS
                   else jsonmsg.from_msg(topic, msg).get("request_id"))
            recorded_out.setdefault(rid, {})[topic] = msg
    if not cmds:
        raise ConfigError(f"{path}: the recording has no commands for node {node_name!r}")
    status_topic = node_status_topic(node_name)
    with _rclpy_session(None) as (rclpy, ex, did):
        log_dir = os.path.join(os.path.dirname(os.path.abspath(path)), f"retest-{node_name}")
        launcher = Launcher(ros_env(did), log_dir)
        try:
            launcher.start(node_name)
            harness = rclpy.create_node(f"cow_retest_{os.getpid()}")
            ex.add_node(harness)
            pubs = {t: qos.publisher(
                harness, message_class(topic_spec(t).msg_type), t,
                qos.profile(t, depth=qos.RECORDER_DEPTH)
                if not topic_spec(t).transient_local else None) for t in inputs}
            cmd_pub = qos.publisher(harness, String, COMMAND.name)
            got, acks, last, matched = {}, {}, {}, {}
            for t in outputs:
                # the node's outputs are volatile: one published before this harness's reader
                # has matched the node's writer is lost for good (a loaded machine's discovery
                # is slow: a clean-clone CI run waited 120 s for a network output), so the
                # commands start only once every output subscription has matched
                qos.subscription(
                    harness, message_class(topic_spec(t).msg_type), t,
                    lambda m, t=t: got.setdefault(_rid(t, m), {}).__setitem__(t, m),
                    qos.recorder_profile(t),
                    matched=lambda st, t=t: matched.__setitem__(t, st.current_count))

            def on_status(m):
                body = jsonmsg.from_msg(status_topic, m)
                last["s"] = body
                if body.get("state") in ("done", "error") and body.get("request_id") is not None:
                    acks.setdefault(body["request_id"], body)

            qos.subscription(harness, String, status_topic, on_status)

            def spin_until(pred, limit, what, nudge=None):
                end = time.monotonic() + limit
                nudged = time.monotonic()
                while not pred():
                    if time.monotonic() > end:
                        raise ConfigError(f"retest {node_name}: {what} within {limit:g} s")
                    if launcher.dead():
                        raise ConfigError(f"retest {node_name}: the node process exited "
                                          f"(log {log_dir})")
                    ex.spin_once(timeout_sec=0.02)
                    if nudge is not None and time.monotonic() - nudged > CoordinatorNode.NUDGE_S:
                        nudged = time.monotonic()
                        nudge()

            spin_until(lambda: last.get("s", {}).get("command_matched", 0) >= 1 and all(
                last["s"].get("inputs_matched", {}).get(t, 0) >= 1 for t in inputs) and all(
                matched.get(t, 0) >= 1 for t in outputs), 30.0, "the node did not come up")
            stream.write(f"retest {node_name}: {len(cmds)} commands from {path} on domain "
                         f"{did}\n")
            by_rid = {c["request_id"]: c for c in cmds}
            compared = 0
            order = []
            for topic, typ, _, data in records:
                if topic in inputs:
                    order.append(("in", topic, data))
                elif topic == COMMAND.name:
                    body = jsonmsg.from_msg(topic, deserialize(typ, data))
                    if body.get("request_id") in by_rid and body.get("phase") not in (
                            NOT_REPLAYED):
                        order.append(("cmd", body, None))
            sent = []                        # the inputs published since the last command
            for kind, a, data in order:
                if kind == "in":
                    pubs[a].publish(data)
                    sent.append((a, data))
                    continue
                cmd = json.loads(json.dumps(a))
                if cmd.get("phase") == "configure":
                    _override(cmd, overrides)
                rid = cmd["request_id"]
                payload = {k: v for k, v in cmd.items() if k not in ("version", "request_id")}
                msg = jsonmsg.to_msg(COMMAND.name, payload, rid)
                cmd_pub.publish(msg)
                expect = recorded_out.get(rid, {})

                def nudge(rid=rid, msg=msg, expect=expect, inputs_sent=tuple(sent)):
                    # what the coordinator does for a request unanswered for a while (a
                    # message lost on a loaded machine): the inputs and the command again
                    # (a node ignores a request id it has), or the outputs of an answered one
                    if rid not in acks:
                        for t, d in inputs_sent:
                            pubs[t].publish(d)
                        cmd_pub.publish(msg)
                        return
                    for t in expect:
                        if t not in got.get(rid, {}):
                            cmd_pub.publish(republish_command(node_name, t, rid))

                sent = []
                spin_until(lambda: rid in acks and all(t in got.get(rid, {}) for t in expect),
                           timeout, f"no answer to {cmd.get('phase')!r} (request {rid})", nudge)
                if acks[rid].get("state") == "error":
                    raise Mismatch(f"retest {node_name}: {cmd.get('phase')!r} (request {rid}) "
                                   f"failed: {acks[rid].get('error')}")
                for t, rec in expect.items():
                    diff = compare(t, rec, got[rid][t], rtol, atol)
                    compared += 1
                    if diff:
                        raise Mismatch(f"retest {node_name}: first difference at "
                                       f"{cmd.get('phase')!r} (request {rid}), topic {t}: {diff}")
            cmd_pub.publish(jsonmsg.to_msg(COMMAND.name, {"target": node_name,
                                                          "phase": "shutdown", "inputs": {},
                                                          "params": {}}, 10 ** 9))
            end = time.monotonic() + 2.0
            while time.monotonic() < end and not launcher.dead():
                ex.spin_once(timeout_sec=0.05)
            harness.destroy_node()
        finally:
            launcher.stop(grace_s=3.0)
            clean_shared_memory()
    return len(cmds), compared


def _rid(topic, msg):
    try:
        return arrays.from_msg(topic, msg).request_id if topic in ARRAY_TOPICS else \
            jsonmsg.from_msg(topic, msg).get("request_id")
    except CowError:
        return None

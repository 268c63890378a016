"""`cow bag info|export|record|play|retest` and `cow foxglove`."""
from __future__ import annotations

import csv
import json
import os
import sys
import time

import numpy as np

from cow_bag.mcap_io import bag_info, deserialize, read_messages
from cow_interfaces import arrays, jsonmsg
from cow_interfaces.errors import ConfigError, CowError
from cow_interfaces.topics import ALL_TOPICS, ARRAY_TOPICS

NODE_CLASSES = {"heart": ("cow_heart.node", "HeartNode"),
                "network": ("cow_network.node", "NetworkNode"),
                "cam": ("cow_cam.node", "CamNode"),
                "inversion": ("cow_inversion.node", "InversionNode")}


# ---------------------------------------------------------------------------- info / export
def info(path, out=sys.stdout):
    i = bag_info(path)
    out.write(f"file:      {path}\nprofile:   {i.profile}\nsize:      {i.size / 1e6:.3f} MB\n"
              f"duration:  {i.duration_s:.3f} s\nmessages:  {i.messages}\n"
              f"complete:  {'no — truncated (readable up to its last complete chunk)' if i.truncated else 'yes'}\n")
    out.write(f"{'topic':38} {'type':32} {'count':>6} {'bytes':>10}\n")
    for t in sorted(i.channels):
        c = i.channels[t]
        out.write(f"{t:38} {c.type_name:32} {c.count:>6} {c.bytes:>10}\n")
    return i


def export_csv(path, topic, out_csv):
    """Long-format CSV: one row per array element (axes as columns) or per JSON message."""
    rows = 0
    seen = False
    with open(out_csv, "w", newline="") as f:
        w = csv.writer(f)
        header = False
        for t, typ, log_ns, data in read_messages(path, [topic]):
            seen = True
            msg = deserialize(typ, data)
            if t in ARRAY_TOPICS:
                dec = arrays.from_msg(t, msg)
                spec = ARRAY_TOPICS[t]
                names = [a.name for a in spec.axes]
                if not header:
                    w.writerow(["log_time_ns", "request_id", "iteration", *names,
                                f"value[{spec.unit}]" if spec.unit else "value"])
                    header = True
                coords = []
                for a, n in zip(spec.axes, dec.shape):
                    if a.fields:
                        coords.append([f for f, _ in a.fields])
                    elif a.name == "time":
                        coords.append(list(arrays.time_axis(n, dec.period)))
                    else:
                        coords.append(list(range(n)))
                for idx in np.ndindex(*dec.shape):
                    w.writerow([log_ns, dec.request_id, dec.iteration,
                                *[coords[k][i] for k, i in enumerate(idx)],
                                repr(float(dec.values[idx]))])
                    rows += 1
            else:
                if not header:
                    w.writerow(["log_time_ns", "json"])
                    header = True
                w.writerow([log_ns, msg.data])
                rows += 1
    if not seen:
        os.remove(out_csv)
        available = ", ".join(sorted(bag_info(path).channels))
        raise ConfigError(f"{path}: topic {topic} is not in the recording (topics: {available})")
    return rows


# ---------------------------------------------------------------------------- ROS helpers
def _rclpy_session(domain):
    """(rclpy, executor, reserved-domain context) on ``domain`` or a freshly reserved one."""
    import contextlib

    from cow_coordinator.launcher import reserved_domain
    from cow_interfaces import dds

    @contextlib.contextmanager
    def ctx():
        with reserved_domain(domain) as did:
            dds.join(did)
            import rclpy
            from rclpy.executors import SingleThreadedExecutor
            rclpy.init()
            ex = SingleThreadedExecutor()
            try:
                yield rclpy, ex, did
            finally:
                ex.shutdown()
                if rclpy.ok():
                    rclpy.shutdown()
    return ctx()


def record(out_path, domain, duration=None, stream=sys.stderr):
    """Record every /cow topic of a domain until Ctrl-C or ``duration`` seconds."""
    from cow_bag.recorder import RecorderNode

    if domain is None:
        from cow_interfaces.runs import resolve_domain
        domain = resolve_domain(None)
    with _rclpy_session(domain) as (rclpy, ex, did):
        node = RecorderNode(out_path)
        ex.add_node(node)
        stream.write(f"recording domain {did} to {out_path} (Ctrl-C to stop)\n")
        end = None if duration is None else time.monotonic() + duration
        try:
            while rclpy.ok() and (end is None or time.monotonic() < end):
                ex.spin_once(timeout_sec=0.05)
        except KeyboardInterrupt:
            pass
        finally:
            node.close()
            counts = dict(node.writer.counts)
            node.destroy_node()
    return counts


def _parse_remaps(remaps):
    out = {}
    for r in remaps or ():
        if ":=" not in r:
            raise ConfigError(f"--remap {r!r}: use FROM:=TO")
        a, b = r.split(":=", 1)
        if not a.startswith("/") or not b.startswith("/"):
            raise ConfigError(f"--remap {r!r}: topic names start with '/'")
        out[a] = b
    return out


def play(path, domain=None, rate=1.0, topics=None, remaps=None, loop=False, start_delay=1.0,
         stream=sys.stderr):
    """Republish recorded topics as recorded (raw CDR) with the original timing scaled by
    1/rate (rate 0: as fast as possible). Returns the timing errors (s) of every message."""
    from cow_bag.mcap_io import message_class
    from cow_interfaces import qos

    if rate < 0:
        raise ConfigError("--rate must be >= 0 (0 = as fast as possible)")
    remap = _parse_remaps(remaps)
    msgs = [m for m in read_messages(path, topics)]
    if not msgs:
        raise ConfigError(f"{path}: no messages" + (f" on {', '.join(topics)}" if topics else ""))
    known = {t for t, *_ in msgs}
    for t in topics or ():
        if t not in known:
            raise ConfigError(f"{path}: topic {t} is not in the recording")
    errors = []
    with _rclpy_session(domain) as (rclpy, ex, did):
        node = rclpy.create_node(f"cow_bag_play_{os.getpid()}")
        ex.add_node(node)
        pubs = {}
        for t, typ, _, _ in msgs:
            if t not in pubs:
                name = remap.get(t, t)
                prof = qos.profile(t, depth=qos.RECORDER_DEPTH) if t in ALL_TOPICS else \
                    qos.RECORDER_DEPTH
                pubs[t] = node.create_publisher(message_class(typ), name, prof)
        stream.write(f"playing {len(msgs)} messages of {path} on ROS domain {did}"
                     f"{' at full speed' if rate == 0 else f' at {rate:g}x'}\n")
        stream.flush()
        end = time.monotonic() + start_delay            # let subscribers match
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.02)
        try:
            while True:
                t0_log = msgs[0][2]
                t0 = time.monotonic()
                for t, _, log_ns, data in msgs:
                    if rate > 0:
                        due = t0 + (log_ns - t0_log) / 1e9 / rate
                        while True:
                            left = due - time.monotonic()
                            if left <= 0:
                                break
                            if left > 0.003:
                                ex.spin_once(timeout_sec=left - 0.002)
                            # final stretch: busy-wait for sub-millisecond timing
                        errors.append(time.monotonic() - due)
                    pubs[t].publish(data)
                if not loop:
                    break
        except KeyboardInterrupt:
            pass
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.02)
        node.destroy_node()
    return np.array(errors)


def foxglove(domain=None, host="127.0.0.1", port=8765, duration=None, stream=sys.stderr):
    from cow_bag.foxglove_bridge import FoxgloveBridge

    if domain is None:
        from cow_interfaces.runs import resolve_domain
        domain = resolve_domain(None)
    with _rclpy_session(domain) as (rclpy, ex, did):
        bridge = FoxgloveBridge(host=host, port=port)
        ex.add_node(bridge)
        stream.write(f"Foxglove WebSocket server on ws://{host}:{port} forwarding /cow topics "
                     f"of domain {did} (Ctrl-C to stop)\n")
        stream.flush()
        end = None if duration is None else time.monotonic() + duration
        try:
            while rclpy.ok() and (end is None or time.monotonic() < end):
                ex.spin_once(timeout_sec=0.05)
        except KeyboardInterrupt:
            pass
        finally:
            bridge.close()
            n = bridge.forwarded
            bridge.destroy_node()
    return n

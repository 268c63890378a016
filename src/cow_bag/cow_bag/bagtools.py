"""`cow bag info|export|record|play|retest` and `cow foxglove`."""
from __future__ import annotations

import csv
import os
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from cow_bag.mcap_io import bag_info, deserialize, read_messages
from cow_interfaces import arrays, jsonmsg
from cow_interfaces.errors import ConfigError, ContractError
from cow_interfaces.topics import ARRAY_TOPICS, topic_spec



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


#: array axes whose elements the topology names: axis → topology key, element → its name
LABELLED_AXES = {
    "segment": ("segments", lambda s: s.get("label") or s["id"]),
    "outlet": ("sinks", lambda k: k.get("label") or f"{k['territory']}:{k['node']}"),
    "node": ("nodes", lambda n: n["id"]),
    "source": ("sources", lambda s: s["label"]),
}
TOPOLOGY_TOPIC = "/cow/network/topology"


def axis_labels(topology, axis, n):
    """The names of an axis's n elements under ``topology`` ('' where it has none)."""
    if topology is None or axis not in LABELLED_AXES:
        return [""] * n
    key, name = LABELLED_AXES[axis]
    items = topology.get(key, [])
    return [name(items[i]) if i < len(items) else "" for i in range(n)]


def export_csv(path, topic, out_csv):
    """Long-format CSV: one row per array element (axes as columns; a segment, outlet, node or
    source axis also gets a ``<axis>_label`` column — the segment's label or id, the outlet's
    territory:node — from the topology in force when the message was recorded) or one row per
    JSON message."""
    rows = 0
    seen = False
    topology = None
    with open(out_csv, "w", newline="") as f:
        w = csv.writer(f)
        header = False
        for t, typ, log_ns, data in read_messages(path, [topic, TOPOLOGY_TOPIC]):
            msg = deserialize(typ, data)
            try:
                if t == TOPOLOGY_TOPIC:
                    topology = jsonmsg.from_msg(t, msg)
                dec = arrays.from_msg(t, msg) if t in ARRAY_TOPICS else None
            except ContractError as exc:        # a damaged message (found by fuzzing the file)
                raise ContractError(f"{path}: the message at log time {log_ns} ns: {exc}") \
                    from None
            if t == TOPOLOGY_TOPIC and topic != TOPOLOGY_TOPIC:
                continue
            seen = True
            if dec is not None:
                spec = ARRAY_TOPICS[t]
                names = []
                for a in spec.axes:
                    names += [a.name, f"{a.name}_label"] if a.name in LABELLED_AXES else [a.name]
                if not header:
                    w.writerow(["log_time_ns", "request_id", "iteration", *names,
                                f"value[{spec.unit}]" if spec.unit else "value"])
                    header = True
                coords, labels = [], []
                for a, n in zip(spec.axes, dec.shape):
                    if a.fields:
                        coords.append([f for f, _ in a.fields])
                    elif a.name == "time":
                        coords.append(list(arrays.time_axis(n, dec.period)))
                    else:
                        coords.append(list(range(n)))
                    labels.append(axis_labels(topology, a.name, n)
                                  if a.name in LABELLED_AXES else None)
                for idx in np.ndindex(*dec.shape):
                    cells = []
                    for k, i in enumerate(idx):
                        cells.append(coords[k][i])
                        if labels[k] is not None:
                            cells.append(labels[k][i])
                    w.writerow([log_ns, dec.request_id, dec.iteration, *cells,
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
def _rclpy_session(domain, own_sigint=False):
    """(rclpy, executor, reserved-domain context) on ``domain`` or a freshly reserved one.
    ``own_sigint``: rclpy installs no signal handler; Ctrl-C and SIGTERM set a flag that
    _spin_until takes between two executor waits (launcher.stop_signals), so the context stays
    valid after it (the recorder drains its readers) and no exception lands inside rclpy."""
    import contextlib

    from cow_coordinator.launcher import reserved_domain, stop_signals
    from cow_interfaces import dds

    @contextlib.contextmanager
    def ctx():
        with reserved_domain(domain) as did:
            dds.join(did)
            import rclpy
            from rclpy.executors import SingleThreadedExecutor
            from rclpy.signals import SignalHandlerOptions
            if own_sigint:
                stop_signals()
            rclpy.init(signal_handler_options=SignalHandlerOptions.NO if own_sigint else None)
            ex = SingleThreadedExecutor()
            try:
                yield rclpy, ex, did
            finally:
                ex.shutdown()
                if rclpy.ok():
                    rclpy.shutdown()
    return ctx()


def _run_domain(domain):
    """The given domain, or the newest running cow run's."""
    from cow_interfaces.runs import resolve_domain
    return resolve_domain(domain)


def _spin_until(rclpy, ex, duration):
    """Spin ``ex`` until Ctrl-C, rclpy shutdown or ``duration`` seconds (None: no limit)."""
    from cow_coordinator.launcher import check_stop

    end = None if duration is None else time.monotonic() + duration
    try:
        while rclpy.ok() and (end is None or time.monotonic() < end):
            ex.spin_once(timeout_sec=0.05)
            check_stop()
    except KeyboardInterrupt:
        pass


#: on stop, the recorder keeps taking what its readers already hold until none has come for
#: DRAIN_QUIET_S (at most DRAIN_LIMIT_S): a burst is acknowledged by DDS before the executor
#: has taken it, more so on a loaded machine
DRAIN_QUIET_S = 0.3
DRAIN_LIMIT_S = 10.0


def _drain(rclpy, ex, count):
    """Spin ``ex`` while ``count()`` still grows (see DRAIN_QUIET_S); a second Ctrl-C stops."""
    end = time.monotonic() + DRAIN_LIMIT_S
    last, quiet_from = count(), time.monotonic()
    try:
        while rclpy.ok() and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.02)
            now, n = time.monotonic(), count()
            if n != last:
                last, quiet_from = n, now
            elif now - quiet_from >= DRAIN_QUIET_S:
                break
    except KeyboardInterrupt:
        pass


def record(out_path, domain, duration=None, stream=sys.stderr):
    """Record every /cow topic of a domain until Ctrl-C or ``duration`` seconds, then take what
    the readers already received before closing the file."""
    from cow_bag.recorder import RecorderNode

    with _rclpy_session(_run_domain(domain), own_sigint=True) as (rclpy, ex, did):
        node = RecorderNode(out_path)
        ex.add_node(node)
        stream.write(f"recording domain {did} to {out_path} (Ctrl-C to stop)\n")
        try:
            _spin_until(rclpy, ex, duration)
            _drain(rclpy, ex, lambda: sum(node.writer.counts.values()))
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


STALL_S = 0.002
#: after every publisher of a replay sees a subscriber, the subscribers still have to match the
#: publishers on their side (a volatile reader drops samples of a writer it does not know yet)
MATCH_SETTLE_S = 1.0
#: at the end, how long the player waits for its subscribers to acknowledge every message
ACK_WAIT_S = 10.0


class StallClock:
    """time.monotonic() that notices when this process was not running: a gap of more than
    STALL_S between two consecutive readings of the busy-wait (or a sleep that ended that much
    late) is a stall of the OS / hypervisor scheduler, not of the player; time spent publishing
    is listed apart (slow_publishes). On the 2-core
    VMs cowsim is developed on a bare busy loop sees 3-7 such stalls of 5-85 ms per second."""

    def __init__(self):
        self.last = time.monotonic()
        self.last_stall_end = -1.0
        self.stalls = []
        self.slow_publishes = []

    def now(self):
        t = time.monotonic()
        if t - self.last > STALL_S:
            self._stall(t, t - self.last)
        self.last = t
        return t

    def resume(self):
        """Continue without counting the time since the last reading as a stall."""
        self.last = time.monotonic()

    def published(self, started):
        """After a publish call: one that took longer than STALL_S is listed (slow_publishes)
        — a VM pause or transport back-pressure, which cannot be told apart from here — and the
        following messages' own error counts from its end."""
        t = time.monotonic()
        if t - started > STALL_S:
            self.slow_publishes.append(t - started)
            self.last_stall_end = t
        self.last = t

    def _stall(self, t, length):
        self.last_stall_end = t
        self.stalls.append(length)

    def wait_until(self, due):
        left = due - self.now()
        if left > STALL_S + 0.001:
            target = due - STALL_S
            time.sleep(target - time.monotonic())
            t = time.monotonic()
            if t - target > STALL_S:
                self._stall(t, t - target)
            self.last = t
        while self.now() < due:
            pass


def _realtime_thread():
    """Give the replay thread (only it: the DDS threads keep their policy) a real-time
    priority when the OS allows it (root or CAP_SYS_NICE), so other processes on a small
    machine — the recorder, a monitor — do not delay the next message. Returns the function
    that restores the old policy, or None when not permitted."""
    try:
        old = os.sched_getscheduler(0), os.sched_getparam(0)
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))
    except (AttributeError, OSError):
        return None
    return lambda: os.sched_setscheduler(0, old[0], old[1])


@dataclass
class PlayTiming:
    """Per message: the timing error (publish time − due time, s), and the player's own part
    of it — measured from when the process last came back from a scheduler stall, so a message
    that was due while the process was not running counts only the time after it resumed."""
    error: list = field(default_factory=list)
    own: list = field(default_factory=list)
    stalls: list = field(default_factory=list)
    slow_publishes: list = field(default_factory=list)

    def add(self, t, due, stall_end):
        self.error.append(t - due)
        self.own.append(t - max(due, stall_end))

    @property
    def size(self):
        return len(self.error)

    def summary(self) -> str:
        e, o = np.array(self.error) * 1e3, np.array(self.own) * 1e3
        st = np.array(self.stalls) * 1e3
        out = (f"timing error p50 {np.percentile(e, 50):.3f} ms, p99 {np.percentile(e, 99):.3f}"
               f" ms; player's own p99 {np.percentile(o, 99):.3f} ms")
        if st.size:
            out += (f"; {st.size} scheduler stalls of this process, longest {st.max():.1f} ms")
        sp = np.array(self.slow_publishes) * 1e3
        out += f"; {sp.size} publish calls over {STALL_S * 1e3:g} ms"
        if sp.size:
            out += f", longest {sp.max():.1f} ms"
        return out + f"; {int(np.sum(e - o > 1e-3))} messages delayed by stalls"


def _messages(path, topics=None) -> list:
    """The recording's messages [(topic, type, log ns, CDR)], ``topics`` only if given."""
    msgs = [m for m in read_messages(path, topics)]
    if not msgs:
        raise ConfigError(f"{path}: no messages" + (f" on {', '.join(topics)}" if topics else ""))
    known = {t for t, *_ in msgs}
    for t in topics or ():
        if t not in known:
            raise ConfigError(f"{path}: topic {t} is not in the recording")
    return msgs


def _paced(msgs, rate, clock, timing, loop):
    """(topic, CDR) of each recorded message when it is due: the recorded timing scaled by
    1/rate (0: at once), each timing error added to ``timing``; over and over with ``loop``."""
    while True:
        t0_log, t0 = msgs[0][2], clock.now()
        for t, _, log_ns, data in msgs:
            if rate > 0:
                due = t0 + (log_ns - t0_log) / 1e9 / rate
                clock.wait_until(due)
                timing.add(clock.now(), due, clock.last_stall_end)
            yield t, data
        if not loop:
            return


def play(path, domain=None, rate=1.0, topics=None, remaps=None, loop=False, match_wait=10.0,
         stream=sys.stderr):
    """Republish recorded topics as recorded (raw CDR) with the original timing scaled by
    1/rate (rate 0: as fast as possible). Returns the PlayTiming of the messages."""
    from cow_bag.mcap_io import message_class
    from cow_interfaces import qos

    if rate < 0:
        raise ConfigError("--rate must be >= 0 (0 = as fast as possible)")
    remap = _parse_remaps(remaps)
    msgs = _messages(path, topics)
    timing = PlayTiming()
    with _rclpy_session(domain) as (rclpy, ex, did):
        node = rclpy.create_node(f"cow_bag_play_{os.getpid()}")
        ex.add_node(node)
        pubs = {}
        for t, typ, _, _ in msgs:
            if t not in pubs:
                name = remap.get(t, t)
                prof = qos.profile(t, depth=qos.RECORDER_DEPTH) if topic_spec(t) is not None else \
                    qos.RECORDER_DEPTH
                pubs[t] = qos.publisher(node, message_class(typ), name, prof)
        stream.write(f"playing {len(msgs)} messages of {path} on ROS domain {did}"
                     f"{' at full speed' if rate == 0 else f' at {rate:g}x'}\n")
        stream.flush()
        # let subscribers match: until every topic has one (a recorder, say), or match_wait s
        end = time.monotonic() + match_wait
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.02)
            if all(p.get_subscription_count() > 0 for p in pubs.values()):
                end = min(end, time.monotonic() + MATCH_SETTLE_S)   # the readers match too
        # the player only publishes: between messages it sleeps (no executor wake-ups) and
        # busy-waits the last 2 ms; the garbage collector is held off so no collection pause
        # lands on a message
        import gc

        clock = StallClock()
        gc.collect()
        gc.disable()
        restore = _realtime_thread() if rate > 0 else None
        try:
            for t, data in _paced(msgs, rate, clock, timing, loop):
                tp = time.monotonic()
                pubs[t].publish(data)
                clock.published(tp)
        except KeyboardInterrupt:
            pass
        finally:
            gc.enable()
            if restore is not None:
                restore()
        timing.stalls = clock.stalls
        timing.slow_publishes = clock.slow_publishes
        # every subscriber has every message before the player leaves (reliable repair of
        # what a burst overflowed takes a writer heartbeat, 0.1 s with the cowsim profile)
        from rclpy.duration import Duration

        deadline = time.monotonic() + ACK_WAIT_S
        for p in pubs.values():
            left = max(deadline - time.monotonic(), 0.0)
            if not p.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                stream.write(f"warning: not every subscriber acknowledged {p.topic_name} "
                             f"within {ACK_WAIT_S:g} s\n")
        node.destroy_node()
    return timing


def foxglove(domain=None, host="127.0.0.1", port=8765, duration=None, keep=False,
             stream=sys.stderr):
    """Serve a run's /cow topics to Foxglove clients until Ctrl-C, ``duration`` s or (without
    ``keep``) the end of the run. ``keep``: one server for run after run — it waits for a
    run, and when that run ends for the next one (a sweep's, or any later `cow run`), and goes
    on forwarding on the same channels. Returns the number of messages forwarded."""
    from cow_bag.foxglove_bridge import FoxgloveBridge
    from cow_bag.foxglove_server import SUBPROTOCOLS, FoxgloveServer
    from cow_coordinator.launcher import check_stop

    end = None if duration is None else time.monotonic() + duration
    server = FoxgloveServer(host, port)
    stream.write(f"Foxglove WebSocket server on ws://{host}:{server.port} "
                 f"(subprotocols {' and '.join(SUBPROTOCOLS)}; Ctrl-C to stop)\n")
    stream.flush()
    follow = keep and domain is None
    n = 0
    try:
        while end is None or time.monotonic() < end:
            run = None
            if follow:
                run = _wait_for_run(None if end is None else max(end - time.monotonic(), 0.0),
                                    stream)
                if run is None:
                    break
            did = int(run["domain_id"]) if run else _run_domain(domain)
            with _rclpy_session(did, own_sigint=True) as (rclpy, ex, did):
                bridge = FoxgloveBridge(server)
                ex.add_node(bridge)
                _following(run, did, stream)
                looked = time.monotonic()
                try:
                    while rclpy.ok() and (end is None or time.monotonic() < end):
                        ex.spin_once(timeout_sec=0.05)
                        check_stop()
                        if follow and time.monotonic() - looked >= REGISTRY_POLL_S:
                            looked = time.monotonic()
                            if not _registered(run):
                                run = _newest_run()    # the study's next run, if it has begun
                                if run is None or int(run["domain_id"]) != did:
                                    break              # on to the next run's domain
                                _following(run, did, stream)
                except KeyboardInterrupt:
                    end = time.monotonic()
                finally:
                    n += bridge.forwarded
                    bridge.destroy_node()
            if not keep:
                break
    finally:
        server.stop()
    return n


#: how often `cow foxglove --keep` reads the run registry while it forwards (s)
REGISTRY_POLL_S = 0.5


def _newest_run():
    from cow_interfaces.runs import running

    live = running()
    return live[0] if live else None


def _registered(run) -> bool:
    """The run is still in the registry (a study's runs share its pid: the start time tells
    them apart)."""
    from cow_interfaces.runs import running

    return any((r["pid"], r.get("started")) == (run["pid"], run.get("started"))
               for r in running())


def _following(run, did, stream):
    who = f"the run in {run.get('out_dir')} ({run.get('scenario')}) on " if run else ""
    stream.write(f"forwarding the /cow topics of {who}ROS domain {did}\n")
    stream.flush()


def _wait_for_run(timeout, stream):
    """The next registered run (its registry entry; None after ``timeout`` s or Ctrl-C)."""
    from cow_coordinator.launcher import check_stop

    stream.write("waiting for the next cow run …\n")
    stream.flush()
    end = None if timeout is None else time.monotonic() + timeout
    try:
        while end is None or time.monotonic() < end:
            run = _newest_run()
            if run is not None:
                return run
            time.sleep(0.2)
            check_stop()
    except KeyboardInterrupt:
        pass
    return None


def play_foxglove(path, host="127.0.0.1", port=8765, rate=1.0, topics=None, loop=False,
                  wait_s=None, stream=sys.stderr):
    """Serve a recording to Foxglove clients, without ROS: each message logged on its topic's
    channel with the recorded timing scaled by 1/rate (0: as fast as possible), once the first
    client has subscribed (or after ``wait_s`` s without one); with the topology and segment
    flows in it, the network's 3D scene too (cow_bag.foxglove_scene). Returns (messages served,
    PlayTiming)."""
    from cow_bag.foxglove_scene import SceneFeed
    from cow_bag.foxglove_server import SUBPROTOCOLS, FoxgloveServer
    from cow_coordinator.launcher import check_stop, stop_signals

    if rate < 0:
        raise ConfigError("--rate must be >= 0 (0 = as fast as possible)")
    msgs = _messages(path, topics)
    server = FoxgloveServer(host, port)
    timing, served = PlayTiming(), 0
    stop_signals()
    try:
        chans = {t: server.channel(t, typ) for t, typ, _, _ in msgs}
        scene = SceneFeed()
        stream.write(f"serving {len(msgs)} messages of {path} on ws://{host}:{server.port} "
                     f"(subprotocols {' and '.join(SUBPROTOCOLS)}); waiting for a Foxglove "
                     f"client to subscribe …\n")
        stream.flush()
        end = None if wait_s is None else time.monotonic() + wait_s
        while not server.subscribed.event.wait(0.1):
            check_stop()
            if end is not None and time.monotonic() > end:
                break
        time.sleep(MATCH_SETTLE_S)          # the client's other subscriptions follow
        for t, data in _paced(msgs, rate, StallClock(), timing, loop):
            now = time.time_ns()
            chans[t].log(bytes(data), log_time=now)
            scene.on_message(t, bytes(data), now)
            served += 1
            check_stop()
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()
    return served, timing

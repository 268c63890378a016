"""Coordinator node: the ROS 2 transport of the Fig. 2 machine (cow_coordinator.transport).

It publishes each request on /cow/coordinator/command, waits for the target's acknowledgement
on /cow/<node>/status plus the data messages the request announces, and enforces three
watchdogs: the per-request timeout, the heartbeat of every node (a silent node is named within
``heartbeat_s``) and the node's own error reports. Progress goes to /cow/coordinator/status."""
from __future__ import annotations

import time
from collections import defaultdict

from rclpy.node import Node
from std_msgs.msg import Float64MultiArray, String

from cow_coordinator.machine import Phase, RunFailed
from cow_coordinator.transport import DATA_JSON, Store, Transport
from cow_interfaces import arrays, jsonmsg, qos, registry
from cow_interfaces.errors import CowError
from cow_interfaces.registry import Phases
from cow_interfaces.topics import ARRAY_TOPICS, COMMAND, STATUS, node_status_topic


def republish_command(producer, topic, rid):
    """The command that asks ``producer`` to publish its output ``topic`` of request ``rid``
    again (a data message lost on the way)."""
    return jsonmsg.to_msg(COMMAND.name, {"target": producer, "phase": "republish", "inputs": {},
                                         "params": {"topic": topic, "request_id": rid}},
                          10 ** 9 + rid)


class CoordinatorNode(Node, Transport):
    def __init__(self, nodes, heartbeat_s=3.0, startup_s=30.0, log=print, spin=None):
        super().__init__("cow_coordinator")
        self.spin = spin                    # spin(timeout_s): the run's executor step
        self.nodes = list(nodes)            # node names of the run (heart, network, ...)
        self.heartbeat_s = heartbeat_s
        self.startup_s = startup_s
        self.log = log
        self.store = Store()
        self._issued = set()                # request ids this coordinator sent
        self.status = {}                    # node -> last status body
        self.last_seen = {}
        self.pids = {}
        self.timing = defaultdict(float)    # node -> compute seconds
        self.transport_s = 0.0
        self.bad_inputs = []
        self._acks = {}                     # request id -> status body
        self._awaiting = None               # the request id of the round trip under way
        self._cmd_pub = qos.publisher(self, String, COMMAND.name)
        self._status_pub = qos.publisher(self, String, STATUS.name)
        # the run's status again every second, so a monitor that joins while a node is busy
        # for a long while still sees the phase (cow status, Foxglove)
        self._last_status = None
        self.create_timer(1.0, lambda: self._last_status and self.publish_status(
            *self._last_status))
        for n in self.nodes:
            t = node_status_topic(n)
            qos.subscription(self, String, t, lambda m, t=t: self._on_status(t, m))
        for t in ARRAY_TOPICS:
            qos.subscription(self, Float64MultiArray, t, lambda m, t=t: self._on_array(t, m),
                             qos.recorder_profile(t))
        for t in DATA_JSON:
            qos.subscription(self, String, t, lambda m, t=t: self._on_json(t, m),
                             qos.recorder_profile(t))

    # ---- receiving ---------------------------------------------------------------------
    def _on_status(self, topic, msg):
        try:
            body = jsonmsg.from_msg(topic, msg)
        except CowError as exc:
            self.bad_inputs.append(str(exc))
            return
        name = body.get("node")
        if name not in self.nodes or topic != node_status_topic(name):
            return
        self.status[name] = body
        self.last_seen[name] = time.monotonic()
        self.pids[name] = body.get("pid")
        rid = body.get("request_id")
        if body.get("state") in ("done", "error") and rid is not None and (
                body.get("timing_s") is not None or body.get("state") == "error"
                or (body.get("info") or {}).get("phase")):
            self._acks.setdefault(rid, body)
        elif body.get("state") == "error" and body.get("error"):
            self.bad_inputs.append(f"{name}: {body['error']}")
        # a heartbeat repeats the node's last acknowledgement: the one awaited may have been lost
        last = body.get("last_ack")
        if isinstance(last, dict) and last.get("request_id") == self._awaiting:
            self._acks.setdefault(self._awaiting, last)

    def _on_array(self, topic, msg):
        try:
            dec = arrays.from_msg(topic, msg)
        except CowError as exc:
            self.bad_inputs.append(str(exc))
            return
        self.store.put(topic, dec.request_id, dec, dec.request_id in self._issued)

    def _on_json(self, topic, msg):
        try:
            body = jsonmsg.from_msg(topic, msg)
        except CowError as exc:
            self.bad_inputs.append(str(exc))
            return
        rid = body.get("request_id")
        self.store.put(topic, rid, body, rid in self._issued)

    # ---- sending -----------------------------------------------------------------------
    def send(self, request):
        self._cmd_pub.publish(jsonmsg.to_msg(COMMAND.name, request.command(), request.request_id))
        self._issued.add(request.request_id)

    def publish_status(self, machine, progress=None, error=None):
        self._last_status = (machine, progress, error)
        res = machine.results[-1] if machine.results else None
        body = {"phase": machine.phase.value, "condition": res.name if res else None,
                "outer_iteration": res.outer_iterations if res else 0,
                "cam_iterations": res.cam_iterations[-1] if res and res.cam_iterations else 0,
                "J": res.J if res else [], "progress": progress or {}, "error": error,
                "bad_inputs": len(self.bad_inputs)}
        try:
            self._status_pub.publish(jsonmsg.to_msg(STATUS.name, body))
        except CowError:
            pass

    # ---- driving -----------------------------------------------------------------------
    def wait_for_nodes(self, spin, expect_links):
        """STARTUP: every node alive, matched to the command topic and to its producers."""
        deadline = time.monotonic() + self.startup_s
        while time.monotonic() < deadline:
            spin(0.05)
            missing = [n for n in self.nodes if n not in self.status]
            if missing:
                continue
            if any(self.status[n].get("command_matched", 0) < 1 for n in self.nodes):
                continue
            if not all(self._links_ok(n, topics) for n, topics in expect_links.items()):
                continue
            if self.count_subscribers(COMMAND.name) < len(self.nodes):
                continue
            return
        missing = [n for n in self.nodes if n not in self.status]
        if missing:
            raise RunFailed(f"phase startup: node(s) {', '.join(missing)} did not come up "
                            f"within {self.startup_s:g} s", "lost")
        raise RunFailed(f"phase startup: nodes did not discover each other within "
                        f"{self.startup_s:g} s", "lost")

    def _links_ok(self, node, topics):
        st = self.status.get(node, {})
        if node == "recorder":
            rec = (st.get("info") or {}).get("recording", {})
            return all(rec.get(t, 0) >= 1 for t in topics)
        matched = st.get("inputs_matched", {})
        return all(matched.get(t, 0) >= 1 for t in topics)

    def round_trip(self, req, machine):
        return self._round_trip(req, self.spin, machine)

    #: seconds between the coordinator's checks of a request that takes long: is an input the
    #: target waits for lost (ask its producer again), was the command itself lost (send it
    #: again: nodes ignore a request id they already have), is announced data missing?
    NUDGE_S = 1.0

    def _round_trip(self, req, spin, machine):
        self._awaiting = req.request_id
        self.send(req)
        t0 = time.monotonic()
        deadline = t0 + req.timeout_s
        nudged = t0
        while True:
            spin(0.01)
            now = time.monotonic()
            ack = self._acks.pop(req.request_id, None) if req.request_id in self._acks else None
            if ack is not None:
                if ack.get("state") == "error":
                    raise RunFailed(f"phase {machine.phase.value}: {req.target} node failed: "
                                    f"{ack.get('error')}", ack.get("error_kind") or "internal")
                asked = time.monotonic()
                while not all(self.store.has(t, req.request_id) for t in req.expects):
                    spin(0.005)
                    if time.monotonic() - asked > self.NUDGE_S:
                        asked = time.monotonic()           # a data message lost on the way
                        for t in req.expects:
                            if not self.store.has(t, req.request_id):
                                self._republish(req.target, t, req.request_id)
                    if time.monotonic() > deadline:
                        lost = [t for t in req.expects if not self.store.has(t, req.request_id)]
                        raise RunFailed(f"phase {machine.phase.value}: {req.target} node "
                                        f"acknowledged request {req.request_id} but "
                                        f"{', '.join(lost)} never arrived", "lost")
                compute = float(ack.get("timing_s") or 0.0)
                wall = time.monotonic() - t0
                self.timing[req.target] += compute
                self.timing[f"{req.target}.{req.phase}"] += compute
                self.transport_s += max(wall - compute, 0.0)
                return ack.get("info") or {}
            self._check_alive(machine, spin)
            if now > deadline:
                raise RunFailed(f"phase {machine.phase.value}: {req.target} node did not answer "
                                f"'{req.phase}' (request {req.request_id}) within "
                                f"{req.timeout_s:g} s", "lost")
            if now - nudged > self.NUDGE_S:
                nudged = now
                self._nudge(req, t0)

    #: how long the coordinator reads what has already arrived before it names a node whose
    #: heartbeat looks stale: a coordinator descheduled for a while must not blame a node for
    #: heartbeats that wait in its own queue
    DRAIN_S = 0.25

    def _stale(self, now, unseen=False):
        """Nodes whose last heartbeat is older than the heartbeat timeout (``unseen``: also
        those never heard from)."""
        return [n for n in self.nodes
                if now - self.last_seen.get(n, -1e18 if unseen else now) > self.heartbeat_s]

    def _check_alive(self, machine, spin):
        if not self._stale(time.monotonic()):
            return
        end = time.monotonic() + self.DRAIN_S
        while time.monotonic() < end and self._stale(time.monotonic()):
            spin(0.0)
        now = time.monotonic()
        for n in self._stale(now):
            raise RunFailed(f"phase {machine.phase.value}: {n} node stopped responding "
                            f"(no heartbeat for {now - self.last_seen[n]:.1f} s)", "lost")

    def _nudge(self, req, sent):
        """A request unanswered for a while: if the target waits for an input that was lost,
        ask its producer to send it again; if the target's heartbeats since show neither the
        request pending nor running (the command was lost on the way), send the command
        again (a node runs a request id once)."""
        st = self.status.get(req.target) or {}
        waiting = st.get("waiting_for") or {}
        for topic, rid in waiting.items():
            producer = registry.producer(topic)
            if producer in self.nodes:
                self._republish(producer, topic, rid)
        seen = self.last_seen.get(req.target, 0.0)
        if (seen > sent + self.NUDGE_S and req.request_id not in (st.get("pending") or ())
                and st.get("request_id") != req.request_id):
            self.send(req)

    def _republish(self, producer, topic, rid):
        self._cmd_pub.publish(republish_command(producer, topic, rid))

    SHUTDOWN_RID = 10 ** 9 - 1

    def request_shutdown(self, request_id=None):
        """Ask every node to stop (returns at once; shutdown_nodes waits for the answers)."""
        self._cmd_pub.publish(jsonmsg.to_msg(COMMAND.name, {"target": "all", "phase": "shutdown",
                                                            "inputs": {}, "params": {}},
                                             request_id or self.SHUTDOWN_RID))

    def unresponsive(self):
        """Nodes whose last heartbeat is older than the heartbeat timeout (or never came)."""
        return set(self._stale(time.monotonic(), unseen=True))

    def shutdown_nodes(self, spin, timeout_s=5.0, request_id=None, exclude=()):
        """Ask every node to stop; waits for the acknowledgements of all but ``exclude`` (dead
        or hung nodes); returns the names that acknowledged."""
        rid = request_id or self.SHUTDOWN_RID
        self.request_shutdown(rid)
        deadline = time.monotonic() + timeout_s
        done = set()
        waiting = [n for n in self.nodes if n not in set(exclude)]
        while time.monotonic() < deadline and not done >= set(waiting):
            spin(0.02)
            for n in self.nodes:
                st = self.status.get(n, {})
                if st.get("request_id") == rid and st.get("state") == "done":
                    done.add(n)
        return done

    def flush_recorder(self, spin, machine, timeout_s=10.0):
        counts = self.store.counts
        counts[COMMAND.name] = len(self._issued)      # distinct commands (a resend is a copy)
        req = machine._req(Phase.FINALIZE, "recorder", Phases.FLUSH,
                           params={"counts": counts, "timeout_s": timeout_s})[0]
        req.timeout_s = timeout_s + 5.0
        return self._round_trip(req, spin, machine)

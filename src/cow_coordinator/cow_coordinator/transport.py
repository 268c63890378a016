"""How the Fig. 2 machine reaches the nodes: a transport.

The machine (:mod:`cow_coordinator.machine`) issues one request at a time and moves on with the
acknowledgement's ``info``; the data a request produced is in the transport's :class:`Store`.
Two transports implement :class:`Transport`:

* ROS 2 topics — :class:`cow_coordinator.node.CoordinatorNode`: the nodes run in their own
  processes (or all in one, or on other hosts), commands and data go over /cow topics;
* in-process calls — :class:`InProcessTransport`: the same adapters called directly, their
  inputs and outputs built by the same encoders the ROS 2 messages use, so the numbers are the
  same bit for bit. No processes, no DDS, no recording; a request cannot time out (it is a
  call), and a failing adapter fails the run with the same one-line message.
"""
from __future__ import annotations

import os
import time
from collections import OrderedDict, defaultdict

from cow_coordinator.machine import RunFailed
from cow_interfaces import arrays, jsonmsg
from cow_interfaces.adapter import failure_text
from cow_interfaces.errors import failure_kind
from cow_interfaces.registry import MODEL_NODES, spec
from cow_interfaces.topics import ARRAY_TOPICS, COMMAND, HEART_METRICS, PATHS, TOPOLOGY, \
    node_status_topic

#: the JSON data topics the coordinator keeps (besides every array topic)
DATA_JSON = (TOPOLOGY.name, PATHS.name, HEART_METRICS.name)


class Store:
    """Decoded data messages by (topic, request id), as received by the coordinator.

    Bounded, so a long run does not grow: per topic the last ``limit`` messages are kept, plus
    those of the request ids the machine pins (the final state of each finished condition)."""

    @property
    def counts(self):
        """Topic → number of the run's own messages received (distinct request ids)."""
        return {t: len(rids) for t, rids in self._own.items()}

    def __init__(self, limit=32):
        self._d = defaultdict(OrderedDict)
        # per topic, the run's own messages: one per request id the coordinator issued (the
        # recorder must hold at least these; a foreign publisher's are not the run's, and its
        # writer's history need not keep them for the recorder)
        self._own = defaultdict(set)
        self.limit = limit
        self.pinned = set()

    def put(self, topic, rid, value, own=True):
        d = self._d[topic]
        d[rid] = value
        if own:
            self._own[topic].add(rid)
        if len(d) > self.limit:
            for old in list(d):
                if len(d) <= self.limit:
                    break
                if old not in self.pinned and old != rid:
                    del d[old]

    def pin(self, *rids):
        self.pinned.update(r for r in rids if r is not None)

    def get(self, topic, rid):
        return self._d[topic].get(rid)

    def has(self, topic, rid):
        return rid in self._d[topic]


class Transport:
    """What the machine needs of the nodes. Attributes: ``store`` (the data of the run),
    ``timing`` (node and node.phase → compute seconds), ``transport_s`` (wall time of the
    requests beyond the nodes' compute), ``pids`` (node → process id), ``bad_inputs``
    (messages rejected on the way, for the summary's warnings)."""

    def round_trip(self, request, machine) -> dict:
        """Send ``request``, wait for its acknowledgement and the data it announces (in
        ``store``); returns the acknowledgement's info. Raises RunFailed."""
        raise NotImplementedError

    def publish_status(self, machine, progress=None, error=None):
        """Tell monitors where the run is (no-op without monitors)."""


class InProcessTransport(Transport):
    """The nodes' adapters in this process, called in the machine's order."""

    BUS_LIMIT = 64      # messages kept per topic for later requests (as a node's input cache)

    def __init__(self, nodes=MODEL_NODES):
        self.adapters = {n: spec(n).adapter_class()() for n in nodes}
        self.store = Store()
        self.timing = defaultdict(float)
        self.transport_s = 0.0
        self.pids = {n: os.getpid() for n in nodes}
        self.bad_inputs = []
        self._bus = defaultdict(OrderedDict)       # topic → request id → message

    def _deliver(self, topic, rid, message):
        bus = self._bus[topic]
        bus[rid] = message
        while len(bus) > self.BUS_LIMIT:
            bus.popitem(last=False)
        if topic in ARRAY_TOPICS or topic in DATA_JSON:
            self.store.put(topic, rid, self._read(topic, rid))

    def _read(self, topic, rid):
        """The message as a subscriber decodes it: array values are shared read-only, a JSON
        payload is parsed afresh for each reader (as each ROS subscriber parses its own)."""
        m = self._bus[topic].get(rid)
        if m is None or topic in ARRAY_TOPICS:
            return m
        return jsonmsg.loads(topic, m)

    @staticmethod
    def _encode(out, rid, iteration):
        if out.topic in ARRAY_TOPICS:
            msg = arrays.encode(out.topic, out.value, rid, iteration, out.period)
            msg.values.flags.writeable = False
            return msg
        return jsonmsg.dumps(out.topic, out.value, rid)

    def round_trip(self, req, machine):
        t0 = time.perf_counter()
        where = f"phase {machine.phase.value}: {req.target} node"
        adapter = self.adapters.get(req.target)
        if adapter is None:
            raise RunFailed(f"{where} is not part of this in-process run")
        # the command as a node decodes it from /cow/coordinator/command
        cmd = jsonmsg.loads(COMMAND.name, jsonmsg.dumps(COMMAND.name, req.command(),
                                                        req.request_id))
        inputs = {}
        for topic, rid in (cmd.get("inputs") or {}).items():
            if rid is None:
                continue
            if rid not in self._bus.get(topic, {}):
                raise RunFailed(f"{where}: input {topic} of request {rid} was never produced")
            inputs[topic] = self._read(topic, rid)
        c0 = time.perf_counter()
        try:
            for topic, msg in inputs.items():
                adapter.validate_input(topic, msg)
            reply = adapter.handle(cmd["phase"], cmd.get("params") or {}, inputs)
            messages = [(o.topic, self._encode(o, req.request_id, cmd.get("iteration", "")))
                        for o in reply.outputs]
            status = node_status_topic(req.target)
            ack = jsonmsg.loads(status, jsonmsg.dumps(status, {
                "node": req.target, "state": "done",
                "info": {"phase": cmd["phase"], **reply.info}}, req.request_id))
        except Exception as exc:  # noqa: BLE001 — the node's one-line error, as over ROS
            raise RunFailed(f"{where} failed: {failure_text(req.target, req.phase, exc)}",
                            failure_kind(exc)) from None
        compute = time.perf_counter() - c0
        for topic, msg in messages:
            self._deliver(topic, req.request_id, msg)
        self.timing[req.target] += compute
        self.timing[f"{req.target}.{req.phase}"] += compute
        self.transport_s += max(time.perf_counter() - t0 - compute, 0.0)
        return ack["info"]

    def close(self):
        for a in self.adapters.values():
            a.close()

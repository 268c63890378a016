"""Common behaviour of every cowsim node (docs/topics.md, "Node protocol").

A node
* publishes a heartbeat on ``/cow/<node>/status`` every ``heartbeat_s`` (state, pid, matched
  publishers of its inputs, the inputs it waits for) and an acknowledgement after each command;
* runs the command addressed to it on ``/cow/coordinator/command`` once every input the command
  names (topic → request id) has arrived, and publishes its outputs stamped with the command's
  request id;
* checks every message it receives against the contract; a bad message is logged, reported as an
  error status naming the topic and the problem, and dropped — the node keeps serving;
* keeps its last output per topic, so the coordinator can ask for it again ("republish").

The model work lives in plain classes. A model node is :class:`AdapterNode`, the generic shell
over the node's adapter (cow_interfaces.adapter), configured from the registry
(cow_interfaces.registry): its inputs and outputs, and the adapter that answers its commands.
"""
from __future__ import annotations

import os
import sys
import threading
import time
import traceback
from collections import OrderedDict

import numpy as np
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray, String

from cow_interfaces import arrays, jsonmsg, qos
from cow_interfaces.adapter import failure_text
from cow_interfaces.errors import ContractError, CowError, failure_kind
from cow_interfaces.topics import ARRAY_TOPICS, COMMAND, node_status_topic

HEARTBEAT_S = 0.25
CACHE_PER_TOPIC = 64


DEFERRED = object()   # a handler's return value: the acknowledgement comes later (finish())


class CowNode(Node):
    #: input topics → (message class); filled by subclasses
    inputs: tuple = ()
    #: output topics
    outputs: tuple = ()

    def __init__(self, name: str, heartbeat_s: float = HEARTBEAT_S):
        super().__init__(f"cow_{name}")
        self.cow_name = name
        self.state = "ready"
        self.error = None
        self._error_times = {}            # bad-input error text → last published
        self.last_request = None
        self.seq = 0
        self.shutdown_requested = False
        self._warm_up = None
        self.started = time.time()
        self._pending = OrderedDict()        # request_id -> command
        self._last_ack = None                # the last acknowledgement (heartbeats repeat it)
        self._done = set()
        self._cache = {t: OrderedDict() for t in self.inputs}
        self._last_out = {}
        self._pubs = {}
        self._status_pub = qos.publisher(self, String, node_status_topic(name))
        for topic in self.outputs:
            cls = Float64MultiArray if topic in ARRAY_TOPICS else String
            self._pubs[topic] = qos.publisher(self, cls, topic)
        qos.subscription(self, String, COMMAND.name, self._on_command,
                         matched=self.on_publisher_matched)
        for topic in self.inputs:
            cls = Float64MultiArray if topic in ARRAY_TOPICS else String
            qos.subscription(self, cls, topic, lambda m, t=topic: self._on_input(t, m),
                             matched=self.on_publisher_matched)
        # heartbeats come from their own thread, so a node busy in a long model call (a 1D
        # cycle on a fine grid takes seconds) still shows as alive and "busy"; the compiled
        # kernels release the GIL (numba nogil) for it
        self._status_lock = threading.Lock()
        self._hb_stop = threading.Event()
        self._hb_thread = threading.Thread(target=self._heartbeat_loop, args=(heartbeat_s,),
                                           name=f"{name}-heartbeat", daemon=True)
        self._hb_thread.start()

    # ---- publishing ------------------------------------------------------------------
    def publish_array(self, topic, values, request_id, iteration="", period=None):
        msg = arrays.to_msg(topic, values, request_id, iteration, period)
        self._last_out[topic] = msg
        self._pubs[topic].publish(msg)

    def publish_json(self, topic, payload, request_id):
        msg = jsonmsg.to_msg(topic, payload, request_id)
        self._last_out[topic] = msg
        self._pubs[topic].publish(msg)

    def publish_status(self, state, request_id=None, error=None, info=None, timing=None):
        with self._status_lock:
            self._publish_status(state, request_id, error, info, timing)

    def _publish_status(self, state, request_id, error, info, timing):
        self.seq += 1
        kind = getattr(self, "error_kind", None) if error else None
        body = {"node": self.cow_name, "state": state, "seq": self.seq, "pid": os.getpid(),
                "error": error, "error_kind": kind,
                "info": info if info is not None else self.heartbeat_info(),
                "timing_s": timing,
                "inputs_matched": {t: self.count_publishers(t) for t in self.inputs},
                "command_matched": self.count_publishers(COMMAND.name),
                "waiting_for": self._waiting_for(),
                "pending": list(self._pending),
                "last_ack": self._last_ack,
                "uptime_s": round(time.time() - self.started, 3)}
        if state in ("done", "error") and request_id is not None and (
                timing is not None or state == "error" or (info or {}).get("phase")):
            # an acknowledgement: every heartbeat repeats it until the next one, so a lost
            # acknowledgement is recovered by the coordinator (cow_coordinator.node)
            self._last_ack = {"node": self.cow_name, "state": state, "request_id": request_id,
                              "error": error, "error_kind": kind, "info": info,
                              "timing_s": timing}
        self._status_pub.publish(jsonmsg.to_msg(node_status_topic(self.cow_name), body,
                                                request_id))

    def on_publisher_matched(self, _status):
        """A subscription's matched event: a heartbeat at once, so the coordinator sees a
        node's links when they form rather than at the next heartbeat."""
        self._heartbeat()

    def heartbeat_info(self) -> dict:
        """Extra fields of a heartbeat (subclasses)."""
        return {}

    def warm_up(self):
        """One-time costs of the model (heavy imports, loading compiled kernels), paid on a
        background thread while the node already serves, so they overlap the other nodes'
        start-up and work instead of delaying the run (subclasses; see start_warm_up)."""

    def start_warm_up(self):
        def run():
            try:
                self.warm_up()
            except Exception as exc:  # noqa: BLE001 — the real call reports real errors
                self.get_logger().warning(f"warm-up failed ({type(exc).__name__}: {exc})")

        t = threading.Thread(target=run, name=f"{self.cow_name}-warm-up", daemon=True)
        t.start()
        return t

    def _heartbeat_loop(self, period):
        while not self._hb_stop.wait(period):
            self._heartbeat()

    def _heartbeat(self):
        if self._hb_stop.is_set():
            return
        try:
            self.publish_status(self.state, self.last_request, self.error)
        except Exception:  # noqa: BLE001 — a heartbeat must never end the node
            pass

    #: an error that answers no request (a bad input) is published at most once per this
    #: many seconds per text: a flood of bad messages must not crowd the status topic, whose
    #: keep-last history also carries the node's answers to the coordinator
    REPEAT_ERROR_S = 1.0

    def report_error(self, message, request_id=None, kind="contract"):
        """Log and publish an error (``kind``: cow_interfaces.errors.FAILURE_KINDS; a bad
        message or command is a contract error)."""
        self.error = message
        self.error_kind = kind
        if request_id is None:
            now = time.monotonic()
            if now - self._error_times.get(message, -1e9) < self.REPEAT_ERROR_S:
                return
            self._error_times[message] = now
        self.get_logger().error(message)
        self.publish_status("error", request_id, message)

    # ---- inputs ----------------------------------------------------------------------
    def _on_input(self, topic, msg):
        try:
            if topic in ARRAY_TOPICS:
                decoded = arrays.from_msg(topic, msg)
                rid = decoded.request_id
            else:
                decoded = jsonmsg.from_msg(topic, msg)
                rid = decoded.get("request_id")
            self.validate_input(topic, decoded)
        except CowError as exc:
            self.report_error(str(exc))
            return
        except Exception as exc:  # noqa: BLE001
            self.report_error(f"topic {topic}: unreadable message ({type(exc).__name__}: {exc})")
            return
        cache = self._cache[topic]
        if rid in cache:
            self.get_logger().warning(f"topic {topic}: duplicate request id {rid} ignored")
            return
        cache[rid] = decoded
        while len(cache) > CACHE_PER_TOPIC:
            cache.popitem(last=False)
        self._run_pending()

    def validate_input(self, topic, decoded):
        """Subclasses check shapes against their model (raise ContractError)."""

    def input(self, topic, request_id):
        return self._cache[topic].get(request_id)

    def latest(self, topic):
        cache = self._cache[topic]
        return next(reversed(cache.values())) if cache else None

    def _waiting_for(self):
        out = {}
        for cmd in self._pending.values():
            for topic, rid in (cmd.get("inputs") or {}).items():
                if rid is not None and topic in self._cache and rid not in self._cache[topic]:
                    out[topic] = rid
        return out

    # ---- commands --------------------------------------------------------------------
    def _on_command(self, msg):
        try:
            cmd = jsonmsg.from_msg(COMMAND.name, msg)
        except CowError as exc:
            self.report_error(str(exc))
            return
        target = cmd.get("target")
        if target not in (self.cow_name, "all"):
            return
        rid = cmd.get("request_id")
        if not isinstance(rid, int):
            self.report_error(f"topic {COMMAND.name}: command without request_id")
            return
        if rid in self._done or rid in self._pending:
            return                                      # duplicate delivery
        inputs = cmd.get("inputs") or {}
        if not isinstance(inputs, dict):
            self.report_error(f"topic {COMMAND.name}: 'inputs' must be a mapping", rid)
            return
        for topic in inputs:
            if topic not in self._cache:
                self.report_error(f"topic {COMMAND.name}: command {cmd.get('phase')!r} names "
                                  f"input {topic!r} that node {self.cow_name} does not read", rid)
                return
        if cmd.get("phase") == "republish":
            self._republish(cmd)
            return
        self._pending[rid] = cmd
        self._run_pending()

    def _run_pending(self):
        for rid in list(self._pending):
            cmd = self._pending[rid]
            inputs = cmd.get("inputs") or {}
            if any(r is not None and r not in self._cache[t] for t, r in inputs.items()):
                continue
            del self._pending[rid]
            self._execute(cmd)

    def handler(self, phase):
        """The callable answering ``phase`` (a command → the acknowledgement's info), or
        None."""
        return getattr(self, f"on_{phase}", None) if isinstance(phase, str) else None

    def _execute(self, cmd):
        rid = cmd["request_id"]
        phase = cmd.get("phase")
        handler = self.handler(phase)
        self._done.add(rid)
        self.last_request = rid
        if phase == "shutdown":
            self.state = "stopping"
            self.close()
            self.publish_status("done", rid, info={"phase": phase})
            self.shutdown_requested = True
            return
        if handler is None:
            self.report_error(f"node {self.cow_name}: unknown phase {phase!r}", rid)
            return
        if self._warm_up is None:
            self._warm_up = self.start_warm_up()
        self.state = "busy"
        t0 = time.perf_counter()
        try:
            info = handler(cmd) or {}
        except Exception as exc:  # noqa: BLE001 — report, keep serving
            self.state = "ready"
            if not isinstance(exc, CowError):
                self.get_logger().error(traceback.format_exc())
            self.report_error(failure_text(self.cow_name, phase, exc), rid, failure_kind(exc))
            return
        if info is DEFERRED:
            self._deferred = (rid, phase, t0)
            return
        self.state = "ready"
        self.error = None
        self.publish_status("done", rid, info={"phase": phase, **info},
                            timing=time.perf_counter() - t0)
        if phase == "configure":
            self._revalidate_inputs()

    def _revalidate_inputs(self):
        """Inputs that arrived before the node was configured were checked only against the
        contract (the node did not yet know, e.g., the run's samples or outlets); check them
        again now, report and drop the ones that do not fit — otherwise a bad early message
        would sit in the cache and its later copies be ignored as duplicates."""
        for topic, cache in self._cache.items():
            for rid in list(cache):
                try:
                    self.validate_input(topic, cache[rid])
                except CowError as exc:
                    del cache[rid]
                    self.report_error(str(exc))

    def finish(self, info=None, error=None):
        """Acknowledge the deferred command (see DEFERRED)."""
        rid, phase, t0 = self._deferred
        self._deferred = None
        self.state = "ready"
        if error:
            self.report_error(error, rid)
            return
        self.publish_status("done", rid, info={"phase": phase, **(info or {})},
                            timing=time.perf_counter() - t0)

    def _republish(self, cmd):
        topic = (cmd.get("params") or {}).get("topic")
        msg = self._last_out.get(topic)
        if msg is not None:
            self._pubs[topic].publish(msg)

    # ---- checkpoints (cow run --resume) ------------------------------------------------
    def model_state(self) -> dict:
        """The model state that changes from one outer iteration to the next (subclasses)."""
        return {}

    def restore_model_state(self, state: dict):
        """Put back what :meth:`model_state` returned (subclasses)."""

    def _checkpoint_path(self, cmd):
        """Checkpoints go only to <run dir>/checkpoint/<node>-<tag>.npz, the run directory
        being the one the launcher gave this process (COWSIM_RUN_DIR): a command cannot make
        a node write anywhere else."""
        run_dir = os.environ.get("COWSIM_RUN_DIR")
        if not run_dir:
            raise ContractError(f"node {self.cow_name}: no run directory to checkpoint to "
                                f"(started without COWSIM_RUN_DIR)")
        tag = str(params_of(cmd).get("tag", ""))
        if not tag.isalnum():
            raise ContractError(f"node {self.cow_name}: checkpoint tag must be alphanumeric")
        d = os.path.join(run_dir, "checkpoint")
        os.makedirs(d, exist_ok=True)
        return os.path.join(d, f"{self.cow_name}-{tag}.npz")

    def on_checkpoint(self, cmd):
        """Write the model state and the array inputs the command names (those the next
        iteration will read from this node's cache)."""
        from cow_interfaces import checkpoint

        cache = {}
        for topic, rid in (cmd.get("inputs") or {}).items():
            m = self._cache[topic].get(rid)
            if m is not None and topic in ARRAY_TOPICS:
                cache[topic] = {"values": m.values, "request_id": m.request_id,
                                "iteration": m.iteration, "period": m.period,
                                "labels": list(m.labels)}
        path = checkpoint.save(self._checkpoint_path(cmd), {"node": self.cow_name,
                                                            "model": self.model_state(),
                                                            "cache": cache})
        return {"path": path}

    def on_restore(self, cmd):
        from cow_interfaces import checkpoint

        state = checkpoint.load(self._checkpoint_path(cmd))
        if state.get("node") != self.cow_name:
            raise ContractError(f"node {self.cow_name}: checkpoint is of node {state.get('node')}")
        self.restore_model_state(state["model"])
        for topic, m in state["cache"].items():
            self._cache[topic][int(m["request_id"])] = arrays.ArrayMessage(
                topic, np.asarray(m["values"]), int(m["request_id"]), m["iteration"],
                m["period"], tuple(m["labels"]))
        return {"restored": True}

    def close(self):
        """Release resources once (commanded shutdown, signal or error exit)."""
        if not getattr(self, "_closed", False):
            self._closed = True
            self._hb_stop.set()
            self._hb_thread.join(timeout=2.0)
            self.on_shutdown()

    def destroy_node(self):
        self._hb_stop.set()
        self._hb_thread.join(timeout=2.0)
        return super().destroy_node()

    def on_shutdown(self):
        """Subclasses release resources here (called once, by :meth:`close`)."""


class AdapterNode(CowNode):
    """The ROS 2 node of a model node: subscribes to the inputs and publishes the outputs the
    registry names, and answers every command with the node's adapter — inputs decoded from
    their topics in, outputs published stamped with the command's request id and iteration."""

    def __init__(self, spec, heartbeat_s: float = HEARTBEAT_S):
        self.spec = spec
        self.inputs, self.outputs = tuple(spec.inputs), tuple(spec.outputs)
        self.adapter = spec.adapter_class()()
        super().__init__(spec.name, heartbeat_s)

    def handler(self, phase):
        if phase in ("checkpoint", "restore"):
            return super().handler(phase)
        return self._run_adapter if isinstance(phase, str) else None

    def _run_adapter(self, cmd):
        inputs = {t: self.input(t, r) for t, r in (cmd.get("inputs") or {}).items()
                  if r is not None}
        reply = self.adapter.handle(cmd.get("phase"), params_of(cmd), inputs)
        rid, it = cmd["request_id"], cmd.get("iteration", "")
        for out in reply.outputs:
            if out.topic in ARRAY_TOPICS:
                self.publish_array(out.topic, out.value, rid, it, out.period)
            else:
                self.publish_json(out.topic, out.value, rid)
        return reply.info

    def validate_input(self, topic, decoded):
        self.adapter.validate_input(topic, decoded)

    def warm_up(self):
        self.adapter.warm_up()

    def model_state(self):
        return self.adapter.state()

    def restore_model_state(self, state):
        self.adapter.restore(state)

    def on_shutdown(self):
        self.adapter.close()


def node_main(name: str, args=None):
    """Process entry point of the model node ``name`` (``ros2 run cow_<pkg> <name>``)."""
    from cow_interfaces.registry import spec

    return spin_node(lambda: AdapterNode(spec(name)), args)


def params_of(cmd: dict) -> dict:
    p = cmd.get("params") or {}
    if not isinstance(p, dict):
        raise ContractError(f"topic {COMMAND.name}: 'params' must be a mapping")
    return p


def spin_node(node_factory, args=None):
    """Process entry point: init, spin until shutdown is commanded or SIGTERM/SIGINT, clean up,
    and end the process.

    Exits 0 after a commanded shutdown, 1 otherwise. The exit skips the interpreter's
    finalisation (``os._exit`` after flushing stdout/stderr): the node has closed its files and
    its ROS participant, and tearing down numpy, scipy, numba and cvxpy module by module costs
    0.2–0.5 s of CPU per node — time the coordinator, writing the run's outputs on the same two
    cores, would otherwise wait for."""
    import faulthandler

    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    faulthandler.enable()        # a native crash leaves the Python stacks in the node's log
    rclpy.init(args=args)
    node = node_factory()
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    code = 1
    parent = int(os.environ.get("COWSIM_PARENT_PID", "0") or 0)
    try:
        while rclpy.ok() and not node.shutdown_requested:
            ex.spin_once(timeout_sec=0.1)
            if parent and os.getppid() != parent:
                node.get_logger().error("launcher process is gone; exiting")
                break
        code = 0 if node.shutdown_requested else 1
        if node.shutdown_requested:
            # let the final acknowledgement leave before the participant goes away
            end = time.time() + 0.2
            while time.time() < end and rclpy.ok():
                ex.spin_once(timeout_sec=0.02)
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 1
    finally:
        try:
            node.close()
        except Exception:  # noqa: BLE001
            pass
        ex.remove_node(node)
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


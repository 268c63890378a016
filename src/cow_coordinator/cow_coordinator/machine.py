"""The coupling loop of the paper's Fig. 2 as an explicit state machine (pure, no rclpy).

    CONFIGURE ─► HEART ─► CAM_INIT ─► NETWORK_MEAN ─► CAM_UPDATE ─┐  (Eq 5–6, until
                   ▲                       ▲                      │   max|ΔP_out| < ε)
                   │                       └──────── not converged┘
                   │                                              │ converged
                   │                                       NETWORK_CYCLE (Eq 2, 7)
                   │                                              │
                   │                                    ONED (Eq 8–10; if enabled)
                   │      not converged                           │
                   └───────────────────────────────────── CHECK (J_n < ε, heart periodic)
                                                                  │ converged
                            next condition (baseline first, when CAM set-points are needed)
                                                                  │
                                                  INVERSION (Eq 13–16) ─► FINALIZE ─► DONE

Each state issues one request to one node and moves on when that node acknowledges it. The
machine never talks to ROS: :meth:`RunMachine.drive` hands each request to a transport
(cow_coordinator.transport) — ROS 2 topics (:class:`cow_coordinator.node.CoordinatorNode`,
which also enforces timeouts and heartbeats) or in-process calls — and feeds the
acknowledgement back through :meth:`RunMachine.on_done`; the data a request produced is read
from the transport's store.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from cow_interfaces import registry
from cow_interfaces import topics as T
from cow_interfaces.registry import Phases as NP


class Phase(enum.Enum):
    STARTUP = "startup"
    CONFIGURE = "configure"
    HEART = "heart"
    CAM_INIT = "cam_init"
    NETWORK_MEAN = "network_mean"
    CAM_UPDATE = "cam_update"
    NETWORK_CYCLE = "network_cycle"
    ONED = "oned"
    CHECK = "check"
    CHECKPOINT = "checkpoint"
    RESTORE = "restore"
    INVERSION = "inversion"
    FINALIZE = "finalize"
    DONE = "done"
    FAILED = "failed"


@dataclass
class Request:
    request_id: int
    target: str
    phase: str
    inputs: dict = field(default_factory=dict)
    params: dict = field(default_factory=dict)
    iteration: str = ""
    expects: tuple = ()          # data topics the acknowledgement announces (same request id)
    timeout_s: float = 300.0

    def command(self) -> dict:
        return {"target": self.target, "phase": self.phase, "inputs": self.inputs,
                "params": self.params, "iteration": self.iteration}


@dataclass
class Condition:
    """One pass of the loop: the baseline (to get CAM set-points) or the scenario itself."""

    name: str                    # "baseline" | "scenario"
    network: dict                # network node configure params
    heart: dict
    cam: dict                    # cam configure params except set-points
    setpoint_mode: bool          # CAM at fixed beds; the final outlet flows become Q_0
    oned: bool
    cam_compliance: bool         # the network reads /cow/cam/outlet_compliance


@dataclass
class Plan:
    """What the machine runs, derived from a scenario (cow_coordinator.plan.build_plan): its
    conditions, the inversion's configure parameters (None: no inversion) and the loop's limits
    and tolerances — no defaults of its own (the scenario's options hold them)."""

    conditions: list
    inversion: dict | None
    max_outer: int
    heart_tolerance: float
    oned_tolerance: float
    closed_loop: bool
    cam_max_iterations: int
    phase_timeout_s: float
    setpoints: np.ndarray | None = None      # given (from an earlier baseline run)
    checkpoints: bool = False                # checkpoint the stateful nodes every iteration


@dataclass
class ConditionResult:
    name: str
    topology_rid: int | None = None
    cycle_rid: int | None = None
    mean_rid: int | None = None
    cam_rid: int | None = None
    heart_rid: int | None = None
    oned_rid: int | None = None
    outer_iterations: int = 0
    J: list = field(default_factory=list)
    cam_iterations: list = field(default_factory=list)
    cam_residuals: list = field(default_factory=list)
    heart_changes: list = field(default_factory=list)
    converged: bool = False
    setpoints: np.ndarray | None = None


class RunFailed(Exception):
    """A run that cannot go on; ``kind``: why (cow_interfaces.errors.FAILURE_KINDS)."""

    def __init__(self, message, kind="numerical"):
        super().__init__(message)
        self.kind = kind


class RunMachine:
    def __init__(self, plan: Plan, store):
        """``store.get(topic, request_id)`` returns the decoded data message (or None)."""
        self.plan = plan
        self.store = store
        self.phase = Phase.STARTUP
        self.next_id = 1                # request ids: 1, 2, 3, ...
        self.ci = 0                     # condition index
        self.results = []
        self.error = None
        self.error_kind = None
        self.setpoints = plan.setpoints
        self.inversion_rid = None
        self.history = []               # (phase, request id) for the status topic
        self.checkpoint_due = None      # tag of a finished node checkpoint to complete

    # ---- helpers -----------------------------------------------------------------------
    @property
    def condition(self) -> Condition:
        return self.plan.conditions[self.ci]

    @property
    def result(self) -> ConditionResult:
        return self.results[-1]

    def _req(self, phase, target, step, inputs=None, params=None, expects=(), iteration=""):
        spec = registry.spec(target)
        if step not in spec.phases and not (spec.stateful and step in (NP.CHECKPOINT,
                                                                        NP.RESTORE)):
            raise RunFailed(f"phase {phase.value}: node {target} answers no {step!r} "
                            f"(cow_interfaces.registry)", "internal")
        self.phase = phase
        r = Request(self._take_id(), target, step, inputs or {}, params or {}, iteration,
                    tuple(expects), self.plan.phase_timeout_s)
        self.pending = r
        self.history.append((phase.value, r.request_id))
        return [r]

    def _take_id(self):
        rid = self.next_id
        self.next_id += 1
        return rid

    def _it(self):
        res = self.result
        k = res.cam_iterations[-1] if res.cam_iterations else 0
        return f"{self.condition.name}:{res.outer_iterations}.{k}"

    # ---- transitions -------------------------------------------------------------------
    def start(self):
        return self._configure()

    def _configure(self):
        """CONFIGURE: heart, network (→ topology), cam (needs the topology), inversion."""
        self.results.append(ConditionResult(self.condition.name))
        return self._next_config(self._config_queue_for_condition())

    def _config_queue_for_condition(self):
        """(target, params, expected topics, needed inputs) for the current condition, in the
        registry's configure order (heart, network → topology, cam ← topology, …); a node
        that runs once (the inversion) is configured for the last condition only, one that
        does not run not at all."""
        cond = self.condition
        params = {"heart": cond.heart, "network": cond.network, "cam": cond.cam,
                  "inversion": self.plan.inversion}
        last = self.ci == len(self.plan.conditions) - 1
        queue = []
        for name in registry.MODEL_NODES:
            spec = registry.spec(name)
            if params[name] is None:
                continue                      # not part of this run (the inversion off)
            if spec.final and not last:
                continue
            queue.append((name, params[name], spec.configure_outputs, spec.configure_inputs))
        return queue

    def _next_config(self, queue=None):
        if queue is not None:
            self._config_queue = queue
        target, params, expects, needs = self._config_queue.pop(0)
        inputs = {t: self.result.topology_rid for t in needs}
        if target == "cam":
            cond = self.condition
            params = dict(cond.cam)
            sp = None if cond.setpoint_mode else self.setpoints
            params["setpoints"] = None if sp is None else [float(v) for v in sp]
            expects = (T.CAM_SETPOINT.name,) if sp is not None else ()
        return self._req(Phase.CONFIGURE, target, NP.CONFIGURE, inputs, params, expects)

    def _heart(self):
        res = self.result
        res.outer_iterations += 1
        inputs = {}
        if self.plan.closed_loop and res.cycle_rid is not None:
            inputs = {T.CEREBRAL_INFLOW.name: res.cycle_rid}
        return self._req(Phase.HEART, "heart", NP.CYCLE, inputs,
                         expects=(T.AORTIC_PRESSURE.name,),
                         iteration=f"{self.condition.name}:{res.outer_iterations}")

    def _cam_outputs(self):
        bed = (T.OUTLET_PRESSURE.name, T.OUTLET_BED.name)
        return bed + (T.OUTLET_COMPLIANCE.name,) if self.condition.cam_compliance else bed

    def _cam_init(self):
        self.result.cam_iterations.append(0)
        return self._req(Phase.CAM_INIT, "cam", NP.INIT, {}, expects=self._cam_outputs(),
                         iteration=self._it())

    def _bc_inputs(self):
        res = self.result
        return {T.AORTIC_PRESSURE.name: res.heart_rid, **{t: res.cam_rid
                                                          for t in self._cam_outputs()}}

    def _network_mean(self):
        return self._req(Phase.NETWORK_MEAN, "network", NP.SOLVE_MEAN, self._bc_inputs(),
                         expects=(T.OUTLET_STATE.name,), iteration=self._it())

    def _cam_update(self):
        return self._req(Phase.CAM_UPDATE, "cam", NP.UPDATE,
                         {T.OUTLET_STATE.name: self.result.mean_rid},
                         expects=self._cam_outputs(), iteration=self._it())

    def _network_cycle(self):
        return self._req(Phase.NETWORK_CYCLE, "network", NP.SOLVE_CYCLE, self._bc_inputs(),
                         expects=(T.SEGMENT_FLOW.name, T.NODE_PRESSURE.name,
                                  T.CEREBRAL_INFLOW.name, T.SEGMENT_RESISTANCE.name),
                         iteration=self._it())

    def _oned(self):
        res = self.result
        return self._req(Phase.ONED, "network", NP.SOLVE_1D, {},
                         {"n": res.outer_iterations, "cam_iterations": res.cam_iterations[-1],
                          "cam_residual": res.cam_residuals[-1] if res.cam_residuals else 0.0},
                         expects=(T.CONVERGENCE.name, T.ONED_WAVEFORMS.name),
                         iteration=self._it())

    def _check(self):
        """CHECK: quasi-steady (J_n < ε, Eq 10) and periodic heart–brain exchange."""
        self.phase = Phase.CHECK
        res, cond, plan = self.result, self.condition, self.plan
        ok_1d = (not cond.oned) or (bool(res.J) and res.J[-1] < plan.oned_tolerance)
        ok_heart = True
        if plan.closed_loop:
            ok_heart = bool(res.heart_changes) and res.heart_changes[-1] < plan.heart_tolerance
        if ok_1d and ok_heart:
            res.converged = True
            return self._condition_done()
        if res.outer_iterations >= plan.max_outer:
            res.converged = False
            return self._condition_done()
        if plan.checkpoints:
            return self._checkpoint()
        return self._heart()

    # ---- checkpoints (cow run --resume) ---------------------------------------------------
    def _checkpoint(self, queue=None):
        """CHECKPOINT: the stateful nodes write their state (tag = the iteration), then the
        coordinator saves its own (``checkpoint_due``) and the next outer iteration starts."""
        res = self.result
        if queue is None:
            queue = list(registry.STATEFUL)   # CAM restarts Eq 6 from its set-points anyway
        self._ckpt_queue = queue
        target = queue.pop(0)
        inputs = {}
        if target == "heart" and self.plan.closed_loop and res.cycle_rid is not None:
            inputs = {T.CEREBRAL_INFLOW.name: res.cycle_rid}
        return self._req(Phase.CHECKPOINT, target, NP.CHECKPOINT, inputs,
                         {"tag": self.checkpoint_tag()})

    def checkpoint_tag(self):
        return f"c{self.ci}i{self.result.outer_iterations}"

    def state(self) -> dict:
        """The machine between two outer iterations (a checkpoint)."""
        def res_state(r):
            d = {k: getattr(r, k) for k in ConditionResult.__dataclass_fields__}
            d["setpoints"] = None if r.setpoints is None else np.asarray(r.setpoints)
            return d
        return {"ci": self.ci, "next_id": self.next_id, "results":
                [res_state(r) for r in self.results],
                "setpoints": None if self.setpoints is None else np.asarray(self.setpoints),
                "history": [list(h) for h in self.history], "tag": self.checkpoint_tag()}

    def restore(self, state: dict):
        self.ci = int(state["ci"])
        self.next_id = int(state["next_id"])
        self.results = []
        for d in state["results"]:
            r = ConditionResult(d["name"])
            for k in ConditionResult.__dataclass_fields__:
                setattr(r, k, d.get(k, getattr(r, k)))   # a field newer than the file
            self.results.append(r)
        self.setpoints = state["setpoints"]
        self.history = [tuple(h) for h in state["history"]]
        self._restore_tag = state["tag"]

    def resume(self):
        """After :meth:`restore`: configure the nodes for the current condition, put the
        stateful nodes' state back, and continue with the next outer iteration."""
        self._resuming = True
        return self._next_config(self._config_queue_for_condition())

    def _restore_next(self, queue=None):
        if queue is None:
            queue = list(registry.STATEFUL)
        self._restore_queue = queue
        return self._req(Phase.RESTORE, queue.pop(0), NP.RESTORE, {},
                         {"tag": self._restore_tag})

    def _condition_done(self):
        res, cond = self.result, self.condition
        self.store.pin(res.topology_rid, res.cycle_rid, res.mean_rid, res.heart_rid, res.cam_rid,
                       res.oned_rid)
        if cond.setpoint_mode:
            state = self.store.get(T.OUTLET_STATE.name, res.mean_rid)
            res.setpoints = state.values[:, 0].copy()
            if self.setpoints is None:
                self.setpoints = res.setpoints
        if self.ci + 1 < len(self.plan.conditions):
            self.ci += 1
            return self._configure()
        if self.plan.inversion is not None:
            res = self.result
            expects = (T.PATH_FLOW.name, T.ATTRIBUTION.name, T.PATHS.name)
            if self.plan.inversion["ensemble"]["members"] > 0:
                expects += (T.ENSEMBLE.name,)
            return self._req(Phase.INVERSION, "inversion", NP.SOLVE,
                             {T.TOPOLOGY.name: res.topology_rid,
                              T.SEGMENT_FLOW.name: res.cycle_rid,
                              T.SEGMENT_RESISTANCE.name: res.cycle_rid}, expects=expects)
        self.phase = Phase.FINALIZE
        return []

    def on_done(self, request: Request, info: dict):
        """Advance after ``request`` was acknowledged (and its announced data arrived)."""
        phase, res = self.phase, self.result
        rid = request.request_id
        if phase is Phase.CONFIGURE:
            if request.target == "network":
                res.topology_rid = rid
            if self._config_queue:
                return self._next_config()
            if getattr(self, "_resuming", False):
                return self._restore_next()
            return self._heart()
        if phase is Phase.RESTORE:
            if self._restore_queue:
                return self._restore_next(self._restore_queue)
            self._resuming = False
            return self._heart()
        if phase is Phase.CHECKPOINT:
            if self._ckpt_queue:
                return self._checkpoint(self._ckpt_queue)
            self.checkpoint_due = self.checkpoint_tag()
            return []                   # the coordinator saves its state, then after_checkpoint

        if phase is Phase.HEART:
            if self.plan.closed_loop and res.heart_rid is not None:
                prev = self.store.get(T.AORTIC_PRESSURE.name, res.heart_rid).values
                new = self.store.get(T.AORTIC_PRESSURE.name, rid).values
                res.heart_changes.append(float(np.max(np.abs(new - prev)) /
                                               max(np.max(np.abs(prev)), 1e-12)))
            res.heart_rid = rid
            return self._cam_init()
        if phase is Phase.CAM_INIT:
            res.cam_rid = rid
            return self._network_mean()
        if phase is Phase.NETWORK_MEAN:
            res.mean_rid = rid
            return self._cam_update()
        if phase is Phase.CAM_UPDATE:
            res.cam_rid = rid
            res.cam_iterations[-1] = int(info.get("k", res.cam_iterations[-1] + 1))
            residual = float(info.get("residual", np.inf))
            if info.get("converged"):
                res.cam_residuals.append(residual)
                return self._network_cycle()
            if res.cam_iterations[-1] >= self.plan.cam_max_iterations:
                raise RunFailed(
                    f"phase cam_update: CAM did not converge in {res.cam_iterations[-1]} "
                    f"iterations (max |dP_outlet| = {residual:.3g} mmHg at outlet "
                    f"{info.get('worst_outlet', '?')})")
            return self._network_mean()
        if phase is Phase.NETWORK_CYCLE:
            res.cycle_rid = rid
            if self.condition.oned:
                return self._oned()
            return self._check()
        if phase is Phase.ONED:
            res.oned_rid = rid
            conv = self.store.get(T.CONVERGENCE.name, rid)
            res.J.append(float(conv.values[1]))
            return self._check()
        if phase is Phase.INVERSION:
            self.inversion_rid = rid
            self.phase = Phase.FINALIZE
            return []
        raise RunFailed(f"unexpected acknowledgement in phase {phase.value}", "internal")

    def drive(self, transport, on_progress=None, save_checkpoint=None, resume=False):
        """Run the machine over ``transport`` to FINALIZE (or FAILED); returns self.

        ``save_checkpoint(machine)`` saves the coordinator's side of a checkpoint once the
        stateful nodes have written theirs; ``resume``: continue a restored machine."""
        try:
            requests = self.resume() if resume else self.start()
            while requests:
                req = requests[0]
                info = transport.round_trip(req, self)
                requests = self.on_done(req, info)
                if not requests and self.checkpoint_due:
                    save_checkpoint(self)
                    requests = self.after_checkpoint()
                transport.publish_status(self)
                if on_progress:
                    on_progress(self)
        except RunFailed as exc:
            self.fail(str(exc), exc.kind)
            transport.publish_status(self, error=str(exc))
        return self

    def after_checkpoint(self):
        """The coordinator has saved its state: the next outer iteration."""
        self.checkpoint_due = None
        return self._heart()

    def fail(self, message: str, kind: str = "numerical"):
        self.phase = Phase.FAILED
        self.error = message
        self.error_kind = kind

    @property
    def finished(self) -> bool:
        return self.phase in (Phase.FINALIZE, Phase.DONE, Phase.FAILED)

    @property
    def scenario_result(self) -> ConditionResult:
        return self.results[-1]

"""`cow run SCENARIO --out DIR`: validate, launch the nodes, drive Fig. 2, write the outputs.

Every exit path — success, a failing node, a timeout, Ctrl-C/SIGTERM — ends the same way: the
recorder is asked to flush and close run.mcap, every node is told to stop (then terminated),
Fast DDS shared memory left by dead processes is removed, and the domain id is released."""
from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass

import numpy as np

from cow_coordinator.machine import RunFailed, RunMachine
from cow_coordinator.outputs import RunRecord, summary, write_outputs
from cow_coordinator.plan import prepare
from cow_interfaces import registry
from cow_interfaces import topics as T
from cow_interfaces.errors import ConfigError, CowError, failure_kind


def expected_links(nodes):
    """Per node of the run, the topics whose publishers must be matched before it starts."""
    return {n: list(registry.spec(n).startup_links) for n in nodes}


def run_nodes(plan):
    """The nodes of a run: every model node (the inversion only if it runs) and the
    recorder (cow_interfaces.registry)."""
    return registry.run_nodes({"inversion": {"enabled": plan.inversion is not None}})


def progress_line(machine, t0) -> str:
    """Where a run is: elapsed time (since ``t0``, time.monotonic), condition, outer and CAM
    iteration, J_n, phase."""
    res = machine.results[-1] if machine.results else None
    if res is None:
        return f"[{time.monotonic() - t0:6.1f} s] {machine.phase.value}"
    j = f" J={res.J[-1]:.3g}" if res.J else ""
    return (f"[{time.monotonic() - t0:6.1f} s] {res.name}: outer {res.outer_iterations}"
            f" · CAM iter {res.cam_iterations[-1] if res.cam_iterations else 0}{j} · "
            f"{machine.phase.value}")


#: the numba kernels of each part of the model: (module, the modules of the compiled functions
#: it calls, when the run needs it)
KERNELS = (("cow_network.oned_kernel", ("cow_network.tube_law",), lambda scen: scen.oned.enabled),
           ("cow_network.network_kernel", ("cow_network.tube_law", "cow_network.oned_kernel"),
            lambda scen: scen.oned.enabled and scen.oned.mode == "network"),
           ("cow_heart.closed_loop", ("cow_heart.elastance",),
            lambda scen: scen.heart.mode == "model"))


def _cache_files(source, suffixes=(".nbi",)):
    import glob

    stem = os.path.splitext(os.path.basename(source))[0]
    return [f for suffix in suffixes for f in
            glob.glob(os.path.join(os.path.dirname(source), "__pycache__", f"{stem}.*{suffix}"))]


def cache_is_stale(source, depends=()):
    """Whether numba's cache of the kernels in ``source`` (index files ``<module>.*.nbi`` in
    the __pycache__ beside it) is missing or older than the source or one of the sources
    ``depends`` of the compiled functions its kernels call: the next import compiles."""
    idx = _cache_files(source)
    newest = max(os.path.getmtime(f) for f in (source, *depends))
    return not idx or max(os.path.getmtime(f) for f in idx) < newest


def drop_cache(source):
    """Delete numba's cache of the kernels in ``source``. numba checks a cached kernel against
    its own file only: after an edit of a function it calls from another file (the tube law,
    the elastance) it would load the old machine code; without a cache it compiles afresh.
    A cache it cannot delete (a read-only install) is left."""
    for f in _cache_files(source, (".nbi", ".nbc")):
        try:
            os.remove(f)
        except OSError:
            pass


def _origin(module):
    import importlib.util

    spec = importlib.util.find_spec(module)
    return spec.origin if spec is not None else None


def stale_kernels(scen=None, drop=False) -> list:
    """The kernel modules of :data:`KERNELS` (those ``scen`` needs; all without one) whose
    numba cache is missing or older than their sources; with ``drop``, their cache is deleted
    (:func:`drop_cache`), so that the next use compiles them afresh."""
    out = []
    for module, depends, needed in KERNELS:
        source = _origin(module)
        if (scen is None or needed(scen)) and source \
                and cache_is_stale(source, [d for d in map(_origin, depends) if d]):
            out.append(module)
            if drop:
                drop_cache(source)
    return out


def compile_notice(scen, stream):
    """One line before a run whose numba kernels are not cached yet (their one-off
    compilation is a silent pause of a minute otherwise); nothing with NUMBA_CACHE_DIR set
    (numba's cache is elsewhere) or when everything is cached. A stale cache is deleted
    (:func:`stale_kernels`) whether or not the line is written: ``stream`` None is a quiet run,
    which must not load the machine code of an older callee either."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    todo = [m.split(".")[-1] for m in stale_kernels(scen, drop=True)]
    if not todo or stream is None:
        return None
    line = (f"cowsim: compiling the numba kernels once ({', '.join(todo)}; under a minute, "
            f"cached for later runs)")
    stream.write(line + "\n")
    stream.flush()
    return line


class Progress:
    """Progress of a run on stderr: a self-updating line on a terminal, otherwise one line per
    outer iteration (so logs stay readable)."""

    def __init__(self, quiet=False, stream=None):
        self.quiet = quiet
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.t0 = time.monotonic()
        self._last = None

    def __call__(self, machine):
        if self.quiet or not machine.results:
            return
        res = machine.results[-1]
        key = (res.name, res.outer_iterations)
        line = progress_line(machine, self.t0)
        if self.tty:
            self.stream.write("\r" + line.ljust(78))
        elif key != self._last:
            self.stream.write(line + "\n")
        self.stream.flush()
        self._last = key

    def done(self):
        if not self.quiet and self.tty:
            self.stream.write("\n")


@dataclass
class Outcome:
    """What a run ended with: exit code (0 converged, 3 not converged, 1 failed, 130
    interrupted), the summary.json dict, the error message, the run's record (tables and
    waveforms) when it got that far, and the kind of failure (input, numerical, …)."""

    code: int
    summary: dict | None
    error: str | None
    record: RunRecord | None = None
    failure: str | None = None      # why it failed: cow_interfaces.errors.FAILURE_KINDS


def run(scenario_name, out_dir, single_process=False, domain=None, discovery="localhost",
        quiet=False, foxglove=None, remote=(), on_error=None, resume=False, on_start=None,
        figures=True):
    """Run a scenario over ROS 2; returns (exit code, summary dict or None, error or None)."""
    o = run_ros(scenario_name, out_dir, single_process, domain, discovery, quiet, foxglove,
                remote, on_error, resume, on_start=on_start, figures=figures)
    return o.code, o.summary, o.error


def _not_converged(plan, rec):
    return (f"run did not converge in {plan.max_outer} outer iterations "
            f"(J = {rec.J[-1] if rec.J else 'n/a'})")


def _done(progress):
    """End a progress display (a plain callable has nothing to end)."""
    if hasattr(progress, "done"):
        progress.done()


def run_inprocess(scenario, out_dir=None, quiet=True, figures=True, on_progress=None,
                  baseline=None) -> Outcome:
    """The run with every node's adapter called in this process (no ROS 2, no recording):
    the same Fig. 2 machine and the same numbers as `cow run`. With ``out_dir`` it writes the
    run directory's files (without run.mcap and logs)."""
    from cow_coordinator.transport import InProcessTransport

    t_start = time.monotonic()
    prepared = prepare(scenario, baseline)
    scen, plan = prepared.scenario, prepared.plan
    source, baseline_flows = prepared.setpoint_source, prepared.baseline_flows
    nodes = [n for n in run_nodes(plan) if n != "recorder"]
    transport = InProcessTransport(nodes)
    progress = on_progress or Progress(quiet)
    if not quiet:
        for note in prepared.notes:
            progress.stream.write(f"cow: note: {note}\n")
    compile_notice(scen, None if quiet else progress.stream)
    try:
        machine = RunMachine(plan, transport.store).drive(transport, progress)
        _done(progress)
        if machine.error:
            return Outcome(1, None, machine.error, failure=machine.error_kind)
        rec = _record(scen, plan, machine, transport, source, baseline_flows, "in-process",
                      None, nodes, time.monotonic() - t_start, {n: "in-process" for n in nodes},
                      prepared.notes)
    except KeyboardInterrupt:
        _done(progress)
        return Outcome(130, None, "interrupted", failure="interrupted")
    except (RunFailed, CowError) as exc:
        _done(progress)
        return Outcome(1, None, str(exc), failure=failure_kind(exc))
    finally:
        transport.close()
    if out_dir is not None:
        out_dir = os.path.abspath(out_dir)
        os.makedirs(out_dir, exist_ok=True)
        for stale in STALE_OUTPUTS:
            p = os.path.join(out_dir, stale)
            if os.path.exists(p):
                os.remove(p)
        summ = write_outputs(rec, out_dir, figures=figures)
    else:
        summ = summary(rec)
    return Outcome(0 if rec.converged else 3, summ, None if rec.converged
                   else _not_converged(plan, rec), rec)


#: files of an earlier run in the same directory that a new run replaces
STALE_OUTPUTS = ("run.mcap", "summary.json", "flows.csv", "paths.csv", "attribution.csv",
                 "resistances.csv", "topology.json", "waveforms.parquet")


def run_ros(scenario_name, out_dir, single_process=False, domain=None, discovery="localhost",
            quiet=False, foxglove=None, remote=(), on_error=None, resume=False,
            on_progress=None, baseline=None, on_start=None, figures=True) -> Outcome:
    """Run a scenario over ROS 2 topics (every node in its own process, or all in this one).

    ``on_error(message)`` is called as soon as the run fails, before the nodes are stopped;
    ``on_start(prepared)`` (cow_coordinator.plan.Prepared) once every input is checked,
    before any node starts.
    ``resume``: continue the interrupted run in ``out_dir`` from its last checkpoint (the
    scenario is the one saved there; ``scenario_name`` is ignored).

    The steps (:class:`RosRun`): check, the run directory, the stop signals, a reserved
    domain, launch, drive, outputs, teardown — the teardown whatever happened before it."""
    from cow_coordinator import checkpoints
    from cow_coordinator.launcher import reserved_domain, restore_signals, stop_signals

    restored = checkpoints.load_latest(out_dir) if resume else None
    prepared = prepare(restored.scenario if restored else scenario_name, baseline)
    run = RosRun(prepared, out_dir, single_process, tuple(remote or ()), domain, discovery,
                 quiet, foxglove, on_error, on_progress, figures, restored)
    run.check()
    if on_start is not None:
        on_start(prepared)
    run.directory()
    previous_handlers = stop_signals()
    try:
        with reserved_domain(domain) as did:
            run.register(did)
            run.fork()
            try:
                run.start_ros()
                run.drive()
                run.outputs()
            except KeyboardInterrupt:
                run.failed(130, "interrupted", "interrupted")
            except (RunFailed, CowError) as exc:
                run.failed(1, str(exc), failure_kind(exc))
            finally:
                run.teardown()
    finally:
        restore_signals(previous_handlers)
    return Outcome(run.code, run.summary, run.error, run.record, run.failure)


class RosRun:
    """The state of one run over ROS 2 between its steps (:func:`run_ros`): every object a
    step makes is an attribute here, None until that step has made it, so the teardown knows
    what there is to stop."""

    def __init__(self, prepared, out_dir, single_process, remote, domain, discovery, quiet,
                 foxglove, on_error, on_progress, figures, restored):
        self.prepared, self.scen, self.plan = prepared, prepared.scenario, prepared.plan
        self.out_dir = os.path.abspath(out_dir)
        self.single_process, self.remote, self.domain = single_process, remote, domain
        self.discovery, self.quiet, self.foxglove = discovery, quiet, foxglove
        self.on_error, self.figures, self.restored = on_error, figures, restored
        self.progress = on_progress or Progress(quiet)
        self.nodes = run_nodes(self.plan)
        self.mcap_path = os.path.join(self.out_dir, "run.mcap")
        self.code, self.error, self.failure, self.summary, self.record = 0, None, None, None, None
        self.did = self.entry = self.launcher = self.executor = self.coord = None
        self.bridge = self.machine = None
        self.local_nodes = []
        self.ros_started = False

    # ---- before any node ---------------------------------------------------------------
    def check(self):
        """The options of the transport itself: remote nodes, their domain, resume."""
        self.plan.checkpoints = not self.remote
        for r in self.remote:
            if r not in self.nodes or r == "recorder":
                raise ConfigError(f"--remote {r}: not a model node of this run "
                                  f"({', '.join(n for n in self.nodes if n != 'recorder')})")
        if self.remote and self.domain is None:
            raise ConfigError("--remote needs an explicit --domain shared with the remote host")
        if self.restored and self.remote:
            raise ConfigError("--resume: runs with --remote nodes keep no checkpoints")

    def directory(self):
        """The run directory: an earlier run's outputs removed (a resumed run's recording
        kept as run.part<k>.mcap, its checkpoints kept)."""
        from cow_coordinator import checkpoints

        os.makedirs(self.out_dir, exist_ok=True)
        if self.restored:
            checkpoints.keep_recording(self.mcap_path)
        else:
            checkpoints.clear(self.out_dir)
        for stale in STALE_OUTPUTS:
            p = os.path.join(self.out_dir, stale)
            if os.path.exists(p):
                os.remove(p)

    def register(self, did):
        """The reserved domain: the run announced (cow_interfaces.runs), DDS joined."""
        from cow_coordinator.launcher import ros_env
        from cow_interfaces import dds
        from cow_interfaces import runs as runs_registry

        self.did, self.t_start = did, time.monotonic()
        self.entry = runs_registry.register(did, self.out_dir, self.scen.name)
        self.env = ros_env(did, self.discovery)
        self.env["COWSIM_RUN_DIR"] = self.out_dir     # where the nodes may write checkpoints
        os.environ["COWSIM_RUN_DIR"] = self.out_dir   # (the nodes of --single-process, too)
        dds.join(did, self.discovery)

    def fork(self):
        """The node processes, forked from this one before rclpy starts here (a child must not
        inherit a ROS context or DDS threads; cow_coordinator.launcher.fork_safe)."""
        from cow_coordinator.launcher import Launcher
        from cow_interfaces import runs as runs_registry

        if self.single_process:
            return
        self.launcher = Launcher(self.env, os.path.join(self.out_dir, "logs"), fork=True)
        try:
            for n in self.nodes:
                if n not in self.remote:
                    self.launcher.start(n, ("--out", self.mcap_path) if n == "recorder"
                                        else ())
        except BaseException:
            self.launcher.stop(grace_s=0.0)
            runs_registry.unregister(self.entry)
            raise

    # ---- the run ---------------------------------------------------------------------------
    def start_ros(self):
        """rclpy, the executor, the nodes of this process (--single-process), the coordinator
        and the Foxglove bridge."""
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        from cow_coordinator.node import CoordinatorNode

        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)    # stop_signals instead
        self.ros_started = True
        self.executor = SingleThreadedExecutor()
        compile_notice(self.scen, None if self.quiet else self.progress.stream)
        if self.single_process:
            self.local_nodes = _local_nodes([n for n in self.nodes if n not in self.remote],
                                            self.mcap_path)
            for n in self.local_nodes:
                self.executor.add_node(n)
        self.coord = CoordinatorNode(list(self.nodes), self.scen.timeouts.heartbeat_s,
                                     self.scen.timeouts.startup_s, spin=self.spin)
        self.executor.add_node(self.coord)
        if self.foxglove is not None:
            self.bridge = registry.load(registry.TOOLS["foxglove"])(port=self.foxglove)
            self.executor.add_node(self.bridge)
            server = self.bridge.server          # where a Foxglove client connects, always
            self.progress.stream.write(f"Foxglove WebSocket server on ws://{server.host}:"
                                       f"{server.port} (Open connection → Foxglove "
                                       f"WebSocket in Foxglove or Lichtblick)\n")
            self.progress.stream.flush()

    def spin(self, t):
        """One turn of the executor; a stop signal or a node process that died ends the
        run."""
        from cow_coordinator.launcher import check_stop

        self.executor.spin_once(timeout_sec=t)
        check_stop()
        if self.launcher is not None:
            dead = self.launcher.dead()
            if dead:
                name, rc = next(iter(dead.items()))
                phase = self.machine.phase.value if self.machine else "startup"
                raise RunFailed(f"phase {phase}: {name} node process exited (code {rc})",
                                "lost")

    def drive(self):
        """Every node up and linked, then the Fig. 2 machine to its end (checkpointing every
        outer iteration, or resuming from one)."""
        from cow_coordinator import checkpoints

        self.coord.wait_for_nodes(self.spin, expected_links(self.nodes))
        self.machine = RunMachine(self.plan, self.coord.store)
        if self.restored is not None:
            self.restored.apply(self.machine, self.coord.store)
        self.machine.drive(self.coord, self.progress, resume=self.restored is not None,
                           save_checkpoint=lambda m: checkpoints.save(
                               self.out_dir, self.scen, m, self.coord.store))
        _done(self.progress)
        if self.machine.error:
            raise RunFailed(self.machine.error, self.machine.error_kind)

    def outputs(self):
        """The record of the run, the recording flushed, the nodes told to stop (they exit
        while the outputs are written), the run directory's files."""
        from cow_coordinator import checkpoints

        prep = self.prepared
        start = ({n: "in-process" for n in self.nodes} if self.single_process else
                 {n: self.launcher.started.get(n, "remote") for n in self.nodes})
        self.record = _record(self.scen, self.plan, self.machine, self.coord,
                              prep.setpoint_source, prep.baseline_flows,
                              "single-process" if self.single_process else "processes",
                              self.did, self.nodes, time.monotonic() - self.t_start, start,
                              prep.notes)
        self.coord.flush_recorder(self.spin, self.machine)
        self.coord.request_shutdown()
        self.summary = write_outputs(self.record, self.out_dir, figures=self.figures)
        checkpoints.clear(self.out_dir)               # finished: nothing left to resume
        if not self.record.converged:
            self.code, self.error = 3, _not_converged(self.plan, self.record)

    def failed(self, code, error, failure):
        _done(self.progress)
        self.code, self.error, self.failure = code, error, failure
        if code == 1 and self.on_error is not None:
            self.on_error(error)

    # ---- whatever happened ---------------------------------------------------------------
    def teardown(self):
        """The recording closed and every node stopped (asked, then terminated), this
        process's ROS objects destroyed, Fast DDS shared memory of dead processes removed,
        the run unregistered."""
        import gc

        import rclpy

        from cow_coordinator.launcher import clean_shared_memory
        from cow_interfaces import runs as runs_registry

        acked, hung = set(), set()
        try:
            if self.coord is not None:
                hung = self.coord.unresponsive()
            if self.executor is not None and (self.launcher is None
                                              or "recorder" not in self.launcher.dead()):
                acked = _shutdown(self.executor, self.coord, self.launcher)
        finally:
            for n in self.local_nodes:
                n.close()
                n.destroy_node()
            if self.bridge is not None:
                self.bridge.close()
            if self.executor is not None:
                self.executor.shutdown()
            if self.coord is not None:
                self.coord.destroy_node()
            if self.ros_started and rclpy.ok():
                rclpy.shutdown()
            gc.collect()
            pids = []
            if self.launcher is not None:
                self.launcher.stop(acked=acked if self.code else None,
                                   hung=hung if self.code else ())
                pids = [p.pid for p in self.launcher.procs.values()]
            clean_shared_memory(pids)
            runs_registry.unregister(self.entry)


def _shutdown(executor, coord, launcher):
    """Ask the nodes to stop; dead and hung ones are not waited for. Returns those that
    acknowledged."""
    if coord is None:
        return set()
    gone = set(launcher.dead()) if launcher is not None else set()
    try:
        return coord.shutdown_nodes(lambda t: executor.spin_once(timeout_sec=t), timeout_s=5.0,
                                    exclude=gone | coord.unresponsive())
    except Exception:  # noqa: BLE001 — best effort; the launcher terminates what is left
        return set()


def _local_nodes(nodes, mcap_path):
    """The run's ROS 2 nodes in this process (--single-process), from the registry."""
    from cow_interfaces.node_base import AdapterNode

    made = []
    for n in nodes:
        sp = registry.spec(n)
        made.append(AdapterNode(sp) if sp.kind == "model" else
                    registry.load(sp.node_class)(mcap_path))
    return made


def _record(scen, plan, machine, transport, source, baseline_flows, mode, did, nodes,
            total_s, node_start, notes=()):
    res = machine.scenario_result
    store = transport.store
    flow = store.get(T.SEGMENT_FLOW.name, res.cycle_rid)
    press = store.get(T.NODE_PRESSURE.name, res.cycle_rid)
    state = store.get(T.OUTLET_STATE.name, res.mean_rid)
    topo = store.get(T.TOPOLOGY.name, res.topology_rid)
    if flow is None or state is None or topo is None:
        raise RunFailed("phase finalize: results of the last cycle are missing", "internal")
    if baseline_flows is None:
        if len(machine.results) > 1:
            b = machine.results[0]
            bflow = store.get(T.SEGMENT_FLOW.name, b.cycle_rid)
            btopo = store.get(T.TOPOLOGY.name, b.topology_rid)
            q = bflow.values.mean(axis=1)
            baseline_flows = {s["id"]: float(q[i]) for i, s in enumerate(btopo["segments"])}
        elif scen.is_baseline_anatomy():
            q = flow.values.mean(axis=1)
            baseline_flows = {s["id"]: float(q[i]) for i, s in enumerate(topo["segments"])}
    setpoints = machine.setpoints
    heart = store.get(T.HEART_METRICS.name, res.heart_rid)
    heart_block = None
    if heart is not None:
        heart_block = {k: v for k, v in heart.items() if k not in ("version", "request_id")}
        if scen.heart.mode == "model":
            heart_block["exchange_changes"] = res.heart_changes
    inversion = None
    if plan.inversion is not None and machine.inversion_rid is not None:
        from cow_coordinator.inversion_results import collect
        inversion = collect(store, machine.inversion_rid, topo)
    tm = transport.timing
    # the network node's 1D work: its solve_1d, and in the coupled network (oned.mode network)
    # its solve_cycle too, which runs the network to a periodic cycle
    oned = {"network.solve_1d"}
    if scen.oned.enabled and scen.oned.mode == "network":
        oned.add("network.solve_cycle")
    timing = {"total": total_s, "heart": tm.get("heart", 0.0),
              "network_0d": sum(v for k, v in tm.items() if k.startswith("network.")
                                and k not in oned),
              "network_1d": sum(tm.get(k, 0.0) for k in oned), "cam": tm.get("cam", 0.0),
              "inversion": tm.get("inversion", 0.0), "transport": transport.transport_s}
    procs = {"coordinator": os.getpid()}
    for n in nodes:
        procs[n] = transport.pids.get(n)
    return RunRecord(
        scenario=scen, topology=topo, segment_flow=flow.values, node_pressure=press.values,
        period=flow.period, outlet_flow=state.values[:, 0], outlet_pressure=state.values[:, 1],
        converged=res.converged, outer_iterations=res.outer_iterations, J=res.J,
        cam_iterations=res.cam_iterations, cam_residuals=res.cam_residuals, setpoints=setpoints,
        setpoint_source=source, heart=heart_block, inversion=inversion, timing=timing,
        processes=procs, baseline_flow=baseline_flows, mode=mode, domain_id=did,
        node_start=node_start, heart_changes=res.heart_changes,
        warnings=list(transport.bad_inputs[:20]), notes=list(notes),
        segment_resistance=_values(store.get(T.SEGMENT_RESISTANCE.name, res.cycle_rid)),
        outlet_bed=_values(store.get(T.OUTLET_BED.name, res.cam_rid)),
        oned_waveforms=_values(store.get(T.ONED_WAVEFORMS.name, res.oned_rid)))


def _values(msg):
    return None if msg is None else np.array(msg.values)

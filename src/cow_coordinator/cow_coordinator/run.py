"""`cow run SCENARIO --out DIR`: validate, launch the nodes, drive Fig. 2, write the outputs.

Every exit path — success, a failing node, a timeout, Ctrl-C/SIGTERM — ends the same way: the
recorder is asked to flush and close run.mcap, every node is told to stop (then terminated),
Fast DDS shared memory left by dead processes is removed, and the domain id is released."""
from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import dataclass

import numpy as np

from cow_coordinator.machine import Condition, Plan, RunFailed, RunMachine
from cow_coordinator.outputs import RunRecord, summary, write_outputs
from cow_coordinator.scenario import Scenario, load_scenario
from cow_interfaces import registry
from cow_interfaces import topics as T
from cow_interfaces.errors import ConfigError, CowError, failure_kind


def network_document(scen, parsed=False):
    """(document, path naming it) of the scenario's network: the default, a file, or a
    document given in memory (the Python API); validated now, before any node starts.
    ``parsed``: also the parsed Network (document, path, network)."""
    from cow_network.build import resolve_network
    from cow_network.loader import parse_network, read_document, self_contained

    if isinstance(scen.network, dict):
        path = f"{scen.path}: network"
        doc = scen.network
    else:
        path = resolve_network(scen.network_path)
        doc = read_document(path)
    net = parse_network(doc, path)
    doc = self_contained(doc, net)
    return (doc, path, net) if parsed else (doc, path)


def scenario_network(scen):
    """The network a run of ``scen`` (a Scenario) builds: its file or document, the variant's
    edits, then the collaterals (cow_network.build.network_from_params)."""
    from cow_network.build import network_from_params

    doc, path = network_document(scen)
    return network_from_params({"network": doc, "network_file": path, "variant": scen.variant,
                                "collaterals": scen.collaterals})


def inflow_kinds(scen) -> dict:
    """Source label → its inflow kind (heart, flow, pressure) in the scenario's network."""
    return network_document(scen, parsed=True)[2].inflow_kinds()


def _validate_edits(scen, base_net):
    from cow_network.model import NetworkModel, parse_stenoses
    from cow_network.variants import apply_variant

    from cow_network.collaterals import add_collaterals, parse_collaterals

    net = apply_variant(base_net, scen.variant, f"{scen.path}: variant")
    where = f"{scen.path}: collaterals"
    net = add_collaterals(net, parse_collaterals(scen.collaterals, where), where)
    NetworkModel(net, parse_stenoses(scen.stenosis, f"{scen.path}: stenosis"))
    from cow_cam.conversions import beds_from_topology
    from cow_network.conversions import outlets
    beds_from_topology(outlets(net), scen.cam.territories, f"{scen.path}: cam")
    if scen.heart.mode == "model":
        from cow_heart.build import build_heart
        build_heart(scen.data["heart"], scen.samples_per_cycle)
    return net


def _baseline_from_run(run_dir: str, where: str):
    path = os.path.join(run_dir, "summary.json")
    try:
        with open(path) as f:
            summ = json.load(f)
        sp = summ["cam_setpoints"]
        q0 = np.array(sp["q0_ml_s"], dtype=float)
        outlets = list(sp["outlets"])
    except (OSError, ValueError, KeyError, TypeError):
        raise ConfigError(f"{where}: cam.baseline: {path} is not a cowsim run summary with "
                          f"set-points") from None
    flows = {}
    try:
        import csv
        with open(os.path.join(run_dir, "flows.csv")) as f:
            for row in csv.DictReader(f):
                flows[row["segment"]] = float(row["mean_flow_ml_s"])
    except (OSError, ValueError, KeyError):
        flows = None
    return q0, outlets, flows


def _baseline_from_result(result, where):
    """Set-points and segment flows of an earlier run held in memory (a cowsim Result)."""
    summ = getattr(result, "summary", None)
    rec = getattr(result, "record", None)
    if not summ or rec is None or not summ["cam_setpoints"]["q0_ml_s"]:
        raise ConfigError(f"{where}: baseline: the given result has no set-points (the run "
                          f"{getattr(result, 'status', '?')})")
    sp = summ["cam_setpoints"]
    return np.array(sp["q0_ml_s"], dtype=float), list(sp["outlets"]), rec.id_flows()


def build_plan(scen, doc, path, net, baseline_result=None):
    data = scen.data                  # the options as the nodes receive them
    samples = scen.samples_per_cycle
    oned = data["oned"]
    common = {"network": doc, "network_file": path, "samples": samples, "oned": oned}
    if scen.collaterals is not None:          # both conditions: the anatomy has them
        common["collaterals"] = data["collaterals"]
    heart = {**data["heart"], "samples": samples}
    cam = {k: v for k, v in data["cam"].items() if k != "baseline"}
    base_cond = Condition("baseline", {**common, "variant": [], "stenosis": [],
                                       "condition": "complete"},
                          heart, {**cam, "enabled": False}, True, oned["enabled"])
    target = Condition("scenario", {**common, "variant": data["variant"],
                                    "stenosis": data["stenosis"],
                                    "condition": scen.condition}, heart, cam, False,
                       oned["enabled"])
    setpoints, baseline_flows, source = None, None, "auto"
    baseline = scen.cam.baseline
    if baseline_result is not None:
        q0, outlets, baseline_flows = _baseline_from_result(baseline_result, scen.path)
        if outlets != [k.node for k in net.sinks]:
            raise ConfigError(f"{scen.path}: baseline: the given result's outlets do not match "
                              f"this network's outlets")
        setpoints, conditions = q0, [target]
        source = f"given: run '{baseline_result.summary['scenario']}'"
    elif scen.is_baseline_anatomy() and baseline == "auto":
        target.setpoint_mode = True
        conditions = [target]
        source = "this run (baseline anatomy: CAM at its set-point)"
    elif baseline == "auto":
        conditions = [base_cond, target]
        source = "baseline condition run first in this run"
    else:
        run_dir = baseline if os.path.isabs(baseline) else os.path.join(
            os.path.dirname(os.path.abspath(scen.path)), baseline)
        if not os.path.isdir(run_dir) and os.path.isdir(baseline):
            run_dir = baseline
        q0, outlets, baseline_flows = _baseline_from_run(run_dir, scen.path)
        mine = [k.node for k in net.sinks]
        if outlets != mine:
            raise ConfigError(f"{scen.path}: cam.baseline: outlets of {run_dir} do not match "
                              f"this network's outlets")
        setpoints, conditions, source = q0, [target], os.path.abspath(run_dir)
    inv = data["inversion"] if scen.inversion.enabled else None
    plan = Plan(conditions=conditions, inversion=inv,
                max_outer=scen.outer.max_iterations,
                heart_tolerance=scen.outer.heart_tolerance,
                oned_tolerance=oned["tolerance"],
                closed_loop=scen.heart.mode == "model",
                cam_max_iterations=scen.cam.max_iterations,
                phase_timeout_s=scen.timeouts.phase_s, setpoints=setpoints)
    return plan, source, baseline_flows


def prepare(scenario, baseline=None):
    """Load (a name or path) and check everything a run needs, raising one-line ConfigErrors.
    ``baseline``: an earlier run's Result whose set-points Q_0 (and segment flows, for the
    direction changes) this run takes instead of ``cam.baseline``."""
    scen = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    doc, path, base_net = network_document(scen, parsed=True)
    try:
        net = _validate_edits(scen, base_net)
        plan, source, baseline_flows = build_plan(scen, doc, path, net, baseline)
    except ConfigError as exc:
        if scen.path in str(exc) or (path and path in str(exc)):
            raise
        raise ConfigError(f"{scen.path}: {exc}") from None     # every error names the file
    return scen, plan, source, baseline_flows


def expected_links(nodes):
    """Per node of the run, the topics whose publishers must be matched before it starts."""
    return {n: list(registry.spec(n).startup_links) for n in nodes}


def run_nodes(plan):
    """The nodes of a run: every model node (the inversion only if it runs) and the
    recorder."""
    return [n for n in registry.RUN_NODES if n != "inversion" or plan.inversion is not None]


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
    (numba's cache is elsewhere) or when everything is cached."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    todo = [m.split(".")[-1] for m in stale_kernels(scen, drop=True)]
    if not todo:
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
    scen, plan, source, baseline_flows = prepare(scenario, baseline)
    nodes = [n for n in run_nodes(plan) if n != "recorder"]
    transport = InProcessTransport(nodes)
    progress = on_progress or Progress(quiet)
    if not quiet:
        compile_notice(scen, progress.stream)
    try:
        machine = RunMachine(plan, transport.store).drive(transport, progress)
        _done(progress)
        if machine.error:
            return Outcome(1, None, machine.error, failure=machine.error_kind)
        rec = _record(scen, plan, machine, transport, source, baseline_flows, "in-process",
                      None, nodes, time.monotonic() - t_start, {n: "in-process" for n in nodes})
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
                 "resistances.csv", "topology.json")


def run_ros(scenario_name, out_dir, single_process=False, domain=None, discovery="localhost",
            quiet=False, foxglove=None, remote=(), on_error=None, resume=False,
            on_progress=None, baseline=None, on_start=None, figures=True) -> Outcome:
    """Run a scenario over ROS 2 topics (every node in its own process, or all in this one).

    ``on_error(message)`` is called as soon as the run fails, before the nodes are stopped;
    ``on_start(scenario)`` once every input is checked, before any node starts.
    ``resume``: continue the interrupted run in ``out_dir`` from its last checkpoint (the
    scenario is the one saved there; ``scenario_name`` is ignored)."""
    from cow_coordinator import checkpoints

    restored = None
    if resume:
        restored = checkpoints.load_latest(out_dir)
        scenario_name = restored.scenario
    scen, plan, source, baseline_flows = prepare(scenario_name, baseline)
    nodes = run_nodes(plan)
    plan.checkpoints = not remote
    remote = tuple(remote or ())
    for r in remote:
        if r not in nodes or r == "recorder":
            raise ConfigError(f"--remote {r}: not a model node of this run "
                              f"({', '.join(n for n in nodes if n != 'recorder')})")
    if remote and domain is None:
        raise ConfigError("--remote needs an explicit --domain shared with the remote host")
    out_dir = os.path.abspath(out_dir)
    os.makedirs(out_dir, exist_ok=True)
    if resume and remote:
        raise ConfigError("--resume: runs with --remote nodes keep no checkpoints")
    mcap_path = os.path.join(out_dir, "run.mcap")
    if on_start is not None:
        on_start(scen)
    if resume:
        checkpoints.keep_recording(mcap_path)        # run.mcap → run.part<k>.mcap
    else:
        checkpoints.clear(out_dir)
    for stale in STALE_OUTPUTS:
        p = os.path.join(out_dir, stale)
        if os.path.exists(p):
            os.remove(p)
    from cow_coordinator.launcher import check_stop, restore_signals, stop_signals

    from cow_coordinator.launcher import Launcher, clean_shared_memory, reserved_domain, ros_env

    previous_handlers = stop_signals()
    try:
        t_start = time.monotonic()
        from cow_interfaces import dds
        from cow_interfaces import runs as runs_registry

        with reserved_domain(domain) as did:
            entry = runs_registry.register(did, out_dir, scen.name)
            env = ros_env(did, discovery)
            env["COWSIM_RUN_DIR"] = out_dir          # where the nodes may write checkpoints
            os.environ["COWSIM_RUN_DIR"] = out_dir   # (the nodes of --single-process, too)
            dds.join(did, discovery)
            launcher = None
            if not single_process:
                # the node processes fork from this one, so they start before rclpy.init here
                # (a child must not inherit a ROS context or DDS threads; launcher.fork_safe)
                launcher = Launcher(env, os.path.join(out_dir, "logs"), fork=True)
                try:
                    for n in nodes:
                        if n not in remote:
                            launcher.start(n, ("--out", mcap_path) if n == "recorder" else ())
                except BaseException:
                    launcher.stop(grace_s=0.0)
                    runs_registry.unregister(entry)
                    raise
            import rclpy
            from rclpy.executors import SingleThreadedExecutor
            from rclpy.signals import SignalHandlerOptions

            from cow_coordinator.node import CoordinatorNode

            rclpy.init(signal_handler_options=SignalHandlerOptions.NO)    # stop_signals instead
            executor = SingleThreadedExecutor()
            local_nodes = []
            code, error, summ, rec, failure = 0, None, None, None, None
            machine = None
            progress = on_progress or Progress(quiet)
            if not quiet:
                compile_notice(scen, progress.stream)
            bridge = None
            try:
                if single_process:
                    local_nodes = _local_nodes([n for n in nodes if n not in remote], mcap_path)
                    for n in local_nodes:
                        executor.add_node(n)

                def spin(t):
                    executor.spin_once(timeout_sec=t)
                    check_stop()
                    if launcher is not None:
                        dead = launcher.dead()
                        if dead:
                            name, rc = next(iter(dead.items()))
                            phase = machine.phase.value if machine else "startup"
                            raise RunFailed(f"phase {phase}: {name} node process exited "
                                            f"(code {rc})", "lost")

                coord = CoordinatorNode([n for n in nodes], scen.timeouts.heartbeat_s,
                                        scen.timeouts.startup_s, spin=spin)
                executor.add_node(coord)
                if foxglove is not None:
                    bridge = registry.load(registry.TOOLS["foxglove"])(port=foxglove)
                    executor.add_node(bridge)
                coord.wait_for_nodes(spin, expected_links(nodes))
                machine = RunMachine(plan, coord.store)
                if restored is not None:
                    restored.apply(machine, coord.store)
                machine.drive(coord, progress, resume=restored is not None,
                              save_checkpoint=lambda m: checkpoints.save(out_dir, scen, m,
                                                                         coord.store))
                _done(progress)
                if machine.error:
                    raise RunFailed(machine.error, machine.error_kind)
                rec = _record(scen, plan, machine, coord, source, baseline_flows,
                              "single-process" if single_process else "processes", did, nodes,
                              time.monotonic() - t_start,
                              {n: "in-process" for n in nodes} if single_process else
                              {n: launcher.started.get(n, "remote") for n in nodes})
                coord.flush_recorder(spin, machine)
                # the nodes are done: they exit while the outputs are written (the finally block
                # below collects their acknowledgements and exit codes)
                coord.request_shutdown()
                summ = write_outputs(rec, out_dir, figures=figures)
                checkpoints.clear(out_dir)               # finished: nothing left to resume
                if not rec.converged:
                    code, error = 3, _not_converged(plan, rec)
            except KeyboardInterrupt:
                _done(progress)
                code, error, failure = 130, "interrupted", "interrupted"
            except (RunFailed, CowError) as exc:
                _done(progress)
                code, error, failure = 1, str(exc), failure_kind(exc)
                if on_error is not None:
                    on_error(error)
            finally:
                acked, hung = set(), set()
                try:
                    if locals().get("coord") is not None:
                        hung = coord.unresponsive()
                    if launcher is None or "recorder" not in launcher.dead():
                        acked = _shutdown(executor, locals().get("coord"), launcher)
                finally:
                    for n in local_nodes:
                        n.close()
                        n.destroy_node()
                    if bridge is not None:
                        bridge.close()
                    coord_node = locals().get("coord")
                    executor.shutdown()
                    if coord_node is not None:
                        coord_node.destroy_node()
                    if rclpy.ok():
                        rclpy.shutdown()
                    import gc
                    gc.collect()
                    pids = []
                    if launcher is not None:
                        launcher.stop(acked=acked if code else None, hung=hung if code else ())
                        pids = [p.pid for p in launcher.procs.values()]
                    clean_shared_memory(pids)
                    runs_registry.unregister(entry)
    finally:
        restore_signals(previous_handlers)
    return Outcome(code, summ, error, rec, failure)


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
            total_s, node_start):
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
    timing = {"total": total_s, "heart": tm.get("heart", 0.0),
              "network_0d": sum(v for k, v in tm.items() if k.startswith("network.")
                                and k != "network.solve_1d"),
              "network_1d": tm.get("network.solve_1d", 0.0), "cam": tm.get("cam", 0.0),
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
        warnings=list(transport.bad_inputs[:20]),
        segment_resistance=_values(store.get(T.SEGMENT_RESISTANCE.name, res.cycle_rid)),
        outlet_bed=_values(store.get(T.OUTLET_BED.name, res.cam_rid)),
        oned_midpoint=_values(store.get(T.ONED_MIDPOINT.name, res.oned_rid)))


def _values(msg):
    return None if msg is None else np.array(msg.values)

"""From a scenario to a run: every node's configure parameters, the checks before any node
starts, and the Plan the Fig. 2 machine follows (cow_coordinator.machine).

The coordinator imports no physics: each model node's package checks its own part of the
scenario through its registry hook (``NodeSpec.validate``: cow_network.build.validate,
cow_heart.build.validate, cow_cam.build.validate, cow_inversion.options.validate), called here
in the registry's configure order with the parameters the node's configure command will carry
and what the earlier hooks found (the parsed network, its outlets). The network document is
read and parsed once, by the network's hook; the run sends its self-contained form."""
from __future__ import annotations

import csv
import json
import os
from dataclasses import dataclass

import numpy as np

from cow_coordinator.machine import Condition, Plan
from cow_coordinator.scenario import Scenario, load_scenario
from cow_interfaces import registry
from cow_interfaces.errors import ConfigError


@dataclass
class Prepared:
    """A checked scenario and its plan: where the CAM set-points come from
    (``setpoint_source``), the baseline anatomy's segment flows when they are known (for the
    direction changes), the edited network of the run and its sources' inflow kinds."""

    scenario: Scenario
    plan: Plan
    setpoint_source: str
    baseline_flows: dict | None
    network: object                 # cow_network.network.Network, edited
    inflow: dict                    # source label → heart | flow | pressure
    notes: tuple = ()               # what the run says before it starts (cow: note: …)


def network_params(scen, document, network_file, baseline=False) -> dict:
    """The network node's configure parameters: the network document (self-contained) and the
    path naming it, the anatomy's edits (none for the ``baseline`` condition), the 1D options,
    the exchange's samples and the condition compared."""
    data = scen.data
    p = {"network": document, "network_file": network_file,
         "samples": scen.samples_per_cycle, "oned": data["oned"],
         "variant": [] if baseline else data["variant"],
         "stenosis": [] if baseline else data["stenosis"],
         "condition": "complete" if baseline else scen.condition}
    if scen.collaterals is not None:          # both conditions: the anatomy has them
        p["collaterals"] = data["collaterals"]
    return p


def heart_params(scen) -> dict:
    return {**scen.data["heart"], "samples": scen.samples_per_cycle}


def cam_params(scen, enabled=None) -> dict:
    """The CAM's configure parameters without its set-points (the machine adds them: they
    may come from the run's own baseline condition); ``enabled``: forced (the baseline
    condition runs with fixed beds)."""
    cam = {k: v for k, v in scen.data["cam"].items() if k != "baseline"}
    if enabled is not None:
        cam["enabled"] = enabled
    return cam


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


def build_plan(scen, document, network_file, outlet_nodes, baseline_result=None):
    """(Plan, where the set-points come from, the baseline anatomy's flows or None): the
    conditions to run — the scenario alone (its own anatomy is the baseline, or the set-points
    are given), or the baseline anatomy first — with every node's configure parameters."""
    heart = heart_params(scen)
    oned, c_a = scen.oned.enabled, scen.oned.needs_cam_compliance
    base_cond = Condition("baseline", network_params(scen, document, network_file, True),
                          heart, cam_params(scen, enabled=False), True, oned, c_a)
    target = Condition("scenario", network_params(scen, document, network_file), heart,
                       cam_params(scen), False, oned, c_a)
    setpoints, baseline_flows = None, None
    baseline = scen.cam.baseline
    if baseline_result is not None:
        q0, outlets, baseline_flows = _baseline_from_result(baseline_result, scen.path)
        if outlets != outlet_nodes:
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
        if outlets != outlet_nodes:
            raise ConfigError(f"{scen.path}: cam.baseline: outlets of {run_dir} do not match "
                              f"this network's outlets")
        setpoints, conditions, source = q0, [target], os.path.abspath(run_dir)
    inv = scen.data["inversion"] if registry.runs("inversion", scen.data) else None
    plan = Plan(conditions=conditions, inversion=inv,
                max_outer=scen.outer.max_iterations,
                heart_tolerance=scen.outer.heart_tolerance,
                oned_tolerance=scen.oned.tolerance,
                closed_loop=scen.heart.mode == "model",
                cam_max_iterations=scen.cam.max_iterations,
                phase_timeout_s=scen.timeouts.phase_s, setpoints=setpoints)
    return plan, source, baseline_flows


def _check(name, params, context, where):
    """Run node ``name``'s validation hook; the context it adds."""
    hook = registry.spec(name).validate
    return registry.load(hook)(params, context, where) if hook else {}


def prepare(scenario, baseline=None) -> Prepared:
    """Load (a name or path) and check everything a run needs, raising one-line ConfigErrors
    that name the scenario file. ``baseline``: an earlier run's Result whose set-points Q_0
    (and segment flows, for the direction changes) this run takes instead of
    ``cam.baseline``."""
    scen = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    where = scen.path
    try:
        ctx = _check("network", network_params(scen, scen.network, None), {}, where)
        plan, source, baseline_flows = build_plan(
            scen, ctx["document"], ctx["network_file"], [k.node for k in ctx["network"].sinks],
            baseline)
        target = plan.conditions[-1]
        params = {"heart": target.heart, "cam": {**target.cam, "setpoints": None},
                  "inversion": plan.inversion}
        for name in registry.run_nodes(scen.data, tools=False):
            if name != "network":
                ctx.update(_check(name, params[name], ctx, where))
    except ConfigError as exc:
        named = (where, scen.network if isinstance(scen.network, str) else where)
        if any(w in str(exc) for w in named):
            raise
        raise ConfigError(f"{where}: {exc}") from None     # every error names the file
    return Prepared(scen, plan, source, baseline_flows, ctx["network"],
                    ctx["base_network"].inflow_kinds(), ctx.get("notes", ()))

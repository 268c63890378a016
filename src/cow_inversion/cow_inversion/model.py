"""The inversion as the node runs it: paths → W, b → Eq 15 → θ (Eq 16) → ensemble."""
from __future__ import annotations

from dataclasses import dataclass

from cow_inversion.attribution import (collateral_share, sink_source_flows,
                                       territory_attribution, theta)
from cow_inversion.conversions import mean_flows, paths_payload
from cow_inversion.ensemble import run_ensemble, statistics
from cow_inversion.options import InversionOptions
from cow_inversion.paths import enumerate_paths
from cow_inversion.solve import PathFlowProblem
from cow_inversion.system import build_system


@dataclass
class InversionOutput:
    paths: object
    system: object
    result: object
    flows: object          # (sinks × sources) path flow totals, mL/s
    theta: object
    territory: dict
    payload: dict
    stats: dict | None = None


def invert(topology, segment_flow, resistance, opt: InversionOptions) -> InversionOutput:
    q, q_out = mean_flows(topology, segment_flow)
    paths = enumerate_paths(topology, q, opt.flow_threshold, opt.max_paths)
    system = build_system(paths, topology, q, resistance, q_out, opt.lambda1, opt.lambda2)
    result = PathFlowProblem(system, opt.solver).solve(None, opt.delta, opt.sigma)
    f = sink_source_flows(paths, result.x, len(topology["sinks"]), len(topology["sources"]))
    terr = territory_attribution(f, topology)
    stats = None
    if opt.ensemble.members > 0:
        xs, wall = run_ensemble(system, opt.ensemble, opt.solver, opt.ensemble.workers)
        stats = statistics(xs)
        stats["members"] = opt.ensemble.members
        stats["wall_s"] = wall
    via = (collateral_share(paths, result.x, topology)
           if any(s["model"] == "collateral" for s in topology["segments"]) else None)
    payload = paths_payload(paths, topology, result, terr, stats, via)
    return InversionOutput(paths, system, result, f, theta(f), terr, payload, stats)

"""Inversion node: after convergence, the feasible path set, the sparse path-flow inversion
(Eq 13–15), the attributions (Eq 16) and optionally the Appendix B ensemble."""
from __future__ import annotations

import numpy as np

from cow_interfaces import topics as T
from cow_interfaces.errors import ContractError
from cow_interfaces.node_base import CowNode, params_of, spin_node
from cow_inversion.model import InversionOptions, invert


class InversionNode(CowNode):
    inputs = (T.TOPOLOGY.name, T.SEGMENT_FLOW.name, T.SEGMENT_RESISTANCE.name)
    outputs = (T.PATH_FLOW.name, T.ATTRIBUTION.name, T.PATHS.name, T.ENSEMBLE.name)

    def __init__(self):
        super().__init__("inversion")
        self.options = InversionOptions()

    def warm_up(self):
        # cvxpy is ~0.7 s of import: it happens here, while the heart and the network run,
        # rather than before the node can answer the coordinator
        from cow_inversion.solve import warm_up
        warm_up()

    def on_configure(self, cmd):
        self.options = InversionOptions.from_params(params_of(cmd))
        return {"solver": self.options.solver, "ensemble": self.options.ensemble.members}

    def on_solve(self, cmd):
        ins = cmd.get("inputs") or {}
        topo = self.input(T.TOPOLOGY.name, ins.get(T.TOPOLOGY.name))
        flow = self.input(T.SEGMENT_FLOW.name, ins.get(T.SEGMENT_FLOW.name))
        res = self.input(T.SEGMENT_RESISTANCE.name, ins.get(T.SEGMENT_RESISTANCE.name))
        if topo is None or flow is None or res is None:
            raise ContractError("inversion: solve needs topology, segment flows and resistances")
        out = invert(topo, flow, res.values, self.options)
        rid = cmd["request_id"]
        self.publish_array(T.PATH_FLOW.name, out.result.x, rid)
        self.publish_array(T.ATTRIBUTION.name, np.clip(out.theta, 0.0, 1.0), rid)
        if out.stats is not None:
            cols = ("median", "q1", "q3", "whisker_lo", "whisker_hi", "mean", "sd", "score")
            self.publish_array(T.ENSEMBLE.name,
                               np.column_stack([np.maximum(out.stats[c], 0.0) for c in cols]),
                               rid)
        self.publish_json(T.PATHS.name, out.payload, rid)
        return {"paths": out.paths.n_paths, "active_paths": out.result.active_paths,
                "residual_rel": out.result.residual_rel, "solver": out.result.solver}


    def on_shutdown(self):
        from cow_inversion.ensemble import shutdown_pools
        shutdown_pools()


def main(args=None):
    return spin_node(InversionNode, args)


if __name__ == "__main__":
    raise SystemExit(main())

"""Inversion adapter: after convergence, the feasible path set, the sparse path-flow inversion
(Eq 13–15), the attributions (Eq 16) and optionally the Appendix B ensemble (pure; the ROS 2
shell and the in-process transport call it — cow_interfaces.adapter).

* ``configure`` (params: the scenario's inversion section);
* ``solve`` (inputs: topology, segment flows [mL/s], segment resistances [mmHg·s/mL]) →
  /cow/inversion/path_flow x_p [mL/s], /cow/inversion/attribution θ, /cow/inversion/paths and,
  with an ensemble, /cow/inversion/ensemble."""
from __future__ import annotations

import numpy as np

from cow_interfaces import topics as T
from cow_interfaces.adapter import Adapter, Reply
from cow_interfaces.errors import ContractError
from cow_inversion.model import invert
from cow_inversion.options import InversionOptions, inversion_options

ENSEMBLE_FIELDS = ("median", "q1", "q3", "whisker_lo", "whisker_hi", "mean", "sd", "score")


class InversionAdapter(Adapter):
    name = "inversion"

    def __init__(self):
        self.options = InversionOptions()

    def warm_up(self):
        # cvxpy is ~0.7 s of import: it happens here, while the heart and the network run,
        # rather than before the node can answer the coordinator
        from cow_inversion.solve import warm_up
        warm_up()

    def on_configure(self, p, inputs):
        self.options = inversion_options(p)
        return Reply({"solver": self.options.solver, "ensemble": self.options.ensemble.members})

    def on_solve(self, p, inputs):
        topo = inputs.get(T.TOPOLOGY.name)
        flow = inputs.get(T.SEGMENT_FLOW.name)
        res = inputs.get(T.SEGMENT_RESISTANCE.name)
        if topo is None or flow is None or res is None:
            raise ContractError("inversion: solve needs topology, segment flows and resistances")
        out = invert(topo, flow, res.values, self.options)
        reply = Reply({"paths": out.paths.n_paths, "active_paths": out.result.active_paths,
                       "residual_rel": out.result.residual_rel, "solver": out.result.solver})
        reply.add(T.PATH_FLOW.name, out.result.x)
        reply.add(T.ATTRIBUTION.name, np.clip(out.theta, 0.0, 1.0))
        if out.stats is not None:
            reply.add(T.ENSEMBLE.name, np.column_stack(
                [np.maximum(out.stats[c], 0.0) for c in ENSEMBLE_FIELDS]))
        return reply.add(T.PATHS.name, out.payload)

    def close(self):
        from cow_inversion.ensemble import shutdown_pools
        shutdown_pools()

"""Network node: owns the network model; answers configure / solve_mean / solve_cycle /
solve_1d commands of the coordinator (docs/topics.md)."""
from __future__ import annotations

import numpy as np

from cow_interfaces import topics as T
from cow_interfaces.errors import ContractError
from cow_interfaces.node_base import CowNode, params_of, spin_node
from cow_network.conversions import bed_law, topology_payload
from cow_network.build import build_model


class NetworkNode(CowNode):
    inputs = (T.AORTIC_PRESSURE.name, T.OUTLET_PRESSURE.name, T.OUTLET_BED.name)
    outputs = (T.TOPOLOGY.name, T.OUTLET_STATE.name, T.SEGMENT_FLOW.name, T.NODE_PRESSURE.name,
               T.CEREBRAL_INFLOW.name, T.SEGMENT_RESISTANCE.name, T.CONVERGENCE.name)

    def __init__(self):
        super().__init__("network")
        self.model = None
        self.samples = None
        self.cycle = None
        self.cycle_pressure = None

    def warm_up(self):
        from cow_network.oned import warm_up
        warm_up()

    def model_state(self):
        self._require_model()
        return {"resistance": self.model.resistance,
                "oned": None if self.oned is None else self.oned.state()}

    def restore_model_state(self, state):
        self._require_model()
        self.model.resistance = np.array(state["resistance"], dtype=float)
        if self.oned is not None and state["oned"] is not None:
            self.oned.restore(state["oned"])

    def validate_input(self, topic, msg):
        if self.model is None:
            return
        n_out = self.model.n_outlets
        if topic == T.AORTIC_PRESSURE.name and self.samples and msg.shape != (self.samples,):
            raise ContractError(f"topic {topic}: {msg.shape[0]} samples, run uses {self.samples}")
        if topic == T.OUTLET_PRESSURE.name and msg.shape != (n_out,):
            raise ContractError(f"topic {topic}: {msg.shape[0]} outlets, network has {n_out}")
        if topic == T.OUTLET_BED.name and msg.shape[0] != n_out:
            raise ContractError(f"topic {topic}: {msg.shape[0]} outlets, network has {n_out}")

    def _require_model(self):
        if self.model is None:
            raise ContractError("network: not configured")

    def _bc(self, cmd):
        ins = cmd.get("inputs") or {}
        p_ao = self.input(T.AORTIC_PRESSURE.name, ins.get(T.AORTIC_PRESSURE.name))
        p_out = self.input(T.OUTLET_PRESSURE.name, ins.get(T.OUTLET_PRESSURE.name))
        bed = self.input(T.OUTLET_BED.name, ins.get(T.OUTLET_BED.name))
        if p_ao is None or p_out is None or bed is None:
            raise ContractError("network: command does not name its aortic pressure and CAM "
                                "inputs")
        return p_ao, bed_law(p_out, bed, self.model.n_outlets)

    def on_configure(self, cmd):
        p = params_of(cmd)
        self.model, self.oned = build_model(p)
        self.samples = int(p.get("samples", 100))
        self.publish_json(T.TOPOLOGY.name, topology_payload(self.model, p.get("condition", "")),
                          cmd["request_id"])
        return {"segments": len(self.model.net.segments), "outlets": self.model.n_outlets}

    def on_solve_mean(self, cmd):
        self._require_model()
        p_ao, bed = self._bc(cmd)
        mean = self.model.solve_mean(float(p_ao.values.mean()), bed)
        self.mean = mean
        state = np.column_stack([mean.outlet_flow, mean.outlet_pressure])
        self.publish_array(T.OUTLET_STATE.name, state, cmd["request_id"],
                           cmd.get("iteration", ""))
        return {"inflow_ml_s": mean.inflow, "stenosis_iterations": mean.stenosis_iterations,
                "residual": mean.residual}

    def on_solve_cycle(self, cmd):
        self._require_model()
        p_ao, bed = self._bc(cmd)
        mean = self.model.solve_mean(float(p_ao.values.mean()), bed)
        cyc = self.model.solve_cycle(p_ao.values, bed, mean)
        self.cycle, self.period = cyc, p_ao.period
        rid, it = cmd["request_id"], cmd.get("iteration", "")
        self.publish_array(T.SEGMENT_FLOW.name, cyc.flow, rid, it, p_ao.period)
        self.publish_array(T.NODE_PRESSURE.name, cyc.pressure, rid, it, p_ao.period)
        self.publish_array(T.CEREBRAL_INFLOW.name, cyc.inflow, rid, it, p_ao.period)
        self.publish_array(T.SEGMENT_RESISTANCE.name, mean.resistance, rid, it)
        return {"inflow_ml_s": float(cyc.inflow.mean()), "residual": cyc.residual,
                "stenosis_iterations": mean.stenosis_iterations}

    def on_solve_1d(self, cmd):
        self._require_model()
        if self.oned is None:
            raise ContractError("network: the 1D model is disabled in this run")
        if self.cycle is None:
            raise ContractError("network: solve_1d before any solve_cycle")
        p = params_of(cmd)
        result = self.oned.run_cycle(self.model, self.cycle.pressure, self.period)
        conv = np.array([float(p.get("n", result.cycle)), result.J,
                         float(p.get("cam_iterations", 0)), float(p.get("cam_residual", 0.0)),
                         float(getattr(self, "mean", None).stenosis_iterations
                               if getattr(self, "mean", None) else 0)])
        self.publish_array(T.CONVERGENCE.name, conv, cmd["request_id"], cmd.get("iteration", ""))
        return {"J": result.J, "cycle": result.cycle, "steps": result.steps,
                "cell_steps": result.cell_steps, "mass_error": result.mass_error}


def main(args=None):
    return spin_node(NetworkNode, args)


if __name__ == "__main__":
    raise SystemExit(main())

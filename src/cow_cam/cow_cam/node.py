"""CAM node: cerebral autoregulation at every outlet (Eq 5–6); answers configure / init /
update commands (docs/topics.md)."""
from __future__ import annotations

import numpy as np

from cow_cam.autoregulation import Autoregulation, Eq6Iteration
from cow_cam.conversions import bed_array, outlets_from_topology
from cow_cam.territories import outlet_beds
from cow_interfaces import topics as T
from cow_interfaces.errors import ConfigError, ContractError
from cow_interfaces.node_base import CowNode, params_of, spin_node


class CamNode(CowNode):
    inputs = (T.TOPOLOGY.name, T.OUTLET_STATE.name)
    outputs = (T.OUTLET_PRESSURE.name, T.OUTLET_BED.name, T.CAM_SETPOINT.name)

    def __init__(self):
        super().__init__("cam")
        self.iteration = None
        self.n_outlets = None

    def validate_input(self, topic, msg):
        if topic == T.OUTLET_STATE.name and self.n_outlets and msg.shape[0] != self.n_outlets:
            raise ContractError(f"topic {topic}: {msg.shape[0]} outlets, topology has "
                                f"{self.n_outlets}")

    def on_configure(self, cmd):
        p = params_of(cmd)
        rid = (cmd.get("inputs") or {}).get(T.TOPOLOGY.name)
        topo = self.input(T.TOPOLOGY.name, rid)
        if topo is None:
            raise ContractError("cam: configure needs the topology it refers to")
        self.nodes, terr, radii = outlets_from_topology(topo)
        self.n_outlets = len(self.nodes)
        self.beds = outlet_beds(terr, radii, p.get("territories"), "cam")
        setpoints = p.get("setpoints")
        self.enabled = bool(p.get("enabled", True)) and setpoints is not None
        if setpoints is None:
            q0 = np.ones(self.n_outlets)           # set-point mode: fixed beds, Q_0 unknown
        else:
            q0 = np.asarray(setpoints, dtype=float)
            if q0.shape != (self.n_outlets,) or not np.all(np.isfinite(q0)) or np.any(q0 <= 0):
                raise ConfigError(f"cam: setpoints must be {self.n_outlets} positive flows")
            self.publish_array(T.CAM_SETPOINT.name, q0, cmd["request_id"])
        self.auto = Autoregulation(self.beds, q0, self.enabled)
        self.options = {"tolerance": float(p.get("tolerance_mmHg", 1e-4)),
                        "max_iterations": int(p.get("max_iterations", 100)),
                        "trust": float(p.get("trust_region", 0.2))}
        return {"outlets": self.n_outlets, "autoregulation": self.enabled,
                "active_outlets": int(np.sum(self.auto.active))}

    def _publish(self, upd, cmd):
        rid, it = cmd["request_id"], cmd.get("iteration", "")
        self.publish_array(T.OUTLET_BED.name, bed_array(upd), rid, it)
        self.publish_array(T.OUTLET_PRESSURE.name, upd.p_out, rid, it)

    def on_init(self, cmd):
        if not hasattr(self, "auto"):
            raise ContractError("cam: not configured")
        self.iteration = Eq6Iteration(self.auto, **self.options)
        self._publish(self.iteration.initial(), cmd)
        return {"k": 0}

    def on_update(self, cmd):
        if self.iteration is None:
            raise ContractError("cam: update before init")
        rid = (cmd.get("inputs") or {}).get(T.OUTLET_STATE.name)
        state = self.input(T.OUTLET_STATE.name, rid)
        if state is None:
            raise ContractError("cam: update needs the outlet state it refers to")
        it = self.iteration
        self.auto.check_state(state.values[:, 0], state.values[:, 1])
        upd = it.step(state.values[:, 0])
        self._publish(upd, cmd)
        return {"k": it.k, "residual": it.residual, "converged": it.converged,
                "theta": it.theta, "worst_outlet": self.nodes[it.worst_outlet],
                "max_iterations": it.max_iterations}


def main(args=None):
    return spin_node(CamNode, args)


if __name__ == "__main__":
    raise SystemExit(main())

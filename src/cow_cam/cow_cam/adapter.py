"""CAM adapter: cerebral autoregulation at every outlet (Eq 5–6, Table A2); answers configure /
init / update (pure; the ROS 2 shell and the in-process transport call it —
cow_interfaces.adapter).

* ``configure`` (input: /cow/network/topology; params: cam options, the set-points Q_0 [mL/s]
  or none for the set-point mode) → /cow/cam/setpoint when Q_0 is given;
* ``init`` → the bed law of iteration 0: /cow/cam/outlet_bed, /cow/cam/outlet_compliance
  [mL/mmHg] and /cow/cam/outlet_pressure
  [mmHg] (at Q_0; in set-point mode, Q_0 unknown, the fixed beds at zero flow: P_v);
* ``update`` (input: /cow/network/outlet_state [mL/s, mmHg]) → one Eq 5 step of the Eq 6
  iteration, the same three outputs; ``info`` says whether it converged."""
from __future__ import annotations

import numpy as np

from cow_cam.autoregulation import Autoregulation, Eq6Iteration
from cow_cam.build import beds_for
from cow_cam.conversions import bed_array, outlets_from_topology
from cow_interfaces import topics as T
from cow_cam.options import cam_options
from cow_interfaces.adapter import Adapter, Reply, need, param
from cow_interfaces.errors import ConfigError, ContractError


class CamAdapter(Adapter):
    name = "cam"

    def __init__(self):
        self.iteration = None
        self.n_outlets = None
        self.auto = None

    def validate_input(self, topic, msg):
        if topic == T.OUTLET_STATE.name and self.n_outlets and msg.shape[0] != self.n_outlets:
            raise ContractError(f"topic {topic}: {msg.shape[0]} outlets, topology has "
                                f"{self.n_outlets}")

    def on_configure(self, p, inputs):
        topo = need(inputs, T.TOPOLOGY.name, "cam", "configure")
        opts = cam_options(p)
        self.nodes, _, _ = outlets_from_topology(topo)
        self.n_outlets = len(self.nodes)
        self.beds = beds_for(topo, opts)
        setpoints = param(p, "setpoints", self.name, "configure")
        self.enabled = opts.enabled and setpoints is not None
        self.setpoint_mode = setpoints is None
        reply = Reply()
        if setpoints is None:
            q0 = np.ones(self.n_outlets)           # set-point mode: fixed beds, Q_0 unknown
        else:
            q0 = np.asarray(setpoints, dtype=float)
            if q0.shape != (self.n_outlets,) or not np.all(np.isfinite(q0)) or np.any(q0 <= 0):
                raise ConfigError(f"cam: setpoints must be {self.n_outlets} positive flows")
            reply.add(T.CAM_SETPOINT.name, q0)
        cut = np.array([bool(k.get("cut_off", False)) for k in topo["sinks"]])
        self.auto = Autoregulation(self.beds, q0, self.enabled, cut)
        self.iteration = None
        self.options = {"tolerance": opts.tolerance_mmHg,
                        "max_iterations": opts.max_iterations, "trust": opts.trust_region}
        reply.info = {"outlets": self.n_outlets, "autoregulation": self.enabled,
                      "active_outlets": int(np.sum(self.auto.active))}
        return reply

    @staticmethod
    def _bed_law(upd, info):
        return (Reply(info).add(T.OUTLET_BED.name, bed_array(upd))
                .add(T.OUTLET_COMPLIANCE.name, upd.compliance)
                .add(T.OUTLET_PRESSURE.name, upd.p_out))

    def on_init(self, p, inputs):
        if self.auto is None:
            raise ContractError("cam: not configured")
        self.iteration = Eq6Iteration(self.auto, **self.options,
                                      first_at_zero_flow=self.setpoint_mode)
        return self._bed_law(self.iteration.initial(), {"k": 0})

    def on_update(self, p, inputs):
        if self.iteration is None:
            raise ContractError("cam: update before init")
        state = need(inputs, T.OUTLET_STATE.name, "cam", "update")
        it = self.iteration
        it.check_state(state.values[:, 0], state.values[:, 1])
        upd = it.step(state.values[:, 0])
        return self._bed_law(upd, {"k": it.k, "residual": it.residual,
                                   "converged": it.converged, "theta": it.theta,
                                   "worst_outlet": self.nodes[it.worst_outlet],
                                   "max_iterations": it.max_iterations})

"""Network adapter: owns the network model; answers configure / solve_mean / solve_cycle /
solve_1d (pure; the ROS 2 shell and the in-process transport call it — cow_interfaces.adapter).

* ``configure`` (params: network document or path, variant, stenosis, samples, oned options,
  condition) → /cow/network/topology;
* ``solve_mean`` (inputs: aortic pressure [mmHg], the CAM's outlet pressure [mmHg] and bed law,
  and its compliances [mL/mmHg] for ``oned.mode: network`` with ``bed_compliance: cam``)
  → /cow/network/outlet_state: the cycle-mean outlet flow [mL/s] and pressure [mmHg];
* ``solve_cycle`` (same inputs) → segment flows [mL/s], node pressures [mmHg], cerebral inflow
  [mL/s] over one cycle and the segment resistances [mmHg·s/mL] (Eq 1, 2, 7, 11);
* ``solve_1d`` → the 1D solve (``oned.mode: segments``: one cycle of each 1D segment driven
  by the last cycle's node pressures; ``network``: the coupled 1D network's periodic state
  under the heart's P_ao(t) and the Windkessel beds), the Eq 9 update,
  /cow/network/convergence (n, J_n of Eq 10, CAM iterations and residual) and
  /cow/network/oned_waveforms (P [mmHg], Q [mL/s], A [mm²], U [cm/s] at each 1D segment's
  inlet, middle and outlet node)."""
from __future__ import annotations

import numpy as np

from cow_interfaces import topics as T
from cow_interfaces.adapter import Adapter, Reply, param
from cow_interfaces.errors import ContractError
from cow_network.build import model_for
from cow_network.conversions import bed_law, topology_payload


class NetworkAdapter(Adapter):
    name = "network"

    def __init__(self):
        self.model = None
        self.oned = None
        self.samples = None
        self.cycle = None
        self.period = None
        self.mean = None

    def warm_up(self):
        from cow_network.oned import warm_up
        warm_up()

    def state(self):
        self._require_model()
        return {"resistance": self.model.resistance,
                "oned": None if self.oned is None else self.oned.state()}

    def restore(self, state):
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
        if topic in (T.OUTLET_BED.name, T.OUTLET_COMPLIANCE.name) and msg.shape[0] != n_out:
            raise ContractError(f"topic {topic}: {msg.shape[0]} outlets, network has {n_out}")

    def _require_model(self):
        if self.model is None:
            raise ContractError("network: not configured")

    def _bc(self, inputs):
        p_ao = inputs.get(T.AORTIC_PRESSURE.name)
        p_out = inputs.get(T.OUTLET_PRESSURE.name)
        bed = inputs.get(T.OUTLET_BED.name)
        if p_ao is None or p_out is None or bed is None:
            raise ContractError("network: command does not name its aortic pressure and CAM "
                                "inputs")
        c_a = inputs.get(T.OUTLET_COMPLIANCE.name)
        if c_a is None and self.oned is not None and self.oned.opts.needs_cam_compliance:
            raise ContractError(f"network: oned.bed_compliance cam needs topic "
                                f"{T.OUTLET_COMPLIANCE.name}; the command does not name it")
        return p_ao, bed_law(p_out, bed, self.model.n_outlets, c_a)

    def on_configure(self, p, inputs):
        self.samples = int(param(p, "samples", self.name, "configure"))
        self.model, self.oned = model_for(p)
        self.cycle, self.mean = None, None
        topo = topology_payload(self.model, param(p, "condition", self.name, "configure"),
                                self.oned)
        return (Reply({"segments": len(self.model.net.segments),
                       "outlets": self.model.n_outlets}).add(T.TOPOLOGY.name, topo))

    def on_solve_mean(self, p, inputs):
        self._require_model()
        p_ao, bed = self._bc(inputs)
        mean = self.model.solve_mean(float(p_ao.values.mean()), bed, nt=len(p_ao.values))
        self.mean = mean
        state = np.column_stack([mean.outlet_flow, mean.outlet_pressure])
        return Reply({"inflow_ml_s": mean.inflow, "stenosis_iterations": mean.stenosis_iterations,
                      "residual": mean.residual}).add(T.OUTLET_STATE.name, state)

    def on_solve_cycle(self, p, inputs):
        self._require_model()
        p_ao, bed = self._bc(inputs)
        mean = self.model.solve_mean(float(p_ao.values.mean()), bed, nt=len(p_ao.values))
        self.mean = mean
        if self.oned is not None and self.oned.mode == "network":
            cyc = self.oned.cycle(self.model, p_ao.values, bed, mean, p_ao.period)
        else:
            cyc = self.model.solve_cycle(p_ao.values, bed, mean, p_ao.period)
        self.cycle, self.period = cyc, p_ao.period
        return (Reply({"inflow_ml_s": float(cyc.inflow.mean()), "residual": cyc.residual,
                       "stenosis_iterations": mean.stenosis_iterations})
                .add(T.SEGMENT_FLOW.name, cyc.flow, p_ao.period)
                .add(T.NODE_PRESSURE.name, cyc.pressure, p_ao.period)
                .add(T.CEREBRAL_INFLOW.name, cyc.inflow, p_ao.period)
                .add(T.SEGMENT_RESISTANCE.name, mean.resistance))

    def on_solve_1d(self, p, inputs):
        self._require_model()
        if self.oned is None:
            raise ContractError("network: the 1D model is disabled in this run")
        if self.cycle is None:
            raise ContractError("network: solve_1d before any solve_cycle")
        if self.oned.mode == "network":
            result = self.oned.couple(self.model, self.period)
            info = {"cycles": result.cycles, "periodic_change": result.periodic_change,
                    "junction_balance": result.junction_balance}
        else:
            result = self.oned.run_cycle(self.model, self.cycle.pressure, self.period,
                                         self.cycle.flow)
            info = {}
        conv = np.array([float(param(p, "n", self.name, "solve_1d")), result.J,
                         float(param(p, "cam_iterations", self.name, "solve_1d")),
                         float(param(p, "cam_residual", self.name, "solve_1d")),
                         float(self.mean.stenosis_iterations)])
        return (Reply({"J": result.J, "cycle": result.cycle, "steps": result.steps,
                       "cell_steps": result.cell_steps, "mass_error": result.mass_error,
                       **info})
                .add(T.CONVERGENCE.name, conv)
                .add(T.ONED_WAVEFORMS.name, self.oned.waveforms(result.cycle_data),
                     self.period))

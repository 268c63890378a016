"""The cycle-mean 0D + CAM problem solved in-process, without ROS: the same model classes the
network and CAM nodes call (NetworkModel.solve_mean, Eq6Iteration.step), in the same order as
the NETWORK_MEAN ⇄ CAM_UPDATE loop of the coordinator. Used by the calibration tool, the
autoregulation-curve study and tests; runs over ROS use the nodes."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cow_cam.autoregulation import Autoregulation, Eq6Iteration
from cow_cam.territories import outlet_beds
from cow_interfaces.errors import NumericalError
from cow_network.model import BedLaw, NetworkModel


@dataclass
class SteadyResult:
    model: NetworkModel
    mean: object          # MeanState
    iterations: int
    residual: float

    def flow(self, label):
        net = self.model.net
        return float(self.mean.flow[net.segment_index[net.segment(label).id]]) \
            if net.has_segment(label) else 0.0

    def territory_flows(self):
        out = {}
        for k, q in zip(self.model.net.sinks, self.mean.outlet_flow):
            out[k.territory] = out.get(k.territory, 0.0) + float(q)
        return out


def beds_for(net, overrides=None):
    return outlet_beds([k.territory for k in net.sinks],
                       [net.terminal_segment(k.node).radius for k in net.sinks], overrides)


def solve_steady(net, p_mean, q0=None, cam=True, stenoses=(), overrides=None, tolerance=1e-6,
                 max_iterations=200, trust=0.2, model=None) -> SteadyResult:
    """Mean flows at mean aortic pressure ``p_mean`` (mmHg). ``q0=None``: fixed baseline beds."""
    model = model or NetworkModel(net, stenoses)
    beds = beds_for(net, overrides)
    auto = Autoregulation(beds, np.ones(len(beds)) if q0 is None else q0, cam and q0 is not None)
    it = Eq6Iteration(auto, tolerance, max_iterations, trust)
    upd = it.initial()
    for _ in range(max_iterations):
        mean = model.solve_mean(p_mean, BedLaw(upd.p_out, upd.slope, upd.resistance, upd.q))
        auto.check_state(mean.outlet_flow, mean.outlet_pressure)
        upd = it.step(mean.outlet_flow)
        if it.converged:
            mean = model.solve_mean(p_mean, BedLaw(upd.p_out, upd.slope, upd.resistance, upd.q))
            return SteadyResult(model, mean, it.k, it.residual)
    raise NumericalError(f"CAM did not converge in {max_iterations} iterations "
                         f"(residual {it.residual:.3g} mmHg at outlet {it.worst_outlet})")

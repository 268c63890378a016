"""Heart adapter: P_ao(t) of one cycle on request, from the prescribed waveform or the
closed-loop heart model fed with the network's cerebral inflow (pure; the ROS 2 shell and the
in-process transport call it — cow_interfaces.adapter).

Phases: ``configure`` (params: the scenario's heart section and ``samples``) and ``cycle``
(input: optionally /cow/network/cerebral_inflow [mL/s] of the last network cycle; outputs:
/cow/heart/aortic_pressure [mmHg] and /cow/heart/metrics)."""
from __future__ import annotations

from cow_heart.build import build_heart
from cow_interfaces import topics as T
from cow_interfaces.adapter import Adapter, Reply, param
from cow_interfaces.errors import ContractError


class HeartAdapter(Adapter):
    name = "heart"

    def __init__(self):
        self.heart = None
        self.samples = None

    def warm_up(self):
        from cow_heart.closed_loop import warm_up
        warm_up()

    def state(self):
        return self.heart.state() if hasattr(self.heart, "state") else {}

    def restore(self, state):
        if state and hasattr(self.heart, "restore"):
            self.heart.restore(state)

    def validate_input(self, topic, msg):
        if self.heart is not None and msg.shape != (self.samples,):
            raise ContractError(f"topic {topic}: {msg.shape[0]} samples, run uses {self.samples}")

    def on_configure(self, p, inputs):
        self.samples = int(param(p, "samples", self.name, "configure"))
        self.heart = build_heart(p, self.samples)
        return Reply({"mode": self.heart.mode})

    def on_cycle(self, p, inputs):
        if self.heart is None:
            raise ContractError("heart: not configured")
        q = inputs.get(T.CEREBRAL_INFLOW.name)
        p_ao = self.heart.cycle(None if q is None else q.values)
        metrics = self.heart.metrics()
        info = {"mean_mmHg": float(p_ao.mean()),
                **{k: v for k, v in metrics.items() if isinstance(v, (int, float))}}
        return (Reply(info).add(T.AORTIC_PRESSURE.name, p_ao, self.heart.period)
                .add(T.HEART_METRICS.name, metrics))

"""Heart node: P_ao(t) of one cycle on request, from the prescribed waveform or the closed-loop
heart model fed with the network's cerebral inflow (docs/topics.md)."""
from __future__ import annotations

from cow_heart.build import build_heart
from cow_interfaces import topics as T
from cow_interfaces.errors import ContractError
from cow_interfaces.node_base import CowNode, params_of, spin_node


class HeartNode(CowNode):
    inputs = (T.CEREBRAL_INFLOW.name,)
    outputs = (T.AORTIC_PRESSURE.name, T.HEART_METRICS.name)

    def __init__(self):
        super().__init__("heart")
        self.heart = None

    def warm_up(self):
        from cow_heart.closed_loop import warm_up
        warm_up()

    def model_state(self):
        return self.heart.state() if hasattr(self.heart, "state") else {}

    def restore_model_state(self, state):
        if state and hasattr(self.heart, "restore"):
            self.heart.restore(state)

    def validate_input(self, topic, msg):
        if self.heart is not None and msg.shape != (self.samples,):
            raise ContractError(f"topic {topic}: {msg.shape[0]} samples, run uses {self.samples}")

    def on_configure(self, cmd):
        p = params_of(cmd)
        self.samples = int(p.get("samples", 100))
        self.heart = build_heart(p, self.samples)
        return {"mode": self.heart.mode}

    def on_cycle(self, cmd):
        if self.heart is None:
            raise ContractError("heart: not configured")
        rid = (cmd.get("inputs") or {}).get(T.CEREBRAL_INFLOW.name)
        q = self.input(T.CEREBRAL_INFLOW.name, rid) if rid is not None else None
        p_ao = self.heart.cycle(None if q is None else q.values)
        self.publish_array(T.AORTIC_PRESSURE.name, p_ao, cmd["request_id"],
                           cmd.get("iteration", ""), self.heart.period)
        metrics = self.heart.metrics()
        self.publish_json(T.HEART_METRICS.name, metrics, cmd["request_id"])
        return {"mean_mmHg": float(p_ao.mean()), **{k: v for k, v in metrics.items()
                                                    if isinstance(v, (int, float))}}


def main(args=None):
    return spin_node(HeartNode, args)


if __name__ == "__main__":
    raise SystemExit(main())

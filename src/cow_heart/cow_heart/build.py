"""From the heart section of a scenario to a heart object with ``cycle(q_cerebral)``."""
from __future__ import annotations

from cow_heart.prescribed import PrescribedHeart
from cow_interfaces.errors import ConfigError

MODES = ("prescribed", "model")


def build_heart(p: dict, samples: int):
    mode = p.get("mode", "prescribed")
    period = float(p.get("period_s", 1.0))
    if not 0.2 <= period <= 3.0:
        raise ConfigError(f"heart.period_s must be in 0.2-3.0 s (got {period})")
    if mode == "prescribed":
        return PrescribedHeart(p.get("waveform"), period, samples, p.get("mean_mmHg"))
    if mode == "model":
        from cow_heart.closed_loop import ClosedLoopHeart
        return ClosedLoopHeart.from_params(p, samples)
    raise ConfigError(f"heart.mode must be one of {', '.join(MODES)} (got {mode!r})")

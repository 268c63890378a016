"""From the heart section of a scenario to a heart object with ``cycle(q_cerebral)``."""
from __future__ import annotations

from cow_heart.prescribed import PrescribedHeart
from cow_interfaces.errors import ConfigError

MODES = ("prescribed", "model")
KEYS = {"prescribed": {"mode", "period_s", "waveform", "mean_mmHg", "samples"},
        "model": {"mode", "period_s", "parameters", "samples", "initial_cerebral_inflow_ml_s",
                  "waveform", "mean_mmHg"}}


def build_heart(p: dict, samples: int):
    mode = p.get("mode", "prescribed")
    if mode not in MODES:
        raise ConfigError(f"heart.mode must be one of {', '.join(MODES)} (got {mode!r})")
    unknown = set(p) - KEYS[mode]
    if unknown:
        raise ConfigError(f"heart: unknown field(s) {', '.join(sorted(map(str, unknown)))} for "
                          f"mode '{mode}'")
    period = float(p.get("period_s", 1.0))
    if not 0.2 <= period <= 3.0:
        raise ConfigError(f"heart.period_s must be in 0.2-3.0 s (got {period})")
    if mode == "prescribed":
        return PrescribedHeart(p.get("waveform"), period, samples, p.get("mean_mmHg"))
    from cow_heart.closed_loop import ClosedLoopHeart
    return ClosedLoopHeart.from_params(p, samples)

"""The heart package's builder: from its typed options (cow_heart.options.HeartOptions) to a
heart object with ``cycle(q_cerebral)`` — for the heart node and the coordinator's validation
(:func:`validate`, the registry's hook) alike."""
from __future__ import annotations

from cow_heart.options import HeartOptions, heart_options
from cow_heart.prescribed import PrescribedHeart


def heart_for(opts: HeartOptions, samples: int):
    """A prescribed aortic pressure or the closed-loop heart of ``opts``, sampled ``samples``
    times a cycle."""
    if opts.mode == "prescribed":
        return PrescribedHeart(opts.waveform, opts.period_s, samples, opts.mean_mmHg)
    from cow_heart.closed_loop import ClosedLoopHeart
    return ClosedLoopHeart.from_options(opts, samples)


def build_heart(p: dict, samples: int):
    """The heart of a configure command's parameters (the heart section's keys)."""
    return heart_for(heart_options(p), samples)


def validate(params: dict, context: dict, where: str) -> dict:
    """The registry's validation hook of the heart node: the heart of the configure
    parameters the coordinator would send, built (a waveform read, the closed loop's
    parameters checked) before any node starts."""
    heart_for(heart_options(params, where), int(params["samples"]))
    return {}

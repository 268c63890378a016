"""The heart package's options (cow_interfaces.options): the heart section of a scenario, with
every default written here once."""
from __future__ import annotations

from dataclasses import dataclass

from cow_interfaces.options import build, option


def _parameters(where, key, v):
    """Overrides of the closed-loop heart's parameters, validated against its defaults."""
    from cow_heart.parameters import heart_parameters

    heart_parameters(v, f"{where}: {key}")
    return v


@dataclass(frozen=True)
class HeartOptions:
    """The 0D heart–pulmonary circulation (Eq 3–4, Appendix A) or a prescribed P_ao(t)."""

    mode: str = option("model", "prescribed | model (closed-loop heart, Eq 3–4, App. A)",
                       choices=("prescribed", "model"))
    period_s: float = option(1.0, "cardiac period", lo=0.2, hi=3.0, kind=float, unit="s")
    waveform: str | None = option(None, "prescribed: CSV time_s,pressure_mmHg (null: the "
                                  "shipped 120/80 waveform)", nullable=True, path=True)
    mean_mmHg: float | None = option(None, "prescribed: rescale the waveform to this mean",
                                     lo=10.0, hi=300.0, kind=float, nullable=True, unit="mmHg")
    parameters: dict | None = option(None, "model: overrides of the heart parameters "
                                     "(cow_heart/parameters.py)", kind="map", nullable=True,
                                     omit_none=True, check=_parameters)
    initial_cerebral_inflow_ml_s: float = option(
        8.0, "model: cerebral inflow before the first exchange with the network", lo=0.0,
        hi=100.0, kind=float, unit="mL/s")


def heart_options(params, where="heart") -> HeartOptions:
    """The typed heart options of a configure command (its heart keys; ``samples`` is the
    run's, not the heart's)."""
    return build(HeartOptions, where, {k: v for k, v in params.items() if k != "samples"},
                 "heart.")

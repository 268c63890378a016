"""The CAM package's options (cow_interfaces.options): the cam section of a scenario, with every
default written here once."""
from __future__ import annotations

from dataclasses import dataclass

from cow_interfaces.errors import ConfigError
from cow_interfaces.options import build, option


def _territories(where, key, v):
    """Per-territory overrides of Table A2, each checked (the territories a network has are
    checked when its beds are built)."""
    from cow_cam.territories import territory_parameters

    for terr, over in v.items():
        territory_parameters(terr, over, f"{where}: cam")
    return v


def _baseline(where, key, v):
    if not isinstance(v, str) or not v:
        raise ConfigError(f"{where}: field '{key}' must be 'auto' or a run directory")
    return v


@dataclass(frozen=True)
class CamOptions:
    """McConnell–Payne cerebral autoregulation at every outlet (Eq 5–6, Table A2)."""

    enabled: bool = option(True, "autoregulation at every outlet (Eq 5–6)", kind=bool)
    tolerance_mmHg: float = option(1e-4, "Eq 6: max |P_out,k − P_out,k−1|", lo=1e-12, hi=10.0,
                                   kind=float, unit="mmHg")
    max_iterations: int = option(100, "Eq 6 iterations per outer iteration at most", lo=1,
                                 hi=100000, kind=int)
    trust_region: float = option(0.2, "max relative flow change per Newton step", lo=1e-3,
                                 hi=10.0, kind=float)
    territories: dict = option({}, "per-territory overrides of Table A2, e.g. RMCA: {G_q: "
                               "0.5}, LACA: {impaired: true}", kind="map", check=_territories)
    baseline: str = option("auto", "set-points Q_0: auto (the baseline anatomy first) or a "
                           "run directory", check=_baseline)


def cam_options(params, where="cam") -> CamOptions:
    """The typed CAM options of a configure command (its cam keys; ``setpoints`` is the
    run's)."""
    return build(CamOptions, where, {k: v for k, v in params.items() if k != "setpoints"},
                 "cam.")

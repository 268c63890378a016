"""The inversion package's options (cow_interfaces.options): the inversion section of a
scenario, with every default written here once."""
from __future__ import annotations

from dataclasses import dataclass

from cow_interfaces.errors import ConfigError
from cow_interfaces.options import build, option, section

SOLVERS = ("CLARABEL", "OSQP", "SCS")


def _pair(lo_ok, text):
    def check(where, key, v):
        if (not isinstance(v, list) or len(v) != 2 or not all(
                isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
                or not lo_ok(v)):
            raise ConfigError(f"{where}: field '{key}' must be [lo, hi] with {text}")
        return [float(x) for x in v]
    return check


@dataclass(frozen=True)
class EnsembleOptions:
    """Appendix B: the ensemble of perturbed inversions."""

    members: int = option(0, "Appendix B ensemble members (0: none)", lo=0, hi=10 ** 6,
                          kind=int)
    eta: list = option([0.05, 0.10], "b' = b(1 + ηξ), η ~ U[lo, hi]",
                       check=_pair(lambda v: 0 <= v[0] <= v[1] <= 1, "0 <= lo <= hi <= 1"))
    seed: int = option(2025, "random seed of the ensemble", lo=0, hi=2 ** 32 - 1, kind=int)
    workers: int = option(2, "worker processes", lo=1, hi=256, kind=int)
    delta_range: list = option([0.01, 100.0], "δ log-uniform in [lo, hi]",
                               check=_pair(lambda v: 0 < v[0] <= v[1], "0 < lo <= hi"))
    sigma_range: list = option([0.01, 100.0], "σ log-uniform in [lo, hi]",
                               check=_pair(lambda v: 0 < v[0] <= v[1], "0 < lo <= hi"))


@dataclass(frozen=True)
class InversionOptions:
    """The DFS path set and the sparse path-flow inversion (Eq 13–16)."""

    enabled: bool = option(True, "path-flow inversion after convergence (Eq 13–16)",
                           kind=bool)
    lambda1: float = option(1.0, "Eq 14 weight of the path starts", lo=0.0, hi=1e6, kind=float)
    lambda2: float = option(1.0, "Eq 14 weight of the path ends", lo=0.0, hi=1e6, kind=float)
    delta: float = option(1e-3, "Eq 15 sparsity weight", lo=0.0, hi=1e6, kind=float)
    sigma: float = option(1e-3, "Eq 15 pumping-cost weight", lo=0.0, hi=1e6, kind=float)
    solver: str = option("CLARABEL", "CLARABEL | OSQP | SCS (falls back to the others)",
                         choices=SOLVERS)
    flow_threshold: float = option(1e-6, "segments below carry no path", lo=0.0, hi=1e3,
                                   kind=float, unit="mL/s")
    max_paths: int = option(200000, "refuse path sets larger than this", lo=1, hi=10 ** 8,
                            kind=int)
    ensemble: EnsembleOptions = section(EnsembleOptions, "Appendix B")


def inversion_options(params, where="inversion") -> InversionOptions:
    """The typed inversion options of a configure command."""
    return build(InversionOptions, where, params, "inversion.")


def validate(params: dict, context: dict, where: str) -> dict:
    """The registry's validation hook of the inversion node: its options (the path set needs
    the converged flows; nothing more can be checked before the run)."""
    inversion_options(params, where)
    return {}

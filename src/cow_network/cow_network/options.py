"""The network package's options (cow_interfaces.options): the anatomy a run builds — its network
file, variant edits, stenoses and collaterals — and the 1D model. Every default and range of
these is written here and only here; the scenario (cow_coordinator.scenario) composes them, the
network node rebuilds them from its configure command, docs/scenarios.md is generated from
them."""
from __future__ import annotations

from dataclasses import dataclass

from cow_interfaces.errors import ConfigError
from cow_interfaces.options import build, items, option, section, unknown_fields


def _network_ref(where, key, v):
    if isinstance(v, dict):             # a network document given in memory (Python API)
        return v
    if not isinstance(v, str) or not v:
        raise ConfigError(f"{where}: field '{key}' must be 'default' or a file path")
    return v


def _edits(where, key, v):
    """The variant's edits, checked for their form (the segments they name are checked
    against the network when it is built: cow_network.variants)."""
    from cow_network.variants import check_edits

    check_edits(v, f"{where}: {key}")
    return v


def _segment_name(where, key, v):
    if not isinstance(v, str) or not v:
        raise ConfigError(f"{where}: field '{key}' must be a segment label or id (got {v!r})")
    return v


@dataclass(frozen=True)
class StenosisOptions:
    """One Young–Tsai stenosis (Eq 11–12)."""

    segment: str = option("", "the stenosed segment: its label (RICA, RP1, …) or id",
                          check=_segment_name, required=True)
    severity_pct: float = option(0.0, "R_s of Eq 12: the loss of lumen DIAMETER, "
                                 "(D_0 − D_s)/D_0", lo=0.0, hi=99.0, kind=float, unit="%",
                                 required=True)
    length_mm: float = option(5.0, "L_s: the stenosis' length (at most the segment's)",
                              lo=1e-3, hi=1000.0, kind=float, unit="mm")


def _links(where, key, v):
    out = []
    for i, ln in enumerate(v):
        if not isinstance(ln, dict):
            raise ConfigError(f"{where}: {key}[{i}] must be {{from: OUTLET, to: OUTLET}} "
                              f"(outlet node ids)")
        unknown_fields(f"{where}: {key}[{i}]", ln, ["from", "to"])
        if set(ln) != {"from", "to"} or not all(isinstance(ln[k], str) for k in ln):
            raise ConfigError(f"{where}: {key}[{i}] must be {{from: OUTLET, to: OUTLET}} "
                              f"(outlet node ids)")
        out.append(dict(ln))
    return out


@dataclass(frozen=True)
class CollateralOptions:
    """Pial (leptomeningeal) collaterals between neighbouring territories' beds
    (cow_network.collaterals; docs/model.md, Collaterals)."""

    grade: int = option(0, "collateral grade 0 (none) … 4 (complete)", lo=0, hi=4, kind=int,
                        required=True)
    length_mm: float = option(20.0, "length of each anastomosis", lo=0.1, hi=500.0,
                              kind=float, unit="mm")
    links: list = option([], "the outlet pairs joined ({from, to} node ids; absent: each "
                         "border zone's nearest outlets)", kind=list, check=_links)

    @property
    def pairs(self) -> tuple:
        return tuple((ln["from"], ln["to"]) for ln in self.links)


@dataclass(frozen=True)
class AnatomyOptions:
    """What the network node builds: the network, its variant edits, stenoses and
    collaterals (the top-level fields of a scenario)."""

    network: str = option("default", "'default' (package data) or a network file (in "
                          "Python also a network document)", path=True, check=_network_ref)
    variant: list = option([], "anatomical edits (docs/network-format.md)", kind=list,
                           check=_edits)
    stenosis: tuple = items(StenosisOptions, "Young–Tsai stenoses: {segment, severity_pct "
                            "(diameter, %), length_mm (default 5)}")
    collaterals: CollateralOptions | None = section(
        CollateralOptions, "pial collaterals: {grade: 0..4, length_mm, links} (absent: none; "
        "docs/model.md, Collaterals)", nullable=True)


#: the two couplings of the 1D segments (docs/model.md): each driven by its 0D nodes, or all
#: one network coupled at its junctions
ONED_MODES = ("segments", "network")


@dataclass(frozen=True)
class OneDOptions:
    """The 1D model (Eq 8–10) and its coupling to the 0D network."""

    REMOVED = {"max_cycles": "the 1D model runs one cycle per outer iteration; "
                             "outer.max_iterations bounds them"}

    enabled: bool = option(True, "1D Navier–Stokes segments coupled to the 0D network "
                           "(Eq 8–10)", kind=bool)
    gamma: float = option(0.5, "Eq 9 relaxation", lo=1e-6, hi=1.0, kind=float)
    tolerance: float = option(0.01, "Eq 10 stopping criterion J_n <", lo=1e-15, hi=1.0,
                              kind=float)
    dx_max_mm: float = option(1.0, "cell length at most", lo=0.01, hi=10.0, kind=float,
                              unit="mm")
    min_cells: int = option(10, "cells per segment at least", lo=2, hi=10000, kind=int)
    cfl: float = option(0.9, "Courant number of the explicit step", lo=0.01, hi=1.0,
                        kind=float)
    tube_law: str = option("paper", "paper (linear in A) | sqrt", choices=("paper", "sqrt"))
    reference: str = option("initial", "tube-law P_0: initial (the 0D pressure at the start) | "
                            "network (the file's reference_pressure)",
                            choices=("initial", "network"))
    mode: str = option("network", "network (the 1D segments one network coupled at its "
                       "junctions, Windkessel beds; docs/model.md) | segments (each 1D segment "
                       "driven by its two 0D nodes, Eq 9 to the 0D network: the paper's "
                       "coupling, purely resistive beds)", choices=ONED_MODES)
    lumped_below_mm: float = option(2.0, "network: a 1D segment shorter than this is a lumped "
                                    "element (R + L) of the network", lo=0.0, hi=100.0,
                                    kind=float, unit="mm")
    taper_max_angle_deg: float = option(
        5.0, "network: a 1D segment whose taper is steeper (wall half-angle, degrees) is a "
        "lumped element (R + L) of the network: a diffuser that steep separates, and the 1D "
        "model's full pressure recovery would run away (docs/model.md)", lo=0.0, hi=90.0,
        kind=float, unit="deg")
    junction: str = option(
        "total", "network: the pressure that is continuous where branches meet — total (P + "
        "ρu²/2; energy is conserved) | static (P; as svOneDSolver and openBF)",
        choices=("total", "static"))
    bed_compliance: str = option(
        "cam", "network: each outlet Windkessel's C — cam (the CAM's arteriolar compliance C_a, "
        "Table A2 split by r³, Eq 5b) | alastruey2007 (the territory's peripheral compliance "
        "of Alastruey et al. 2007, split by r³)", choices=("cam", "alastruey2007"))
    r1_max_fraction: float = option(0.9, "network: an outlet's R₁ (the terminal segment's "
                                    "characteristic impedance) at most this share of its bed",
                                    lo=0.0, hi=0.999, kind=float)
    cycles_max: int = option(8, "network: cycles per outer iteration at most, until periodic",
                             lo=1, hi=1000, kind=int)
    periodic_tolerance: float = option(1e-3, "network: cycle-to-cycle change of the node "
                                       "pressures and flows below which a cycle is periodic",
                                       lo=1e-12, hi=1.0, kind=float)

    @property
    def needs_cam_compliance(self) -> bool:
        """The network node reads /cow/cam/outlet_compliance (the coupled network's outlet
        Windkessels take the CAM's C_a)."""
        return self.enabled and self.mode == "network" and self.bed_compliance == "cam"


def oned_options(params, where="oned") -> OneDOptions:
    """The typed 1D options of a configure command's ``oned`` mapping."""
    return build(OneDOptions, where, params, "oned.")


def anatomy_options(params, where="network") -> AnatomyOptions:
    """The typed anatomy of a configure command (its network, variant, stenosis and
    collaterals keys)."""
    keys = ("network", "variant", "stenosis", "collaterals")
    return build(AnatomyOptions, where, {k: params[k] for k in keys if k in params})

"""Table A2 territory parameters (Payne 2006; McConnell & Payne 2017) and the split over a
territory's outlets.

Units: volume mL, compliance and gain mL/mmHg, resistance mmHg·s/mL, pressure mmHg.

Split (docs/model.md, "CAM split"): outlet j of a territory gets the weight w_j ∝ r_j³ (r_j the
radius of the segment feeding the outlet; Murray's law makes r³ proportional to flow), Σ w_j = 1.
Extensive quantities scale with w_j (V_sa,0, G_q, C_a,0, ΔC_a±) and resistances with 1/w_j
(R_sa,0, R_v). Then Σ_j 1/R_j = 1/R_territory, Σ_j V_j = V_territory, and Eq 5 of an outlet is
w_j times Eq 5 of the territory: at equal pressures and relative flows the parallel outlets
behave exactly as the tabulated territory bed.
"""
from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

from cow_interfaces.errors import ConfigError
from cow_interfaces.labels import ALL_TERRITORIES
from cow_network.network import split_weights

P_V = 5.0      # venous pressure, mmHg (Table A2)
P_IC = 10.0    # intracranial pressure, mmHg (Table A2)
P_H = 108.0    # reference arterial pressure of Table A2, mmHg (reported, not used by Eq 5)


@dataclass(frozen=True)
class BedParameters:
    V_sa0: float      # baseline arteriolar volume, mL
    G_q: float        # flow-feedback gain, mL/mmHg
    C_a0: float       # baseline arteriolar compliance, mL/mmHg
    dC_plus: float    # ΔC_a⁺, dilation range, mL/mmHg
    dC_minus: float   # ΔC_a⁻, constriction range, mL/mmHg
    R_sa0: float      # baseline arteriolar resistance, mmHg·s/mL
    R_v: float        # venous resistance, mmHg·s/mL
    P_v: float = P_V
    P_ic: float = P_IC
    impaired: bool = False   # autoregulation off: fixed bed R_sa0 + R_v

    @property
    def R_bed0(self) -> float:
        return self.R_sa0 + self.R_v

    def scaled(self, w: float) -> "BedParameters":
        """The share w of the territory bed (extensive × w, resistances / w)."""
        return replace(self, V_sa0=self.V_sa0 * w, G_q=self.G_q * w, C_a0=self.C_a0 * w,
                       dC_plus=self.dC_plus * w, dC_minus=self.dC_minus * w,
                       R_sa0=self.R_sa0 / w, R_v=self.R_v / w)


TABLE_A2 = {
    "MCA": BedParameters(V_sa0=4.71, G_q=1.18, C_a0=0.08, dC_plus=1.13, dC_minus=0.06,
                         R_sa0=32.60, R_v=12.18),
    "PCA": BedParameters(V_sa0=3.46, G_q=0.87, C_a0=0.06, dC_plus=0.83, dC_minus=0.05,
                         R_sa0=60.50, R_v=22.61),
    "ACA": BedParameters(V_sa0=3.96, G_q=0.99, C_a0=0.07, dC_plus=0.95, dC_minus=0.05,
                         R_sa0=46.31, R_v=17.30),
}

#: the Table A2 row and the demand (bed conductance relative to that row) of each territory
#: type. Table A2 has the ACA, MCA and PCA beds only:
#: * CER (cerebellum: SCA, AICA, PICA outlets): the PCA row at 0.83 of its conductance — the
#:   vertebrals carry about 200 mL/min and the two P2s 108 mL/min (Zarrinkoob et al. 2015), so
#:   the cerebellum takes about 90 mL/min, 45 per side, 0.83 of a PCA territory's 54;
#: * OPH (the ophthalmic artery's bed): the ACA row at 0.20 of its conductance — Zarrinkoob et
#:   al. 2015 measured the ophthalmic artery at 2 % of tCBF per side (14 mL/min), about 0.2 of
#:   an A1's 82 mL/min; the bed is an ACA-type bed scaled to it (calibrate a subject's with
#:   cow calibrate, territory_demand);
#: * ECA (the external carotid's bed, outside the brain): not autoregulated — the network file
#:   gives each of its outlets a fixed model (the loader requires one); the ACA row stands in
#:   for the fields a fixed bed does not use.
TERRITORY_TYPES = {"ACA": ("ACA", 1.0), "MCA": ("MCA", 1.0), "PCA": ("PCA", 1.0),
                   "CER": ("PCA", 0.83), "OPH": ("ACA", 0.20), "ECA": ("ACA", 1.0)}

OVERRIDABLE = ("V_sa0", "G_q", "C_a0", "dC_plus", "dC_minus", "R_sa0", "R_v", "P_v", "P_ic",
               "impaired")


def territory_parameters(territory: str, overrides: dict | None = None,
                         where: str = "cam", demand: float = 1.0) -> BedParameters:
    """The bed of a territory: its type's Table A2 row (RACA → ACA, …; TERRITORY_TYPES) at
    the type's demand times ``demand`` (the network file's), with validated scenario
    overrides."""
    if territory not in ALL_TERRITORIES:
        raise ConfigError(f"{where}: unknown territory {territory!r}")
    row, type_demand = TERRITORY_TYPES[territory[1:]]
    base = TABLE_A2[row]
    d = type_demand * demand
    if d != 1.0:
        base = base.scaled(d)
    if not overrides:
        return base
    if not isinstance(overrides, dict):
        raise ConfigError(f"{where}.territories.{territory}: must be a mapping")
    changes = {}
    for key, val in overrides.items():
        if key not in OVERRIDABLE:
            raise ConfigError(f"{where}.territories.{territory}: unknown parameter {key!r} "
                              f"(allowed: {', '.join(OVERRIDABLE)})")
        if key == "impaired":
            if not isinstance(val, bool):
                raise ConfigError(f"{where}.territories.{territory}.impaired must be true/false")
            changes[key] = val
            continue
        if isinstance(val, bool) or not isinstance(val, (int, float)) or not np.isfinite(val):
            raise ConfigError(f"{where}.territories.{territory}.{key}: must be a number "
                              f"(got {val!r})")
        changes[key] = float(val)
    params = replace(base, **changes)
    check_parameters(params, f"{where}.territories.{territory}")
    return params


def check_parameters(p: BedParameters, where: str):
    for name in ("V_sa0", "R_sa0"):
        if getattr(p, name) <= 0:
            raise ConfigError(f"{where}: {name} must be > 0 (got {getattr(p, name)})")
    for name in ("G_q", "C_a0", "dC_plus", "dC_minus", "R_v"):
        if getattr(p, name) < 0:
            raise ConfigError(f"{where}: {name} must be >= 0 (got {getattr(p, name)})")
    if p.C_a0 - 0.5 * p.dC_minus < 0:
        raise ConfigError(f"{where}: C_a0 - dC_minus/2 = {p.C_a0 - 0.5 * p.dC_minus:.4g} "
                          f"mL/mmHg; the compliance would become negative under constriction")
    if p.P_ic < 0 or p.P_v < 0:
        raise ConfigError(f"{where}: P_v and P_ic must be >= 0 mmHg")


@dataclass
class OutletBeds:
    """Per-outlet bed parameters as arrays (one entry per outlet, topology order)."""

    territory: np.ndarray
    weight: np.ndarray
    V_sa0: np.ndarray
    G_q: np.ndarray
    C_a0: np.ndarray
    dC_plus: np.ndarray
    dC_minus: np.ndarray
    R_sa0: np.ndarray
    R_v: np.ndarray
    P_v: np.ndarray
    P_ic: np.ndarray
    impaired: np.ndarray

    @property
    def R_bed0(self):
        return self.R_sa0 + self.R_v

    def take(self, idx) -> "OutletBeds":
        """The beds of the outlets ``idx`` (an index array), in that order."""
        return OutletBeds(**{f.name: getattr(self, f.name)[idx] for f in fields(OutletBeds)})

    def __len__(self):
        return len(self.weight)


def outlet_beds(territories, radii, overrides: dict | None = None, where: str = "cam",
                weights=None, demand: dict | None = None, models=None) -> OutletBeds:
    """Split each territory's bed over its outlets: by the weights the network file gives
    (``weights[j]``; all of a territory's outlets, or none), else w_j ∝ r_j³ (Murray).
    ``demand``: the network file's conductance scale per territory. ``models[j]``: an outlet's
    model other than the CAM bed — {"kind": "resistance", "R", "P_v"} or {"kind":
    "windkessel", "R1", "C", "R2", "P_v"} (mmHg·s/mL, mL/mmHg, mmHg): a fixed, not
    autoregulated bed R (or R1 + R2 for the cycle mean) to P_v."""
    territories = list(territories)
    radii = np.asarray(radii, dtype=float)
    overrides = overrides or {}
    demand = demand or {}
    weights = list(weights) if weights is not None else [None] * len(territories)
    models = list(models) if models is not None else [None] * len(territories)
    if not isinstance(overrides, dict):
        raise ConfigError(f"{where}.territories: must be a mapping territory → parameters")
    for key in overrides:
        if key not in ALL_TERRITORIES:
            raise ConfigError(f"{where}.territories: unknown territory {key!r}")
    rows = [None] * len(territories)
    split = np.zeros(len(territories))
    for terr in sorted(set(territories)):
        idx = [i for i, t in enumerate(territories) if t == terr]
        given = [weights[i] for i in idx]
        if all(g is None for g in given):
            w = split_weights(radii[idx])
        elif any(g is None for g in given):
            raise ConfigError(f"{where}: territory {terr}: give a weight for every one of its "
                              f"outlets or for none")
        else:
            w = np.asarray(given, float) / float(np.sum(given))
        params = territory_parameters(terr, overrides.get(terr), where,
                                      float(demand.get(terr, 1.0)))
        for i, wi in zip(idx, w):
            rows[i] = params.scaled(wi) if models[i] is None else fixed_bed(models[i], params)
            split[i] = wi
    cols = {f.name: np.array([getattr(r, f.name) for r in rows])
            for f in fields(BedParameters)}
    return OutletBeds(territory=np.array(territories), weight=split, **cols)


def fixed_bed(model: dict, params: BedParameters) -> BedParameters:
    """A not autoregulated outlet: the fixed resistance R (a three-element Windkessel: R1 +
    R2, its cycle-mean resistance) to P_v, as a bed whose R_sa0 + R_v is that resistance."""
    r = model["R"] if model["kind"] == "resistance" else model["R1"] + model["R2"]
    return replace(params, V_sa0=1.0, G_q=0.0, C_a0=0.0, dC_plus=0.0, dC_minus=0.0,
                   R_sa0=float(r), R_v=0.0, P_v=float(model.get("P_v", P_V)), impaired=True)

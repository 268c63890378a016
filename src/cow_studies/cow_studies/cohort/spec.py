"""Cohort specifications (`cow cohort SPEC.yaml`, docs/cohorts.md): a validated
:class:`CohortSpec`, the default CoW variant mix and the default radius variability, with the
sources of their numbers.

A spec is YAML read with ``yaml.safe_load``; unknown keys, wrong types, prevalences that do
not sum to 1, unknown vessel groups and variants that disconnect a territory are one-line
errors naming the file and the field, raised before any subject runs."""
from __future__ import annotations

import copy
import math
import os
from dataclasses import dataclass, field

from cow_interfaces.errors import ConfigError
from cow_interfaces.labels import SEGMENTS
from cow_interfaces.options import unknown_fields

SCHEMA = "cowsim.cohort/1"


def _fetal(side):
    """A fetal-type PCA: the P1 absent, the PCoA enlarged (the shipped fetal_pca scenario)."""
    return [{"remove": f"{side}P1"}, {"scale_radius": {"segment": f"{side}PCoA", "factor": 1.4}}]


#: the variants a mix may name: name → the variant edits (docs/network-format.md) on the base
#: anatomy. The set follows the eleven CoW configurations of Padmos et al. 2022
#: (../shared/ref/padmos2022/CoW_Configurations: a missing vessel has length 0); a missing P1
#: is the fetal type (its PCoA ×1.4, as in the shipped fetal_pca scenario).
VARIANTS = {
    "complete": [],
    "no_ACoA": [{"remove": "ACoA"}],
    "no_RPCoA": [{"remove": "RPCoA"}],
    "no_LPCoA": [{"remove": "LPCoA"}],
    "no_PCoAs": [{"remove": "RPCoA"}, {"remove": "LPCoA"}],
    "no_RA1": [{"remove": "RA1"}],
    "no_LA1": [{"remove": "LA1"}],
    "fetal_R": _fetal("R"),
    "fetal_L": _fetal("L"),
    "no_RPCoA_fetal_L": [{"remove": "RPCoA"}] + _fetal("L"),
    "no_LPCoA_fetal_R": [{"remove": "LPCoA"}] + _fetal("R"),
    "no_ACoA_no_LPCoA": [{"remove": "ACoA"}, {"remove": "LPCoA"}],
}

#: The default mix: Macchi et al. 1996 (Ital J Anat Embryol 101:115, MRA of 100 healthy
#: subjects): classical circle 41 %, three ACAs 9 % and partly fused ACAs 2 % (modelled as
#: complete), PCoA hypoplasia 21 % (side not given: half each side), PCA from the ICA (fetal)
#: 13 % (half each side), no ACoA with a hypoplastic left PCoA 3 %, no PCoA with a fetal PCA
#: 2 % (the other side's, half each way), A1 and P1 hypoplasia together 2 % (as a missing A1,
#: half each side). Their remaining 7 %, seven different combinations, are left out and the
#: rest renormalised (÷ 0.93). A missing A1 or ACoA is rarer there than in larger series; give
#: your own population's mix in the spec.
MACCHI_1996 = {"complete": 0.52, "no_RPCoA": 0.105, "no_LPCoA": 0.105, "fetal_R": 0.065,
               "fetal_L": 0.065, "no_ACoA_no_LPCoA": 0.03, "no_RPCoA_fetal_L": 0.01,
               "no_LPCoA_fetal_R": 0.01, "no_RA1": 0.01, "no_LA1": 0.01}
DEFAULT_MIX = {k: v / sum(MACCHI_1996.values()) for k, v in MACCHI_1996.items()}

#: vessel groups of the radius variability: group → the canonical labels it covers
GROUPS = {"ICA": ("RICA", "LICA"), "VA": ("RVA", "LVA"), "BA": ("BA",), "A1": ("RA1", "LA1"),
          "A2": ("RA2", "LA2"), "ACoA": ("ACoA",), "MCA": ("RMCA", "LMCA"),
          "PCoA": ("RPCoA", "LPCoA"), "P1": ("RP1", "LP1"), "P2": ("RP2", "LP2")}
#: Default coefficients of variation of the radius (log-normal, one draw per vessel and
#: subject). Measured (diameter SD / mean): ICA terminus 3.6 ± 0.4 mm and M1 3.1 ± 0.4 mm (Rai
#: et al. 2013, J NeuroIntervent Surg 5:371, anterior circulation); distal vertebral
#: 2.8 ± 0.6 mm and distal basilar 3.1 ± 0.5 mm (Rai et al. 2013, J NeuroIntervent Surg, posterior
#: circulation). A1, A2, ACoA, PCoA, P1, P2: no SD at hand — 0.20, an assumption (between the
#: measured groups and the wider spread small communicating vessels show); set your own.
DEFAULT_COV = {"ICA": 0.11, "MCA": 0.13, "VA": 0.21, "BA": 0.16, "A1": 0.20, "A2": 0.20,
               "ACoA": 0.20, "PCoA": 0.20, "P1": 0.20, "P2": 0.20}
COV_SOURCES = {"ICA": "Rai 2013 (anterior)", "MCA": "Rai 2013 (anterior)",
               "VA": "Rai 2013 (posterior)", "BA": "Rai 2013 (posterior)"}

STUDY_KINDS = ("stenosis", "autoregulation", "cam")
STUDY_FIELDS = {"stenosis": {"segment", "levels", "bisect", "length_mm"},
                "autoregulation": {"pressures"}, "cam": set()}
DIST_FIELDS = {"mean", "sd", "lo", "hi"}


@dataclass
class Distribution:
    """A normal distribution truncated to [lo, hi] (sd 0: the mean, always)."""
    mean: float
    sd: float
    lo: float
    hi: float


@dataclass
class Study:
    kind: str                       # stenosis | autoregulation | cam
    segment: str | None = None      # stenosis: the stenosed segment's label
    levels: list = field(default_factory=list)   # stenosis severities %, autoregulation MAPs
    bisect: bool = False
    length_mm: float | None = None

    @property
    def name(self) -> str:
        return f"stenosis:{self.segment}" if self.kind == "stenosis" else self.kind


@dataclass
class CohortSpec:
    """A validated cohort spec; ``path`` is the file it came from (relative paths in it are
    relative to its directory)."""
    subjects: int = 200
    seed: int = 7
    scenario: str = "baseline"
    variants: dict = field(default_factory=lambda: dict(DEFAULT_MIX))
    variant_edits: dict = field(default_factory=lambda: copy.deepcopy(VARIANTS))
    radius_cov: dict = field(default_factory=lambda: dict(DEFAULT_COV))
    heart_rate_bpm: Distribution | None = None
    map_mmHg: Distribution | None = None
    studies: list = field(default_factory=list)
    underperfusion: float = 0.8
    path: str = "<memory>"

    @property
    def data(self) -> dict:
        """The spec as written back to cohort.json (defaults expanded)."""
        def dist(d):
            return None if d is None else {"mean": d.mean, "sd": d.sd, "lo": d.lo, "hi": d.hi}
        return {"subjects": self.subjects, "seed": self.seed, "scenario": self.scenario,
                "variants": dict(self.variants),
                "variant_edits": {k: self.variant_edits[k] for k in self.variants},
                "radius_cov": dict(self.radius_cov), "heart_rate_bpm": dist(self.heart_rate_bpm),
                "map_mmHg": dist(self.map_mmHg), "underperfusion": self.underperfusion,
                "studies": [{"kind": s.kind, "segment": s.segment, "levels": s.levels,
                             "bisect": s.bisect, "length_mm": s.length_mm}
                            for s in self.studies]}


KEYS = ("subjects", "seed", "scenario", "variants", "radius_cov", "heart_rate_bpm", "map_mmHg",
        "studies", "underperfusion")


def _num(where, key, v, lo, hi, integer=False):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ConfigError(f"{where}: field '{key}' must be a number (got {v!r})")
    if integer and float(v) != int(v):
        raise ConfigError(f"{where}: field '{key}' must be an integer (got {v!r})")
    if not lo <= v <= hi:
        raise ConfigError(f"{where}: field '{key}' = {v} outside {lo:g}..{hi:g}")
    return int(v) if integer else float(v)


def _known_keys(where, key, given, allowed):
    """One-line error naming the keys of mapping ``given`` (field ``key``) outside ``allowed``."""
    unknown_fields(where, given, sorted(allowed), f"{key}.", what="key")


def _distribution(where, key, v, lo, hi):
    if v is None:
        return None
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        x = _num(where, key, v, lo, hi)
        return Distribution(x, 0.0, x, x)
    if not isinstance(v, dict):
        raise ConfigError(f"{where}: field '{key}' must be a number or {{mean, sd, lo, hi}}")
    _known_keys(where, key, v, DIST_FIELDS)
    if "mean" not in v:
        raise ConfigError(f"{where}: field '{key}' needs a mean")
    mean = _num(where, f"{key}.mean", v["mean"], lo, hi)
    sd = _num(where, f"{key}.sd", v.get("sd", 0.0), 0.0, hi - lo)
    a = _num(where, f"{key}.lo", v.get("lo", lo), lo, hi)
    b = _num(where, f"{key}.hi", v.get("hi", hi), lo, hi)
    if not a <= mean <= b:
        raise ConfigError(f"{where}: field '{key}': lo <= mean <= hi is required")
    return Distribution(mean, sd, a, b)


def _variants(where, v):
    """(mix name → prevalence, name → edits) from the spec's ``variants``."""
    edits = copy.deepcopy(VARIANTS)
    if v == "default":
        return dict(DEFAULT_MIX), edits
    if v in ("none", "complete"):
        return {"complete": 1.0}, edits
    if not isinstance(v, dict) or not v:
        raise ConfigError(f"{where}: field 'variants' must be 'default', 'none' or a mapping "
                          f"name → prevalence (or → {{prevalence, edits}})")
    mix = {}
    for name, val in v.items():
        key = f"variants.{name}"
        if isinstance(val, dict):
            _known_keys(where, key, val, {"prevalence", "edits"})
            if "edits" in val:
                if not isinstance(val["edits"], list):
                    raise ConfigError(f"{where}: field '{key}.edits' must be a list of "
                                      f"variant edits")
                edits[name] = copy.deepcopy(val["edits"])
            val = val.get("prevalence")
        if name not in edits:
            raise ConfigError(f"{where}: field '{key}': unknown variant (known: "
                              f"{', '.join(VARIANTS)}; or give its edits)")
        mix[str(name)] = _num(where, f"{key}.prevalence" if isinstance(v[name], dict)
                              else key, val, 0.0, 1.0)
    total = sum(mix.values())
    if abs(total - 1.0) > 1e-6:
        raise ConfigError(f"{where}: field 'variants': the prevalences sum to {total:.6g}, "
                          f"not 1")
    return mix, edits


def _radius_cov(where, v):
    if v == "default":
        return dict(DEFAULT_COV)
    if v in ("none", None):
        return {}
    if not isinstance(v, dict):
        raise ConfigError(f"{where}: field 'radius_cov' must be 'default', 'none' or a mapping "
                          f"vessel group → coefficient of variation")
    out = {}
    for g, c in v.items():
        if g not in GROUPS:
            raise ConfigError(f"{where}: field 'radius_cov.{g}': unknown vessel group (known: "
                              f"{', '.join(GROUPS)})")
        out[g] = _num(where, f"radius_cov.{g}", c, 0.0, 1.0)
    return out


def _studies(where, v):
    if v is None:
        return []
    if not isinstance(v, list):
        raise ConfigError(f"{where}: field 'studies' must be a list")
    out = []
    for i, item in enumerate(v):
        w = f"studies[{i}]"
        if not isinstance(item, dict) or len(item) != 1:
            raise ConfigError(f"{where}: field '{w}' must be a mapping with one key of "
                              f"{', '.join(STUDY_KINDS)}")
        (kind, arg), = item.items()
        if kind not in STUDY_KINDS:
            raise ConfigError(f"{where}: field '{w}': unknown study '{kind}' (known: "
                              f"{', '.join(STUDY_KINDS)})")
        arg = {} if arg is None else arg
        if not isinstance(arg, dict):
            raise ConfigError(f"{where}: field '{w}.{kind}' must be a mapping")
        _known_keys(where, f"{w}.{kind}", arg, STUDY_FIELDS[kind])
        s = Study(kind)
        if kind == "stenosis":
            seg = arg.get("segment")
            if not isinstance(seg, str) or not seg:
                raise ConfigError(f"{where}: field '{w}.stenosis.segment' must be a segment "
                                  f"label")
            s.segment = seg
            lv = arg.get("levels")
            if not isinstance(lv, list) or not lv:
                raise ConfigError(f"{where}: field '{w}.stenosis.levels' must be a list of "
                                  f"severities %")
            s.levels = sorted({_num(where, f"{w}.stenosis.levels", x, 0.0, 99.0) for x in lv})
            b = arg.get("bisect", False)
            if not isinstance(b, bool):
                raise ConfigError(f"{where}: field '{w}.stenosis.bisect' must be true or false")
            s.bisect = b
            if arg.get("length_mm") is not None:
                s.length_mm = _num(where, f"{w}.stenosis.length_mm", arg["length_mm"], 0.1,
                                   100.0)
        elif kind == "autoregulation":
            p = arg.get("pressures", [60, 80, 100, 120, 140])
            if not isinstance(p, list) or not p:
                raise ConfigError(f"{where}: field '{w}.autoregulation.pressures' must be a "
                                  f"list of mean pressures, mmHg")
            s.levels = sorted({_num(where, f"{w}.autoregulation.pressures", x, 20.0, 250.0)
                               for x in p})
        out.append(s)
    names = [s.name for s in out]
    if len(set(names)) != len(names):
        raise ConfigError(f"{where}: field 'studies': a study is given twice")
    return out


def parse_spec(doc, path="<memory>") -> CohortSpec:
    """A :class:`CohortSpec` from a parsed YAML document (validated; the base scenario and the
    variants are checked against the network by :func:`check_against_network`)."""
    if not isinstance(doc, dict):
        raise ConfigError(f"{path}: a cohort spec is a mapping (subjects, seed, scenario, ...)")
    unknown_fields(path, doc, list(KEYS))
    spec = CohortSpec(path=path)
    spec.subjects = _num(path, "subjects", doc.get("subjects", 200), 1, 10 ** 7, integer=True)
    spec.seed = _num(path, "seed", doc.get("seed", 7), 0, 2 ** 32 - 1, integer=True)
    spec.scenario = base_scenario(path, doc.get("scenario", "baseline"))
    spec.variants, spec.variant_edits = _variants(path, doc.get("variants", "default"))
    spec.radius_cov = _radius_cov(path, doc.get("radius_cov", "default"))
    spec.heart_rate_bpm = _distribution(path, "heart_rate_bpm", doc.get("heart_rate_bpm"),
                                        30.0, 200.0)
    spec.map_mmHg = _distribution(path, "map_mmHg", doc.get("map_mmHg"), 20.0, 250.0)
    spec.studies = _studies(path, doc.get("studies", []))
    spec.underperfusion = _num(path, "underperfusion", doc.get("underperfusion", 0.8), 0.0, 1.0)
    return spec


def base_scenario(path, scen):
    """A spec's field 'scenario': a shipped scenario's name, or a file (relative to the spec's
    directory) — the file's path if there is one, else the name (load_scenario checks it)."""
    if not isinstance(scen, str) or not scen:
        raise ConfigError(f"{path}: field 'scenario' must be a scenario name or file")
    base = os.path.dirname(os.path.abspath(path)) if path != "<memory>" else os.getcwd()
    cand = scen if os.path.isabs(scen) else os.path.join(base, scen)
    return cand if os.path.isfile(cand) else scen


def read_spec_document(path, what):
    """The parsed YAML of a spec file (``what``: 'cohort' or 'sensitivity'), one-line errors."""
    from cow_coordinator.scenario import read_document

    if not os.path.isfile(path):
        raise ConfigError(f"{path}: {what} spec not found")
    return read_document(path)


def read_spec(path) -> CohortSpec:
    return parse_spec(read_spec_document(path, "cohort"), path)


def check_against_network(spec, scen, net):
    """Every variant of non-zero prevalence applies to the base network and leaves every
    territory connected; every stenosis study's segment exists in the base network."""
    from cow_network.variants import apply_variant

    territories = {k.territory for k in net.sinks}
    for name, p in spec.variants.items():
        if p <= 0:
            continue
        edits = list(scen.variant) + spec.variant_edits[name]
        edited = apply_variant(net, edits, f"{spec.path}: variant '{name}'")
        lost = territories - {k.territory for k in edited.sinks}
        if lost:
            raise ConfigError(f"{spec.path}: variant '{name}' disconnects territory "
                              f"{', '.join(sorted(lost))}")
    for s in spec.studies:
        if s.kind == "stenosis" and not net.has_segment(s.segment):
            raise ConfigError(f"{spec.path}: field 'studies': segment '{s.segment}' is not in "
                              f"network '{net.name}'")


def varied_labels(spec, net):
    """(label, group) of the base network's segments whose radius the cohort varies."""
    present = {s.label for s in net.segments if s.label}
    return [(lab, g) for g, labs in GROUPS.items() if g in spec.radius_cov
            for lab in labs if lab in present and lab in SEGMENTS]

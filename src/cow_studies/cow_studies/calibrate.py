"""Calibration of a network to measured flows (`cow calibrate`; docs/own-anatomy.md).

Weighted least squares (scipy.optimize.least_squares, with bounds) of named parameters against
target flows: residual_i = (model_i − value_i) / sd_i, each model evaluation a run of the
scenario through the in-process loop (CAM on or off, 1D on or off, as the scenario says).
Positive parameters are fitted in log space. The result: the calibrated network document and
scenario (which `cow run` takes as they are), the fitted values with standard errors from the
Jacobian J of the weighted residuals at the fit (the targets' SDs being the measurement
errors), every target's residual z, J's singular values, rank and condition number, and a
warning naming each parameter the targets cannot identify.

Identifiability comes from J, never from the fit's cost (with more parameters than the targets
determine, a cost of 0 is reached along a whole family of parameter sets). With the SVD
J = U S Vᵀ, the covariance of the fitted parameters is V S⁻² Vᵀ over the directions J sees
(singular values above :data:`RANK_TOL` of the largest); a parameter that takes part in a
direction J misses (|V_ik| ≥ :data:`NULL_LOAD` there) has an infinite standard error and
cannot be identified, and one whose relative standard error (SE/|value|; the SE of its log
for a log-space parameter) exceeds :data:`RSE_MAX` is not identified by the data either. More
parameters than the rank of J — in particular more than the targets — is a warning naming how
many combinations the targets leave undetermined.

Targets (CSV ``target,value,sd,unit``): a target is a segment label (canonical or the
network's own), a territory name, or ``tCBF`` (the four inlets' sum); the unit is ``mL/min``
(absolute), ``mL/s``, or ``%`` — a share of the inlets' sum for an inlet, of the six
territories' sum for a territory, of the six outlet vessels' sum for an outlet vessel (ACA,
MCA, PCA each side; as in the Zarrinkoob comparison).

Parameters (``--params``; a family name means one per source or territory):

* ``inlet_resistance[:SOURCE]`` — a proximal 0D resistance in series with each inflow source
  (mmHg·s/mL; inserted upstream of the source as segment ``prox_<SOURCE>``);
* ``territory_demand[:TERRITORY]`` — the scale of a territory's bed conductance against Table A2
  (its resistances divided, its volumes and compliances multiplied by it; the network file's
  ``territories``);
* ``distal_length_ratio[:TERRITORY]`` — the scale of the lengths of a territory's distal tree
  (the unlabelled segments whose outlets all belong to it);
* ``radius:LABEL`` — a segment's radius, mm (a taper is scaled with it).

Keys joined by ``+`` make one parameter that acts on each of them (``territory_demand:RACA+LACA``:
one demand for both anterior territories; ``radius:RVA+LVA``: one radius for both vertebrals).
"""
from __future__ import annotations

import copy
import csv
import json
import math
import os
from dataclasses import dataclass, field

import numpy as np

from cow_interfaces.errors import ConfigError
from cow_interfaces.labels import TERRITORIES

UNITS = ("mL/min", "mL/s", "%")
FAMILIES = ("inlet_resistance", "territory_demand", "distal_length_ratio", "radius")
#: the outlet vessels of the share (Zarrinkoob comparison: ACA at A2, MCA at M1, PCA at P2)
OUTLET_VESSELS = ("RA2", "LA2", "RMCA", "LMCA", "RP2", "LP2")


class CalibrationError(ConfigError):
    pass


@dataclass
class Target:
    name: str
    value: float
    sd: float
    unit: str

    def model(self, summary, flows_ml_s):
        """The model's value of this target in its unit."""
        terr = {t: v["mean_flow_ml_s"] for t, v in summary["territories"].items()}
        if self.name == "tCBF":
            q = sum(flows_ml_s[s] for s in summary["_sources"])
        elif self.name in terr:
            q = terr[self.name]
        else:
            q = flows_ml_s[self.name]
        if self.unit == "mL/min":
            return 60.0 * q
        if self.unit == "mL/s":
            return q
        if self.name in summary["_sources"]:
            den = sum(flows_ml_s[s] for s in summary["_sources"])
        elif self.name in terr:
            den = sum(terr.get(t, 0.0) for t in TERRITORIES)
        else:
            den = sum(max(flows_ml_s.get(v, 0.0), 0.0) for v in OUTLET_VESSELS)
        return 100.0 * q / den


def read_targets(path, known_segments, known_territories):
    """Targets of a CSV file; one-line errors naming the file, line and problem."""
    if not os.path.isfile(path):
        raise CalibrationError(f"{path}: file not found")
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    if not rows or not {"target", "value", "sd", "unit"} <= set(rows[0]):
        raise CalibrationError(f"{path}: header must be target,value,sd,unit")
    out = []
    for i, r in enumerate(rows, 2):
        name = (r["target"] or "").strip()
        unit = (r["unit"] or "").strip()
        if name != "tCBF" and name not in known_segments and name not in known_territories:
            raise CalibrationError(f"{path}: line {i}: target {name!r} is neither a segment "
                                   f"label of the network nor a territory (nor tCBF)")
        if unit not in UNITS:
            raise CalibrationError(f"{path}: line {i}: unit {unit!r} not one of "
                                   f"{', '.join(UNITS)}")
        if unit == "%" and name == "tCBF":
            raise CalibrationError(f"{path}: line {i}: tCBF has no share (use mL/min)")
        try:
            value, sd = float(r["value"]), float(r["sd"])
        except (TypeError, ValueError):
            raise CalibrationError(f"{path}: line {i}: value and sd must be numbers") from None
        if not (math.isfinite(value) and math.isfinite(sd) and sd > 0):
            raise CalibrationError(f"{path}: line {i}: value must be finite and sd > 0")
        out.append(Target(name, value, sd, unit))
    if not out:
        raise CalibrationError(f"{path}: no targets")
    return out


# ---------------------------------------------------------------------------- parameters
@dataclass
class Parameter:
    name: str            # e.g. territory_demand:RMCA
    family: str
    key: str             # the source, territory or segment label it acts on ("A+B": each)
    initial: float
    lower: float
    upper: float
    unit: str
    log: bool = True     # fitted in log space (positive quantities)


def distal_tree(doc, territory):
    """Segment ids of a territory's distal tree: the 1D segments without a canonical label
    all of whose downstream outlets belong to the territory."""
    from cow_interfaces.labels import SEGMENTS

    terr = {k["node"]: k["territory"] for k in doc["sinks"]}
    out_of = {}
    for s in doc["segments"]:
        out_of.setdefault(s["from"], []).append(s)
    memo = {}

    def below(node):
        if node not in memo:
            memo[node] = set()
            found = {terr[node]} if node in terr else set()
            for s in out_of.get(node, ()):
                found |= below(s["to"])
            memo[node] = found
        return memo[node]
    return [s["id"] for s in doc["segments"]
            if s.get("model", "1d") == "1d" and s.get("label") not in SEGMENTS
            and below(s["to"]) == {territory}]


def parameters(specs, doc):
    """The parameters named by ``specs`` (a family name expands to one per source or
    territory) for the network document ``doc``; one-line errors for unknown names."""
    inflow = _source_inflow(doc)
    sources = list(inflow)
    territories = list(dict.fromkeys(k["territory"] for k in doc["sinks"]))
    out = []
    for spec in specs:
        family, _, key = spec.partition(":")
        if family not in FAMILIES:
            known = ", ".join(f"{f}[:KEY]" if f != "radius" else "radius:LABEL" for f in FAMILIES)
            raise CalibrationError(f"--params: unknown parameter {spec!r} (known: {known})")
        if family == "radius":
            if not key:
                raise CalibrationError("--params: radius needs a segment label (radius:LABEL)")
            r = [float(_equivalent_mm(_segment(doc, k), _segment(doc, k).get("radius")))
                 for k in key.split("+")]
            r0 = float(np.mean(r))
            out.append(Parameter(spec, family, key, r0, 0.2 * r0, 5.0 * r0, "mm"))
            continue
        keys = [key] if key else (
            [s for s in sources if inflow[s].get("kind") != "flow"]
            if family == "inlet_resistance" else territories)
        for k in keys:
            name = f"{family}:{k}"
            for part in k.split("+"):
                _check_key(family, name, part, doc, sources, territories)
            if family == "inlet_resistance":
                r_p = [inflow[part].get("R_proximal") for part in k.split("+")]
                if all(r is None for r in r_p):
                    out.append(Parameter(name, family, k, 0.01, 1e-5, 100.0, "mmHg*s/mL"))
                elif any(r is None for r in r_p):
                    raise CalibrationError(f"--params {name}: joins a heart-fed source and "
                                           f"one with a prescribed pressure")
                else:                       # the prescribed pressure's proximal resistance
                    r0 = float(np.mean(r_p))
                    out.append(Parameter(name, family, k, r0, r0 / 100, r0 * 100,
                                         "file's resistance unit"))
            else:
                init = float(np.mean([float((doc.get("territories") or {}).get(t, {}).get(
                    "demand", 1.0)) for t in k.split("+")])) \
                    if family == "territory_demand" else 1.0
                out.append(Parameter(name, family, k, init, 0.05, 20.0, "1"))
    names = [p.name for p in out]
    dup = next((n for n in names if names.count(n) > 1), None)
    if dup:
        raise CalibrationError(f"--params: {dup} is given twice")
    if not out:
        raise CalibrationError("--params: no parameters")
    return out


def _check_key(family, name, key, doc, sources, territories):
    if family == "inlet_resistance":
        if key not in sources:
            raise CalibrationError(f"--params {name}: {key!r} is not a source of the "
                                   f"network ({', '.join(sources)})")
        if _source_inflow(doc)[key].get("kind") == "flow":
            raise CalibrationError(f"--params {name}: source {key} has a prescribed flow (an "
                                   f"inlet resistance does not change it)")
        return
    if key not in territories:
        raise CalibrationError(f"--params {name}: {key!r} is not a territory of the network "
                               f"({', '.join(territories)})")
    if family == "distal_length_ratio" and not distal_tree(doc, key):
        raise CalibrationError(f"--params {name}: territory {key} has no distal tree (no "
                               f"unlabelled segments that feed only it)")


def _source_inflow(doc) -> dict:
    """Source label (or id) → its inflow condition mapping ({} for the heart)."""
    out = {}
    for entry in doc["sources"]:
        key, cond = (entry["segment"], entry.get("inflow") or {}) if isinstance(entry, dict) \
            else (entry, {})
        out[_segment(doc, key).get("label") or key] = cond
    return out


def _segment(doc, key):
    for s in doc["segments"]:
        if s["id"] == key or s.get("label") == key:
            return s
    raise CalibrationError(f"--params: segment {key!r} is not in network '{doc['name']}'")


def _equivalent_mm(seg, r):
    if "radii" not in seg:
        return r
    from cow_network.taper import equivalent_radius
    return equivalent_radius(seg["radii"])


def apply(doc, params, values):
    """The network document with the parameters at ``values`` (a new document)."""
    out = copy.deepcopy(doc)
    for p, v in zip(params, values):
        for key in p.key.split("+"):
            _apply_one(doc, out, p.family, key, float(v))
    return out


def _apply_one(doc, out, family, key, v):
    from cow_network.loader import FORMAT_2

    if family == "territory_demand":
        out["format"] = FORMAT_2
        out.setdefault("territories", {}).setdefault(key, {})["demand"] = v
    elif family == "distal_length_ratio":
        base = {s["id"]: s for s in doc["segments"]}
        ids = set(distal_tree(doc, key))
        for s in out["segments"]:
            if s["id"] in ids:
                s["length"] = base[s["id"]]["length"] * v
                if "radii" in s:
                    s["radii"] = [[a * v, r] for a, r in base[s["id"]]["radii"]]
    elif family == "radius":
        s = _segment(out, key)
        if "radii" in s:
            f = v / _equivalent_mm(s, None)
            s["radii"] = [[a, r * f] for a, r in s["radii"]]
        else:
            if "radius_to" in s:
                s["radius_to"] *= v / s["radius"]
            s["radius"] = v
    elif family == "inlet_resistance":
        _inlet_resistance(out, key, v)


def _inlet_resistance(out, key, v):
    """Set source ``key``'s inlet resistance to v: a prescribed pressure's R_proximal, else a
    0D segment inserted before the source (made on the first call)."""
    entry = next((e for e in out["sources"] if isinstance(e, dict)
                  and (_segment(out, e["segment"]).get("label") or e["segment"]) == key), None)
    if entry is not None and (entry.get("inflow") or {}).get("kind") == "pressure":
        entry["inflow"]["R_proximal"] = v
        return
    ids = [e["segment"] if isinstance(e, dict) else e for e in out["sources"]]
    src = next(s for s in out["segments"] if (s["id"] in ids or s.get("label") in ids)
               and (s.get("label") or s["id"]) == key)
    prox = f"prox_{key}"
    node = f"{src['from']}_{prox}"
    seg = next((s for s in out["segments"] if s["id"] == prox), None)
    if seg is None:
        xyz = next(n.get("xyz", [0, 0, 0]) for n in out["nodes"] if n["id"] == src["from"])
        out["nodes"].append({"id": node, "xyz": list(xyz)})
        seg = {"id": prox, "from": src["from"], "to": node, "length": 1.0, "radius": 5.0,
               "model": "0d", "note": "proximal inlet resistance (cow calibrate)"}
        out["segments"].insert(out["segments"].index(src), seg)
        src["from"] = node
    seg["resistance"] = v


# ---------------------------------------------------------------------------- the fit
@dataclass
class Calibration:
    """The result of :func:`calibrate`: the fitted parameters (values, standard errors),
    every target's model value and residual z, the calibrated network document and scenario,
    the condition number of the Jacobian, warnings (unidentifiable parameters), and
    least_squares' status and message."""

    parameters: list
    values: np.ndarray
    se: np.ndarray
    targets: list
    initial_model: np.ndarray
    model: np.ndarray
    network: dict
    scenario: object
    condition_number: float
    identifiable: list
    warnings: list = field(default_factory=list)
    singular_values: np.ndarray | None = None   # of J, largest first, padded with 0s
    rank: int = 0                               # directions of parameter space J sees
    rse: np.ndarray | None = None               # relative standard errors
    cost: float = 0.0
    evaluations: int = 0
    status: int = 0
    message: str = ""

    @property
    def z(self):
        return (self.model - np.array([t.value for t in self.targets])) / np.array(
            [t.sd for t in self.targets])

    def table(self):
        import pandas as pd

        return pd.DataFrame([{"parameter": p.name, "initial": p.initial, "value": v, "se": e,
                              "rse": r, "lower": p.lower, "upper": p.upper, "unit": p.unit,
                              "identifiable": ok}
                             for p, v, e, r, ok in zip(self.parameters, self.values, self.se,
                                                       self.rse, self.identifiable)]
                            ).set_index("parameter")


def _evaluate(scen, doc, params, targets, values):
    from cow_coordinator.api import simulate

    res = simulate(scen.replace(network=apply(doc, params, values)), figures=False)
    if not res.ok:
        at = ", ".join(f"{p.name}={v:.4g}" for p, v in zip(params, values))
        raise CalibrationError(f"calibrate: the run at {at} {res.status}: {res.message}")
    flows = {s: q for s, q in zip(res.segments["label"], res.segments["mean_flow_ml_s"]) if s}
    flows.update(zip(res.segments.index, res.segments["mean_flow_ml_s"]))
    summ = dict(res.summary)
    summ["_sources"] = [s["label"] for s in res.record.topology["sources"]]
    return np.array([t.model(summ, flows) for t in targets])


def calibrate(scenario, targets_csv, specs, max_evaluations=400, stream=None) -> Calibration:
    """Fit the parameters ``specs`` of ``scenario`` (a Scenario, name or path) to the targets
    of ``targets_csv``; see the module docstring."""
    import scipy.optimize as so

    from cow_network.build import network_document
    from cow_coordinator.scenario import load_scenario
    from cow_network.loader import to_document

    scen = load_scenario(scenario)
    _, path, net = network_document(scen.network, scen.path)
    doc = to_document(net)                    # mm, mmHg·s/mL: what the parameters act on
    known = {s.label for s in net.segments if s.label} | {s.id for s in net.segments}
    targets = read_targets(targets_csv, known, {k.territory for k in net.sinks})
    params = parameters(specs, doc)
    x0 = np.array([math.log(p.initial) if p.log else p.initial for p in params])
    lo = np.array([math.log(p.lower) if p.log else p.lower for p in params])
    hi = np.array([math.log(p.upper) if p.log else p.upper for p in params])
    value = np.array([t.value for t in targets])
    sd = np.array([t.sd for t in targets])
    to_values = lambda x: np.array([math.exp(v) if p.log else v      # noqa: E731
                                    for p, v in zip(params, x)])
    calls = [0]

    def residual(x):
        calls[0] += 1
        m = _evaluate(scen, doc, params, targets, to_values(x))
        if stream is not None and calls[0] % 10 == 1:
            stream.write(f"  calibrate: evaluation {calls[0]}, cost "
                         f"{0.5 * float(np.sum(((m - value) / sd) ** 2)):.4g}\n")
            stream.flush()
        return (m - value) / sd

    r0 = residual(x0)
    initial_model = r0 * sd + value
    fit = so.least_squares(residual, x0, bounds=(lo, hi), x_scale=1.0, diff_step=1e-4,
                           max_nfev=max_evaluations, method="trf")
    x = fit.x
    values = to_values(x)
    ident = identifiability(fit.jac, params, values)
    model = fit.fun * sd + value
    out_doc = apply(doc, params, values)
    cal = Calibration(params, values, ident["se"], targets, initial_model, model, out_doc,
                      scen.replace(network=out_doc), ident["condition_number"],
                      ident["identifiable"], ident["warnings"],
                      singular_values=ident["singular_values"], rank=ident["rank"],
                      rse=ident["rse"], cost=float(fit.cost), evaluations=calls[0],
                      status=int(fit.status), message=str(fit.message))
    return cal


#: singular values of J below this share of the largest are directions the targets miss
RANK_TOL = 1e-6
#: a parameter with at least this share of a missed direction (its component in the unit
#: vector V_i) cannot be identified
NULL_LOAD = 0.1
#: a relative standard error above this: the data do not identify the parameter
RSE_MAX = 0.5


def identifiability(J, params, values) -> dict:
    """What J (weighted residuals × fitted coordinates, at the fit) says of the parameters:
    per parameter its standard error (in its unit; inf where J misses a direction it is part
    of), relative standard error and whether it is identifiable; J's singular values (padded
    with zeros to the number of parameters), rank and condition number; and the warnings (see
    the module docstring)."""
    n_t, n_p = J.shape
    _, s, vt = np.linalg.svd(J, full_matrices=True)
    s = np.concatenate([s, np.zeros(n_p - len(s))])
    rank = int(np.sum(s > RANK_TOL * s[0])) if n_p and s[0] > 0 else 0
    seen, missed = vt[:rank], vt[rank:]
    var = (seen ** 2 / s[:rank, None] ** 2).sum(axis=0)
    in_null = (np.abs(missed) >= NULL_LOAD).any(axis=0) if len(missed) else np.zeros(n_p, bool)
    se_fit = np.where(in_null, np.inf, np.sqrt(var))
    se = np.array([v * e if p.log else e for p, v, e in zip(params, values, se_fit)])
    rse = np.array([e if p.log else e / abs(v) if v != 0 else np.inf
                    for p, v, e in zip(params, values, se_fit)])
    ok = [bool(not nl and r <= RSE_MAX) for nl, r in zip(in_null, rse)]
    warnings = []
    if rank < n_p:
        warnings.append(f"underdetermined: {n_p} parameters against {n_t} targets (J has rank "
                        f"{rank}): {n_p - rank} combination{'s' if n_p - rank > 1 else ''} of "
                        f"the parameters {'are' if n_p - rank > 1 else 'is'} not determined by "
                        f"the targets, and a fit of cost ~0 says nothing of them; give more "
                        f"independent targets or fewer parameters (one parameter for several "
                        f"keys: KEY1+KEY2)")
    for direction in missed:
        members = [k for k in np.flatnonzero(np.abs(direction) >= NULL_LOAD)]
        if len(members) >= 2:
            warnings.append(f"{', '.join(params[k].name for k in members)} cannot be told "
                            f"apart by these targets (they move the model together)")
        elif members:
            warnings.append(f"{params[members[0]].name} cannot be identified from these "
                            f"targets: they do not depend on it")
    for k, p in enumerate(params):
        if not in_null[k] and rse[k] > RSE_MAX:
            warnings.append(f"{p.name} is not identified by these targets: relative standard "
                            f"error {100 * rse[k]:.0f} % (> {100 * RSE_MAX:.0f} %)")
    cond = float(s[0] / s[-1]) if n_p and s[-1] > 0 else math.inf
    return {"se": se, "rse": rse, "identifiable": ok, "singular_values": s, "rank": rank,
            "condition_number": cond, "warnings": warnings}


# ---------------------------------------------------------------------------- outputs, CLI
def write(cal: Calibration, out_dir: str):
    """DIR/network.json, DIR/scenario.yaml (runs as it is), DIR/parameters.csv,
    DIR/targets.csv, DIR/calibration.json — each written whole or not at all."""
    import yaml

    os.makedirs(out_dir, exist_ok=True)
    net_path = os.path.join(out_dir, "network.json")
    scen = cal.scenario
    data = {"name": f"{scen.name}_calibrated", **scen.data, "network": "network.json"}
    files = {
        "network.json": json.dumps(cal.network, indent=1) + "\n",
        "scenario.yaml": "# calibrated by cow calibrate (calibration.json)\n"
                         + yaml.safe_dump(data, sort_keys=False),
        "parameters.csv": cal.table().to_csv(),
        "targets.csv": _targets_csv(cal),
        "calibration.json": json.dumps({
            "scenario": scen.name, "status": cal.status, "message": cal.message,
            "cost": cal.cost, "evaluations": cal.evaluations,
            "condition_number": _finite(cal.condition_number), "rank": cal.rank,
            "singular_values": [float(x) for x in cal.singular_values],
            "warnings": cal.warnings,
            "parameters": [{"name": p.name, "initial": p.initial, "value": float(v),
                            "se": _finite(e), "rse": _finite(r), "unit": p.unit,
                            "identifiable": ok}
                           for p, v, e, r, ok in zip(cal.parameters, cal.values, cal.se,
                                                     cal.rse, cal.identifiable)],
            "targets": [{"target": t.name, "unit": t.unit, "value": t.value, "sd": t.sd,
                         "model_initial": float(a), "model": float(b), "z": float(z)}
                        for t, a, b, z in zip(cal.targets, cal.initial_model, cal.model,
                                              cal.z)]}, indent=1) + "\n"}
    for name, text in files.items():
        tmp = os.path.join(out_dir, f".{name}.tmp-{os.getpid()}")
        with open(tmp, "w") as f:
            f.write(text)
        os.replace(tmp, os.path.join(out_dir, name))
    return net_path


def _finite(x):
    """A number for JSON: None for an infinite or undefined one (an unidentifiable SE)."""
    return float(x) if math.isfinite(x) else None


def _targets_csv(cal):
    rows = ["target,unit,value,sd,model_initial,model,z"]
    for t, a, b, z in zip(cal.targets, cal.initial_model, cal.model, cal.z):
        rows.append(f"{t.name},{t.unit},{t.value:g},{t.sd:g},{a:.6g},{b:.6g},{z:.4g}")
    return "\n".join(rows) + "\n"


def add_args(p):
    p.add_argument("scenario", help="scenario name or YAML path (its network is calibrated)")
    p.add_argument("--targets", required=True, help="CSV target,value,sd,unit")
    p.add_argument("--params", required=True,
                   help="comma-separated: inlet_resistance[:SOURCE], territory_demand[:T], "
                        "distal_length_ratio[:T], radius:LABEL")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--max-evaluations", type=int, default=400)
    p.add_argument("--quiet", action="store_true")


def cmd(args):
    import sys

    specs = [s.strip() for s in args.params.split(",") if s.strip()]
    cal = calibrate(args.scenario, args.targets, specs, args.max_evaluations,
                    None if args.quiet else sys.stderr)
    write(cal, args.out)
    print(f"calibrated {len(cal.parameters)} parameters to {len(cal.targets)} targets in "
          f"{cal.evaluations} runs: cost {cal.cost:.4g}; J: rank {cal.rank} of "
          f"{len(cal.parameters)}, condition number {cal.condition_number:.3g}")
    print(cal.table()[["value", "se", "rse", "unit", "identifiable"]].to_string())
    for w in cal.warnings:
        sys.stderr.write(f"cow: warning: {w}\n")
    print(f"outputs: {os.path.abspath(args.out)}/ (scenario.yaml, network.json, parameters.csv, "
          f"targets.csv, calibration.json); run it: cow run "
          f"{os.path.join(args.out, 'scenario.yaml')} --out DIR")
    return 0

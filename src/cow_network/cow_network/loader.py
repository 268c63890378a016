"""Strict loader of network files (docs/network-format.md).

Every problem is reported as one line naming the file, the element and the problem, via
:class:`NetworkFileError`; the first problem found stops the load. Files are parsed with
``json`` or ``yaml.safe_load`` only."""
from __future__ import annotations

import json
import math
import os
from collections import defaultdict, deque

from cow_interfaces.errors import ConfigError
from cow_interfaces.labels import ALL_TERRITORIES, EXTRACRANIAL_TERRITORIES, TERRITORIES
from cow_interfaces.options import unknown_fields
from cow_interfaces.units import MMHG_PA, RES_MMHG_S_ML
from cow_network.inlets import InflowError, parse_inflow
from cow_network.network import Network, Segment, Sink
from cow_network.taper import equivalent_radius

FORMAT = "cowsim.network/1"
#: version 2 adds tapered segments (radius_to, radii), per-sink weights and outlet models, and
#: a territories mapping (demand, maps_to; territories beyond the six); version 1 files load
#: as they are
FORMAT_2 = "cowsim.network/2"
FORMATS = (FORMAT, FORMAT_2)
MAX_FILE_BYTES = 50 * 1024 * 1024

LENGTH_UNITS = {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6}
MODULUS_UNITS = {"Pa": 1.0, "kPa": 1e3, "MPa": 1e6}
PRESSURE_UNITS = {"Pa": 1.0, "kPa": 1e3, "mmHg": MMHG_PA}
RESISTANCE_UNITS = {"mmHg*s/mL": 1.0, "Pa*s/m^3": 1.0 / RES_MMHG_S_ML}
COMPLIANCE_UNITS = {"mL/mmHg": 1.0, "m^3/Pa": MMHG_PA * 1e6}
UNIT_TABLES = {"length": LENGTH_UNITS, "radius": LENGTH_UNITS, "coordinates": LENGTH_UNITS,
               "wall_thickness": LENGTH_UNITS, "youngs_modulus": MODULUS_UNITS,
               "pressure": PRESSURE_UNITS, "resistance": RESISTANCE_UNITS,
               "compliance": COMPLIANCE_UNITS}
REQUIRED_UNITS = ("length", "radius", "pressure")

# plausible ranges after conversion to SI: a value outside means a unit mistake
RANGES = {"length": (1e-5, 5.0), "radius": (1e-6, 0.05), "youngs_modulus": (1e3, 1e9),
          "wall_thickness": (1e-7, 0.02)}

TOP_KEYS = {"format", "name", "description", "units", "blood", "reference_pressure",
            "defaults", "aortic_node", "nodes", "segments", "sources", "sinks", "provenance"}
SEGMENT_KEYS = {"id", "from", "to", "length", "radius", "label", "model", "youngs_modulus",
                "wall_thickness", "resistance", "note", "represents"}
NODE_KEYS = {"id", "xyz", "note"}
SINK_KEYS = {"node", "territory", "label"}
V2_SEGMENT_KEYS = {"radius_to", "radii", "network_model"}
V2_SINK_KEYS = {"weight", "model"}
V2_TOP_KEYS = {"territories"}
OUTLET_MODELS = {"cam": (), "resistance": ("R",), "windkessel": ("R1", "C", "R2")}
TERRITORY_KEYS = {"maps_to", "demand"}


class NetworkFileError(ConfigError):
    pass


def read_document(path: str) -> dict:
    """Read a JSON or YAML file with safe parsers; one-line errors."""
    if not os.path.exists(path):
        raise NetworkFileError(f"{path}: file not found")
    if os.path.isdir(path):
        raise NetworkFileError(f"{path}: is a directory, expected a network file")
    if os.path.getsize(path) > MAX_FILE_BYTES:
        raise NetworkFileError(f"{path}: file larger than {MAX_FILE_BYTES // 2**20} MiB")
    try:
        with open(path, "rb") as f:
            raw = f.read()
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise NetworkFileError(f"{path}: not a UTF-8 text file") from None
    except OSError as exc:
        raise NetworkFileError(f"{path}: cannot read ({exc.strerror})") from None
    if path.endswith((".yaml", ".yml")):
        import yaml
        try:
            doc = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            where = f" at line {mark.line + 1}" if mark else ""
            raise NetworkFileError(f"{path}: invalid YAML{where}") from None
    else:
        try:
            doc = json.loads(text, parse_constant=_no_constant)
        except (ValueError, RecursionError) as exc:
            raise NetworkFileError(f"{path}: invalid JSON ({exc})") from None
    return doc


def _no_constant(name):
    raise ValueError(f"{name} is not a number")


def load_network(path: str) -> Network:
    """Load and validate a network file."""
    return parse_network(read_document(path), path)


class _Ctx:
    """Where a load is (the file) and how it fails: one line naming the file and element."""

    def __init__(self, where):
        self.where = where

    def fail(self, element, problem):
        raise NetworkFileError(f"{self.where}: {element}: {problem}" if element
                               else f"{self.where}: {problem}")

    def unknown(self, element, given, valid, extra=""):
        """Fail on keys of ``given`` outside ``valid`` (the valid ones and a close match in
        the message: cow_interfaces.options.unknown_fields)."""
        try:
            unknown_fields(f"{self.where}: {element}" if element else self.where, given,
                           sorted(valid))
        except ConfigError as exc:
            raise NetworkFileError(f"{exc}{extra}") from None


def _number(ctx, element, field, value, positive=True, allow_zero=False):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        ctx.fail(element, f"field '{field}' must be a number (got {value!r})")
    if not math.isfinite(value):
        ctx.fail(element, f"field '{field}' must be finite (got {value!r})")
    if positive and (value < 0 or (value == 0 and not allow_zero)):
        ctx.fail(element, f"field '{field}' must be {'>= 0' if allow_zero else '> 0'} "
                          f"(got {value})")
    return float(value)


def _string(ctx, element, field, value):
    if not isinstance(value, str) or not value.strip():
        ctx.fail(element, f"field '{field}' must be a non-empty string (got {value!r})")
    return value


def parse_network(doc, where: str = "<network>") -> Network:
    """A network from a file's document (docs/network-format.md), section by section; the
    first problem found is a one-line NetworkFileError naming the file and the element."""
    ctx = _Ctx(where)
    v2 = _header(ctx, doc)
    name = _string(ctx, "", "name", doc["name"])
    scale = _units(ctx, doc["units"])
    density, viscosity = _blood(ctx, doc.get("blood", {}) or {})
    p_ref = _number(ctx, "", "reference_pressure", doc.get("reference_pressure", 0.0),
                    positive=False) * scale["pressure"]
    defaults = _defaults(ctx, doc.get("defaults", {}) or {}, scale)
    nodes = _nodes(ctx, doc["nodes"], scale)
    segments = _segments(ctx, doc["segments"], nodes, scale, defaults, v2)
    sources, inflow = _sources(ctx, doc["sources"], segments, scale, v2)
    aortic = _aortic_node(ctx, doc.get("aortic_node"), nodes, segments, sources, inflow, v2)
    sinks = _sinks(ctx, doc["sinks"], nodes, scale, v2)
    territories = _territories(ctx, doc.get("territories"), {k.territory for k in sinks})
    net = Network(name=name, nodes=nodes, segments=segments, aortic_node=aortic,
                  sources=sources, sinks=sinks, density=density, viscosity=viscosity,
                  reference_pressure=p_ref, description=str(doc.get("description", "")),
                  provenance=doc.get("provenance", {}) or {}, source_file=where,
                  territories=territories, inflow=inflow)
    check_topology(net, where)
    return net


def _header(ctx, doc) -> bool:
    """The format (whether it is version 2), the top level's fields and the required ones."""
    if not isinstance(doc, dict):
        ctx.fail("", "top level must be a mapping (object)")
    if doc.get("format") not in FORMATS:
        ctx.fail("", f"field 'format' must be one of {', '.join(FORMATS)} "
                     f"(got {doc.get('format')!r})")
    v2 = doc.get("format") == FORMAT_2
    if not v2 and set(doc) & V2_TOP_KEYS:
        ctx.fail("", f"field 'territories' needs format {FORMAT_2}")
    ctx.unknown("", doc, TOP_KEYS | (V2_TOP_KEYS if v2 else set()))
    for key in ("name", "units", "aortic_node", "nodes", "segments", "sources", "sinks"):
        if key not in doc and not (v2 and key == "aortic_node"):
            ctx.fail("", f"missing field '{key}'")
    return v2


def _units(ctx, units) -> dict:
    """Quantity → factor to SI (coordinates and wall thickness default to length and radius;
    resistance mmHg·s/mL and compliance mL/mmHg, the model's own, by default)."""
    if not isinstance(units, dict):
        ctx.fail("units", "must be a mapping")
    for key in REQUIRED_UNITS:
        if key not in units:
            ctx.fail("units", f"missing unit for '{key}'")
    scale = {}
    for key, val in units.items():
        table = UNIT_TABLES.get(key) if isinstance(key, str) else None
        if table is None:
            ctx.fail("units", f"unknown quantity '{key}'")
        if not isinstance(val, str) or val not in table:
            ctx.fail("units", f"unit '{val}' for {key} not recognised "
                              f"(use one of {', '.join(table)})")
        scale[key] = table[val]
    scale.setdefault("coordinates", scale["length"])
    scale.setdefault("wall_thickness", scale["radius"])
    scale.setdefault("youngs_modulus", None)
    scale.setdefault("resistance", 1.0)
    scale.setdefault("compliance", 1.0)
    return scale


def _blood(ctx, blood):
    """(density kg/m³, viscosity Pa·s), checked against plausible ranges."""
    if not isinstance(blood, dict):
        ctx.fail("blood", "must be a mapping")
    density = _number(ctx, "blood", "density", blood.get("density", 1050.0))
    viscosity = _number(ctx, "blood", "viscosity", blood.get("viscosity", 0.0045))
    if not 500 <= density <= 2000:
        ctx.fail("blood", f"density {density} kg/m^3 out of range 500-2000 (unit mismatch?)")
    if not 1e-4 <= viscosity <= 0.1:
        ctx.fail("blood", f"viscosity {viscosity} Pa*s out of range 1e-4..0.1 (unit mismatch?)")
    return density, viscosity


def _defaults(ctx, defaults, scale):
    """(Young's modulus Pa, wall thickness / radius, model) of the segments that give none."""
    if not isinstance(defaults, dict):
        ctx.fail("defaults", "must be a mapping")
    ctx.unknown("defaults", defaults, {"youngs_modulus", "wall_thickness_ratio", "model"})
    if "youngs_modulus" in defaults and scale["youngs_modulus"] is None:
        ctx.fail("units", "missing unit for 'youngs_modulus'")
    default_e = (_number(ctx, "defaults", "youngs_modulus", defaults["youngs_modulus"])
                 * scale["youngs_modulus"]) if "youngs_modulus" in defaults else 1.6e6
    default_h_ratio = _number(ctx, "defaults", "wall_thickness_ratio",
                              defaults.get("wall_thickness_ratio", 0.25))
    default_model = defaults.get("model", "1d")
    if default_model not in ("1d", "0d"):
        ctx.fail("defaults", f"model must be '1d' or '0d' (got {default_model!r})")
    return default_e, default_h_ratio, default_model


def _nodes(ctx, given, scale) -> dict:
    """Node id → (x, y, z) in mm."""
    if not isinstance(given, list) or not given:
        ctx.fail("nodes", "must be a non-empty list")
    nodes = {}
    for i, nd in enumerate(given):
        el = f"nodes[{i}]"
        if not isinstance(nd, dict):
            ctx.fail(el, "must be a mapping")
        if "id" not in nd:
            ctx.fail(el, "missing field 'id'")
        nid = nd["id"]
        if not isinstance(nid, str) or not nid:
            ctx.fail(el, f"field 'id' must be a non-empty string (got {nid!r})")
        el = f"node '{nid}'"
        ctx.unknown(el, nd, NODE_KEYS)
        if nid in nodes:
            ctx.fail(el, "duplicate node id")
        xyz = nd.get("xyz", [0.0, 0.0, 0.0])
        if not isinstance(xyz, list) or len(xyz) != 3:
            ctx.fail(el, "field 'xyz' must be a list of 3 numbers")
        nodes[nid] = tuple(_number(ctx, el, "xyz", v, positive=False) * scale["coordinates"]
                           * 1e3 for v in xyz)      # stored in mm
    return nodes


def _segments(ctx, given, nodes, scale, defaults, v2) -> list:
    if not isinstance(given, list) or not given:
        ctx.fail("segments", "must be a non-empty list")
    segments, seen, labels = [], set(), {}
    for i, sd in enumerate(given):
        el = f"segments[{i}]"
        if not isinstance(sd, dict):
            ctx.fail(el, "must be a mapping")
        if "id" not in sd:
            ctx.fail(el, "missing field 'id'")
        sid = sd["id"]
        if not isinstance(sid, str) or not sid:
            ctx.fail(el, f"field 'id' must be a non-empty string (got {sid!r})")
        if sid in seen:
            ctx.fail(f"segment '{sid}'", "duplicate segment id")
        seen.add(sid)
        seg = _segment(ctx, f"segment '{sid}'", sid, sd, nodes, scale, defaults, v2)
        if seg.label is not None:
            if seg.label in labels:
                ctx.fail(f"segment '{sid}'", f"label '{seg.label}' already used by segment "
                                             f"'{labels[seg.label]}'")
            labels[seg.label] = sid
        segments.append(seg)
    return segments


def _segment(ctx, el, sid, sd, nodes, scale, defaults, v2) -> Segment:
    """One segment: its nodes, length, radius (or taper), model, label, wall and resistance,
    each checked against a plausible range in SI (a unit mistake shows as one)."""
    default_e, default_h_ratio, default_model = defaults
    v2_only = set(sd) & V2_SEGMENT_KEYS - (V2_SEGMENT_KEYS if v2 else set())
    ctx.unknown(el, sd, SEGMENT_KEYS | (V2_SEGMENT_KEYS if v2 else set()),
                f" ({', '.join(sorted(v2_only))} need format {FORMAT_2})" if v2_only else "")
    for key in ("from", "to", "length"):
        if key not in sd:
            ctx.fail(el, f"missing field '{key}'")
    if "radius" not in sd and "radii" not in sd:
        ctx.fail(el, "missing field 'radius'")
    a, b = sd["from"], sd["to"]
    for key, nid in (("from", a), ("to", b)):
        if not isinstance(nid, str) or nid not in nodes:
            ctx.fail(el, f"field '{key}' names unknown node {nid!r}")
    if a == b:
        ctx.fail(el, f"'from' and 'to' are the same node {a!r}")
    length = _number(ctx, el, "length", sd["length"]) * scale["length"]
    knots = _taper(ctx, el, sd, length, scale)
    radius = (_number(ctx, el, "radius", sd["radius"]) * scale["radius"]
              if knots is None else equivalent_radius(knots))
    for key, val in (("length", length), ("radius", radius)):
        lo, hi = RANGES[key]
        if not lo <= val <= hi:
            ctx.fail(el, f"{key} {val:.4g} m outside the plausible range {lo:g}-{hi:g} m "
                         f"(unit mismatch?)")
    model = sd.get("model", default_model)
    if model not in ("1d", "0d"):
        ctx.fail(el, f"field 'model' must be '1d' or '0d' (got {model!r})")
    label = sd.get("label")
    if label is not None:
        label = _string(ctx, el, "label", label)
    if "youngs_modulus" in sd:
        if scale["youngs_modulus"] is None:
            ctx.fail("units", "missing unit for 'youngs_modulus'")
        e_mod = _number(ctx, el, "youngs_modulus", sd["youngs_modulus"]) \
            * scale["youngs_modulus"]
    else:
        e_mod = default_e
    lo, hi = RANGES["youngs_modulus"]
    if not lo <= e_mod <= hi:
        ctx.fail(el, f"youngs_modulus {e_mod:.4g} Pa outside {lo:g}-{hi:g} Pa "
                     f"(unit mismatch?)")
    if "wall_thickness" in sd:
        h = _number(ctx, el, "wall_thickness", sd["wall_thickness"]) * scale["wall_thickness"]
        lo, hi = RANGES["wall_thickness"]
        if not lo <= h <= hi:
            ctx.fail(el, f"wall_thickness {h:.4g} m outside {lo:g}-{hi:g} m "
                         f"(unit mismatch?)")
    else:
        h = default_h_ratio * radius
    res = None
    if sd.get("resistance") is not None:
        res = _number(ctx, el, "resistance", sd["resistance"]) * scale["resistance"]
    if knots is not None and "wall_thickness" not in sd:
        h = default_h_ratio * radius
    represents = None
    if sd.get("represents") is not None:
        represents = _string(ctx, el, "represents", sd["represents"])
    net_model = sd.get("network_model")
    if net_model is not None and net_model not in ("1d", "0d"):
        ctx.fail(el, f"field 'network_model' must be '1d' or '0d' (got {net_model!r})")
    return Segment(sid, a, b, length, radius, model, label, e_mod, h, res, knots, represents,
                   net_model)


def _sources(ctx, given, segments, scale, v2):
    """(source segment ids, their prescribed inflow conditions by id)."""
    label_to_id = {s.label: s.id for s in segments if s.label}
    by_id = {s.id: s for s in segments}
    if not isinstance(given, list) or not given:
        ctx.fail("sources", "must be a non-empty list of inflow segment ids or labels")
    sources, inflow = [], {}
    where = ctx.where
    base_dir = os.path.dirname(os.path.abspath(where)) if os.path.exists(where) else "."
    for i, entry in enumerate(given):
        key = entry
        if isinstance(entry, dict):
            if not v2:
                ctx.fail(f"sources[{i}]", f"a source with an inflow condition needs format "
                                          f"{FORMAT_2}")
            ctx.unknown(f"sources[{i}]", entry, {"segment", "inflow"})
            if "segment" not in entry:
                ctx.fail(f"sources[{i}]", "a source mapping has fields 'segment' and 'inflow'")
            key = entry["segment"]
        sid = label_to_id.get(key, key) if isinstance(key, str) else None
        if sid not in by_id:
            ctx.fail(f"sources[{i}]", f"names unknown segment {key!r}")
        if sid in sources:
            ctx.fail(f"sources[{i}]", f"segment {key!r} listed twice")
        sources.append(sid)
        if isinstance(entry, dict) and "inflow" in entry:
            try:
                cond = parse_inflow(entry["inflow"], base_dir, scale["resistance"])
            except InflowError as exc:
                ctx.fail(f"source '{key}'", f"inflow: {exc}")
            if cond is not None:
                inflow[sid] = cond
    return sources, inflow


def _aortic_node(ctx, aortic, nodes, segments, sources, inflow, v2):
    """The node of the heart's pressure: given when a source takes it, null otherwise."""
    by_id = {s.id: s for s in segments}
    heart_fed = [s for s in sources if s not in inflow]
    if aortic is None and v2:
        if heart_fed:
            ctx.fail("aortic_node", f"is null, but source(s) "
                                    f"{', '.join(by_id[s].name for s in heart_fed)} take the "
                                    f"heart's pressure (give them an inflow condition)")
    elif not isinstance(aortic, str) or aortic not in nodes:
        ctx.fail("aortic_node", f"names unknown node {aortic!r}")
    elif not heart_fed:
        ctx.fail("aortic_node", "every source has its own inflow condition: no source uses the "
                                "heart, so aortic_node must be null (and no aortic coupling)")
    return aortic


def _sinks(ctx, given, nodes, scale, v2) -> list:
    if not isinstance(given, list) or not given:
        ctx.fail("sinks", "must be a non-empty list")
    sinks, sink_nodes = [], set()
    for i, kd in enumerate(given):
        el = f"sinks[{i}]"
        if not isinstance(kd, dict):
            ctx.fail(el, "must be a mapping with 'node' and 'territory'")
        v2_only = set(kd) & V2_SINK_KEYS - (V2_SINK_KEYS if v2 else set())
        ctx.unknown(el, kd, SINK_KEYS | (V2_SINK_KEYS if v2 else set()),
                    f" ({', '.join(sorted(v2_only))} need format {FORMAT_2})" if v2_only
                    else "")
        node = kd.get("node")
        if not isinstance(node, str) or node not in nodes:
            ctx.fail(el, f"field 'node' names unknown node {node!r}")
        el = f"sink '{node}'"
        if node in sink_nodes:
            ctx.fail(el, "duplicate sink node")
        sink_nodes.add(node)
        terr = kd.get("territory")
        if terr is None:
            ctx.fail(el, "sink without territory (field 'territory')")
        known = ALL_TERRITORIES if v2 else TERRITORIES
        if terr not in known:
            ctx.fail(el, f"territory {terr!r} is not one of {', '.join(known)}"
                     + ("" if v2 or terr not in ALL_TERRITORIES else f" (it needs format "
                                                                      f"{FORMAT_2})"))
        weight = None
        if "weight" in kd:
            weight = _number(ctx, el, "weight", kd["weight"])
        model = _outlet_model(ctx, el, kd.get("model"), scale)
        if terr in EXTRACRANIAL_TERRITORIES and model is None:
            ctx.fail(el, f"territory {terr} is outside the brain and not autoregulated: give "
                         f"the outlet a fixed model (kind resistance or windkessel)")
        sinks.append(Sink(node, terr, kd.get("label"), weight, model))
    return sinks


def _taper(ctx, el, sd, length, scale):
    """The radius profile [(s m, r m)] of a tapered segment (radius_to: linear from radius;
    radii: [[s, r], …] along it, s from 0 to its length), or None for a uniform one."""
    if "radii" in sd:
        pts = sd["radii"]
        if not isinstance(pts, list) or len(pts) < 2 or not all(
                isinstance(p, list) and len(p) == 2 for p in pts):
            ctx.fail(el, "field 'radii' must be a list of at least two [s, r] pairs")
        knots = [(_number(ctx, el, "radii", p[0], allow_zero=True) * scale["length"],
                  _number(ctx, el, "radii", p[1]) * scale["radius"]) for p in pts]
        s = [k[0] for k in knots]
        if s[0] != 0.0 or any(b <= a for a, b in zip(s, s[1:])):
            ctx.fail(el, "field 'radii': positions s must start at 0 and increase")
        if abs(s[-1] - length) > 1e-6 * length:
            ctx.fail(el, f"field 'radii': the last position {s[-1] / scale['length']:g} is not "
                         f"the segment's length {length / scale['length']:g}")
        knots[-1] = (length, knots[-1][1])
        if "radius" in sd and abs(_number(ctx, el, "radius", sd["radius"]) * scale["radius"]
                                  - knots[0][1]) > 1e-9 * knots[0][1]:
            ctx.fail(el, "field 'radius' differs from the first radius of 'radii'")
        return knots
    if "radius_to" in sd:
        r0 = _number(ctx, el, "radius", sd["radius"]) * scale["radius"]
        r1 = _number(ctx, el, "radius_to", sd["radius_to"]) * scale["radius"]
        return [(0.0, r0), (length, r1)]
    return None


def _outlet_model(ctx, el, model, scale):
    """An outlet's model from the file (None: the CAM bed), in mmHg·s/mL, mL/mmHg, mmHg."""
    if model is None:
        return None
    if not isinstance(model, dict) or model.get("kind") not in OUTLET_MODELS:
        ctx.fail(el, f"field 'model' must be a mapping with kind one of "
                     f"{', '.join(OUTLET_MODELS)}")
    kind = model["kind"]
    if kind == "cam":
        if set(model) - {"kind"}:
            ctx.fail(el, "model kind 'cam' takes no parameters (Table A2 and the scenario's cam)")
        return None
    need = OUTLET_MODELS[kind]
    ctx.unknown(f"{el}: model {kind}", model, {"kind", "P_v", *need})
    out = {"kind": kind}
    for key in need:
        if key not in model:
            ctx.fail(el, f"model {kind}: missing field '{key}'")
        unit = scale["resistance"] if key.startswith("R") else scale["compliance"]
        out[key] = _number(ctx, el, f"model.{key}", model[key]) * unit
    out["P_v"] = 5.0                          # mmHg, Table A2's venous pressure
    if "P_v" in model:
        out["P_v"] = (_number(ctx, el, "model.P_v", model["P_v"], allow_zero=True)
                      * scale["pressure"] / MMHG_PA)
    return out


def _territories(ctx, given, used):
    """The file's territories mapping: per territory maps_to (one of the six or null) and
    demand (the bed's conductance scale)."""
    if given is None:
        return {}
    if not isinstance(given, dict):
        ctx.fail("territories", "must be a mapping territory → {maps_to, demand}")
    out = {}
    for t, v in given.items():
        el = f"territories.{t}"
        if t not in ALL_TERRITORIES:
            ctx.fail(el, f"unknown territory (one of {', '.join(ALL_TERRITORIES)})")
        if not isinstance(v, dict):
            ctx.fail(el, "must be a mapping with maps_to and/or demand")
        ctx.unknown(el, v, TERRITORY_KEYS)
        d = {}
        if "maps_to" in v:
            if v["maps_to"] is not None and v["maps_to"] not in TERRITORIES:
                ctx.fail(el, f"maps_to must be one of {', '.join(TERRITORIES)} or null "
                             f"(got {v['maps_to']!r})")
            d["maps_to"] = v["maps_to"]
        if "demand" in v:
            d["demand"] = _number(ctx, el, "demand", v["demand"])
        out[t] = d
    return out


def check_topology(net: Network, where: str = "<network>"):
    """Connectivity checks shared by the loader and the variant editor."""
    ctx = _Ctx(where)
    adj = defaultdict(list)
    for s in net.segments:
        adj[s.a].append((s.b, s.id))
        adj[s.b].append((s.a, s.id))
    if net.aortic_node in net.sink_nodes:
        ctx.fail(f"sink '{net.aortic_node}'", "the aortic node cannot be a sink")
    by_id = {s.id: s for s in net.segments}
    inlets = {}                     # inlet node → source of a prescribed inflow
    for sid in net.inflow:
        src = by_id[sid]
        node = src.a
        if len(adj[node]) != 1 or node == net.aortic_node or node in net.sink_nodes:
            ctx.fail(f"source '{src.name}'", f"an inflow condition enters at the segment's "
                                             f"'from' node '{node}', which must be an end "
                                             f"(it joins {len(adj[node])} segments)")
        inlets[node] = sid
    # every node reachable from the boundary: the aortic node and the inlet nodes
    where_from = ([net.aortic_node] if net.aortic_node is not None else []) + list(inlets)
    seen = set(where_from)
    queue = deque(where_from)
    while queue:
        n = queue.popleft()
        for m, _ in adj[n]:
            if m not in seen:
                seen.add(m)
                queue.append(m)
    lost = [n for n in net.nodes if n not in seen]
    if lost:
        more = f" and {len(lost) - 3} more" if len(lost) > 3 else ""
        to = (f"the aortic node '{net.aortic_node}'" if net.aortic_node is not None
              else "any inlet")
        ctx.fail("", f"disconnected part: node(s) {', '.join(lost[:3])}{more} not connected "
                     f"to {to}")
    sinks = set(net.sink_nodes)
    for node in sinks:
        if len(adj[node]) != 1:
            ctx.fail(f"sink '{node}'", f"a sink must be a terminal node with one segment "
                                       f"(has {len(adj[node])})")
    for node in net.nodes:
        if node != net.aortic_node and len(adj[node]) == 1 and node not in sinks \
                and node not in inlets:
            ctx.fail(f"node '{node}'", "dead end that is not a sink (add it to 'sinks' or "
                                       "remove the segment)")
    # every source reaches a sink through the cerebral side (not back through the aorta)
    for sid in net.sources:
        src = by_id[sid]
        seen = {src.a, src.b}
        queue = deque([src.b])
        found = False
        while queue and not found:
            n = queue.popleft()
            if n in sinks:
                found = True
                break
            for m, seg in adj[n]:
                if seg == sid or m in seen or by_id[seg].model == "0d":
                    continue
                seen.add(m)
                queue.append(m)
        if not found:
            ctx.fail(f"source '{src.name}'", "no path to any sink downstream of the source")


def source_entries(net: Network) -> list:
    """The file's ``sources`` list of a network: ids, and mappings with the inflow condition
    inline (its samples, whatever file they came from)."""
    return [{"segment": s, "inflow": net.inflow[s].to_document()} if s in net.inflow else s
            for s in net.sources]


def self_contained(doc: dict, net: Network) -> dict:
    """``doc`` with every inflow waveform inline (a node elsewhere needs no file of ours)."""
    if not any(c.origin != "inline" for c in net.inflow.values()):
        return doc
    return {**doc, "sources": source_entries(net)}


def to_document(net: Network) -> dict:
    """The network as a file document (mm, MPa, mmHg), the inverse of :func:`parse_network`."""
    segs = []
    v2 = bool(net.territories) or bool(net.inflow) or any(
        s.radii or s.network_model for s in net.segments) or any(
        k.weight is not None or k.model is not None for k in net.sinks)
    for s in net.segments:
        d = {"id": s.id, "from": s.a, "to": s.b, "length": round(s.length * 1e3, 6)}
        if s.radii is None:
            d["radius"] = round(s.radius * 1e3, 6)
        else:
            d["radii"] = [[round(a * 1e3, 6), round(r * 1e3, 6)] for a, r in s.radii]
        if s.label:
            d["label"] = s.label
        if s.model != "1d":
            d["model"] = s.model
        d["youngs_modulus"] = round(s.youngs_modulus / 1e6, 6)
        d["wall_thickness"] = round(net.wall_thickness(s) * 1e3, 6)
        if s.resistance is not None:
            d["resistance"] = s.resistance
        if s.represents:
            d["represents"] = s.represents
        if s.network_model:
            d["network_model"] = s.network_model
        segs.append(d)
    sinks = []
    for k in net.sinks:
        d = {"node": k.node, "territory": k.territory}
        if k.label:
            d["label"] = k.label
        if k.weight is not None:
            d["weight"] = k.weight
        if k.model is not None:
            d["model"] = dict(k.model)
        sinks.append(d)
    doc = {
        "format": FORMAT_2 if v2 else FORMAT, "name": net.name, "description": net.description,
        "units": {"length": "mm", "radius": "mm", "coordinates": "mm", "wall_thickness": "mm",
                  "youngs_modulus": "MPa", "pressure": "mmHg", "resistance": "mmHg*s/mL",
                  **({"compliance": "mL/mmHg"} if v2 else {})},
        "blood": {"density": net.density, "viscosity": net.viscosity},
        "reference_pressure": net.reference_pressure / MMHG_PA,
        "aortic_node": net.aortic_node,
        "nodes": [{"id": n, "xyz": [round(v, 4) for v in xyz]} for n, xyz in net.nodes.items()],
        "segments": segs,
        "sources": source_entries(net),
        "sinks": sinks,
        "provenance": net.provenance,
    }
    if net.territories:
        doc["territories"] = {t: dict(v) for t, v in net.territories.items()}
    return doc

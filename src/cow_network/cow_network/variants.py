"""CoW variants as scenario edits — never code edits (docs/network-format.md, "Variants").

An edit list is applied in order to a copy of the network:

* ``{remove: LABEL}``                       a missing vessel (fetal-type PCA = P1 absent, absent A1)
* ``{hypoplastic: LABEL}``                  radius set to 0.35 mm (diameter 0.7 mm < 0.8 mm,
                                            Krabbe-Hartkamp 1998) unless ``radius_mm`` is given
  (on a tapered segment the radius is its equivalent radius, and the taper is scaled)
* ``{set_radius: {segment: LABEL, radius_mm: R}}``
* ``{scale_radius: {segment: LABEL, factor: F}}``
* ``{occlude: LABEL}``                      a complete blockage: the segment stays in the
                                            network and carries no flow (zero conductance, no
                                            1D model); what lies behind it is fed only through
                                            collaterals (cow_network.collaterals), if any

Every edit is checked; the edited network must still pass the loader's topology checks."""
from __future__ import annotations

from cow_interfaces.errors import ConfigError
from cow_interfaces.options import unknown_fields
from cow_network.loader import NetworkFileError, check_topology

HYPOPLASTIC_RADIUS_M = 0.35e-3
HYPOPLASTIC_LIMIT_DIAMETER_M = 0.8e-3
EDIT_KINDS = ("remove", "hypoplastic", "set_radius", "scale_radius", "occlude")
#: the fields of the edits that take a mapping
EDIT_FIELDS = {"hypoplastic": {"segment", "radius_mm"}, "set_radius": {"segment", "radius_mm"},
               "scale_radius": {"segment", "factor"}}


def _set_radius(seg, r):
    """A new (equivalent) radius; a tapered segment's profile is scaled with it."""
    if seg.radii is not None:
        f = r / seg.radius
        seg.radii = [(a, b * f) for a, b in seg.radii]
    seg.radius = r


def _target(net, where, key):
    if not isinstance(key, str) or not net.has_segment(key):
        raise net.unknown_segment(key, where)
    return net.segment(key)


def _positive(where, name, value, lo, hi):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not lo < value <= hi:
        raise ConfigError(f"{where}: {name} must be a number in ({lo:g}, {hi:g}] "
                          f"(got {value!r})")
    return float(value)


def check_edits(edits, where="variant"):
    """The form of an edit list, without a network: a list of one-key mappings of a known
    kind, each mapping argument with known fields only (the segments they name are checked
    when the edits are applied)."""
    if not isinstance(edits, list):
        raise ConfigError(f"{where}: must be a list of edits")
    for i, edit in enumerate(edits):
        w = f"{where}[{i}]"
        if not isinstance(edit, dict) or len(edit) != 1:
            raise ConfigError(f"{w}: each edit is a mapping with one key of "
                              f"{', '.join(EDIT_KINDS)}")
        (kind, arg), = edit.items()
        if kind not in EDIT_KINDS:
            unknown_fields(w, edit, EDIT_KINDS, what="edit")
        if isinstance(arg, dict) and kind in EDIT_FIELDS:
            unknown_fields(f"{w}: {kind}", arg, sorted(EDIT_FIELDS[kind]))


def apply_variant(net, edits, where="variant"):
    """Return an edited copy of ``net``; ``edits`` is the scenario's ``variant`` list."""
    if edits is None:
        return net
    check_edits(edits, where)
    out = net.copy()
    for i, edit in enumerate(edits):
        w = f"{where}[{i}]"
        (kind, arg), = edit.items()
        if kind == "remove":
            seg = _target(out, w, arg)
            if seg.id in out.sources:
                raise ConfigError(f"{w}: cannot remove inflow source '{seg.name}'")
            out.segments = [s for s in out.segments if s.id != seg.id]
            used = {s.a for s in out.segments} | {s.b for s in out.segments}
            out.nodes = {n: xyz for n, xyz in out.nodes.items() if n in used}
            out.sinks = [k for k in out.sinks if k.node in used]
        elif kind == "occlude":
            seg = _target(out, w, arg)
            if seg.id in out.inflow and out.inflow[seg.id].kind == "flow":
                raise ConfigError(f"{w}: cannot occlude '{seg.name}': its inflow is a "
                                  f"prescribed flow")
            seg.model = "occluded"
        elif kind == "hypoplastic":
            if isinstance(arg, dict):
                seg = _target(out, w, arg.get("segment"))
                r = _positive(w, "radius_mm", arg.get("radius_mm", HYPOPLASTIC_RADIUS_M * 1e3),
                              0.0, HYPOPLASTIC_LIMIT_DIAMETER_M * 1e3 / 2) * 1e-3
            else:
                seg = _target(out, w, arg)
                r = HYPOPLASTIC_RADIUS_M
            _set_radius(seg, r)
            seg.wall_thickness = 0.25 * r
        elif kind == "set_radius":
            if not isinstance(arg, dict):
                raise ConfigError(f"{w}: set_radius needs {{segment, radius_mm}}")
            seg = _target(out, w, arg.get("segment"))
            r = _positive(w, "radius_mm", arg.get("radius_mm"), 0.0, 50.0) * 1e-3
            ratio = out.wall_thickness(seg) / seg.radius
            _set_radius(seg, r)
            seg.wall_thickness = ratio * r
        elif kind == "scale_radius":
            if not isinstance(arg, dict):
                raise ConfigError(f"{w}: scale_radius needs {{segment, factor}}")
            seg = _target(out, w, arg.get("segment"))
            f = _positive(w, "factor", arg.get("factor"), 0.0, 10.0)
            ratio = out.wall_thickness(seg) / seg.radius
            _set_radius(seg, seg.radius * f)
            seg.wall_thickness = ratio * seg.radius
    try:
        check_topology(out, where)
    except NetworkFileError as exc:
        raise ConfigError(f"{where}: the edited network is invalid: {exc}") from None
    _check_occlusions(out, where)
    return out


def _check_occlusions(net, where):
    """Every node behind an occlusion must still reach an outlet (whose bed sets its
    pressure); a part with neither inflow nor outlet has no pressure at all."""
    if not any(s.model == "occluded" for s in net.segments):
        return
    fed = net.fed_nodes()
    adj = net.open_adjacency()
    sinks = set(net.sink_nodes)
    seen = set(fed)
    for n in net.nodes:
        if n in seen:
            continue
        part, stack = [], [n]
        seen.add(n)
        while stack:
            m = stack.pop()
            part.append(m)
            for x in adj.get(m, ()):
                if x not in seen:
                    seen.add(x)
                    stack.append(x)
        if not sinks.intersection(part):
            raise ConfigError(f"{where}: the occlusions leave node(s) {', '.join(part[:3])} "
                              f"with neither inflow nor an outlet")

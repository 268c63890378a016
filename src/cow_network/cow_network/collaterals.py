"""Leptomeningeal (pial) collaterals: 0D anastomoses between the distal beds of neighbouring
territories, off unless a scenario asks for them (docs/model.md, "Collaterals").

Border zones, in each hemisphere: ACA–MCA and PCA–MCA (the inter-territorial end-to-end
anastomoses of the cortical surface; Brozici et al. 2003, Stroke 34:2750, reviewing Vander
Eecken & Adams 1953 and later injection studies). Each zone is ``n`` anastomoses of diameter
``d`` and length ``l`` in parallel, every one a Poiseuille tube (Eq 1), so the zone's resistance
is

    R_zone = 8 μ l / (π (d/2)⁴) / n                                          (Eq 1, n in parallel)

The collateral grade of a scenario (``collaterals: {grade: 0..4}``, in the spirit of the
ASITN/SIR angiographic scale: 0 none … 4 complete and rapid) sets ``n`` and ``d`` (:data:`GRADES`):
the reported diameters run from tens of µm to about 0.5 mm with ~0.3 mm typical (Brozici 2003;
the model of Phan et al. 2014, Front Neurol 5:176, varied them over 0.06–1 mm); the counts per
zone are this model's assumption, increasing with the grade. Higher grades never have fewer or
narrower anastomoses, so the zone conductance grows with the grade.

Where a zone joins the network: its anastomoses are 0D segments (model ``collateral``) between
outlets of the two territories — each outlet of the territory with fewer outlets joined to the
nearest outlet (by the nodes' coordinates) of the other, the zone's conductance shared equally
over these links — or between the outlets a scenario names (``links``). A territory is one of a
zone's by the territory it counts as (``maps_to``), so networks with their own territory names
join in. Positive flow runs from the ACA or PCA side into the MCA side."""
from __future__ import annotations

import math

from cow_interfaces.errors import ConfigError
from cow_interfaces.options import build
from cow_network.network import Segment
from cow_network.options import CollateralOptions
from cow_network.zerod import poiseuille_resistance

#: grade → (anastomoses per border zone, diameter mm); 0: none
GRADES = {0: (0, 0.0), 1: (3, 0.20), 2: (6, 0.30), 3: (10, 0.40), 4: (15, 0.50)}
#: (upstream territory kind, MCA): the border zones of one hemisphere
BORDER_ZONES = (("ACA", "MCA"), ("PCA", "MCA"))
MODEL = "collateral"


def parse_collaterals(spec, where="collaterals") -> CollateralOptions | None:
    """The scenario's ``collaterals`` block (None: no collaterals) as its typed options
    (cow_network.options.CollateralOptions: grade, length_mm, links)."""
    if spec is None or isinstance(spec, CollateralOptions):
        return spec
    if not isinstance(spec, dict):
        raise ConfigError(f"{where}: must be a mapping {{grade: 0..4}}")
    return build(CollateralOptions, where, spec)


def zone_resistance(grade: int, length_m: float, viscosity: float) -> float:
    """R_zone of a grade (mmHg·s/mL): its anastomoses (Eq 1 each) in parallel; inf for 0."""
    n, d_mm = GRADES[grade]
    if n == 0:
        return math.inf
    return float(poiseuille_resistance(length_m, 0.5 * d_mm * 1e-3, viscosity)) / n


def _side_kind(maps_to):
    """('R', 'MCA') for a territory counting as RMCA; None for others."""
    if isinstance(maps_to, str) and len(maps_to) == 4 and maps_to[0] in "RL" \
            and maps_to[1:] in ("ACA", "MCA", "PCA"):
        return maps_to[0], maps_to[1:]
    return None


def border_links(net) -> list:
    """[(zone name, upstream outlet node, MCA outlet node, share of the zone)] of a network:
    for each hemisphere's ACA–MCA and PCA–MCA zone, each outlet of the side with fewer outlets
    joined to the nearest outlet of the other side (ties: the first in file order)."""
    info = net.territory_info()
    groups = {}
    for k in net.sinks:
        sk = _side_kind(info[k.territory]["maps_to"])
        if sk is not None:
            groups.setdefault(sk, []).append(k.node)
    out = []
    for side in ("R", "L"):
        for up, down in BORDER_ZONES:
            a, b = groups.get((side, up), []), groups.get((side, down), [])
            if not a or not b:
                continue
            few, many, flip = (a, b, False) if len(a) <= len(b) else (b, a, True)
            pairs = []
            for n in few:
                near = min(many, key=lambda m: math.dist(net.nodes[n], net.nodes[m]))
                pair = (near, n) if flip else (n, near)
                if pair not in pairs:
                    pairs.append(pair)
            name = f"{side}{up}-{side}{down}"
            out.extend((name, x, y, 1.0 / len(pairs)) for x, y in pairs)
    return out


def add_collaterals(net, spec: CollateralOptions | None, where="collaterals"):
    """A copy of ``net`` with the collateral segments of ``spec`` appended (``net`` itself when
    there are none to add: no block, or grade 0)."""
    if spec is None or spec.grade == 0:
        return net
    sinks = {k.node: k for k in net.sinks}
    if spec.pairs:
        links = []
        for i, (x, y) in enumerate(spec.pairs):
            for node in (x, y):
                if node not in sinks:
                    raise ConfigError(f"{where}: links[{i}]: '{node}' is not an outlet node of "
                                      f"network '{net.name}'")
            if sinks[x].territory == sinks[y].territory:
                raise ConfigError(f"{where}: links[{i}]: both outlets are in territory "
                                  f"{sinks[x].territory}; a collateral joins two territories")
            links.append((f"{sinks[x].territory}-{sinks[y].territory}", x, y, 1.0))
    else:
        links = border_links(net)
        if not links:
            raise ConfigError(f"{where}: network '{net.name}' has no ACA–MCA or PCA–MCA border "
                              f"zone (no outlets in territories counting as ACA, MCA and PCA "
                              f"of one side); name the outlets to join with 'links'")
    r_zone = zone_resistance(spec.grade, spec.length_mm * 1e-3, net.viscosity)
    radius = 0.5 * GRADES[spec.grade][1] * 1e-3
    out = net.copy()
    taken = {s.id for s in out.segments} | {s.label for s in out.segments if s.label}
    count = {}
    for zone, x, y, share in links:
        count[zone] = count.get(zone, 0) + 1
        sid = f"LMA_{zone}_{count[zone]}"
        if sid in taken:
            raise ConfigError(f"{where}: network '{net.name}' already has a segment '{sid}'")
        out.segments.append(Segment(id=sid, a=x, b=y, length=spec.length_mm * 1e-3,
                                    radius=radius, model=MODEL, label=sid,
                                    resistance=r_zone / share))
    return out

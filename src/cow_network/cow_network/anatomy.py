"""Builder of the default network (provenance of every number: data/README.md).

* Circle of Willis, inflow arteries and the supra-aortic 0D coupling elements: Alastruey et al.
  2007 (J Biomech 40:1794), Table 1 as encoded in openBF (Apache-2.0): lengths, radii, wall
  thickness, Young's modulus. The long distal MCA/ACA/PCA conduits of that model are replaced by
  the proximal M1/A2/P2 segments (M1 and A2 lengths from Padmos et al. 2022, BSD-3) followed by
  deterministic distal trees.
* Superior cerebellar arteries at the basilar tip: Padmos et al. 2022 (BSD-3), DefaultPatient
  1-D anatomy. As in Alastruey 2007, the AICA and PICA are not modelled.
* Distal trees: Murray's law with seeded split ratios (:mod:`cow_network.trees`), length =
  λ·radius. λ per territory is the only calibrated quantity (tools/calibrate_default_network.py,
  on the baseline only; docs/validation.md).

Fig 1(c) coupling: the aortic node AO (where P_ao(t) acts) feeds the aortic arch (0D 'AoArch'),
which gives the brachiocephalic trunk (0D 'RArm', toward the right arm) and the left common
carotid and subclavian; the brachiocephalic gives the right common carotid and subclavian. Each
common carotid divides into its internal carotid and its external carotid (0D 'RECA'/'LECA',
Alastruey 2007: 177 mm, r 1.5 mm), whose bed (face, scalp, neck; territory RECA/LECA) is a
fixed resistance, Alastruey's peripheral resistance of the ECA, 5.43·10⁹ Pa·s/m³. The arms,
the thoracic aorta and the rest of the body belong to the heart model's systemic loop: the arch,
the brachiocephalic and the subclavians carry only the flow of the vessels modelled beyond them
(each segment's ``represents`` says so, in flows.csv and the topology).
"""
from __future__ import annotations

import numpy as np

from cow_interfaces.units import RES_MMHG_S_ML

from cow_network.network import Network, Segment, Sink
from cow_network.trees import grow_tree, grow_tree_leaves

MM = 1e-3
MPA = 1e6

#: calibrated distal-tree parameters (length/radius ratio λ and generations per territory type)
DEFAULT_TREE = {
    "MCA": {"lam": 10.0, "generations": 3},
    "ACA": {"lam": 80.0, "generations": 3},
    "PCA": {"lam": 10.0, "generations": 2},
}
DEFAULT_SEED = 20070920   # fixed seed of the split ratios (any value gives a valid network)
#: vertebral artery radius, mm (Alastruey 2007: 1.36; calibrated on the baseline: 1.65)
DEFAULT_VA_RADIUS_MM = 1.65

#: the external carotid bed: Alastruey 2007's peripheral resistance of the ECA (openBF R1 field),
#: 5.43e9 Pa·s/m³ in mmHg·s/mL, to the venous pressure
ECA_BED_R = 5.43e9 / RES_MMHG_S_ML
_SHARE = ("carries only the flow of the vessels modelled beyond it; the rest of its flow (the "
          "arms, the thoracic aorta, the body) is in the heart model's systemic loop")
# (id, label, from, to, L mm, r mm, h mm, E MPa, model, what it represents); the carotids are
# 1D vessels of the coupled network (oned.mode network: network_model 1d), the arch, the
# brachiocephalic trunk and the subclavians stay 0D at the root (cow_network.oned_network)
_NETWORK_1D = ("RCCA", "LCCA", "RECA", "LECA")
_COUPLING = [
    ("AoArch", "AoArch", "AO", "ARCH", 99.0, 11.2, 1.3, 0.4, "0d",
     "ascending aorta and aortic arch I+II (cerebral share): " + _SHARE),
    ("RArm", "RArm", "ARCH", "BCT", 34.0, 6.2, 0.8, 0.4, "0d",
     "brachiocephalic trunk (cerebral share): " + _SHARE),
    ("RCCA", "RCCA", "BCT", "RICA0", 177.0, 2.5, 0.63, 0.4, "0d",
     "right common carotid: its internal and external carotid"),
    ("LCCA", "LCCA", "ARCH", "LICA0", 208.0, 2.5, 0.63, 0.4, "0d",
     "left common carotid: its internal and external carotid"),
    ("RSUB", "RSUB", "BCT", "RVA0", 34.0, 4.23, 0.67, 0.4, "0d",
     "right subclavian (vertebral share): " + _SHARE),
    ("LSUB", "LSUB", "ARCH", "LVA0", 34.0, 4.23, 0.67, 0.4, "0d",
     "left subclavian (vertebral share): " + _SHARE),
    *((f"{s}ECA", f"{s}ECA", f"{s}ICA0", f"{s}ECAo", 177.0, 1.5, 0.38, 0.8, "0d",
       f"{side} external carotid (Alastruey 2007) to its fixed bed (face, scalp, neck)")
      for s, side in (("R", "right"), ("L", "left"))),
]


def _side(s, va_radius=DEFAULT_VA_RADIUS_MM):
    """(segments, sink info) of one hemisphere; s = 'R' or 'L'."""
    o = s
    x = -1.0 if s == "R" else 1.0
    segs = [
        # inflow arteries (Alastruey: ICA I 177 mm r 2.0; VA 148 mm r 1.36; E 0.8 MPa)
        (f"{s}ICA", f"{s}ICA", f"{o}ICA0", f"{o}ICAP", 177.0, 2.0, 0.5, 0.8),
        (f"{s}ICA2", f"{s}ICA2", f"{o}ICAP", f"{o}ICAT", 5.0, 2.0, 0.5, 1.6),
        (f"{s}VA", f"{s}VA", f"{o}VA0", "VB", 148.0, va_radius, 0.25 * va_radius, 0.8),
        # circle of Willis (Alastruey 2007; M1, A2 from Padmos 2022)
        (f"{s}P1", f"{s}P1", "BAT", f"{o}P1E", 5.0, 1.07, 0.27, 1.6),
        (f"{s}PCoA", f"{s}PCoA", f"{o}ICAP", f"{o}P1E", 15.0, 0.73, 0.18, 1.6),
        (f"{s}P2", f"{s}P2", f"{o}P1E", f"{o}P2E", 20.0, 1.05, 0.26, 1.6),
        (f"{s}MCA", f"{s}MCA", f"{o}ICAT", f"{o}M1E", 16.0, 1.43, 0.36, 1.6),
        (f"{s}A1", f"{s}A1", f"{o}ICAT", f"{o}A1E", 12.0, 1.17, 0.29, 1.6),
        (f"{s}A2", f"{s}A2", f"{o}A1E", f"{o}A2E", 14.0, 1.2, 0.3, 1.6),
        # superior cerebellar artery (Padmos 2022): an outlet of the posterior (PCA) territory
        (f"{s}SCA", f"{s}SCA", "BAT", f"{o}SCAo", 10.0, 0.78, 0.2, 1.6),
    ]
    xyz = {
        f"{o}ICA0": (x * 25, 15, -120), f"{o}ICAP": (x * 15, 8, -2), f"{o}ICAT": (x * 15, 12, 2),
        f"{o}VA0": (x * 30, -20, -150),
        f"{o}P1E": (x * 8, -8, 1), f"{o}P2E": (x * 22, -22, 5),
        f"{o}M1E": (x * 30, 12, 5), f"{o}A1E": (x * 2, 22, 6), f"{o}A2E": (x * 4, 32, 18),
        f"{o}SCAo": (x * 14, -16, -2),
    }
    sinks = [(f"{o}SCAo", f"{s}PCA")]
    return segs, xyz, sinks


def build_default_network(tree=None, seed=DEFAULT_SEED, va_radius_mm=None) -> Network:
    """The default network; ``tree`` overrides DEFAULT_TREE entries and ``va_radius_mm`` the
    vertebral radius (both used by calibration)."""
    params = {k: dict(v) for k, v in DEFAULT_TREE.items()}
    for k, v in (tree or {}).items():
        params[k].update(v)
    return _build(params, seed, va_radius=va_radius_mm or DEFAULT_VA_RADIUS_MM)


def _build(tree, seed, leaves=None, va_radius=DEFAULT_VA_RADIUS_MM, min_length=0.0) -> Network:
    """``leaves``: optional {MCA|ACA|PCA: outlets per tree} (synthetic networks of any size);
    otherwise each tree has ``generations`` levels."""
    rng = np.random.default_rng(seed)
    nodes = {"AO": (0.0, 0.0, -190.0), "ARCH": (8.0, -5.0, -180.0), "BCT": (-15.0, 0.0, -165.0),
             "VB": (0.0, -20.0, -28.0), "BAT": (0.0, -10.0, 0.0),
             "RICA0": (-25.0, 15.0, -120.0), "LICA0": (25.0, 15.0, -120.0),
             "RVA0": (-30.0, -20.0, -150.0), "LVA0": (30.0, -20.0, -150.0),
             "RECAo": (-45.0, 35.0, -70.0), "LECAo": (45.0, 35.0, -70.0)}
    segments = [Segment(i, a, b, L * MM, r * MM, model, lab, E * MPA, h * MM, represents=what,
                        network_model="1d" if i in _NETWORK_1D else None)
                for i, lab, a, b, L, r, h, E, model, what in _COUPLING]
    sinks = []
    segments.append(Segment("BA", "VB", "BAT", 29.0 * MM, 1.62 * MM, "1d", "BA", 1.6 * MPA,
                            0.4 * MM))
    segments.append(Segment("ACoA", "LA1E", "RA1E", 3.0 * MM, 0.74 * MM, "1d", "ACoA",
                            1.6 * MPA, 0.19 * MM))
    for s in ("R", "L"):
        segs, xyz, sk = _side(s, va_radius)
        nodes.update({k: tuple(float(v) for v in p) for k, p in xyz.items()})
        for i, lab, a, b, L, r, h, E in segs:
            segments.append(Segment(i, a, b, L * MM, r * MM, "1d", lab, E * MPA, h * MM))
        sinks.extend(Sink(n, t) for n, t in sk)
    # distal trees, right side first then left, in a fixed order (deterministic)
    x = {"R": -1.0, "L": 1.0}
    for s in ("R", "L"):
        for kind, root, r0, d in (
                ("MCA", f"{s}M1E", 1.43, (x[s] * 1.0, 0.1, 0.3)),
                ("ACA", f"{s}A2E", 1.2, (x[s] * 0.1, 0.6, 0.8)),
                ("PCA", f"{s}P2E", 1.05, (x[s] * 0.4, -1.0, 0.2))):
            p = tree[kind]
            if leaves is None:
                grow_tree(nodes, segments, sinks, root, r0 * MM, d, p["generations"], p["lam"],
                          f"{s}{kind}", f"{s}{kind[0]}", rng)
            else:
                grow_tree_leaves(nodes, segments, sinks, root, r0 * MM, d, leaves[kind],
                                 p["lam"], f"{s}{kind}", f"{s}{kind[0]}", rng,
                                 min_length=min_length)
    # the external carotids' fixed beds, after the cerebral outlets
    sinks.extend(Sink(f"{s}ECAo", f"{s}ECA", model={"kind": "resistance", "R": ECA_BED_R,
                                                   "P_v": 5.0}) for s in ("R", "L"))
    return Network(
        name="default", nodes=nodes, segments=segments, aortic_node="AO",
        sources=["RICA", "LICA", "RVA", "LVA"], sinks=sinks,
        description="Circle of Willis (Alastruey 2007) with superior cerebellar arteries (Padmos 2022), "
                    "deterministic Murray-law distal trees per territory and the external "
                    "carotids' fixed beds",
        provenance={"anatomy": "Alastruey et al. 2007 J Biomech 40:1794 via openBF "
                               "(Apache-2.0); Padmos et al. 2022 J R Soc Interface (BSD-3)",
                    "trees": {k: dict(v) for k, v in tree.items()}, "seed": seed,
                    "va_radius_mm": va_radius,
                    "builder": "cow_network.anatomy.build_default_network"})

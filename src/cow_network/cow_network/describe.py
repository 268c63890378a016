"""`cow network info`: a network's contents at a glance."""
from __future__ import annotations

from collections import Counter

import numpy as np

from cow_interfaces.labels import SEGMENTS
from cow_network.zerod import segment_resistances


def describe(net) -> dict:
    r = segment_resistances(net)
    one_d = [s for s in net.segments if s.model == "1d"]
    return {
        "name": net.name, "file": net.source_file, "nodes": len(net.nodes),
        "segments": len(net.segments), "segments_1d": len(one_d),
        "segments_0d": len(net.segments) - len(one_d),
        "total_1d_length_mm": float(sum(s.length for s in one_d) * 1e3),
        "radius_mm": [float(min(s.radius for s in net.segments) * 1e3),
                      float(max(s.radius for s in net.segments) * 1e3)],
        "resistance_mmHg_s_per_mL": [float(r.min()), float(r.max())],
        "aortic_node": net.aortic_node,
        "sources": [net.segment(s).name for s in net.sources],
        "inflow": net.inflow_kinds(),
        "sinks": len(net.sinks),
        "sinks_per_territory": dict(sorted(Counter(k.territory for k in net.sinks).items())),
        "canonical_labels_present": [lab for lab in SEGMENTS if net.has_segment(lab)],
        "canonical_labels_missing": [lab for lab in SEGMENTS if not net.has_segment(lab)],
        "density_kg_m3": net.density, "viscosity_pa_s": net.viscosity,
        "median_segment_length_mm": float(np.median([s.length for s in net.segments]) * 1e3),
    }


def format_info(info: dict) -> str:
    lines = [f"network '{info['name']}' ({info['file']})",
             f"  nodes {info['nodes']}, segments {info['segments']} ({info['segments_1d']} 1D, "
             f"{info['segments_0d']} 0D), 1D length {info['total_1d_length_mm']:.0f} mm",
             f"  radius {info['radius_mm'][0]:.3g}-{info['radius_mm'][1]:.3g} mm, resistance "
             f"{info['resistance_mmHg_s_per_mL'][0]:.3g}-{info['resistance_mmHg_s_per_mL'][1]:.3g}"
             f" mmHg*s/mL",
             f"  aortic node {info['aortic_node']}; sources "
             + ", ".join(f"{s} ({info['inflow'][s]})" for s in info["sources"]),
             f"  sinks {info['sinks']}: " + ", ".join(f"{t} {n}" for t, n in
                                                       info["sinks_per_territory"].items())]
    if info["canonical_labels_missing"]:
        lines.append(f"  canonical labels missing: {', '.join(info['canonical_labels_missing'])}")
    return "\n".join(lines)

"""Network model ⇄ messages: the topology payload and the CAM's bed law."""
from __future__ import annotations

import numpy as np

from cow_interfaces.errors import ContractError
from cow_interfaces.units import ML_M3, MMHG_PA
from cow_network.model import BedLaw
from cow_network.orientation import canonical_signs

TOPOLOGY_UNITS = {"length": "mm", "radius": "mm", "coordinates": "mm",
                  "resistance": "mmHg*s/mL", "pressure": "mmHg", "flow": "mL/s"}


def topology_payload(model, condition: str = "", oned=None) -> dict:
    """/cow/network/topology: everything a consumer needs to read the arrays of a run;
    ``oned``: the 1D coupling of the run (its ``mode`` and the indices ``idx`` of the segments
    it resolves in 1D — the rows of /cow/network/oned_waveforms), or None."""
    net = model.net
    signs = canonical_signs(net)
    in_1d = set() if oned is None else {int(i) for i in oned.idx}
    speed = {} if oned is None else dict(zip((int(i) for i in oned.idx), oned.wave_speeds()))
    segs = []
    for i, s in enumerate(net.segments):
        d = {"id": s.id, "label": s.label, "from": s.a, "to": s.b,
             "length_mm": s.length * 1e3, "radius_mm": s.radius * 1e3,
             "model": s.model, "resistance": float(model.base_resistance[i]),
             "oned": i in in_1d}
        if i in speed:
            d["wave_speed_m_s"] = float(speed[i])
        if s.id in signs:
            # +1: from → to is the label's canonical direction; −1: the file runs the other
            # way, and the flow reported under the label is −Q (cow_network.orientation)
            d["canonical_sign"] = signs[s.id]
        if s.represents:
            d["represents"] = s.represents
        segs.append(d)
    by_id = {s.id: s for s in net.segments}
    return {
        "network": net.name, "condition": condition, "units": TOPOLOGY_UNITS,
        "oned_mode": None if oned is None else oned.mode,
        "aortic_node": net.aortic_node,
        "nodes": [{"id": n, "xyz": list(xyz)} for n, xyz in net.nodes.items()],
        "segments": segs,
        "sources": [{"segment": sid, "label": by_id[sid].name, "node": by_id[sid].a,
                     "inflow": inflow_payload(net.inflow.get(sid))} for sid in net.sources],
        "sinks": sinks_payload(net),
        "territories": net.territory_info(),
        "labels": net.label_map(),
        "stenoses": [{"segment": net.segments[i].id, "a": a, "b": b}
                     for i, a, b in model.stenoses],
    }


def waveform_array(pressure_pa, area_m2, flow_m3s) -> np.ndarray:
    """/cow/network/oned_waveforms of a 1D cycle: (1D segments, place, {P mmHg, Q mL/s,
    A mm², U cm/s}, nt) from the pressures, areas and flows (segments, 3, nt; SI) at each
    segment's inlet, middle and outlet node."""
    p = np.asarray(pressure_pa) / MMHG_PA
    q = np.asarray(flow_m3s) / ML_M3
    a = np.asarray(area_m2) * 1e6
    return np.stack([p, q, a, q / (a * 1e-2)], axis=2)


def inflow_payload(cond) -> dict:
    """A source's inflow condition as the topology carries it: {kind: heart}, or the
    prescribed waveform (cow_network.inlets, inline samples) with its cycle mean."""
    if cond is None:
        return {"kind": "heart"}
    return {**cond.to_document(), "mean": cond.mean(), "origin": cond.origin}


def sinks_payload(net) -> list:
    """The outlets as the topology carries them: node, territory, label, the radius of the
    feeding segment at the outlet (mm; Murray's r³ split), and the file's weight and outlet
    model where it gives them; ``cut_off`` on an outlet no blood can reach (behind an
    occlusion without collaterals: the CAM holds its bed fixed)."""
    out = []
    cut = set(net.cut_off_sinks())
    for j, k in enumerate(net.sinks):
        d = {"node": k.node, "territory": k.territory, "label": k.label,
             "radius_mm": net.outlet_radius(k) * 1e3}
        if k.weight is not None:
            d["weight"] = k.weight
        if k.model is not None:
            d["model"] = k.model
        if j in cut:
            d["cut_off"] = True
        out.append(d)
    return out


def outlets(net) -> dict:
    """The topology's outlet part of a network (what the CAM's beds are built from:
    cow_cam.conversions.beds_from_topology)."""
    return {"sinks": sinks_payload(net), "territories": net.territory_info()}


def bed_law(p_out_msg, bed_msg, n_outlets: int, compliance_msg=None) -> BedLaw:
    """BedLaw from /cow/cam/outlet_pressure, /cow/cam/outlet_bed and, when the command names
    it, /cow/cam/outlet_compliance (same request id)."""
    p = p_out_msg.values
    b = bed_msg.values
    if p.shape != (n_outlets,) or b.shape != (n_outlets, 3):
        raise ContractError(f"topic /cow/cam/outlet_bed: {b.shape[0]} outlets, network has "
                            f"{n_outlets}")
    if np.any(b[:, 0] <= 0) or np.any(b[:, 1] <= 0) or np.any(b[:, 2] < 0):
        raise ContractError("topic /cow/cam/outlet_bed: slopes and resistances must be > 0, "
                            "linearisation flows >= 0")
    c = None
    if compliance_msg is not None:
        c = compliance_msg.values
        if c.shape != (n_outlets,):
            raise ContractError(f"topic /cow/cam/outlet_compliance: {c.shape[0]} outlets, "
                                f"network has {n_outlets}")
        c = c.copy()
    return BedLaw(p.copy(), b[:, 0].copy(), b[:, 1].copy(), b[:, 2].copy(), c)

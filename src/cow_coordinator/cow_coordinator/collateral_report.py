"""The summary's ``collaterals`` block (docs/model.md, "Collaterals"): a run with pial
collaterals or an occlusion reports each anastomosis's flow and direction, and each territory's
perfusion retained against the baseline anatomy, its net inflow through collaterals (> 0: the
territory is filled from its neighbours, retrogradely for an occluded MCA) and the share of its
flow that arrives through collaterals (the path inversion's attribution).

Units: mL/s; ``retained`` is a fraction of the baseline anatomy's territory flow."""
from __future__ import annotations


from cow_interfaces.labels import ALL_TERRITORIES, EXTRACRANIAL_TERRITORIES

#: |mean flow| below this (mL/s) reads as no flow
NO_FLOW = 1e-9


def sink_inflows(topology, mean_flow) -> dict:
    """Outlet node → the net mean flow into it (mL/s), i.e. what its bed receives."""
    sinks = {k["node"] for k in topology["sinks"]}
    into = dict.fromkeys(sinks, 0.0)
    for s, q in zip(topology["segments"], mean_flow):
        if s["to"] in into:
            into[s["to"]] += float(q)
        if s["from"] in into:
            into[s["from"]] -= float(q)
    return into


def _territories(topology, into_by_node) -> dict:
    out = {}
    for k in topology["sinks"]:
        if k["node"] in into_by_node:
            out[k["territory"]] = out.get(k["territory"], 0.0) + into_by_node[k["node"]]
    return out


def applies(scenario) -> bool:
    return scenario.collaterals is not None or any(
        isinstance(e, dict) and "occlude" in e for e in scenario.variant)


def collateral_block(rec) -> dict:
    """The block of a run record (cow_coordinator.outputs.RunRecord)."""
    topo = rec.topology
    segs = topo["segments"]
    q = rec.mean_flow
    terr_of = {k["node"]: k["territory"] for k in topo["sinks"]}
    base = rec.baseline_flow or {}
    links = []
    for i, s in enumerate(segs):
        if s["model"] != "collateral":
            continue
        b = base.get(s["id"])
        links.append({"label": s["label"], "from": s["from"], "to": s["to"],
                      "from_territory": terr_of.get(s["from"]),
                      "to_territory": terr_of.get(s["to"]),
                      "resistance_mmHg_s_per_mL": s["resistance"],
                      "mean_flow_ml_s": float(q[i]),
                      "flows_into": (None if abs(q[i]) < NO_FLOW else
                                     terr_of.get(s["to"] if q[i] > 0 else s["from"])),
                      "baseline_ml_s": None if b is None else float(b),
                      "reversed_vs_baseline": bool(b is not None and abs(b) >= NO_FLOW
                                                   and abs(q[i]) >= NO_FLOW and b * q[i] < 0)})
    gain = {}                 # territory → net collateral inflow, mL/s
    for ln in links:
        for t, sign in ((ln["to_territory"], 1.0), (ln["from_territory"], -1.0)):
            gain[t] = gain.get(t, 0.0) + sign * ln["mean_flow_ml_s"]
    now = _territories(topo, {k["node"]: float(v)
                              for k, v in zip(topo["sinks"], rec.outlet_flow)})
    if base:
        base_q = [base.get(s["id"], 0.0) for s in segs]
        then = _territories(topo, sink_inflows(topo, base_q))
    else:
        then = {}
    via = (rec.inversion or {}).get("via_collaterals", {})
    terr = {}
    for t in [t for t in ALL_TERRITORIES if t in now and t not in EXTRACRANIAL_TERRITORIES] \
            + [t for t in now if t not in ALL_TERRITORIES]:       # the brain's territories
        b = then.get(t)
        g = gain.get(t, 0.0)
        terr[t] = {"mean_flow_ml_s": now[t], "baseline_ml_s": b,
                   "retained": (float(max(now[t], 0.0) / b) if b else None),
                   "collateral_inflow_ml_s": g, "fed_by_neighbours": bool(g > NO_FLOW),
                   "via_collaterals": via.get(t)}
    cut = sorted({k["territory"] for k in topo["sinks"] if k.get("cut_off")})
    spec = rec.scenario.collaterals
    return {"grade": None if spec is None else spec.grade,
            "occluded": [s["label"] or s["id"] for s in segs if s["model"] == "occluded"],
            "links": links, "territories": terr, "cut_off_territories": cut,
            "positive_direction": "from → to: the ACA or PCA outlet into the MCA outlet"}

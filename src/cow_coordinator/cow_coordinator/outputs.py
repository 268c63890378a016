"""Files of a run directory (architecture.md, "Outputs of a run"): summary.json (schema
cowsim.summary/1), flows.csv, resistances.csv, paths.csv, attribution.csv, scenario.yaml (the
scenario as run), topology.json (the solved network as /cow/network/topology carries it),
waveforms.parquet (the cycle's waveforms, cow_coordinator.run_dir) and figures/*.png."""
from __future__ import annotations

import csv
import json
import os
from dataclasses import dataclass, field

import numpy as np

from cow_coordinator import collateral_report, velocity, zarrinkoob
from cow_coordinator.run_dir import WAVEFORMS, write_waveforms
from cow_interfaces.labels import ALL_TERRITORIES, COMMUNICATING, EXTRACRANIAL_TERRITORIES, \
    SEGMENTS, direction

SCHEMA = "cowsim.summary/1"


@dataclass
class RunRecord:
    scenario: object
    topology: dict
    segment_flow: np.ndarray          # (segments, nt) mL/s
    node_pressure: np.ndarray         # (nodes, nt) mmHg
    period: float
    outlet_flow: np.ndarray           # (outlets,) cycle mean
    outlet_pressure: np.ndarray       # (outlets,)
    converged: bool
    outer_iterations: int
    J: list
    cam_iterations: list
    cam_residuals: list
    setpoints: np.ndarray | None
    setpoint_source: str
    heart: dict | None = None
    inversion: dict | None = None     # path_flow, attribution, paths, ensemble, residual
    timing: dict = field(default_factory=dict)
    processes: dict = field(default_factory=dict)
    baseline_flow: dict | None = None  # {segment id: mean flow} of the baseline anatomy
    mode: str = "processes"
    domain_id: int | None = None
    node_start: dict = field(default_factory=dict)   # node → forked / spawned / remote / …
    heart_changes: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    notes: list = field(default_factory=list)     # what the run said before it started
    segment_resistance: np.ndarray | None = None   # (segments,) final 0D R, mmHg·s/mL
    outlet_bed: np.ndarray | None = None           # (outlets, 3) final bed law dPdQ, R, Q
    #: (1D segments, place, {P mmHg, Q mL/s, A mm², U cm/s}, nt) of the last 1D cycle
    oned_waveforms: np.ndarray | None = None

    @property
    def mean_flow(self) -> np.ndarray:
        return self.segment_flow.mean(axis=1)

    def label_flows(self) -> dict:
        """Mean flow per labelled segment, mL/s, in the label's canonical direction (a
        canonical segment the file runs the other way reports −Q: cow_network.orientation)."""
        seg = self.topology["segments"]
        q = self.mean_flow
        return {s["label"]: float(s.get("canonical_sign", 1) * q[i])
                for i, s in enumerate(seg) if s.get("label")}

    def id_flows(self) -> dict:
        q = self.mean_flow
        return {s["id"]: float(q[i]) for i, s in enumerate(self.topology["segments"])}


def _safe_join(out_dir: str, name: str) -> str:
    """Outputs never escape the run directory (docs/security.md)."""
    if os.path.isabs(name) or ".." in name.replace("\\", "/").split("/"):
        raise ValueError(f"output name {name!r} escapes the run directory")
    return os.path.join(out_dir, name)


def summary(rec: RunRecord) -> dict:
    scen = rec.scenario
    flows = rec.label_flows()
    vessels = {lab: {"mean_flow_ml_s": flows[lab]} for lab in SEGMENTS if lab in flows}
    ipsi = scen.ipsilateral
    comm = {}
    base = rec.baseline_flow or {}
    labels = rec.topology.get("labels", {})
    sign = {s["id"]: s.get("canonical_sign", 1) for s in rec.topology["segments"]}
    for lab in COMMUNICATING:
        if lab in flows:
            sid = labels.get(lab, lab)
            b = base.get(sid)
            b = None if b is None else sign.get(sid, 1) * b
            comm[lab] = {"mean_flow_ml_s": flows[lab], "direction": direction(lab, flows[lab]),
                         "reversed_vs_baseline": bool(b is not None and b * flows[lab] < 0)}
    out = {
        "schema": SCHEMA,
        "scenario": scen.name,
        "scenario_file": scen.path if scen.path.startswith("<") else os.path.abspath(scen.path),
        "network": rec.topology.get("network"),
        "condition": scen.condition,
        "status": "converged" if rec.converged else "not_converged",
        "message": "" if rec.converged else
        f"not converged in {rec.outer_iterations} outer iterations",
        "model": {"description": scen.model_description(
            {s["label"]: s.get("inflow", {}).get("kind", "heart")
             for s in rec.topology["sources"]}), "heart": scen.heart.mode,
                  "cam": bool(scen.cam.enabled), "oned": bool(scen.oned.enabled),
                  "oned_mode": scen.oned.mode if scen.oned.enabled else None,
                  "inversion": bool(scen.inversion.enabled)},
        "cam": bool(scen.cam.enabled),
        "oned": bool(scen.oned.enabled),
        "heart_mode": scen.heart.mode,
        "converged": bool(rec.converged),
        "outer_iterations": int(rec.outer_iterations),
        "J": [float(j) for j in rec.J],
        "vessels": vessels,
        "zarrinkoob": zarrinkoob.compare(flows, scen.condition, ipsi),
        "zarrinkoob_absolute": zarrinkoob.compare_absolute(flows),
        "communicating": comm,
        "total_cerebral_flow_ml_s": float(sum(
            q for k, q in zip(rec.topology["sinks"], rec.outlet_flow)
            if k["territory"] not in EXTRACRANIAL_TERRITORIES)),
        "territories": territory_flows(rec),
        "cam_setpoints": {"source": rec.setpoint_source,
                          "outlets": [k["node"] for k in rec.topology["sinks"]],
                          "q0_ml_s": None if rec.setpoints is None
                          else [float(v) for v in rec.setpoints]},
        "timing_s": {k: float(v) for k, v in rec.timing.items()},
        "processes": rec.processes,
        "run": {"mode": rec.mode, "domain_id": rec.domain_id, "node_start": rec.node_start},
        "mass_residual": mass_residual(rec),
        "boundary_conditions": boundary_conditions(rec),
        "waveforms": velocity.waveform_block(rec.topology, rec.segment_flow, rec.node_pressure,
                                             rec.period, rec.oned_waveforms),
    }
    if scen.cam.enabled:
        # the Eq 6 iterations of each outer iteration; with CAM off the CAM node supplies the
        # fixed beds R_sa,0 + R_v and there is no autoregulation iteration to report
        out["cam_iterations"] = [int(k) for k in rec.cam_iterations]
        out["cam_residual_mmHg"] = [float(r) for r in rec.cam_residuals]
    if rec.heart is not None:
        out["heart"] = {k: v for k, v in rec.heart.items() if k != "waveforms"}
    if rec.inversion is not None:
        inv = rec.inversion
        out["attribution"] = inv["territory_attribution"]
        out["inversion"] = {"paths": int(inv["paths"]), "active_paths": int(inv["active_paths"]),
                            "residual_rel": float(inv["residual_rel"]),
                            "solver": inv.get("solver"), "status": inv.get("status")}
        if inv.get("ensemble"):
            out["inversion"]["ensemble"] = inv["ensemble"]
    if collateral_report.applies(scen):
        out["collaterals"] = collateral_report.collateral_block(rec)
    if rec.warnings:
        out["warnings"] = list(rec.warnings)
    if rec.notes:
        out["notes"] = list(rec.notes)
    return out


SPLIT_RULE = ("each territory's Table A2 bed is split over its outlets with weights "
              "w_j ∝ r_j³ (r_j: radius of the outlet's feeding segment; Murray), Σw = 1 per "
              "territory: V_sa0, G_q, C_a0, dC± scale with w_j, R_sa0 and R_v with 1/w_j")


def boundary_conditions(rec: RunRecord) -> dict:
    """Every boundary condition the run used, so that another solver can rebuild it
    (docs/model.md, "Reproducing a run elsewhere"): the inlet (aortic node, heart, each
    source's inflow condition), each
    outlet's bed (its share of the territory's Table A2 bed, venous and intracranial pressure,
    set-point, the final bed law) and the file with the final segment resistances."""
    from cow_cam.conversions import beds_from_topology

    scen, topo = rec.scenario, rec.topology
    sinks = topo["sinks"]
    beds = beds_from_topology(topo, scen.cam.territories)
    inlet = {"aortic_node": topo["aortic_node"], "heart": scen.heart.mode,
             "period_s": float(rec.period), "samples_per_cycle": scen.samples_per_cycle,
             "sources": [s["label"] for s in topo["sources"]],
             "inflow": {s["label"]: s.get("inflow", {"kind": "heart"}) for s in topo["sources"]}}
    if scen.heart.mode == "prescribed":
        from cow_heart.prescribed import default_waveform_path
        inlet["waveform"] = scen.heart.waveform or default_waveform_path()
        inlet["mean_mmHg"] = scen.heart.mean_mmHg
    outlets = []
    for j, k in enumerate(sinks):
        o = {"node": k["node"], "territory": k["territory"], "weight": float(beds.weight[j]),
             "R_sa0": float(beds.R_sa0[j]), "R_v": float(beds.R_v[j]),
             "V_sa0": float(beds.V_sa0[j]), "C_a0": float(beds.C_a0[j]),
             "G_q": float(beds.G_q[j]), "dC_plus": float(beds.dC_plus[j]),
             "dC_minus": float(beds.dC_minus[j]), "P_v": float(beds.P_v[j]),
             "P_ic": float(beds.P_ic[j]), "autoregulated": bool(scen.cam.enabled
                                                                  and not beds.impaired[j]),
             "q0_ml_s": None if rec.setpoints is None else float(rec.setpoints[j]),
             "mean_flow_ml_s": float(rec.outlet_flow[j]),
             "mean_pressure_mmHg": float(rec.outlet_pressure[j])}
        if rec.outlet_bed is not None:
            o["final_bed_resistance"] = float(rec.outlet_bed[j, 1])
        outlets.append(o)
    return {"inlet": inlet,
            "venous_pressure_mmHg": sorted({float(v) for v in beds.P_v}),
            "intracranial_pressure_mmHg": sorted({float(v) for v in beds.P_ic}),
            "outlet_split": SPLIT_RULE, "outlets": outlets,
            "units": {"resistance": "mmHg*s/mL", "volume": "mL", "compliance": "mL/mmHg",
                      "pressure": "mmHg", "flow": "mL/s"},
            "segment_resistances": "resistances.csv" if rec.segment_resistance is not None
            else None}


def write_resistances_csv(rec: RunRecord, path: str):
    """Per segment: the geometry, Eq 1's resistance and the run's final 0D resistance (after
    the Eq 9 updates from the 1D segments and with the stenoses' secant resistance, Eq 11)."""
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["segment", "label", "from", "to", "model", "length_mm", "radius_mm",
                    "resistance_eq1_mmHg_s_per_ml", "resistance_final_mmHg_s_per_ml"])
        for i, s in enumerate(rec.topology["segments"]):
            w.writerow([s["id"], s.get("label") or "", s["from"], s["to"], s["model"],
                        f"{s['length_mm']:.9g}", f"{s['radius_mm']:.9g}",
                        f"{s['resistance']:.12g}", f"{rec.segment_resistance[i]:.12g}"])


def territory_flows(rec: RunRecord) -> dict:
    terr = {}
    for k, q in zip(rec.topology["sinks"], rec.outlet_flow):
        terr[k["territory"]] = terr.get(k["territory"], 0.0) + float(q)
    return {t: {"mean_flow_ml_s": terr[t]} for t in ALL_TERRITORIES if t in terr}


def mass_residual(rec: RunRecord) -> float:
    """max over nodes and samples of |Σ Q_in − Σ Q_out| relative to the largest flow; with
    ``oned.mode: network``, of the cycle means (a compliant 1D segment stores volume within
    the cycle, so its middle's flow is not its ends' at every instant; over a periodic cycle
    the stored volume returns)."""
    topo = rec.topology
    idx = {n["id"]: i for i, n in enumerate(topo["nodes"])}
    oned = rec.scenario.oned
    flow = rec.segment_flow
    if oned.enabled and oned.mode == "network":
        flow = flow.mean(axis=1, keepdims=True)
    bal = np.zeros((len(idx), flow.shape[1]))
    for i, s in enumerate(topo["segments"]):
        bal[idx[s["from"]]] -= flow[i]
        bal[idx[s["to"]]] += flow[i]
    skip = {idx[k["node"]] for k in topo["sinks"]} | {
        idx[s["node"]] for s in topo["sources"] if s.get("inflow", {}).get("kind", "heart")
        != "heart"}
    if topo["aortic_node"] is not None:
        skip.add(idx[topo["aortic_node"]])
    keep = [i for i in range(len(idx)) if i not in skip]
    scale = max(np.max(np.abs(flow)), 1e-300)
    return float(np.max(np.abs(bal[keep])) / scale) if keep else 0.0


def write_scenario(scen, path: str):
    """The scenario as the run read it (defaults filled in, input paths absolute): the run
    directory re-runs with `cow run DIR/scenario.yaml`. A scenario file that already is this
    file (a study writes each run's scenario there before running it) is left as it is."""
    import yaml

    if os.path.exists(path) and os.path.exists(scen.path) and os.path.samefile(path, scen.path):
        return
    with open(path, "w") as f:
        f.write(f"# the scenario of this run, as read ({scen.path}), every option given\n")
        yaml.safe_dump({"name": scen.name, **scen.data}, f, sort_keys=False)


def write_flows_csv(rec: RunRecord, path: str):
    base = rec.baseline_flow
    q = rec.mean_flow
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["segment", "label", "from", "to", "mean_flow_ml_s", "baseline_mean_flow_ml_s",
                    "direction_change_vs_baseline", "represents"])
        for i, s in enumerate(rec.topology["segments"]):
            b = None if base is None else base.get(s["id"])
            change = "" if b is None else str(bool(b * q[i] < 0)).lower()
            w.writerow([s["id"], s.get("label") or "", s["from"], s["to"], f"{q[i]:.9g}",
                        "" if b is None else f"{b:.9g}", change, s.get("represents", "")])


def write_inversion_csvs(rec: RunRecord, out_dir: str):
    inv = rec.inversion
    with open(_safe_join(out_dir, "paths.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["path", "source", "sink", "territory", "segments", "x_p_ml_s"])
        for p, x in zip(inv["path_list"], inv["path_flow"]):
            w.writerow([p["id"], p["source"], p["sink"], p["territory"], " ".join(p["segments"]),
                        f"{x:.9g}"])
    with open(_safe_join(out_dir, "attribution.csv"), "w", newline="") as f:
        w = csv.writer(f)
        src = [s["label"] for s in rec.topology["sources"]]     # θ's columns, in this order
        w.writerow(["level", "name", "territory", *src])
        for k, row in zip(rec.topology["sinks"], inv["attribution"]):
            w.writerow(["sink", k["node"], k["territory"], *[f"{v:.9g}" for v in row]])
        for t, d in inv["territory_attribution"].items():
            w.writerow(["territory", t, t, *[f"{d.get(s, 0.0):.9g}" for s in src]])


def write_outputs(rec: RunRecord, out_dir: str, figures=True) -> dict:
    os.makedirs(out_dir, exist_ok=True)
    summ = summary(rec)
    tmp = _safe_join(out_dir, "summary.json.tmp")
    with open(tmp, "w") as f:
        json.dump(summ, f, indent=2, sort_keys=False)
    os.replace(tmp, _safe_join(out_dir, "summary.json"))
    write_flows_csv(rec, _safe_join(out_dir, "flows.csv"))
    write_waveforms(rec, _safe_join(out_dir, WAVEFORMS))
    write_scenario(rec.scenario, _safe_join(out_dir, "scenario.yaml"))
    with open(_safe_join(out_dir, "topology.json"), "w") as f:
        json.dump({k: v for k, v in rec.topology.items() if k not in ("version", "request_id")},
                  f, indent=1)
    if rec.segment_resistance is not None:
        write_resistances_csv(rec, _safe_join(out_dir, "resistances.csv"))
    if rec.inversion is not None:
        write_inversion_csvs(rec, out_dir)
    if figures:
        from cow_coordinator import figures as figs
        fig_dir = _safe_join(out_dir, "figures")
        os.makedirs(fig_dir, exist_ok=True)
        figs.run_figures(rec, summ, fig_dir)
    return summ

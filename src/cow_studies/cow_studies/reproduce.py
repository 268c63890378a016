"""`cow reproduce --out DIR [--quick] [--transport inprocess] [--modes segments network]`: every
condition of the paper, over ROS 2 with every node in its own process (or in-process: the same
loop and numbers), and one offline report — with each 1D coupling of ``--modes`` (both by
default: the report is the first's, the others' runs are under DIR/<mode>/runs, and
tables/modes.csv sets their results side by side).

Runs (each its own directory under DIR/runs with scenario.yaml, run.mcap, summary.json):
baseline, fetal_pca, hypoplastic_a1, each with and without CAM — the CAM runs with the Appendix B
ensemble (500 members; --quick 20); the RP1 stenosis sweep 0/20/50/80 % (--quick 0/80) with the
bisection of the reversals (not in --quick; its level runs without figures of their own: the
report shows the sweep's figure); and the autoregulation curve (in-process model).
DIR/report.html embeds every figure (PNG, base64) and table, no external resources; every
figure is also under DIR/figures and every table a CSV under DIR/tables; DIR/report.json holds
every number the report shows."""
from __future__ import annotations

import base64
import csv
import html
import json
import os
import sys
import time

import numpy as np

from cow_coordinator.api import simulate
from cow_coordinator.run import progress_line
from cow_coordinator.scenario import load_scenario
from cow_coordinator.velocity import tcd_comparison
from cow_interfaces.labels import COMMUNICATING, SOURCES

VARIANTS = ("baseline", "fetal_pca", "hypoplastic_a1")
#: the share a territory must take from a source for "mostly / almost exclusively / almost
#: entirely supplied by" to count as holding (docs/validation.md)
ALMOST_ALL = 0.8
#: a comparison claim that holds by less than this (percentage points of a share) is WEAK: it
#: rests on a difference near the model's own precision and the literature's resolution
WEAK_PP = 1.0


class Progress:
    """Progress of the whole reproduction on stderr: an overall bar (runs done of all, elapsed,
    ETA) and a bar for the running step, whose fraction is its elapsed time against the
    median wall time of the runs finished so far (a run's number of outer iterations is not
    known in advance; "~" marks the estimate), with the step's latest progress line. On a
    terminal both bars redraw in place at each of the step's progress lines; otherwise one
    line is written per finished step."""

    BAR = 30

    def __init__(self, total, stream=None, clock=time.monotonic):
        self.total = total
        self.done = 0
        self.clock = clock
        self.t0 = clock()
        self.walls = []                   # wall times of the finished single runs
        self.current = None               # (name, start time, runs it holds or None)
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty() if hasattr(self.stream, "isatty") else False

    @classmethod
    def _bar(cls, fraction):
        k = int(round(cls.BAR * min(max(fraction, 0.0), 1.0)))
        return f"[{'#' * k}{'.' * (cls.BAR - k)}]"

    def bar(self):
        """The overall bar: runs done of all, elapsed, ETA."""
        el = self.clock() - self.t0
        eta = el / self.done * (self.total - self.done) if self.done else float("nan")
        return (f"{self._bar(self.done / max(self.total, 1))} {self.done}/{self.total} runs, "
                f"{el:5.0f} s elapsed, ETA {eta:4.0f} s")

    def step_bar(self):
        """The running step's bar: elapsed against the median finished run (capped at 99 %
        until it finishes); without a finished run yet, the elapsed time only."""
        if self.current is None:
            return ""
        name, t_start, runs = self.current
        el = self.clock() - t_start
        if not self.walls or runs is None:
            return f"{name} {el:4.0f} s"
        expected = runs * float(np.median(self.walls))
        f = min(el / expected, 0.99)
        return f"{name} {self._bar(f)} ~{100 * f:3.0f} % ({el:.0f} of ~{expected:.0f} s)"

    def start(self, name, runs=1, text="starting"):
        """A step begins: ``runs`` single runs long (None: not known in advance)."""
        self.current = (name, self.clock(), runs)
        self.line(name, text)

    def line(self, name, text):
        if self.current is None or self.current[0] != name:
            self.current = (name, self.clock(), None)
        if self.tty:
            self.stream.write(f"\r{self.bar()} | {self.step_bar()} | {text[-40:]}".ljust(150))
            self.stream.flush()

    def finished(self, name, wall, single_run=True):
        """A step is done; ``single_run`` steps (one `cow run`) set the expected wall time."""
        self.done += 1
        if single_run:
            self.walls.append(wall)
        self.current = None
        self.stream.write(("\r" if self.tty else "") +
                          f"{self.bar()} | {name} done in {wall:.0f} s".ljust(150) + "\n")
        self.stream.flush()


def _run(prog, scen, out_dir, baseline=None, transport="ros"):
    """One condition, in runs/<name>: over ROS 2 (every node in its own process, recorded) or
    in-process."""
    d = os.path.join(out_dir, "runs", scen.name)
    t0 = time.monotonic()
    prog.start(scen.name)
    res = simulate(scen, transport=transport, out=d, baseline=baseline,
                   on_progress=lambda m: prog.line(scen.name, progress_line(m, t0)))
    if not res.ok:
        from cow_interfaces.errors import ConfigError
        raise ConfigError(f"run {d} failed: {res.message}")
    prog.finished(scen.name, time.monotonic() - t0)
    return res


#: the 1D couplings a reproduction compares (the first is the report's own; docs/model.md)
MODES = ("segments", "network")


def _scenario(name, mode, **overrides):
    """A shipped scenario in 1D mode ``mode`` (named whatever the default: a reproduction's
    mode is the one it says; the scenario's other 1D options kept)."""
    overrides["oned"] = {"mode": mode}
    return load_scenario(name, **overrides)


def run_all(out_dir, quick=False, stream=None, transport="ros", mode="segments", curve=True):
    """Every run of the report with the 1D coupling ``mode``: the six conditions, the RP1
    sweep and (``curve``) the autoregulation curve — 0D + CAM in the per-segment mode, as the
    paper's; the coupled network at every point in the network mode."""
    from cow_studies.autoregulation import autoregulation_curve
    from cow_studies.sweep import sweep

    members = 20 if quick else 500
    levels = [0, 80] if quick else [0, 20, 50, 80]
    prog = Progress(len(VARIANTS) * 2 + 1 + bool(curve), stream)
    summaries, results = {}, {}
    for v in VARIANTS:
        base = results.get("baseline") if v != "baseline" else None   # baseline: its own Q_0
        scen = _scenario(v, mode, inversion={"enabled": True, "ensemble": {"members": members}})
        results[v] = _run(prog, scen, out_dir, base, transport)
        results[v + "_nocam"] = _run(prog, _scenario(v + "_nocam", mode), out_dir, base,
                                     transport)
    summaries = {k: r.summary for k, r in results.items()}
    t0 = time.monotonic()
    prog.start("stenosis sweep RP1", len(levels) if quick else None,
               f"levels {levels}" + (" + bisection" if not quick else ""))
    # the report shows the sweep's own figure; its level runs draw none (a run's figures cost
    # more than its in-process run, and the bisection makes a dozen of them)
    sw = sweep(_scenario("baseline", mode), "RP1", levels,
               os.path.join(out_dir, "runs", "sweep_rp1"), bisect=not quick,
               transport=transport, quiet=False, stream=prog.stream, figures=False).doc
    prog.finished("stenosis sweep RP1", time.monotonic() - t0, single_run=False)
    auto = None
    if curve:
        t0 = time.monotonic()
        prog.start("autoregulation curve", None)
        auto = autoregulation_curve(_scenario("baseline", mode),
                                    out=os.path.join(out_dir, "runs", "autoregulation"),
                                    oned=mode != "segments").doc
        prog.finished("autoregulation curve", time.monotonic() - t0, single_run=False)
    return summaries, sw, auto


# ---------------------------------------------------------------------------- claims
def _rows(s):
    return {r["row"]: r for r in s["zarrinkoob"]["rows"].values()}


def _q(s, label):
    return s["vessels"].get(label, {}).get("mean_flow_ml_s", 0.0)


def _comm(s, label):
    return s["communicating"].get(label, {}).get("mean_flow_ml_s", float("nan"))


def claims(S, sw, auto):
    """(id, the paper's statement, section, measured, PASS?) for every testable claim."""
    b, f, a = S["baseline"], S["fetal_pca"], S["hypoplastic_a1"]
    fn, an = S["fetal_pca_nocam"], S["hypoplastic_a1_nocam"]
    lv = {e["level"]: e for e in sw["levels"]}
    top = max(lv)
    out = []

    def add(cid, text, where, measured, ok, margin_pp=None):
        """ok None: the claim needs a run this report did not make (--quick). margin_pp: the
        smallest difference (percentage points of a share) a comparison claim rests on; a pass
        by less than WEAK_PP is marked weak."""
        out.append({"id": cid, "claim": text, "section": where, "measured": measured,
                    "pass": None if ok is None else bool(ok),
                    "weak": bool(ok) and margin_pp is not None and margin_pp < WEAK_PP})

    z = b["zarrinkoob"]
    add("C1", "Baseline: all simulated fractions within Zarrinkoob mean ± SD", "3.1, Fig 3b",
        f"{z['passed']}/10 within", z["passed"] == 10)
    acoa, a1 = abs(_comm(b, "ACoA")), _q(b, "RA1")
    pcoa = max(abs(_comm(b, "RPCoA")), abs(_comm(b, "LPCoA")))
    add("C2", "Baseline: communicating arteries carry small flow, ACoA negligible", "3.1, Fig 3a",
        f"|ACoA| {acoa:.3f} mL/s = {100 * acoa / a1:.1f} % of A1; |PCoA| ≤ {pcoa:.3f} mL/s",
        acoa < 0.1 * a1 and pcoa < 0.5 * _q(b, "RP1"))
    att = b["attribution"]
    mca = min(att["RMCA"]["RICA"], att["LMCA"]["LICA"])
    pca = min(att["RPCA"]["RVA"] + att["RPCA"]["LVA"], att["LPCA"]["RVA"] + att["LPCA"]["LVA"])
    add("C3", "Baseline: MCA territories mostly ipsilateral ICA, PCA almost entirely vertebral",
        "3.1, Fig 3c, 4.2", f"MCA ≥ {100 * mca:.0f} % ipsi ICA; PCA ≥ {100 * pca:.0f} % VAs",
        mca >= ALMOST_ALL and pca >= ALMOST_ALL)
    zf = f["zarrinkoob"]
    add("C4", "Fetal PCA with CAM: fractions within clinical ranges", "3.2, Fig 4b",
        f"{zf['passed']}/10 within", zf["passed"] >= 9)
    dq = {k: _q(f, k) - _q(b, k) for k in ("RICA", "LICA", "RVA", "LVA")}
    add("C5", "Fetal PCA: ipsi-ICA largest increase, cont-ICA minor rise, VAs fall", "3.2, Fig 4a",
        ", ".join(f"{k} {v:+.3f}" for k, v in dq.items()) + " mL/s",
        dq["RICA"] == max(dq.values()) and dq["LICA"] >= 0 and dq["RVA"] < 0 and dq["LVA"] < 0)
    inc = all(abs(_comm(f, k)) > abs(_comm(b, k)) for k in COMMUNICATING)
    rev = f["communicating"]["RPCoA"]["reversed_vs_baseline"] and \
        f["communicating"]["ACoA"]["reversed_vs_baseline"]
    add("C6", "Fetal PCA: all communicating arteries carry more flow; ipsi-PCoA and ACoA reverse",
        "3.2, Fig 4a", ", ".join(f"{k} {_comm(b, k):+.3f} → {_comm(f, k):+.3f}"
                                 for k in COMMUNICATING), inc and rev)
    rf, rfn = _rows(f), _rows(fn)
    add("C7", "Fetal PCA without CAM: ipsi-PCA ischaemia, cont-PCA hyperperfusion", "3.2, Fig 4b",
        f"ipsi PCA {rfn['ipsi_PCA']['model_pct']:.2f} % (CAM {rf['ipsi_PCA']['model_pct']:.2f}),"
        f" cont PCA {rfn['contra_PCA']['model_pct']:.2f} % (CAM {rf['contra_PCA']['model_pct']:.2f})",
        rfn["ipsi_PCA"]["model_pct"] < rf["ipsi_PCA"]["model_pct"] and
        rfn["contra_PCA"]["model_pct"] > rf["contra_PCA"]["model_pct"],
        margin_pp=min(abs(rfn[k]["model_pct"] - rf[k]["model_pct"])
                      for k in ("ipsi_PCA", "contra_PCA")))
    add("C8", "Fetal PCA: ipsi-PCA almost exclusively supplied by the ipsi-ICA", "3.2, Fig 4c",
        f"RPCA from RICA {100 * f['attribution']['RPCA']['RICA']:.0f} %, VAs "
        f"{100 * (f['attribution']['RPCA']['RVA'] + f['attribution']['RPCA']['LVA']):.0f} %",
        f["attribution"]["RPCA"]["RICA"] >= ALMOST_ALL)
    za = a["zarrinkoob"]
    add("C9", "Hypoplastic A1 with CAM: fractions within clinical ranges", "3.2, Fig 5b",
        f"{za['passed']}/10 within (misses: " + ", ".join(
            r["row"] for r in za["rows"].values() if not r["within"]) + ")", za["passed"] >= 9)
    add("C10", "Hypoplastic A1: ipsi-ICA decreases, cont-ICA substantial increase", "3.2, Fig 5a",
        f"RICA {_q(b, 'RICA'):.3f} → {_q(a, 'RICA'):.3f}, LICA {_q(b, 'LICA'):.3f} → "
        f"{_q(a, 'LICA'):.3f} mL/s", _q(a, "RICA") < _q(b, "RICA") and
        _q(a, "LICA") > 1.2 * _q(b, "LICA"))
    add("C11", "Hypoplastic A1: ACoA fully activated with reversal", "3.2, Fig 5",
        f"ACoA {_comm(b, 'ACoA'):+.3f} → {_comm(a, 'ACoA'):+.3f} mL/s",
        abs(_comm(a, "ACoA")) > 10 * acoa and a["communicating"]["ACoA"]["reversed_vs_baseline"])
    ra, ran = _rows(a), _rows(an)
    add("C12", "Hypoplastic A1 without CAM: cont-ACA ischaemia", "3.2, Fig 5b",
        f"cont ACA (A1) {ran['contra_ACA']['model_pct']:.2f} % vs {ra['contra_ACA']['model_pct']:.2f}"
        f" % with CAM", ran["contra_ACA"]["model_pct"] < ra["contra_ACA"]["model_pct"],
        margin_pp=abs(ran["contra_ACA"]["model_pct"] - ra["contra_ACA"]["model_pct"]))
    aca = min(a["attribution"]["RACA"]["LICA"], a["attribution"]["LACA"]["LICA"])
    add("C13", "Hypoplastic A1: ACA region almost entirely supplied by the cont-ICA", "3.2, Fig 5c",
        f"ACA territories ≥ {100 * aca:.0f} % LICA", aca >= ALMOST_ALL)
    add("C14", "ACoA the most sensitive collateral: markedly increased in both variants",
        "3.2, Fig 6b", f"×{abs(_comm(f, 'ACoA')) / acoa:.1f} (fetal), "
                       f"×{abs(_comm(a, 'ACoA')) / acoa:.1f} (A1)",
        abs(_comm(f, "ACoA")) > 3 * acoa and abs(_comm(a, "ACoA")) > 3 * acoa)
    text15 = "RP1 stenosis 20 %: ACoA direction already reversed"
    if 20 in lv:
        add("C15", text15, "4.1, Fig 7",
            f"ACoA {lv[20]['communicating']['ACoA']['mean_flow_ml_s']:+.3f} mL/s at 20 %"
            + (f"; reverses at {sw['bisection']['ACoA']['level_pct']:g} %"
               if sw.get("bisection", {}).get("ACoA", {}).get("reverses") else ""),
            lv[20]["reversed"]["ACoA"])
    else:
        add("C15", text15, "4.1, Fig 7", "level 20 % not run (--quick)", None)
    add("C16", f"RP1 stenosis {top:g} %: ACoA and ipsi-PCoA reversed", "4.1, Fig 7",
        f"ACoA {lv[top]['communicating']['ACoA']['mean_flow_ml_s']:+.3f}, RPCoA "
        f"{lv[top]['communicating']['RPCoA']['mean_flow_ml_s']:+.3f} mL/s",
        lv[top]["reversed"]["ACoA"] and lv[top]["reversed"]["RPCoA"])
    c0 = lv[0]["communicating"]["LPCoA"]["mean_flow_ml_s"]
    ct = lv[top]["communicating"]["LPCoA"]["mean_flow_ml_s"]
    add("C17", "Cont-PCoA grows without reversing", "4.1, Fig 7",
        f"LPCoA {c0:+.3f} → {ct:+.3f} mL/s", not any(e["reversed"]["LPCoA"]
                                                      for e in sw["levels"]) and abs(ct) > abs(c0))
    dev = {k: abs(lv[top]["communicating"][k]["mean_flow_ml_s"] - _comm(f, k)) /
           abs(_comm(f, k)) for k in COMMUNICATING}
    add("C18", f"{top:g} % stenosis approaches the fetal-type configuration", "4.1, Fig 7 table",
        ", ".join(f"{k} {100 * v:.0f} %" for k, v in dev.items()) + " from fetal PCA",
        max(dev.values()) <= 0.25)
    bis = sw.get("bisection") or {}
    text19 = "Early ACoA reversal followed by ipsi-PCoA activation"
    if bis.get("order"):
        add("C19", text19, "Abstract, 4.1",
            ", ".join(f"{k} at {bis[k]['level_pct']:g} %" for k in bis["order"]),
            bis["order"][:2] == ["ACoA", "RPCoA"])
    else:
        first = {k: min((e["level"] for e in sw["levels"] if e["reversed"][k]), default=None)
                 for k in ("ACoA", "RPCoA")}
        resolved = None not in first.values() and first["ACoA"] != first["RPCoA"]
        add("C19", text19, "Abstract, 4.1", "first reversed level: " + ", ".join(
            f"{k} {v if v is not None else '—'} %" for k, v in first.items())
            + ("" if resolved else " (not resolved by these levels; bisection not run)"),
            first["ACoA"] < first["RPCoA"] if resolved else None)
    text20 = "CAM stabilises territory flow over the autoregulation range"
    if auto is None:
        add("C20", text20, "4.3", "the curve not run (--quick)", None)
        return out
    lo, hi = auto["plateau_mmHg_cam"] or (None, None)
    add("C20", text20, "4.3",
        f"plateau (±15 %) {lo}–{hi} mmHg with CAM, {auto['plateau_mmHg_nocam']} without",
        lo is not None and lo <= 60 and hi >= 120)
    return out


def mode_row(mode, S, sw, auto, claim_rows) -> dict:
    """What the side-by-side table of the 1D modes shows of one mode's reproduction: the
    Zarrinkoob fractions within the clinical ranges (the three anatomies with CAM), the
    baseline's absolute flows within them, the claims that hold, the RP1 sweep's first
    reversals, the plateau, and the baseline's pulsatility."""
    frac = [S[v]["zarrinkoob"] for v in VARIANTS]
    absolute = [S["baseline"].get("zarrinkoob_absolute", {})]
    tested = [c for c in claim_rows if c["pass"] is not None]
    wf = S["baseline"]["waveforms"]
    return {"mode": mode,
            "fractions": [sum(z["passed"] for z in frac), sum(z["total"] for z in frac)],
            "absolute": [sum(a.get("passed", 0) for a in absolute),
                         sum(a.get("total", 0) for a in absolute)],
            "claims": [sum(bool(c["pass"]) for c in tested), len(tested)],
            "failed_claims": [c["id"] for c in tested if not c["pass"]],
            "thresholds": sw.get("bisection") or {},
            "plateau_mmHg_cam": None if auto is None else auto["plateau_mmHg_cam"],
            "pi": {v: wf[v]["pi"] for v in ("RMCA", "RICA", "BA") if v in wf},
            "ri_mca": wf.get("RMCA", {}).get("ri"),
            "wall_s": sum(s["timing_s"]["total"] for s in S.values())}


def modes_table(rows) -> tuple:
    """(header, rows) of tables/modes.csv."""
    header = ["oned.mode", "Zarrinkoob fractions within (with CAM)",
              "baseline absolute flows within",
              "claims hold", "failed claims", "RP1 first reversals (bisection, %)",
              "plateau with CAM (mmHg)", "MCA PI", "MCA RI", "ICA PI", "BA PI",
              "runs' wall time (s)"]
    out = []
    for r in rows:
        th = ", ".join(f"{k} {v['level_pct']:g}" if v.get("reverses") else f"{k} none"
                       for k, v in r["thresholds"].items() if k != "order") or "not bisected"
        pl = r["plateau_mmHg_cam"]
        out.append([r["mode"], f"{r['fractions'][0]}/{r['fractions'][1]}",
                    f"{r['absolute'][0]}/{r['absolute'][1]}",
                    f"{r['claims'][0]}/{r['claims'][1]}", " ".join(r["failed_claims"]), th,
                    "not run" if pl is None else f"{pl[0]}–{pl[1]}",
                    *[None if x is None else round(x, 2) for x in
                      (r["pi"].get("RMCA"), r["ri_mca"], r["pi"].get("RICA"),
                       r["pi"].get("BA"))], round(r["wall_s"], 1)])
    return header, out


# ---------------------------------------------------------------------------- figures, tables
def _topology(run_dir):
    """The solved network of a run (its last condition's topology)."""
    with open(os.path.join(run_dir, "topology.json")) as f:
        return json.load(f)


def _flows(run_dir):
    with open(os.path.join(run_dir, "flows.csv")) as f:
        return {r["segment"]: float(r["mean_flow_ml_s"]) for r in csv.DictReader(f)}


def flow_change(ids, base, now):
    """Per segment id the change of the mean flow's magnitude from baseline, in % of the
    baseline's (the colour of a change map), the label each shows — that change, or, where the
    flow reversed or started from zero, baseline → now in mL/s — and the reversed ids."""
    change, texts, rev = [], {}, set()
    for i in ids:
        b, q = base.get(i, 0.0), now[i]
        if b * q < 0 or abs(b) <= 1e-9:
            change.append(0.0 if abs(b) <= 1e-9 else 100.0 * (abs(q) - abs(b)) / abs(b))
            texts[i] = f"{b:+.3f} → {q:+.3f} mL/s"
            if b * q < 0:
                rev.add(i)
        else:
            change.append(100.0 * (abs(q) - abs(b)) / abs(b))
            texts[i] = f"{change[-1]:+.0f} %"
    return np.array(change), texts, rev


def _sink_flows(run_dir):
    """(sink node → {source: path flow mL/s}) from paths.csv."""
    out = {}
    with open(os.path.join(run_dir, "paths.csv")) as f:
        for r in csv.DictReader(f):
            out.setdefault(r["sink"], dict.fromkeys(SOURCES, 0.0))[r["source"]] += float(
                r["x_p_ml_s"])
    return out


def figures(out_dir, S, sw, auto):
    from cow_coordinator import figures as F

    fig_dir = os.path.join(out_dir, "figures")
    os.makedirs(fig_dir, exist_ok=True)
    runs = os.path.join(out_dir, "runs")
    made = {}
    base_flows = _flows(os.path.join(runs, "baseline"))
    base_sinks = _sink_flows(os.path.join(runs, "baseline"))
    for v in VARIANTS:
        d = os.path.join(runs, v)
        topo = _topology(d)
        q = _flows(d)
        ids = [s["id"] for s in topo["segments"]]
        flow = np.array([q[i] for i in ids])
        if v == "baseline":
            F.network_map(topo, flow, os.path.join(fig_dir, "fig3a_network_flow.png"),
                          "baseline: mean flow (mL/s), arrows: direction in the CoW")
            made["fig3a"] = "fig3a_network_flow.png"
        else:
            change, texts, rev = flow_change(ids, base_flows, q)
            key = "fig4a" if v == "fetal_pca" else "fig5a"
            F.network_map(topo, change, os.path.join(fig_dir, f"{key}_{v}_change.png"),
                          f"{v}: change of the flow's magnitude from baseline (%; colour "
                          "saturates at ±100 %); ↻ reversed: baseline → now, mL/s",
                          cmap="RdBu_r", label="change of |Q| from baseline (%)",
                          reversed_ids=rev, unit="% change; ↻: mL/s", texts=texts,
                          limits=(-100.0, 100.0), flow=flow)
            made[key] = f"{key}_{v}_change.png"
        key = {"baseline": "fig3b", "fetal_pca": "fig4b", "hypoplastic_a1": "fig5b"}[v]
        F.zarrinkoob_bars(S[v]["zarrinkoob"], os.path.join(fig_dir, f"{key}_{v}_zarrinkoob.png"),
                          f"{v} vs Zarrinkoob 2015", extra=S[v + "_nocam"]["zarrinkoob"])
        made[key] = f"{key}_{v}_zarrinkoob.png"
        sinks = _sink_flows(d)
        nodes = [k["node"] for k in topo["sinks"]]
        if v == "baseline":
            mat = np.array([[sinks.get(n, {}).get(s, 0.0) for s in SOURCES] for n in nodes])
            F.attribution_heatmap(topo, mat, os.path.join(fig_dir, "fig8a_contributions.png"),
                                  "baseline: source → sink flow (mL/s)", SOURCES, label="mL/s")
            made["fig8a"] = "fig8a_contributions.png"
            th = mat / np.maximum(mat.sum(axis=1, keepdims=True), 1e-300)
            F.attribution_heatmap(topo, th, os.path.join(fig_dir, "fig3c_attribution.png"),
                                  "baseline: θ (Eq 16)", SOURCES)
            made["fig3c"] = "fig3c_attribution.png"
        else:
            def frac(m, n):
                row = np.array([m.get(n, {}).get(s, 0.0) for s in SOURCES])
                return row / max(row.sum(), 1e-300)
            mat = np.array([100 * (frac(sinks, n) - frac(base_sinks, n)) for n in nodes])
            key = "fig8b" if v == "fetal_pca" else "fig8c"
            F.attribution_heatmap(topo, mat, os.path.join(fig_dir, f"{key}_{v}_change.png"),
                                  f"{v}: change of θ from baseline (percentage points)",
                                  SOURCES, label="Δθ (%)", center=True)
            made[key] = f"{key}_{v}_change.png"
            th = np.array([frac(sinks, n) for n in nodes])
            k2 = "fig4c" if v == "fetal_pca" else "fig5c"
            F.attribution_heatmap(topo, th, os.path.join(fig_dir, f"{k2}_{v}_attribution.png"),
                                  f"{v}: θ (Eq 16)", SOURCES)
            made[k2] = f"{k2}_{v}_attribution.png"
        ens = os.path.join(d, "figures", "ensemble.png")
        if os.path.exists(ens):
            import shutil
            shutil.copy(ens, os.path.join(fig_dir, f"figB1_{v}_ensemble.png"))
            made[f"figB1_{v}"] = f"figB1_{v}_ensemble.png"
    conds = [(v, {k: _comm(S[v], k) for k in COMMUNICATING}) for v in VARIANTS]
    conds += [(f"RP1 {e['level']:g} %", {k: e["communicating"][k]["mean_flow_ml_s"]
                                         for k in COMMUNICATING if k in e["communicating"]})
              for e in sorted(sw["levels"], key=lambda e: float(e["level"]))]
    from cow_studies.figures import communicating_bars
    communicating_bars(conds, os.path.join(fig_dir, "fig6b_fig7_communicating.png"),
                         "communicating arteries: variants and RP1 stenosis")
    made["fig6b"] = "fig6b_fig7_communicating.png"
    import shutil
    shutil.copy(os.path.join(runs, "sweep_rp1", "figures", "sweep.png"),
                os.path.join(fig_dir, "fig7_sweep.png"))
    made["fig7"] = "fig7_sweep.png"
    shutil.copy(os.path.join(runs, "autoregulation", "figures", "autoregulation.png"),
                os.path.join(fig_dir, "autoregulation.png"))
    made["autoregulation"] = "autoregulation.png"
    shutil.copy(os.path.join(runs, "baseline", "figures", "velocity_waveforms.png"),
                os.path.join(fig_dir, "velocity_waveforms.png"))
    made["velocity"] = "velocity_waveforms.png"
    return made


def verdict(c):
    if c.get("weak"):
        return "WEAK"
    return {True: "PASS", False: "FAIL", None: "NOT RUN"}[c["pass"]]


def claim_count(claim_rows):
    tested = [c for c in claim_rows if c["pass"] is not None]
    n = sum(c["pass"] for c in tested)
    weak = sum(bool(c.get("weak")) for c in tested)
    return (f"{n} of {len(tested)} tested claims hold"
            + (f" ({weak} of them weakly: by less than {WEAK_PP:g} percentage point)" if weak
               else "")
            + (f" ({len(claim_rows) - len(tested)} not run)" if len(tested) < len(claim_rows)
               else ""))


def tables(out_dir, S, sw, claim_rows, tcd):
    tdir = os.path.join(out_dir, "tables")
    os.makedirs(tdir, exist_ok=True)
    t = {}

    def write(name, header, rows):
        with open(os.path.join(tdir, name), "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(header)
            w.writerows(rows)
        t[name] = (header, rows)

    rows = []
    for v in VARIANTS:
        for cam in ("", "_nocam"):
            for lab, r in S[v + cam]["zarrinkoob"]["rows"].items():
                rows.append([v, "on" if not cam else "off", r["row"], lab, round(r["model_pct"], 1),
                             r["mean_pct"], r["sd_pct"], "PASS" if r["within"] else "FAIL"])
    write("zarrinkoob.csv", ["condition", "cam", "row", "vessel", "model_pct", "mean_pct",
                             "sd_pct", "within"], rows)
    rows = []
    for v in VARIANTS:
        for lab, r in S[v].get("zarrinkoob_absolute", {}).get("rows", {}).items():
            rows.append([v, r["row"], lab, round(r["model_ml_min"], 2), r["mean_ml_min"],
                         r["sd_ml_min"], "PASS" if r["within"] else "FAIL", r["confidence"]])
    write("zarrinkoob_absolute.csv", ["condition", "row", "vessel", "model_ml_min",
                                      "mean_ml_min", "sd_ml_min", "within", "confidence"], rows)
    rows = []
    base = S["baseline"]
    for name, s in [(v, S[v]) for v in ("baseline", "fetal_pca", "hypoplastic_a1")] + [
            (f"RP1 {e['level']} %", e) for e in sw["levels"]]:
        for k in COMMUNICATING:
            if k in s["communicating"]:
                q = s["communicating"][k]["mean_flow_ml_s"]
                b = base["communicating"][k]["mean_flow_ml_s"]
                rows.append([name, k, round(q, 6), round(100 * (abs(q) - abs(b)) / abs(b), 2),
                             "↻" if b * q < 0 else ""])
    write("communicating.csv", ["condition", "artery", "mean_flow_ml_s",
                                "magnitude_change_pct", "reversed"], rows)
    rows = []
    for v in VARIANTS:
        for terr, d in S[v]["attribution"].items():
            rows.append([v, terr] + [round(d[s], 6) for s in SOURCES])
    write("attribution.csv", ["condition", "territory", *SOURCES], rows)
    write("tcd.csv", ["vessel", "model", "v_mean_cm_s", "envelope_2v_cm_s", "normal_mean_cm_s",
                      "normal_sd_cm_s", "source", "normal_over_model", "pi", "band_meets_normal"],
          [[r["vessel"], r["model"], round(r["model_v_mean_cm_s"], 1),
            round(r["model_envelope_cm_s"][1], 1), r["normal_mean_cm_s"], r["normal_sd_cm_s"],
            r["source"], round(r["ratio"], 2), round(r["pi"], 2),
            "PASS" if r["overlaps"] else "FAIL"] for r in tcd])
    write("claims.csv", ["id", "claim", "section", "measured", "result"],
          [[c["id"], c["claim"], c["section"], c["measured"], verdict(c)] for c in claim_rows])
    rows = []
    for name, s in S.items():
        tm = s["timing_s"]
        rows.append([name] + [round(tm.get(k, 0.0), 3) for k in
                              ("total", "heart", "network_0d", "network_1d", "cam", "inversion",
                               "transport")])
    write("timing.csv", ["run", "total_s", "heart_s", "network_0d_s", "network_1d_s", "cam_s",
                         "inversion_s", "transport_s"], rows)
    return t


CELL_CLASS = {"PASS": "pass", "FAIL": "fail", "WEAK": "weak"}


def report_html(out_dir, made, tabs, claim_rows, data, quick):
    def img(name):
        with open(os.path.join(out_dir, "figures", name), "rb") as f:
            b64 = base64.b64encode(f.read()).decode()
        return f'<img alt="{html.escape(name)}" src="data:image/png;base64,{b64}">'

    def table(name):
        header, rows = tabs[name]
        h = "".join(f"<th>{html.escape(str(c))}</th>" for c in header)
        body = "".join("<tr>" + "".join(
            f'<td class="{CELL_CLASS.get(c, "")}">'
            f"{html.escape(str(c))}</td>" for c in r) + "</tr>" for r in rows)
        return f"<table><tr>{h}</tr>{body}</table>"

    sections = [
        ("Claims checked", f"<p>{claim_count(claim_rows)}.</p>" + table("claims.csv")),
        ("Fig 3a / 4a / 5a — the network", "".join(img(made[k]) for k in ("fig3a", "fig4a",
                                                                           "fig5a"))),
        ("Fig 3b / 4b / 5b / 6d — Zarrinkoob 2015", "".join(
            img(made[k]) for k in ("fig3b", "fig4b", "fig5b")) + table("zarrinkoob.csv")),
        ("Absolute flows — Zarrinkoob 2015 (mL/min, with CAM)",
         "<p>Confidence of each literature value (data/zarrinkoob2015.csv): A stated in the "
         "paper, B two secondary sources agree, C back-derived.</p>"
         + table("zarrinkoob_absolute.csv")),
        ("Fig 3c / 4c / 5c and Fig 8 — source → sink contributions", "".join(
            img(made[k]) for k in ("fig3c", "fig8a", "fig4c", "fig8b", "fig5c", "fig8c"))
         + table("attribution.csv")),
        ("Fig 6b and the Fig 7 table — communicating arteries", img(made["fig6b"])
         + img(made["fig7"]) + table("communicating.csv")),
        ("Fig B1 — robustness ensemble", "".join(img(made[k]) for k in made
                                                 if k.startswith("figB1"))),
        ("Autoregulation", img(made["autoregulation"])),
        ("The 1D couplings side by side",
         "<p>The same reproduction with each <code>oned.mode</code> (docs/model.md): "
         "<code>segments</code>, every 1D segment driven by its two 0D nodes (the paper's "
         "Eq 9 loop), and <code>network</code>, the 1D segments one network coupled at its "
         "junctions with Windkessel beds (the other mode's runs are under its directory). "
         "The autoregulation curve of the network mode couples the network at every point "
         "(not in --quick).</p>" + table("modes.csv")),
        ("Velocities against normal TCD (baseline)",
         "<p>Model: cross-sectional mean velocity (1D segments: Q/A at the midpoint over the "
         "last 1D cycle); TCD reads the spectral envelope, between that mean (flat profile) and "
         "twice it (parabolic). band_meets_normal: the band [v, 2v] meets the normal mean ± SD; "
         "normal_over_model: the envelope-to-mean ratio the normal value implies. Sources: "
         "HEN Hennerici et al. 1987 (under 40 years), AAS Aaslid et al. 1982 "
         "(cow_coordinator/data/tcd_normals.csv). Normal MCA PI is commonly quoted as about "
         "0.6-1.1.</p>" + img(made["velocity"]) + table("tcd.csv")),
        ("Timing", table("timing.csv")),
    ]
    toc = "".join(f'<li><a href="#s{i}">{html.escape(t)}</a></li>'
                  for i, (t, _) in enumerate(sections))
    body = "".join(f'<h2 id="s{i}">{html.escape(t)}</h2>{c}' for i, (t, c) in enumerate(sections))
    doc = f"""<!DOCTYPE html><html><head><meta charset="utf-8"><title>cowsim reproduction</title>
<style>body{{font-family:sans-serif;max-width:1200px;margin:auto;padding:1em}}
img{{max-width:100%;margin:.5em 0;border:1px solid #ddd}}table{{border-collapse:collapse;
font-size:12px;margin:.5em 0}}td,th{{border:1px solid #ccc;padding:2px 6px}}
td.pass{{background:#dfd}}td.fail{{background:#fdd}}td.weak{{background:#ffd}}</style></head><body>
<h1>cowsim — reproduction of Liu et al.</h1><p>Generated {time.strftime('%Y-%m-%d %H:%M:%S')}
{'(quick mode: fewer ensemble members and stenosis levels)' if quick else ''}; every run was a
full ROS 2 run with each node in its own process (run directories under runs/).</p>
<ol>{toc}</ol>{body}
<script type="application/json" id="report-data">{html.escape(json.dumps(data))}</script>
</body></html>"""
    with open(os.path.join(out_dir, "report.html"), "w") as f:
        f.write(doc)


def reproduce(out_dir, quick=False, stream=None, transport="ros", modes=MODES):
    """The report of the first of ``modes`` (its runs under DIR/runs), every other mode's
    runs under DIR/<mode>/runs, and the modes side by side (tables/modes.csv)."""
    out_dir = os.path.abspath(out_dir)
    os.makedirs(out_dir, exist_ok=True)
    t0 = time.monotonic()
    S, sw, auto = run_all(out_dir, quick, stream, transport, modes[0])
    claim_rows = claims(S, sw, auto)
    side = [mode_row(modes[0], S, sw, auto, claim_rows)]
    for mode in modes[1:]:
        other = run_all(os.path.join(out_dir, mode), quick, stream, transport, mode,
                        curve=not quick)
        side.append(mode_row(mode, *other, claims(*other)))
    made = figures(out_dir, S, sw, auto)
    tcd = tcd_comparison(S["baseline"]["waveforms"])
    tabs = tables(out_dir, S, sw, claim_rows, tcd)
    header, rows = modes_table(side)
    with open(os.path.join(out_dir, "tables", "modes.csv"), "w", newline="") as f:
        csv.writer(f).writerows([header, *rows])
    tabs["modes.csv"] = (header, rows)
    data = {"summaries": {k: {key: v[key] for key in ("zarrinkoob", "zarrinkoob_absolute",
                                                        "communicating", "attribution",
                                                        "vessels", "territories")
                              if key in v} for k, v in S.items()},
            "sweep": sw, "autoregulation": {k: auto[k] for k in ("plateau_mmHg_cam",
                                                                  "plateau_mmHg_nocam")},
            "tcd": tcd,
            "claims": claim_rows, "wall_s": time.monotonic() - t0, "quick": quick,
            "transport": transport, "modes": side}
    with open(os.path.join(out_dir, "report.json"), "w") as f:
        json.dump(data, f, indent=1)
    report_html(out_dir, made, tabs, claim_rows, data, quick)
    return data


def add_args(p):
    p.add_argument("--out", required=True)
    p.add_argument("--quick", action="store_true",
                   help="20 ensemble members, stenosis levels 0/80, no bisection")
    p.add_argument("--modes", nargs="+", choices=MODES, default=list(MODES),
                   help="the 1D couplings to reproduce, side by side (the first is the "
                        "report's own; default: both)")
    p.add_argument("--transport", choices=("ros", "inprocess"), default="ros",
                   help="ros (default): every run over ROS 2, each node in its own process, "
                        "recorded; inprocess: the same loop and numbers, no processes")


def cmd(args):
    modes = tuple(dict.fromkeys(args.modes))
    data = reproduce(args.out, args.quick, transport=args.transport, modes=modes)
    print(f"reproduced in {data['wall_s']:.0f} s: {claim_count(data['claims'])}")
    header, rows = modes_table(data["modes"])
    for row in rows:
        print("  " + "; ".join(f"{h} {v}" for h, v in zip(header, row)))
    for c in data["claims"]:
        print(f"  {c['id']:4} {verdict(c):7}  {c['claim']}: {c['measured']}")
    print(f"report: {os.path.join(os.path.abspath(args.out), 'report.html')}")
    return 0

"""Territory flows against mean aortic pressure, with and without CAM (`cow autoregulation`,
``cowsim.autoregulation_curve``).

Every point is a run of the same Fig. 2 loop (:func:`cow_coordinator.api.simulate`) on the
scenario's anatomy (its variant edits applied) with the heart in prescribed-pressure mode: the
shipped (or the scenario's) aortic waveform rescaled to the point's mean. The baseline point
(the waveform's own mean, fixed beds: its outlet flows are the set-points Q_0) runs first;
every other point takes its set-points, once with CAM and once without. The curve is the 0D + CAM model by default (``oned=False``: the 1D
correction of the resistances changes the territory flows by less than 1 %) and never runs the
inversion; ``oned=True`` couples the 1D segments at every point. In-process by default
(``transport="ros"``: every point a full run over ROS 2, recorded).

Writes autoregulation.csv, autoregulation.json (with the plateau: the widest pressure range
around the baseline over which every territory stays within ±15 % of its baseline flow) and
figures/autoregulation.png (the brain's territories; an external carotid's fixed bed is not
among them); above the plateau, where a territory's CAM flow exceeds its passive
flow (forced dilatation, :func:`breakthrough`), the figure marks the breakthrough."""
from __future__ import annotations

import dataclasses
import os
import sys
from dataclasses import dataclass

from cow_coordinator.api import simulate
from cow_coordinator.scenario import load_scenario
from cow_interfaces.errors import ConfigError
from cow_interfaces.labels import EXTRACRANIAL_TERRITORIES
from cow_studies.study_files import write_rows_and_doc

PRESSURES = tuple(range(40, 181, 10))
BAND = 0.15


def breakthrough(rows, plateau_cam):
    """Per territory, the lowest sampled pressure above the CAM plateau at which its flow with
    CAM exceeds its flow without: its arterioles wider than at baseline (R_sa below R_sa,0) —
    forced dilatation, the "breakthrough" of autoregulation above its upper limit (Strandgaard
    et al. 1974, Circ Res 34:435; MacKenzie et al. 1976, Circ Res 39:33). In Eq 5 it is the
    compliance: C_a(Q) saturates at C_a0 − ΔC⁻ for flows above Q_0, the arteriolar volume
    V_sa = C_a (P − P_ic) then grows with pressure and R_sa ∝ 1/V_sa² falls. None: not within
    the sampled pressures."""
    top = plateau_cam[1] if plateau_cam else None
    out = {}
    for t in sorted({k[:-4] for k in rows[0] if k.endswith("_cam")}):
        out[t] = next((r["p_mmHg"] for r in rows if (top is None or r["p_mmHg"] > top)
                       and r[f"{t}_cam"] > r[f"{t}_nocam"]), None)
    return out


def plateau(rows, suffix="cam"):
    """Widest contiguous block of sampled pressures over which every territory stays within
    ±15 % of its baseline flow."""
    ok = [all(abs(v - 1.0) <= BAND for k, v in r.items() if k.endswith("_" + suffix))
          for r in rows]
    best, cur = [], []
    for p, o in zip([r["p_mmHg"] for r in rows], ok):
        cur = cur + [p] if o else []
        if len(cur) > len(best):
            best = cur
    return [best[0], best[-1]] if best else None


@dataclass
class AutoregulationCurve:
    """``rows``: per pressure, each territory's flow relative to its baseline with CAM
    (``<T>_cam``) and without (``<T>_nocam``); ``doc``: what autoregulation.json holds."""

    rows: list
    doc: dict

    @property
    def table(self):
        import pandas as pd

        return pd.DataFrame(self.rows).set_index("p_mmHg")


def _own_anatomy(scen):
    """The scenario with its variant edits applied to the network document, so that its own
    anatomy (not the complete circle) is the baseline whose flows are the set-points Q_0."""
    if not scen.variant:
        return scen
    from cow_network.build import network_for
    from cow_network.loader import to_document

    net = network_for(dataclasses.replace(scen.anatomy, collaterals=None), where=scen.path)
    return scen.replace(network=to_document(net), variant=[])


def autoregulation_curve(scenario="baseline", pressures=PRESSURES, out=None, oned=False,
                         transport="inprocess", stream=None, quiet=True) -> AutoregulationCurve:
    """The curve of ``scenario`` (a Scenario, name or path; its anatomy, CAM options and
    waveform are used); see the module docstring."""
    stream = stream or sys.stderr
    scen = load_scenario(scenario)
    if not pressures:
        raise ConfigError("autoregulation: at least one pressure is required")
    for p in pressures:
        if not 10.0 <= float(p) <= 300.0:
            raise ConfigError(f"autoregulation: pressure {p} mmHg outside 10-300")
    heart = {"mode": "prescribed", "period_s": scen.heart.period_s,
             "waveform": scen.heart.waveform, "mean_mmHg": None}
    point = _own_anatomy(scen).replace(heart=heart, oned={"enabled": bool(oned)},
                                       inversion={"enabled": False})

    def run(name, sc, baseline=None):
        d = None if out is None else os.path.join(out, "runs", name)
        r = simulate(sc, transport=transport, out=d, baseline=baseline, figures=False)
        if not r.ok:
            raise ConfigError(f"autoregulation: point {name}: the run {r.status}: {r.message}")
        if not quiet:
            stream.write(f"  {name}: {r.status}\n")
            stream.flush()
        return r

    base = run("baseline", point.replace(stenosis=[]))
    p_base = base.summary["heart"]["aortic_mean_mmHg"]
    # the brain's territories (an external carotid's bed is outside the brain, not regulated)
    t0 = {t: v["mean_flow_ml_s"] for t, v in base.summary["territories"].items()
          if t not in EXTRACRANIAL_TERRITORIES}
    rows = []
    for p in pressures:
        h = {**heart, "mean_mmHg": float(p)}
        flows = {}
        for cam in (True, False):
            r = run(f"p{p:g}_{'cam' if cam else 'nocam'}",
                    point.replace(heart=h, cam={"enabled": cam}), base)
            flows[cam] = {t: v["mean_flow_ml_s"] for t, v in r.summary["territories"].items()}
        rows.append({"p_mmHg": float(p), **{f"{t}_cam": flows[True][t] / t0[t] for t in t0},
                     **{f"{t}_nocam": flows[False][t] / t0[t] for t in t0}})
    doc = {"scenario": scen.name, "baseline_mean_aortic_mmHg": p_base, "band": BAND,
           "oned": bool(oned), "transport": transport,
           "baseline_territory_flows_ml_s": t0,
           "plateau_mmHg_cam": plateau(rows, "cam"), "plateau_mmHg_nocam": plateau(rows, "nocam"),
           "points": rows}
    doc["breakthrough_mmHg"] = breakthrough(rows, doc["plateau_mmHg_cam"])
    onsets = [v for v in doc["breakthrough_mmHg"].values() if v is not None]
    doc["breakthrough_onset_mmHg"] = min(onsets) if onsets else None
    if out is not None:
        write(rows, doc, out, f"{scen.name}{', 1D on' if oned else ''}")
    return AutoregulationCurve(rows, doc)


def write(rows, doc, out_dir, title):
    from cow_studies.figures import autoregulation_figure

    figures = write_rows_and_doc(out_dir, "autoregulation", rows, doc)
    autoregulation_figure(rows, BAND, doc["plateau_mmHg_cam"],
                          os.path.join(figures, "autoregulation.png"), title,
                          doc.get("breakthrough_onset_mmHg"))


def add_args(p):
    p.add_argument("scenario", nargs="?", default="baseline")
    p.add_argument("--out", required=True)
    p.add_argument("--oned", action="store_true",
                   help="couple the 1D segments at every point (slower; < 1 %% difference)")
    p.add_argument("--transport", choices=("inprocess", "ros"), default="inprocess",
                   help="inprocess (default) or every point a full run over ROS 2")
    p.add_argument("--over-ros", dest="transport", action="store_const", const="ros",
                   help="the same as --transport ros (the earlier name)")
    p.add_argument("--quiet", action="store_true")
    p.add_argument("--dynamic", action="store_true",
                   help="dynamic autoregulation instead: thigh-cuff ARI and transfer function "
                        "(cow_studies.dynamic_autoregulation)")
    p.add_argument("--impaired", action="store_true",
                   help="with --dynamic: every bed passive (no autoregulation)")


def cmd(args):
    if args.dynamic:
        from cow_studies.dynamic_autoregulation import dynamic_autoregulation
        doc = dynamic_autoregulation(args.scenario, args.impaired, args.out, quiet=args.quiet)
        print(f"dynamic autoregulation ({'impaired' if doc['impaired'] else 'healthy'}, τ = "
              f"{doc['tau_s']:g} s): ARI {doc['ari']:.1f}; transfer function " + ", ".join(
                  f"{b}: gain {v['gain']:.2f} %/%, phase {v['phase_deg']:.0f}°, coherence "
                  f"{v['coherence']:.2f}" for b, v in doc["tfa"].items()))
        print(f"outputs: {os.path.abspath(args.out)}/ (dynamic.json, thigh_cuff.csv, "
              f"spontaneous.csv, figures/dynamic.png)")
        return 0
    if args.impaired:
        raise ConfigError("--impaired goes with --dynamic (for the steady curve set a "
                          "territory's impaired: true in the scenario)")
    curve = autoregulation_curve(args.scenario, out=args.out, oned=args.oned,
                                 transport=args.transport, quiet=args.quiet)
    doc = curve.doc
    print(f"autoregulation plateau (every territory within ±{BAND:.0%}): with CAM "
          f"{doc['plateau_mmHg_cam']} mmHg, without CAM {doc['plateau_mmHg_nocam']} mmHg "
          f"(baseline mean {doc['baseline_mean_aortic_mmHg']:.1f} mmHg)")
    if doc["breakthrough_onset_mmHg"] is not None:
        print(f"breakthrough (CAM flow above the passive bed's: forced dilatation) from "
              f"{doc['breakthrough_onset_mmHg']:g} mmHg")
    print(f"outputs: {os.path.abspath(args.out)}/ (autoregulation.csv, autoregulation.json, "
          f"figures/autoregulation.png)")
    return 0


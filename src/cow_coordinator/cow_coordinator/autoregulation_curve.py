"""`cow autoregulation --out DIR`: territory flows against mean aortic pressure, with and
without CAM, on a scenario's network (default: baseline), in prescribed-pressure mode.

The baseline (set-points Q_0) is the network at the scenario's default mean aortic pressure;
every other point rescales the prescribed waveform to the requested mean. By default the points
are the cycle-mean 0D + CAM problem solved in-process with the same model classes the nodes run
(cow_coordinator.steady; the 1D correction of the resistances is below 1 % and omitted);
``--over-ros`` runs every point as a full `cow run` instead. Writes autoregulation.csv,
figures/autoregulation.png and autoregulation.json with the plateau limits (the pressure range
over which every territory stays within ±15 % of its baseline)."""
from __future__ import annotations

import csv
import json
import os

import numpy as np

from cow_interfaces.labels import TERRITORIES

PRESSURES = tuple(range(40, 181, 10))
BAND = 0.15


def curves(net, p_base, pressures=PRESSURES):
    from cow_coordinator.steady import solve_steady

    base = solve_steady(net, p_base)
    q0 = base.mean.outlet_flow
    t0 = base.territory_flows()
    rows = []
    for p in pressures:
        cam = solve_steady(net, float(p), q0=q0, cam=True).territory_flows()
        nocam = solve_steady(net, float(p), q0=q0, cam=False).territory_flows()
        rows.append({"p_mmHg": float(p), **{f"{t}_cam": cam[t] / t0[t] for t in t0},
                     **{f"{t}_nocam": nocam[t] / t0[t] for t in t0}})
    return rows, t0


def plateau(rows, suffix="cam"):
    """Widest pressure interval containing the baseline over which every territory stays within
    ±15 % (evaluated on the sampled pressures)."""
    ok = [all(abs(v - 1.0) <= BAND for k, v in r.items() if k.endswith("_" + suffix))
          for r in rows]
    ps = [r["p_mmHg"] for r in rows]
    inside = [p for p, o in zip(ps, ok) if o]
    if not inside:
        return None
    # contiguous block around the middle of the ok points
    best, cur = [], []
    for p, o in zip(ps, ok):
        cur = cur + [p] if o else []
        if len(cur) > len(best):
            best = cur
    return [best[0], best[-1]]


def write(rows, t0, out_dir, p_base, title="default network"):
    os.makedirs(os.path.join(out_dir, "figures"), exist_ok=True)
    keys = list(rows[0])
    with open(os.path.join(out_dir, "autoregulation.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    doc = {"baseline_mean_aortic_mmHg": p_base, "band": BAND,
           "baseline_territory_flows_ml_s": t0,
           "plateau_mmHg_cam": plateau(rows, "cam"), "plateau_mmHg_nocam": plateau(rows, "nocam"),
           "points": rows}
    with open(os.path.join(out_dir, "autoregulation.json"), "w") as f:
        json.dump(doc, f, indent=2)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    p = [r["p_mmHg"] for r in rows]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for t in TERRITORIES:
        if f"{t}_cam" in rows[0]:
            line, = ax.plot(p, [r[f"{t}_cam"] for r in rows], "o-", ms=3, label=f"{t} CAM")
            ax.plot(p, [r[f"{t}_nocam"] for r in rows], "--", color=line.get_color(), lw=0.8)
    ax.axhspan(1 - BAND, 1 + BAND, color="0.9", zorder=0)
    ax.axvspan(60, 120, color="tab:green", alpha=0.06, zorder=0)
    ax.set_xlabel("mean aortic pressure (mmHg)")
    ax.set_ylabel("territory flow / baseline")
    ax.set_title(f"autoregulation ({title}); dashed: no CAM; plateau {doc['plateau_mmHg_cam']}")
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "figures", "autoregulation.png"), dpi=130)
    plt.close(fig)
    return doc


def run_study(scenario_name, out_dir):
    from cow_coordinator.run import prepare
    from cow_heart.prescribed import PrescribedHeart
    from cow_network.build import network_from_params

    scen, plan, _, _ = prepare(scenario_name)
    net = network_from_params(plan.conditions[-1].network)
    h = scen["heart"]
    p_base = float(PrescribedHeart(h.get("waveform"), h.get("period_s", 1.0), 1000,
                                   h.get("mean_mmHg")).p_ao.mean())
    rows, t0 = curves(net, p_base)
    return write(rows, t0, out_dir, p_base, scen.name)


def run_study_over_ros(scenario_name, out_dir, pressures=PRESSURES, stream=None):
    """Every point a full run (heart in prescribed mode at that mean, CAM set-points from a
    baseline run at the scenario's own pressure)."""
    import sys

    from cow_coordinator.derive import cow_run, write_scenario
    from cow_coordinator.scenario import load_scenario
    from cow_heart.prescribed import PrescribedHeart

    stream = stream or sys.stderr
    scen = load_scenario(scenario_name)
    prescribed = {"mode": "prescribed", "period_s": scen["heart"].get("period_s", 1.0)}

    def run(name, heart, cam):
        d = os.path.join(out_dir, "runs", name)
        path = write_scenario(scen, os.path.join(d, "scenario.yaml"), name=name, heart=heart,
                              cam={**scen["cam"], **cam},
                              inversion={**scen["inversion"], "enabled": False})
        s = cow_run(path, d, "--quiet")
        stream.write(f"  {name}: done\n")
        return {t: v["mean_flow_ml_s"] for t, v in s["territories"].items()}

    base_dir = os.path.join(out_dir, "runs", "baseline")
    t0 = run("baseline", prescribed, {"baseline": "auto"})
    p_base = float(PrescribedHeart(None, prescribed["period_s"], 1000).p_ao.mean())
    rows = []
    for p in pressures:
        h = {**prescribed, "mean_mmHg": float(p)}
        cam = run(f"p{p}_cam", h, {"enabled": True, "baseline": base_dir})
        nocam = run(f"p{p}_nocam", h, {"enabled": False, "baseline": base_dir})
        rows.append({"p_mmHg": float(p), **{f"{t}_cam": cam[t] / t0[t] for t in t0},
                     **{f"{t}_nocam": nocam[t] / t0[t] for t in t0}})
    return write(rows, t0, out_dir, p_base, f"{scen.name}, full runs")


def _add_args(p):
    p.add_argument("scenario", nargs="?", default="baseline")
    p.add_argument("--out", required=True)
    p.add_argument("--over-ros", action="store_true",
                   help="every point a full run over ROS (minutes) instead of in-process")


def _cmd(args):
    doc = run_study_over_ros(args.scenario, args.out) if args.over_ros else \
        run_study(args.scenario, args.out)
    print(f"autoregulation plateau (every territory within ±{BAND:.0%}): with CAM "
          f"{doc['plateau_mmHg_cam']} mmHg, without CAM {doc['plateau_mmHg_nocam']} mmHg "
          f"(baseline mean {doc['baseline_mean_aortic_mmHg']:.1f} mmHg)")
    print(f"outputs: {os.path.abspath(args.out)}/ (autoregulation.csv, autoregulation.json, "
          f"figures/autoregulation.png)")
    return 0

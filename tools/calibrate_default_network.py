"""Calibrate and write the default network (src/cow_network/cow_network/data/default_network.json).

The calibrated quantities are the length/radius ratios λ of the distal trees per territory type
(cow_network.anatomy.DEFAULT_TREE) and the vertebral artery radius (Alastruey 2007: 1.36 mm;
reported VA diameters are ~3–4 mm). Calibration uses the baseline only (complete CoW, no
stenosis, cycle-mean 0D with the Table A2 beds at the default prescribed aortic pressure): it
minimises Σ z² of the 10 Zarrinkoob rows, z = (model − mean)/SD, subject to the autoregulation
plateau (every territory flow within ±14.5 % of its baseline at mean aortic pressure 60 and
120 mmHg with CAM — the ±15 % requirement with a 0.5 % margin). The variants are not looked at.

    .venv/bin/python tools/calibrate_default_network.py [--quick]
"""
import argparse
import itertools
import json
import os
import sys

import numpy as np

import cowsim
from cow_heart.prescribed import PrescribedHeart
from cow_network.anatomy import (DEFAULT_SEED, DEFAULT_TREE, DEFAULT_VA_RADIUS_MM,
                                 build_default_network)
from cow_network.build import default_network_path
from cow_network.loader import parse_network, to_document

GRID = {"MCA": [10, 20], "ACA": [40, 60, 70, 80, 90, 100], "PCA": [10, 20, 40],
        "VA": [1.36, 1.45, 1.55, 1.65, 1.75, 1.85]}
PLATEAU = (60.0, 120.0)
LIMIT = 0.145


#: the cycle-mean 0D model with the Table A2 beds at a prescribed aortic pressure (the loop of
#: every run, in-process, CAM converged to 1e-6 mmHg, no 1D, no inversion)
ZEROD = {"heart": {"mode": "prescribed"}, "oned": {"enabled": False},
         "inversion": {"enabled": False}, "cam": {"tolerance_mmHg": 1e-6}}


def evaluate(tree, p_mean, va):
    net = build_default_network(tree, va_radius_mm=va)
    scen = cowsim.Scenario(name="calibration").replace(network=to_document(net), **ZEROD)
    base = cowsim.simulate(scen).raise_for_status()
    block = base.summary["zarrinkoob"]
    z2 = sum(((r["model_pct"] - r["mean_pct"]) / r["sd_pct"]) ** 2 for r in block["rows"].values())
    t0 = base.territories["mean_flow_ml_s"]
    worst = 0.0
    for p in PLATEAU:
        res = cowsim.simulate(scen, baseline=base, heart={"mode": "prescribed", "mean_mmHg": p})
        tf = res.raise_for_status().territories["mean_flow_ml_s"]
        worst = max(worst, max(abs(tf[t] / t0[t] - 1.0) for t in t0.index))
    return z2, worst, block


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true",
                    help="evaluate (and write) the builder's DEFAULT_TREE only")
    args = ap.parse_args()
    p_mean = float(PrescribedHeart(None, 1.0, 100).p_ao.mean())
    best = None
    combos = [(*[DEFAULT_TREE[k]["lam"] for k in ("MCA", "ACA", "PCA")], DEFAULT_VA_RADIUS_MM)] \
        if args.quick else itertools.product(GRID["MCA"], GRID["ACA"], GRID["PCA"], GRID["VA"])
    for lm, la, lp, va in combos:
        tree = {"MCA": {"lam": lm}, "ACA": {"lam": la, "generations": 3}, "PCA": {"lam": lp}}
        z2, worst, block = evaluate(tree, p_mean, va)
        ok = worst <= LIMIT
        print(f"lambda MCA {lm:4} ACA {la:4} PCA {lp:4} VA r {va:.2f} mm  z2 {z2:7.3f}  "
              f"plateau dev {worst:.3f}  {'ok' if ok else 'violates'}  baseline "
              f"{block['passed']}/10", flush=True)
        if ok and (best is None or z2 < best[0]):
            best = (z2, worst, tree, block, va)
    if best is None:
        sys.exit("no grid point satisfies the plateau constraint")
    z2, worst, tree, block, va = best
    net = build_default_network(tree, va_radius_mm=va)
    net.provenance["calibration"] = {
        "tool": "tools/calibrate_default_network.py", "objective": "sum z^2, 10 baseline rows",
        "constraint": f"territory flow within +/-{LIMIT:.0%} at mean P_ao {PLATEAU} mmHg with CAM",
        "result": {"z2": round(z2, 4), "plateau_max_deviation": round(worst, 4),
                   "baseline_rows_within": block["passed"]},
        "mean_aortic_pressure_mmHg": round(p_mean, 3)}
    doc = to_document(net)
    parse_network(doc, "calibrated")       # must load
    path = default_network_path()
    with open(path, "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")
    print(f"best: {tree} VA radius {va} mm  z2 {z2:.3f}  plateau {worst:.3f}  -> "
          f"{os.path.relpath(path)}")
    print(f"seed {DEFAULT_SEED}, {len(net.segments)} segments, {len(net.sinks)} outlets")


if __name__ == "__main__":
    main()

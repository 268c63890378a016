"""What `cow run` prints: where the outputs are and the CoW flow table with the Zarrinkoob
comparison."""
from __future__ import annotations

import os
import sys

from cow_coordinator.scenario import oned_label


def flow_table(summ) -> str:
    lines = []
    z = summ["zarrinkoob"]
    lines.append(f"{'vessel':7} {'mean flow':>10}  {'model %':>8}  {'Zarrinkoob 2015':>16}  within")
    rows = z["rows"]
    for label, v in summ["vessels"].items():
        q = v["mean_flow_ml_s"]
        if label in rows:
            r = rows[label]
            lines.append(f"{label:7} {q:8.3f} mL/s {r['model_pct']:7.1f}%  "
                         f"{r['mean_pct']:7.1f} ± {r['sd_pct']:4.1f}%  "
                         f"{'yes' if r['within'] else 'NO'}")
        else:
            lines.append(f"{label:7} {q:8.3f} mL/s")
    for label, r in rows.items():       # a compared vessel absent from the network (A1 removed)
        if label not in summ["vessels"]:
            lines.append(f"{label:7} {'absent':>10}  {r['model_pct']:7.1f}%  "
                         f"{r['mean_pct']:7.1f} ± {r['sd_pct']:4.1f}%  "
                         f"{'yes' if r['within'] else 'NO'}")
    lines.append(f"Zarrinkoob comparison ({z['condition']}): {z['passed']}/{z['total']} within "
                 f"mean ± SD")
    a = summ.get("zarrinkoob_absolute")
    if a and a["rows"]:
        lines.append(f"{'absolute':7} {'model':>10}  {'Zarrinkoob 2015':>18}  within  (confidence)")
        for label, r in a["rows"].items():
            lines.append(f"{label:7} {r['model_ml_min']:6.0f} mL/min  {r['mean_ml_min']:7.0f} ± "
                         f"{r['sd_ml_min']:3.0f} mL/min  {'yes' if r['within'] else 'NO':3}     "
                         f"({r['confidence']})")
        lines.append(f"absolute flows: {a['passed']}/{a['total']} within mean ± SD (confidence "
                     f"B: two secondary sources agree, C: back-derived; data/zarrinkoob2015.csv)")
    comm = ", ".join(f"{k} {v['mean_flow_ml_s']:+.3f} mL/s ({v['direction'].replace('_', ' ')})"
                     for k, v in summ["communicating"].items())
    lines.append(f"communicating arteries: {comm or 'none in this network'}")
    return "\n".join(lines)


def print_run(summ, out_dir, stream=None):
    stream = stream or sys.stdout
    out = os.path.abspath(out_dir)
    conv = "converged" if summ["converged"] else "NOT converged"
    model = summ.get("model", {})          # a summary before 2026-12-25 names no coupling
    oned = (oned_label(model["oned_mode"]) if "oned_mode" in model else
            "on" if summ["oned"] else "off")
    stream.write(f"cowsim run '{summ['scenario']}' ({summ['condition']}, CAM "
                 f"{'on' if summ['cam'] else 'off'}, 1D {oned}, heart "
                 f"{summ['heart_mode']}): {conv} after {summ['outer_iterations']} outer "
                 f"iteration(s), {summ['timing_s'].get('total', 0):.1f} s\n")
    stream.write(flow_table(summ) + "\n")
    if "attribution" in summ:
        stream.write("attribution (fraction of territory flow per source):\n")
        for t, d in summ["attribution"].items():
            stream.write(f"  {t:5} " + "  ".join(f"{s} {v:5.2f}" for s, v in d.items()) + "\n")
    stream.write(f"outputs: {out}/ (summary.json, flows.csv, run.mcap, figures/)\n")

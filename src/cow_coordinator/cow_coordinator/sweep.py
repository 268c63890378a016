"""`cow sweep SCENARIO --segment LABEL --levels 0,20,50,80 --out DIR`: progressive stenosis.

Each level is a full run (every node in its own process, CAM and 1D as in the scenario) of the
scenario with a Young–Tsai stenosis of that severity on the segment, written to DIR/level-<L>/
with its own scenario.yaml, run.mcap and summary.json. Level 0 is the scenario itself (a 0 %
stenosis is exactly the healthy vessel, Eq 11 excess form) and provides the CAM set-points of
every other level (cam.baseline = DIR/level-0). DIR/sweep.json (schema cowsim.sweep/1) lists the
communicating-artery flows per level and whether each reversed relative to level 0; with
``--bisect`` the severity at which each communicating artery changes direction is located to 1 %
by further full runs. DIR/figures/sweep.png plots the flows against severity."""
from __future__ import annotations

import json
import os
import sys
import time

from cow_coordinator.derive import cow_run, write_scenario
from cow_coordinator.scenario import load_scenario
from cow_interfaces.errors import ConfigError
from cow_interfaces.labels import COMMUNICATING

SCHEMA = "cowsim.sweep/1"


def _level_name(level: float) -> str:
    return f"level-{int(level)}" if float(level).is_integer() else f"level-{level:g}"




def _entry(level, run, summ, base):
    comm = {k: {"mean_flow_ml_s": v["mean_flow_ml_s"], "direction": v["direction"]}
            for k, v in summ["communicating"].items()}
    rev = {k: bool(base is not None and k in base and base[k]["mean_flow_ml_s"]
                   * comm[k]["mean_flow_ml_s"] < 0) for k in comm}
    return {"level": level, "run": run, "communicating": comm, "reversed": rev,
            "converged": summ["converged"], "vessels": {k: v["mean_flow_ml_s"] for k, v in
                                                        summ["vessels"].items()}}


def default_length_mm(scen, segment):
    from cow_coordinator.run import _network_document
    from cow_network.loader import parse_network
    from cow_network.variants import apply_variant

    doc, path = _network_document(scen)
    net = apply_variant(parse_network(doc, path), scen["variant"])
    if not net.has_segment(segment):
        raise ConfigError(f"sweep: segment {segment!r} is not in network '{net.name}'")
    return min(10.0, 0.5 * net.segment(segment).length * 1e3)


def sweep(scenario_name, segment, levels, out_dir, length_mm=None, single_process=False,
          quiet=False, bisect=False, stream=None):
    stream = stream or sys.stderr
    scen = load_scenario(scenario_name)
    if scen["stenosis"]:
        raise ConfigError(f"{scen.path}: a sweep scenario must not already carry a stenosis")
    for lv in levels:
        if not 0 <= lv <= 99:
            raise ConfigError(f"sweep: level {lv} outside 0-99 %")
    levels = sorted(set(float(v) for v in levels))
    if levels[0] != 0:
        levels = [0.0] + levels
    length = length_mm if length_mm is not None else default_length_mm(scen, segment)
    if not length > 0:
        raise ConfigError("sweep: --length-mm must be > 0")
    out_dir = os.path.abspath(out_dir)
    os.makedirs(out_dir, exist_ok=True)
    t0 = time.monotonic()
    results = {}

    def run_level(lv, baseline_dir):
        name = _level_name(lv)
        d = os.path.join(out_dir, name)
        os.makedirs(d, exist_ok=True)
        sc = os.path.join(d, "scenario.yaml")
        sten = [] if lv == 0 else [{"segment": segment, "severity_pct": lv,
                                    "length_mm": length}]
        changes = {"stenosis": sten, "name": name}
        if lv != 0:
            changes["cam__baseline"] = os.path.abspath(baseline_dir)
        write_scenario(scen, sc, **changes)
        summ = cow_run(sc, d, "--quiet", *(["--single-process"] if single_process else []))
        results[lv] = (name, summ)
        if not quiet:
            comm = ", ".join(f"{k} {v['mean_flow_ml_s']:+.3f}"
                             for k, v in summ["communicating"].items())
            stream.write(f"[{time.monotonic() - t0:6.1f} s] {segment} {lv:g} %: {comm}\n")
            stream.flush()
        return summ

    base = run_level(0.0, None)
    base_dir = os.path.join(out_dir, _level_name(0.0))
    for lv in levels[1:]:
        run_level(lv, base_dir)
    thresholds = {}
    if bisect:
        thresholds = _bisect(results, run_level, base_dir, base)
    b = base["communicating"]
    entries = [_entry(int(lv) if float(lv).is_integer() else lv, results[lv][0], results[lv][1],
                      b) for lv in sorted(results)]
    doc = {"schema": SCHEMA, "scenario": scen.name, "segment": segment,
           "stenosis_length_mm": length,
           "levels": [e for e in entries if float(e["level"]) in levels],
           "bisection": thresholds, "wall_s": time.monotonic() - t0}
    if bisect:
        doc["all_runs"] = entries
    with open(os.path.join(out_dir, "sweep.json"), "w") as f:
        json.dump(doc, f, indent=2)
    from cow_coordinator.figures import sweep_figure
    os.makedirs(os.path.join(out_dir, "figures"), exist_ok=True)
    sweep_figure(entries, segment, os.path.join(out_dir, "figures", "sweep.png"), scen.name)
    return doc


def _bisect(results, run_level, base_dir, base):
    """Severity (1 % resolution) at which each communicating artery changes sign."""
    out = {}
    for art in COMMUNICATING:
        if art not in base["communicating"]:
            continue
        sign0 = base["communicating"][art]["mean_flow_ml_s"] > 0
        lv = sorted(results)
        hit = next((v for v in lv if (results[v][1]["communicating"][art]["mean_flow_ml_s"] > 0)
                    != sign0), None)
        if hit is None:
            out[art] = {"reverses": False, "max_level": lv[-1]}
            continue
        lo = max(v for v in lv if v < hit)
        hi = hit
        while hi - lo > 1.0:
            mid = float(round((lo + hi) / 2.0))
            if mid in results:
                s = results[mid][1]
            else:
                s = run_level(mid, base_dir)
            if (s["communicating"][art]["mean_flow_ml_s"] > 0) != sign0:
                hi = mid
            else:
                lo = mid
        out[art] = {"reverses": True, "between": [lo, hi], "level_pct": hi}
    order = sorted((v["level_pct"], k) for k, v in out.items() if v.get("reverses"))
    out["order"] = [k for _, k in order]
    return out


def cmd_sweep(args):
    doc = sweep(args.scenario, args.segment, args.levels, args.out, args.length_mm,
                args.single_process, args.quiet, getattr(args, "bisect", False))
    print(f"sweep of {doc['segment']} ({doc['stenosis_length_mm']:.3g} mm) in "
          f"{doc['wall_s']:.0f} s:")
    print(f"{'level':>6} " + " ".join(f"{a:>18}" for a in COMMUNICATING))
    for e in doc["levels"]:
        cells = []
        for a in COMMUNICATING:
            c = e["communicating"].get(a)
            cells.append(f"{c['mean_flow_ml_s']:+10.3f} mL/s{' ↻' if e['reversed'].get(a) else '  '}"
                         if c else f"{'absent':>18}")
        print(f"{e['level']:>5}% " + " ".join(cells))
    if doc["bisection"]:
        for a, v in doc["bisection"].items():
            if a != "order":
                print(f"  {a}: " + (f"reverses at {v['level_pct']:g} %" if v["reverses"]
                                    else "does not reverse"))
    print(f"outputs: {os.path.abspath(args.out)}/ (sweep.json, level-*/, figures/sweep.png)")
    return 0

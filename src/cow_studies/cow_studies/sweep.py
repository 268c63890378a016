"""Progressive stenosis: one full run per severity level (`cow sweep`, ``cowsim.sweep``).

Each level is the scenario with a Young–Tsai stenosis of that severity on the segment, run
through :func:`cow_coordinator.api.simulate` — over ROS 2 (``transport="ros"``, the CLI's
default: every node in its own process, each level recorded) or in-process. Level 0 is the
scenario itself (a 0 % stenosis is exactly the healthy vessel, Eq 11 excess form) and gives the
CAM set-points of every other level. With ``out`` each level is written to
``out/level-<L>/`` (scenario.yaml, summary.json, …, and run.mcap over ROS 2), with
``out/sweep.json`` (schema cowsim.sweep/1: the communicating-artery flows per level and whether
each reversed relative to level 0) and ``out/figures/sweep.png``; with ``figures=False`` the
level directories have no figures/ of their own (the numbers, sweep.json and sweep.png are the
same; drawing a run's figures takes longer than its in-process run). With ``bisect`` the
severity at which each communicating artery changes direction is located to 1 % by further
runs. With ``keep_failed`` (what a cohort asks for) a level whose run fails is kept as an entry
with its status, message and kind of failure, and the others still run (level 0 must run:
it is every other level's reference)."""
from __future__ import annotations

import contextlib
import json
import os
import sys
import time
from dataclasses import dataclass

from cow_coordinator.api import simulate
from cow_coordinator.scenario import load_scenario
from cow_interfaces.errors import ConfigError, CowError
from cow_interfaces.labels import COMMUNICATING

SCHEMA = "cowsim.sweep/1"


class SweepFailed(CowError):
    """A sweep that cannot go on (its level 0 failed, or a level failed without
    ``keep_failed``); ``kind``: the failed run's kind of failure (a failed run, exit 1; a bad
    input names itself before any run, as a ConfigError)."""

    def __init__(self, message, kind=None):
        super().__init__(message)
        self.kind = kind


def _level_name(level: float) -> str:
    return f"level-{int(level)}" if float(level).is_integer() else f"level-{level:g}"


def _level_key(level: float):
    return int(level) if float(level).is_integer() else level


def _entry(level, run, res, base):
    """A level of sweep.json from its run's Result (a failed run: its status, message and
    kind of failure, no flows)."""
    summ = res.summary
    if summ is None:
        return {"level": level, "run": run, "status": res.status, "failure": res.failure,
                "message": res.message, "converged": False, "communicating": {},
                "reversed": {}, "vessels": {}, "territories": {}}
    comm = {k: {"mean_flow_ml_s": v["mean_flow_ml_s"], "direction": v["direction"]}
            for k, v in summ["communicating"].items()}
    rev = {k: bool(base is not None and k in base and base[k]["mean_flow_ml_s"]
                   * comm[k]["mean_flow_ml_s"] < 0) for k in comm}
    return {"level": level, "run": run, "status": summ["status"], "communicating": comm,
            "reversed": rev, "converged": summ["converged"],
            "vessels": {k: v["mean_flow_ml_s"] for k, v in summ["vessels"].items()},
            "territories": {k: v["mean_flow_ml_s"] for k, v in summ["territories"].items()}}


def default_length_mm(scen, segment):
    """Half the segment, at most 10 mm."""
    from cow_network.build import network_for

    net = network_for(scen.anatomy, where=scen.path)
    if not net.has_segment(segment):
        raise net.unknown_segment(segment, "sweep")
    return min(10.0, 0.5 * net.segment(segment).length * 1e3)


@dataclass
class SweepResult:
    """``doc``: the sweep.json document; ``results``: level → the run's cowsim Result;
    ``levels``: a pandas DataFrame, one row per run level (communicating flows, reversals,
    converged, status); ``thresholds``: the bisection. Every segment's and territory's mean
    flow per level, and its change against level 0: :meth:`table` (``segments``, ``vessels``
    or ``territories``; ``change=True``)."""

    doc: dict
    results: dict

    @property
    def thresholds(self) -> dict:
        return self.doc["bisection"]

    @property
    def levels(self):
        import pandas as pd

        rows = []
        for e in self.doc.get("all_runs", self.doc["levels"]):
            row = {"level": e["level"], "converged": e["converged"],
                   "status": e.get("status", "converged" if e["converged"] else
                                   "not_converged")}
            for k, c in e["communicating"].items():
                row[f"{k}_ml_s"] = c["mean_flow_ml_s"]
                row[f"{k}_reversed"] = e["reversed"][k]
            rows.append(row)
        return pd.DataFrame(rows).set_index("level")

    def table(self, of="segments", change=False):
        """Mean flow (mL/s) per run level (rows) of every segment (by id; ``of="vessels"``:
        the canonical labels, in their canonical direction; ``"territories"``), or with
        ``change`` its change against level 0 (mL/s). A failed level's row is empty (NaN)."""
        import pandas as pd

        if of not in ("segments", "vessels", "territories"):
            raise ValueError("table: of must be segments, vessels or territories")
        rows = {}
        for lv in sorted(self.results):
            res = self.results[lv]
            if res.summary is None:
                rows[_level_key(lv)] = {}
            elif of == "segments":
                rows[_level_key(lv)] = res.record.id_flows()
            else:
                rows[_level_key(lv)] = {k: v["mean_flow_ml_s"]
                                        for k, v in res.summary[of].items()}
        df = pd.DataFrame.from_dict(rows, orient="index").rename_axis("level")
        return df - df.loc[_level_key(0.0)] if change else df


def sweep(scenario, segment, levels, out=None, length_mm=None, bisect=False,
          transport="inprocess", single_process=False, quiet=True, stream=None,
          figures=True, keep_failed=False) -> SweepResult:
    """Run ``scenario`` (a Scenario, name or path) at each stenosis severity of ``levels`` (%)
    on ``segment``; see the module docstring."""
    stream = stream or sys.stderr
    scen = load_scenario(scenario)
    if scen.stenosis:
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
    if out is not None:
        out = os.path.abspath(out)
        os.makedirs(out, exist_ok=True)
    t0 = time.monotonic()
    results = {}

    def run_level(lv, baseline=None):
        name = _level_name(lv)
        sten = [] if lv == 0 else [{"segment": segment, "severity_pct": lv,
                                    "length_mm": length}]
        res = simulate(scen.replace(stenosis=sten), transport=transport,
                       out=None if out is None else os.path.join(out, name),
                       single_process=single_process, baseline=baseline, figures=figures)
        if not res.ok and (lv == 0 or not keep_failed or res.status == "interrupted"):
            if res.status == "interrupted":
                raise KeyboardInterrupt
            raise SweepFailed(f"sweep: level {lv:g} %: the run {res.status}: {res.message}",
                              res.failure)
        results[lv] = (name, res)
        if not res.ok:
            if not quiet:
                stream.write(f"[{time.monotonic() - t0:6.1f} s] {segment} {lv:g} %: "
                             f"{res.status} ({res.failure}): {res.message}\n")
            return None
        if not quiet:
            comm = ", ".join(f"{k} {v['mean_flow_ml_s']:+.3f}"
                             for k, v in res.summary["communicating"].items())
            stream.write(f"[{time.monotonic() - t0:6.1f} s] {segment} {lv:g} %: {comm}\n")
            stream.flush()
        return res.summary

    from cow_interfaces.runs import registered_study

    # over ROS 2 the monitoring tools follow the sweep from run to run (cow_interfaces.runs)
    with registered_study("sweep", out) if transport == "ros" else contextlib.nullcontext():
        base = run_level(0.0)
        base_result = results[0.0][1]
        for lv in levels[1:]:
            run_level(lv, base_result)
        thresholds = (_bisect(results, lambda lv: run_level(lv, base_result), base) if bisect
                      else {})
    b = base["communicating"]
    entries = [_entry(_level_key(lv), results[lv][0], results[lv][1], b)
               for lv in sorted(results)]
    doc = {"schema": SCHEMA, "scenario": scen.name, "segment": segment,
           "stenosis_length_mm": length, "transport": transport,
           "levels": [e for e in entries if float(e["level"]) in levels],
           "bisection": thresholds, "wall_s": time.monotonic() - t0}
    if bisect:
        doc["all_runs"] = entries
    if out is not None:
        with open(os.path.join(out, "sweep.json"), "w") as f:
            json.dump(doc, f, indent=2)
        from cow_studies.figures import sweep_figure
        os.makedirs(os.path.join(out, "figures"), exist_ok=True)
        sweep_figure(entries, segment, os.path.join(out, "figures", "sweep.png"), scen.name,
                     requested=levels, thresholds=thresholds)
    return SweepResult(doc, {lv: r for lv, (_, r) in results.items()})


def _bisect(results, run_level, base):
    """Severity (1 % resolution) at which each communicating artery changes sign."""
    out = {}
    for art in COMMUNICATING:
        if art not in base["communicating"]:
            continue
        sign0 = base["communicating"][art]["mean_flow_ml_s"] > 0
        lv = sorted(v for v in results if results[v][1].ok)       # failed levels: unknown
        hit = next((v for v in lv if (results[v][1].summary["communicating"][art]
                                      ["mean_flow_ml_s"] > 0) != sign0), None)
        if hit is None:
            out[art] = {"reverses": False, "max_level": lv[-1]}
            continue
        lo = max(v for v in lv if v < hit)
        hi = hit
        while hi - lo > 1.0:
            mid = float(round((lo + hi) / 2.0))
            s = results[mid][1].summary if mid in results else run_level(mid)
            if s is None:                          # the run failed: no finer bracket
                break
            if (s["communicating"][art]["mean_flow_ml_s"] > 0) != sign0:
                hi = mid
            else:
                lo = mid
        out[art] = {"reverses": True, "between": [lo, hi], "level_pct": hi}
    order = sorted((v["level_pct"], k) for k, v in out.items() if v.get("reverses"))
    out["order"] = [k for _, k in order]
    return out


def _levels(text):
    import argparse

    try:
        vals = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"levels must be comma-separated numbers (got {text!r})")
    if not vals:
        raise argparse.ArgumentTypeError("at least one level is required")
    return vals


def add_args(p):
    p.add_argument("scenario")
    p.add_argument("--segment", required=True, help="stenosed segment label, e.g. RP1")
    p.add_argument("--levels", required=True, type=_levels, help="severities %%, e.g. 0,20,50,80")
    p.add_argument("--length-mm", type=float, default=None, help="stenosis length (default: "
                                                                  "half the segment, ≤ 10 mm)")
    p.add_argument("--out", required=True)
    p.add_argument("--bisect", action="store_true",
                   help="locate each communicating artery's reversal to 1 %% (more runs)")
    p.add_argument("--transport", choices=("ros", "inprocess"), default="ros",
                   help="ros (default): every level a full run over ROS 2, recorded; "
                        "inprocess: the same loop without ROS 2 (faster, no run.mcap)")
    p.add_argument("--single-process", action="store_true")
    p.add_argument("--no-figures", action="store_true",
                   help="the level runs write no figures/ (sweep.json, figures/sweep.png and "
                        "the numbers are the same)")
    p.add_argument("--quiet", action="store_true")


def cmd_sweep(args):
    res = sweep(args.scenario, args.segment, args.levels, args.out, args.length_mm,
                args.bisect, args.transport, args.single_process, args.quiet,
                figures=not args.no_figures)
    doc = res.doc
    print(f"sweep of {doc['segment']} ({doc['stenosis_length_mm']:.3g} mm) in "
          f"{doc['wall_s']:.0f} s:")
    print(f"{'level':>6} " + " ".join(f"{a:>18}" for a in COMMUNICATING))
    for e in doc.get("all_runs", doc["levels"]):
        cells = []
        for a in COMMUNICATING:
            c = e["communicating"].get(a)
            mark = " ↻" if e["reversed"].get(a) else "  "
            cells.append(f"{c['mean_flow_ml_s']:+10.3f} mL/s{mark}" if c else f"{'absent':>18}")
        extra = "" if float(e["level"]) in [float(x["level"]) for x in doc["levels"]] \
            else "  (bisection)"
        print(f"{e['level']:>5}% " + " ".join(cells) + extra)
    if doc["bisection"]:
        for a, v in doc["bisection"].items():
            if a != "order":
                print(f"  {a}: " + (f"reverses between {v['between'][0]:g} and "
                                    f"{v['between'][1]:g} %" if v["reverses"]
                                    else "does not reverse"))
    print(f"outputs: {os.path.abspath(args.out)}/ (sweep.json, level-*/, figures/sweep.png)")
    return 0

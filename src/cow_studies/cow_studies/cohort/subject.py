"""One virtual subject: its anatomy and heart from its sample, its studies run in-process
through the cowsim API (cow_coordinator.api and the studies it
exposes), its rows (one per study level) returned.

This is what a Dask worker runs. Its inputs are plain data (the base scenario's options, the
base network document, the spec's studies), so a worker on another host needs cowsim but no
files. Whatever goes wrong in a study — no convergence, a failed run, an impossible sample —
becomes rows with that status, message and kind of failure (``failure``: input, numerical,
contract, internal, lost; cow_interfaces.errors.FAILURE_KINDS), every level that converged
kept beside a level that failed; the function does not raise."""
from __future__ import annotations

import copy
import math
import time

from cow_interfaces.labels import COMMUNICATING, SOURCES


def columns(labels, territories, varied, studies):
    """The cohort table's columns in order → Arrow type name (one schema for every row, every
    subject and every worker; absent quantities are null)."""
    cols = {"subject": "int64", "study": "string", "level": "float64", "cam": "bool",
            "variant": "string", "hr_bpm": "float64", "map_mmHg": "float64"}
    cols.update({f"r_{lab}": "float64" for lab, _ in varied})
    cols.update({"converged": "bool", "status": "string", "failure": "string",
                 "message": "string", "tcbf_ml_s": "float64", "aortic_mean_mmHg": "float64"})
    cols.update({f"q_{lab}_ml_s": "float64" for lab in labels})
    cols.update({f"t_{t}_ml_s": "float64" for t in territories})
    cols.update({f"t_{t}_rel": "float64" for t in territories})
    cols.update({f"underperfused_{t}": "bool" for t in territories})
    comm = [c for c in COMMUNICATING if c in labels]
    cols.update({f"rev_{c}": "bool" for c in comm})
    if any(s["kind"] == "stenosis" and s["bisect"] for s in studies):
        cols.update({f"thr_{c}_pct": "float64" for c in comm})
    cols.update({f"a_{t}_{s}": "float64" for t in territories for s in SOURCES})
    return cols


def subject_scenario(task, sample):
    """The subject's Scenario: the base network with its radius factors (the subject's own
    complete circle, the CAM's set-points), its variant's edits after the base scenario's,
    its heart rate (period 60/HR) and its mean pressure (prescribed aortic pressure of that
    mean)."""
    from cow_coordinator.scenario import build
    from cow_network.loader import parse_network, to_document
    from cow_network.variants import apply_variant

    where = f"subject {sample['subject']}"
    net = parse_network(copy.deepcopy(task["network"]), f"{where}: network")
    scale = [{"scale_radius": {"segment": k[2:], "factor": v}} for k, v in sample.items()
             if k.startswith("r_")]
    net = apply_variant(net, scale, f"{where}: radius sample")
    data = copy.deepcopy(task["scenario"])
    data["network"] = to_document(net)
    data["variant"] = list(data["variant"]) + copy.deepcopy(
        task["variant_edits"][sample["variant"]])
    if not math.isnan(sample["hr_bpm"]):
        data["heart"]["period_s"] = 60.0 / sample["hr_bpm"]
    if not math.isnan(sample["map_mmHg"]):
        data["heart"]["mode"] = "prescribed"
        data["heart"]["mean_mmHg"] = sample["map_mmHg"]
    return build(data, f"{where} ({task['scenario_name']})", task["scenario_name"],
                 resolve_paths=False)


def _flows(row, summary, task):
    if summary is None:                           # a failed run: no flows
        return
    heart = summary.get("heart") or {}
    row["tcbf_ml_s"] = summary.get("total_cerebral_flow_ml_s")
    row["aortic_mean_mmHg"] = heart.get("aortic_mean_mmHg")
    for lab, v in summary["vessels"].items():
        if f"q_{lab}_ml_s" in task["columns"]:
            row[f"q_{lab}_ml_s"] = v["mean_flow_ml_s"]
    for t, v in summary["territories"].items():
        if f"t_{t}_ml_s" in task["columns"]:
            row[f"t_{t}_ml_s"] = v["mean_flow_ml_s"]
    for t, shares in (summary.get("attribution") or {}).items():
        for s, x in shares.items():
            if f"a_{t}_{s}" in task["columns"]:
                row[f"a_{t}_{s}"] = x


def _row(sample, study, level, cam, status="failed", message="", failure=None):
    row = dict(sample)
    row.update({"study": study, "level": level, "cam": cam, "status": status,
                "converged": status == "converged", "message": message,
                "failure": failure if status in ("failed", "interrupted") else None})
    return row


def _relative(row, ref, task, frac):
    for t in task["territories"]:
        q, q0 = row.get(f"t_{t}_ml_s"), ref.get(f"t_{t}_ml_s")
        if q is not None and q0:
            row[f"t_{t}_rel"] = q / q0
            row[f"underperfused_{t}"] = q / q0 < frac


def _run_dir(task, sample, name):
    """With --keep-runs: the run directory of this subject's study (on the worker's host)."""
    if not task.get("runs_dir"):
        return None
    import os
    return os.path.join(task["runs_dir"], f"subject-{sample['subject']:06d}",
                        name.replace(":", "-"))


def _simulate_row(scen, sample, study, level, task, **overrides):
    from cow_coordinator.api import simulate

    tag = study if "cam" not in overrides else \
        f"cam-{'on' if overrides['cam']['enabled'] else 'off'}"
    res = simulate(scen, figures=False, out=_run_dir(task, sample, tag), **overrides)
    cam = scen.cam.enabled if "cam" not in overrides else overrides["cam"]["enabled"]
    row = _row(sample, study, level, cam, res.status, res.message, res.failure)
    if res.summary is not None:
        _flows(row, res.summary, task)
        for c, v in res.summary["communicating"].items():
            if f"rev_{c}" in task["columns"]:
                row[f"rev_{c}"] = bool(v.get("reversed_vs_baseline"))
    return row


def _stenosis_rows(scen, sample, st, task):
    from cow_studies.sweep import sweep

    name = f"stenosis:{st['segment']}"
    sw = sweep(scen, st["segment"], st["levels"], out=_run_dir(task, sample, name),
               length_mm=st["length_mm"], bisect=st["bisect"], figures=False,
               keep_failed=True)
    ref = None
    rows = []
    for lv in sorted(sw.results):
        if float(lv) not in [float(x) for x in st["levels"]] and lv != 0.0:
            continue                              # a bisection run: only its threshold counts
        res = sw.results[lv]
        row = _row(sample, name, float(lv), scen.cam.enabled, res.status, res.message,
                   res.failure)
        _flows(row, res.summary, task)
        entry = next(e for e in sw.doc.get("all_runs", sw.doc["levels"])
                     if float(e["level"]) == float(lv))
        for c, r in entry["reversed"].items():     # none for a failed level
            if f"rev_{c}" in task["columns"]:
                row[f"rev_{c}"] = bool(r)
        for c, b in sw.thresholds.items():
            if c != "order" and f"thr_{c}_pct" in task["columns"]:
                row[f"thr_{c}_pct"] = float(b["level_pct"]) if b.get("reverses") else None
        if lv == 0.0:
            ref = row
        rows.append(row)
    for row in rows:
        _relative(row, ref, task, task["underperfusion"])
    return [r for r in rows if float(r["level"]) in [float(x) for x in st["levels"]]]


def _autoregulation_rows(scen, sample, st, task):
    from cow_studies.autoregulation import autoregulation_curve

    curve = autoregulation_curve(scen, st["levels"],
                                 out=_run_dir(task, sample, "autoregulation"))
    rows = []
    for r in curve.rows:
        for cam, suffix in ((True, "cam"), (False, "nocam")):
            row = _row(sample, "autoregulation", float(r["p_mmHg"]), cam, "converged")
            for t in task["territories"]:
                v = r.get(f"{t}_{suffix}")
                if v is not None:
                    row[f"t_{t}_rel"] = v
                    row[f"underperfused_{t}"] = v < task["underperfusion"]
            rows.append(row)
    return rows


def run_subject(task, sample):
    """(rows, wall seconds) of one subject (see the module docstring)."""
    from cow_interfaces.errors import CowError, failure_kind

    t0 = time.perf_counter()
    studies = task["studies"] or [{"kind": "baseline"}]
    try:
        scen = subject_scenario(task, sample)
    except (CowError, ValueError) as exc:
        return [_row(sample, _name(s), None, None, "failed", f"impossible sample: {exc}",
                     "input") for s in studies], \
            time.perf_counter() - t0
    rows = []
    for st in studies:
        try:
            if st["kind"] == "baseline":
                rows.append(_simulate_row(scen, sample, "baseline", None, task))
            elif st["kind"] == "cam":
                for on in (True, False):
                    rows.append(_simulate_row(scen, sample, "cam", None, task,
                                              cam={"enabled": on}))
            elif st["kind"] == "stenosis":
                rows.extend(_stenosis_rows(scen, sample, st, task))
            else:
                rows.extend(_autoregulation_rows(scen, sample, st, task))
        except Exception as exc:  # noqa: BLE001 — a subject's failure is a row, not a crash
            kind = failure_kind(exc)
            text = str(exc) if isinstance(exc, CowError) else f"{type(exc).__name__}: {exc}"
            rows.append(_row(sample, _name(st), None, None, "failed", text.splitlines()[0],
                             kind))
    return rows, time.perf_counter() - t0


def _name(st):
    """The study column of a study's rows (cohort.spec.Study.name, from its dict form)."""
    return f"stenosis:{st['segment']}" if st["kind"] == "stenosis" else st["kind"]

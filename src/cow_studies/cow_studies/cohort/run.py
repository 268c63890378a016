"""`cow cohort SPEC.yaml --out DIR` (``cow_studies.cohort.run_cohort``): sample the subjects,
run them on Dask, write the table, the figures and cohort.json (docs/cohorts.md).

DIR/parts/subject-NNNNNN.parquet is written (atomically) as each subject completes, so an
interrupted or killed cohort keeps what finished and ``--resume`` runs only the rest; at the
end (or on Ctrl-C) the parts are gathered into DIR/cohort.parquet, one row per subject ×
study level, sorted by subject, study and level."""
from __future__ import annotations

import json
import math
import os
import sys
import time

from cow_interfaces.errors import FAILURE_KINDS, ConfigError
from cow_interfaces.labels import ALL_TERRITORIES, SEGMENTS
from cow_studies.cohort.spec import SCHEMA, CohortSpec, check_against_network, read_spec, \
    varied_labels

ARROW = {"int64": "int64", "float64": "float64", "bool": "bool_", "string": "string"}


def arrow_schema(columns):
    import pyarrow as pa

    return pa.schema([(k, getattr(pa, ARROW[t])()) for k, t in columns.items()])


def _atomic_write_table(rows, schema, path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    tmp = path + ".tmp"
    pq.write_table(pa.Table.from_pylist(rows, schema=schema), tmp)
    os.replace(tmp, path)


def _atomic_json(doc, path):
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(doc, f, indent=2, default=float)
    os.replace(tmp, path)


def _clean(row, columns):
    out = {}
    for k, t in columns.items():
        v = row.get(k)
        if isinstance(v, float) and math.isnan(v):
            v = None
        if v is not None and t == "float64":
            v = float(v)
        out[k] = v
    return out


def prepare(spec: CohortSpec):
    """The task every subject shares: the base scenario's options and network document, the
    variant edits, the studies and the table's columns — validated against the network."""
    from cow_network.build import network_document
    from cow_coordinator.scenario import load_scenario
    from cow_studies.cohort.subject import columns

    scen = load_scenario(spec.scenario)
    if scen.stenosis and any(s.kind == "stenosis" for s in spec.studies):
        raise ConfigError(f"{spec.path}: a stenosis study needs a base scenario without a "
                          f"stenosis ({scen.path} has one)")
    doc, _, net = network_document(scen.network, scen.path)
    check_against_network(spec, scen, net)
    present = {s.label for s in net.segments if s.label}
    labels = [lab for lab in SEGMENTS if lab in present]
    terr = {k.territory for k in net.sinks}
    territories = [t for t in ALL_TERRITORIES if t in terr]
    varied = varied_labels(spec, net)
    studies = spec.data["studies"]
    data = scen.data
    return {"scenario": data, "scenario_name": scen.name, "network": doc,
            "variant_edits": {k: spec.variant_edits[k] for k in spec.variants},
            "studies": studies, "territories": territories, "varied": varied,
            "underperfusion": spec.underperfusion, "runs_dir": None,
            "columns": columns(labels, territories, varied, studies)}


STUDY_ORDER = ("baseline", "cam", "stenosis", "autoregulation")
#: communicating arteries a bisection is expected to chase (of three; the estimate's guess)
BISECTED_ARTERIES = 2


def runs_per_subject(studies) -> float:
    """The runs one subject's studies take: a baseline 1, a CAM study 2 (on and off), a
    stenosis study one per level with 0 % (and, bisecting, ~log₂ of the widest gap between
    levels for each of :data:`BISECTED_ARTERIES` arteries), an autoregulation study two per
    pressure (with and without CAM)."""
    n = 0.0
    for st in studies or [{"kind": "baseline"}]:
        if st["kind"] == "baseline":
            n += 1
        elif st["kind"] == "cam":
            n += 2
        elif st["kind"] == "stenosis":
            lv = sorted({0.0, *map(float, st["levels"])})
            n += len(lv)
            if st["bisect"] and len(lv) > 1:
                gap = max(b - a for a, b in zip(lv, lv[1:]))
                n += BISECTED_ARTERIES * max(0, math.ceil(math.log2(max(gap, 1.0))))
        else:
            n += 2 * len(st["levels"])
    return n


def estimate(task, spec, sample, workers):
    """The cohort's expected wall time before it starts: one pilot run of the first subject's
    scenario in this process (its seconds per run), times :func:`runs_per_subject`, times the
    subjects, over the workers. None (and why) when the pilot run fails."""
    from cow_coordinator.api import simulate
    from cow_studies.cohort.subject import subject_scenario

    t0 = time.perf_counter()
    try:
        res = simulate(subject_scenario(task, sample), figures=False)
    except Exception as exc:  # noqa: BLE001 — an estimate, not a check: the subject reports it
        return {"wall_s": None, "why": f"{type(exc).__name__}: {exc}".splitlines()[0]}
    per_run = time.perf_counter() - t0
    runs = runs_per_subject(task["studies"])
    return {"wall_s": spec.subjects * runs * per_run / max(workers, 1), "run_s": per_run,
            "runs_per_subject": runs, "pilot_status": res.status, "workers": workers}


def gather(out, columns):
    """DIR/parts/*.parquet → one pandas DataFrame in the cohort's order."""
    import pandas as pd
    import pyarrow.parquet as pq

    parts = os.path.join(out, "parts")
    files = sorted(f for f in os.listdir(parts) if f.endswith(".parquet")) \
        if os.path.isdir(parts) else []
    if not files:
        return pd.DataFrame({k: pd.Series(dtype="object") for k in columns})
    df = pd.concat([pq.read_table(os.path.join(parts, f)).to_pandas() for f in files],
                   ignore_index=True)
    df["_s"] = df["study"].map(lambda s: STUDY_ORDER.index(s.split(":")[0]))
    df["_c"] = df["cam"].map(lambda c: 0 if c is None or c != c else (0 if c else 1))
    df = df.sort_values(["subject", "_s", "study", "level", "_c"], na_position="first",
                        kind="stable").drop(columns=["_s", "_c"]).reset_index(drop=True)
    return df


#: what Dask raises for a task whose worker died or whose data was lost
LOST = ("KilledWorker", "FuturesCancelledError", "CancelledError", "CommClosedError",
        "WorkerLost")


def task_failure(exc) -> str:
    """The kind of failure of a subject's task that raised (its own failures are rows): a lost
    worker, or what cow_interfaces.errors.failure_kind says of the exception."""
    from cow_interfaces.errors import failure_kind

    return "lost" if type(exc).__name__ in LOST else failure_kind(exc)


def warm_worker():
    """Import the model and load the compiled 1D kernels in a worker before its first
    subject (so that cost is not a subject's)."""
    import cow_coordinator.api  # noqa: F401
    from cow_network.oned import warm_up
    warm_up()


def run_subjects(task, samples):
    """A batch of subjects in one task: [(rows, wall s)] in order."""
    from cow_studies.cohort.subject import run_subject
    return [run_subject(task, s) for s in samples]


def run_cohort(spec, out, scheduler=None, workers=None, resume=False, keep_runs=False,
               stream=None, dashboard="127.0.0.1:0", quiet=False, batch=1):
    """Run the cohort of ``spec`` (a CohortSpec or a spec file) into ``out``; returns the
    cohort.json document (its "status": complete | interrupted). ``batch`` subjects go to a
    worker in one task (fewer, larger tasks for subjects of a few tens of milliseconds; the
    numbers do not depend on it)."""
    from cow_studies.cohort.engine import Progress, open_engine, run_tasks
    from cow_studies.cohort.sampling import sample_subject

    stream = stream or sys.stderr
    if isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
        raise ConfigError(f"cohort: --batch must be an integer >= 1 (got {batch!r})")
    spec = spec if isinstance(spec, CohortSpec) else read_spec(spec)
    task = prepare(spec)
    out = os.path.abspath(out)
    meta_path = os.path.join(out, "cohort.json")
    if resume:
        if not os.path.isfile(meta_path):
            raise ConfigError(f"--resume {out}: no cohort.json there")
        with open(meta_path) as f:
            old = json.load(f)
        if old.get("spec") != json.loads(json.dumps(spec.data)):
            raise ConfigError(f"--resume {out}: the spec differs from the one that cohort was "
                              f"run with")
    elif os.path.exists(meta_path) or os.path.isdir(os.path.join(out, "parts")):
        raise ConfigError(f"--out {out}: a cohort is already there (use --resume, or another "
                          f"directory)")
    os.makedirs(os.path.join(out, "parts"), exist_ok=True)
    if keep_runs:
        task["runs_dir"] = os.path.join(out, "runs")
    schema = arrow_schema(task["columns"])
    done = {int(f[8:14]) for f in os.listdir(os.path.join(out, "parts"))
            if f.startswith("subject-") and f.endswith(".parquet")}
    todo = [i for i in range(spec.subjects) if i not in done]
    samples = {i: sample_subject(spec, i, task["varied"]) for i in todo}
    t0 = time.monotonic()
    engine = open_engine(scheduler, workers, dashboard)
    eta = estimate(task, spec, samples[todo[0]] if todo else sample_subject(spec, 0,
                                                                           task["varied"]),
                   engine.workers) if not resume or todo else None
    meta = {"schema": SCHEMA, "spec": spec.data, "spec_file": spec.path,
            "cluster": engine.info(), "columns": task["columns"], "status": "running",
            "counts": {"subjects": spec.subjects, "resumed_from": len(done)},
            "estimate": eta, "started": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    _atomic_json(meta, meta_path)
    if not quiet:
        stream.write(f"cohort: {spec.subjects} subjects ({len(done)} done before), "
                     f"{len(spec.studies) or 1} stud{'y' if len(spec.studies) <= 1 else 'ies'}"
                     f" each, on {engine.kind} Dask {engine.address} with "
                     f"{meta['cluster']['workers']} worker"
                     f"{'' if meta['cluster']['workers'] == 1 else 's'}\n")
        if eta and eta["wall_s"] is not None:
            left = len(todo) / max(spec.subjects, 1)
            stream.write(f"cohort: estimate ~{eta['wall_s'] * left:.0f} s: {len(todo)} "
                         f"subjects × ~{eta['runs_per_subject']:g} runs × {eta['run_s']:.2f} s "
                         f"a run (a pilot run of subject {todo[0]} here) / "
                         f"{eta['workers']} worker{'' if eta['workers'] == 1 else 's'}\n")
        elif eta:
            stream.write(f"cohort: no estimate (the pilot run failed: {eta['why']})\n")
        if engine.dashboard:
            stream.write(f"cohort: Dask dashboard {engine.dashboard}\n")
        stream.flush()
    walls, completed_at = [], []
    progress = Progress(spec.subjects, stream=stream, done=len(done)) if not quiet else None
    batches = [todo[k:k + batch] for k in range(0, len(todo), batch)]

    def on_result(k, result):
        for n, i in enumerate(batches[k]):
            if isinstance(result, BaseException):
                rows = [{**samples[i], "study": "baseline", "status": "failed",
                         "converged": False, "failure": task_failure(result),
                         "message": f"{type(result).__name__}: {result}".splitlines()[0]}]
            else:
                rows, wall = result[n]
                walls.append(wall)
            _atomic_write_table([_clean(r, task["columns"]) for r in rows], schema,
                                os.path.join(out, "parts", f"subject-{i:06d}.parquet"))
            completed_at.append(time.monotonic() - t_submit)
            if progress is not None:
                progress.update(failed=int(any(r.get("status") == "failed" for r in rows)))

    status = "complete"
    t_submit = time.monotonic()
    try:
        engine.client.run(warm_worker)
        t_submit = time.monotonic()
        run_tasks(engine, run_subjects, [([samples[i] for i in b],) for b in batches],
                  [f"cowsim-subjects-{spec.seed}-{b[0]}-{b[-1]}" for b in batches], on_result,
                  shared=task, shared_name=f"cowsim-cohort-{spec.seed}")
    except KeyboardInterrupt:
        status = "interrupted"
        raise
    finally:
        if progress is not None:
            progress.close()
        meta["cluster"] = {**meta["cluster"], "workers": engine.workers}
        engine.close()
        meta.update(finish(out, task, spec, status, time.monotonic() - t0, walls, len(done)))
        meta["timing"].update({"batch": batch, "submitted_after_s": t_submit - t0,
                               "completed_at_s": completed_at})
        _atomic_json(meta, meta_path)
    return meta


def finish(out, task, spec, status, wall, walls, resumed_from=0):
    """cohort.parquet, the figures and the counts and timing of cohort.json."""
    import numpy as np

    from cow_studies.cohort.figures import cohort_figures

    df = gather(out, task["columns"])
    import pyarrow as pa
    import pyarrow.parquet as pq

    tmp = os.path.join(out, "cohort.parquet.tmp")
    pq.write_table(pa.Table.from_pandas(df, schema=arrow_schema(task["columns"]),
                                        preserve_index=False), tmp)
    os.replace(tmp, os.path.join(out, "cohort.parquet"))
    figures = cohort_figures(df, spec, os.path.join(out, "figures")) if len(df) else []
    subjects = df["subject"].nunique() if len(df) else 0
    status_counts = df["status"].value_counts().to_dict() if len(df) else {}
    failures = df["failure"].value_counts().to_dict() if len(df) else {}
    return {"status": status if subjects == spec.subjects or status != "complete"
            else "incomplete",
            "counts": {"subjects": spec.subjects, "finished": int(subjects), "rows": len(df),
                       "resumed_from": resumed_from,
                       "rows_by_status": {k: int(v) for k, v in status_counts.items()},
                       "failures_by_kind": {k: int(failures.get(k, 0)) for k in FAILURE_KINDS
                                            if k != "interrupted" or failures.get(k)},
                       "variants_drawn": {k: int(v) for k, v in df.drop_duplicates("subject")[
                           "variant"].value_counts().items()} if len(df) else {}},
            "timing": {"wall_s": wall, "subjects_this_run": len(walls),
                       "subject_s_mean": float(np.mean(walls)) if walls else None,
                       "subject_s_median": float(np.median(walls)) if walls else None,
                       "subjects_per_s": len(walls) / wall if wall > 0 else None},
            "outputs": {"table": "cohort.parquet", "parts": "parts/",
                        "figures": [os.path.relpath(f, out) for f in figures]},
            "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z")}

"""`cow sensitivity SPEC.yaml --out DIR` (docs/cohorts.md): global sensitivity of chosen
outputs to chosen parameters — Sobol first-order and total indices with confidence intervals
(Saltelli sampling) or Morris screening (SALib) — every model evaluation a task on the same
Dask engine as `cow cohort`.

Spec (YAML)::

    method: sobol              # sobol | morris
    samples: 64                # sobol: N (N·(D+2) runs); morris: trajectories (r·(D+1) runs)
    seed: 7
    model: cowsim              # cowsim | ishigami (a test function with known indices)
    scenario: baseline         # the base scenario (model: cowsim)
    parameters:                # name: [low, high]
      radius:RPCoA: [0.5, 1.0]           # mm (cow calibrate's parameter set)
      territory_demand:RMCA: [0.8, 1.2]  # the bed conductance scale
      map_mmHg: [70, 110]                # mean aortic pressure (prescribed heart)
    outputs: [ACoA, RPCoA, RMCA]         # a segment label (its mean flow, mL/s), a
                                         # territory (its flow), tCBF, or threshold:<C>
    stenosis: {segment: LICA, levels: [0, 40, 80, 95]}   # for threshold:<C> outputs
    chunk: 1                   # evaluations per task (default 1; ishigami 256)

threshold:<C> is the stenosis severity (%, bisected to 1 %) at which communicating artery C
reverses; a sample where it does not reverse counts as 100 %. Writes DIR/sensitivity.csv (one
row per output × parameter), DIR/samples.parquet (the inputs and outputs of every
evaluation), DIR/sensitivity.json and DIR/figures/sensitivity.png."""
from __future__ import annotations

import copy
import json
import math
import os
import sys
import time

import numpy as np

from cow_interfaces.errors import ConfigError
from cow_interfaces.options import unknown_fields

KEYS = ("method", "samples", "seed", "model", "scenario", "parameters", "outputs", "stenosis",
        "chunk")
METHODS = ("sobol", "morris")
MODELS = ("cowsim", "ishigami")


def ishigami(x, a=7.0, b=0.1):
    """Ishigami & Homma 1990: sin x₁ + a sin² x₂ + b x₃⁴ sin x₁ on [−π, π]³."""
    return np.sin(x[0]) + a * np.sin(x[1]) ** 2 + b * x[2] ** 4 * np.sin(x[0])


def ishigami_indices(a=7.0, b=0.1):
    """The analytic first-order and total Sobol indices of :func:`ishigami`."""
    v1 = 0.5 * (1 + b * math.pi ** 4 / 5) ** 2
    v2 = a * a / 8
    v13 = 8 * b * b * math.pi ** 8 / 225
    v = v1 + v2 + v13
    return np.array([v1, v2, 0.0]) / v, np.array([v1 + v13, v2, v13]) / v


def read_spec(path) -> dict:
    from cow_studies.cohort.spec import read_spec_document

    return parse_spec(read_spec_document(path, "sensitivity"), path)


def parse_spec(doc, path="<memory>") -> dict:
    if not isinstance(doc, dict):
        raise ConfigError(f"{path}: a sensitivity spec is a mapping")
    unknown_fields(path, doc, list(KEYS))
    spec = {"method": doc.get("method", "sobol"), "model": doc.get("model", "cowsim"),
            "seed": doc.get("seed", 7), "samples": doc.get("samples", 64),
            "scenario": doc.get("scenario", "baseline"), "stenosis": doc.get("stenosis")}
    if spec["model"] == "cowsim":
        from cow_studies.cohort.spec import base_scenario

        spec["scenario"] = base_scenario(path, spec["scenario"])
    if spec["method"] not in METHODS:
        raise ConfigError(f"{path}: field 'method' must be one of {', '.join(METHODS)}")
    if spec["model"] not in MODELS:
        raise ConfigError(f"{path}: field 'model' must be one of {', '.join(MODELS)}")
    for k, lo, hi in (("seed", 0, 2 ** 32 - 1), ("samples", 2, 10 ** 6)):
        v = spec[k]
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise ConfigError(f"{path}: field '{k}' must be an integer in {lo}..{hi}")
    chunk = doc.get("chunk", 256 if spec["model"] == "ishigami" else 1)
    if isinstance(chunk, bool) or not isinstance(chunk, int) or not 1 <= chunk <= 10 ** 5:
        raise ConfigError(f"{path}: field 'chunk' must be an integer >= 1")
    spec["chunk"] = chunk
    params = doc.get("parameters")
    if not isinstance(params, dict) or not params:
        raise ConfigError(f"{path}: field 'parameters' must be a mapping name → [low, high]")
    spec["parameters"] = {}
    for name, b in params.items():
        if (not isinstance(b, list) or len(b) != 2 or not all(
                isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
                for x in b) or not b[0] < b[1]):
            raise ConfigError(f"{path}: field 'parameters.{name}' must be [low, high] with "
                              f"low < high")
        spec["parameters"][str(name)] = [float(b[0]), float(b[1])]
    outs = doc.get("outputs", ["ishigami"] if spec["model"] == "ishigami" else None)
    if not isinstance(outs, list) or not outs or not all(isinstance(o, str) for o in outs):
        raise ConfigError(f"{path}: field 'outputs' must be a list of output names")
    spec["outputs"] = list(dict.fromkeys(outs))
    if spec["model"] == "ishigami":
        if len(spec["parameters"]) != 3 or spec["outputs"] != ["ishigami"]:
            raise ConfigError(f"{path}: model ishigami takes three parameters and the output "
                              f"'ishigami'")
    if any(o.startswith("threshold:") for o in spec["outputs"]):
        st = spec["stenosis"]
        if not isinstance(st, dict) or set(st) - {"segment", "levels", "length_mm"} or \
                not isinstance(st.get("segment"), str) or not isinstance(st.get("levels"), list):
            raise ConfigError(f"{path}: threshold outputs need stenosis: {{segment, levels"
                              f"[, length_mm]}}")
    spec["path"] = path
    return spec


def prepare(spec) -> dict:
    """The task every evaluation shares (model: cowsim: the base scenario and network, the
    parameters checked against it)."""
    task = {"model": spec["model"], "names": list(spec["parameters"]),
            "outputs": spec["outputs"], "stenosis": spec["stenosis"]}
    if spec["model"] == "ishigami":
        return task
    from cow_network.build import network_document
    from cow_coordinator.scenario import load_scenario
    from cow_interfaces.labels import COMMUNICATING
    from cow_studies.calibrate import CalibrationError, parameters

    scen = load_scenario(spec["scenario"])
    doc, _, net = network_document(scen.network, scen.path)
    names = [n for n in spec["parameters"] if n != "map_mmHg"]
    try:
        parameters(names, doc) if names else None
    except CalibrationError as exc:
        raise ConfigError(f"{spec['path']}: {str(exc).replace('--params', 'parameters')}") \
            from None
    labels = {s.label for s in net.segments if s.label} | {s.id for s in net.segments}
    terr = {k.territory for k in net.sinks}
    for o in spec["outputs"]:
        kind, _, c = o.partition(":")
        ok = (o in labels or o in terr or o == "tCBF") if kind != "threshold" else \
            c in COMMUNICATING and c in labels
        if not ok:
            raise ConfigError(f"{spec['path']}: field 'outputs': {o!r} is not a segment label, "
                              f"territory, tCBF or threshold:<ACoA|RPCoA|LPCoA> of network "
                              f"'{net.name}'")
    if spec["stenosis"] and not net.has_segment(spec["stenosis"]["segment"]):
        raise net.unknown_segment(spec["stenosis"]["segment"],
                                  f"{spec['path']}: field 'stenosis.segment'")
    task.update({"scenario": scen.data, "scenario_name": scen.name, "network": doc})
    return task


def _run_model(task, x):
    from cow_coordinator.api import simulate
    from cow_coordinator.scenario import build
    from cow_studies.sweep import sweep as stenosis_sweep
    from cow_studies.calibrate import apply, parameters

    names = [n for n in task["names"] if n != "map_mmHg"]
    vals = [v for n, v in zip(task["names"], x) if n != "map_mmHg"]
    doc = apply(task["network"], parameters(names, task["network"]), vals) if names else \
        copy.deepcopy(task["network"])
    data = copy.deepcopy(task["scenario"])
    data["network"] = doc
    if "map_mmHg" in task["names"]:
        data["heart"]["mode"] = "prescribed"
        data["heart"]["mean_mmHg"] = float(x[task["names"].index("map_mmHg")])
    scen = build(data, f"sensitivity ({task['scenario_name']})", task["scenario_name"],
                 resolve_paths=False)
    out = []
    flows = None
    sweep = None
    for o in task["outputs"]:
        if o.startswith("threshold:"):
            if sweep is None:
                st = task["stenosis"]
                sweep = stenosis_sweep(scen, st["segment"], st["levels"],
                                     length_mm=st.get("length_mm"), bisect=True)
            b = sweep.thresholds.get(o.split(":")[1], {})
            out.append(float(b["level_pct"]) if b.get("reverses") else 100.0)
            continue
        if flows is None:
            res = simulate(scen, figures=False)
            if not res.ok:
                return [math.nan] * len(task["outputs"])
            s = res.summary
            flows = {k: v["mean_flow_ml_s"] for k, v in s["vessels"].items()}
            flows.update({k: v["mean_flow_ml_s"] for k, v in s["territories"].items()})
            flows.update(zip(res.segments.index, res.segments["mean_flow_ml_s"]))
            flows["tCBF"] = s["total_cerebral_flow_ml_s"]
        out.append(float(flows[o]))
    return out


def evaluate_chunk(task, X):
    """The outputs (rows × outputs) of the parameter rows X; a failed evaluation is NaN."""
    X = np.atleast_2d(np.asarray(X, float))
    if task["model"] == "ishigami":
        return ishigami(X.T)[:, None]
    rows = []
    for x in X:
        try:
            rows.append(_run_model(task, x))
        except Exception:  # noqa: BLE001 — one evaluation's failure is NaN, reported
            rows.append([math.nan] * len(task["outputs"]))
    return np.array(rows, float)


def sample(spec):
    from SALib.sample import morris as morris_sample
    from SALib.sample import sobol as sobol_sample

    problem = {"num_vars": len(spec["parameters"]), "names": list(spec["parameters"]),
               "bounds": list(spec["parameters"].values())}
    if spec["method"] == "sobol":
        X = sobol_sample.sample(problem, spec["samples"], calc_second_order=False,
                                seed=spec["seed"])
    else:
        X = morris_sample.sample(problem, spec["samples"], num_levels=4, seed=spec["seed"])
    return problem, X


def analyse(spec, problem, X, Y):
    """Rows of the indices table, one per output × parameter."""
    from SALib.analyze import morris as morris_analyze
    from SALib.analyze import sobol as sobol_analyze

    rows = []
    for j, o in enumerate(spec["outputs"]):
        y = Y[:, j]
        if not np.all(np.isfinite(y)):
            raise ConfigError(f"sensitivity: output {o}: {int(np.sum(~np.isfinite(y)))} of "
                              f"{len(y)} evaluations failed (samples.parquet has them)")
        if spec["method"] == "sobol":
            si = sobol_analyze.analyze(problem, y, calc_second_order=False, seed=spec["seed"])
            keys = ("S1", "S1_conf", "ST", "ST_conf")
        else:
            si = morris_analyze.analyze(problem, X, y, num_levels=4, seed=spec["seed"])
            keys = ("mu", "mu_star", "mu_star_conf", "sigma")
        for i, name in enumerate(problem["names"]):
            rows.append({"output": o, "parameter": name,
                         **{k: float(np.asarray(si[k])[i]) for k in keys}})
    return rows


def figure(spec, rows, path):
    """Bars of the indices per parameter, one panel per output; returns what it drew."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    outs = spec["outputs"]
    names = list(spec["parameters"])
    fig, axes = plt.subplots(1, len(outs), figsize=(max(4.0, 0.9 * len(names) + 2) * len(outs),
                                                     3.8), squeeze=False)
    x = np.arange(len(names))
    for ax, o in zip(axes.flat, outs):
        r = [next(q for q in rows if q["output"] == o and q["parameter"] == n) for n in names]
        if spec["method"] == "sobol":
            ax.bar(x - 0.2, [q["S1"] for q in r], 0.4, yerr=[q["S1_conf"] for q in r],
                   label="first order S1", capsize=3)
            ax.bar(x + 0.2, [q["ST"] for q in r], 0.4, yerr=[q["ST_conf"] for q in r],
                   label="total ST", capsize=3)
            ax.set_ylabel("Sobol index")
        else:
            ax.bar(x, [q["mu_star"] for q in r], 0.6, yerr=[q["mu_star_conf"] for q in r],
                   capsize=3, label="μ*")
            ax.set_ylabel("Morris μ* (output units)")
        ax.set_xticks(x, names, rotation=45, ha="right", fontsize=8)
        ax.set_title(o)
        ax.legend(fontsize=7)
    fig.tight_layout()
    from cow_coordinator.figures import describe
    d = describe(fig)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return d


def run_sensitivity(spec, out, scheduler=None, workers=None, dashboard="127.0.0.1:0",
                    quiet=False, stream=None) -> dict:
    """Sample, evaluate on Dask, analyse, write (see the module docstring); returns the
    sensitivity.json document."""
    import pandas as pd

    from cow_studies.cohort.engine import Progress, open_engine, run_tasks

    stream = stream or sys.stderr
    spec = spec if isinstance(spec, dict) and "path" in spec else read_spec(spec)
    task = prepare(spec)
    problem, X = sample(spec)
    out = os.path.abspath(out)
    os.makedirs(os.path.join(out, "figures"), exist_ok=True)
    chunks = [X[i:i + spec["chunk"]] for i in range(0, len(X), spec["chunk"])]
    Y = np.full((len(X), len(spec["outputs"])), np.nan)
    t0 = time.monotonic()
    engine = open_engine(scheduler, workers, dashboard)
    try:
        if not quiet:
            stream.write(f"sensitivity: {spec['method']}, {len(X)} evaluations of "
                         f"{len(problem['names'])} parameters in {len(chunks)} tasks on "
                         f"{engine.kind} Dask {engine.address}\n")
            if engine.dashboard:
                stream.write(f"sensitivity: Dask dashboard {engine.dashboard}\n")
        progress = None if quiet else Progress(len(chunks), "tasks", stream, name="sensitivity")

        def on_result(k, y):
            if isinstance(y, BaseException):
                return                    # the chunk stays NaN: analyse() names it
            Y[k * spec["chunk"]:k * spec["chunk"] + len(y)] = y

        run_tasks(engine, evaluate_chunk, [(c,) for c in chunks],
                  [f"cowsim-sensitivity-{spec['seed']}-{k}" for k in range(len(chunks))],
                  on_result, progress, shared=task,
                  shared_name=f"cowsim-sensitivity-{spec['seed']}-task")
        if progress is not None:
            progress.close()
        info = engine.info()
    finally:
        engine.close()
    wall = time.monotonic() - t0
    table = pd.DataFrame(X, columns=problem["names"])
    for j, o in enumerate(spec["outputs"]):
        table[f"out:{o}"] = Y[:, j]
    tmp = os.path.join(out, "samples.parquet.tmp")
    table.to_parquet(tmp, index=False)
    os.replace(tmp, os.path.join(out, "samples.parquet"))
    rows = analyse(spec, problem, X, Y)
    pd.DataFrame(rows).to_csv(os.path.join(out, "sensitivity.csv"), index=False)
    figure(spec, rows, os.path.join(out, "figures", "sensitivity.png"))
    doc = {"schema": "cowsim.sensitivity/1", "spec": {k: v for k, v in spec.items()},
           "problem": problem, "evaluations": len(X), "tasks": len(chunks), "cluster": info,
           "wall_s": wall, "indices": rows}
    with open(os.path.join(out, "sensitivity.json"), "w") as f:
        json.dump(doc, f, indent=2)
    return doc


def add_args(p):
    p.add_argument("spec", help="sensitivity spec (YAML; docs/cohorts.md)")
    p.add_argument("--out", required=True)
    p.add_argument("--scheduler", help="a running Dask scheduler, tcp://HOST:PORT")
    p.add_argument("--workers", type=int, help="worker processes of the embedded cluster")
    p.add_argument("--no-dashboard", action="store_true")
    p.add_argument("--quiet", action="store_true")


def cmd(args):
    doc = run_sensitivity(args.spec, args.out, args.scheduler, args.workers,
                          None if args.no_dashboard else "127.0.0.1:0", args.quiet)
    method = doc["spec"]["method"]
    print(f"sensitivity ({method}, {doc['evaluations']} evaluations, {doc['wall_s']:.0f} s):")
    for r in doc["indices"]:
        vals = (f"S1 {r['S1']:+.3f} ± {r['S1_conf']:.3f}  ST {r['ST']:+.3f} ± {r['ST_conf']:.3f}"
                if method == "sobol" else f"mu* {r['mu_star']:.4g} ± {r['mu_star_conf']:.2g}  "
                                          f"sigma {r['sigma']:.4g}")
        print(f"  {r['output']:>14} {r['parameter']:>24}: {vals}")
    print(f"outputs: {os.path.abspath(args.out)}/ (sensitivity.csv, samples.parquet, "
          f"figures/sensitivity.png)")
    return 0

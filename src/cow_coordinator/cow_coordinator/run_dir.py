"""A run directory as the format of a result (issue 32.9): the cycle's waveforms as a Parquet
table beside summary.json and topology.json, and a run read back from them
(``cowsim.load_result(dir)``, ``Result.save(dir)``).

waveforms.parquet, one row per sample (long format), columns

    kind   "segment" (Q(t) of every segment, mL/s, the converged cycle), "node" (P(t) of every
           node, mmHg), "oned" (P mmHg, Q mL/s, A mm², U cm/s at the inlet, middle and outlet of
           every 1D segment over the last 1D cycle, /cow/network/oned_waveforms)
    id     the segment's or node's id;  label  its canonical label ("" if none)
    place  "" | inlet | middle | outlet;  field  Q | P | A | U;  unit
    sample 0 … nt−1;  t_s  its time in the cycle;  value

and the schema's metadata: ``cowsim.period_s`` (the cycle, s, as the run had it: the samples are
t_k = k T/nt), ``cowsim.segment_resistance`` (the final 0D resistance per segment, mmHg·s/mL,
JSON) and ``cowsim.baseline_flow`` (the baseline anatomy's mean flow per segment id, mL/s,
JSON: a variant may lack some of its segments). Reading it back gives the same numbers bit for
bit (the CSVs beside it are rounded for reading)."""
from __future__ import annotations

import json
import os
import shutil

import numpy as np

from cow_interfaces.errors import ConfigError

WAVEFORMS = "waveforms.parquet"
PLACES = ("inlet", "middle", "outlet")
ONED_FIELDS = (("P", "mmHg"), ("Q", "mL/s"), ("A", "mm^2"), ("U", "cm/s"))
#: the files of a run directory a saved result copies (figures/ as well)
RESULT_FILES = ("summary.json", "topology.json", "scenario.yaml", "flows.csv", "paths.csv",
                "attribution.csv", "resistances.csv", WAVEFORMS)


def _oned_ids(topology):
    from cow_coordinator.velocity import oned_rows

    segs = topology["segments"]
    return [segs[i] for i in oned_rows(topology)]


def waveform_table(rec):
    """The long table of a run record's waveforms (module docstring): a pandas DataFrame."""
    import pandas as pd

    topo = rec.topology
    nt = rec.segment_flow.shape[1]
    k = np.arange(nt)
    t = k * (rec.period / nt)
    parts = []

    def block(kind, ids, labels, place, field, unit, values):
        n = len(ids)
        parts.append(pd.DataFrame({
            "kind": kind, "id": np.repeat(ids, nt), "label": np.repeat(labels, nt),
            "place": place, "field": field, "unit": unit, "sample": np.tile(k, n),
            "t_s": np.tile(t, n), "value": np.asarray(values, float).reshape(-1)}))
    segs, nodes = topo["segments"], topo["nodes"]
    block("segment", [s["id"] for s in segs], [s.get("label") or "" for s in segs], "", "Q",
          "mL/s", rec.segment_flow)
    block("node", [n["id"] for n in nodes], [""] * len(nodes), "", "P", "mmHg",
          rec.node_pressure)
    if rec.oned_waveforms is not None:
        rows = _oned_ids(topo)
        ids, labels = [s["id"] for s in rows], [s.get("label") or "" for s in rows]
        for p, place in enumerate(PLACES):
            for f, (field, unit) in enumerate(ONED_FIELDS):
                block("oned", ids, labels, place, field, unit, rec.oned_waveforms[:, p, f, :])
    return pd.concat(parts, ignore_index=True)


def write_waveforms(rec, path):
    """waveforms.parquet of a run record (written to a temporary name, then moved)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(waveform_table(rec), preserve_index=False)
    r = rec.segment_resistance
    meta = {b"cowsim.period_s": repr(float(rec.period)).encode(),
            b"cowsim.segment_resistance": json.dumps(
                None if r is None else [float(x) for x in r]).encode(),
            b"cowsim.baseline_flow": json.dumps(rec.baseline_flow).encode()}
    table = table.replace_schema_metadata({**(table.schema.metadata or {}), **meta})
    tmp = f"{path}.tmp"
    pq.write_table(table, tmp)
    os.replace(tmp, path)


def read_waveforms(path, topology) -> dict:
    """segment_flow (segments × nt), node_pressure (nodes × nt), oned_waveforms (1D segments ×
    place × field × nt, or None) and period of a waveforms.parquet, in the topology's orders."""
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{path}: not a cowsim waveform table ({exc})") from None
    meta = table.schema.metadata or {}
    if b"cowsim.period_s" not in meta:
        raise ConfigError(f"{path}: no cowsim.period_s in its metadata: not a cowsim waveform "
                          f"table")
    df = table.to_pandas()
    nt = int(df["sample"].max()) + 1

    def grid(kind, ids, place="", field=None):
        sel = df[(df["kind"] == kind) & (df["place"] == place)]
        if field is not None:
            sel = sel[sel["field"] == field]
        by_id = {i: g.sort_values("sample")["value"].to_numpy() for i, g in sel.groupby("id")}
        missing = [i for i in ids if i not in by_id or len(by_id[i]) != nt]
        if missing:
            raise ConfigError(f"{path}: kind {kind} has no full cycle for {missing[0]!r} "
                              f"(the topology's)")
        return np.array([by_id[i] for i in ids])
    segs, nodes = topology["segments"], topology["nodes"]
    out = {"segment_flow": grid("segment", [s["id"] for s in segs]),
           "node_pressure": grid("node", [n["id"] for n in nodes]),
           "period": float(meta[b"cowsim.period_s"]), "oned_waveforms": None,
           "segment_resistance": json.loads(meta.get(b"cowsim.segment_resistance", b"null")),
           "baseline_flow": json.loads(meta.get(b"cowsim.baseline_flow", b"null"))}
    if (df["kind"] == "oned").any():
        ids = [s["id"] for s in _oned_ids(topology)]
        out["oned_waveforms"] = np.stack(
            [np.stack([grid("oned", ids, place, field) for field, _ in ONED_FIELDS], axis=1)
             for place in PLACES], axis=1)
    return out


def _read_json(path):
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file (a run directory has summary.json, "
                          f"topology.json and {WAVEFORMS})") from None
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{path}: not JSON (line {exc.lineno}: {exc.msg})") from None


def load_result(run_dir):
    """The Result of a run directory written by ``cow run``, ``cowsim.simulate(out=…)`` or
    ``Result.save``: its summary, tables and waveforms as the run gave them."""
    from cow_coordinator.api import Result
    from cow_coordinator.outputs import RunRecord
    from cow_coordinator.scenario import load_scenario

    run_dir = os.path.abspath(run_dir)
    if not os.path.isdir(run_dir):
        raise ConfigError(f"{run_dir}: no such run directory")
    summ = _read_json(os.path.join(run_dir, "summary.json"))
    topo = _read_json(os.path.join(run_dir, "topology.json"))
    path = os.path.join(run_dir, WAVEFORMS)
    if not os.path.exists(path):
        raise ConfigError(f"{path}: no such file (a run written before waveform tables; run "
                          f"it again)")
    wf = read_waveforms(path, topo)
    try:
        scen = load_scenario(os.path.join(run_dir, "scenario.yaml"))
    except ConfigError:
        scen = None                      # its inputs moved: the results are still the run's
    outlets = summ.get("boundary_conditions", {}).get("outlets", [])
    q0 = summ.get("cam_setpoints", {}).get("q0_ml_s")
    res = wf["segment_resistance"]
    rec = RunRecord(
        scenario=scen, topology=topo, segment_flow=wf["segment_flow"],
        node_pressure=wf["node_pressure"], period=wf["period"],
        outlet_flow=np.array([o.get("mean_flow_ml_s", np.nan) for o in outlets]),
        outlet_pressure=np.array([o.get("mean_pressure_mmHg", np.nan) for o in outlets]),
        converged=bool(summ.get("converged")), outer_iterations=int(summ.get(
            "outer_iterations", 0)), J=list(summ.get("J", [])),
        cam_iterations=list(summ.get("cam_iterations", [])),
        cam_residuals=list(summ.get("cam_residual_mmHg", [])),
        setpoints=None if q0 is None else np.array(q0),
        setpoint_source=summ.get("cam_setpoints", {}).get("source", ""),
        heart=summ.get("heart"), baseline_flow=wf["baseline_flow"],
        notes=list(summ.get("notes", [])),
        segment_resistance=None if res is None else np.array(res),
        oned_waveforms=wf["oned_waveforms"])
    return Result(summ["status"], summ.get("message", ""), summ, run_dir,
                  "inprocess" if (summ.get("run") or {}).get("mode") == "in-process" else "ros",
                  rec)


def save_result(result, out_dir):
    """A result's run directory at ``out_dir``: the files of the directory it was written to
    or read from, or — a run made without ``out`` — written from its record (figures too)."""
    from cow_coordinator.outputs import write_outputs

    result._need()
    out_dir = os.path.abspath(out_dir)
    if result.out and os.path.isdir(result.out):
        if os.path.exists(out_dir) and os.path.samefile(result.out, out_dir):
            return out_dir
        os.makedirs(out_dir, exist_ok=True)
        for name in RESULT_FILES:
            src = os.path.join(result.out, name)
            if os.path.exists(src):
                shutil.copy2(src, os.path.join(out_dir, name))
        figs = os.path.join(result.out, "figures")
        if os.path.isdir(figs):
            shutil.copytree(figs, os.path.join(out_dir, "figures"), dirs_exist_ok=True)
        return out_dir
    if result.record is None or result.record.scenario is None:
        raise ConfigError("Result.save: this result has no run directory nor a run record to "
                          "write one from")
    write_outputs(result.record, out_dir)
    return out_dir

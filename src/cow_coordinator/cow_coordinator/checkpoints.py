"""Checkpoints of a run and `cow run --resume DIR` (issue 7.2; docs/reliability.md).

At the end of every outer iteration that is not the last, the stateful nodes (heart, network)
write their state to DIR/checkpoint/<node>-<tag>.npz, then the coordinator writes its own
(the Fig-2 machine between two iterations and the data messages the rest of the run still
reads) to coordinator-<tag>.npz, and last the manifest, renamed into place: the manifest
always names a complete set. The older sets are removed after that.

Resuming starts the nodes again, configures them for the condition the run was in, restores
the heart and network state and the coordinator's, and continues with the next iteration —
the same computations on the same numbers as the uninterrupted run, so summary.json is
identical (apart from timing, process ids and the ROS domain)."""
from __future__ import annotations

import glob
import json
import os
from dataclasses import dataclass

import numpy as np

from cow_interfaces import checkpoint, registry
from cow_interfaces.arrays import ArrayMessage
from cow_interfaces.errors import ConfigError

FORMAT = "cowsim.resume/1"
RIDS = ("topology_rid", "cycle_rid", "mean_rid", "heart_rid", "cam_rid", "oned_rid")


def _dir(out_dir):
    return os.path.join(out_dir, "checkpoint")


def _store_entries(machine, store):
    """The stored messages of every request id a condition result refers to."""
    rids = {getattr(r, k) for r in machine.results for k in RIDS} - {None}
    out = []
    for topic, entries in store._d.items():
        for rid, v in entries.items():
            if rid not in rids:
                continue
            if isinstance(v, ArrayMessage):
                out.append({"kind": "array", "topic": topic, "rid": rid, "values": v.values,
                            "iteration": v.iteration, "period": v.period,
                            "labels": list(v.labels)})
            else:
                out.append({"kind": "json", "topic": topic, "rid": rid,
                            "body": json.dumps(v)})
    return out


def save(out_dir, scen, machine, store):
    tag = machine.checkpoint_due
    d = _dir(out_dir)
    os.makedirs(d, exist_ok=True)
    checkpoint.save(os.path.join(d, f"coordinator-{tag}.npz"),
                    {"machine": machine.state(), "store": _store_entries(machine, store),
                     "pinned": sorted(store.pinned)})
    manifest = {"format": FORMAT, "tag": tag, "outer_iteration":
                machine.result.outer_iterations, "condition": machine.condition.name,
                "scenario": {"name": scen.name, "path": scen.path, "data": scen.data},
                "files": {n: f"{n}-{tag}.npz" for n in ("coordinator", *registry.STATEFUL)}}
    tmp = os.path.join(d, "manifest.json.tmp")
    with open(tmp, "w") as f:
        json.dump(manifest, f, indent=1)
    os.replace(tmp, os.path.join(d, "manifest.json"))
    keep = set(manifest["files"].values())
    for old in glob.glob(os.path.join(d, "*.npz")):
        if os.path.basename(old) not in keep:
            os.remove(old)


@dataclass
class Restored:
    scenario: object          # Scenario
    state: dict               # the coordinator's checkpoint
    tag: str
    outer_iteration: int

    def apply(self, machine, store):
        machine.restore(self.state["machine"])
        for e in self.state["store"]:
            rid = int(e["rid"])
            if e["kind"] == "array":
                store._d[e["topic"]][rid] = ArrayMessage(
                    e["topic"], np.asarray(e["values"]), rid, e["iteration"], e["period"],
                    tuple(e["labels"]))
            else:
                store._d[e["topic"]][rid] = json.loads(e["body"])
        store.pin(*[int(r) for r in self.state["pinned"]])


def load_latest(out_dir) -> Restored:
    from cow_coordinator.scenario import parse_scenario

    d = _dir(out_dir)
    path = os.path.join(d, "manifest.json")
    if not os.path.isfile(path):
        raise ConfigError(f"--resume {out_dir}: no checkpoint there (a run checkpoints after "
                          f"each completed outer iteration)")
    try:
        with open(path) as f:
            man = json.load(f)
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{path}: unreadable ({exc})") from None
    if man.get("format") != FORMAT:
        raise ConfigError(f"{path}: format {man.get('format')!r}, expected {FORMAT}")
    if os.path.exists(os.path.join(out_dir, "summary.json")):
        raise ConfigError(f"--resume {out_dir}: that run finished (summary.json exists)")
    for name in man["files"].values():
        if not os.path.isfile(os.path.join(d, name)):
            raise ConfigError(f"{path}: checkpoint file {name} is missing")
    sc = man["scenario"]
    scen = parse_scenario({**sc["data"], "name": sc["name"]}, sc["path"])
    state = checkpoint.load(os.path.join(d, man["files"]["coordinator"]))
    return Restored(scen, state, man["tag"], int(man["outer_iteration"]))


def keep_recording(mcap_path):
    """Before a resumed run records: the interrupted run's run.mcap becomes run.part<k>.mcap."""
    if os.path.exists(mcap_path):
        base = mcap_path[:-len(".mcap")]
        k = 1
        while os.path.exists(f"{base}.part{k}.mcap"):
            k += 1
        os.replace(mcap_path, f"{base}.part{k}.mcap")


def clear(out_dir):
    """A fresh run in a directory: an old checkpoint there must not be resumed later."""
    d = _dir(out_dir)
    for f in glob.glob(os.path.join(d, "*")):
        os.remove(f)
    if os.path.isdir(d):
        os.rmdir(d)

"""Derived scenarios and child runs, shared by `cow sweep`, `cow autoregulation --over-ros`,
`cow reproduce` and `cow bench`: a scenario edited in memory is written next to its run (so
every run directory is self-contained and can be re-run), then run as its own `cow run`."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import yaml

from cow_interfaces.errors import ConfigError


def write_scenario(scen, path, **changes) -> str:
    """Write ``scen`` with top-level ``changes`` (dotted keys edit nested sections) to path."""
    data = json.loads(json.dumps(scen.data))
    for key, val in changes.items():
        cur = data
        parts = key.split("__")
        for p in parts[:-1]:
            cur = cur[p]
        cur[parts[-1]] = val
    data["name"] = data.get("name") or os.path.basename(os.path.dirname(path))
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w") as f:
        yaml.safe_dump(data, f, sort_keys=False)
    return path


def cow_run(scenario_file, out_dir, *extra, on_line=None):
    """Run `cow run SCENARIO --out DIR` as a child process; returns the summary dict.

    ``on_line`` receives each progress line of the child (stderr) as it comes."""
    os.makedirs(out_dir, exist_ok=True)
    cow = os.path.join(os.path.dirname(sys.executable), "cow")
    proc = subprocess.Popen([cow, "run", scenario_file, "--out", out_dir, *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    err_lines = []
    for line in proc.stderr:
        err_lines.append(line.rstrip())
        if on_line:
            on_line(line.rstrip())
    proc.stdout.read()
    code = proc.wait()
    if code not in (0, 3):
        last = next((l for l in reversed(err_lines) if l.startswith("cow: error")),
                    err_lines[-1] if err_lines else "(no output)")
        raise ConfigError(f"run {out_dir} failed: {last}")
    with open(os.path.join(out_dir, "summary.json")) as f:
        return json.load(f)

"""Registry of running `cow run`s, so that monitoring tools find a run's ROS domain:
``<runtime dir>/cowsim/runs/<pid>.json`` holds pid, domain id, output directory, scenario and
start time while the run lives (the runtime dir is $COWSIM_RUNTIME_DIR, else $XDG_RUNTIME_DIR,
else /tmp/cowsim-<uid>)."""
from __future__ import annotations

import json
import os
import time

from cow_interfaces.errors import ConfigError


def registry_dir() -> str:
    base = (os.environ.get("COWSIM_RUNTIME_DIR") or os.environ.get("XDG_RUNTIME_DIR")
            or f"/tmp/cowsim-{os.getuid()}")
    return os.path.join(base, "cowsim", "runs")


def register(domain_id: int, out_dir: str, scenario: str) -> str:
    d = registry_dir()
    os.makedirs(d, mode=0o700, exist_ok=True)
    path = os.path.join(d, f"{os.getpid()}.json")
    with open(path, "w") as f:
        json.dump({"pid": os.getpid(), "domain_id": int(domain_id), "out_dir": out_dir,
                   "scenario": scenario, "started": time.time()}, f)
    return path


def unregister(path: str | None):
    if path:
        try:
            os.remove(path)
        except OSError:
            pass


def _alive(pid) -> bool:
    try:
        os.kill(int(pid), 0)
        return True
    except (OSError, ValueError):
        return False


def running() -> list:
    """Live registered runs, newest first (stale entries of dead processes are removed)."""
    d = registry_dir()
    out = []
    if not os.path.isdir(d):
        return out
    for name in os.listdir(d):
        path = os.path.join(d, name)
        try:
            with open(path) as f:
                info = json.load(f)
        except (OSError, ValueError):
            continue
        if _alive(info.get("pid")):
            out.append(info)
        else:
            unregister(path)
    return sorted(out, key=lambda i: -i.get("started", 0))


def resolve_domain(domain: int | None) -> int:
    """The domain to inspect: the given one, or the newest running cow run's."""
    if domain is not None:
        return int(domain)
    live = running()
    if not live:
        raise ConfigError("no running cow run found on this machine; give --domain N")
    return int(live[0]["domain_id"])

"""Long runs (issue 7.4): 200 consecutive outer iterations of the full coupling loop without
memory growth (every process's RSS within 10 % after warm-up) and with no process and no Fast
DDS shared-memory file left after exit. Recorded in build/reliability/soak.json."""
import os
import re
import subprocess
import time

import pytest

from cowtest import (COW, ROOT, alive, children_of, leaked_shm, load_summary, node_name,
                     record_figure)
from cow_coordinator.launcher import dds_shm_files

pytestmark = [pytest.mark.ros, pytest.mark.slow]
SOAK = os.path.join(ROOT, "tests", "data", "soak.yaml")
WARM, LATE = 40, 190


def _rss_kib(pid):
    with open(f"/proc/{pid}/status") as f:
        return int(re.search(r"VmRSS:\s+(\d+)", f.read())[1])


def _names(pids):
    return {p: node_name(p) or "?" for p in pids}


def test_200_iterations_no_growth_no_leaks(tmp_path):
    shm_before = dds_shm_files()
    out = str(tmp_path / "soak")
    env = dict(os.environ, COWSIM_WORKSPACE=os.path.join(ROOT, "ros2_ws"))
    proc = subprocess.Popen([COW, "run", SOAK, "--out", out], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)
    samples = {}
    kids = []
    t0 = time.monotonic()
    for line in proc.stderr:                         # one progress line per outer iteration
        m = re.search(r"outer (\d+)", line)
        if not m:
            continue
        n = int(m[1])
        for mark in (WARM, LATE):
            if n >= mark and mark not in samples:
                kids = [k for k in children_of(proc.pid) if alive(k)] or kids
                pids = [proc.pid] + kids
                samples[mark] = {p: _rss_kib(p) for p in pids}
                if mark == WARM:
                    names = {proc.pid: "coordinator", **_names(kids)}
    proc.wait(timeout=600)
    wall = time.monotonic() - t0
    assert proc.returncode == 3                      # not converged by design, summary written
    s = load_summary(out)
    assert s["outer_iterations"] == 200 and len(s["J"]) == 200
    growth = {names[p]: (samples[WARM][p], samples[LATE][p]) for p in samples[WARM]}
    for name, (a, b) in growth.items():
        assert b <= 1.10 * a, (name, a, b)           # RSS within 10 % after warm-up
    time.sleep(0.5)
    assert kids and not any(alive(k) for k in kids)
    leaked = leaked_shm(shm_before)
    assert not leaked, leaked[:5]
    record_figure("soak", {"outer_iterations": 200, "wall_s": round(wall, 1),
                           "rss_kib_at_iteration": {str(WARM): {growth_name: a for growth_name,
                                                                (a, _) in growth.items()},
                                                    str(LATE): {growth_name: b for growth_name,
                                                                (_, b) in growth.items()}},
                           "max_growth_pct": round(max(100 * (b - a) / a for a, b in
                                                       growth.values()), 2),
                           "leaked_shm_files": 0, "processes_left": 0})

"""Concurrent runs on one machine (issue 7.3): runs started at once get distinct ROS domains
(reserved machine-wide), never see each other's messages, and give the numbers of a run alone.
Recorded in build/reliability/concurrency.json.

The suite starts 4 runs at once, the fewest issue 7.3 allows "if the suite time demands" (issue
15 does: 8 runs cost ~40 s of CPU more); COWSIM_CONCURRENT_RUNS=8 makes the 8 of the issue
(docs/reliability.md quotes both)."""
import json
import os
import subprocess
import time

import pytest

from cowtest import COW, ROOT, cow, load_summary, record_figure
from cow_bag.mcap_io import deserialize, read_messages

# the fault tests time detection (< 5 s); they never run beside the concurrency test,
# which loads both cores (same group: one worker, one after the other)
pytestmark = [pytest.mark.ros, pytest.mark.slow,
              pytest.mark.xdist_group("faults_and_load")]
RUNS = int(os.environ.get("COWSIM_CONCURRENT_RUNS", "4"))
assert RUNS >= 4, "COWSIM_CONCURRENT_RUNS: at least 4 (issue 7.3)"
# the load is the test: no other end-to-end test runs beside it (tests/conftest.py)
MACHINE_EXCLUSIVE = True
PHYSICS = ("vessels", "zarrinkoob", "communicating", "territories", "J", "cam_iterations",
           "total_cerebral_flow_ml_s", "cam_setpoints", "converged", "outer_iterations",
           "attribution")


def test_concurrent_runs_are_isolated_and_identical(tmp_path):
    # the baseline with every node (closed-loop heart, CAM, inversion) but the 0D network
    # only: the test is the messaging of several runs at once, not the 1D solver's compute.
    # 4 or 8 runs of 6 processes each on 2 cores can starve a node for longer than the default
    # 3 s heartbeat timeout; the timeout is not physics
    scen = tmp_path / "baseline_loaded.yaml"
    with open(os.path.join(ROOT, "ros2_ws", "config", "scenarios", "baseline.yaml")) as f:
        text = f.read().replace("oned:\n  enabled: true", "oned:\n  enabled: false")
    assert "enabled: false" in text
    scen.write_text(text + "timeouts: {heartbeat_s: 20}\n")
    alone = str(tmp_path / "alone")
    p = cow("run", str(scen), "--out", alone, "--quiet", "--no-figures")
    assert p.returncode == 0, p.stderr
    ref = load_summary(alone)
    env = dict(os.environ, COWSIM_WORKSPACE=os.path.join(ROOT, "ros2_ws"))
    outs = [str(tmp_path / f"run{i}") for i in range(RUNS)]
    t0 = time.monotonic()
    procs = [subprocess.Popen([COW, "run", str(scen), "--out", o, "--quiet", "--no-figures"],
                              env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for o in outs]
    results = [p.communicate(timeout=900) for p in procs]
    wall = time.monotonic() - t0
    for p, (_, err) in zip(procs, results):
        assert p.returncode == 0, err
    summaries = [load_summary(o) for o in outs]
    domains = [s["run"]["domain_id"] for s in summaries]
    assert len(set(domains)) == RUNS                          # distinct, reserved
    for s in summaries:
        for key in PHYSICS:
            assert s[key] == ref[key], key                    # the numbers of a run alone
    for o, s in zip(outs, summaries):
        # every status message in a run's recording comes from that run's own processes
        pids = set(s["processes"].values())
        seen = set()
        for topic, typ, _, data in read_messages(os.path.join(o, "run.mcap")):
            if topic.endswith("/status") and not topic.startswith("/cow/coordinator"):
                seen.add(json.loads(deserialize(typ, data).data)["pid"])
        assert seen and seen <= pids, (seen, pids)
    record_figure("concurrency", {"runs": RUNS, "wall_s": round(wall, 1),
                                  "alone_wall_s": round(ref["timing_s"]["total"], 2),
                                  "domains": domains, "identical_to_alone": True})

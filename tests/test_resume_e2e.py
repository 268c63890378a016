"""`cow run --resume DIR` (issue 7.2): a run killed in the middle of an outer iteration —
a node, or the coordinator itself — continues from its last completed outer iteration and
writes the summary.json of the uninterrupted run (all but timing, process ids and domain)."""
import json
import os
import re
import signal
import subprocess
import time

import pytest

from cowtest import COW, ROOT, cow, load_summary, node_pid, record_figure
from cow_bag.mcap_io import bag_info

# one worker runs the module: its module-scoped runs are made once
pytestmark = [pytest.mark.ros, pytest.mark.slow,
              pytest.mark.xdist_group("resume")]
SCENARIO = os.path.join(ROOT, "tests", "data", "resume.yaml")
RUN_SPECIFIC = ("timing_s", "processes", "run")


def _checkpoint(manifest):
    """(condition, outer iteration) of the run's last checkpoint (its tag is
    "c<condition>i<outer iteration>"); (-1, -1) before the first."""
    try:
        with open(manifest) as f:
            tag = json.load(f)["tag"]
    except (OSError, ValueError, KeyError):
        return (-1, -1)
    c, i = re.fullmatch(r"c(\d+)i(\d+)", tag).groups()
    return int(c), int(i)


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("resume") / "whole")
    p = cow("run", SCENARIO, "--out", out, "--quiet", "--no-figures")
    assert p.returncode == 3, p.stderr                # not converged by design
    return load_summary(out)


@pytest.mark.parametrize("victim", ["network", "heart", "coordinator"])
def test_killed_run_resumes_to_the_same_summary(tmp_path, uninterrupted, victim):
    out = str(tmp_path / "run")
    env = dict(os.environ, COWSIM_WORKSPACE=os.path.join(ROOT, "ros2_ws"))
    proc = subprocess.Popen([COW, "run", SCENARIO, "--out", out, "--quiet", "--no-figures"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    pid = proc.pid if victim == "coordinator" else node_pid(proc.pid, victim)
    # into the second condition, iteration 4: as soon as the checkpoint of its iteration 3 is
    # on disk (an outer iteration takes ~0.2 s, so the kill must not wait on a progress line a
    # loaded machine may deliver late)
    manifest = os.path.join(out, "checkpoint", "manifest.json")
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and _checkpoint(manifest) < (1, 3):
        time.sleep(0.005)
    killed_after = _checkpoint(manifest)
    os.kill(pid, signal.SIGKILL)
    proc.communicate(timeout=60)
    assert proc.returncode != 0
    assert not os.path.exists(os.path.join(out, "summary.json"))
    # the nodes of a killed coordinator stop by themselves (parent watchdog)
    p = cow("run", "--resume", out, "--quiet", "--no-figures", timeout=600)
    assert p.returncode == 3, p.stderr
    resumed = load_summary(out)
    for key in uninterrupted:
        if key not in RUN_SPECIFIC:
            assert resumed[key] == uninterrupted[key], key
    assert bag_info(os.path.join(out, "run.part1.mcap")).messages > 0   # the first part kept
    assert bag_info(os.path.join(out, "run.mcap")).messages > 0         # and the second
    assert not os.path.exists(os.path.join(out, "checkpoint"))          # nothing to resume now
    record_figure(f"resume_{victim}", {"victim": victim, "identical_summary": True,
                                       "killed_after_checkpoint": list(killed_after),
                                       "outer_iterations": resumed["outer_iterations"]})


def test_resume_refuses_what_it_cannot_continue(tmp_path, uninterrupted):
    p = cow("run", "--resume", str(tmp_path))
    assert p.returncode == 2 and "no checkpoint there" in p.stderr
    p = cow("run", "baseline", "--resume", str(tmp_path))
    assert p.returncode == 2 and "the scenario and the output directory" in p.stderr

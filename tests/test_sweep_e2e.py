"""Progressive stenosis (Section 4.1, Fig 7): `cow sweep` on the default network — the paper's
RP1 sweep with bisection through the in-process loop (the same numbers as over ROS 2:
tests/test_shipped_scenarios_e2e.py), and a sweep over ROS 2 with every level recorded."""
import json
import os
import re
import signal
import socket
import subprocess

import pytest

from cowtest import COW, cow, load_summary

pytestmark = [pytest.mark.ros, pytest.mark.slow]
RP1 = pytest.mark.xdist_group("sweep_rp1")   # one worker: the RP1 sweep is made once


@pytest.fixture(scope="module")
def rp1_sweep(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("sweep") / "rp1")
    proc = cow("sweep", "baseline", "--segment", "RP1", "--levels", "0,20,50,80", "--out", out,
               "--bisect", "--quiet", "--transport", "inprocess", "--no-figures", timeout=1500)
    assert proc.returncode == 0, proc.stderr
    with open(os.path.join(out, "sweep.json")) as f:
        return out, json.load(f)


@pytest.fixture(scope="module")
def fetal():
    """The fetal-type PCA run, in process (the numbers of `cow run fetal_pca`:
    tests/test_shipped_scenarios_e2e.py)."""
    import cowsim

    res = cowsim.simulate("fetal_pca", figures=False)
    assert res.converged, res.message
    return res.summary


@RP1
def test_sweep_json_and_runs(rp1_sweep):
    out, doc = rp1_sweep
    assert doc["schema"] == "cowsim.sweep/1" and doc["segment"] == "RP1"
    assert [e["level"] for e in doc["levels"]] == [0, 20, 50, 80]
    for e in doc["levels"]:
        assert set(e["communicating"]) == {"ACoA", "RPCoA", "LPCoA"}
        assert set(e["reversed"]) == {"ACoA", "RPCoA", "LPCoA"}
        s = load_summary(os.path.join(out, e["run"]))
        assert s["converged"] and s["oned"] and s["cam"] and s["run"]["mode"] == "in-process"
        assert not os.path.exists(os.path.join(out, e["run"], "figures"))     # --no-figures
    assert not any(doc["levels"][0]["reversed"].values())
    assert os.path.getsize(os.path.join(out, "figures", "sweep.png")) > 10000


def test_sweep_over_ros_records_every_level(tmp_path, monkeypatch):
    # a registry of its own: the Foxglove server beside the sweep follows this sweep's runs
    monkeypatch.setenv("COWSIM_RUNTIME_DIR", str(tmp_path / "runtime"))
    out = str(tmp_path / "ros")
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    fox = subprocess.Popen([COW, "foxglove", "--keep", "--port", str(port)],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        proc = cow("sweep", "baseline", "--segment", "LP1", "--levels", "0,60", "--out", out,
                   timeout=900)
    finally:
        fox.send_signal(signal.SIGINT)
        f_out, f_err = fox.communicate(timeout=60)
    assert proc.returncode == 0, proc.stderr
    # `cow foxglove --keep` served both runs of the sweep, one after the other, on one server
    followed = re.findall(r"forwarding the /cow topics of the run in (\S+) ", f_err)
    assert sorted(os.path.basename(d) for d in set(followed)) == ["level-0", "level-60"], f_err
    assert fox.returncode == 0 and int(re.search(r"forwarded (\d+)", f_out).group(1)) > 0
    assert "LP1 60 %" in proc.stderr and "outputs:" in proc.stdout
    with open(os.path.join(out, "sweep.json")) as f:
        doc = json.load(f)
    assert doc["transport"] == "ros" and [e["level"] for e in doc["levels"]] == [0, 60]
    for e in doc["levels"]:
        run = os.path.join(out, e["run"])
        assert os.path.getsize(os.path.join(run, "run.mcap")) > 0       # its own recording
        assert os.path.getsize(os.path.join(run, "figures", "network_flow.png")) > 10000
        s = load_summary(run)
        assert s["run"]["mode"] == "processes" and s["converged"]
    # the stenosed level took the set-points of level 0 (no second baseline run)
    s60 = load_summary(os.path.join(out, "level-60"))
    assert s60["cam_setpoints"]["q0_ml_s"] == load_summary(os.path.join(
        out, "level-0"))["cam_setpoints"]["q0_ml_s"]


@RP1
def test_paper_stenosis_claims(rp1_sweep, fetal):
    _, doc = rp1_sweep
    lv = {e["level"]: e for e in doc["levels"]}
    q = lambda level, art: lv[level]["communicating"][art]["mean_flow_ml_s"]
    assert lv[80]["reversed"]["RPCoA"]                      # ipsilateral PCoA reversed by 80 %
    assert not any(lv[l]["reversed"]["LPCoA"] for l in lv)  # contralateral never reverses…
    assert abs(q(80, "LPCoA")) > abs(q(0, "LPCoA"))         # … and carries more flow
    assert q(80, "ACoA") > 0                                # toward the stenosed side (L→R)
    for art in ("ACoA", "RPCoA", "LPCoA"):                  # ≈ the fetal-type configuration
        f = fetal["communicating"][art]["mean_flow_ml_s"]
        assert abs(q(80, art) - f) <= 0.25 * abs(f), art


@RP1
def test_bisection_of_reversals(rp1_sweep):
    _, doc = rp1_sweep
    b = doc["bisection"]
    for art in ("ACoA", "RPCoA"):
        assert b[art]["reverses"] and b[art]["between"][1] - b[art]["between"][0] <= 1.0
        assert 20 <= b[art]["level_pct"] <= 50                # between the sweep's levels
    assert not b["LPCoA"]["reverses"]
    # the order is the order of the bisected levels (docs/validation.md: on the
    # absolute-calibrated default network the ipsilateral PCoA turns 2 points before the ACoA)
    assert b["order"] == sorted(("ACoA", "RPCoA"), key=lambda a: b[a]["level_pct"])
    assert abs(b["ACoA"]["level_pct"] - b["RPCoA"]["level_pct"]) <= 10


def test_rica_stenosis_collaterals(tmp_path):
    out = str(tmp_path / "rica")
    proc = cow("sweep", "baseline", "--segment", "RICA", "--levels", "0,50,70,90", "--out",
               out, "--quiet", "--transport", "inprocess", "--no-figures", timeout=1500)
    assert proc.returncode == 0, proc.stderr
    with open(os.path.join(out, "sweep.json")) as f:
        lv = {e["level"]: e for e in json.load(f)["levels"]}
    acoa = [lv[l]["communicating"]["ACoA"]["mean_flow_ml_s"] for l in (0, 50, 70, 90)]
    assert all(a < b for a, b in zip(acoa, acoa[1:])) and acoa[-1] > 0   # toward the stenosis
    for l in (70, 90):                                                   # posterior → anterior
        assert lv[l]["communicating"]["RPCoA"]["mean_flow_ml_s"] < 0
    ra1 = [lv[l]["vessels"]["RA1"] for l in (0, 50, 70, 90)]
    assert all(a > b for a, b in zip(ra1, ra1[1:]))                      # ipsilateral A1 falls

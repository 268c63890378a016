"""The paper's comparison with Zarrinkoob 2015 (Fig 3b, 4b, 5b) and the with/without-CAM
behaviour, over ROS 2 with every node in its own process (docs/validation.md)."""
import os

import pytest

from cowtest import cow, load_summary
from cow_bag.mcap_io import bag_info, deserialize, read_messages
from cow_interfaces import arrays

# one worker runs the module: its module-scoped runs are made once
pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.xdist_group("validation")]
SCENARIOS = ("baseline", "fetal_pca", "hypoplastic_a1", "fetal_pca_nocam",
             "hypoplastic_a1_nocam")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("validation")
    out = {}
    for name in SCENARIOS:
        d = str(base / name)
        proc = cow("run", name, "--out", d, "--quiet")
        assert proc.returncode == 0, (name, proc.stderr)
        out[name] = (d, load_summary(d))
    return out


def rows(s):
    return {r["row"]: r for r in s["zarrinkoob"]["rows"].values()}


def test_zarrinkoob_counts(runs):
    base = runs["baseline"][1]["zarrinkoob"]
    assert base["passed"] == 10
    total = sum(runs[n][1]["zarrinkoob"]["passed"] for n in ("baseline", "fetal_pca",
                                                              "hypoplastic_a1"))
    assert total >= 25, total
    for n in ("fetal_pca", "hypoplastic_a1"):
        assert runs[n][1]["zarrinkoob"]["condition"] in ("fetal_PCA", "hypoplastic_A1")


def test_without_cam_deficits(runs):
    f_cam, f_no = rows(runs["fetal_pca"][1]), rows(runs["fetal_pca_nocam"][1])
    assert f_no["ipsi_PCA"]["model_pct"] < f_cam["ipsi_PCA"]["model_pct"]
    a_cam, a_no = rows(runs["hypoplastic_a1"][1]), rows(runs["hypoplastic_a1_nocam"][1])
    assert a_no["contra_ACA"]["model_pct"] < a_cam["contra_ACA"]["model_pct"]
    # CAM holds the territory flows near their set-points; without it they follow the anatomy
    for n in ("fetal_pca", "hypoplastic_a1"):
        t_cam = runs[n][1]["territories"]
        t_no = runs[n + "_nocam"][1]["territories"]
        t0 = runs["baseline"][1]["territories"]
        dev = lambda t: max(abs(t[k]["mean_flow_ml_s"] / t0[k]["mean_flow_ml_s"] - 1) for k in t0)
        assert dev(t_cam) < dev(t_no)


def test_communicating_arteries(runs):
    b = runs["baseline"][1]
    acoa = abs(b["communicating"]["ACoA"]["mean_flow_ml_s"])
    assert acoa < 0.1 * b["vessels"]["RA1"]["mean_flow_ml_s"]          # nearly inactive
    for n in ("fetal_pca", "hypoplastic_a1"):
        assert abs(runs[n][1]["communicating"]["ACoA"]["mean_flow_ml_s"]) > 3 * acoa


def test_setpoints_recorded(runs):
    d, s = runs["fetal_pca"]
    sp = s["cam_setpoints"]
    assert sp["q0_ml_s"] and len(sp["q0_ml_s"]) == len(sp["outlets"])
    recorded = [arrays.from_msg(t, deserialize(typ, data)).values for t, typ, _, data in
                read_messages(os.path.join(d, "run.mcap"), ["/cow/cam/setpoint"])]
    assert len(recorded) == 1 and list(recorded[0]) == pytest.approx(sp["q0_ml_s"], rel=1e-12)
    counts = {t: c.count for t, c in bag_info(os.path.join(d, "run.mcap")).channels.items()}
    assert counts["/cow/cam/outlet_pressure"] >= sum(s["cam_iterations"])

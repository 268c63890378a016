"""Every shipped scenario over the three transports of the one loop — in-process
(cowsim.simulate), over ROS 2 in one process (`cow run --single-process`) and with every node
in its own process (`cow run`): the physics is the same bit for bit; and on those runs, the
paper's comparison with Zarrinkoob 2015 (Fig 3b, 4b, 5b) and the with/without-CAM behaviour
(docs/validation.md)."""
import os

import pytest

from cowtest import (check_model_and_status, check_same_physics, is_occlusion,
                     TransportRuns, shipped_scenarios)
from cow_bag.mcap_io import bag_info, deserialize, read_messages
from cow_interfaces import arrays

# one worker runs the module: its module-scoped runs are made once; the occlusion scenarios
# are tests/test_shipped_occlusions_e2e.py's, run on the other worker meanwhile
pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.xdist_group("shipped")]
SCENARIOS = [n for n in shipped_scenarios() if not is_occlusion(n)]


@pytest.fixture(scope="module")
def shipped(tmp_path_factory):
    """scenario → mode → (run directory, summary)."""
    return TransportRuns(tmp_path_factory.mktemp("shipped"), SCENARIOS)


@pytest.mark.parametrize("name", SCENARIOS)
def test_same_physics_on_every_transport(shipped, name):
    check_same_physics(shipped[name])


def _s(shipped, name):
    return shipped[name]["processes"][1]


def rows(s):
    return {r["row"]: r for r in s["zarrinkoob"]["rows"].values()}


def test_zarrinkoob_counts(shipped):
    base = _s(shipped, "baseline")["zarrinkoob"]
    assert base["passed"] == 10
    total = sum(_s(shipped, n)["zarrinkoob"]["passed"] for n in ("baseline", "fetal_pca",
                                                                  "hypoplastic_a1"))
    assert total >= 25, total
    for n in ("fetal_pca", "hypoplastic_a1"):
        assert _s(shipped, n)["zarrinkoob"]["condition"] in ("fetal_PCA", "hypoplastic_A1")


def test_without_cam_deficits(shipped):
    f_cam, f_no = rows(_s(shipped, "fetal_pca")), rows(_s(shipped, "fetal_pca_nocam"))
    assert f_no["ipsi_PCA"]["model_pct"] < f_cam["ipsi_PCA"]["model_pct"]
    a_cam, a_no = rows(_s(shipped, "hypoplastic_a1")), rows(_s(shipped, "hypoplastic_a1_nocam"))
    assert a_no["contra_ACA"]["model_pct"] < a_cam["contra_ACA"]["model_pct"]
    # CAM holds the territory flows near their set-points; without it they follow the anatomy
    t0 = _s(shipped, "baseline")["territories"]
    dev = lambda t: max(abs(t[k]["mean_flow_ml_s"] / t0[k]["mean_flow_ml_s"] - 1)  # noqa: E731
                        for k in t0)
    for n in ("fetal_pca", "hypoplastic_a1"):
        assert dev(_s(shipped, n)["territories"]) < dev(_s(shipped, n + "_nocam")["territories"])
    assert "cam_iterations" in _s(shipped, "fetal_pca")
    assert "cam_iterations" not in _s(shipped, "fetal_pca_nocam")   # no CAM: no iterations


def test_communicating_arteries(shipped):
    b = _s(shipped, "baseline")
    acoa = abs(b["communicating"]["ACoA"]["mean_flow_ml_s"])
    assert acoa < 0.1 * b["vessels"]["RA1"]["mean_flow_ml_s"]          # nearly inactive
    for n in ("fetal_pca", "hypoplastic_a1"):
        assert abs(_s(shipped, n)["communicating"]["ACoA"]["mean_flow_ml_s"]) > 3 * acoa


def test_setpoints_recorded(shipped):
    d, s = shipped["fetal_pca"]["processes"]
    sp = s["cam_setpoints"]
    assert sp["q0_ml_s"] and len(sp["q0_ml_s"]) == len(sp["outlets"])
    recorded = [arrays.from_msg(t, deserialize(typ, data)).values for t, typ, _, data in
                read_messages(os.path.join(d, "run.mcap"), ["/cow/cam/setpoint"])]
    assert len(recorded) == 1 and list(recorded[0]) == pytest.approx(sp["q0_ml_s"], rel=1e-12)
    counts = {t: c.count for t, c in bag_info(os.path.join(d, "run.mcap")).channels.items()}
    assert counts["/cow/cam/outlet_pressure"] >= sum(s["cam_iterations"])


def test_model_and_status_say_what_ran(shipped):
    for name in SCENARIOS:
        check_model_and_status(name, shipped[name])

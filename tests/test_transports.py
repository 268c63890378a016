"""One loop, two transports: the physics of every shipped scenario is the same bit for bit
in-process (cowsim.simulate), over ROS 2 in one process (`cow run --single-process`) and with
every node in its own process (`cow run`)."""
import os

import pytest

import cowsim
from cowtest import ROOT, cow, load_summary

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.xdist_group("transports")]
SCENARIOS = sorted(f[:-5] for f in os.listdir(os.path.join(ROOT, "ros2_ws", "config",
                                                           "scenarios")) if f.endswith(".yaml"))
PHYSICS = ("vessels", "territories", "communicating", "zarrinkoob", "attribution", "J",
           "total_cerebral_flow_ml_s", "cam_setpoints", "outer_iterations", "converged",
           "boundary_conditions")


@pytest.mark.parametrize("name", SCENARIOS)
def test_same_physics_on_every_transport(tmp_path, name):
    inproc = cowsim.simulate(name, out=str(tmp_path / "inprocess"))
    assert inproc.converged, inproc.message
    runs = {"in-process": inproc.summary}
    for mode, extra in (("single-process", ["--single-process"]), ("processes", [])):
        d = str(tmp_path / mode)
        p = cow("run", name, "--out", d, "--quiet", *extra)
        assert p.returncode == 0, p.stderr
        runs[mode] = load_summary(d)
    assert runs["processes"]["run"]["mode"] == "processes"
    assert runs["single-process"]["run"]["mode"] == "single-process"
    assert inproc.summary["run"]["mode"] == "in-process"
    for key in PHYSICS:
        if key == "cam_setpoints":
            ref = {k: v for k, v in runs["processes"][key].items() if k != "source"}
            for mode in ("in-process", "single-process"):
                assert {k: v for k, v in runs[mode][key].items() if k != "source"} == ref
            continue
        assert runs["in-process"].get(key) == runs["processes"].get(key), key
        assert runs["single-process"].get(key) == runs["processes"].get(key), key
    with open(os.path.join(tmp_path, "inprocess", "flows.csv")) as a, \
            open(os.path.join(tmp_path, "processes", "flows.csv")) as b:
        assert a.read() == b.read()

"""Nodes of one run on two hosts of the same DDS domain (issue 5.6): two network namespaces
joined by a veth pair; the CAM node runs in one, everything else in the other, discovery over
the subnet (static peers). The summary equals the one-host run's."""
import json
import os
import shutil
import subprocess
import uuid

import pytest

from cowtest import COW, ROOT, cow, load_summary

pytestmark = [pytest.mark.ros, pytest.mark.slow]
PHYSICS = ("vessels", "zarrinkoob", "communicating", "territories", "J", "cam_iterations",
           "total_cerebral_flow_ml_s", "converged")


def _root_with_netns():
    if os.geteuid() != 0:
        return "needs root to create network namespaces"
    if shutil.which("ip") is None:
        return "iproute2 'ip' not found"
    probe = f"cowprobe{uuid.uuid4().hex[:6]}"
    ok = subprocess.run(["ip", "netns", "add", probe], capture_output=True).returncode == 0
    subprocess.run(["ip", "netns", "del", probe], capture_output=True)
    return None if ok else "cannot create network namespaces here"


REASON = _root_with_netns()


def sh(*args):
    subprocess.run(list(args), check=True, capture_output=True)


@pytest.fixture
def two_hosts():
    tag = uuid.uuid4().hex[:6]
    a, b = f"cowA{tag}", f"cowB{tag}"
    va, vb = f"va{tag}", f"vb{tag}"
    sh("ip", "netns", "add", a)
    sh("ip", "netns", "add", b)
    try:
        sh("ip", "link", "add", va, "type", "veth", "peer", "name", vb)
        sh("ip", "link", "set", va, "netns", a)
        sh("ip", "link", "set", vb, "netns", b)
        for ns, dev, ip in ((a, va, "10.231.7.1/24"), (b, vb, "10.231.7.2/24")):
            sh("ip", "-n", ns, "addr", "add", ip, "dev", dev)
            sh("ip", "-n", ns, "link", "set", dev, "up")
            sh("ip", "-n", ns, "link", "set", "lo", "up")
            sh("ip", "-n", ns, "route", "add", "224.0.0.0/4", "dev", dev)
        yield (a, "10.231.7.1", va), (b, "10.231.7.2", vb)
    finally:
        subprocess.run(["ip", "netns", "del", a], capture_output=True)
        subprocess.run(["ip", "netns", "del", b], capture_output=True)


@pytest.mark.skipif(REASON is not None, reason=REASON or "")
def test_cam_on_another_host(two_hosts, tmp_path):
    (ns_a, ip_a, _), (ns_b, ip_b, dev_b) = two_hosts
    one = str(tmp_path / "one_host")
    p = cow("run", "baseline", "--out", one, "--quiet", "--no-figures")
    assert p.returncode == 0, p.stderr
    domain = "97"
    env = dict(os.environ, COWSIM_WORKSPACE=os.path.join(ROOT, "ros2_ws"))
    env_b = dict(env, ROS_STATIC_PEERS=ip_a)
    # the other "host" also gets its own /dev/shm, so no shared-memory transport can join the
    # two sides: every byte between them crosses the veth pair
    cam = subprocess.Popen(["ip", "netns", "exec", ns_b, "sh", "-c",
                            'mount -t tmpfs tmpfs /dev/shm && exec "$0" "$@"', COW, "node", "run",
                            "cam", "--domain", domain, "--discovery", "subnet"], env=env_b,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        two = str(tmp_path / "two_hosts")
        run = subprocess.run(["ip", "netns", "exec", ns_a, COW, "run", "baseline", "--out", two,
                              "--quiet", "--domain", domain, "--discovery", "subnet",
                              "--remote", "cam"], env=dict(env, ROS_STATIC_PEERS=ip_b),
                             capture_output=True, text=True, timeout=600)
        assert run.returncode == 0, run.stderr
        cam.wait(timeout=30)                      # the coordinator's shutdown reached it
    finally:
        if cam.poll() is None:
            cam.kill()
    link = json.loads(subprocess.run(["ip", "-n", ns_b, "-s", "-j", "link", "show", dev_b],
                                     capture_output=True, text=True, check=True).stdout)[0]
    # discovery plus the CAM node's inputs and outputs of every iteration went over the link
    assert link["stats64"]["rx"]["bytes"] > 50_000 and link["stats64"]["tx"]["bytes"] > 50_000
    a, b = load_summary(one), load_summary(two)
    for key in PHYSICS:
        assert a[key] == b[key], key
    assert b["processes"]["cam"] != b["processes"]["network"]

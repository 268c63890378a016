"""Helpers of the cross-package tests: the `cow` command as a subprocess, run outputs."""
import json
import os
import subprocess
import sys
import time


ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
COW = os.path.join(os.path.dirname(sys.executable), "cow")


def cow(*args, timeout=900, env=None, check=False):
    """Run the cow CLI; returns CompletedProcess (text)."""
    e = dict(os.environ)
    e["COWSIM_WORKSPACE"] = os.path.join(ROOT, "ros2_ws")
    e.update(env or {})
    proc = subprocess.run([COW, *args], capture_output=True, text=True, timeout=timeout, env=e,
                          cwd=ROOT)
    if check and proc.returncode != 0:
        raise AssertionError(f"cow {' '.join(args)} failed ({proc.returncode}):\n{proc.stderr}")
    return proc


def load_summary(out_dir):
    with open(os.path.join(out_dir, "summary.json")) as f:
        return json.load(f)


def node_name(pid):
    """The cowsim node a process runs — "heart", "network", … — or None: a forked node names
    itself cow_<node> (/proc/PID/comm), a spawned one runs `python -m cow_<pkg>.node`."""
    from cow_coordinator.launcher import NODE_MODULES, process_name

    try:
        with open(f"/proc/{pid}/comm") as f:
            comm = f.read().strip()
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            cmd = f.read().split(b"\0")
    except OSError:
        return None
    for name, module in NODE_MODULES.items():
        if comm == process_name(name) or (b"-m" in cmd and module.encode() in cmd):
            return name
    return None


def cowsim_processes(tag=None):
    """PIDs of live cowsim node processes (forked cow_<node> or python -m cow_*.node /
    cow_bag.recorder); with ``tag``, only those started under COWSIM_TEST_TAG=tag (so tests
    running at the same time do not count)."""
    pids = []
    for d in os.listdir("/proc"):
        if not d.isdigit() or node_name(int(d)) is None:
            continue
        if tag is not None:
            try:
                with open(f"/proc/{d}/environ", "rb") as f:
                    if f"COWSIM_TEST_TAG={tag}".encode() not in f.read().split(b"\0"):
                        continue
            except OSError:
                continue
        pids.append(int(d))
    return pids


def record_figure(name, data):
    """Write a measured figure of the suite (docs/reliability.md quotes them) to
    build/reliability/<name>.json."""
    d = os.path.join(ROOT, "build", "reliability")
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, f"{name}.json"), "w") as f:
        json.dump(data, f, indent=1, sort_keys=True)


def alive(pid):
    """The process exists and is not a zombie."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(") ")[1].split()[0] != "Z"
    except OSError:
        return False


def children_of(pid):
    out = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as f:
                    if int(f.read().split(") ")[1].split()[1]) == pid:
                        out.append(int(d))
            except (OSError, IndexError, ValueError):
                pass
    return out


def node_pid(parent, name, timeout=60.0):
    """PID of the child of ``parent`` running node ``name`` (waits for it)."""
    deadline = time.time() + timeout
    while time.time() < deadline:
        for k in children_of(parent):
            if node_name(k) == name:
                return k
        time.sleep(0.05)
    return None


def dds_shm_mapped(pid):
    """The Fast DDS shared-memory files process ``pid`` maps (cowsim's participants use none:
    cow_interfaces/data/fastdds_profile.xml)."""
    with open(f"/proc/{pid}/maps") as f:
        return sorted({line.split(None, 5)[-1].strip() for line in f
                       if "/dev/shm/fastrtps" in line})


def udp_addresses(pid):
    """The local IPv4 addresses of process ``pid``'s UDP sockets (/proc/net/udp by inode)."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            link = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if link.startswith("socket:["):
            inodes.add(link[8:-1])
    out = set()
    with open(f"/proc/{pid}/net/udp") as f:
        for line in f.readlines()[1:]:
            cols = line.split()
            if cols[9] in inodes:
                ip = bytes.fromhex(cols[1].split(":")[0])[::-1]     # little-endian hex
                out.add(".".join(str(b) for b in ip))
    return out


def leaked_shm(before, settle_s=3.0):
    """Fast DDS shared-memory files that appeared since ``before`` and that no live process
    uses, now and ``settle_s`` later (a run of another test that is just exiting unmaps its
    files a moment before it removes them; those do not count)."""
    from cow_coordinator.launcher import dds_shm_files, shm_in_use

    import re

    def unused():
        # participant segments only (fastrtps_<16 hex>): their owner maps them for its whole
        # life, so an unused one is a leak; port files and mutexes are shared by every
        # participant of the machine and only mapped while used, so under parallel tests an
        # unmapped one may well belong to a live run
        new = {f for f in dds_shm_files() - set(before)
               if re.fullmatch(r"/dev/shm/fastrtps_[0-9a-f]{16}", f)}
        used = shm_in_use()
        return {f for f in new if os.path.realpath(f) not in used and os.path.exists(f)}

    first = unused()
    if not first:
        return []
    time.sleep(settle_s)
    return sorted(first & unused())


# ---- the shipped scenarios over the three transports (test_shipped_*_e2e.py) ---------------
MODES = ("in-process", "single-process", "processes")
PHYSICS = ("vessels", "territories", "communicating", "zarrinkoob", "attribution", "J",
           "total_cerebral_flow_ml_s", "outer_iterations", "converged", "boundary_conditions",
           "collaterals")


def shipped_scenarios():
    d = os.path.join(ROOT, "ros2_ws", "config", "scenarios")
    return sorted(f[:-5] for f in os.listdir(d) if f.endswith(".yaml"))


def is_occlusion(name):
    return "occlusion" in name


class TransportRuns:
    """scenario → mode → (run directory, summary), each scenario run on first use in process
    (cowsim.simulate), `cow run --single-process` and `cow run`, then kept: a module's tests
    share its runs, and each test makes only the runs it is the first to need (an end-to-end
    test holds the machine-load lock for its own duration, tests/conftest.py: a test, not the
    module's first, carries each scenario's runs)."""

    def __init__(self, base, names):
        self.base, self.names, self.runs = base, tuple(names), {}

    def __getitem__(self, name):
        if name not in self.names:
            raise KeyError(name)
        if name not in self.runs:
            self.runs[name] = self._run(name)
        return self.runs[name]

    def _run(self, name):
        import cowsim

        d = {m: str(self.base / name / m) for m in MODES}
        res = cowsim.simulate(name, out=d["in-process"], figures=False)
        assert res.converged, (name, res.message)
        for mode, extra in (("single-process", ["--single-process"]), ("processes", [])):
            p = cow("run", name, "--out", d[mode], "--quiet", "--no-figures", *extra)
            assert p.returncode == 0, (name, mode, p.stderr)
        return {m: (d[m], load_summary(d[m])) for m in MODES}


def check_same_physics(runs_of_one):
    """The physics of one scenario's three runs is the same bit for bit, flows.csv and the
    recorded segment flows too."""
    import numpy as np

    from cow_bag.mcap_io import deserialize, read_messages
    from cow_interfaces import arrays

    runs = {m: s for m, (_, s) in runs_of_one.items()}
    for m in MODES:
        assert runs[m]["run"]["mode"] == m
    for key in PHYSICS:
        for m in ("in-process", "single-process"):
            assert runs[m].get(key) == runs["processes"].get(key), (m, key)
    strip = lambda sp: {k: v for k, v in sp.items() if k != "source"}   # noqa: E731
    assert strip(runs["in-process"]["cam_setpoints"]) == strip(runs["processes"]["cam_setpoints"])
    files = {m: open(os.path.join(d, "flows.csv")).read() for m, (d, _) in runs_of_one.items()}
    assert files["in-process"] == files["processes"] == files["single-process"]
    assert not os.path.exists(os.path.join(runs_of_one["in-process"][0], "run.mcap"))
    # the nodes ran where the mode says: one process, or one each
    assert set(runs["single-process"]["run"]["node_start"].values()) == {"in-process"}
    assert len(set(runs["single-process"]["processes"].values())) == 1
    assert set(runs["processes"]["run"]["node_start"].values()) == {"forked"}
    assert len(set(runs["processes"]["processes"].values())) == len(runs["processes"]["processes"])
    # both ROS 2 runs recorded the same final segment flows, bit for bit
    topic, last = "/cow/network/segment_flow", {}
    for m in ("single-process", "processes"):
        msgs = [(typ, data) for _, typ, _, data in
                read_messages(os.path.join(runs_of_one[m][0], "run.mcap"), [topic])]
        assert msgs, (m, topic)
        last[m] = arrays.from_msg(topic, deserialize(*msgs[-1])).values
    assert np.array_equal(last["single-process"], last["processes"])


def check_model_and_status(name, runs_of_one):
    """A shipped scenario ran the full model, converged and wrote its boundary conditions."""
    d, s = runs_of_one["processes"]
    assert s["status"] == "converged" and s["message"] == ""
    assert s["model"]["heart"] == "model" and s["model"]["oned"] is True
    assert s["model"]["cam"] == (not name.endswith("_nocam"))
    bc = s["boundary_conditions"]
    assert bc["venous_pressure_mmHg"] == [5.0] and len(bc["outlets"]) == len(
        s["cam_setpoints"]["outlets"])
    by_t = {}
    for o in bc["outlets"]:
        by_t[o["territory"]] = by_t.get(o["territory"], 0.0) + o["weight"]
    assert all(abs(w - 1.0) < 1e-12 for w in by_t.values())        # split sums to one
    with open(os.path.join(d, "resistances.csv")) as f, open(os.path.join(d, "flows.csv")) as g:
        assert len(f.readlines()) == len(g.readlines())     # one row per segment

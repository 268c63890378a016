"""Process launcher: one OS process per node, on the run's ROS domain, stopped on every exit
path (normal end, error, Ctrl-C, parent death).

ROS 2 from PyPI has no ``launch``; this module is cowsim's. Children are started with an argv
list (never a shell), in their own session, with ``COWSIM_PARENT_PID`` so they exit by themselves
if the launcher dies (checked by :func:`cow_interfaces.node_base.spin_node`)."""
from __future__ import annotations

import contextlib
import glob
import os
import signal
import subprocess
import sys
import time

from cow_interfaces.dds import ros_env  # noqa: F401  (re-exported for the launchers)

NODE_MODULES = {
    "heart": "cow_heart.node",
    "network": "cow_network.node",
    "cam": "cow_cam.node",
    "inversion": "cow_inversion.node",
    "recorder": "cow_bag.recorder",
}


@contextlib.contextmanager
def reserved_domain(requested=None):
    """A ROS_DOMAIN_ID for this run: the requested one, or one reserved machine-wide (a bound
    port per id, ros-jazzy-domain-coordinator) for the lifetime of the run."""
    if requested is not None:
        yield int(requested)
        return
    from domain_coordinator import domain_id

    with domain_id() as did:
        yield did


class Launcher:
    def __init__(self, env: dict, log_dir: str):
        self.env = env
        self.log_dir = log_dir
        self.procs = {}
        self._logs = []
        os.makedirs(log_dir, exist_ok=True)

    def start(self, name: str, extra_args=()):
        module = NODE_MODULES[name]
        env = dict(self.env)
        env["COWSIM_PARENT_PID"] = str(os.getpid())
        env["COWSIM_NODE"] = name
        log = open(os.path.join(self.log_dir, f"{name}.log"), "wb")
        self._logs.append(log)
        proc = subprocess.Popen([sys.executable, "-m", module, *extra_args], env=env,
                                stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                start_new_session=True)
        self.procs[name] = proc
        return proc

    def dead(self):
        """Children that exited: {name: returncode}."""
        return {n: p.returncode for n, p in self.procs.items() if p.poll() is not None}

    def stop(self, grace_s: float = 5.0, acked=None, hung=()):
        """Wait for commanded exits, then SIGTERM, then SIGKILL; returns exit codes.

        ``acked``: the nodes that acknowledged the shutdown; when given (a failed run), only
        they get the grace period (at most 3 s) and the others are terminated at once: ``hung``
        ones (no heartbeat: they cannot act on a signal handler) by SIGKILL, the rest by
        SIGTERM, so a merely slow one (the recorder on a loaded machine) still closes its
        files, and SIGKILL 1 s later. Every wait is one deadline for all processes."""
        for name in hung:
            p = self.procs.get(name)
            if p is not None and p.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGKILL)
        if acked is not None:
            grace_s = min(grace_s, 3.0)
        _wait_all([p for n, p in self.procs.items() if acked is None or n in acked], grace_s)
        for sig, wait in ((signal.SIGTERM, 1.0), (signal.SIGKILL, 3.0)):
            alive = [p for p in self.procs.values() if p.poll() is None]
            if not alive:
                break
            for p in alive:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, sig)
            _wait_all(alive, wait)
        for log in self._logs:
            log.close()
        return {n: p.returncode for n, p in self.procs.items()}


def _wait_all(procs, seconds: float):
    """Wait until every process has exited or ``seconds`` have passed, whichever is first."""
    deadline = time.monotonic() + seconds
    for p in procs:
        left = deadline - time.monotonic()
        if left <= 0:
            return
        with contextlib.suppress(subprocess.TimeoutExpired):
            p.wait(timeout=left)


def dds_shm_files() -> set:
    """Fast DDS shared-memory files (segments, port locks, semaphores) in /dev/shm."""
    return set(glob.glob("/dev/shm/fastrtps_*") + glob.glob("/dev/shm/sem.fastrtps_*"))


def clean_shared_memory(pids=()):
    """Remove Fast DDS shared-memory files (segments, port locks, semaphores) that no live
    process maps or holds open — what a SIGKILLed participant leaves behind in /dev/shm.
    (`fastdds shm clean` does the same but is not shipped in the PyPI wheels.)"""
    files = dds_shm_files()
    if not files:
        return 0
    # this process's own mappings do not count: its ROS context is shut down by now, and a
    # mapping outlives the unlink (what a killed node left, this process still maps)
    in_use = shm_in_use(exclude=(os.getpid(),))
    removed = 0
    for path in files:
        if os.path.realpath(path) in in_use:
            continue
        try:
            os.unlink(path)
            removed += 1
        except OSError:
            pass
    return removed


def shm_in_use(exclude=()) -> set:
    """/dev/shm files some live process (other than ``exclude``) maps or holds open."""
    used = set()
    skip = {f"/proc/{p}" for p in exclude}
    for proc in glob.glob("/proc/[0-9]*"):
        if proc in skip:
            continue
        try:
            with open(os.path.join(proc, "maps")) as f:
                for line in f:
                    if "/dev/shm/" in line:
                        used.add(line.split(None, 5)[-1].strip().replace(" (deleted)", ""))
            for fd in os.listdir(os.path.join(proc, "fd")):
                try:
                    link = os.readlink(os.path.join(proc, "fd", fd))
                except OSError:
                    continue
                if link.startswith("/dev/shm/"):
                    used.add(link)
        except OSError:
            continue
    return used


def stop_signals():
    """Turn SIGTERM into KeyboardInterrupt so every exit path runs the same cleanup."""
    def _raise(signum, frame):
        raise KeyboardInterrupt(f"signal {signum}")
    signal.signal(signal.SIGTERM, _raise)

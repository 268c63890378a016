"""Process launcher: one OS process per node, on the run's ROS domain, stopped on every exit
path (normal end, error, Ctrl-C, parent death).

ROS 2 from PyPI has no ``launch``; this module is cowsim's. A node process is either

* forked from the launcher (``fork=True``, what ``cow run`` uses): the launcher imports the
  node's model modules (``PRELOAD``) once and forks; the child starts its own session, points
  stdout/stderr at the node's log, takes the run's environment, names itself ``cow_<node>``
  (``/proc/PID/comm``, what ``ps`` and ``top`` show) and imports and runs the node module's
  ``main``. Forking skips most of the 0.3–0.5 s of CPU each fresh interpreter spends on
  imports (0.1 s is left: rclpy, its init and the node) — on two cores, the start-up of five
  node processes was most of what an all-processes run costs over ``--single-process``. Only a
  process with one thread and no ROS context may fork (checked each time; otherwise the node
  is spawned);
* or spawned as ``python -m cow_<pkg>.node`` with an argv list (never a shell), in its own
  session (``fork=False``, ``COWSIM_SPAWN=1``, and the fallback above).

Either way ``COWSIM_PARENT_PID`` makes the node exit by itself if the launcher dies (checked
by :func:`cow_interfaces.node_base.spin_node`)."""
from __future__ import annotations

import contextlib
import glob
import importlib
import os
import signal
import subprocess
import sys
import time

from cow_interfaces import registry
from cow_interfaces.dds import ros_env  # noqa: F401  (re-exported for the launchers)

#: per node (cow_interfaces.registry): the process entry module, and the rclpy-free model
#: modules the launcher imports before it forks the node (importing rclpy starts threads, and
#: a process with threads must not fork; the child imports rclpy and the node module itself)
NODE_MODULES = {n: s.module for n, s in registry.NODES.items()}
PRELOAD = {n: s.preload for n, s in registry.NODES.items()}


def process_name(node: str) -> str:
    """What a forked node calls itself (/proc/PID/comm, at most 15 characters)."""
    return registry.spec(node).process_name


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


class ForkedProcess:
    """A node process forked by the launcher, with the part of ``subprocess.Popen``'s
    interface the launcher uses (pid, poll, wait, returncode: −N when killed by signal N)."""

    def __init__(self, pid: int):
        self.pid = pid
        self.returncode = None

    def poll(self):
        if self.returncode is None:
            try:
                pid, status = os.waitpid(self.pid, os.WNOHANG)
            except ChildProcessError:         # reaped elsewhere: it is gone
                self.returncode = -signal.SIGKILL
                return self.returncode
            if pid:
                self.returncode = os.waitstatus_to_exitcode(status)
        return self.returncode

    def wait(self, timeout=None):
        end = None if timeout is None else time.monotonic() + timeout
        while self.poll() is None:
            if end is not None and time.monotonic() >= end:
                raise subprocess.TimeoutExpired(f"pid {self.pid}", timeout)
            time.sleep(0.005)
        return self.returncode


def fork_safe() -> bool:
    """This process may fork a node: one thread, Python's or native (a fork copies only the
    calling one, so locks held by others would stay locked in the child), and no ROS context
    (rclpy.init must run in the child)."""
    try:
        if len(os.listdir("/proc/self/task")) != 1:
            return False
    except OSError:
        return False
    rclpy = sys.modules.get("rclpy")
    return rclpy is None or not rclpy.ok()


def _node_child(name, module, args, env, log_path):
    """The forked child: becomes the node process; never returns."""
    code = 1
    try:
        os.setsid()
        fd = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        os.dup2(fd, 1)
        os.dup2(fd, 2)
        os.close(fd)
        nul = os.open(os.devnull, os.O_RDONLY)
        os.dup2(nul, 0)
        os.close(nul)
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGPIPE):
            signal.signal(sig, signal.SIG_DFL)
        os.environ.clear()
        os.environ.update(env)
        with contextlib.suppress(Exception):
            import ctypes
            ctypes.CDLL(None).prctl(15, process_name(name).encode())   # PR_SET_NAME
        sys.argv = [module, *args]
        code = importlib.import_module(module).main(list(args))
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    except BaseException:  # noqa: BLE001  (the child must never return into the launcher)
        import traceback
        traceback.print_exc()
        code = 1
    finally:
        with contextlib.suppress(Exception):
            sys.stdout.flush()
            sys.stderr.flush()
        os._exit(code if isinstance(code, int) else 1)


class Launcher:
    def __init__(self, env: dict, log_dir: str, fork: bool = False):
        self.env = env
        self.log_dir = log_dir
        self.fork = fork and os.environ.get("COWSIM_SPAWN", "") != "1" and hasattr(os, "fork")
        self.procs = {}
        self.started = {}                     # node → "forked" | "spawned"
        self._logs = []
        os.makedirs(log_dir, exist_ok=True)

    def start(self, name: str, extra_args=()):
        module = NODE_MODULES[name]
        env = dict(self.env)
        env["COWSIM_PARENT_PID"] = str(os.getpid())
        env["COWSIM_NODE"] = name
        log_path = os.path.join(self.log_dir, f"{name}.log")
        if self.fork:
            for m in PRELOAD.get(name, ()):           # once, here; the child inherits them
                with contextlib.suppress(Exception):  # (a broken one fails in the child)
                    importlib.import_module(m)
            if fork_safe():
                sys.stdout.flush()
                sys.stderr.flush()
                pid = os.fork()
                if pid == 0:
                    _node_child(name, module, list(extra_args), env, log_path)
                self.procs[name] = ForkedProcess(pid)
                self.started[name] = "forked"
                return self.procs[name]
        log = open(log_path, "wb")
        self._logs.append(log)
        proc = subprocess.Popen([sys.executable, "-m", module, *extra_args], env=env,
                                stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                start_new_session=True)
        self.procs[name] = proc
        self.started[name] = "spawned"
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


class _Stop:
    """SIGINT/SIGTERM received by this process (``count``) and taken by check_stop (``taken``)."""
    count = 0
    taken = 0


def stop_signals():
    """Ctrl-C and SIGTERM ask the command to stop, at a safe point: the first one sets a flag
    that the command's spin loops turn into KeyboardInterrupt between two executor waits
    (check_stop), so every exit path runs the same cleanup with a valid ROS context. An
    exception raised asynchronously inside rclpy's executor — or rclpy's own SIGINT handler
    shutting the context down under a spinning loop — left a recorder hung at exit and ended a
    run with ExternalShutdownException (commands that call this start rclpy with
    SignalHandlerOptions.NO). A second signal raises KeyboardInterrupt at once."""
    def _handle(signum, frame):
        _Stop.count += 1
        if _Stop.count > _Stop.taken + 1:
            _Stop.taken = _Stop.count
            raise KeyboardInterrupt(f"signal {signum}")
    previous = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        previous[sig] = signal.signal(sig, _handle)
    return previous


def restore_signals(previous):
    """Put back the handlers :func:`stop_signals` replaced (a run inside a longer-lived
    process: the Python API, a notebook)."""
    for sig, handler in (previous or {}).items():
        signal.signal(sig, handler)


def check_stop():
    """Raise KeyboardInterrupt if a stop signal came since the last check (see stop_signals)."""
    if _Stop.count > _Stop.taken:
        _Stop.taken = _Stop.count
        raise KeyboardInterrupt("stop signal")

"""The distributed engine: Dask (``distributed``) — an embedded ``LocalCluster`` on this
machine or any running Dask scheduler by its address — and a progress line.

Tasks are submitted with their own keys; Dask's scheduler re-runs a task whose worker died (up
to ``distributed.scheduler.allowed-failures`` deaths), and a task whose future still comes back
with an exception (a subject never raises: that is the engine's failure) is submitted again, up
to :data:`RESUBMIT` times, so a killed worker costs time, not results. Results are handed to
the caller as they complete, so whatever finished is saved even if the run is interrupted."""
from __future__ import annotations

import logging
import sys
import time
from dataclasses import dataclass

from cow_interfaces.errors import ConfigError


#: the Dask configuration of the embedded cluster's workers (for an external cluster, start
#: its workers with DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False for the same effect)
WORKER_CONFIG = {"distributed.worker.profile.enabled": False}


@dataclass
class Engine:
    client: object
    cluster: object            # the LocalCluster we started (None for an external scheduler)
    kind: str                  # local | external
    address: str
    dashboard: str | None

    @property
    def workers(self) -> int:
        return len(self.client.scheduler_info(n_workers=-1).get("workers", {}))

    def info(self) -> dict:
        return {"kind": self.kind, "address": self.address, "dashboard": self.dashboard,
                "workers": self.workers}

    def close(self):
        try:
            self.client.close(timeout=10)
        finally:
            if self.cluster is not None:
                self.cluster.close(timeout=20)


def open_engine(scheduler=None, workers=None, dashboard="127.0.0.1:0") -> Engine:
    """Connect to ``scheduler`` (tcp://HOST:PORT) or start a LocalCluster of ``workers``
    single-threaded worker processes (default 2), its dashboard on ``dashboard`` (127.0.0.1
    only, a free port unless given; None: no dashboard)."""
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None and workers is not None:
        raise ConfigError("cohort: give --scheduler or --workers, not both")
    if scheduler is not None:
        if not isinstance(scheduler, str) or "://" not in scheduler:
            raise ConfigError(f"--scheduler {scheduler!r}: give the scheduler's address as "
                              f"tcp://HOST:PORT")
        try:
            client = Client(scheduler, timeout="5s")
        except (OSError, TimeoutError) as exc:
            raise ConfigError(f"--scheduler {scheduler}: no Dask scheduler answers "
                              f"({type(exc).__name__})") from None
        return Engine(client, None, "external", scheduler, client.dashboard_link)
    n = 2 if workers is None else int(workers)
    if not 1 <= n <= 1024:
        raise ConfigError(f"--workers {workers}: must be 1..1024")
    # one numba thread per worker process: the workers are the parallelism (set in the
    # workers' environment only: this process's numba may have launched its threads already);
    # no statistical profiler in the workers: it samples every thread's stack every 10 ms (a
    # 0D subject's median on a worker 41 ms with it, 30 ms without; docs/cohorts.md)
    with dask.config.set(WORKER_CONFIG):
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=dashboard,
                               silence_logs=logging.ERROR, env={"NUMBA_NUM_THREADS": "1"})
    client = Client(cluster)
    return Engine(client, cluster, "local", cluster.scheduler_address,
                  client.dashboard_link if dashboard else None)


class Progress:
    """A progress line on ``stream``: done/total, rate, ETA, failures (redrawn in place on a
    terminal; otherwise a line every 10 % or 30 s)."""

    def __init__(self, total, what="subjects", stream=None, done=0, name="cohort"):
        self.total, self.what, self.done, self.failed = total, what, done, 0
        self.name = name
        self.stream = stream or sys.stderr
        self.t0 = time.monotonic()
        self.start_done = done
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.last = 0.0
        self.last_frac = -1

    def line(self):
        el = time.monotonic() - self.t0
        new = self.done - self.start_done
        rate = new / el if el > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else float("nan")
        eta_s = f"{eta:.0f} s" if eta == eta else "?"
        return (f"[{self.name}] {self.done}/{self.total} {self.what} "
                f"({100 * self.done / max(self.total, 1):.0f} %), {rate:.2f}/s, ETA {eta_s}"
                + (f", {self.failed} failed" if self.failed else ""))

    def update(self, n=1, failed=0):
        self.done += n
        self.failed += failed
        now = time.monotonic()
        frac = int(10 * self.done / max(self.total, 1))
        if self.tty:
            self.stream.write("\r" + self.line() + "\033[K")
            self.stream.flush()
        elif frac != self.last_frac or now - self.last > 30 or self.done == self.total:
            self.stream.write(self.line() + "\n")
            self.stream.flush()
            self.last, self.last_frac = now, frac

    def close(self):
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


class _Interrupt:
    """SIGINT/SIGTERM → a flag the task loop checks twice a second (a KeyboardInterrupt raised
    wherever the main thread happens to be — inside Dask's or Arrow's code — can be swallowed
    there; under load a Ctrl-C once went unnoticed and the cohort ran to its end)."""

    def __init__(self):
        self.hit = False
        self.old = {}

    def __enter__(self):
        import signal
        import threading

        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self.old[sig] = signal.signal(sig, self._set)
        return self

    def _set(self, signum, frame):
        self.hit = True

    def __exit__(self, *exc):
        import signal

        for sig, h in self.old.items():
            signal.signal(sig, h)
        return False


#: how often a task whose future came back with an exception is submitted again: ``fn`` (a
#: subject) turns every failure of its own into rows, so such an exception is the engine's —
#: the task's worker died (KilledWorker after Dask's own reschedules, a result lost with its
#: worker before it was fetched, the shared data lost with it) — and the task is worth another
#: try
RESUBMIT = 2


class SharedData:
    """A value every task takes as its first argument, scattered to the workers once (a key of
    its own) and again after it is lost: Dask cannot recompute scattered data, and its Active
    Memory Manager trims a broadcast down to the replicas waiting tasks need, as few as one, so
    the death of one worker can cancel every task that needs it ("lost dependencies": a
    cohort on an external cluster failed that way when a worker was killed)."""

    def __init__(self, client, value, name):
        import uuid

        # a key of this run's own: another cohort on the same scheduler has other data
        self.client, self.value, self.n, self.future = client, value, 0, None
        self.name = f"{name}-{uuid.uuid4().hex[:12]}"

    def get(self):
        if self.future is None or self.future.status != "finished":
            self.future = self.client.scatter({f"{self.name}-{self.n}": self.value},
                                              broadcast=True)[f"{self.name}-{self.n}"]
            self.n += 1
        return self.future

    def lost(self):
        """Scatter it again before the next submission."""
        self.future = None


def run_tasks(engine, fn, args, keys, on_result, progress=None, shared=None,
              shared_name="cowsim-shared"):
    """fn(*args[i]) for every i on the engine — fn(shared, *args[i]) with ``shared`` (see
    :class:`SharedData`, its key starting with ``shared_name``) — each under keys[i];
    on_result(i, result) as each completes (in completion order) — the result is the
    exception when the task failed for good (:data:`RESUBMIT` more submissions after Dask's
    own retries, e.g. its workers kept dying: KilledWorker). On Ctrl-C or SIGTERM the pending
    tasks are cancelled and KeyboardInterrupt raised (what completed has been handed over)."""
    from distributed import wait
    from distributed.client import FuturesCancelledError

    futures, tries = {}, {}
    data = None if shared is None else SharedData(engine.client, shared, shared_name)

    def submit(i):
        tries[i] = tries.get(i, -1) + 1
        key = keys[i] if tries[i] == 0 else f"{keys[i]}-again{tries[i]}"
        a = args[i] if data is None else (data.get(), *args[i])
        fut = engine.client.submit(fn, *a, key=key, pure=False)
        futures[fut] = i
        return fut

    pending = {submit(i) for i in range(len(keys))}
    with _Interrupt() as stop:
        try:
            while pending:
                if stop.hit:
                    raise KeyboardInterrupt
                try:
                    done, pending = wait(pending, timeout=0.5, return_when="FIRST_COMPLETED")
                except TimeoutError:
                    continue
                except FuturesCancelledError:    # Dask cancelled some (lost dependencies)
                    done = {f for f in pending if f.status != "pending"}
                    pending = pending - done
                if data is not None and any(f.status == "cancelled" for f in done):
                    data.lost()
                for fut in sorted(done, key=futures.get):
                    i = futures[fut]
                    try:
                        result = fut.result()
                    except Exception as exc:  # noqa: BLE001 — that task's result, reported
                        if tries[i] < RESUBMIT:
                            pending.add(submit(i))
                            continue
                        result = exc
                    on_result(i, result)
                    if progress is not None:
                        progress.update()
        except KeyboardInterrupt:
            engine.client.cancel(list(pending))
            raise

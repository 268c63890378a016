"""Machine-load discipline of the end-to-end suite.

The two pytest-xdist workers share two cores. One test (the concurrency test: 4 runs at once, or
8) loads both cores on purpose, with 25–50 processes; a run of the other worker beside it can
be starved past its 3 s heartbeat timeout (a CI run on a slow VM lost the bag tests' recording
run that way: "phase oned: inversion node stopped responding"). So every test of an end-to-end
module (marked ``ros``; so is a module marked ``loads_machine``: the cohort tests start Dask
clusters of several processes) holds a shared lock on ``build/machine-load.lock`` from the start
of its setup to the end of its teardown (module-scoped fixtures are set up in their module's
first test's setup and torn down in its last's teardown: they are covered too), and a test of a
module that declares ``MACHINE_EXCLUSIVE = True`` holds it exclusively: it waits for the other
worker's current test to end, and the other worker's next test waits for it.

The hold is per test, not per module, so that the exclusive test waits for one test of the other
worker, not for a whole module of them (a module-long wait left a core idle for ~50 s). A
request passes a gate first (``build/machine-load.gate``, held only while the request waits), so
that the other worker's next tests cannot keep taking the shared lock ahead of a waiting
exclusive request: flock grants a shared lock whenever no exclusive one is held, with no queue."""
import contextlib
import fcntl
import os

import pytest

from cowtest import ROOT

LOCK = os.path.join(ROOT, "build", "machine-load.lock")
GATE = os.path.join(ROOT, "build", "machine-load.gate")


def load_mode(item):
    """fcntl.LOCK_SH or LOCK_EX for a test of an end-to-end module, None for any other."""
    if item.get_closest_marker("ros") is None and \
            item.get_closest_marker("loads_machine") is None:
        return None
    return fcntl.LOCK_EX if getattr(item.module, "MACHINE_EXCLUSIVE", False) else fcntl.LOCK_SH


@contextlib.contextmanager
def machine_load(mode):
    """Hold the machine-load lock in ``mode``, taken through the gate."""
    os.makedirs(os.path.dirname(LOCK), exist_ok=True)
    with open(GATE, "a") as gate, open(LOCK, "a") as lock:
        fcntl.flock(gate, fcntl.LOCK_EX)
        try:
            fcntl.flock(lock, mode)
        finally:
            fcntl.flock(gate, fcntl.LOCK_UN)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_protocol(item, nextitem):
    """Setup, call and teardown of an end-to-end test under the machine-load lock."""
    mode = load_mode(item)
    if mode is None:
        return (yield)
    with machine_load(mode):
        return (yield)


@pytest.hookimpl(trylast=True)
def pytest_collection_modifyitems(config, items):
    """The slow tests that belong to no xdist group first (a stable sort). pytest-xdist's
    loadgroup hands out the groups first, largest first, then the other tests one by one in
    this order: with the long single tests (the soak, ~70 s) at the end of the order, one worker
    ran one of them while the other had finished; now the suite ends on short tests."""
    items.sort(key=lambda it: not (it.get_closest_marker("slow") is not None
                                   and it.get_closest_marker("xdist_group") is None))

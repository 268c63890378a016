"""The coordinator's heartbeat watchdog judges a node after reading what has already arrived."""
import time
from types import SimpleNamespace

import pytest

from cow_coordinator.machine import Phase
from cow_coordinator.node import CoordinatorNode, RunFailed


class Watchdog:
    """The watchdog's state of a CoordinatorNode, without ROS."""
    heartbeat_s = 3.0
    DRAIN_S = CoordinatorNode.DRAIN_S
    _stale = CoordinatorNode._stale
    check = CoordinatorNode._check_alive

    def __init__(self, ages):
        now = time.monotonic()
        self.nodes = list(ages)
        self.last_seen = {n: now - a for n, a in ages.items()}


MACHINE = SimpleNamespace(phase=Phase.ONED)


def test_a_heartbeat_waiting_in_the_coordinators_queue_clears_the_node():
    w = Watchdog({"heart": 0.1, "inversion": 3.5})
    spins = []

    def spin(timeout):
        # the queued heartbeat is read on the second spin
        spins.append(timeout)
        if len(spins) == 2:
            w.last_seen["inversion"] = time.monotonic()

    w.check(MACHINE, spin)
    assert spins == [0.0, 0.0]


def test_a_silent_node_is_named_after_the_queue_is_read():
    w = Watchdog({"heart": 0.1, "inversion": 3.5})
    t0 = time.monotonic()
    with pytest.raises(RunFailed, match=r"phase oned: inversion node stopped responding "
                                        r"\(no heartbeat for 3\.[5-9] s\)"):
        w.check(MACHINE, lambda timeout: time.sleep(0.01))
    assert CoordinatorNode.DRAIN_S <= time.monotonic() - t0 < CoordinatorNode.DRAIN_S + 0.2


def test_fresh_nodes_cost_no_spin():
    w = Watchdog({"heart": 0.1, "network": 2.9})
    w.check(MACHINE, lambda timeout: pytest.fail("spun with every heartbeat fresh"))

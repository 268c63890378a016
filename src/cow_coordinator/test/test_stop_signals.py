"""Ctrl-C / SIGTERM of cow run and bag record: a flag taken at the next check, not an exception
raised wherever the main thread happens to be (inside rclpy's executor)."""
import os
import signal
import time

import pytest

from cow_coordinator import launcher


@pytest.fixture
def handlers():
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    launcher._Stop.count = launcher._Stop.taken = 0
    launcher.stop_signals()
    yield
    for s, h in saved.items():
        signal.signal(s, h)
    launcher._Stop.count = launcher._Stop.taken = 0


def _deliver(sig):
    os.kill(os.getpid(), sig)
    time.sleep(0.05)            # the Python-level handler runs at the next bytecode


def test_first_signal_is_taken_at_the_next_check_once(handlers):
    launcher.check_stop()                           # nothing pending
    for sig in (signal.SIGINT, signal.SIGTERM):
        _deliver(sig)                               # no exception here
        with pytest.raises(KeyboardInterrupt):
            launcher.check_stop()
        launcher.check_stop()                       # taken: not raised again


def test_second_signal_interrupts_at_once(handlers):
    _deliver(signal.SIGINT)
    with pytest.raises(KeyboardInterrupt):
        _deliver(signal.SIGINT)
    launcher.check_stop()                           # both accounted for

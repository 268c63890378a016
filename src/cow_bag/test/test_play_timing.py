"""The replay clock: what is the player's own timing error and what is a scheduler stall."""
import time

import numpy as np
import pytest

from cow_bag.bagtools import STALL_S, PlayTiming, StallClock


def test_a_gap_between_readings_is_a_stall_and_publishing_is_not():
    c = StallClock()
    c.now()
    time.sleep(0.02)                      # the process not running, as seen by the clock
    t = c.now()
    assert len(c.stalls) == 1 and c.stalls[0] >= 0.02 and c.last_stall_end == t
    c.resume()
    time.sleep(0.02)                      # e.g. a slow publish: the player's own time
    c.resume()
    c.now()
    assert len(c.stalls) == 1


def test_wait_until_is_on_time_without_stalls():
    c = StallClock()
    timing = PlayTiming()
    for k in range(40):
        due = time.monotonic() + 0.004
        c.wait_until(due)
        timing.add(c.now(), due, c.last_stall_end)
    errs = np.array(timing.error)
    assert np.all(errs >= 0)
    # a late wake-up beyond the stall threshold is a detected stall; below it (a preemption
    # of 1-2 ms on a loaded machine is not told apart) it stays within the threshold
    if not c.stalls:
        assert errs.max() < STALL_S
    else:
        assert np.sum(errs > STALL_S) <= len(c.stalls)
    # the clock's own lateness (from the end of a stall) is never negative; how small it is
    # — a few µs on an idle machine — is measured by `cow bench --only replay`
    assert np.all(np.array(timing.own) >= 0)


def test_own_error_counts_from_the_end_of_the_last_stall():
    t = PlayTiming()
    t.add(10.0005, 10.0, -1.0)            # no stall: own = error
    t.add(10.050, 10.001, 10.049)         # due during a stall that ended at 10.049
    t.add(10.051, 10.051, 10.049)         # after the stall, on time
    assert t.error == pytest.approx([0.0005, 0.049, 0.0])
    assert t.own == pytest.approx([0.0005, 0.001, 0.0])
    t.stalls = [0.048]
    s = t.summary()
    assert "1 scheduler stalls" in s and "1 messages delayed" in s and STALL_S > 0
    assert "0 publish calls over" in s


def test_a_slow_publish_is_listed_and_restarts_the_own_error():
    c = StallClock()
    t0 = time.monotonic()
    time.sleep(0.01)                      # a publish call that took 10 ms
    c.published(t0)
    assert len(c.slow_publishes) == 1 and c.stalls == []
    assert c.last_stall_end >= t0 + 0.01

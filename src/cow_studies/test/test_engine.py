"""The cohort engine's task loop (cow_studies.cohort.engine.run_tasks): a task whose future
comes back with an exception is submitted again, up to RESUBMIT times, then reported; shared
data that Dask loses is scattered again, and the tasks it cancelled are submitted again."""
import os

import pytest

from cow_studies.cohort.engine import RESUBMIT, Engine, run_tasks


def _flaky(path, fails):
    """Raise on the first ``fails`` calls (counted in a file), then return the call count."""
    n = int(open(path).read()) + 1 if os.path.exists(path) else 1
    with open(path, "w") as f:
        f.write(str(n))
    if n <= fails:
        raise RuntimeError(f"lost on call {n}")
    return n


@pytest.fixture(scope="module")
def engine():
    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                           dashboard_address=None)
    eng = Engine(Client(cluster), cluster, "local", cluster.scheduler_address, None)
    yield eng
    eng.close()


def test_a_task_lost_once_is_submitted_again_and_its_result_kept(engine, tmp_path):
    got = {}
    run_tasks(engine, _flaky, [(str(tmp_path / "a"), 1), (str(tmp_path / "b"), 0)],
              ["a", "b"], lambda i, r: got.setdefault(i, r))
    assert got == {0: 2, 1: 1}              # task 0 ran twice, task 1 once


def test_a_task_that_keeps_failing_is_reported_after_its_resubmissions(engine, tmp_path):
    got = {}
    path = str(tmp_path / "c")
    run_tasks(engine, _flaky, [(path, 99)], ["c"], lambda i, r: got.setdefault(i, r))
    assert isinstance(got[0], RuntimeError)
    assert str(got[0]) == f"lost on call {1 + RESUBMIT}"
    assert open(path).read() == str(1 + RESUBMIT)


def _with_shared(shared, i):
    import time
    time.sleep(0.05)
    return shared["v"], i


def test_lost_shared_data_is_scattered_again_and_the_cancelled_tasks_run(engine):
    from distributed import Future

    got, lost = {}, []

    def on_result(i, r):
        got[i] = r
        if i == 0:      # the shared data is lost: Dask cancels every task still waiting on it
            lost.extend(k for k in engine.client.futures if str(k).startswith("test-shared"))
            engine.client.cancel([Future(k, engine.client) for k in lost])

    run_tasks(engine, _with_shared, [(i,) for i in range(6)], [f"s{i}" for i in range(6)],
              on_result, shared={"v": 42}, shared_name="test-shared")
    assert got == {i: (42, i) for i in range(6)}
    assert len(lost) == 1 and lost[0].endswith("-0")       # the first scatter was the one lost
    assert any(str(k).endswith("-again1") for k in engine.client.futures)

"""ifrecon.core.batch.map: outcomes in task order, failures kept apart, the shared object
reaching each worker once, and the same batch on a local Ray instance — retried when a
worker process dies mid-task."""

import os

import pytest

from ifrecon.core.batch import RAY_RETRIES, Outcome
from ifrecon.core.batch import map as batch_map
from ifrecon.exceptions import BadParameter, MissingDependency


def _scaled(shared, k):
    return shared["factor"] * k, os.getpid()


def _judged(shared, k):
    if k == 1:
        raise BadParameter("k", k, "not 1")
    if k == 2:
        raise MissingDependency("the thing", "extra")
    if k == 3:
        raise ZeroDivisionError("division by zero")
    return k


def _identity_of_shared(shared, k):
    return id(shared), os.getpid()


def _dies_once(shared, marker, k):
    """Ends its worker process the first time it runs for ``k`` == 1 (``marker`` says so)."""
    if k == 1 and not os.path.exists(marker):
        open(marker, "w").close()
        os._exit(1)
    return k * 10


@pytest.mark.parametrize("jobs", [1, 2])
def test_outcomes_in_task_order_with_the_shared_object(jobs):
    out = batch_map(_scaled, [(k,) for k in range(6)], shared={"factor": 3}, jobs=jobs)
    assert [o.value[0] for o in out] == [0, 3, 6, 9, 12, 15]
    assert all(o.ok and o.kind == "ok" and o.message == "" for o in out)
    pids = {o.value[1] for o in out}
    assert (pids == {os.getpid()}) if jobs == 1 else (os.getpid() not in pids)


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_failing_task_is_its_outcome_and_the_rest_run(jobs):
    out = batch_map(_judged, [(k,) for k in range(5)], jobs=jobs)
    assert [o.kind for o in out] == ["ok", "bad", "error", "internal", "ok"]
    assert [o.value for o in out] == [0, None, None, None, 4]
    assert "k" in out[1].message and "extra" in out[2].message
    assert out[3].message == "ZeroDivisionError: division by zero"


def test_each_worker_gets_the_shared_object_once():
    out = batch_map(_identity_of_shared, [(k,) for k in range(8)], shared=[1, 2], jobs=2)
    by_pid: dict[int, set[int]] = {}
    for o in out:
        by_pid.setdefault(o.value[1], set()).add(o.value[0])
    assert all(len(ids) == 1 for ids in by_pid.values())  # one object a worker, reused


def test_progress_counts_every_task():
    calls = []
    batch_map(_scaled, [(k,) for k in range(5)], shared={"factor": 1}, jobs=2,
              progress=calls.append)
    assert calls == [1] * 5


def test_bad_arguments_are_named():
    with pytest.raises(BadParameter, match="executor"):
        batch_map(_scaled, [(1,)], executor="threads")
    with pytest.raises(BadParameter, match="jobs"):
        batch_map(_scaled, [(1,)], jobs=0)
    with pytest.raises(BadParameter, match="address"):
        batch_map(_scaled, [(1,)], address="auto")


def test_ray_gives_what_processes_give(ray_local):
    tasks = [(k,) for k in range(6)]
    local = batch_map(_judged, tasks, jobs=2)
    on_ray = batch_map(_judged, tasks, executor="ray")
    assert [(o.kind, o.value, o.message) for o in on_ray] == \
        [(o.kind, o.value, o.message) for o in local]
    shared = batch_map(_scaled, tasks, shared={"factor": 2}, executor="ray")
    assert [o.value[0] for o in shared] == [0, 2, 4, 6, 8, 10]
    assert os.getpid() not in {o.value[1] for o in shared}  # Ray's workers, not this process
    ids = batch_map(_identity_of_shared, [(k,) for k in range(8)], shared=[1], executor="ray")
    by_pid: dict[int, set[int]] = {}
    for o in ids:
        by_pid.setdefault(o.value[1], set()).add(o.value[0])
    assert all(len(v) == 1 for v in by_pid.values())  # fetched once per Ray worker


def test_a_process_worker_that_dies_fails_its_task_and_the_batch_goes_on(tmp_path):
    marker = str(tmp_path / "died")
    out = batch_map(_dies_once, [(marker, k) for k in range(5)], jobs=2)
    assert os.path.exists(marker)  # the worker did die, once
    assert [o.kind for o in out] == ["ok", "internal", "ok", "ok", "ok"]
    assert [o.value for o in out] == [0, None, 20, 30, 40]
    assert "worker process ended (exit status 1)" in out[1].message


def test_ray_retries_a_worker_that_dies_mid_task(ray_local, tmp_path):
    assert RAY_RETRIES >= 1
    marker = str(tmp_path / "died")
    out = batch_map(_dies_once, [(marker, k) for k in range(4)], executor="ray")
    assert os.path.exists(marker)  # the worker did die, once
    assert out == [Outcome(0), Outcome(10), Outcome(20), Outcome(30)]


def _started(shared, k):
    import time

    started = time.monotonic()
    time.sleep(0.3)  # each worker takes its next task only after this one
    return started, k


def test_the_costliest_tasks_are_handed_out_first_and_the_outcomes_keep_their_order():
    # two workers take the tasks in the order they are handed out
    out = batch_map(_started, [(k,) for k in range(6)], jobs=2,
                    costs=[1.0, 5.0, 2.0, 6.0, 3.0, 4.0])
    assert [o.value[1] for o in out] == list(range(6))  # in the order of the tasks
    starts = sorted((o.value[0], o.value[1]) for o in out)
    first_two = {k for _, k in starts[:2]}
    assert first_two == {3, 1}  # costs 6 and 5 went first
    with pytest.raises(BadParameter, match="costs"):
        batch_map(_started, [(1,), (2,)], jobs=2, costs=[1.0])


@pytest.mark.parametrize("jobs", [1, 2])
def test_finished_is_told_each_tasks_index_and_outcome(jobs):
    seen = {}
    out = batch_map(_judged, [(k,) for k in range(5)], jobs=jobs,
                    finished=lambda k, o: seen.__setitem__(k, o))
    assert seen == dict(enumerate(out))
    assert [o.kind for o in out] == ["ok", "bad", "error", "internal", "ok"]


class _HalfRunner:
    """A runner of one's own that runs every other task here, in reverse, then stops."""

    size = 1

    def __init__(self):
        self.given = []

    def run(self, call, tasks, finished):
        self.given = list(tasks)
        for j in reversed(range(0, len(tasks), 2)):
            finished(j, call(*tasks[j]))


def test_a_runner_of_ones_own_runs_the_guarded_tasks_costliest_first():
    runner = _HalfRunner()
    out = batch_map(_scaled, [(k,) for k in range(4)], shared={"factor": 2},
                    executor=runner, costs=[1, 4, 3, 2])
    assert [t[2] for t in runner.given] == [1, 2, 3, 0]  # (fn, shared, k), costliest first
    assert [o.value[0] if o.ok else o.kind for o in out] == ["stopped", 2, "stopped", 6]
    assert "stopped" in out[0].message

"""ifrecon.core.parallel.run_jobs: order, exceptions and progress, in processes and serially."""

import os
import signal
import time
from pathlib import Path

import pytest

from ifrecon.core.parallel import RemoteTraceback, run_jobs
from ifrecon.exceptions import BadParameter, WorkerLost


def _square_after(k, delay):
    time.sleep(delay)
    return k * k


def _pid(_k):
    return os.getpid()


def _fail_on(k, bad):
    if k == bad:
        raise ValueError(f"job {k} failed")
    return k


def _bad_parameter(k):
    raise BadParameter("horizon", k, "at least 1 sample")


def test_results_come_in_job_order_with_two_workers_although_they_finish_out_of_order():
    jobs = [(0, 0.4), (1, 0.0), (2, 0.2), (3, 0.0)]
    assert run_jobs(_square_after, jobs, workers=2) == [0, 1, 4, 9]


def test_two_workers_run_the_jobs_in_other_processes():
    pids = run_jobs(_pid, [(k,) for k in range(4)], workers=2)
    assert os.getpid() not in pids


def test_one_worker_runs_serially_in_this_process():
    assert run_jobs(_pid, [(k,) for k in range(3)], workers=1) == [os.getpid()] * 3


def test_a_single_job_runs_here_whatever_the_workers():
    assert run_jobs(_pid, [(0,)], workers=4) == [os.getpid()]


def test_serial_jobs_need_not_be_picklable():
    assert run_jobs(lambda a, b: a + b, [(1, 2), (3, 4)], workers=1) == [3, 7]


def test_no_jobs_give_no_results():
    assert run_jobs(_pid, [], workers=2) == []


@pytest.mark.parametrize("workers", [1, 2])
def test_a_jobs_exception_is_raised_here(workers):
    with pytest.raises(ValueError, match="job 2 failed"):
        run_jobs(_fail_on, [(k, 2) for k in range(4)], workers=workers)


def test_an_ifrecon_error_in_a_worker_arrives_with_its_data():
    with pytest.raises(BadParameter) as err:
        run_jobs(_bad_parameter, [(0,), (1,)], workers=2)
    assert err.value.name == "horizon" and err.value.value in (0, 1)
    assert "expected at least 1 sample" in str(err.value)


@pytest.mark.parametrize("workers", [1, 2])
def test_progress_is_called_with_one_once_per_job(workers):
    calls = []
    run_jobs(_square_after, [(k, 0.0) for k in range(5)], workers=workers,
             progress=calls.append)
    assert calls == [1] * 5


def test_progress_stops_at_the_failing_job_serially():
    calls = []
    with pytest.raises(ValueError):
        run_jobs(_fail_on, [(k, 1) for k in range(4)], workers=1, progress=calls.append)
    assert calls == [1]


def _killed_on(k, bad):
    if k == bad:
        os.kill(os.getpid(), signal.SIGKILL)  # as the out-of-memory killer does
    time.sleep(0.05)
    return k


def _stuck_or_failing(k, folder):
    if k == 0:  # a worker SIGTERM cannot end (as one deadlocked before its handlers reset)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        (folder / "started").write_text(str(os.getpid()))
        time.sleep(30)
        (folder / "finished").write_text("the stuck worker was waited for")
        return k
    while not (folder / "started").exists():
        time.sleep(0.01)
    raise ValueError(f"job {k} failed")


def test_a_worker_killed_mid_job_is_an_error_naming_the_job_not_a_hang():
    with pytest.raises(WorkerLost) as err:
        run_jobs(_killed_on, [(k, 3) for k in range(6)], workers=2)
    assert err.value.job == 3 and err.value.exitcode == -signal.SIGKILL
    assert "signal 9" in str(err.value) and "job 3" in str(err.value)


def test_a_worker_that_ignores_sigterm_is_killed_when_another_job_fails(tmp_path):
    with pytest.raises(ValueError, match="job 1 failed"):
        run_jobs(_stuck_or_failing, [(0, tmp_path), (1, tmp_path)], workers=2)
    pid = int((tmp_path / "started").read_text())
    assert not Path(f"/proc/{pid}").exists()  # gone, and reaped
    assert not (tmp_path / "finished").exists()


def test_a_workers_exception_carries_the_workers_traceback_as_its_cause():
    with pytest.raises(ValueError) as err:
        run_jobs(_fail_on, [(k, 1) for k in range(3)], workers=2)
    assert isinstance(err.value.__cause__, RemoteTraceback)
    assert "_fail_on" in str(err.value.__cause__) and "job 1 failed" in str(err.value.__cause__)


def test_with_lost_a_killed_workers_job_gets_its_answer_and_the_rest_run_in_a_new_worker():
    out = run_jobs(_killed_on, [(k, 3) for k in range(8)], workers=2,
                   lost=lambda k, err: ("lost", k, err.exitcode))
    assert out == [0, 1, 2, ("lost", 3, -signal.SIGKILL), 4, 5, 6, 7]

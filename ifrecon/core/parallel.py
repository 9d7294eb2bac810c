"""Running independent jobs in worker processes, stoppable at any moment.

A ``multiprocessing`` pool rather than ``concurrent.futures``: on SIGTERM or Ctrl-C the
caller's exception unwinds here, the pool is terminated (its workers get SIGTERM) and the
command ends at once — ``ProcessPoolExecutor`` would wait for every submitted job first.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

R = TypeVar("R")


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity; at least 1)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not Linux
        return max(1, os.cpu_count() or 1)


def _init_worker(initializer: Callable[..., None] | None, initargs: tuple[Any, ...]) -> None:
    # A worker ends on SIGTERM (the default) and leaves Ctrl-C to the parent, which stops it.
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if initializer is not None:
        initializer(*initargs)


def _call(task: tuple[int, Callable[..., Any], tuple[Any, ...]]) -> tuple[int, Any]:
    k, fn, args = task
    return k, fn(*args)


def run_jobs(fn: Callable[..., R], jobs: Sequence[tuple[Any, ...]], workers: int,
             progress: Callable[[int], None] | None = None,
             initializer: Callable[..., None] | None = None,
             initargs: tuple[Any, ...] = (),
             each: Callable[[int, R], None] | None = None) -> list[R]:
    """``[fn(*job) for job in jobs]``, in ``workers`` processes (serially for 1).

    Args:
        fn: A module-level function (it is pickled to the workers).
        jobs: Argument tuples.
        workers: Processes, at least 1.
        progress: Called with 1 as each job finishes (in any order).
        initializer: Called once in each worker process before its first job (not when the
            jobs run in this process).
        initargs: ``initializer``'s arguments; with the fork start method they are
            inherited, not pickled.
        each: Called with a job's index and result as it finishes (in any order).

    Returns:
        The results in the order of ``jobs``. A job's exception is raised here.
    """
    if workers <= 1 or len(jobs) <= 1:
        out = []
        for k, job in enumerate(jobs):
            out.append(fn(*job))
            if each is not None:
                each(k, out[-1])
            if progress is not None:
                progress(1)
        return out
    import multiprocessing  # here: `import ifrecon` need not load it

    results: dict[int, R] = {}
    pool = multiprocessing.get_context().Pool(min(workers, len(jobs)), _init_worker,
                                                (initializer, initargs))
    try:
        tasks = [(k, fn, tuple(job)) for k, job in enumerate(jobs)]
        for k, result in pool.imap_unordered(_call, tasks):
            results[k] = result
            if each is not None:
                each(k, result)
            if progress is not None:
                progress(1)
        pool.close()
    except BaseException:
        pool.terminate()
        raise
    finally:
        pool.join()
    return [results[k] for k in range(len(jobs))]

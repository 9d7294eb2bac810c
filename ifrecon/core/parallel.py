"""Running independent jobs in worker processes, stoppable at any moment.

Each worker is a process of its own on a pipe of its own, which this module starts, feeds
one job at a time and stops. Neither ``multiprocessing.Pool`` nor ``ProcessPoolExecutor``:

* on SIGTERM or Ctrl-C the caller's exception unwinds here and the command must end at once;
  ``ProcessPoolExecutor`` waits for every running job first, and has no public way to stop
  its processes before Python 3.14;
* ``Pool.terminate()`` can hang for ever (CPython issues #78178, #96995 and #73945, open):
  it takes the lock of the task queue, which an idle worker holds while it waits for a task,
  and it joins workers that a SIGTERM does not end — a worker forked from a process with
  threads can deadlock before it has reset the parent's signal handlers. It hung once in
  this project's test suite, for 20 minutes, on a loaded machine;
* a pool worker killed from outside (the out-of-memory killer) loses its job, and the pool
  waits for its answer for ever.

Here no lock is shared between processes: a worker that fails to end on SIGTERM within
:data:`GRACE` seconds is killed, and one that dies mid-job raises
:class:`~ifrecon.exceptions.WorkerLost` naming the job.
"""

from __future__ import annotations

import os
import signal
import traceback
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

from ifrecon.exceptions import WorkerLost

R = TypeVar("R")

GRACE = 2.0
"""Seconds a worker has to end after SIGTERM before it is killed (SIGKILL)."""


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity; at least 1)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not Linux
        return max(1, os.cpu_count() or 1)


class RemoteTraceback(Exception):
    """Where in a worker process a job's exception was raised: its traceback, as text.

    The ``__cause__`` of an exception :func:`run_jobs` raises from a worker (tracebacks do
    not cross processes; their text does).
    """

    def __str__(self) -> str:
        """The traceback's text."""
        return f"\n\n(in the worker process)\n{self.args[0]}"


def _serve(conn: Any, fn: Callable[..., Any], initializer: Callable[..., None] | None,
           initargs: tuple[Any, ...]) -> None:
    """A worker's loop: answer ``(k, args)`` with ``(k, ok, value, trace)`` until told to end."""
    # A worker ends on SIGTERM (the default) and leaves Ctrl-C to the parent, which stops it.
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if initializer is not None:
        initializer(*initargs)
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):  # the parent went away
            return
        if task is None:
            return
        k, args = task
        try:
            answer: tuple[int, bool, Any, str] = (k, True, fn(*args), "")
        except Exception as err:  # raised in the parent, with where it happened here
            answer = (k, False, err, traceback.format_exc())
        try:
            conn.send(answer)
        except Exception as err:  # an answer that cannot be pickled: say so instead
            conn.send((k, False, TypeError(f"job {k}'s result or error cannot be sent from "
                                           f"its worker process: {err}"), ""))


def run_jobs(fn: Callable[..., R], jobs: Sequence[tuple[Any, ...]], workers: int,
             progress: Callable[[int], None] | None = None,
             initializer: Callable[..., None] | None = None,
             initargs: tuple[Any, ...] = (),
             each: Callable[[int, R], None] | None = None,
             lost: Callable[[int, WorkerLost], R] | None = None) -> list[R]:
    """``[fn(*job) for job in jobs]``, in ``workers`` processes (serially for 1).

    Args:
        fn: A module-level function (pickled to the workers where processes are spawned).
        jobs: Argument tuples.
        workers: Processes, at least 1.
        progress: Called with 1 as each job finishes (in any order).
        initializer: Called once in each worker process before its first job (not when the
            jobs run in this process).
        initargs: ``initializer``'s arguments; with the fork start method they are
            inherited, not pickled.
        each: Called with a job's index and result as it finishes (in any order).
        lost: When given, a job whose worker process ended before answering (killed from
            outside, out of memory) has ``lost(k, error)`` as its result, and a new worker
            takes the next jobs; without it, :class:`~ifrecon.exceptions.WorkerLost` is
            raised.

    Returns:
        The results in the order of ``jobs``. A job's exception is raised here (its
        worker's traceback as its cause), after every worker has been stopped.

    Raises:
        WorkerLost: A worker process ended before answering its job (and no ``lost``).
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
    from multiprocessing.connection import wait

    ctx = multiprocessing.get_context()
    results: dict[int, R] = {}
    todo = iter(enumerate(jobs))
    procs: list[Any] = []
    running: dict[Any, tuple[Any, int]] = {}  # pipe → (process, job)

    def feed(conn: Any, proc: Any) -> None:
        """Give the worker on ``conn`` the next job, or tell it to end."""
        nxt = next(todo, None)
        if nxt is None:
            conn.send(None)
            return
        conn.send((nxt[0], tuple(nxt[1])))
        running[conn] = (proc, nxt[0])

    def start() -> None:
        """A new worker, fed its first job."""
        mine, theirs = ctx.Pipe()
        proc = ctx.Process(target=_serve, args=(theirs, fn, initializer, initargs),
                           daemon=True)
        proc.start()
        theirs.close()
        procs.append(proc)
        feed(mine, proc)

    try:
        for _ in range(min(workers, len(jobs))):
            start()
        while running:
            sentinels = {proc.sentinel: conn for conn, (proc, _) in running.items()}
            for ready in wait(list(running) + list(sentinels)):
                conn = sentinels.get(ready, ready)
                if conn not in running:
                    continue  # its answer and its end were both ready: answered already
                proc, k = running.pop(conn)
                try:
                    answer = conn.recv() if conn.poll() else None
                except (EOFError, OSError):
                    answer = None
                if answer is None:
                    proc.join(GRACE)
                    err = WorkerLost(k, proc.exitcode)
                    if lost is None:
                        raise err
                    value = lost(k, err)
                    conn.close()
                else:
                    _, ok, value, trace = answer
                    if not ok:
                        if trace:
                            raise value from RemoteTraceback(trace)
                        raise value
                results[k] = value
                if each is not None:
                    each(k, value)
                if progress is not None:
                    progress(1)
                if answer is None:
                    if len(results) + len(running) < len(jobs):
                        start()  # in the lost one's place, for the jobs left
                else:
                    feed(conn, proc)
    finally:
        _stop(procs)
    return [results[k] for k in range(len(jobs))]


def _stop(procs: list[Any]) -> None:
    """End every worker: those still running get SIGTERM, then SIGKILL after :data:`GRACE`."""
    for proc in procs:
        if proc.exitcode is None:
            proc.terminate()
    for proc in procs:
        proc.join(GRACE)
        if proc.exitcode is None:
            proc.kill()
            proc.join()

"""A batch of independent tasks on every core of this machine, or on a Ray cluster.

Public as ``ifrecon.batch``: ``ifrecon.batch.map(fn, tasks, jobs=..., executor=...)``.

:func:`map` runs ``fn(shared, *task)`` for every task and returns one :class:`Outcome` a task,
in the order of the tasks, whatever order they finish in. A task that raises does not stop the
batch: its outcome carries the message (bad input, an :class:`~ifrecon.exceptions.IfreconError`
about the task, kept apart from an internal error). The command line's ``--jobs`` and
``--executor`` and :func:`ifrecon.learn.dataset.prepare_dataset` run through it.

Executors:

* ``"processes"`` — a :mod:`multiprocessing` pool of ``jobs`` worker processes on this machine
  (:func:`ifrecon.core.parallel.run_jobs`); ``shared`` (a robot model, a scene) reaches each
  worker once, inherited at the fork, and every task of that worker uses it. ``jobs=1`` runs
  the tasks in this process, one after the other.
* ``"ray"`` — Ray tasks (the ``cluster`` extra): on a running cluster with ``address``
  (``"auto"``, or ``"ray://HOST:10001"``), else on a local Ray instance of ``jobs`` CPUs that
  lives as long as the call. Scheduling, placement and retries are Ray's: each task is a
  ``@ray.remote(num_cpus=1, max_retries=RAY_RETRIES)`` task, so a worker process that dies
  (killed, out of memory, a node lost) is retried by Ray up to ``RAY_RETRIES`` times, and an
  exception raised by ``fn`` is not retried (it is the task's outcome, as with processes).
  ``shared`` goes into Ray's object store once (``ray.put``); each Ray worker process
  deserialises it once and keeps it for every later task of the batch (Ray reuses its worker
  processes: ``max_calls`` is left at 0, unlimited), so a robot model is built once per
  worker, not per task. ``fn`` is sent by reference: every worker node must have the same
  ifrecon installed (README, "Datasets on a Ray cluster").

* a :class:`Runner` — an executor of the caller's own that decides where and when each task
  runs: :func:`map` still guards each task, orders them by cost and keeps the outcomes in task
  order. The service's jobs run this way in its warm worker pool, with its time limit and its
  cancelling (:mod:`ifrecon.service.jobs`). A runner that stops early (a cancelled job) leaves
  the tasks it did not run with the outcome kind ``"stopped"``.

Results come back through the executor, so ``fn`` should return what is small (a summary) and
write what is large (a lifted demonstration) itself, atomically, to a path every worker sees.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal, Protocol

from ifrecon.core.parallel import run_jobs, usable_cores
from ifrecon.exceptions import BadInput, BadParameter, IfreconError, MissingDependency, WorkerLost

Executor = Literal["processes", "ray"]
EXECUTORS: tuple[str, ...] = ("processes", "ray")
"""The executors :func:`map` knows, in the order ``--executor`` lists them."""

RAY_RETRIES = 3
"""Times Ray runs a task again when its worker process dies (Ray's ``max_retries``)."""


@dataclass(frozen=True)
class Outcome:
    """What one task of a batch gave.

    Attributes:
        value: ``fn``'s return value, or None when it failed.
        kind: ``"ok"``; ``"bad"`` for bad input (a :class:`~ifrecon.exceptions.BadInput`);
            ``"error"`` for another :class:`~ifrecon.exceptions.IfreconError` (a missing
            dependency, a failed output); ``"internal"`` for anything else (a bug, or a
            worker that died more often than the retries allow); ``"stopped"`` for a task
            a :class:`Runner` did not run (its batch was stopped).
        message: What went wrong ("" when ok).
    """

    value: Any = None
    kind: str = "ok"
    message: str = ""

    @property
    def ok(self) -> bool:
        """True when the task returned."""
        return self.kind == "ok"


class Runner(Protocol):
    """An executor of the caller's own for :func:`map` (the service's warm worker pool).

    Attributes:
        size: How many tasks it runs at once (where :func:`map` would start that many
            processes).
    """

    size: int

    def run(self, call: Callable[..., Outcome], tasks: Sequence[tuple[Any, ...]],
            finished: Callable[[int, Outcome], None]) -> None:
        """``call(*task)`` for every task, ``finished(k, outcome)`` as task ``k`` ends.

        ``call`` never raises (it is :func:`map`'s guard: a failure is its outcome); what
        goes wrong around it (a worker killed, a time limit) the runner gives as an outcome
        of kind ``"error"``. It may return before every task has run (stopped).
        """


def _guarded(fn: Callable[..., Any], shared: Any, *args: Any) -> Outcome:
    """``fn(shared, *args)`` as an outcome: its value, or what it raised, by kind."""
    try:
        return Outcome(fn(shared, *args))
    except BadInput as err:
        return Outcome(None, "bad", str(err))
    except IfreconError as err:
        return Outcome(None, "error", str(err))
    except Exception as err:
        return Outcome(None, "internal", f"{type(err).__name__}: {err}")


_SHARED: dict[str, Any] = {}
"""In a worker process: the ``shared`` objects it has fetched, by object id (Ray), or the one
its pool gave it (key "")."""


def _set_shared(shared: Any) -> None:
    _SHARED[""] = shared


def _pool_task(fn: Callable[..., Any], *args: Any) -> Outcome:
    return _guarded(fn, _SHARED.get(""), *args)


def _lost(_k: int, err: WorkerLost) -> Outcome:
    """A task whose worker process died: failed (the batch goes on in a new worker)."""
    return Outcome(None, "internal", f"its worker process ended ({err.how}) before it "
                   "finished (killed from outside, or out of memory?)")


def map(fn: Callable[..., Any], tasks: Sequence[tuple[Any, ...]], *,
        shared: Any = None, jobs: int | None = None, executor: str | Runner = "processes",
        address: str | None = None, progress: Callable[[int], None] | None = None,
        costs: Sequence[float] | None = None,
        finished: Callable[[int, Outcome], None] | None = None) -> list[Outcome]:
    """``fn(shared, *task)`` for every task, in parallel (module docstring).

    Args:
        fn: A module-level function (it is pickled by reference to the workers).
        tasks: Argument tuples, one a task.
        shared: What every task needs and each worker gets once (robot, scene), or None.
        jobs: Worker processes (processes), or the local Ray instance's CPUs; default every
            usable core. Ignored on a running Ray cluster (``address``): the cluster's CPUs;
            and by a :class:`Runner`, which has its own size.
        executor: ``"processes"``, ``"ray"`` or a :class:`Runner`.
        address: A running Ray cluster's address (``"auto"``, ``"HOST:6379"``,
            ``"ray://HOST:10001"``); None starts a local instance for the call.
        progress: Called with 1 as each task finishes (in any order).
        costs: Each task's expected cost (any unit: its input's size, say). The tasks are
            then handed out the costliest first, so that no long task starts last and holds
            up the batch alone (longest-processing-time-first scheduling); the outcomes keep
            the order of ``tasks``.
        finished: Called with a task's index in ``tasks`` and its outcome as it finishes
            (in any order; a progress bar counting failures, a job recording each file).

    Returns:
        One outcome a task, in the order of ``tasks``.

    Raises:
        BadParameter: an unknown executor, ``jobs`` below 1, ``address`` without Ray.
        MissingDependency: ``executor="ray"`` without Ray installed.
    """
    runner = None if isinstance(executor, str) else executor
    if runner is None and executor not in EXECUTORS:
        raise BadParameter("executor", executor, " or ".join(EXECUTORS))
    if jobs is not None and jobs < 1:
        raise BadParameter("jobs", jobs, "at least 1")
    if address is not None and executor != "ray":
        raise BadParameter("address", address, "no address: it is a Ray cluster's (executor "
                           "'ray')")
    out: list[Outcome | None] = [None] * len(tasks)
    order = list(range(len(tasks)))

    def record(j: int, outcome: Outcome) -> None:
        """Task ``order[j]`` is done: kept in its place, and said."""
        out[order[j]] = outcome
        if finished is not None:
            finished(order[j], outcome)
        if progress is not None:
            progress(1)

    workers = jobs or usable_cores()
    if runner is None and executor != "ray" and (workers <= 1 or len(tasks) <= 1):
        for k, task in enumerate(tasks):
            record(k, _guarded(fn, shared, *task))
        return [o for o in out if o is not None]
    if costs is not None:
        if len(costs) != len(tasks):
            raise BadParameter("costs", len(costs), f"one a task ({len(tasks)})")
        order.sort(key=lambda k: -costs[k])
    ordered = [tasks[k] for k in order]
    if runner is not None:
        runner.run(_guarded, [(fn, shared, *t) for t in ordered], record)
    elif executor == "ray":
        _ray_map(fn, ordered, shared, workers, address, record)
    else:
        run_jobs(_pool_task, [(fn, *t) for t in ordered], workers,
                 initializer=_set_shared, initargs=(shared,), each=record, lost=_lost)
    return [Outcome(None, "stopped", "not run: the batch was stopped") if o is None else o
            for o in out]


def _ray_task(fn: Callable[..., Any], box: list[Any], *args: Any) -> Outcome:
    """One task in a Ray worker.

    ``box`` holds the shared object's reference in a list, so that Ray passes the reference
    itself and this worker fetches the object once and keeps it for the batch's later tasks.
    """
    import ray

    ref = box[0]
    if ref is None:
        return _guarded(fn, None, *args)
    key = ref.hex()
    if key not in _SHARED:
        _SHARED.clear()  # another batch's object: not kept past its batch
        _SHARED[key] = ray.get(ref)
    return _guarded(fn, _SHARED[key], *args)


def _ray_map(fn: Callable[..., Any], tasks: Sequence[tuple[Any, ...]], shared: Any,
             workers: int, address: str | None,
             record: Callable[[int, Outcome], None]) -> None:
    """The tasks as Ray tasks; ``record(k, outcome)`` as task ``k`` ends."""
    try:
        import ray
    except ImportError as err:
        raise MissingDependency("--executor ray", "cluster") from err
    started = not ray.is_initialized()
    if started:
        options: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False,
                                   "logging_level": "ERROR", "configure_logging": True}
        if address is None:
            ray.init(num_cpus=workers, **options)
        else:
            try:
                ray.init(address=address, **options)
            except (ConnectionError, RuntimeError, ValueError) as err:
                raise BadParameter("ray address", address, f"a running Ray cluster ({err})"
                                   ) from None
    try:
        remote = ray.remote(num_cpus=1, max_retries=RAY_RETRIES)(_ray_task)
        box = [None if shared is None else ray.put(shared)]
        refs = [remote.remote(fn, box, *task) for task in tasks]
        at = {ref: k for k, ref in enumerate(refs)}
        pending = list(refs)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                try:
                    outcome = ray.get(ref)
                except ray.exceptions.RayError as err:  # died more often than retried
                    first = str(err).strip().splitlines()[0] if str(err).strip() else ""
                    outcome = Outcome(None, "internal", f"{type(err).__name__}: {first}")
                record(at[ref], outcome)
    finally:
        if started:
            ray.shutdown()


__all__ = ["EXECUTORS", "RAY_RETRIES", "Executor", "Outcome", "Runner", "map"]

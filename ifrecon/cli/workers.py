"""A batch's files in worker processes or Ray tasks, with what a serial run gives.

Each file's work runs as one task of :func:`ifrecon.core.batch.map` (``--jobs``,
``--executor``, ``--ray-address``); the parent replays the outcomes in input order through
:meth:`Batch.each`, so that failures are collected, printed and counted exactly as in a serial
run. A worker writes its own outputs (into the command's staging folder, which on a cluster
must be on a filesystem every node mounts at the same path): nothing large travels back.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from ifrecon.cli.batch import Batch
from ifrecon.cli.common import batch_bar, episode_jobs
from ifrecon.core.batch import map as batch_map
from ifrecon.exceptions import BadInput, IfreconError


class WorkerError(IfreconError):
    """What a worker raised, other than bad input (an internal error)."""


_BUILT: dict[Any, Any] = {}
"""In a worker that was given nothing to share (Ray): what it built, by what it was built of."""


def built(key: Any, build: Callable[[], Any]) -> Any:
    """``build()`` once per worker process and ``key`` (a robot model and scene of options)."""
    if key not in _BUILT:
        _BUILT.clear()
        _BUILT[key] = build()
    return _BUILT[key]


def _size(path: Path) -> float:
    """A file's size [bytes] (0 when it cannot be read: it fails in its worker anyway)."""
    try:
        return float(path.stat().st_size)
    except OSError:
        return 0.0


def run_in_workers(batch: Batch, files: Sequence[Path], fn: Callable[..., Any],
                   tasks: Sequence[tuple[Any, ...]], jobs: int,
                   done: Callable[[Path, Any], None], *, shared: Any = None,
                   executor: str = "processes", address: str | None = None,
                   costs: Sequence[float] | None = None) -> None:
    """``fn(shared, *task)`` for each file's task, in ``jobs`` processes or Ray tasks.

    ``shared`` (the parent's robot and scene) reaches each worker process once; Ray tasks get
    None instead and build their own, once per worker (:func:`built`). ``done(path, result)``
    runs in input order for those that succeed; failures are recorded by ``batch``. ``fn`` is
    a module-level function (it is pickled to the workers). The largest files are handed out
    first (:func:`~ifrecon.core.batch.map`'s ``costs``; given ``costs`` instead, the costliest
    task: an episode's samples), so that the batch ends together.
    """
    with batch_bar(len(files), batch.label, batch.unit) as tick:
        outcomes = batch_map(fn, tasks, shared=shared if executor == "processes" else None,
                             jobs=jobs, executor=executor, address=address,
                             costs=[_size(f) for f in files] if costs is None else costs,
                             finished=lambda k, outcome: tick(not outcome.ok))
    for path, outcome in zip(files, outcomes, strict=True):
        with batch.each(path):
            if outcome.kind == "bad":
                raise BadInput(outcome.message)
            if not outcome.ok:
                raise WorkerError(outcome.message)
            done(path, outcome.value)


def run_episodes(batch: Batch, episodes: Sequence[Any], fn: Callable[..., Any],
                 tasks: Sequence[tuple[Any, ...]], args: Any,
                 done: Callable[[Path, Any], None], *, shared: Any = None) -> None:
    """``fn(shared, *task)`` for the episodes of one recording (a bag, a LeRobot dataset).

    Each episode is one task, named by its source (``bag.mcap#episode3``) in ``batch``
    (added to ``batch.files``) and handed to a worker on its own (``tasks``: one an episode,
    carrying it): a worker holds one episode's work at a time. ``--jobs``, ``--executor``
    and ``--ray-address`` of ``args`` choose the workers (:func:`~ifrecon.cli.common.
    episode_jobs`); with one job the episodes run here, in order, through the same function.
    """
    names = [Path(str(d.source)) for d in episodes]
    batch.files.extend(names)
    run_in_workers(batch, names, fn, tasks, episode_jobs(args, episodes), done,
                   shared=shared if args.executor == "processes" else None,
                   executor=args.executor, address=args.ray_address,
                   costs=[float(len(d)) for d in episodes])


__all__ = ["WorkerError", "built", "run_episodes", "run_in_workers"]

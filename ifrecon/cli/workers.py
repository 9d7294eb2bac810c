"""A batch's files in worker processes, with what a serial run gives (``--jobs``).

Each file's work runs in a worker (:func:`ifrecon.core.parallel.run_jobs`); a worker reports
``("ok", result)``, ``("bad", message)`` for bad input or ``("internal", message)``, and the
parent replays them in input order through :meth:`Batch.each`, so that failures are
collected, printed and counted exactly as in a serial run. A worker writes its own outputs
(into the command's staging folder): nothing large travels back.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from ifrecon.cli.batch import Batch
from ifrecon.cli.common import progress_bar
from ifrecon.core.parallel import run_jobs
from ifrecon.exceptions import BadInput, IfreconError

STATE: dict[str, Any] = {}
"""What a worker process works with (the robot, the scene): the parent's, inherited when the
worker is forked, else built once per worker by the task."""


class WorkerError(IfreconError):
    """What a worker process raised, other than bad input (an internal error)."""


def _guarded(fn: Callable[..., Any], *args: Any) -> tuple[str, Any]:
    try:
        return "ok", fn(*args)
    except BadInput as err:
        return "bad", str(err)
    except Exception as err:
        return "internal", f"{type(err).__name__}: {err}"


def run_in_workers(batch: Batch, files: Sequence[Path], fn: Callable[..., Any],
                   tasks: Sequence[tuple[Any, ...]], jobs: int,
                   done: Callable[[Path, Any], None]) -> None:
    """``fn(*task)`` for each file's task, in ``jobs`` processes.

    ``done(path, result)`` runs in input order for those that succeed; failures are recorded
    by ``batch``. ``fn`` is a module-level function (it is pickled to the workers).
    """
    with progress_bar(len(files), batch.label, "file") as step:
        results = run_jobs(_guarded, [(fn, *t) for t in tasks], jobs, step)
    for path, (kind, value) in zip(files, results, strict=True):
        with batch.each(path):
            if kind == "bad":
                raise BadInput(value)
            if kind == "internal":
                raise WorkerError(value)
            done(path, value)


__all__ = ["STATE", "WorkerError", "run_in_workers"]

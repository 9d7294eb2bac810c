"""Jobs: every demonstration file of a folder under the server's data folder, in the pool.

A job is kept in SQLite (``DATA/jobs.sqlite3``, the standard library's ``sqlite3``) as it
goes: its status (``queued``, ``running``, ``done``, ``failed``, ``cancelled``,
``interrupted``), its progress (files done, failed, total) and each file's result. A server
that stops while a job runs finds it ``running`` when it starts again and marks it
``interrupted``: no job is lost silently (the files it finished keep their results).

A reconstruct job writes its lifted files under ``DATA/jobs/<id>/`` (each atomically, by
:func:`ifrecon.io.save`, never over a file there), and an export job its dataset there, as
``ifrecon export`` writes it: a folder only the server creates, so the user's own files are
never written. A job of bags or LeRobot datasets (a topic or feature map) has one entry an
episode; a reconstruct job of several writes a folder a recording (``NAME/episode_000.csv``).
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import contextlib
import functools
import json
import sqlite3
import threading
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from ifrecon.core.batch import Outcome
from ifrecon.core.batch import map as batch_map
from ifrecon.exceptions import BadInput
from ifrecon.service import work
from ifrecon.service.pool import TimedOut, WorkerDied, WorkerPool

STATUSES = ("queued", "running", "done", "failed", "cancelled", "interrupted")
FINISHED = ("done", "failed", "cancelled", "interrupted")
INTERRUPTED = "the server stopped while the job was queued or running; submit it again"
CANCELLED = "cancelled by DELETE /v1/jobs/{id}"

_SCHEMA = """
CREATE TABLE IF NOT EXISTS jobs (
    id TEXT PRIMARY KEY, kind TEXT NOT NULL, path TEXT NOT NULL, options TEXT NOT NULL,
    status TEXT NOT NULL, total INTEGER NOT NULL, done INTEGER NOT NULL,
    failed INTEGER NOT NULL, message TEXT, created REAL NOT NULL, updated REAL NOT NULL);
CREATE TABLE IF NOT EXISTS results (
    job TEXT NOT NULL, file TEXT NOT NULL, status TEXT NOT NULL, result TEXT,
    output TEXT, error TEXT, PRIMARY KEY (job, file));
"""


class JobNotFound(BadInput):
    """No job of that id."""

    def __init__(self, job: str) -> None:
        self.job = job
        super().__init__(f"no job {job[:80]!r}")


class ResultNotFound(JobNotFound):
    """No result of that id."""

    def __init__(self, result: str) -> None:
        BadInput.__init__(self, f"no result {result[:80]!r}; a result's id is JOB-K, as "
                          "GET /v1/jobs/{id}/results lists them")
        self.job = result


class JobStore:
    """The jobs' state in ``folder/jobs.sqlite3``; jobs left running are marked interrupted.

    Args:
        folder: The server's data folder (``--data-dir``).
    """

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.db = sqlite3.connect(folder / "jobs.sqlite3", isolation_level=None)
        self.db.row_factory = sqlite3.Row
        self.db.executescript(_SCHEMA)
        left = [r[0] for r in self.db.execute(
            "SELECT id FROM jobs WHERE status IN ('queued', 'running')")]
        for job in left:  # the server ended without saying so (killed, a power cut)
            self.stop(job, "interrupted", INTERRUPTED)

    @contextlib.contextmanager
    def _transaction(self) -> Iterator[None]:
        """Statements that land together or not at all (the connection autocommits else)."""
        if self.db.in_transaction:  # nested: the outer one commits
            yield
            return
        self.db.execute("BEGIN")
        try:
            yield
        except BaseException:
            self.db.execute("ROLLBACK")
            raise
        self.db.execute("COMMIT")

    def create(self, kind: str, path: str, options: dict[str, Any], files: list[str]) -> str:
        """A new queued job over ``files`` (names relative to the data folder): its id."""
        job = uuid.uuid4().hex
        now = time.time()
        with self._transaction():
            self.db.execute("INSERT INTO jobs VALUES (?, ?, ?, ?, 'queued', ?, 0, 0, NULL, ?, ?)",
                            (job, kind, path, json.dumps(options), len(files), now, now))
            self.db.executemany("INSERT INTO results VALUES (?, ?, 'queued', NULL, NULL, NULL)",
                                [(job, f) for f in files])
        return job

    def get(self, job: str) -> dict[str, Any]:
        """Status and progress of ``job``."""
        row = self.db.execute("SELECT * FROM jobs WHERE id = ?", (job,)).fetchone()
        if row is None:
            raise JobNotFound(job)
        return self._state(row)

    def all(self) -> list[dict[str, Any]]:
        """Every job's status and progress, the newest first."""
        rows = self.db.execute("SELECT * FROM jobs ORDER BY created DESC, id")
        return [self._state(row) for row in rows]

    @staticmethod
    def _state(row: sqlite3.Row) -> dict[str, Any]:
        return {"id": row["id"], "kind": row["kind"], "path": row["path"],
                "options": json.loads(row["options"]), "status": row["status"],
                "progress": {"done": row["done"], "failed": row["failed"],
                             "total": row["total"]},
                "message": row["message"], "created": row["created"],
                "updated": row["updated"]}

    def results(self, job: str) -> list[dict[str, Any]]:
        """Each file's status and result (the report; for reconstruct its output file)."""
        self.get(job)
        rows = self.db.execute("SELECT * FROM results WHERE job = ? ORDER BY file", (job,))
        return [{"id": f"{job}-{k}", "file": r["file"], "status": r["status"],
                 "result": None if r["result"] is None else json.loads(r["result"]),
                 "output": r["output"], "error": r["error"]} for k, r in enumerate(rows)]

    def result(self, result: str) -> tuple[dict[str, Any], dict[str, Any]]:
        """The job and the entry of a result's id (``JOB-K``, as :meth:`results` gives)."""
        job, _, k = result.rpartition("-")
        entries = self.results(job) if job and k.isdigit() else []
        if not k.isdigit() or int(k) >= len(entries):
            raise ResultNotFound(result)
        return self.get(job), entries[int(k)]

    def status(self, job: str, status: str, message: str | None = None) -> None:
        """Set ``job``'s status."""
        self.db.execute("UPDATE jobs SET status = ?, message = ?, updated = ? WHERE id = ?",
                        (status, message, time.time(), job))

    def stop(self, job: str, status: str, message: str) -> None:
        """End ``job`` as ``status`` (cancelled, interrupted); its unfinished files likewise."""
        with self._transaction():
            self.status(job, status, message)
            self.db.execute("UPDATE results SET status = ? WHERE job = ? AND status = 'queued'",
                            (status, job))

    def finished(self, job: str, file: str, result: dict[str, Any] | None,
                 output: str | None, error: str | None) -> None:
        """One file's result (or its error), and the job's progress."""
        state = "failed" if error is not None else "done"
        with self._transaction():
            self.db.execute("UPDATE results SET status = ?, result = ?, output = ?, error = ? "
                            "WHERE job = ? AND file = ?",
                            (state, None if result is None else json.dumps(result), output,
                             error, job, file))
            self.db.execute(f"UPDATE jobs SET {state} = {state} + 1, updated = ? WHERE id = ?",
                            (time.time(), job))

    def exported(self, job: str, output: str) -> None:
        """An export job's dataset, written at ``output``: every done file's output."""
        self.db.execute("UPDATE results SET output = ? WHERE job = ? AND status = 'done'",
                        (output, job))

    def close(self) -> None:
        """Close the database."""
        self.db.close()


class PoolRunner:
    """:func:`ifrecon.batch.map`'s :class:`~ifrecon.core.batch.Runner` over the service's pool.

    ``map`` runs in a thread beside the event loop; each task goes to the loop as a call of
    the warm pool (:meth:`WorkerPool.run`, with the time limit), at most ``size`` at once so
    that requests still find a free worker between a job's files. The outcomes reach
    ``finished`` in the loop's thread (where the job's database lives). :meth:`stop` (the job
    cancelled, the server stopping) cancels the calls in progress, whose workers are killed
    and replaced, and runs no more.

    Args:
        pool: The service's worker pool.
        loop: The event loop it runs in.
        time_limit: The longest one task may take [s] (None: no limit).
    """

    def __init__(self, pool: WorkerPool, loop: asyncio.AbstractEventLoop,
                 time_limit: float | None) -> None:
        self.pool, self.loop, self.time_limit = pool, loop, time_limit
        self.size = pool.size
        self._stopped = threading.Event()
        self._running: set[concurrent.futures.Future[Outcome]] = set()
        self._lock = threading.Lock()

    async def _call(self, call: Callable[..., Outcome], task: tuple[Any, ...]) -> Outcome:
        try:
            outcome: Outcome = await self.pool.run(call, *task, timeout=self.time_limit)
        except (TimedOut, WorkerDied) as err:
            return Outcome(None, "error", str(err))
        return outcome

    def run(self, call: Callable[..., Outcome], tasks: Sequence[tuple[Any, ...]],
            finished: Callable[[int, Outcome], None]) -> None:
        """Every task in the pool, ``size`` at once, until done or stopped."""
        free = threading.Semaphore(self.size)

        def ended(j: int, future: concurrent.futures.Future[Outcome]) -> None:
            free.release()
            with self._lock:
                self._running.discard(future)
            if not future.cancelled() and future.exception() is None:
                finished(j, future.result())

        for j, task in enumerate(tasks):
            while not free.acquire(timeout=0.1):
                if self._stopped.is_set():
                    break
            with self._lock:
                if self._stopped.is_set():
                    break
                future = asyncio.run_coroutine_threadsafe(self._call(call, task), self.loop)
                self._running.add(future)
            future.add_done_callback(functools.partial(ended, j))
        while True:
            with self._lock:
                left = list(self._running)
            if not left:
                return
            concurrent.futures.wait(left)

    def stop(self) -> None:
        """Run no more tasks, and cancel those running (their workers are replaced)."""
        with self._lock:
            self._stopped.set()
            running = list(self._running)
        for future in running:  # outside the lock: a cancelled future's callback takes it
            future.cancel()


EXPORT_NAMES = {"robomimic": "dataset.hdf5"}
"""An export job's output under its folder, by format (the others: a folder, ``dataset``)."""


async def run_job(store: JobStore, pool: WorkerPool, job: str, files: list[str],
                  options: dict[str, Any], time_limit: float | None,
                  episodes: Sequence[Any] | None = None, outputs: Sequence[str] | None = None
                  ) -> None:
    """Run ``job``'s files through :func:`ifrecon.batch.map` in ``pool``, and record them.

    The largest files go first. Cancelling the task (``DELETE /v1/jobs/{id}``) stops the
    files in progress (their workers are replaced) and leaves the rest unrun.

    Args:
        store: The jobs' database.
        pool: The service's worker pool.
        job: The job's id.
        files: Its inputs' names under the data folder (a recording's episodes:
            ``bag.mcap#episode3``, as their ``source`` is named).
        options: The job's options.
        time_limit: The longest one file may take [s] (None: no limit).
        episodes: A recording's episodes, one a file (each is sent to the worker that
            does it); None for files read by their workers.
        outputs: A reconstruct job's files, relative to its folder, one an input (default:
            the input's name; a recording's episodes ``episode_000.csv``, …).

    An export job writes its dataset (``DATA/jobs/<id>/dataset``, or ``dataset.hdf5``) of
    the files that did not fail, in their order, once they are done: its place is every
    done file's ``output`` and the job's message.
    """
    kind = store.get(job)["kind"]
    out = store.folder / "jobs" / job
    out.mkdir(parents=True, exist_ok=kind == "check")
    store.status(job, "running")
    names = list(outputs) if outputs is not None else [
        f"episode_{k:03d}.csv" if episodes is not None else Path(name).name
        for k, name in enumerate(files)]
    targets = [str(out / n) if kind == "reconstruct" else None for n in names]
    for target in targets:  # a recording of several: a folder each (jobs/ID/run1/...)
        if target is not None:
            Path(target).parent.mkdir(parents=True, exist_ok=True)
    root = str(store.folder / store.get(job)["path"])
    if episodes is None:
        fn: Callable[..., Any] = work.job_file
        tasks = [(kind, str(store.folder / name), options, target, root)
                 for name, target in zip(files, targets, strict=True)]
        costs = [_size(t[1]) for t in tasks]
    else:
        fn = work.job_demo
        tasks = [(kind, demo, options, target, root)
                 for demo, target in zip(episodes, targets, strict=True)]
        costs = [float(len(demo)) for demo in episodes]
    exported: dict[int, Any] = {}

    def finished(k: int, outcome: Outcome) -> None:
        name, target = files[k], targets[k]
        if not outcome.ok:
            message = (f"internal error: {outcome.message}" if outcome.kind == "internal"
                       else outcome.message)
            store.finished(job, name, None, None, message)
            return
        value = outcome.value
        if kind == "export":
            value = dict(value)
            exported[k] = value.pop("episode")
        store.finished(job, name, value, None if target is None else
                       str(Path(target).relative_to(store.folder)), None)

    runner = PoolRunner(pool, asyncio.get_running_loop(), time_limit)
    try:
        await asyncio.to_thread(batch_map, fn, tasks, executor=runner, finished=finished,
                                costs=costs)
        if kind == "export" and exported:
            dataset = out / EXPORT_NAMES.get(str(options["format"]), "dataset")
            written = await pool.run(work.export_dataset, [exported[k] for k in sorted(
                exported)], options, str(dataset), timeout=time_limit)
            store.exported(job, str(dataset.relative_to(store.folder)))
            store.status(job, "running", f"wrote {dataset.relative_to(store.folder)}: "
                         f"{written['episodes']} episodes, {written['frames']} frames")
    except asyncio.CancelledError:  # the canceller says why: stop()
        runner.stop()
        raise
    except (TimedOut, WorkerDied, BadInput) as err:  # the dataset's write
        store.status(job, "failed", f"the dataset could not be written: {err}")
        return
    except Exception as err:  # a bug, said in the job's state rather than lost
        store.status(job, "failed", f"internal error: {type(err).__name__}: {err}")
        return
    state = store.get(job)
    progress = state["progress"]
    if progress["done"] == 0:
        store.status(job, "failed", "no file could be processed: see the results")
    else:
        said = [state["message"]] if state["message"] else []
        if progress["failed"]:
            said.append(f"{progress['failed']} of {progress['total']} files failed: see the "
                        "results")
        store.status(job, "done", "; ".join(said) or None)


def _size(path: str) -> float:
    """A file's size [bytes], its cost to :func:`ifrecon.batch.map` (0 when unreadable)."""
    try:
        return float(Path(path).stat().st_size)
    except OSError:
        return 0.0

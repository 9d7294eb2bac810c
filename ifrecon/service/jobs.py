"""Jobs: every demonstration file of a folder under the server's data folder, in the pool.

A job is kept in SQLite (``DATA/jobs.sqlite3``, the standard library's ``sqlite3``) as it
goes: its status (``queued``, ``running``, ``done``, ``failed``, ``cancelled``,
``interrupted``), its progress (files done, failed, total) and each file's result. A server
that stops while a job runs finds it ``running`` when it starts again and marks it
``interrupted``: no job is lost silently (the files it finished keep their results).

A reconstruct job writes its lifted files under ``DATA/jobs/<id>/`` (each atomically, by
:func:`ifrecon.io.save`, never over a file there), a folder only the server creates: the
user's own files are never written.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import sqlite3
import time
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from ifrecon.exceptions import BadInput, IfreconError
from ifrecon.service import work
from ifrecon.service.pool import WorkerPool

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
        return [{"file": r["file"], "status": r["status"],
                 "result": None if r["result"] is None else json.loads(r["result"]),
                 "output": r["output"], "error": r["error"]} for r in rows]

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

    def close(self) -> None:
        """Close the database."""
        self.db.close()


async def run_job(store: JobStore, pool: WorkerPool, job: str, files: list[str],
                  options: dict[str, Any], time_limit: float | None) -> None:
    """Run ``job``'s files in ``pool``, as many at once as it has workers, and record them.

    Cancelling the task (``DELETE /v1/jobs/{id}``) stops the files in progress (their workers
    are replaced) and leaves the rest unrun.
    """
    kind = store.get(job)["kind"]
    out = store.folder / "jobs" / job
    if kind == "reconstruct":
        out.mkdir(parents=True, exist_ok=False)
    store.status(job, "running")
    gate = asyncio.Semaphore(pool.size)  # leave room in the pool's queue for requests

    async def one(name: str) -> None:
        async with gate:
            target = str(out / Path(name).name) if kind == "reconstruct" else None
            try:
                result = await pool.run(work.job_file, kind, str(store.folder / name),
                                        options, target, timeout=time_limit)
            except IfreconError as err:
                store.finished(job, name, None, None, str(err))
                return
            except Exception as err:  # a bug in one file's run: said, and the rest go on
                store.finished(job, name, None, None,
                               f"internal error: {type(err).__name__}: {err}")
                return
            store.finished(job, name, result, None if target is None else
                           str(Path(target).relative_to(store.folder)), None)

    try:
        await asyncio.gather(*(one(f) for f in files))
    except asyncio.CancelledError:  # the canceller says why: stop()
        raise
    except Exception as err:  # a bug, said in the job's state rather than lost
        store.status(job, "failed", f"internal error: {type(err).__name__}: {err}")
        return
    progress = store.get(job)["progress"]
    if progress["done"] == 0:
        store.status(job, "failed", "no file could be processed: see the results")
    else:
        store.status(job, "done", None if progress["failed"] == 0 else
                     f"{progress['failed']} of {progress['total']} files failed: see the results")

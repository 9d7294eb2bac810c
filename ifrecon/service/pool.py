"""The service's worker processes: warm, one request at a time each, killed when they overrun.

``concurrent.futures.ProcessPoolExecutor`` cannot stop one task: a request over its time
limit would hold its worker until it finished (or the whole pool would have to go). Here each
worker is its own process on a pipe; a call that overruns its limit, or whose caller gives up
(a cancelled job), kills that process — which also ends the thread waiting on its pipe — and a
fresh one is started, warmed and put back, so the pool keeps its size.

Workers are started with ``spawn``: the server's threads (uvicorn's, the pipes' waiters) would
be copied mid-state by a ``fork``.
"""

from __future__ import annotations

import asyncio
import contextlib
import multiprocessing
import signal
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

from ifrecon.exceptions import IfreconError


class TimedOut(IfreconError):
    """A call ran over the time limit; its worker process was killed and replaced."""

    def __init__(self, limit: float) -> None:
        self.limit = limit
        super().__init__(f"the request took over the server's time limit of {limit:g} s "
                         "(ifrecon serve --time-limit); it was stopped")


class WorkerDied(IfreconError):
    """A worker process ended in the middle of a call (killed from outside, out of memory)."""

    def __init__(self, code: int | None) -> None:
        self.code = code
        super().__init__(f"the worker process ended during the request (exit status {code}); "
                         "a new one was started")


def _serve(conn: Any, warm: Callable[..., Any], warm_args: tuple[Any, ...]) -> None:
    """A worker's loop: warm up, say so, then answer ``(fn, args)`` until the pipe closes."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the server's to handle
    warm(*warm_args)
    conn.send(("ready", None))
    while True:
        try:
            fn, args = conn.recv()
        except (EOFError, OSError):
            return
        try:
            answer: tuple[str, Any] = ("ok", fn(*args))
        except Exception as err:  # sent back to be raised in the server, which stays up
            answer = ("error", err)
        try:
            conn.send(answer)
        except Exception as err:  # an answer that cannot be pickled: say so instead
            conn.send(("error", RuntimeError(f"{type(err).__name__}: {err}")))


class _Worker:
    def __init__(self, ctx: Any, warm: Callable[..., Any], warm_args: tuple[Any, ...]) -> None:
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(target=_serve, args=(child, warm, warm_args), daemon=True,
                                   name="ifrecon-worker")
        self.process.start()
        child.close()

    def wait_ready(self) -> None:
        """Block until the worker has warmed up (raises EOFError if it died doing so)."""
        kind, _ = self.conn.recv()
        if kind != "ready":
            raise EOFError("unexpected first message")

    def call(self, fn: Callable[..., Any], args: tuple[Any, ...]) -> tuple[str, Any]:
        self.conn.send((fn, args))
        answer: tuple[str, Any] = self.conn.recv()
        return answer

    def kill(self) -> None:
        with contextlib.suppress(Exception):
            self.process.kill()
        self.process.join(5)
        self.conn.close()


class WorkerPool:
    """``size`` warm worker processes shared by the requests (use within one event loop).

    Args:
        size: Worker processes.
        warm: A module-level function each worker runs once before its first call.
        warm_args: Its arguments.
    """

    def __init__(self, size: int, warm: Callable[..., Any], warm_args: tuple[Any, ...] = ()
                 ) -> None:
        self.size = size
        self._warm, self._warm_args = warm, warm_args
        self._ctx = multiprocessing.get_context("spawn")
        # one waiter per worker, and one per worker being warmed
        self._threads = ThreadPoolExecutor(2 * size, thread_name_prefix="ifrecon-pipe")
        self._idle: asyncio.Queue[_Worker] = asyncio.Queue()
        self._all: set[_Worker] = set()
        self._starting: set[asyncio.Task[None]] = set()
        self._closed = False
        # workers replaced since the start, by why: over the time limit, their call
        # cancelled (a job cancelled, a client gone), or ended from outside
        self.replaced = {"time_limit": 0, "cancelled": 0, "died": 0}

    @property
    def ready(self) -> int:
        """Workers warmed up and not killed (busy or idle)."""
        return len(self._all)

    def start(self) -> None:
        """Start the workers; each joins the pool once warmed."""
        for _ in range(self.size):
            self._spawn()

    def _spawn(self) -> None:
        task = asyncio.get_running_loop().create_task(self._start_one())
        self._starting.add(task)
        task.add_done_callback(self._starting.discard)

    async def _start_one(self) -> None:
        worker = _Worker(self._ctx, self._warm, self._warm_args)
        try:
            await asyncio.get_running_loop().run_in_executor(self._threads, worker.wait_ready)
        except asyncio.CancelledError:
            worker.kill()
            raise
        except (EOFError, OSError):
            worker.kill()
            if not self._closed:  # warming failed (a broken install): not in a tight loop
                await asyncio.sleep(1.0)
                self._spawn()
            return
        if self._closed:
            worker.kill()
            return
        self._all.add(worker)
        self._idle.put_nowait(worker)

    async def run(self, fn: Callable[..., Any], *args: Any, timeout: float | None = None
                  ) -> Any:
        """``fn(*args)`` in a worker: its result, or its exception raised here.

        Args:
            fn: A module-level function (it is pickled to the worker).
            *args: Its arguments (pickled too).
            timeout: Time limit [s] of the call itself (not of the wait for a free worker).

        Raises:
            TimedOut: the call overran ``timeout``; its worker was killed and replaced.
            WorkerDied: the worker ended during the call; it was replaced.
        """
        worker = await self._idle.get()
        why = "cancelled"  # unless the call ends otherwise below
        try:
            future = asyncio.get_running_loop().run_in_executor(self._threads, worker.call,
                                                                fn, args)
            try:
                kind, value = await asyncio.wait_for(future, timeout)
            except TimeoutError:
                why = "time_limit"
                raise TimedOut(float(timeout or 0.0)) from None
            except (EOFError, OSError, BrokenPipeError):
                why = "died"
                worker.process.join(1)
                raise WorkerDied(worker.process.exitcode) from None
            why = ""
        finally:
            if not why:
                self._idle.put_nowait(worker)
            else:  # overran, died or its caller was cancelled: a fresh one takes its place
                self.replaced[why] += 1
                self._all.discard(worker)
                worker.kill()
                if not self._closed:
                    self._spawn()
        if kind == "error":
            raise value
        return value

    def closing(self) -> None:
        """Replace no worker from now on (the server is stopping: calls are being cancelled)."""
        self._closed = True

    def close(self) -> None:
        """Kill every worker (their calls end with :class:`WorkerDied`)."""
        self._closed = True
        for task in list(self._starting):
            task.cancel()
        for worker in list(self._all):
            worker.kill()
        self._all.clear()
        self._threads.shutdown(wait=False, cancel_futures=True)

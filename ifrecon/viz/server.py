"""meshcat's server as a well-behaved child process.

``meshcat.Visualizer()`` starts its server with piped output that nobody reads; after enough
browser connects and disconnects the pipe fills and the server blocks. Here the server runs
in its own process with its output going to a log file, on a free ZeroMQ port, and is
terminated on exit (context manager or interpreter exit).
"""

from __future__ import annotations

import atexit
import contextlib
import re
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import TracebackType

from ifrecon.exceptions import IfreconError


class ServerError(IfreconError):
    """The meshcat server did not start."""


def free_port() -> int:
    """A TCP port on 127.0.0.1 that is free right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class MeshcatServer:
    """A meshcat server process (``python -m meshcat.servers.zmqserver``).

    Attributes:
        zmq_url: Where visualizers send commands.
        web_url: The page to open in a browser.
        log: The server's log file.
    """

    def __init__(self, log: str | Path | None = None, timeout: float = 30.0) -> None:
        self.zmq_url = f"tcp://127.0.0.1:{free_port()}"
        self.log = Path(log) if log else Path(tempfile.mkstemp(prefix="meshcat-",
                                                                 suffix=".log")[1])
        self._out = open(self.log, "w", encoding="utf-8")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "meshcat.servers.zmqserver", "--zmq-url", self.zmq_url],
            stdout=self._out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
        )
        atexit.register(self.close)
        self.web_url = self._wait_for_url(timeout)

    def _wait_for_url(self, timeout: float) -> str:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise ServerError(f"meshcat server exited ({self.proc.returncode}); "
                                  f"see {self.log}")
            match = re.search(r"^web_url=(\S+)", self.log.read_text(encoding="utf-8"), re.M)
            if match:
                return match.group(1)
            time.sleep(0.05)
        self.close()
        raise ServerError(f"meshcat server gave no URL within {timeout:g} s; see {self.log}")

    def close(self) -> None:
        """Stop the server (idempotent)."""
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        with contextlib.suppress(Exception):
            self._out.close()

    def __enter__(self) -> MeshcatServer:
        return self

    def __exit__(self, kind: type[BaseException] | None, err: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

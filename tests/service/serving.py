"""A real ``ifrecon serve`` on a free loopback port, started as a user starts it."""

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import numpy as np

TOKEN = "s3cret-token"
EXE = Path(sys.executable).parent / "ifrecon"  # the console script, as a user runs it
ROOT = Path(__file__).resolve().parents[2]  # the checkout these tests are of


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    """``ifrecon serve ARGS`` in a subprocess, and an httpx client of it."""

    def __init__(self, *args, token=TOKEN):
        self.args, self.token = args, token
        self.start()

    def start(self):
        args, token = self.args, self.token
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.log = open(Path(os.environ.get("TMPDIR", "/tmp"))
                        / f"ifrecon-serve-{self.port}.log", "w")
        extra = ["--token", token] if token else []
        # the code under test, not the checkout the environment's editable install names
        env = os.environ | {"PYTHONPATH": os.pathsep.join(
            p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p)}
        self.proc = subprocess.Popen([str(EXE), "serve", "--port", str(self.port),
                                      "--workers", "1", *extra, *args],
                                     stdout=self.log, stderr=subprocess.STDOUT, env=env)
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        self.client = httpx.Client(base_url=self.url, timeout=60, headers=headers)
        try:
            self.wait_ready()
        except BaseException:
            self.stop()
            raise

    def wait_ready(self, seconds=60):
        for _ in range(int(seconds * 20)):  # Python, Pinocchio, the models
            if self.proc.poll() is not None:
                raise RuntimeError(f"the server exited with {self.proc.returncode}")
            try:
                if self.client.get("/readyz").status_code == 200:
                    return
            except httpx.TransportError:
                pass
            time.sleep(0.05)
        raise RuntimeError(f"the server did not become ready within {seconds} s")

    def restart(self):
        """Stop the server (SIGTERM, as a user stops it) and start it again, on a new port."""
        self.stop()
        self.start()

    def stop(self):
        self.client.close()
        if self.proc.poll() is None:
            self.proc.terminate()
            self.proc.wait(timeout=30)
        self.log.close()


def home_demo(robot, n=50):
    """Poses rising 2 cm/s from the arm's home pose, ``n`` samples at 50 Hz, as JSON."""
    p, q = robot.fk(robot.home)
    t = np.arange(n) * 0.02
    position = p + np.outer(t, [0.0, 0.0, 0.02])
    return {"time": t.tolist(), "position": position.tolist(),
            "orientation": np.tile(q, (n, 1)).tolist()}


def sway(robot, n, rate=100.0):
    """A PoseTrajectory of ``n`` samples at ``rate`` [Hz]: the tool swaying ±5 cm along x
    about the arm's home pose (feasible: a check of it tracks every sample)."""
    from ifrecon.core.trajectory import PoseTrajectory

    p, q = robot.fk(robot.home)
    t = np.arange(n) / rate
    return PoseTrajectory(time=t, position=p + np.outer(np.sin(0.5 * t), [0.05, 0.0, 0.0]),
                          orientation=np.tile(q, (n, 1)))


def children(pid):
    """The pids of a process's children (Linux /proc), or None where there is no /proc."""
    tasks = Path(f"/proc/{pid}/task")
    if not tasks.is_dir():
        return None
    out = set()
    for task in tasks.iterdir():
        try:
            out |= {int(c) for c in (task / "children").read_text().split()}
        except OSError:
            pass
    return out

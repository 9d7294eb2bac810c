"""Benchmark: ``ifrecon serve`` under concurrent clients against fresh ``ifrecon check`` runs.

Issue 19's goals: no errors at 32 concurrent clients, a warm check's median latency ≤ 50 ms,
and the service's throughput ≥ 20× that of the same checks as fresh ``ifrecon check``
processes. The work: one 10 s, 100 Hz demonstration (1000 samples; ``--seconds``, ``--rate``)
swaying ±5 cm about the xArm7's home pose, checked on the xArm7 with the defaults (path
search, self-collision, table) — a feasible demo, so the check tracks every sample.

The server is started here as a subprocess on a free loopback port (``--workers``, default
every usable core) and waited for until ``/readyz``. For each client count (``--clients``,
default 1, 8, 32) as many threads, each with its own ``httpx.Client`` (its own connection),
send ``POST /v1/check`` with the demo as JSON (encoded once, as a client that sends the
same data again would) until ``--requests`` (per client count) are
answered; a few requests first warm every worker. Figures: requests/s (answered requests over
the wall time of the whole level), median and 99th-percentile latency [ms] (each request's
send-to-answer wall time), errors (any answer but 200, or a transport error).

Fresh processes: ``ifrecon check demo.csv --robot xarm7 --json`` run ``--fresh`` times, as
many at once as the server has workers (the same cores for both), checks/s over their wall
time; the ratio is the service's best requests/s over it. The machine's load average is
printed before and after: on a shared machine another busy core lowers both figures.

Run: ``python tools/bench_service.py [--clients 1,8,32] [--requests 320] [--workers N]
[--fresh 8] [--seconds 10] [--rate 100]``.
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import numpy as np

from ifrecon.core.parallel import usable_cores
from ifrecon.core.trajectory import PoseTrajectory
from ifrecon.io import save
from ifrecon.robot.model import load_robot

JSON = {"content-type": "application/json"}
COMMAND = [sys.executable, "-c", "from ifrecon.cli import entry_point; entry_point()"]


def _demo(seconds: float, rate: float) -> PoseTrajectory:
    robot = load_robot("xarm7")
    p, q = robot.fk(robot.home)
    n = round(seconds * rate)
    t = np.arange(n) / rate
    return PoseTrajectory(time=t, position=p + np.outer(np.sin(0.5 * t), [0.05, 0.0, 0.0]),
                          orientation=np.tile(q, (n, 1)))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _start(workers: int, log: Path) -> tuple[subprocess.Popen[bytes], str]:
    port = _free_port()
    with open(log, "wb") as out:
        proc = subprocess.Popen([*COMMAND, "serve", "--port", str(port), "--workers",
                                 str(workers)], stdout=out, stderr=subprocess.STDOUT)
    url = f"http://127.0.0.1:{port}"
    with httpx.Client(base_url=url, timeout=5) as client:
        for _ in range(1200):
            if proc.poll() is not None:
                raise SystemExit(f"the server exited with {proc.returncode}; see {log}")
            try:
                if client.get("/readyz").status_code == 200:
                    return proc, url
            except httpx.TransportError:
                pass
            time.sleep(0.05)
    proc.terminate()
    raise SystemExit(f"the server was not ready after 60 s; see {log}")


def _level(url: str, body: bytes, clients: int, requests: int
           ) -> tuple[float, list[float], int]:
    """``requests`` checks by ``clients`` threads: (wall time [s], latencies [s], errors)."""
    latencies: list[float] = []
    errors = 0
    lock = threading.Lock()
    left = [requests]

    def client() -> None:
        nonlocal errors
        with httpx.Client(base_url=url, timeout=120) as http:
            while True:
                with lock:
                    if left[0] == 0:
                        return
                    left[0] -= 1
                start = time.perf_counter()
                try:
                    ok = http.post("/v1/check", content=body, headers=JSON).status_code == 200
                except httpx.HTTPError:
                    ok = False
                took = time.perf_counter() - start
                with lock:
                    latencies.append(took)
                    errors += not ok

    start = time.perf_counter()
    with ThreadPoolExecutor(clients) as pool:
        for f in [pool.submit(client) for _ in range(clients)]:
            f.result()
    return time.perf_counter() - start, latencies, errors


def _fresh(path: Path, runs: int, at_once: int) -> float:
    """Checks/s of ``runs`` fresh ``ifrecon check`` processes, ``at_once`` at a time."""
    def one(_: int) -> int:
        return subprocess.run([*COMMAND, "check", str(path), "--robot", "xarm7", "--json"],
                              capture_output=True).returncode

    start = time.perf_counter()
    with ThreadPoolExecutor(at_once) as pool:
        codes = list(pool.map(one, range(runs)))
    wall = time.perf_counter() - start
    if any(codes):
        raise SystemExit(f"a fresh ifrecon check failed (exit statuses {codes})")
    return runs / wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clients", default="1,8,32", help="client counts (default 1,8,32)")
    parser.add_argument("--requests", type=int, default=320,
                        help="requests per client count (default 320)")
    parser.add_argument("--workers", type=int, default=usable_cores(),
                        help="server worker processes (default: every usable core)")
    parser.add_argument("--fresh", type=int, default=8,
                        help="fresh ifrecon check processes (default 8)")
    parser.add_argument("--seconds", type=float, default=10.0, help="demo length [s]")
    parser.add_argument("--rate", type=float, default=100.0, help="demo rate [Hz]")
    args = parser.parse_args()

    demo = _demo(args.seconds, args.rate)
    body = json.dumps({"robot": "xarm7", "demonstration": {
        k: getattr(demo, k).tolist() for k in ("time", "position", "orientation")}}).encode()
    print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    print(f"demo: {len(demo.time)} samples ({args.seconds:g} s at {args.rate:g} Hz), "
          f"{args.workers} server workers, {usable_cores()} usable cores")
    with tempfile.TemporaryDirectory(prefix="bench-service-") as tmp:
        folder = Path(tmp)
        proc, url = _start(args.workers, folder / "serve.log")
        try:
            _level(url, body, args.workers, 4 * args.workers)  # every worker warm
            print(f"{'clients':>7} {'requests':>8} {'req/s':>8} {'p50 ms':>8} {'p99 ms':>8} "
                  f"{'errors':>6}")
            best = 0.0
            for clients in (int(c) for c in args.clients.split(",")):
                wall, latencies, errors = _level(url, body, clients, args.requests)
                rate = len(latencies) / wall
                best = max(best, rate)
                ms = np.percentile(np.array(latencies) * 1e3, [50, 99])
                print(f"{clients:>7} {len(latencies):>8} {rate:>8.1f} {ms[0]:>8.1f} "
                      f"{ms[1]:>8.1f} {errors:>6}", flush=True)
        finally:
            proc.terminate()
            proc.wait(30)
        path = save(demo, folder / "demo.csv")
        fresh = _fresh(path, args.fresh, args.workers)
    print(f"fresh ifrecon check processes ({args.fresh}, {args.workers} at once): "
          f"{fresh:.2f} checks/s ({1 / fresh * args.workers:.2f} s each)")
    print(f"service / fresh processes: {best / fresh:.1f}x (best req/s above)")
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()

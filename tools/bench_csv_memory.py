"""Benchmark: peak memory of reading a long CSV demonstration, against the file's size.

Writes one hour of 100 Hz sip/puff demonstration with seven joint columns and a clearance
(360 000 rows; about 120 MB), then, in a fresh process, measures the resident set size after
importing ifrecon and its peak during the load. The goal of issue 12: the load's extra peak at
most 3x the file's size. Also prints the load's time.

The peak is ``VmHWM`` of ``/proc/self/status``, reset after the import through
``/proc/self/clear_refs``: ``getrusage().ru_maxrss`` of a child started by this process
inherits this process's own peak (writing the hour of data) through exec.

Run: ``python tools/bench_csv_memory.py [--hours H] [--keep FILE]``.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

CHILD = """
import sys, time
import ifrecon

def status(key):
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) * 1024 for line in f if line.startswith(key + ":"))

with open("/proc/self/clear_refs", "w") as f:
    f.write("5")  # the peak starts again from the resident size after the import
before = status("VmRSS")
t = time.perf_counter()
demo = ifrecon.load(sys.argv[1])
seconds = time.perf_counter() - t
print(before, status("VmHWM"), seconds)
"""


def write_hour(path: Path, hours: float) -> int:
    """Write ``hours`` of a 100 Hz demonstration to ``path``; returns the sample count."""
    from ifrecon import Demonstration, save

    n = int(hours * 3600 * 100)
    rng = np.random.default_rng(0)
    t = np.arange(n) * 0.01
    mode = (np.arange(n) // 150) % 6 + 1
    position = np.cumsum(rng.normal(0, 1e-4, (n, 3)), axis=0) + np.array([0.3, 0.0, 0.3])
    angle = np.cumsum(rng.normal(0, 1e-4, n))
    orientation = np.c_[np.sin(angle / 2), np.zeros(n), np.zeros(n), np.cos(angle / 2)]
    demo = Demonstration(t, position, orientation, np.clip(np.sin(t / 60), 0, 1), mode,
                         "sip-puff", clearance=np.abs(position[:, 2]),
                         joints=rng.uniform(-1, 1, (n, 7)))
    save(demo, path)
    return n


def peak(path: Path) -> tuple[int, int, float]:
    """RSS after the import and peak RSS after the load [bytes], and the load's time [s].

    Measured in a fresh process.
    """
    out = subprocess.run([sys.executable, "-c", CHILD, str(path)], capture_output=True,
                         text=True, check=True).stdout.split()
    return int(out[0]), int(out[1]), float(out[2])


def main() -> None:
    """Run the benchmark."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--hours", type=float, default=1.0)
    parser.add_argument("--keep", type=Path, help="write the CSV here (kept) instead of /tmp")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = args.keep or Path(tmp) / "hour.csv"
        t0 = time.perf_counter()
        n = write_hour(path, args.hours)
        written = time.perf_counter() - t0
        size = path.stat().st_size
        base, loaded, seconds = peak(path)
    extra = loaded - base
    print(f"{n} samples, file {size / 1e6:.1f} MB (written in {written:.1f} s)")
    print(f"RSS after import {base / 1e6:.0f} MB, peak after the load {loaded / 1e6:.0f} MB")
    print(f"load's extra peak {extra / 1e6:.0f} MB = {extra / size:.2f}x the file "
          f"(goal <= 3x); load {seconds:.1f} s ({n / seconds / 1e3:.0f} k samples/s)")


if __name__ == "__main__":
    main()

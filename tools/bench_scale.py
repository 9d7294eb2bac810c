"""Benchmark: a folder of simulated episodes through every executor (issue 18, point 3).

The same episodes — simulated demonstrations of the paper's tasks on the xArm7, both
interfaces, each a few tens of seconds at 100 Hz — go through the command line as a user runs
it, one fresh process a run, side by side:

* ``ifrecon reconstruct DIR -o OUT --robot xarm7 --jobs 1`` (one after the other);
* the same with ``--jobs 2`` (a process pool, one worker a core on this 2-core machine);
* the same with ``--executor ray --jobs 2`` (a local Ray instance of 2 CPUs, started and
  stopped by the command: its start-up is part of what a user waits for).

It prints each run's wall time, episodes/s and speed-up over ``--jobs 1``, and Ray's overhead
against the pool; every run's output files are compared byte for byte with the serial run's.
Goals: ``--jobs 2`` ≥ 1.7× ``--jobs 1``; Ray within 25 % of ``--jobs 2``.

Run: ``python tools/bench_scale.py [--episodes 24] [--repeat 2] [--command reconstruct]``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ifrecon import save
from ifrecon.robot.model import load_robot
from ifrecon.sim.simulate import simulate
from ifrecon.sim.tasks import TASKS

INTERFACES = ("sip-puff", "joystick")


def write_episodes(n: int, out: Path) -> int:
    """``n`` simulated episodes (tasks and interfaces in turn) in ``out``; their samples."""
    robot = load_robot("xarm7")
    names = sorted(TASKS)
    samples = 0
    for k in range(n):
        task, interface = names[k % len(names)], INTERFACES[(k // len(names)) % 2]
        demo, _, _ = simulate(task, interface, robot, np.random.default_rng(k))
        save(demo.with_(joints=None), out / f"{k:03d}_{task}_{interface}.csv")
        samples += len(demo)
    return samples


def ifrecon_exe() -> str:
    """The ``ifrecon`` script of this interpreter's environment."""
    exe = Path(sys.executable).with_name("ifrecon")
    return str(exe) if exe.exists() else "ifrecon"


def run(argv: list[str]) -> float:
    """Wall time [s] of one fresh process; exits on a failure (a benchmark of errors is none)."""
    t = time.perf_counter()
    done = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t
    if done.returncode not in (0, 3):  # 3: some episode infeasible, still written
        sys.exit(f"{' '.join(argv)} failed ({done.returncode}): {done.stderr.strip()}")
    return wall


def same_files(a: Path, b: Path) -> bool:
    """Whether two output folders hold the same demonstration files, byte for byte."""
    names = sorted(p.name for p in a.glob("*.csv"))
    return names == sorted(p.name for p in b.glob("*.csv")) and all(
        (a / n).read_bytes() == (b / n).read_bytes() for n in names)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=24)
    parser.add_argument("--repeat", type=int, default=2, help="runs of each executor "
                        "(interleaved); the median is reported")
    parser.add_argument("--command", choices=("reconstruct", "check"), default="reconstruct")
    args = parser.parse_args()
    scratch = Path(tempfile.mkdtemp(prefix="bench_scale_"))
    try:
        demos = scratch / "demos"
        demos.mkdir()
        samples = write_episodes(args.episodes, demos)
        print(f"{args.episodes} simulated episodes, {samples} samples "
              f"({samples / 100 / 60:.1f} min at 100 Hz) in {demos}; "
              f"load {os.getloadavg()[0]:.2f}, {os.cpu_count()} cores", flush=True)
        exe = ifrecon_exe()
        runs = {"--jobs 1": ["--jobs", "1"], "--jobs 2": ["--jobs", "2"],
                "--executor ray --jobs 2": ["--executor", "ray", "--jobs", "2"]}
        times: dict[str, list[float]] = {k: [] for k in runs}
        outputs: dict[str, Path] = {}
        for r in range(args.repeat):
            for label, extra in runs.items():
                out = scratch / f"out_{r}_{len(outputs)}"
                outputs.setdefault(label, out)
                if args.command == "reconstruct":
                    argv = [exe, "reconstruct", str(demos), "-o", str(out), "--robot",
                            "xarm7", *extra]
                else:
                    argv = [exe, "check", str(demos), "--robot", "xarm7",
                            "--write-joints", str(out), *extra]
                if out.exists():
                    shutil.rmtree(out)
                times[label].append(run(argv))
                print(f"  {label}: {times[label][-1]:.2f} s", flush=True)
        serial = statistics.median(times["--jobs 1"])
        pool = statistics.median(times["--jobs 2"])
        print(f"\nifrecon {args.command} DIR --robot xarm7, {args.episodes} episodes, median "
              f"of {args.repeat} (load now {os.getloadavg()[0]:.2f})")
        print(f"{'executor':<26}{'wall [s]':>10}{'episodes/s':>12}{'speed-up':>10}"
              f"{'same files':>12}")
        for label in runs:
            t = statistics.median(times[label])
            same = same_files(outputs["--jobs 1"], outputs[label])
            print(f"{label:<26}{t:>10.2f}{args.episodes / t:>12.2f}{serial / t:>9.2f}×"
                  f"{'yes' if same else 'NO':>12}")
        ray_t = statistics.median(times["--executor ray --jobs 2"])
        speed = serial / pool
        overhead = ray_t / pool - 1
        print(f"\n--jobs 2 against --jobs 1: {speed:.2f}× [goal ≥ 1.7×: "
              f"{'met' if speed >= 1.7 else 'NOT met'}]")
        print(f"Ray against --jobs 2: {100 * overhead:+.0f} % ({ray_t - pool:+.2f} s: Ray's "
              f"start, its workers' imports and models, its stop) [goal within 25 %: "
              f"{'met' if overhead <= 0.25 else 'NOT met'}]")
        print(f"per episode, serial: {serial / args.episodes:.3f} s "
              f"({samples / serial:,.0f} samples/s on one core)")
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


if __name__ == "__main__":
    main()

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

With ``--input bag`` the same episodes are one MCAP bag (rosbags' writer, an episode topic;
``reconstruct BAG --topics MAP -o DIR``: a folder of ``episode_000.csv`` …), with
``--input lerobot`` one LeRobot v3 dataset (pyarrow, a row group an episode as lerobot writes;
``reconstruct DATASET --features MAP -o DIR``: a lifted dataset): the recordings' episode
paths, where the parent lists the episodes and each worker reads its own.

The simulated episodes' costs are far from even: of the 12 sip/puff episodes of the default 24,
the kinematics-aware lift of one (a 337 s pour) is 82 % of the serial time and another (a
233 s pick-and-place) 17 % (profiled 2026-12-15: the parent's listing of the bag 2.6 s, each
worker's read of its episode 0.1–2.3 s, the small episodes' lift and write 0.2–0.5 s), so no
executor can take ``--input bag|lerobot`` at the default past 1.2×: the batch waits for that
one episode. ``--episodes 48 --seconds 60`` (24 sip/puff episodes, their first minute) is a
workload where the longest episode is below half the whole, which an executor of two cores
can split evenly (its lift-time bound is 2.0×).

Run: ``python tools/bench_scale.py [--episodes 24] [--seconds S] [--repeat 2]
[--command reconstruct] [--input folder|bag|lerobot] [--no-ray]``.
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


def write_episodes(n: int, out: Path, kind: str = "folder", seconds: float | None = None
                   ) -> tuple[int, int, list[str]]:
    """``n`` simulated episodes (tasks and interfaces in turn) in ``out``.

    ``kind``: a folder of CSV files, a bag (``out/rec.mcap``) or a LeRobot dataset
    (``out/dataset``); a recording's map has one interface: the sip/puff ones. ``seconds``:
    each episode's first so many seconds [s] (None: all of it). Returns the episodes
    written, their samples and the command's input arguments.
    """
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from tools.bench_recording_memory import first_seconds

    robot = load_robot("xarm7")
    names = sorted(TASKS)
    demos = []
    for k in range(n):
        task, interface = names[k % len(names)], INTERFACES[(k // len(names)) % 2]
        demo, _, _ = simulate(task, interface, robot, np.random.default_rng(k))
        demo = demo.with_(joints=None)
        demos.append((f"{k:03d}_{task}_{interface}.csv",
                      demo if seconds is None else first_seconds(demo, seconds)))
    samples = sum(len(d) for _, d in demos)
    if kind == "folder":
        for name, demo in demos:
            save(demo, out / name)
        return n, samples, [str(out)]
    from tests.cli.recordings import TOPICS, topics_toml, write_bag
    from tests.io.lerobot_datasets import MAP, write_dataset
    from tools.bench_recording_memory import row_group_an_episode

    maps = out / "map.toml"
    sip_puff = [d for _, d in demos if d.interface.name == "sip-puff"]  # a map: one interface
    count = (len(sip_puff), sum(len(d) for d in sip_puff))
    if kind == "bag":
        maps.write_text(topics_toml())
        return (*count, [str(write_bag(out / "rec.mcap", sip_puff)), "--topics", str(maps)])
    row_group_an_episode(write_dataset(out / "dataset", sip_puff))
    maps.write_text(MAP + f"interface = {TOPICS['interface']!r}\n")
    return (*count,
            [str(out / "dataset"), "--features", str(maps)])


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
    """Whether two output folders hold the same files, byte for byte.

    All but ifrecon's marker, whose manifest holds the files' modification times.
    """
    def listed(root: Path) -> list[str]:
        return sorted(str(p.relative_to(root)) for p in root.rglob("*")
                      if p.is_file() and p.name != ".ifrecon-output")
    names = listed(a)
    return bool(names) and names == listed(b) and all(
        (a / n).read_bytes() == (b / n).read_bytes() for n in names)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=24)
    parser.add_argument("--repeat", type=int, default=2, help="runs of each executor "
                        "(interleaved); the median is reported")
    parser.add_argument("--command", choices=("reconstruct", "check"), default="reconstruct")
    parser.add_argument("--input", choices=("folder", "bag", "lerobot"), default="folder")
    parser.add_argument("--seconds", type=float, default=None, metavar="S",
                        help="each episode's first S seconds (default: all of it)")
    parser.add_argument("--no-ray", action="store_true", help="the pool and serial runs only")
    args = parser.parse_args()
    if args.input != "folder" and args.command == "check":
        parser.error("--input bag|lerobot: reconstruct only (check writes no files of them)")
    scratch = Path(tempfile.mkdtemp(prefix="bench_scale_"))
    try:
        demos = scratch / "demos"
        demos.mkdir()
        args.episodes, samples, given = write_episodes(args.episodes, demos, args.input,
                                                       args.seconds)
        print(f"{args.input}: {args.episodes} simulated episodes, {samples} samples "
              f"({samples / 100 / 60:.1f} min at 100 Hz) in {demos}; "
              f"load {os.getloadavg()[0]:.2f}, {os.cpu_count()} cores", flush=True)
        exe = ifrecon_exe()
        runs = {"--jobs 1": ["--jobs", "1"], "--jobs 2": ["--jobs", "2"],
                "--executor ray --jobs 2": ["--executor", "ray", "--jobs", "2"]}
        if args.no_ray:
            del runs["--executor ray --jobs 2"]
        times: dict[str, list[float]] = {k: [] for k in runs}
        outputs: dict[str, Path] = {}
        for r in range(args.repeat):
            for label, extra in runs.items():
                out = scratch / f"out_{r}_{len(outputs)}"
                outputs.setdefault(label, out)
                if args.command == "reconstruct":
                    argv = [exe, "reconstruct", *given, "-o", str(out), "--robot",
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
        speed = serial / pool
        print(f"\n--jobs 2 against --jobs 1: {speed:.2f}× [goal ≥ 1.7×: "
              f"{'met' if speed >= 1.7 else 'NOT met'}]")
        if not args.no_ray:
            ray_t = statistics.median(times["--executor ray --jobs 2"])
            overhead = ray_t / pool - 1
            print(f"Ray against --jobs 2: {100 * overhead:+.0f} % ({ray_t - pool:+.2f} s: "
                  f"Ray's start, its workers' imports and models, its stop) [goal within "
                  f"25 %: {'met' if overhead <= 0.25 else 'NOT met'}]")
        print(f"per episode, serial: {serial / args.episodes:.3f} s "
              f"({samples / serial:,.0f} samples/s on one core)")
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


if __name__ == "__main__":
    main()

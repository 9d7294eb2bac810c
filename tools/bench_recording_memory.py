"""Benchmark: the parent process's peak memory on a long recording (issue 18, streaming).

Writes one long recording of simulated episodes (the paper's tasks on the xArm7, sip/puff, at
100 Hz) in the real formats — an MCAP bag with rosbags' writer (``tests/io/bags.py``: pose,
gripper, mode and episode topics) and a LeRobot v3 dataset with pyarrow
(``tests/io/lerobot_datasets.py``) — then runs ``ifrecon convert REC -o DIR`` (reading and
writing every episode) and ``ifrecon check REC --robot xarm7 --jobs N`` on each, and
``ifrecon reconstruct DATASET -o OUT --features MAP --jobs N`` (the dataset lifted into a
LeRobot dataset: every episode read, lifted and written), in a fresh
process and prints the peak resident memory of that process alone (``VmHWM`` of
``/proc/self/status``: the parent, not its workers; ``ru_maxrss`` would carry this tool's
own peak over the fork and exec) and its wall time.

Run it against two checkouts to compare them (``PYTHONPATH`` chooses the ifrecon measured):
``PYTHONPATH=. python tools/bench_recording_memory.py [--episodes 60] [--seconds S]
[--jobs 2] [--commands convert check reconstruct] [--keep DIR]``; ``--reuse DIR`` measures
recordings an earlier ``--keep`` wrote. ``--seconds`` keeps each episode's first S seconds
(the check of a whole simulated demonstration, 13 s of work an episode, makes a long run).
"""

from __future__ import annotations

import argparse
import itertools
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

WRAPPER = """
import resource, sys
from ifrecon.cli import main
sys.argv = ["ifrecon", *sys.argv[1:]]
try:
    code = main()
except SystemExit as stop:
    code = stop.code
try:  # this process's own peak: Linux keeps ru_maxrss across exec (the parent's at fork)
    with open("/proc/self/status") as f:
        peak = next(int(x.split()[1]) for x in f if x.startswith("VmHWM:"))
except (OSError, StopIteration):
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print("RSS_KB", peak, file=sys.stderr)
sys.exit(code)
"""


def simulated(n: int, seconds: float | None = None) -> list:
    """``n`` simulated sip/puff episodes (the six tasks in turn, seeds 0 …; no joints).

    ``seconds``: each one's first so many seconds [s] (all of it: None).
    """
    from ifrecon.robot.model import load_robot
    from ifrecon.sim.simulate import simulate
    from ifrecon.sim.tasks import TASKS

    robot = load_robot("xarm7")
    names = sorted(TASKS)
    base = [simulate(t, "sip-puff", robot, np.random.default_rng(k))[0].with_(joints=None)
            for k, t in enumerate(names)]
    if seconds is not None:
        base = [first_seconds(d, seconds) for d in base]
    return [base[k % len(base)] for k in range(n)]


def first_seconds(demo: Any, seconds: float) -> Any:
    """A 100 Hz demonstration's first ``seconds`` [s] (its per-sample fields cut)."""
    fields = ("time", "position", "orientation", "gripper", "mode", "mask", "clearance",
              "joints")
    return demo.with_(**{f: getattr(demo, f)[:int(seconds * 100)] for f in fields
                         if getattr(demo, f) is not None})


def write_recordings(n: int, where: Path, seconds: float | None) -> int:
    """The bag and the dataset of ``n`` episodes in ``where``; their samples in all."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from tests.cli.recordings import TOPICS, topics_toml, write_bag
    from tests.io.lerobot_datasets import MAP, write_dataset

    demos = simulated(n, seconds)
    write_bag(where / "long.mcap", demos)
    row_group_an_episode(write_dataset(where / "long_dataset", demos))
    (where / "topics.toml").write_text(topics_toml())
    (where / "features.toml").write_text(MAP + f"interface = {TOPICS['interface']!r}\n")
    return sum(len(d) for d in demos)


def row_group_an_episode(root: Path) -> None:
    """Rewrite the dataset's data file with a row group an episode, as lerobot writes it."""
    import pyarrow.parquet as pq

    f = root / "data" / "chunk-000" / "file-000.parquet"
    table = pq.read_table(f)
    episode = table.column("episode_index").to_numpy()
    starts = np.r_[0, np.flatnonzero(np.diff(episode)) + 1, len(episode)]
    with pq.ParquetWriter(f, table.schema) as w:
        for a, b in itertools.pairwise(starts):
            w.write_table(table.slice(int(a), int(b - a)))


def measure(argv: list[str]) -> tuple[float, float, int]:
    """Peak RSS [MB] of the command's own process, its wall time [s], its exit status.

    Run from a scratch folder: from the checkout, its ``ifrecon`` would come before
    ``PYTHONPATH``'s.
    """
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as elsewhere:  # not the checkout: PYTHONPATH decides
        done = subprocess.run([sys.executable, "-c", WRAPPER, *argv], capture_output=True,
                              text=True, env=os.environ.copy(), check=False, cwd=elsewhere)
    seconds = time.perf_counter() - start
    line = [x for x in done.stderr.splitlines() if x.startswith("RSS_KB")]
    if not line or done.returncode not in (0, 3):
        raise SystemExit(f"{' '.join(argv)} failed ({done.returncode}):\n{done.stderr[-2000:]}")
    return int(line[-1].split()[1]) / 1024, seconds, done.returncode


def main() -> None:
    """Write the recordings, measure, print a table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=60)
    ap.add_argument("--seconds", type=float, default=None)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--commands", nargs="+", choices=("convert", "check", "reconstruct"),
                    default=["convert", "check"])
    ap.add_argument("--keep", type=Path, help="write the recordings here (kept)")
    ap.add_argument("--reuse", type=Path, help="measure the recordings --keep wrote here")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        where = args.reuse or args.keep or Path(scratch)
        if args.reuse is None:
            where.mkdir(parents=True, exist_ok=True)
            samples = write_recordings(args.episodes, where, args.seconds)
            print(f"{args.episodes} episodes, {samples} samples "
                  f"({samples / 100 / 60:.1f} min at 100 Hz) in {where}")
        bag_mb = sum(f.stat().st_size for f in (where / "long.mcap").rglob("*.mcap")) / 1e6
        runs = [("bag (MCAP)", [str(where / "long.mcap"), "--topics",
                                str(where / "topics.toml")], bag_mb),
                ("LeRobot dataset", [str(where / "long_dataset"), "--features",
                                     str(where / "features.toml")],
                 sum(f.stat().st_size for f in (where / "long_dataset").rglob("*.parquet"))
                 / 1e6)]
        print(f"{'command':<11}{'recording':<18}{'size MB':>9}{'parent peak RSS MB':>20}"
              f"{'wall s':>9}")
        for command in args.commands:
            for label, given, size in runs:
                if command == "reconstruct" and "--features" not in given:
                    continue  # a bag's episodes go to a folder of files, one at a time
                out = Path(scratch) / "converted"
                argv = {"convert": ["convert", *given, "-o", str(out), "--force"],
                        "check": ["check", *given, "--robot", "xarm7", "--jobs",
                                  str(args.jobs), "--json", "-q"],
                        "reconstruct": ["reconstruct", *given, "-o", str(out / "lifted"),
                                        "--force", "--jobs", str(args.jobs), "--json",
                                        "-q"]}[command]
                rss, seconds, _ = measure(argv)
                what = command if command == "convert" else f"{command[:5]} -j{args.jobs}"
                print(f"{what:<11}{label:<18}{size:>9.1f}{rss:>20.0f}{seconds:>9.1f}",
                      flush=True)

if __name__ == "__main__":
    main()

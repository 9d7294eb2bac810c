"""Benchmark: kinematics-aware reconstruction against one IK tracking pass over the raw demo.

A 60 s, 100 Hz sip/puff demonstration with 40 mode segments (that of
``bench_reconstruct.py``), started at the robot's home tool pose, is reconstructed with
``reconstruct(demo, robot=...)`` and, side by side in the same run, tracked once by
``check_feasibility``. The goal of issue 4: the reconstruction costs at most 3× the pass.

Run: ``python tools/bench_lifting.py [--robot xarm7] [--repeat 3]``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_reconstruct import benchmark_demo

from ifrecon import reconstruct
from ifrecon.feasibility.check import check_feasibility
from ifrecon.robot.model import load_robot


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--robot", default="xarm7")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    robot = load_robot(args.robot)
    p, q = robot.fk(robot.home)
    # Same 40-segment structure, sized for the arm's workspace around home (the speeds, and so
    # the 60 s, are those of bench_reconstruct.py).
    demo = benchmark_demo(linear=0.06, angular=0.25, start_position=p, start_orientation=q,
                          speed=0.06 * 0.08 / 0.09, angular_speed=0.25 * 0.4 / 0.45)
    raw = check_feasibility(demo, robot)
    print(f"robot {robot.name}: {len(demo)} samples, {demo.duration:.1f} s; raw demo "
          f"{'feasible' if raw.feasible else 'INFEASIBLE: ' + raw.reason}")
    t_pass, t_rec = [], []
    rec = None
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        check_feasibility(demo, robot)
        t_pass.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        rec = reconstruct(demo, robot=robot)
        t_rec.append(time.perf_counter() - t0)
    assert rec is not None
    a, b = statistics.median(t_pass), statistics.median(t_rec)
    print(f"merges: {rec.count('accepted')} accepted, {rec.count('split')} split, "
          f"{rec.count('rejected')} rejected; lifted {rec.demo.duration:.1f} s, "
          f"{'feasible' if rec.feasibility.feasible else 'INFEASIBLE'}")
    print(f"one IK tracking pass over the raw demo: {a:.3f} s "
          f"({1e6 * a / len(demo):.0f} µs/sample)")
    print(f"kinematics-aware reconstruction:         {b:.3f} s")
    print(f"ratio {b / a:.2f} (goal <= 3: {'met' if b / a <= 3 else 'NOT met'})")


if __name__ == "__main__":
    main()

"""Benchmark: throughput of the paper's lift, by default on a 60 s, 100 Hz sip/puff demo.

Prints samples/s for Algorithm 1 (segment), Algorithms 2-4 (merge), the two together (the
lift itself) and the whole ``reconstruct`` call (which adds assembling and checking the
lifted demonstration and its summaries), each the median of repeated runs in this process,
and how each compares with the goal of issue 14: at least 1 million samples/s for the lift.
Every merge run starts from freshly segmented input, so nothing it caches carries over. The
machine's load average is printed with the figures: on a shared machine they vary with it.

``--demo FILE`` measures a demonstration file instead (any format ``ifrecon.load`` reads),
e.g. the 1-hour demo that ``tools/bench_e2e.py --keep`` writes.

Run: ``python tools/bench_reconstruct.py [--repeat N] [--demo FILE]``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from collections.abc import Callable
from typing import Any

from ifrecon import Demonstration, load, reconstruct
from ifrecon.core.params import ReconstructionParams
from ifrecon.lift.apply_constraints import PaperMerger, apply_constraints
from ifrecon.lift.constraints import ShortConstraint
from ifrecon.lift.reconstruction import default_constraints
from ifrecon.lift.segment import segment_by_mode
from ifrecon.sim.synthetic import staircase

DIMS = ("vx", "vy", "vz", "wx", "wy", "wz")
GOAL = 1e6  # samples/s, for segment + merge


def benchmark_demo(linear: float = 0.09, angular: float = 0.45, **kwargs: Any
                   ) -> Demonstration:
    """40 one-axis moves of about 1.5 s each, a gripper action every 10 moves: 60 s.

    Args:
        linear: Length of each translation [m].
        angular: Angle of each rotation [rad].
        **kwargs: Passed to :func:`ifrecon.sim.synthetic.staircase` (e.g. the start pose).
    """
    moves = []
    for k in range(40):
        if k % 10 == 9:
            moves.append({"g": float((k // 10) % 2 == 0)})
            continue
        d = DIMS[k % 6]
        moves.append({d: (linear if d[0] == "v" else angular) * (1 if k % 4 < 2 else -1)})
    return staircase(moves, "sip-puff", pause=20, **kwargs)


def median_time(fn: Callable[[Any], object], repeat: int,
                setup: Callable[[], Any] = lambda: None) -> float:
    """Median wall time [s] of ``fn(setup())`` over ``repeat`` runs, ``setup`` untimed."""
    times = []
    for _ in range(repeat):
        arg = setup()
        t0 = time.perf_counter()
        fn(arg)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    """Measure and print the table."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=50, help="runs per figure (median)")
    parser.add_argument("--demo", metavar="FILE", help="a demonstration file to measure "
                        "instead of the built-in 60 s demo")
    args = parser.parse_args()
    demo = benchmark_demo() if args.demo is None else load(args.demo)
    params = ReconstructionParams()
    checks = (ShortConstraint(), *default_constraints(params))
    n = len(demo)
    seg = segment_by_mode(demo, params)
    rec = reconstruct(demo, params=params)  # also a warm-up
    print(f"demo: {args.demo or 'built-in sip/puff staircase'}: {n} samples, "
          f"{demo.duration:.1f} s, {len(seg.segments)} segments after Algorithm 1")
    print(f"merges accepted: {rec.count('accepted')} in {rec.passes} passes, "
          f"final segments: {len(rec.segments)}")
    load1 = os.getloadavg()[0]
    t_seg = median_time(lambda _: segment_by_mode(demo, params), args.repeat)
    t_merge = median_time(lambda s: apply_constraints(s, checks, PaperMerger()), args.repeat,
                          setup=lambda: segment_by_mode(demo, params).segments)
    t_all = median_time(lambda _: reconstruct(demo, params=params), args.repeat)
    rows = [("segment (Alg. 1)", t_seg), ("merge (Alg. 2-4)", t_merge),
            ("the lift: segment + merge", t_seg + t_merge), ("reconstruct() in all", t_all)]
    print(f"{'':27s} {'time':>10s} {'samples/s':>12s} {'× goal':>8s}")
    for label, t in rows:
        rate = n / t
        print(f"{label:27s} {1e3 * t:7.3f} ms {rate / 1e6:9.2f} M {rate / GOAL:8.2f}")
    ratio = n / (t_seg + t_merge) / GOAL
    print(f"goal: ≥ {GOAL / 1e6:.2f} M samples/s for the lift (segment + merge): "
          f"{ratio:.2f} × the goal, {'met' if ratio >= 1 else 'NOT met'}")
    print(f"load average (1 min) {load1:.2f} at the start, "
          f"{os.getloadavg()[0]:.2f} at the end, on {os.cpu_count()} CPUs")


if __name__ == "__main__":
    main()

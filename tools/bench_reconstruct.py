"""Benchmark: reconstruction throughput on a 60 s, 100 Hz sip/puff demo with 40 mode segments.

Prints samples/s for Algorithm 1 (segment), Algorithm 2+4 (merge) and the whole
``reconstruct`` call, each the median of repeated runs in this process. The goal of issue 2:
at least 1 million samples/s for segment + merge.

Run: ``python tools/bench_reconstruct.py [--repeat N]``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any

from ifrecon import Demonstration, reconstruct
from ifrecon.core.params import ReconstructionParams
from ifrecon.lift.apply_constraints import PaperMerger, apply_constraints
from ifrecon.lift.constraints import ShortConstraint
from ifrecon.lift.reconstruction import default_constraints
from ifrecon.lift.segment import segment_by_mode
from ifrecon.sim.synthetic import staircase

DIMS = ("vx", "vy", "vz", "wx", "wy", "wz")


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


def median_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=50)
    args = parser.parse_args()
    demo = benchmark_demo()
    params = ReconstructionParams()
    seg = segment_by_mode(demo, params)
    checks = (ShortConstraint(), *default_constraints(params))
    n = len(demo)
    print(f"demo: {n} samples, {demo.duration:.1f} s, {len(seg.segments)} segments "
          f"after Algorithm 1")
    t_seg = median_time(lambda: segment_by_mode(demo, params), args.repeat)
    t_merge = median_time(lambda: apply_constraints(seg.segments, checks, PaperMerger()),
                          args.repeat)
    t_all = median_time(lambda: reconstruct(demo, params=params), args.repeat)
    rec = reconstruct(demo, params=params)
    print(f"merges accepted: {rec.count('accepted')}, final segments: {len(rec.segments)}")
    rows = [("segment (Alg. 1)", t_seg), ("merge (Alg. 2-4)", t_merge),
            ("segment + merge", t_seg + t_merge), ("reconstruct() total", t_all)]
    for label, t in rows:
        print(f"{label:22s} {1e3 * t:8.3f} ms  {n / t / 1e6:7.2f} M samples/s")
    ratio = n / (t_seg + t_merge) / 1e6
    print(f"goal >= 1.00 M samples/s for segment + merge: {ratio:.2f} "
          f"({'met' if ratio >= 1 else 'NOT met'})")


if __name__ == "__main__":
    main()

"""Benchmark: behaviour-cloning training under torch's three Adam implementations.

Training dominates ``ifrecon evaluate`` (5 leave-one-out policies × 3 lifts × 12 task/interface
pairs, each on about 4 × 5 × (the task's duration × 100 Hz) samples: 4 demonstrations and 4
perturbed copies of each sample, 20 epochs of batches of 64): a step of the paper's small MLP
(Appendix A.2: [128, 64]) is a few dozen tiny operations, so the optimiser's per-step overhead
matters. This times ``ifrecon.learn.bc.train`` on ``--samples`` random (state, action) pairs
for ``--epochs`` epochs with Adam's per-parameter loop (what ``train`` uses), its ``foreach``
update and its ``fused`` kernel, in turn, ``--repeat`` times (median), on one CPU thread as
``train`` runs, and prints the CPU time of the process [s] (steadier than the wall clock on a
shared machine), the ratio to the loop, and whether the trained network and loss curve are
bit for bit the loop's. An implementation that changes the bits changes every policy's
rollouts, so ``evaluate``'s results would no longer be those of earlier runs.

The machine's load average is printed: on a shared 2-core machine the other processes' cache
and memory traffic slows every figure; the ratios are the figures.

Run: ``python tools/bench_train.py [--samples 20000] [--epochs 2] [--repeat 5]``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from typing import Any

import numpy as np


def main() -> None:
    """Time the three ways and print them side by side."""
    import torch

    from ifrecon.learn.bc import train

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=20_000)
    ap.add_argument("--epochs", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    s, a = rng.normal(size=(args.samples, 8)), rng.normal(size=(args.samples, 7))
    adam = torch.optim.Adam
    ways: dict[str, dict[str, Any]] = {"loop": {"foreach": False}, "foreach": {"foreach": True},
                                       "fused": {"fused": True}}
    times: dict[str, list[float]] = {w: [] for w in ways}
    nets: dict[str, tuple[list[float], list[Any]]] = {}
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    train(s[:256], a[:256], epochs=1, seed=0)  # torch's first-call set-up, outside the figures
    for k in range(args.repeat):
        order = list(ways) if k % 2 == 0 else list(reversed(ways))
        for way in order:
            def chosen(params: Any, _how: dict[str, Any] = ways[way], **kwargs: Any) -> Any:
                return adam(params, **kwargs, **_how)

            torch.optim.Adam = chosen  # type: ignore[misc]
            try:
                t0 = time.process_time()
                policy = train(s, a, epochs=args.epochs, seed=0)
                times[way].append(time.process_time() - t0)
            finally:
                torch.optim.Adam = adam  # type: ignore[misc]
            nets[way] = (policy.losses, [p.detach() for p in policy.model.parameters()])
    steps = args.epochs * -(-args.samples // 64)
    loop = statistics.median(times["loop"])
    print(f"{args.samples} samples x {args.epochs} epochs ({steps} steps of 64), CPU time, "
          f"median of {args.repeat}:")
    for way in ways:
        t = statistics.median(times[way])
        same = nets[way][0] == nets["loop"][0] and all(
            torch.equal(x, y) for x, y in zip(nets[way][1], nets["loop"][1], strict=True))
        print(f"  {way:8s} {t:7.2f} s  {1e3 * t / steps:5.2f} ms/step  {t / loop:5.2f}x the loop"
              f"  bits as the loop's: {same}")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()

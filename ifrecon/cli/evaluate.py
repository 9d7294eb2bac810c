"""``ifrecon evaluate``: the paper's learning evaluation on simulated demonstrations."""

from __future__ import annotations

import argparse
import sys
from typing import Any


def add_parser(sub: Any) -> None:
    """Register the command."""
    p = sub.add_parser(
        "evaluate", help="train behaviour-cloning policies on raw / paper-lifted / "
        "kinematics-aware data and roll them out",
        description="Simulate the demonstrations, then for raw, paper-lifted and "
        "kinematics-aware-lifted data: leave-one-out MSE (Table 4), a policy trained on all "
        "demonstrations and its rollout's sub-goal checks, beside the paper's results.",
    )
    p.add_argument("--robot", default="xarm7", metavar="xarm7|jaco2|NAME|FILE.toml")
    p.add_argument("--tasks", nargs="+", metavar="TASK")
    p.add_argument("--epochs", type=int, default=20, help="training epochs (paper: 20-100)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--json", metavar="FILE", help="also write the results to FILE (JSON)")
    p.add_argument("--force", action="store_true",
                   help="replace --json FILE when an earlier ifrecon run wrote it")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Execute the command."""
    from ifrecon.learn.evaluate import INTERFACES, report, run_all
    from ifrecon.sim.paper import TASK_ORDER
    from ifrecon.sim.tasks import task

    tasks = [task(t).name for t in (args.tasks or TASK_ORDER)]
    if args.json:
        from ifrecon.cli.common import claim

        claim(args.json, args, [args.robot], kind=".json")
    print(f"evaluating {len(tasks) * len(INTERFACES)} task/interface pairs ...", file=sys.stderr)
    results = run_all(args.robot, tasks, args.seed, args.epochs, args.workers)
    print(report(results, args.robot))
    if args.json:
        import dataclasses
        import json

        from ifrecon.io.atomic import atomic_write
        from ifrecon.version import GENERATOR

        with atomic_write(args.json) as f:
            json.dump({"generator": GENERATOR, "robot": args.robot, "epochs": args.epochs,
                       "seed": args.seed,
                       "results": [dataclasses.asdict(r) for r in results]}, f, indent=1)
        print(f"wrote {args.json}")
    return 0

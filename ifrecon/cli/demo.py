"""``ifrecon demo``: the paper's evaluation end to end on simulated demonstrations."""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

from ifrecon.cli.common import add_json_arg, add_output_arg, count, note, positive, progress_bar

DEFAULT_OUT = "demo-results"


def add_parser(sub: Any) -> None:
    """Register the command."""
    p = sub.add_parser(
        "demo", help="simulate the six ADL tasks, lift, check and print the paper's tables",
        description="Simulate the paper's dataset (six tasks, sip/puff and joystick, 5 "
        "successful demonstrations each, at most 20 attempts), reconstruct it with the "
        "paper's algorithm and the kinematics-aware one, check feasibility on the arm, and "
        "print Tables 1-3 and the feasibility table beside the paper's numbers. Writes CSV, "
        "JSON and PNG figures into --out.",
    )
    p.add_argument("--robot", default="xarm7", metavar="xarm7|jaco2|NAME|FILE.toml",
                   help="the arm the demonstrations are simulated and checked on")
    p.add_argument("--tasks", nargs="+", metavar="TASK",
                   help="a subset of: pick-and-place pour peg-in-hole stir cut-food brush-hair")
    add_output_arg(p, "folder for results, demos and figures", default=DEFAULT_OUT,
                   metavar="DIR")
    p.add_argument("--seed", type=count, default=0, help="random seed")
    p.add_argument("--successes", type=positive, default=5,
                   help="successful demonstrations per task and interface")
    p.add_argument("--workers", type=positive, default=None,
                   help="processes (default: one per core)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    add_json_arg(p, "the results")
    p.add_argument("--force", action="store_true",
                   help="replace --out when it is a folder an earlier ifrecon run wrote")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Execute the command."""
    from pathlib import Path

    from ifrecon.cli.common import claim
    from ifrecon.io.atomic import atomic_directory
    from ifrecon.robot.model import load_robot
    from ifrecon.sim.evaluation import INTERFACES, report, run_all, write_results
    from ifrecon.sim.paper import TASK_ORDER
    from ifrecon.sim.tasks import task

    robot = load_robot(args.robot)
    tasks = [task(t).name for t in (args.tasks or TASK_ORDER)]
    final = claim(args.output, args, [args.robot], folder=True)
    jobs = len(tasks) * len(INTERFACES)
    t0 = time.perf_counter()
    if not sys.stderr.isatty():
        note(f"simulating {jobs} task/interface pairs on {robot.name} ...")
    with atomic_directory(final, "ifrecon demo results", overwrite=args.force) as stage:
        with progress_bar(jobs, "simulate + reconstruct + check", "pair") as step:
            results = run_all(robot.name, tasks, args.seed, str(stage), args.workers, step,
                              args.successes)
        text, data = report(results, robot.name)
        data["seconds"] = time.perf_counter() - t0
        written = write_results(str(stage), data, results)
        if not args.no_figures:
            from ifrecon.sim.figures import write_figures

            written += write_figures(results, str(stage))
    shown = [str(final / Path(p).relative_to(stage)) for p in written]
    if args.json:
        import json

        print(json.dumps(data | {"output": str(final), "files": shown}, indent=2, default=str))
        return 0
    print(text)
    print(f"wrote {', '.join(shown)} and the demonstrations under {final / 'demos'} "
          f"({data['seconds']:.0f} s)")
    return 0

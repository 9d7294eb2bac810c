"""``ifrecon evaluate``: the paper's learning evaluation on simulated demonstrations."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from ifrecon.cli.common import (
    add_json_arg,
    add_output_arg,
    claim,
    count,
    note,
    positive,
    progress_bar,
)


def add_parser(sub: Any) -> None:
    """Register the command."""
    p = sub.add_parser(
        "evaluate", help="train behaviour-cloning policies on raw / paper-lifted / "
        "kinematics-aware data and roll them out",
        description="Simulate the demonstrations, then for raw, paper-lifted and "
        "kinematics-aware-lifted data leave each demonstration out in turn: a policy trained "
        "on the others is scored on the one left out (Table 4's MSE) and rolled out on the "
        "simulated arm from the task's start with the Appendix's sub-goal checks, so no "
        "policy is rolled out having learned the demonstration it is judged against (a pair "
        "with one demonstration trains on it and says so). Reports why each failed rollout "
        "failed, beside the paper's results.",
    )
    p.add_argument("--robot", default="xarm7", metavar="xarm7|jaco2|NAME|FILE.toml",
                   help="the arm the demonstrations are simulated and rolled out on")
    p.add_argument("--tasks", nargs="+", metavar="TASK",
                   help="a subset of: pick-and-place pour peg-in-hole stir cut-food brush-hair "
                   "(default: all six)")
    p.add_argument("--epochs", type=positive, default=20, help="training epochs (paper: 20-100)")
    p.add_argument("--seed", type=count, default=0, help="random seed")
    p.add_argument("--workers", type=positive, default=None,
                   help="processes (default: one per core, at most one per pair)")
    add_output_arg(p, "also write the results to this JSON file", required=False,
                   metavar="FILE.json")
    p.add_argument("--json-file", dest="output", metavar="FILE.json", help=argparse.SUPPRESS)
    add_json_arg(p, "the results")
    p.add_argument("--report", metavar="FILE.json",
                   help="print the report of an earlier run from the file its --output wrote "
                   "(nothing is simulated or trained)")
    p.add_argument("--force", action="store_true",
                   help="replace the --output file when an earlier ifrecon run wrote it")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Execute the command."""
    import dataclasses

    from ifrecon.learn.evaluate import INTERFACES, report, run_all
    from ifrecon.sim.paper import TASK_ORDER
    from ifrecon.sim.tasks import task
    from ifrecon.version import GENERATOR

    if args.report:
        return _report(args.report)
    tasks = [task(t).name for t in (args.tasks or TASK_ORDER)]
    if args.output:
        claim(args.output, args, [args.robot], kind=".json")
    jobs = len(tasks) * len(INTERFACES)
    if not sys.stderr.isatty():
        note(f"evaluating {jobs} task/interface pairs ...")
    with progress_bar(jobs, "evaluate", "pair") as step:
        results = run_all(args.robot, tasks, args.seed, args.epochs, args.workers, step)
    data = {"generator": GENERATOR, "robot": args.robot, "epochs": args.epochs,
            "seed": args.seed, "results": [dataclasses.asdict(r) for r in results]}
    if args.output:
        from ifrecon.io.atomic import atomic_write

        claim(args.output, args, [args.robot], kind=".json")  # again: hours may have passed
        with atomic_write(args.output) as f:
            json.dump(data, f, indent=1)
    if args.json:
        print(json.dumps(data, indent=1))
        return 0
    print(report(results, args.robot))
    if args.output:
        print(f"wrote {args.output}")
    return 0


def _report(path: str) -> int:
    """Print the report of the results an earlier ``ifrecon evaluate -o`` wrote to ``path``."""
    from ifrecon.exceptions import BadInput
    from ifrecon.learn.evaluate import report, results_from_json

    try:
        with open(path, encoding="utf-8") as f:
            data = json.load(f)
    except OSError as err:
        raise BadInput(f"{path}: cannot be read ({err.strerror})") from err
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise BadInput(f"{path}: found no JSON ({err}); expected a file 'ifrecon evaluate "
                       "-o' wrote") from err
    results = results_from_json(data, path)
    print(report(results, str(data.get("robot", "?"))))
    return 0

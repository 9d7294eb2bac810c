"""``ifrecon check IN… --robot R``: can the arm execute these demonstrations?"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from ifrecon.cli.common import input_files, progress
from ifrecon.exceptions import BadInput
from ifrecon.io import load, save
from ifrecon.table import format_table

EXIT_INFEASIBLE = 3


def add_parser(sub: Any) -> None:
    """Register the command."""
    p = sub.add_parser(
        "check", help="check that a robot can execute demonstrations (joint limits, speed, "
        "singularities)",
        description="Track each demonstration's poses with the QP differential-IK stage and "
        "report whether the arm executes them within its joint position and velocity limits "
        "and away from singularities. Exit status 0: all feasible; 3: some infeasible; "
        "2: bad input.",
    )
    p.add_argument("inputs", nargs="+", metavar="IN", help="demonstration files or directories")
    p.add_argument("--robot", required=True, metavar="xarm7|jaco2|NAME|FILE.toml",
                   help="a shipped robot, an example-robot-data name or a robot TOML file")
    p.add_argument("--frame", metavar="NAME",
                   help="frame the demonstration poses are of (default: the robot's tool frame)")
    p.add_argument("--interface", metavar="NAME|FILE.toml",
                   help="interface of files that do not record one")
    p.add_argument("--solver", default="osqp",
                   help="QP backend: osqp (default) or a qpsolvers name (daqp, proxqp, quadprog)")
    p.add_argument("--write-joints", metavar="OUT",
                   help="write each demonstration with its tracked joints (a file for one "
                   "input, else a directory)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Execute the command."""
    from ifrecon.kinematics.feasibility import check_feasibility, summary_table
    from ifrecon.kinematics.robot import load_robot

    robot = load_robot(args.robot)
    if args.frame:
        robot.frame_id(args.frame)
    files = input_files(args.inputs)
    out = Path(args.write_joints) if args.write_joints else None
    if out is not None and len(files) > 1 and out.suffix.lower() in (".csv", ".npz"):
        raise BadInput(f"{out}: several inputs, so --write-joints must name a directory")
    reports = []
    for path in progress(files, "check"):
        demo = load(path, args.interface)
        report = check_feasibility(demo, robot, frame=args.frame, solver=args.solver)
        reports.append(report)
        if out is not None:
            target = out / path.name if len(files) > 1 else out
            save(report.with_joints(demo), target)
    if args.json:
        data = [r.to_dict() for r in reports]
        print(json.dumps(data if len(data) > 1 else data[0], indent=2))
    else:
        print(f"robot {robot.name}, frame {args.frame or robot.tool_frame}, solver {args.solver}")
        print(format_table(*summary_table(reports)))
    return 0 if all(r.feasible for r in reports) else EXIT_INFEASIBLE

"""``ifrecon export IN_DIR --format lerobot|robomimic -o OUT``: a training dataset."""

from __future__ import annotations

import argparse
from typing import Any

from ifrecon.cli.batch import Batch
from ifrecon.cli.common import (
    add_fail_fast_arg,
    add_force_arg,
    add_jobs_arg,
    add_json_arg,
    add_output_arg,
    add_reconstruction_args,
    claim,
    existing,
    in_workers,
    input_files,
    jobs_for,
    params_from,
    progress_bar,
)


def add_parser(sub: Any) -> None:
    """Register the command."""
    p = sub.add_parser(
        "export", help="lift demonstrations and export them for policy training",
        description="Lift every demonstration in IN_DIR (raw, the paper's algorithm, or "
        "kinematics-aware with --robot) and write a LeRobot v3-layout folder or a robomimic "
        "HDF5 file of (state, action) pairs with per-demo feasibility.",
    )
    p.add_argument("inputs", nargs="+", metavar="IN", help="demonstration files or directories")
    from ifrecon.io.exports import EXPORTERS

    p.add_argument("--format", required=True, choices=tuple(EXPORTERS),
                   help="; ".join(f"{k}: {e.description}" for k, e in EXPORTERS.items()))
    add_output_arg(p, "the dataset folder (lerobot) or HDF5 file (robomimic): a path, or "
                   "for these two an fsspec URL (s3://…, file://…; the remote extra)")
    p.add_argument("--lift", choices=("raw", "paper", "kinematic"), default=None,
                   help="default: kinematic with --robot, else paper")
    p.add_argument("--robot", metavar="xarm7|jaco2|NAME|FILE.toml",
                   help="the arm for the kinematics-aware lift and per-episode verdicts")
    p.add_argument("--task", default="", help="task label stored with the episodes "
                   "(default: the task each demonstration records, if any)")
    add_reconstruction_args(p)
    add_json_arg(p, "the summary")
    add_jobs_arg(p)
    add_force_arg(p)
    add_fail_fast_arg(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Execute the command."""
    from ifrecon.exceptions import BadInput
    from ifrecon.io import load
    from ifrecon.io.exports import EXPORTERS
    from ifrecon.learn.dataset import prepare_dataset

    params = params_from(args)
    files = input_files(args.inputs)
    inputs = [*args.inputs, args.interface]
    exporter = EXPORTERS[args.format]
    from ifrecon.io.remote import is_url

    if is_url(args.output) and not exporter.urls:
        raise BadInput(f"{args.output}: --format {args.format} is written to a local path; "
                       "a URL takes --format "
                       f"{' or '.join(k for k, e in EXPORTERS.items() if e.urls)}")
    claim(args.output, args, inputs, folder=exporter.folder, kind=exporter.kind)
    batch = Batch(files, "load", args.fail_fast, args.debug)
    demos = batch.collect(lambda path: load(path, args.interface))
    if not demos:
        batch.report()
        raise BadInput("no demonstration could be read; nothing exported")
    lift = args.lift or ("kinematic" if args.robot else "paper")
    with progress_bar(len(demos), f"{lift} lift", "demo") as step:
        ds = prepare_dataset(demos, robot=args.robot, lift=lift,  # type: ignore[arg-type]
                             task=args.task, params=params, progress=step,
                             jobs=jobs_for(args, files) if in_workers(args, files) else 1,
                             executor=args.executor, address=args.ray_address)
    given = existing(inputs)
    names: list[str] = []
    if args.robot:
        from ifrecon.robot.model import load_robot

        names = list(load_robot(args.robot).joint_names)
    out = EXPORTERS[args.format].write(ds, args.output, overwrite=args.force, inputs=given,
                                       robot_type=args.robot or "", joint_names=names)
    feasible = sum(1 for e in ds.episodes if e.feasible)
    if args.json:
        import json

        print(json.dumps({"output": str(out), "format": args.format, "lift": lift,
                          "episodes": len(ds.episodes), "frames": len(ds.states),
                          "feasible": feasible if args.robot else None,
                          "errors": [f.to_dict() for f in batch.failures]}, indent=2))
    else:
        verdict = f", {feasible}/{len(ds.episodes)} feasible on {args.robot}" if args.robot \
            else ""
        print(f"wrote {out}: {len(ds.episodes)} episodes, {len(ds.states)} frames "
              f"({lift} lift{verdict})")
    batch.report()
    return batch.status()

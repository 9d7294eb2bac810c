"""``ifrecon train IN… [--robot R] [--task TASK] [--out DIR]``: behaviour cloning on demos."""

from __future__ import annotations

import argparse
from typing import Any

from ifrecon.cli.batch import Batch
from ifrecon.cli.common import (
    add_fail_fast_arg,
    add_force_arg,
    add_json_arg,
    add_output_arg,
    add_reconstruction_args,
    claim,
    count,
    input_files,
    note,
    params_from,
    positive,
)

LIFT_CHOICES = ("raw", "paper", "kinematic")


def add_parser(sub: Any) -> None:
    """Register the command."""
    p = sub.add_parser(
        "train", help="train behaviour-cloning policies on raw and lifted demonstrations",
        description="For each lift (raw, the paper's, kinematics-aware with --robot) and each "
        "interface the demonstrations were recorded with: the leave-one-out MSE of the "
        "paper's Table 4, then a policy trained on all demonstrations, saved under --out. "
        "With --task naming a simulator task (and --robot), each policy is rolled out on the "
        "simulated arm and its sub-goal checks are printed beside the paper's.",
    )
    p.add_argument("inputs", nargs="+", metavar="IN", help="demonstration files or directories")
    p.add_argument("--robot", metavar="xarm7|jaco2|NAME|FILE.toml",
                   help="arm for the kinematics-aware lift, verdicts and rollouts")
    p.add_argument("--lift", nargs="+", choices=LIFT_CHOICES, default=None,
                   help="lifts to train on (default: all three with --robot, else raw paper)")
    p.add_argument("--task", default="", help="task label; a simulator task name "
                   "(pick-and-place, pour, peg-in-hole, stir, brush-hair, cut-food) also "
                   "rolls the policies out")
    p.add_argument("--epochs", type=positive, default=20, help="training epochs (paper: 20-100)")
    p.add_argument("--augment", type=count, default=4,
                   help="noise-perturbed copies per sample (0: plain cloning as the paper)")
    p.add_argument("--seed", type=count, default=0, help="random seed")
    p.add_argument("--no-holdout", action="store_true",
                   help="skip the leave-one-out scores (train the final policies only)")
    add_output_arg(p, "write the policies to DIR/<interface>_<lift>.pt", required=False,
                   metavar="DIR")
    add_json_arg(p, "the results")
    add_reconstruction_args(p)
    add_force_arg(p)
    add_fail_fast_arg(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Execute the command."""
    from pathlib import Path

    from ifrecon.exceptions import BadParameter
    from ifrecon.io import load
    from ifrecon.learn.bc import leave_one_out, train_dataset
    from ifrecon.learn.dataset import prepare_dataset
    from ifrecon.learn.evaluate import LearnResult, report
    from ifrecon.learn.policy_file import save_policy
    from ifrecon.sim.tasks import TASKS

    params = params_from(args)
    lifts = args.lift or (list(LIFT_CHOICES) if args.robot else ["raw", "paper"])
    if "kinematic" in lifts and not args.robot:
        raise BadParameter("--lift", "kinematic", "--robot as well (the lift checks the arm)")
    rollout_task = args.task if args.task in TASKS else None
    if rollout_task and not args.robot:
        note(f"ifrecon: note: --task {args.task} without --robot: no rollouts")
        rollout_task = None
    if args.output:
        claim(args.output, args, [*args.inputs, args.interface], folder=True)
    batch = Batch(input_files(args.inputs), "load", args.fail_fast, args.debug)
    demos = batch.collect(lambda path: load(path, args.interface))
    if not demos:
        batch.report()
        raise BadParameter("IN", args.inputs, "at least one readable demonstration")
    groups: dict[str, list[Any]] = {}
    for d in demos:
        groups.setdefault(d.interface.name, []).append(d)
    options = {"epochs": args.epochs, "seed": args.seed, "augment": args.augment}
    results = []
    policies: dict[str, Any] = {}
    for interface, group in groups.items():
        for lift in lifts:
            ds = prepare_dataset(group, robot=args.robot, lift=lift, task=args.task,
                                 params=params)
            res = LearnResult(args.task or "demos", interface, lift, len(group),
                              feasible=sum(1 for e in ds.episodes if e.feasible))
            if not args.no_holdout and len(ds.episodes) >= 2:
                res.mse = leave_one_out(ds, **options)
            policy = train_dataset(ds, **options)
            policy.meta.update(interface=interface, task=args.task, robot=args.robot or "")
            policies[f"{interface}_{lift}.pt"] = policy
            if rollout_task:
                from ifrecon.learn.rollout import rollout

                r = rollout(policy, rollout_task, args.robot)
                res.checks, res.limit_row = r.checks, r.limit_row
            results.append(res)
            note(f"{interface} / {lift}: {len(ds.episodes)} demos, {len(ds.states)} pairs"
                 + (f", {res.feasible} feasible on {args.robot}" if args.robot else ""))
    if args.output:
        from ifrecon.io.atomic import atomic_directory

        with atomic_directory(Path(args.output), "policies", overwrite=args.force) as stage:
            for name, policy in policies.items():
                save_policy(policy, stage / name)
    written = [str(Path(args.output) / name) for name in policies] if args.output else []
    if args.json:
        import dataclasses
        import json

        print(json.dumps({"robot": args.robot, "results": [dataclasses.asdict(r)
                                                            for r in results],
                          "policies": written,
                          "errors": [f.to_dict() for f in batch.failures]}, indent=2))
    else:
        print(report(results, args.robot or "no robot"))
        for path in written:
            print(f"wrote {path}")
    batch.report()
    return batch.status()

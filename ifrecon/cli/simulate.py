"""``ifrecon simulate``: write simulated interface-limited demonstrations."""

from __future__ import annotations

import argparse
from typing import Any

from ifrecon.cli.common import add_json_arg, add_output_arg, count, positive, progress_bar
from ifrecon.core.parallel import usable_cores
from ifrecon.core.table import format_table


def add_parser(sub: Any) -> None:
    """Register the command."""
    p = sub.add_parser(
        "simulate", help="simulate demonstrations of an ADL task through an interface",
        description="Teleoperate the arm through an interface model until N demonstrations "
        "succeed (at most 4N attempts, as the paper's 5 in 20) and write them as CSV files, "
        "with the task's obstacles as scene.toml beside them (each demonstration's '# scene:' "
        "names it, so view and reconstruct --robot use it).",
    )
    p.add_argument("--task", required=True,
                   help="pick-and-place, pour, peg-in-hole, stir, cut-food or brush-hair")
    p.add_argument("--interface", default="sip-puff", metavar="sip-puff|joystick|FILE.toml",
                   help="the interface the simulated operator uses")
    p.add_argument("--robot", default="xarm7", metavar="xarm7|jaco2|NAME|FILE.toml",
                   help="the arm")
    p.add_argument("-n", type=positive, default=5, help="successful demonstrations")
    add_output_arg(p, "folder to write the demonstrations to (created; replaced only with "
                   "--force when ifrecon wrote it)", metavar="DIR")
    p.add_argument("--seed", type=count, default=0, help="random seed")
    p.add_argument("--force", action="store_true",
                   help="replace an existing output folder that ifrecon wrote")
    p.add_argument("--keep-failures", action="store_true",
                   help="also write the failed attempts (failed_K.csv)")
    add_json_arg(p, "the attempts")
    p.add_argument("--jobs", "-j", type=positive, default=None, metavar="N",
                   help="worker processes for the attempts (default: every usable core; 1: "
                   "one after the other); the files are the same as one after the other")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Execute the command."""
    from dataclasses import replace

    from ifrecon.cli.common import claim
    from ifrecon.exceptions import BadParameter
    from ifrecon.io import save
    from ifrecon.io.atomic import atomic_directory
    from ifrecon.robot.scene import format_scene
    from ifrecon.sim.simulate import SCENE_FILE, run_protocol, scene_of

    if args.n < 1:
        raise BadParameter("n", args.n, "at least 1")
    final = claim(args.output, args, [args.interface, args.robot], folder=True)
    with progress_bar(4 * args.n, f"simulate {args.task}", "attempt") as step:
        result = (run_protocol(args.task, args.interface, args.robot, args.seed,
                               successes=args.n, max_attempts=4 * args.n, progress=step)
                  if (args.jobs or usable_cores()) == 1 else
                  _protocol_in_workers(args, args.jobs or usable_cores(), step))
    rows = []
    files: dict[str, Any] = {}
    for k, a in enumerate(result.attempts):
        name = "-"
        if a.success:
            name = f"demo_{sum(1 for n in files if n.startswith('demo_'))}.csv"
        elif args.keep_failures:
            name = f"failed_{k}.csv"
        if name != "-":
            files[name] = replace(a.demo, scene=SCENE_FILE)
        rows.append([str(k), "yes" if a.success else "no", f"{a.demo.duration:.1f}",
                     ", ".join(f"{q} {'✓' if v else '✗'}" for q, v in a.subgoals.items()),
                     a.fumble or "-", name])
    with atomic_directory(final, "simulated demonstrations", overwrite=args.force) as stage:
        (stage / SCENE_FILE).write_text(format_scene(
            scene_of(result.task, args.robot),
            f"The obstacles of the task {result.task} for {result.robot}, in its base frame "
            f"[m, rad]\n(written by ifrecon simulate; format: ifrecon.robot.scene)"),
            encoding="utf-8")
        for name, demo in files.items():
            save(demo, stage / name)
    ok = sum(1 for a in result.attempts if a.success)
    if args.json:
        import json

        print(json.dumps({"task": result.task, "interface": result.interface,
                          "robot": result.robot, "output": str(final),
                          "scene": str(final / SCENE_FILE), "attempts": [
                              {"attempt": int(r[0]), "success": r[1] == "yes",
                               "duration_s": a.demo.duration, "subgoals": dict(a.subgoals),
                               "mistake": a.fumble or None, "file": None if r[5] == "-"
                               else r[5]} for r, a in zip(rows, result.attempts)]}, indent=2))
        return 0
    print(format_table(["attempt", "success", "time [s]", "sub-goals", "mistake", "file"], rows,
                       title=f"{result.task} / {result.interface} / {result.robot}: "
                             f"{ok} of {len(result.attempts)} attempts succeeded"))
    print(f"wrote {final}")
    return 0


def _protocol_in_workers(args: argparse.Namespace, jobs: int, step: Any) -> Any:
    """:func:`~ifrecon.sim.simulate.run_protocol` with its attempts in ``jobs`` processes.

    Each attempt has its own seed (``protocol_seeds``), so it is the serial run's whatever
    process runs it. The attempts go in rounds (each of as many as successes are lacking, at
    least ``jobs``), kept in order up to the one that makes ``-n`` successes, as the serial
    run stops: at most ``jobs - 1`` attempts are simulated for nothing.
    """
    from ifrecon.cli.workers import WorkerError
    from ifrecon.core.batch import map as batch_map
    from ifrecon.core.interface import load_interface
    from ifrecon.exceptions import BadInput
    from ifrecon.robot.model import load_robot
    from ifrecon.sim.simulate import ProtocolResult, protocol_seeds, task

    iface = load_interface(args.interface)
    t = task(args.task, iface.name)
    robot = load_robot(args.robot)
    seeds = protocol_seeds(t, iface, args.seed, 4 * args.n)
    result = ProtocolResult(t.name, iface.name, robot.name)
    start = 0
    while start < len(seeds):
        # the serial run makes at least as many attempts as it lacks successes: a round of
        # that many (or of ``jobs``, if more) is never simulated for nothing but its rounding
        size = max(jobs, args.n - len(result.successes))
        for o in batch_map(_attempt, [(s,) for s in seeds[start:start + size]],
                           shared=(t, iface, robot), jobs=jobs, progress=step):
            if not o.ok:
                raise BadInput(o.message) if o.kind == "bad" else WorkerError(o.message)
            result.attempts.append(o.value)
            if len(result.successes) >= args.n:
                return result
        start += size
    return result


def _attempt(shared: tuple[Any, Any, Any], seed: Any) -> Any:
    """One attempt from its seed, in a worker: its IK stage built once per process."""
    from ifrecon.cli.workers import built
    from ifrecon.sim.simulate import run_attempt, simulator_ik

    t, iface, robot = shared
    ik = built(("simulate", robot.name), lambda: simulator_ik(robot))
    return run_attempt(t, iface, robot, seed, ik=ik)

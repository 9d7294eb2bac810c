"""``ifrecon check IN… --robot R``: can the arm execute these demonstrations?"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any, NamedTuple

from ifrecon.cli.batch import Batch
from ifrecon.cli.common import (
    EXIT_INFEASIBLE,
    add_fail_fast_arg,
    add_force_arg,
    add_jobs_arg,
    add_json_arg,
    add_solver_arg,
    claim,
    in_workers,
    input_files,
    jobs_for,
    require_distinct_names,
)
from ifrecon.cli.convert import INPUTS_HELP, add_recording_args
from ifrecon.cli.workers import built, run_episodes, run_in_workers
from ifrecon.core.table import format_table
from ifrecon.exceptions import BadInput
from ifrecon.io import file_format, load_trajectory
from ifrecon.io.remote import is_url, join, name_of, output_directory, save_output


def add_parser(sub: Any) -> None:
    """Register the command."""
    p = sub.add_parser(
        "check", help="check that a robot can execute demonstrations (joint limits, speed, "
        "singularities)",
        description="Track each demonstration's poses with the QP differential-IK stage and "
        "report whether the arm executes them within its joint position and velocity limits "
        "(with --scene: outside the obstacles). Exit status 0: all feasible; 3: some "
        "infeasible; 2: bad input.",
    )
    p.add_argument("inputs", nargs="+", metavar="IN", help=INPUTS_HELP)
    p.add_argument("--robot", required=True, metavar="xarm7|jaco2|NAME|FILE.toml",
                   help="a shipped robot, an example-robot-data name or a robot TOML file")
    p.add_argument("--frame", metavar="NAME",
                   help="frame the demonstration poses are of (default: the robot's tool frame)")
    p.add_argument("--scene", metavar="FILE",
                   help="obstacles (TOML or JSON): a row where the tool or a moving link is "
                   "inside one is a collision")
    p.add_argument("--interface", metavar="NAME|FILE.toml",
                   help="interface of files that do not record one (only needed to keep "
                   "their gripper and mode columns in --write-joints: a check needs poses only)")
    table = p.add_mutually_exclusive_group()
    table.add_argument("--table-height", type=float, default=0.0, metavar="M",
                       help="height [m] of the table plane the arm stands on, in the robot's "
                       "base frame: a link or the tool below it is a collision (default 0)")
    table.add_argument("--no-table", action="store_true",
                       help="no table plane (the arm mounted on a wheelchair, a wall…)")
    p.add_argument("--no-self-collision", action="store_true",
                   help="do not check contact between the arm's links, the tool and the base "
                   "(nor the table)")
    p.add_argument("--no-search", action="store_true",
                   help="judge the differential tracker alone: no path search before "
                   "calling a demonstration infeasible (faster, and less true)")
    add_recording_args(p, "each episode is checked")
    add_solver_arg(p)
    p.add_argument("--write-joints", "-o", "--output", dest="write_joints", metavar="OUT",
                   help="write each demonstration with its tracked joints (a file for one "
                   "input, else a directory; a path or an fsspec URL, the remote extra)")
    add_json_arg(p, "the reports")
    add_jobs_arg(p)
    add_force_arg(p)
    add_fail_fast_arg(p)
    p.add_argument("--server", metavar="URL", help="check on an ifrecon server (ifrecon serve) "
                   "with its warm models; the reports are printed as with --json")
    p.add_argument("--token", metavar="TOKEN", help="with --server: its bearer token")
    p.set_defaults(run=run)


def _run_on_server(args: argparse.Namespace) -> int:
    """``--server``: each file checked by an ifrecon server, the reports printed as JSON."""
    from ifrecon.client import Client
    from ifrecon.exceptions import ServiceError

    if args.scene or args.write_joints or args.topics or args.features or args.interface:
        raise BadInput("--server: --scene, --write-joints, --interface, --topics and "
                       "--features are not sent to a server; check those here")
    reports = []
    try:
        with Client(args.server, token=args.token) as client:
            for path in input_files(args.inputs):
                reports.append(client.check(
                    path, robot=args.robot, frame=args.frame, solver=args.solver,
                    search=not args.no_search, self_collision=not args.no_self_collision,
                    table=None if args.no_table else args.table_height))
    except ServiceError as err:
        if isinstance(err, BadInput) or err.status is not None:
            raise
        raise BadInput(f"--server {args.server}: {err}") from None  # unreachable: the URL
    print(json.dumps(reports if len(reports) > 1 else reports[0], indent=2))
    return 0 if all(r["feasible"] for r in reports) else EXIT_INFEASIBLE


def run(args: argparse.Namespace) -> int:
    """Execute the command."""
    if args.server:
        return _run_on_server(args)
    if args.token:
        raise BadInput("--token is for --server")
    from ifrecon.feasibility.check import summary_table
    from ifrecon.robot.model import load_robot

    robot = load_robot(args.robot)
    if args.frame:
        robot.frame_id(args.frame)
    scene = None
    if args.scene:
        from ifrecon.robot.scene import ClearanceModel, load_scene

        scene = ClearanceModel(robot, load_scene(args.scene), args.frame)
    episodic = bool(args.topics or args.features)
    files = [Path(p) for p in args.inputs] if episodic else input_files(args.inputs)
    out: Any = None  # a local path, or an fsspec URL as given
    if args.write_joints:
        out = args.write_joints if is_url(args.write_joints) else Path(args.write_joints)
    if episodic and out is not None:
        raise BadInput("--write-joints with --topics or --features: convert the recording "
                       "first (ifrecon convert IN -o OUT …), then check OUT --write-joints")
    many = len(files) > 1
    if out is not None:
        if many and Path(name_of(out)).suffix.lower() in (".csv", ".npz"):
            raise BadInput(f"{out}: several inputs, so --write-joints must name a directory")
        if many:
            require_distinct_names(files, "--write-joints DIR")
        if not many:
            file_format(Path(name_of(out)) if is_url(out) else out)
        claim(out, args, [*args.inputs, args.interface, args.scene], folder=many)
    batch = Batch([] if episodic else files, "check", args.fail_fast, args.debug,
                  unit="episode" if episodic else "file", many=many or None)
    reports: list[Checked] = []

    options = Options.of(args, out is not None)

    def check_one(path: Path) -> tuple[Checked, Any]:
        return check_file(path, robot, scene, options)

    def check_recording(path: Path) -> None:
        """Each episode of a bag (--topics) or a LeRobot dataset (--features), checked."""
        from ifrecon.cli.convert import recording_episodes

        if not many:
            episodes = recording_episodes(str(path), args.topics, robot, args.frame,
                                          args.interface, args.features)
        else:
            batch.files.append(path)
            episodes = []
            with batch.each(path):
                episodes = recording_episodes(str(path), args.topics, robot, args.frame,
                                              args.interface, args.features)
                batch.files.remove(path)
        run_episodes(batch, episodes, _check_episode, [(d, options) for d in episodes], args,
                     lambda _, checked: reports.append(checked), shared=(robot, scene))

    def check_all(folder: str | None) -> None:
        if not episodic and in_workers(args, files):
            tasks = [(str(p), options, None if out is None else str(
                join(folder, p.name) if folder is not None else out)) for p in files]
            run_in_workers(batch, files, _check_in_worker, tasks, jobs_for(args, files),
                           lambda path, checked: reports.append(checked),
                           shared=(robot, scene), executor=args.executor,
                           address=args.ray_address)
            return
        if episodic:
            for path in files:
                check_recording(path)
            return
        for path in batch:
            with batch.each(path):
                checked, written = check_one(path)
                if out is not None:
                    save_joints(written, join(folder, path.name) if folder is not None
                                else out, args.force)
                del written
                reports.append(checked)

    if out is not None and many:
        with output_directory(out, "demonstrations with tracked joints",
                              overwrite=args.force) as stage:
            check_all(stage)
            batch.require_some()
    else:
        check_all(None)
    if args.json:
        data = [r.data for r in reports] + [f.to_dict() for f in batch.failures]
        print(json.dumps(data if many or len(data) != 1 else data[0], indent=2))
    else:
        print(f"robot {robot.name}, frame {args.frame or robot.tool_frame}, solver {args.solver}")
        if reports:
            print(format_table(summary_table([])[0], [r.row for r in reports]))
    batch.report()
    return batch.status(0 if all(r.feasible for r in reports) else EXIT_INFEASIBLE)


class Options(NamedTuple):
    """What a check of one file needs of the command line (picklable, for workers)."""

    robot: str
    frame: str | None
    scene: str | None
    interface: str | None
    solver: str
    search: bool
    self_collision: bool
    table: float | None
    json: bool
    write: bool
    force: bool

    @classmethod
    def of(cls, args: argparse.Namespace, write: bool) -> Options:
        """The options of ``args``."""
        return cls(args.robot, args.frame, args.scene, args.interface, args.solver,
                   not args.no_search, not args.no_self_collision,
                   None if args.no_table else args.table_height, args.json, write, args.force)


def check_demo(demo: Any, robot: Any, scene: Any, o: Options) -> Any:
    """``check_feasibility`` of one trajectory with the command line's options."""
    from ifrecon.feasibility.check import check_feasibility

    return check_feasibility(demo, robot, frame=o.frame, solver=o.solver, scene=scene,
                             search_paths=o.search, self_collision=o.self_collision,
                             table=o.table)


def check_file(path: Path, robot: Any, scene: Any, o: Options) -> tuple[Checked, Any]:
    """What is printed of ``path``'s report, and the trajectory to write (or None).

    The rest of the report (an hour's errors and speeds, ≈ 30 MB) is let go here, before
    anything is written.
    """
    demo = load_trajectory(path, o.interface, keep_all=o.write)
    report = check_demo(demo, robot, scene, o)
    checked, joints, name = Checked.of(report, o.json), report.joints, report.robot
    del report
    return checked, demo.with_(joints=joints, robot=name) if o.write else None


def _check_in_worker(shared: tuple[Any, Any] | None, path: str, o: Options,
                     target: str | None) -> Checked:
    """One file checked, and its joints written to ``target``, in a worker.

    ``shared`` is the parent's robot and scene (a forked worker), or None (a Ray worker
    builds its own, once: :func:`~ifrecon.cli.workers.built`).
    """
    robot, scene = shared if shared is not None else built(
        ("check", o.robot, o.scene, o.frame), lambda: _models(o))
    checked, written = check_file(Path(path), robot, scene, o)
    if target is not None:
        save_joints(written, target, o.force)
    return checked


def _check_episode(shared: tuple[Any, Any] | None, episode: Any, o: Options) -> Checked:
    """One episode of a recording read and checked, in a worker.

    ``episode`` is one of :func:`~ifrecon.cli.convert.recording_episodes` (the worker reads
    it); ``shared`` as :func:`_check_in_worker`.
    """
    from ifrecon.cli.convert import read_episode

    robot, scene = shared if shared is not None else built(
        ("check", o.robot, o.scene, o.frame), lambda: _models(o))
    return Checked.of(check_demo(read_episode(episode, robot, o.frame), robot, scene, o),
                      o.json)


def _models(o: Options) -> tuple[Any, Any]:
    """The robot and the scene's clearance model of the options."""
    from ifrecon.robot.model import load_robot

    robot = load_robot(o.robot)
    scene = None
    if o.scene:
        from ifrecon.robot.scene import ClearanceModel, load_scene

        scene = ClearanceModel(robot, load_scene(o.scene), o.frame)
    return robot, scene


class Checked(NamedTuple):
    """What ``check`` prints of one report.

    Attributes:
        feasible: The verdict.
        row: Its row of the summary table.
        data: ``FeasibilityReport.to_dict()`` (with ``--json``), else an empty dict.
    """

    feasible: bool
    row: list[str]
    data: dict[str, Any]

    @classmethod
    def of(cls, report: Any, as_json: bool) -> Checked:
        """The row (and with ``as_json`` the dict) of ``report``."""
        from ifrecon.feasibility.check import summary_table

        (row,) = summary_table([report])[1]
        return cls(report.feasible, row, report.to_dict() if as_json else {})


def save_joints(demo: Any, target: str | Path, force: bool) -> None:
    """Write the demonstration with its tracked joints (to a path, or an fsspec URL).

    What the report freed goes back to the system first: the writer's threads allocate in
    arenas of their own and cannot reuse it. An hour's write then stays about 8 MB below the
    check's own peak (in-process, 4 runs), where it came within 1-2 MB of it and, in two of
    seven fresh processes, 10 MB over.
    """
    from ifrecon.core.heap import release_freed_memory

    release_freed_memory()
    save_output(demo, target, overwrite=force)

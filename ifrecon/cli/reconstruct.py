"""``ifrecon reconstruct IN -o OUT``: lift demonstrations and write them."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any, NamedTuple

from ifrecon.cli.batch import Batch
from ifrecon.cli.common import (
    EXIT_INFEASIBLE,
    add_fail_fast_arg,
    add_force_arg,
    add_jobs_arg,
    add_json_arg,
    add_output_arg,
    add_reconstruction_args,
    add_solver_arg,
    claim,
    in_workers,
    input_files,
    jobs_for,
    params_from,
)
from ifrecon.cli.convert import (
    INPUT_HELP,
    add_recording_args,
    episode_output,
    read_episode,
    recording_episodes,
)
from ifrecon.cli.workers import built, run_episodes, run_in_workers
from ifrecon.core.demonstration import Demonstration
from ifrecon.exceptions import BadInput
from ifrecon.io import file_format, load
from ifrecon.io.feature_map import load_feature_map
from ifrecon.io.lerobot_lifted import (
    LiftedEpisode,
    LiftedPart,
    check_liftable,
    finish_lifted_dataset,
    part_path,
    write_lifted_part,
)
from ifrecon.io.remote import is_url, join, name_of, output_directory, save_output
from ifrecon.lift.reconstruction import reconstruct


class Lifted(NamedTuple):
    """What ``reconstruct`` writes and prints of one input.

    Attributes:
        demo: The lifted demonstration.
        summary: Its summary: ``Reconstruction.to_dict()`` with ``--json``, else its text.
        infeasible: With ``--robot``: the arm cannot execute the raw or the lifted demo.
    """

    demo: Demonstration
    summary: dict[str, Any] | str
    infeasible: bool


def add_parser(sub: Any) -> None:
    """Register the command."""
    p = sub.add_parser(
        "reconstruct", help="lift demonstrations into the full control space",
        description="Lift a demonstration (or every .csv/.npz in a directory) with the paper's "
        "Algorithms 1-4 and write the lifted demonstration(s).",
    )
    p.add_argument("input", metavar="IN", help=INPUT_HELP)
    add_output_arg(p, "output file (.csv or .npz), or a directory when IN is one")
    add_reconstruction_args(p)
    p.add_argument("--robot", metavar="xarm7|jaco2|NAME|FILE.toml",
                   help="make the lift kinematics-aware: every merge is tracked on this arm and "
                   "accepted, split or rejected; OUT gets the joint angles that execute it")
    p.add_argument("--frame", metavar="NAME",
                   help="with --robot: frame the demonstration poses are of (default: tool)")
    p.add_argument("--scene", metavar="FILE",
                   help="with --robot: obstacles (TOML or JSON); merges must keep clearance δ "
                   "(default: the scene file a demonstration's '# scene:' names, as ifrecon "
                   "simulate writes)")
    add_solver_arg(p, "with --robot: ")
    add_recording_args(p, "each episode is lifted (OUT: a file for one episode; else, of a "
                       "bag, a folder of episode_000.csv, …, of a LeRobot dataset, a LeRobot "
                       "dataset with the input's features, the mapped ones lifted)")
    add_json_arg(p, "the summaries")
    add_jobs_arg(p)
    add_force_arg(p)
    add_fail_fast_arg(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Execute the command."""
    params = params_from(args)
    if (args.frame or args.scene) and not args.robot:
        raise BadInput("--frame and --scene need --robot")
    robot = None
    if args.robot:
        from ifrecon.robot.model import load_robot

        robot = load_robot(args.robot)
        if args.frame:
            robot.frame_id(args.frame)
    scene = None
    if args.scene:
        from ifrecon.robot.scene import load_scene

        scene = load_scene(args.scene)
    if args.topics or args.features:
        return _run_recording(args, params, robot, scene)
    files = input_files([args.input])
    many = Path(args.input).is_dir()
    out: Any = args.output if is_url(args.output) else Path(args.output)  # a URL: fsspec's
    if many and Path(name_of(out)).suffix.lower() in (".csv", ".npz"):
        raise BadInput(f"{out}: IN is a directory, so OUT must be a directory, not a file")
    if not many:
        file_format(Path(name_of(out)) if is_url(out) else out)
    claim(out, args, [args.input, args.interface, args.scene], folder=many)
    batch = Batch(files, "reconstruct", args.fail_fast, args.debug)
    summaries: list[dict[str, Any]] = []
    infeasible: list[str] = []  # with --robot: inputs whose raw or lifted demo the arm fails

    options = LiftOptions(args.robot, args.scene, args.interface, args.frame, args.solver,
                          params, args.json, args.force)

    def record(path: Path, target: str, summary: dict[str, Any] | str, bad: bool,
               folder: str | None) -> None:
        if bad:
            infeasible.append(str(path))
        if isinstance(summary, dict):
            summaries.append({"input": str(path)} | summary | {"output": str(target)})
        else:
            print(summary)
            print(f"lifted {path}\n" if folder is not None else f"wrote {target}\n")

    def lift_all(folder: str | None) -> None:
        if folder is not None and in_workers(args, files):
            tasks = [(str(p), options, join(folder, p.name)) for p in files]
            run_in_workers(batch, files, _lift_in_worker, tasks, jobs_for(args, files),
                           lambda path, r: record(path, join(out, path.name), r[0], r[1],
                                                  folder),
                           shared=(robot, scene), executor=args.executor,
                           address=args.ray_address)
            return
        for path in batch:
            with batch.each(path):
                # the raw demonstration and the rest of the reconstruction are gone by now:
                # only the lifted one is in memory while it is written
                lifted = lift_file(path, robot, scene, options)
                target = join(out, path.name) if folder is not None else str(out)
                save_output(_rebased(lifted.demo, target), join(folder, path.name)
                            if folder is not None else out, overwrite=args.force)
                record(path, target, lifted.summary, lifted.infeasible, folder)
                del lifted

    if many:
        with output_directory(out, "lifted demonstrations", overwrite=args.force) as stage:
            lift_all(stage)
            batch.require_some()
        if not args.json:  # only now is anything written
            print(f"wrote {out} ({len(batch.files) - len(batch.failures)} files)")
    else:
        lift_all(None)
    if args.json:
        entries = summaries + [f.to_dict() for f in batch.failures]
        print(json.dumps(entries if many else entries[0], indent=2))
    batch.report()
    if infeasible:  # written, and said: exit 3, as `check` does (the summaries say why)
        print(f"ifrecon reconstruct: the arm cannot execute {len(infeasible)} of the "
              "demonstrations as written (raw or lifted): see 'robot' above; exit status 3",
              file=sys.stderr)
    return batch.status(EXIT_INFEASIBLE if infeasible else 0)


class LiftOptions(NamedTuple):
    """What lifting one file needs of the command line (picklable, for workers)."""

    robot: str | None
    scene: str | None
    interface: str | None
    frame: str | None
    solver: str
    params: Any
    json: bool
    force: bool


def lift_file(path: Path, robot: Any, scene: Any, o: LiftOptions) -> Lifted:
    """One input lifted, and all that is written or printed of it.

    With a robot and no ``scene``, the scene the demonstration's metadata names is used.
    """
    demo = load(path, o.interface)
    if robot is not None and scene is None and isinstance(demo, Demonstration) and demo.scene:
        from ifrecon.robot.scene import load_scene, recorded_scene

        scene = load_scene(recorded_scene(demo))  # type: ignore[arg-type]
    rec = reconstruct(demo, params=o.params, robot=robot, scene=scene, frame=o.frame,
                      solver=o.solver)
    bad = rec.feasibility is not None and not (rec.feasibility.feasible
                                               and rec.raw_feasibility.feasible)
    return Lifted(rec.demo, rec.to_dict() if o.json else str(rec), bad)


def _lift_in_worker(shared: tuple[Any, Any] | None, path: str, o: LiftOptions,
                    target: str) -> tuple[Any, bool]:
    """One file lifted and written to ``target`` in a worker: (summary, infeasible).

    ``shared`` is the parent's robot and scene (a forked worker), or None (a Ray worker
    builds its own, once: :func:`~ifrecon.cli.workers.built`).
    """
    robot, scene = shared if shared is not None else built(
        ("reconstruct", o.robot, o.scene), lambda: _models(o))
    lifted = lift_file(Path(path), robot, scene, o)
    save_output(_rebased(lifted.demo, target), target, overwrite=o.force)
    return lifted.summary, lifted.infeasible


def _rebased(demo: Demonstration, target: str | Path) -> Demonstration:
    """``demo`` with its ``# scene:`` relative to the folder of ``target``, where it is saved.

    At a URL the scene stays on this machine: its absolute path is recorded.
    """
    from dataclasses import replace

    from ifrecon.robot.scene import rebased_scene

    if is_url(target):
        value = demo.scene
        if value and demo.source and not Path(value).is_absolute():
            value = str((Path(demo.source).parent / value).resolve())
    else:
        value = rebased_scene(demo.scene, demo.source, target)
    return demo if value == demo.scene else replace(demo, scene=value)


def _models(o: LiftOptions) -> tuple[Any, Any]:
    """The robot and the scene of the options (None for those not given)."""
    robot = scene = None
    if o.robot:
        from ifrecon.robot.model import load_robot

        robot = load_robot(o.robot)
    if o.scene:
        from ifrecon.robot.scene import load_scene

        scene = load_scene(o.scene)
    return robot, scene


def _run_recording(args: argparse.Namespace, params: Any, robot: Any, scene: Any) -> int:
    """Lift each episode of a bag (--topics) or a LeRobot dataset (--features) and write them.

    The episodes run as tasks of :func:`~ifrecon.cli.workers.run_episodes` (``--jobs``).
    Into a folder (``episode_000.csv``, …) each worker writes its episode, and one that
    fails is reported while the rest are written (the batch rules). One file, or a LeRobot
    dataset with the input's features (:mod:`ifrecon.io.lerobot_lifted`), needs every
    episode: one that fails stops the command with nothing written. A dataset's workers
    write each episode as a part of its stage (a folder beside OUT, or at OUT's URL), which
    this process merges at the end one episode at a time: no process holds the dataset.
    """
    out: Any = args.output if is_url(args.output) else Path(args.output)  # a URL: fsspec's
    inputs = [args.input, args.topics, args.features, args.interface, args.scene]
    single = episode_output(out, args, inputs)
    as_dataset = bool(args.features) and not single
    if as_dataset:  # refused now, not after the lift
        check_liftable(args.input, load_feature_map(args.features), robot is not None)
    episodes = recording_episodes(args.input, args.topics, robot, args.frame, args.interface,
                                  args.features)
    if not episodes[0].lifts:
        raise BadInput(f"{episodes[0].source}: no control mode and gripper read (the map "
                       "gives none): lifting needs them; check and view take poses alone")
    if single and len(episodes) > 1:
        raise BadInput(f"{args.input}: holds {len(episodes)} episodes; -o {out} names one "
                       "file: give a folder instead")
    whole = single or as_dataset  # a file or a dataset: one episode failed, none written
    options = LiftOptions(args.robot, args.scene, args.interface, args.frame, args.solver,
                          params, args.json, args.force)
    batch = Batch([], "reconstruct", args.fail_fast or whole, args.debug, unit="episode")
    summaries: list[Any] = []
    back: list[Demonstration] = []  # the one file's lifted episode
    parts: list[LiftedPart] = []  # a dataset's episodes, written by the workers
    infeasible = 0

    def record(episode: Any, target: str, r: EpisodeLift) -> None:
        nonlocal infeasible
        infeasible += r.infeasible
        if r.lifted is not None:
            back.append(r.lifted)
        if r.part is not None:
            parts.append(r.part)
        summaries.append({"input": episode.source} | r.summary | {"output": target}
                         if isinstance(r.summary, dict) else r.summary)

    def lift_all(stage: str | None) -> None:
        targets = [str(out) if whole else join(out, f"episode_{k:03d}.csv")
                   for k in range(len(episodes))]
        tasks: list[tuple[Any, ...]]
        if as_dataset:  # each worker writes its episode's part of the dataset's stage
            assert stage is not None
            tasks = [(d, options, None, (k, part_path(stage, k)))
                     for k, d in enumerate(episodes)]
        else:
            tasks = [(d, options, None if stage is None else join(stage, name_of(t)), None)
                     for d, t in zip(episodes, targets, strict=True)]
        by_name = {str(d.source): (d, t) for d, t in zip(episodes, targets, strict=True)}
        run_episodes(batch, episodes, _lift_episode, tasks, args,
                     lambda name, r: record(*by_name[str(name)], r), shared=(robot, scene))

    if as_dataset:
        with output_directory(out, "lifted lerobot dataset", overwrite=args.force) as stage:
            lift_all(stage)
            finish_lifted_dataset(args.input, load_feature_map(args.features), parts, stage,
                                  lift="paper" if robot is None else "kinematic")
    elif single:
        lift_all(None)
        save_output(back[0], out, overwrite=args.force)
    else:
        with output_directory(out, "lifted demonstrations of a recording",
                              overwrite=args.force) as stage:
            lift_all(stage)
            batch.require_some()
    written = len(episodes) - len(batch.failures)
    if args.json:
        entries = summaries + [f.to_dict() for f in batch.failures]
        print(json.dumps(entries if len(entries) > 1 else entries[0], indent=2))
    else:
        for text in summaries:
            print(text)
        print(f"wrote {out} ({written} episode{'s' if written > 1 else ''})")
    batch.report()
    if infeasible:
        print(f"ifrecon reconstruct: the arm cannot execute {infeasible} of the episodes as "
              "written (raw or lifted): see 'robot' above; exit status 3", file=sys.stderr)
    return batch.status(EXIT_INFEASIBLE if infeasible else 0)


class EpisodeLift(NamedTuple):
    """What a worker gives back of one episode it lifted.

    Attributes:
        summary: ``Reconstruction.to_dict()`` with ``--json``, else its text.
        infeasible: With a robot: the arm cannot execute the raw or the lifted episode.
        feasible: With a robot: whether it executes the lifted one; else None.
        lifted: The lifted demonstration when the parent writes it (one file); None when the
            worker wrote it.
        part: Of a dataset's episode: the part the worker wrote of it; else None.
    """

    summary: dict[str, Any] | str
    infeasible: bool
    feasible: bool | None
    lifted: Demonstration | None
    part: LiftedPart | None


def _lift_episode(shared: tuple[Any, Any] | None, episode: Any, o: LiftOptions,
                  target: str | None, part: tuple[int, str] | None) -> EpisodeLift:
    """One episode of a recording read and lifted in a worker; written to ``target`` if given.

    ``episode`` is one of :func:`~ifrecon.cli.convert.recording_episodes` (the worker reads
    it). ``part``: of a LeRobot dataset written lifted, the episode's index in the output and
    where its part goes (:func:`~ifrecon.io.lerobot_lifted.write_lifted_part`). ``shared`` is
    the parent's robot and scene (a forked worker), or None (a Ray worker builds its own,
    once: :func:`~ifrecon.cli.workers.built`).
    """
    robot, scene = shared if shared is not None else built(
        ("reconstruct", o.robot, o.scene), lambda: _models(o))
    demo = read_episode(episode, robot, o.frame)
    rec = reconstruct(demo, params=o.params, robot=robot, scene=scene, frame=o.frame,
                      solver=o.solver)
    bad = rec.feasibility is not None and not (rec.feasibility.feasible
                                               and rec.raw_feasibility.feasible)
    feasible = None if rec.feasibility is None else rec.feasibility.feasible
    summary = rec.to_dict() if o.json else str(rec)
    if part is not None:
        k, where = part
        written = write_lifted_part(episode, LiftedEpisode(demo, rec.demo, rec.source_rows,
                                                           feasible), k, where, robot is not None)
        return EpisodeLift(summary, bad, feasible, None, written)
    if target is not None:
        save_output(rec.demo, target, overwrite=o.force)
        return EpisodeLift(summary, bad, feasible, None, None)
    return EpisodeLift(summary, bad, feasible, rec.demo, None)

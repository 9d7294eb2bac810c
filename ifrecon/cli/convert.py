"""``ifrecon convert IN -o OUT``: a recording's episodes as demonstrations.

A ROS bag read through a topic map (``--topics``), or a LeRobot dataset through a feature
map (``--features``).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ifrecon.cli.common import add_force_arg, claim, note
from ifrecon.exceptions import BadInput

FORMATS = ("csv", "npz")
INPUT_HELP = ("a demonstration file (.csv, .npz) or a directory of them; a ROS bag (.bag, a ROS 2 "
              "bag folder, .db3, .mcap: with --topics) or a LeRobot v3 dataset folder (with "
              "--features)")
"""What IN may be (ifrecon.io.formats.READERS; a test keeps the two in step)."""
INPUTS_HELP = INPUT_HELP.replace("a demonstration file", "demonstration files").replace(
    "a ROS bag", "ROS bags").replace("a LeRobot v3 dataset folder", "LeRobot v3 datasets")


def add_parser(sub: Any) -> None:
    """Register the command."""
    p = sub.add_parser(
        "convert", help="read a ROS bag (ROS 1, ROS 2 sqlite3 or MCAP) or a LeRobot dataset "
        "into demonstrations",
        description="Read a ROS 1 .bag, a ROS 2 bag folder, or a .db3 or .mcap file through a "
        "topic map (TOML: which topic gives the pose, gripper, mode, joints) and write its "
        "episodes as demonstrations, resampled onto one grid: positions, joints and the "
        "gripper linearly, orientations by SLERP, the mode held from its last message. Or "
        "read a LeRobot v3 dataset's episodes through a feature map (which features hold "
        "them). Exit status 0: written; 2: bad input.",
    )
    p.add_argument("input", metavar="IN", help="the bag (a .bag/.db3/.mcap file or a ROS 2 "
                   "bag folder) or a LeRobot v3 dataset folder")
    p.add_argument("-o", "--output", required=True, metavar="OUT",
                   help="a .csv or .npz file for a bag of one episode, else a folder "
                   "(episode_000.csv, …)")
    add_recording_args(p, "its episodes are written")
    p.add_argument("--robot", metavar="xarm7|jaco2|NAME|FILE.toml",
                   help="the arm whose joint states the bag records (needed with 'joints' in "
                   "the map; without 'pose' the pose is its forward kinematics)")
    p.add_argument("--frame", metavar="NAME",
                   help="with --robot and no pose topic: the frame whose pose to compute "
                   "(default: the robot's tool frame)")
    p.add_argument("--interface", metavar="NAME|FILE.toml",
                   help="the interface the recording used (overrides the map's)")
    p.add_argument("--format", choices=FORMATS, default="csv",
                   help="the files' format in an output folder (default csv)")
    add_force_arg(p)
    p.set_defaults(run=run)


def recording_episodes(source: str, topics_file: str | None, robot: Any, frame: str | None,
                       interface: str | None, features_file: str | None = None) -> list[Any]:
    """The episodes of a bag (``topics_file``) or a LeRobot dataset (``features_file``).

    Each is a :class:`~ifrecon.io.bag_format.BagEpisode` or a
    :class:`~ifrecon.io.lerobot_dataset.DatasetEpisode`: its name (``source``), its length
    and how to read it, not its samples; :func:`read_episode` reads one (in a worker, or here
    one at a time), so that no process holds the whole recording. ``robot`` is a loaded
    robot or None.
    """
    from ifrecon.io.lerobot_dataset import is_lerobot_dataset

    dataset = is_lerobot_dataset(source)
    if dataset and features_file is None:
        raise BadInput(f"{source}: a LeRobot dataset; give --features MAP.toml (which "
                       "features hold the pose, gripper, mode and joints)")
    if not dataset and topics_file is None:
        raise BadInput(f"{source}: give --topics MAP.toml for a ROS bag (or --features for a "
                       "LeRobot dataset folder, which has a meta/info.json)")
    forward = _forward(robot, frame)
    name = robot.name if robot is not None else None
    if dataset:
        from ifrecon.io.feature_map import load_feature_map
        from ifrecon.io.lerobot_dataset import lerobot_episodes

        assert features_file is not None
        return list(lerobot_episodes(source, load_feature_map(features_file),
                                     interface=interface, forward=forward, robot=name))
    from ifrecon.io.bag_format import bag_episodes
    from ifrecon.io.topic_map import load_topic_map

    assert topics_file is not None
    return list(bag_episodes(source, load_topic_map(topics_file), interface=interface,
                             joint_names=None if robot is None else list(robot.joint_names),
                             forward=forward, robot=name))


def _forward(robot: Any, frame: str | None) -> Any:
    """The robot's forward kinematics of ``frame`` (checked), or None without a robot."""
    if robot is None:
        return None
    robot.frame_id(frame)

    def forward(angles: Any) -> Any:
        return robot.poses(angles, frame)
    return forward


def read_episode(episode: Any, robot: Any, frame: str | None) -> Any:
    """One episode of :func:`recording_episodes` read, with ``robot``'s kinematics if given."""
    return episode.read(_forward(robot, frame))


def load_robot_arg(robot_name: Any) -> Any:
    """A robot of its name or TOML path (a loaded robot as it is), or None."""
    if robot_name is None or not isinstance(robot_name, str):
        return robot_name
    from ifrecon.robot.model import load_robot

    return load_robot(robot_name)


def add_recording_args(p: argparse.ArgumentParser, what: str) -> None:
    """``--topics`` or ``--features``: the input is a bag or a LeRobot dataset."""
    group = p.add_mutually_exclusive_group()
    group.add_argument("--topics", metavar="MAP.toml",
                       help=f"IN is a ROS bag, read through this topic map (README, 'ROS "
                       f"bags'): {what}")
    group.add_argument("--features", metavar="MAP.toml",
                       help=f"IN is a LeRobot v3 dataset, read through this feature map "
                       f"(README, 'LeRobot datasets'): {what}")


def episode_output(out: Path | str, args: argparse.Namespace, inputs: list[str | None]
                   ) -> bool:
    """Claim ``out`` for a recording's episodes; True when it names one file (.csv/.npz).

    A bag's single file read from its ROS 2 folder makes the folder an input too: nothing
    is written into a bag. ``out`` may be an fsspec URL.
    """
    from ifrecon.io.remote import name_of

    single = Path(name_of(out)).suffix.lower() in (".csv", ".npz")
    folders = []
    for name in inputs:
        try:
            p = Path(name) if name else None
            if p is not None and p.is_file() and (p.parent / "metadata.yaml").is_file():
                folders.append(str(p.parent))
        except (OSError, ValueError):
            pass
    claim(out, args, [*inputs, *folders], folder=not single)
    return single


def write_episodes(source: str, episodes: list[Any], out: Path | str, single: bool, fmt: str,
                   force: bool, what: str, read: Any = None) -> None:
    """Write a recording's episodes: one file, or a folder of ``episode_000.<fmt>`` and on.

    ``episodes`` are demonstrations, or what ``read`` makes one of (read one at a time, as
    each is written). ``out`` may be an fsspec URL (:mod:`ifrecon.io.remote`).
    """
    from ifrecon.io.remote import join, output_directory, save_output

    def demo(k: int) -> Any:
        return episodes[k] if read is None else read(episodes[k])
    if single:
        if len(episodes) > 1:
            raise BadInput(f"{source}: holds {len(episodes)} episodes; -o {out} names one "
                           "file: give a folder instead")
        save_output(demo(0), out, overwrite=force)
        return
    with output_directory(out, what, overwrite=force) as stage:
        for k in range(len(episodes)):
            save_output(demo(k), join(stage, f"episode_{k:03d}.{fmt}"))


def run(args: argparse.Namespace) -> int:
    """Execute the command."""
    from ifrecon.io.remote import is_url

    out: Any = args.output if is_url(args.output) else Path(args.output)  # a URL: fsspec's
    single = episode_output(out, args, [args.input, args.topics, args.features,
                                        args.interface])
    robot = load_robot_arg(args.robot)
    episodes = recording_episodes(args.input, args.topics, robot, args.frame, args.interface,
                                  args.features)
    write_episodes(args.input, episodes, out, single, args.format, args.force,
                   "demonstrations converted from a recording",
                   read=lambda e: read_episode(e, robot, args.frame))
    total = sum(len(d) for d in episodes)
    where = str(out) if single else f"{out}/"
    note(f"{args.input}: {len(episodes)} episode{'s' if len(episodes) > 1 else ''}, "
         f"{total} samples → {where}")
    return 0

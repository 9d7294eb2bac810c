"""Back to the robot: a dataset's executable joint trajectories, for a controller to run.

Each episode's joints [rad] and times [s] — those the kinematics-aware lift found the arm
executes within its limits (retimed where the check retimed them), or those a recording or
``check --write-joints`` gave — are written two ways:

* :func:`to_joint_trajectory_bag`: a ROS 2 bag folder (sqlite3, rosbags' writer) with one
  ``trajectory_msgs/msg/JointTrajectory`` message per episode on ``/joint_trajectory``, as a
  ``FollowJointTrajectory`` controller takes it: the robot's ``joint_names``, and a point a
  sample with ``positions`` [rad], ``velocities`` [rad/s] (central differences, 0 at the
  first and last point, where the path starts and ends at rest) and ``time_from_start``
  (from the episode's first sample). Episode k's message is recorded at k seconds, its
  header stamped 0 (start on receipt).
* :func:`to_joint_csv`: a folder of ``episode_000.csv``, … with a header ``time`` and the
  joint names, a row a sample: time [s] from the first sample and angles [rad], each float
  written so that it reads back bit for bit — what a vendor SDK's streaming loop reads.

An episode without joints is refused naming it: export with ``--robot`` (the lift then gives
the joints) or from files that record them. Folders are written atomically; an existing
output is replaced only with ``overwrite=True`` and only when ifrecon wrote it.
"""

from __future__ import annotations

import shutil
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ifrecon.core.dataset import Dataset, Episode
from ifrecon.exceptions import BadInput, MissingDependency
from ifrecon.io.atomic import atomic_directory
from ifrecon.io.lerobot import episode_sources
from ifrecon.io.ownership import claim_output

F64 = NDArray[np.float64]
TOPIC = "/joint_trajectory"
MSGTYPE = "trajectory_msgs/msg/JointTrajectory"


def _joints(e: Episode, k: int, names: Sequence[str]) -> tuple[F64, F64]:
    """Episode ``k``'s times from 0 [s] (N,) and joints [rad] (N, nv), or BadInput."""
    if e.demo.joints is None:
        name = e.source or e.task or "no source"
        raise BadInput(f"joint trajectory export: episode {k} ({name}) has no joint angles; "
                       "export with --robot (the kinematics-aware lift gives them) or from "
                       "files that record them")
    joints = np.asarray(e.demo.joints, dtype=float)
    if joints.shape[1] != len(names):
        raise BadInput(f"joint trajectory export: episode {k} has {joints.shape[1]} joints, "
                       f"the robot {len(names)} ({', '.join(names)})")
    return e.demo.time - e.demo.time[0], joints


def velocities(time: F64, joints: F64) -> F64:
    """Central-difference joint velocities [rad/s] (N, nv); 0 at the first and last sample."""
    out = np.zeros_like(joints)
    if len(time) > 2:
        out[1:-1] = (joints[2:] - joints[:-2]) / (time[2:] - time[:-2])[:, None]
    return out


def _claim(ds: Dataset, out: str | Path, overwrite: bool, inputs: Iterable[str | Path],
           names: Sequence[str]) -> Path:
    if not names:
        raise BadInput("joint trajectory export: the robot's joint names are not known; "
                       "give --robot")
    for k, e in enumerate(ds.episodes):
        _joints(e, k, names)  # every episode checked before anything is written
    return claim_output(out, inputs=[*episode_sources(ds), *inputs], folder=True,
                        overwrite=overwrite, flag="overwrite=True")


def to_joint_trajectory_bag(ds: Dataset, out: str | Path, *, joint_names: Sequence[str],
                            overwrite: bool = False, inputs: Iterable[str | Path] = ()
                            ) -> Path:
    """Write the episodes' joint trajectories as a ROS 2 bag folder (module docstring)."""
    try:
        from rosbags.rosbag2 import Writer
        from rosbags.typesys import Stores, get_typestore
    except ImportError as err:
        raise MissingDependency("the JointTrajectory bag export", "bags") from err
    out = _claim(ds, out, overwrite, inputs, joint_names)
    store = get_typestore(Stores.ROS2_HUMBLE)
    T: Any = store.types
    with atomic_directory(out, "a ROS 2 bag of joint trajectories",
                          overwrite=overwrite) as stage:
        inner = stage / "bag"
        writer = Writer(inner, version=9)
        writer.open()
        conn = writer.add_connection(TOPIC, MSGTYPE, typestore=store)
        for k, e in enumerate(ds.episodes):
            time, joints = _joints(e, k, joint_names)
            speed = velocities(time, joints)
            points = []
            for t, q, v in zip(time, joints, speed, strict=True):
                ns = round(float(t) * 1e9)
                points.append(T["trajectory_msgs/msg/JointTrajectoryPoint"](
                    positions=q.copy(), velocities=v.copy(), accelerations=np.zeros(0),
                    effort=np.zeros(0), time_from_start=T["builtin_interfaces/msg/Duration"](
                        sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)))
            header = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](
                sec=0, nanosec=0), frame_id="")
            msg = T[MSGTYPE](header=header, joint_names=list(joint_names), points=points)
            writer.write(conn, (k + 1) * 1_000_000_000, store.serialize_cdr(msg, MSGTYPE))
        writer.close()
        for item in inner.iterdir():  # the bag's files at the folder's top
            shutil.move(str(item), stage / item.name)
        inner.rmdir()
    return out


def _number(x: float) -> str:
    return repr(float(x))


def to_joint_csv(ds: Dataset, out: str | Path, *, joint_names: Sequence[str],
                 overwrite: bool = False, inputs: Iterable[str | Path] = ()) -> Path:
    """Write each episode's times and joint angles as a CSV file (module docstring)."""
    out = _claim(ds, out, overwrite, inputs, joint_names)
    with atomic_directory(out, "joint trajectories (CSV)", overwrite=overwrite) as stage:
        for k, e in enumerate(ds.episodes):
            time, joints = _joints(e, k, joint_names)
            lines = [",".join(["time", *joint_names])]
            lines += [",".join(map(_number, (t, *q))) for t, q in zip(time, joints, strict=True)]
            (stage / f"episode_{k:03d}.csv").write_text("\n".join(lines) + "\n",
                                                        encoding="utf-8")
    return out


__all__ = ["MSGTYPE", "TOPIC", "to_joint_csv", "to_joint_trajectory_bag", "velocities"]

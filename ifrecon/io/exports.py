"""The registry of dataset exports: one name, one writer, what it writes.

To add a format: a module in ``ifrecon/io/`` with a writer ``(dataset, out, *, overwrite,
inputs, robot_type, joint_names) -> Path`` (a URL as given, when it takes URLs) and one entry
here; ``ifrecon export --format``
reads its choices from :data:`EXPORTERS`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from ifrecon.core.dataset import Dataset
from ifrecon.io.joint_trajectory import to_joint_csv, to_joint_trajectory_bag
from ifrecon.io.lerobot import to_lerobot
from ifrecon.io.robomimic import to_robomimic


@dataclass(frozen=True)
class Exporter:
    """One export format.

    Attributes:
        write: Writes the dataset; returns the output path.
        folder: True when the output is a folder (else a file).
        kind: The file format an existing output must be ifrecon's of (files only).
        description: One line for ``--help``.
        urls: Whether ``out`` may be an fsspec URL (:mod:`ifrecon.io.remote`).
    """

    write: Callable[..., Path]
    folder: bool
    kind: str | None
    description: str
    urls: bool = False


def _lerobot(ds: Dataset, out: str | Path, *, overwrite: bool, inputs: Iterable[str | Path],
             robot_type: str = "", joint_names: Sequence[str] = ()) -> Path:
    return to_lerobot(ds, out, robot_type, overwrite=overwrite, inputs=inputs)


def _robomimic(ds: Dataset, out: str | Path, *, overwrite: bool,
               inputs: Iterable[str | Path], robot_type: str = "",
               joint_names: Sequence[str] = ()) -> Path:
    return to_robomimic(ds, out, overwrite=overwrite, inputs=inputs)


def _trajectory_bag(ds: Dataset, out: str | Path, *, overwrite: bool,
                    inputs: Iterable[str | Path], robot_type: str = "",
                    joint_names: Sequence[str] = ()) -> Path:
    return to_joint_trajectory_bag(ds, out, joint_names=joint_names, overwrite=overwrite,
                                   inputs=inputs)


def _joint_csv(ds: Dataset, out: str | Path, *, overwrite: bool, inputs: Iterable[str | Path],
               robot_type: str = "", joint_names: Sequence[str] = ()) -> Path:
    return to_joint_csv(ds, out, joint_names=joint_names, overwrite=overwrite, inputs=inputs)


EXPORTERS: dict[str, Exporter] = {
    "lerobot": Exporter(_lerobot, True, None, "a LeRobot v3 dataset folder", urls=True),
    "robomimic": Exporter(_robomimic, False, ".hdf5", "a robomimic HDF5 file", urls=True),
    "joint-trajectory": Exporter(_trajectory_bag, True, None, "a ROS 2 bag folder of "
                                 "trajectory_msgs/JointTrajectory, one an episode (needs the "
                                 "joints: --robot)"),
    "joint-csv": Exporter(_joint_csv, True, None, "a folder of CSV files of time and joint "
                          "angles, one an episode (needs the joints: --robot)"),
}

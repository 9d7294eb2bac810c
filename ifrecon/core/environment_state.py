"""Where a task's objects are at each sample of an episode: the environment state.

What a policy that needs more than the arm's own state sees of the world (LeRobot's
``observation.environment_state``, which ACT and Diffusion Policy take when there is no
image). The simulator fills it in (:mod:`ifrecon.sim.objects`); the LeRobot export writes it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ifrecon.exceptions import BadParameter

F64 = NDArray[np.float64]

OBJECT_POSE = ("x", "y", "z", "qx", "qy", "qz", "qw")
"""Each object's seven numbers, in order: position [m] and unit quaternion (x, y, z, w)."""


@dataclass(frozen=True, eq=False)
class EnvironmentState:
    """The poses of a task's objects at every sample of an episode, in the robot base frame.

    Attributes:
        objects: The objects' names, in the task's order.
        values: (N, 7 × objects): for each object in order its position [m] and its
            orientation as a unit quaternion (x, y, z, w), one hemisphere from sample to
            sample.
        task: The task they are the objects of.
    """

    objects: tuple[str, ...]
    values: F64
    task: str = ""

    def __post_init__(self) -> None:
        width = len(OBJECT_POSE) * len(self.objects)
        if self.values.ndim != 2 or self.values.shape[1] != width:
            raise BadParameter("values", f"an array of shape {self.values.shape}",
                               f"(N, {width}): seven numbers for each of {len(self.objects)} "
                               "objects")

    @property
    def names(self) -> list[str]:
        """One name a column: ``"<object>.x"`` … ``"<object>.qw"``."""
        return [f"{o}.{c}" for o in self.objects for c in OBJECT_POSE]

    def __len__(self) -> int:
        """Number of samples N."""
        return len(self.values)


__all__ = ["OBJECT_POSE", "EnvironmentState"]

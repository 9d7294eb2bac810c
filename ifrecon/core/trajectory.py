"""A timed tool-pose trajectory: everything a feasibility check or a viewer needs.

A :class:`~ifrecon.core.demonstration.Demonstration` adds the gripper, the control modes and the
interface, which only lifting needs; ``ifrecon check`` and ``ifrecon view`` take any pose
trajectory (``time, x, y, z, qx, qy, qz, qw`` are enough), and so does
:func:`~ifrecon.feasibility.check.check_feasibility`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ifrecon.core.demonstration import Demonstration, validate_pose_fields
from ifrecon.exceptions import BadDemonstration


@dataclass(frozen=True, eq=False)
class PoseTrajectory:
    """Tool poses over time, validated and read-only as a demonstration's.

    Attributes:
        time: Sample times [s], shape (N,), strictly increasing, N ≥ 2.
        position: Tool position in the robot base frame [m], shape (N, 3).
        orientation: Unit quaternions (x, y, z, w), shape (N, 4); norms within 1e-3 of 1 are
            renormalised, others rejected.
        clearance: Distance to the nearest obstacle [m], shape (N,), optional.
        joints: Joint angles [rad], shape (N, n), optional.
        robot: Name of the robot it ran on, optional.
        source: Where it came from (a file path), optional; used in error messages.
    """

    time: NDArray[Any]
    position: NDArray[Any]
    orientation: NDArray[Any]
    clearance: NDArray[Any] | None = None
    joints: NDArray[Any] | None = None
    robot: str | None = None
    source: str | None = None

    def __post_init__(self) -> None:
        try:
            fields = validate_pose_fields(self.time, self.position, self.orientation,
                                          self.clearance, self.joints)
        except BadDemonstration as err:
            raise err.located(self.source) from None
        for name, value in fields.items():
            if isinstance(value, np.ndarray):
                value.flags.writeable = False
            object.__setattr__(self, name, value)

    def __len__(self) -> int:
        """Number of samples N."""
        return len(self.time)

    @property
    def duration(self) -> float:
        """Execution time t[N-1] - t[0] [s]."""
        return float(self.time[-1] - self.time[0])

    def with_(self, **changes: Any) -> PoseTrajectory:
        """A validated copy with some fields replaced."""
        return replace(self, **changes)

    @classmethod
    def of(cls, demo: Demonstration | PoseTrajectory) -> PoseTrajectory:
        """The poses of a demonstration (or the trajectory itself)."""
        if isinstance(demo, PoseTrajectory):
            return demo
        return cls(demo.time, demo.position, demo.orientation, demo.clearance, demo.joints,
                   demo.robot, demo.source)


Trajectory = Demonstration | PoseTrajectory
"""Anything with timed tool poses: what feasibility checks and viewers accept."""

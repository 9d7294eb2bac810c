"""Task frames and fast point-to-obstacle distances for the simulator's recorded clearance."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ifrecon.exceptions import BadInput, BadParameter, plain
from ifrecon.robot.model import Robot, pin
from ifrecon.robot.scene import Obstacle

F64 = NDArray[np.float64]


class TaskFrame:
    """Where a table-top task sits for a given robot.

    The task frame's origin is on the table (z = 0 of the base frame) below the robot's home
    tool position; its x axis points horizontally from the base toward that position, z is up.
    So one task description fits any arm whose home pose is over the table in front of it.

    Raises:
        BadInput: the robot's home tool position is (within 1 mm) straight above its base,
            which leaves the task frame's x axis undefined.
    """

    def __init__(self, robot: Robot) -> None:
        p, q = robot.fk(robot.home)
        x = np.array([p[0], p[1], 0.0])
        reach = float(np.linalg.norm(x))
        if reach < 1e-3:  # the robot's configuration, not a bug: its home points straight up
            raise BadInput(f"robot {robot.name!r}: home tool position {plain(p)} m is straight "
                           "above the base; a task frame needs the home tool out over the "
                           "table (horizontal distance ≥ 1 mm)")
        x /= reach
        z = np.array([0.0, 0.0, 1.0])
        self.R = np.column_stack((x, np.cross(z, x), z))
        self.origin = np.array([p[0], p[1], 0.0])
        self.home_position = p
        self.home_rotation = pin.Quaternion(q[3], q[0], q[1], q[2]).toRotationMatrix()

    def point(self, xyz: F64) -> F64:
        """Map task-frame points [m] into the base frame."""
        out: F64 = np.asarray(xyz) @ self.R.T + self.origin
        return out

    def to_task(self, xyz: F64) -> F64:
        """Base-frame point(s) [m] in the task frame."""
        out: F64 = (np.asarray(xyz) - self.origin) @ self.R
        return out

    def rotation(self, rotvec: F64) -> F64:
        """Tool orientation: the home orientation turned by a task-frame rotation vector."""
        out: F64 = self.R @ pin.exp3(np.asarray(rotvec, dtype=float)) @ self.R.T @ \
            self.home_rotation
        return out

    def obstacle(self, o: Obstacle) -> Obstacle:
        """A task-frame obstacle placed in the base frame (yaw follows the task frame)."""
        yaw = float(np.arctan2(self.R[1, 0], self.R[0, 0]))
        return Obstacle(o.name, o.kind, o.size, tuple(self.point(np.array(o.xyz))),
                        (o.rpy[0], o.rpy[1], o.rpy[2] + yaw), o.file)


def point_clearance(obstacles: list[Obstacle], points: F64) -> F64:
    """Distance [m] from each point (N, 3) to the nearest obstacle (negative inside).

    Exact for boxes, spheres and cylinders; meshes are not supported here.

    Raises:
        BadParameter: ``points`` is not (N, 3) finite numbers.
        BadInput: a mesh obstacle (the simulator's tasks hold primitives only; a mesh comes
            from a caller's own task).
    """
    try:
        pts = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise BadParameter("points", points, "an (N, 3) array of positions [m]") from None
    if pts.ndim != 2 or pts.shape[1] != 3 or not np.isfinite(pts).all():
        raise BadParameter("points", pts if pts.size <= 12 else f"array of shape {pts.shape}",
                           "an (N, 3) array of finite positions [m]")
    points = pts
    best = np.full(len(points), np.inf)
    for o in obstacles:
        R = pin.rpy.rpyToMatrix(*o.rpy)
        local = (points - np.array(o.xyz)) @ R
        if o.kind == "sphere":
            d = np.linalg.norm(local, axis=1) - o.size[0]
        elif o.kind == "box":
            q = np.abs(local) - 0.5 * np.array(o.size)
            d = np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)
        elif o.kind == "cylinder":
            r, h = o.size
            q = np.column_stack((np.linalg.norm(local[:, :2], axis=1) - r,
                                 np.abs(local[:, 2]) - 0.5 * h))
            d = np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)
        else:
            # Obstacle refuses unknown kinds, so only a mesh gets here: a valid obstacle that
            # this closed-form distance cannot handle, named so the caller can replace it.
            raise BadInput(f"obstacle {o.name!r}: point_clearance handles box, sphere and "
                           f"cylinder obstacles; found a {o.kind} (use "
                           "ifrecon.robot.scene.ClearanceModel for meshes)")
        best = np.minimum(best, d)
    return best

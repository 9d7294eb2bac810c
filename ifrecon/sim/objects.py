"""Where a simulated task's objects are at each sample of a demonstration.

The task's objects (:class:`~ifrecon.sim.tasks.SceneObject` with ``state``: every one but
the table and a bowl's walls, in the task's order) stand where the task puts them, in the
robot's base frame (:class:`~ifrecon.sim.geometry.TaskFrame`), with the orientation of their
roll, pitch, yaw. A ``movable`` one (the cup, the cereal box) is picked up where the gripper
closes (its command rises through 0.5) with the tool within :data:`GRASP_REACH` of it: from
that sample it moves rigidly with the tool, and where the gripper opens again (the command
falls below 0.5) it is let go and stays where it was (there is no gravity in the simulator).

The poses follow from the demonstration's own tool poses and gripper, so they hold for a
lifted demonstration as for the raw one: the lift keeps the gripper's changes in place (the
task constraint), and a held object moves with the lifted tool.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ifrecon.core import quaternion as quat
from ifrecon.core.demonstration import Demonstration
from ifrecon.core.environment_state import EnvironmentState
from ifrecon.exceptions import BadParameter
from ifrecon.robot.model import Robot, load_robot, pin
from ifrecon.robot.scene import Obstacle
from ifrecon.sim.geometry import TaskFrame
from ifrecon.sim.tasks import TASKS, Task, task

F64 = NDArray[np.float64]

GRASP_REACH = 0.10
"""How near [m] the tool must be to a movable object for a closing gripper to pick it up."""
CLOSED_ABOVE = 0.5
"""A gripper command above this holds what it closed on."""


def objects_of(t: Task) -> tuple[str, ...]:
    """The names of the task's objects in its environment state, in order."""
    return tuple(o.obstacle.name for o in t.objects if o.state)


def environment_state(demo: Demonstration, robot: str | Robot | None = None
                      ) -> EnvironmentState:
    """The poses of ``demo.task``'s objects at each of its samples (module docstring).

    Args:
        demo: A demonstration of a simulated task (``demo.task`` names it), raw or lifted.
        robot: The arm it ran on (default: ``demo.robot``): it places the task frame.

    Raises:
        BadParameter: the demonstration names no task the simulator knows, or no robot.
    """
    if demo.task not in TASKS:
        raise BadParameter("demo.task", demo.task, f"one of the simulator's tasks "
                           f"({', '.join(TASKS)})")
    if robot is None and demo.robot is None:
        raise BadParameter("robot", None, "the robot the demonstration ran on (it records "
                           "none)")
    arm = load_robot(robot if robot is not None else str(demo.robot))
    t = task(str(demo.task))
    tf = TaskFrame(arm)
    n = len(demo)
    columns = []
    closed = np.asarray(demo.gripper) > CLOSED_ABOVE
    closes = np.flatnonzero(closed & ~np.r_[False, closed[:-1]])
    tool_R = _matrices(demo.orientation)
    for o in (s for s in t.objects if s.state):
        p, R, _ = _carried(demo, tf.obstacle(o.obstacle), o.movable, closed, closes, tool_R)
        if o.movable:
            q = quat.continuous(np.array([pin.Quaternion(m).coeffs() for m in R]))
        else:
            q = np.tile(pin.Quaternion(R[0]).coeffs(), (n, 1))
        columns += [p, q]
    values = np.column_stack(columns) if columns else np.zeros((n, 0))
    return EnvironmentState(objects_of(t), values, t.name)


def _carried(demo: Demonstration, placed: Obstacle, movable: bool, closed: NDArray[np.bool_],
             closes: NDArray[np.intp], tool_R: F64
             ) -> tuple[F64, F64, list[tuple[int, int]]]:
    """An object's positions (N, 3) [m], rotations (N, 3, 3) and the rows it is held, [k, stop)."""
    n = len(demo)
    R0 = pin.rpy.rpyToMatrix(*placed.rpy)
    p = np.tile(np.array(placed.xyz, dtype=float), (n, 1))
    R = np.tile(R0, (n, 1, 1))
    holds: list[tuple[int, int]] = []
    if not movable:
        return p, R, holds
    for k in closes.tolist():
        if np.linalg.norm(demo.position[k] - p[k]) > GRASP_REACH:
            continue
        opened = np.flatnonzero(~closed[k:])
        stop = k + int(opened[0]) if len(opened) else n
        # held from k to stop: the object's pose in the tool frame stays as at k
        local_p = tool_R[k].T @ (p[k] - demo.position[k])
        local_R = tool_R[k].T @ R[k]
        p[k:stop] = demo.position[k:stop] + tool_R[k:stop] @ local_p
        R[k:stop] = tool_R[k:stop] @ local_R
        p[stop:], R[stop:] = p[stop - 1], R[stop - 1]  # let go: it stays
        holds.append((k, stop))
    return p, R, holds


def lowest_point(o: Obstacle, R: F64, p: F64) -> float:
    """Height [m] of the lowest point of shape ``o`` (its kind and size) at rotation R, centre p.

    In the frame ``R`` (3, 3) and ``p`` (3,) [m] are given in (the base frame: the table top
    at z = 0). Boxes, spheres and cylinders (axis along the shape's z).

    Raises:
        BadParameter: a mesh (no closed form).
    """
    if o.kind == "box":
        return float(p[2] - 0.5 * np.abs(R[2]) @ np.asarray(o.size))
    if o.kind == "sphere":
        return float(p[2] - o.size[0])
    if o.kind == "cylinder":
        r, length = o.size
        az = float(R[2, 2])
        return float(p[2] - 0.5 * length * abs(az) - r * np.sqrt(max(0.0, 1.0 - az * az)))
    raise BadParameter("obstacle kind", o.kind, "box, sphere or cylinder")


def released_heights(demo: Demonstration, robot: str | Robot, row: int) -> dict[str, float]:
    """The objects the gripper's last opening at or before ``row`` let go of, and their heights.

    Args:
        demo: A demonstration of a simulated task, raw or lifted (``demo.task``).
        robot: The arm it ran on.
        row: A sample of ``demo``.

    Returns:
        Object name → height [m] of its lowest point above the table (z = 0 of the base
        frame) where it was let go; empty when nothing held was let go by ``row``.
    """
    arm = load_robot(robot)
    t = task(str(demo.task))
    tf = TaskFrame(arm)
    closed = np.asarray(demo.gripper) > CLOSED_ABOVE
    closes = np.flatnonzero(closed & ~np.r_[False, closed[:-1]])
    opens = np.flatnonzero(~closed[: row + 1] & np.r_[False, closed[:row]])
    if not len(opens):
        return {}
    last = int(opens[-1])
    tool_R = _matrices(demo.orientation)
    out = {}
    for o in (s for s in t.objects if s.movable):
        placed = tf.obstacle(o.obstacle)
        p, R, holds = _carried(demo, placed, True, closed, closes, tool_R)
        if any(stop == last for _, stop in holds):
            out[o.obstacle.name] = lowest_point(placed, R[last], p[last])
    return out


def _matrices(q: F64) -> F64:
    """Rotation matrices (N, 3, 3) of unit quaternions (x, y, z, w) (N, 4)."""
    x, y, z, w = (q[:, k] for k in range(4))
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], axis=1)


__all__ = ["CLOSED_ABOVE", "GRASP_REACH", "environment_state", "lowest_point", "objects_of",
           "released_heights"]

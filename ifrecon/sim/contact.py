"""Clearance between a simulated task's scene and the arm, its tool and what it carries.

Three kinds of objects (:class:`~ifrecon.sim.tasks.SceneObject`):

* **kept clear of**: every object the task does not work on (a shelf, a bowl, a stand, the
  table): no moving link, nor the tool's capsule (:class:`~ifrecon.robot.scene.ClearanceModel`),
  nor an object the gripper carries may enter it;
* **worked on** (``worked``: a pipe, tofu, a head): the tool and the hand that holds it (the
  bodies on the flange's joint) may touch it, the other moving links may not;
* **movable** (a cup, a cereal box): worked on where it stands until the gripper picks it up
  (the gripper command rising through :data:`~ifrecon.sim.objects.CLOSED_ABOVE` with the tool
  within :data:`~ifrecon.sim.objects.GRASP_REACH`, as :mod:`ifrecon.sim.objects`); then
  carried, rigidly with the tool, and kept clear of the kept-clear-of objects, until the
  gripper opens. Where it was let go it is no longer looked at (the task is done with it).
  The surface it stood on when picked up (the table under the cup, the shelf under the cereal
  box: every kept-clear-of object it touched, within :data:`TOUCH`) is exempt for it until
  it lifts off (:data:`LIFT_OFF` clear of that surface), and only until then: a grasped
  object standing on its surface touches it, and that is no collision.

Distances [m] come from coal, as the lift's clearance; below ``-TOUCH`` is penetration (an
object standing on a surface touches it, at 0 up to coal's rounding). The objects are in the
robot's base frame (:class:`~ifrecon.sim.geometry.TaskFrame`).

**Along a path** not every row is measured: between rows no point of the arm's side moves
by more than Σ_j |Δθ_j| · r_j (:meth:`TaskContact.travel`), so a gap g measured at one row
holds, free, until that sum has grown by g; the next row measured is the last one before it
would, and where the gripper picks up or lets go. Every row is so proven free or measured.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ifrecon.robot.model import Robot, pin
from ifrecon.robot.scene import ClearanceModel, Obstacle, Scene
from ifrecon.sim.geometry import TaskFrame
from ifrecon.sim.objects import CLOSED_ABOVE, GRASP_REACH
from ifrecon.sim.tasks import Task

F64 = NDArray[np.float64]
TOUCH = 2e-5
"""Depth [m] within which a contact is touching, not penetration: coal's estimate for an object
standing on a surface (measured down to -8 µm for the cup standing on the table)."""
LIFT_OFF = 0.01
"""Gap [m] to the surface a grasped object stood on at which it has lifted off, and from which
that surface is kept clear of again: beyond the band where the simulated controller stops a
closing motion (within 3 mm, :data:`~ifrecon.sim.simulate.STOP_GAP`) and holds the stop until
the gap opens past 8 mm, so a lift is never held in that band by its own start."""
CARRIED_REACH = 0.15
"""Bound [m] on how far a carried object reaches from the tool point (the cereal box: 9 cm
half-diagonal, held 3 cm from its centre)."""
LINK_THICKNESS = 0.08
"""Bound [m] on how far a link's body reaches from the line through the joint origins."""


class Gap(NamedTuple):
    """The smallest distance between the arm's side and the scene at one configuration.

    Attributes:
        distance: [m]; negative inside an obstacle, ``inf`` with nothing to measure against.
        part: The arm's link, ``"tool"``, or ``"<object> (carried)"``.
        obstacle: The scene object.
    """

    distance: float
    part: str
    obstacle: str


@dataclass
class _Movable:
    obstacle: Obstacle  # base frame, where the task stands it
    resting: ClearanceModel  # the links but the hand against it where it stands
    geometry: Any
    grasped: bool = False  # picked up (at any time so far)
    held: bool = False  # in the gripper now
    local: Any = None  # its pose in the tool frame while held (pin.SE3)
    resting_on: set[str] = field(default_factory=set)  # exempt until it lifts off (LIFT_OFF)


class TaskContact:
    """The clearance of one task's scene to a robot, sample by sample (module docstring).

    Args:
        t: The task.
        robot: The arm.

    Call :meth:`reset` before each attempt, :meth:`follow` at every sample (it picks up and
    lets go), and :meth:`at` where a gap is wanted; while :attr:`lifting`, at every sample
    (it ends a grasped object's exemption of its resting surface where the object lifts off).
    """

    def __init__(self, t: Task, robot: Robot) -> None:
        import coal

        tf = TaskFrame(robot)
        self._coal = coal
        self.kept = tuple(tf.obstacle(o.obstacle) for o in t.objects
                          if not o.worked and not o.movable)
        worked = tuple(tf.obstacle(o.obstacle) for o in t.objects
                       if o.worked and not o.movable)
        self._kept = ClearanceModel(robot, Scene(self.kept, f"task {t.name}"))
        self._worked = ClearanceModel(robot, Scene(worked), tool=False, hand=False) \
            if worked else None
        self._movables = []
        for o in t.objects:
            if o.movable:
                placed = tf.obstacle(o.obstacle)
                self._movables.append(_Movable(
                    placed, ClearanceModel(robot, Scene((placed,)), tool=False, hand=False),
                    placed.geometry()))
        self._kept_coal = [(o.name, o.geometry(), self._tf(o.placement())) for o in self.kept]
        self._req, self._res = coal.DistanceRequest(), coal.DistanceResult()
        self._closed = False
        self.reach = _reach(robot, carries=bool(self._movables))

    def travel(self, step: F64) -> float:
        """Bound [m] on how far any point of the arm's side moves for a joint step (nv,) [rad]."""
        return float(np.abs(step) @ self.reach)

    def _tf(self, T: Any) -> Any:
        return self._coal.Transform3s(T.rotation, T.translation)

    def reset(self, gripper: float) -> None:
        """Every object back where the task stands it; the gripper's command at the start."""
        for m in self._movables:
            m.grasped = m.held = False
            m.local = None
            m.resting_on.clear()
        self._closed = gripper > CLOSED_ABOVE

    def follow(self, tool: Any, gripper: float) -> bool:
        """Pick up or let go at a sample: the tool's pose (pin.SE3, base frame), the gripper.

        Returns:
            Whether the gripper's state changed (gaps measured before no longer hold).
        """
        closed = gripper > CLOSED_ABOVE
        changed = closed != self._closed
        if closed and not self._closed:
            for m in self._movables:
                here = np.array(m.obstacle.xyz)
                if not m.grasped and np.linalg.norm(tool.translation - here) <= GRASP_REACH:
                    m.grasped = m.held = True
                    m.local = tool.inverse() * m.obstacle.placement()
                    placed = self._tf(m.obstacle.placement())
                    m.resting_on = {name for name, d in self._carried(m, placed)
                                    if d <= TOUCH}
        elif not closed and self._closed:
            for m in self._movables:
                m.held = False
                m.resting_on.clear()
        self._closed = closed
        return changed

    @property
    def lifting(self) -> bool:
        """A held object has not yet lifted off the surface it stood on (module docstring)."""
        return any(m.held and m.resting_on for m in self._movables)

    def _carried(self, m: _Movable, T: Any) -> list[tuple[str, float]]:
        """The distance [m] of movable ``m`` at ``T`` (coal transform) to each kept object."""
        out = []
        for name, g, oT in self._kept_coal:
            self._res.clear()
            out.append((name, float(self._coal.distance(m.geometry, T, g, oT, self._req,
                                                        self._res))))
        return out

    def at(self, angles: F64, tool: Any) -> Gap:
        """The smallest gap at joint angles (nv,) [rad] with the tool at ``tool`` (pin.SE3).

        A held object's resting surface is left out until the object is :data:`LIFT_OFF`
        clear of it, here (where it is, the exemption ends).
        """
        d, part, obstacle = self._kept.at(angles)
        best = Gap(d, part, obstacle)
        models = [self._worked] if self._worked is not None else []
        models += [m.resting for m in self._movables if not m.grasped]
        for model in models:
            d, part, obstacle = model.at(angles)
            if d < best.distance:
                best = Gap(d, part, obstacle)
        for m in self._movables:
            if not m.held:
                continue
            for name, d in self._carried(m, self._tf(tool * m.local)):
                if name in m.resting_on:
                    if d <= LIFT_OFF:
                        continue
                    m.resting_on.discard(name)
                if d < best.distance:
                    best = Gap(d, f"{m.obstacle.name} (carried)", name)
        return best

    def along(self, joints: F64, position: F64, orientation: F64, gripper: F64,
              start_gripper: float) -> tuple[F64, list[Gap]]:
        """The gap [m] at every row of a path, and each row's closest pair.

        Args:
            joints: (N, nv) [rad].
            position: The tool's positions (N, 3) [m], base frame.
            orientation: Its quaternions (N, 4), x y z w.
            gripper: Its commands (N,), 0 open .. 1 closed.
            start_gripper: The gripper's command before the first row.
        """
        self.reset(start_gripper)
        path = np.asarray(joints, dtype=float)
        n = len(path)
        out = np.empty(n)
        gaps: list[Gap] = []
        moved = np.r_[0.0, np.abs(np.diff(path, axis=0)) @ self.reach] if n else np.zeros(0)
        grip = np.asarray(gripper, dtype=float) > CLOSED_ABOVE
        acts = np.r_[grip[:1] != (start_gripper > CLOSED_ABOVE), grip[1:] != grip[:-1]]
        last = Gap(-math.inf, "", "")
        travel = 0.0
        for k in range(n):
            travel += moved[k]
            tool = None
            if acts[k] or self.lifting or travel >= last.distance - TOUCH:
                tool = pin.XYZQUATToSE3(np.r_[position[k], orientation[k]])
                self.follow(tool, float(gripper[k]))
                last, travel = self.at(path[k], tool), 0.0
                out[k] = last.distance
            else:  # proven: no point has moved as far as the last gap
                out[k] = last.distance - travel
            gaps.append(last)
        return out, gaps


_MODELS: dict[tuple[str, int], TaskContact] = {}


def task_contact(t: Task, robot: Robot) -> TaskContact:
    """The task's contact model for ``robot``, built once per task and robot (0.5-1 s)."""
    key = (f"{t.name}/{len(t.waypoints)}", id(robot))
    model = _MODELS.get(key)
    if model is None or model._kept.robot is not robot:
        model = _MODELS[key] = TaskContact(t, robot)
    return model


def first_collision(t: Task, robot: Robot, demo: Any) -> tuple[int, Gap] | None:
    """The first row where ``demo``'s arm, tool or carried object is inside the scene, or None.

    ``demo`` records joints (a :class:`~ifrecon.core.demonstration.Demonstration` of the arm).
    """
    clearance, gaps = task_contact(t, robot).along(
        demo.joints, demo.position, demo.orientation, demo.gripper, t.gripper)
    inside = np.flatnonzero(clearance < -TOUCH)
    if not len(inside):
        return None
    r = int(inside[0])
    return r, gaps[r]


def _reach(robot: Robot, carries: bool) -> F64:
    """Per joint, a bound [m] on the distance of the arm's side from its axis (nv,).

    The chain from the joint's origin to the tool point (lengths between joint origins do
    not change with the configuration), plus the links' thickness, the tool's radius and,
    where the task ``carries`` an object, its reach.
    """
    model = robot.model
    data = model.createData()
    q = np.zeros(robot.nq)
    robot.q_into(robot.home, q)
    pin.framesForwardKinematics(model, data, q)
    points = [np.array(data.oMi[j].translation) for j in range(1, model.njoints)]
    points.append(np.array(data.oMf[robot.frame_id()].translation))
    links = [float(np.linalg.norm(b - a)) for a, b in itertools.pairwise(points)]
    chain = np.cumsum(links[::-1])[::-1]  # from each joint's origin to the tool point
    extra = LINK_THICKNESS + robot.config.tool_radius + (CARRIED_REACH if carries else 0.0)
    out: F64 = chain[:robot.nv] + extra
    return out


def describe(row: int, gap: Gap) -> str:
    """A collision as a sentence: ``"collision: link5 inside 'shelf' at row 12 (-3.1 mm)"``."""
    depth = "" if not math.isfinite(gap.distance) else f" ({1e3 * gap.distance:.1f} mm)"
    return f"collision: {gap.part} inside {gap.obstacle!r} at row {row}{depth}"

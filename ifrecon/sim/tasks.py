"""The paper's six ADL tasks (Section 4.1.2) as table-top scenes with ordered sub-goals.

Geometry is given in a task frame (see :class:`~ifrecon.sim.geometry.TaskFrame`): origin on
the table below the robot's home tool position, x forward, y left, z up, in metres. Tool
orientations are rotations (task-frame rotation vectors, applied in order) of the home
orientation, in which the tool points down. A task is a list of :class:`Waypoint` s: the
simulated operator drives to each in turn, and the success check asks that each be met, in
order, somewhere in the recording. Waypoints with a ``label`` are the sub-goals the paper's
Appendix tables report ("Cup picked up?"...).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ifrecon.robot.model import pin
from ifrecon.robot.scene import Obstacle

F64 = NDArray[np.float64]
OPEN, CLOSED = 0.0, 1.0


def _rot(*rotvecs: tuple[float, float, float]) -> tuple[tuple[float, float, float], ...]:
    return tuple(rotvecs)


SIDE = (0.0, -math.pi / 2, 0.0)  # tool pointing forward (+x) instead of down


@dataclass(frozen=True)
class Waypoint:
    """A pose (and gripper state) the operator drives to.

    Attributes:
        name: What the waypoint is.
        position: Task-frame tool position [m], or None to keep the position.
        rotation: Task-frame rotation vectors [rad] applied in order to the home orientation,
            or None to keep the orientation.
        gripper: Gripper command to reach (0 open, 1 closed), or None.
        tolerance: Position [m] and angle [rad] within which the operator stops.
        check: Position [m] and angle [rad] within which the success check counts it met.
        label: The sub-goal question it answers in the paper's tables, if reported.
        route: A via-point of the operator's route (turning the gripper, clearing an object,
            lifting before carrying) rather than a pose the task itself needs. Lifting composes
            such moves, so a lifted demonstration or a policy learned from one need not pass
            through it; outcome checks (``check_success(..., route=False)``) skip it.
    """

    name: str
    position: tuple[float, float, float] | None = None
    rotation: tuple[tuple[float, float, float], ...] | None = None
    gripper: float | None = None
    tolerance: tuple[float, float] = (0.008, math.radians(4))
    check: tuple[float, float] = (0.015, math.radians(8))
    label: str = ""
    route: bool = False


@dataclass(frozen=True)
class SceneObject:
    """An obstacle of the task, present from waypoint ``since`` until before ``until``.

    Attributes:
        obstacle: Its shape and pose (task frame).
        since: First waypoint at which it is an obstacle.
        until: Waypoint from which it no longer is (a picked-up object, in the gripper).
        movable: The operator picks it up: it moves with the gripper while the gripper
            holds it (:mod:`ifrecon.sim.objects`).
        state: One of the task's objects in the environment state; False for the table and
            a bowl's walls (the bowl's base stands for the bowl).
    """

    obstacle: Obstacle
    since: int = 0
    until: int = 10**6
    movable: bool = False
    state: bool = True


@dataclass(frozen=True)
class Task:
    """A task: its obstacles, start gripper state and waypoints.

    Attributes:
        name: ``pick-and-place``, ``pour``, ``peg-in-hole``, ``stir``, ``cut-food`` or
            ``brush-hair``.
        description: One sentence, as the paper.
        objects: Obstacles (task frame) with the waypoints between which they stand.
        waypoints: In order.
        gripper: Gripper state at the start (closed where the tool is already held).
        difficulty: Chance per attempt, per interface, that the operator fumbles.
    """

    name: str
    description: str
    objects: tuple[SceneObject, ...]
    waypoints: tuple[Waypoint, ...]
    gripper: float = OPEN
    difficulty: dict[str, float] = field(default_factory=dict)

    @property
    def labels(self) -> list[str]:
        """The reported sub-goal questions, in order."""
        return [w.label for w in self.waypoints if w.label]


def rotation_matrix(rotation: tuple[tuple[float, float, float], ...]) -> F64:
    """Task-frame rotation of a sequence of rotation vectors (the first applied first)."""
    R = np.eye(3)
    for rv in rotation:
        R = pin.exp3(np.array(rv, dtype=float)) @ R
    return R


TABLE = SceneObject(Obstacle("table", "box", (1.2, 1.2, 0.02), (0.0, 0.0, -0.01)),
                    state=False)

FLIP = _rot(SIDE, (math.pi, 0.0, 0.0))
POUR = _rot(SIDE, (1.9, 0.0, 0.0))
PRECISE = (0.0015, math.radians(2.0))
ROUGH = (0.02, math.radians(15.0))  # an intermediate "roughly there" before a careful approach
ROUGH_CHECK = (0.04, math.radians(25.0))
PRECISE_CHECK = (0.003, math.radians(4.0))


def _circle(centre: tuple[float, float, float], radius: float, n: int
            ) -> list[tuple[float, float, float]]:
    cx, cy, cz = centre
    return [(cx + radius * math.cos(a), cy + radius * math.sin(a), cz)
            for a in np.linspace(0.0, 2 * math.pi, n + 1)]


def _meridian(centre: tuple[float, float, float], radius: float, degrees: list[float]
              ) -> list[Waypoint]:
    cx, cy, cz = centre
    out = []
    for d in degrees:
        a = math.radians(d)
        out.append(Waypoint(f"stroke {d:.0f}°",
                            (cx - radius * math.sin(a), cy, cz + radius * math.cos(a)),
                            _rot((0.0, -a, 0.0))))
    return out


def _bowl(name: str, centre: tuple[float, float], inner_radius: float, height: float,
          walls: int = 12, thickness: float = 0.005) -> tuple[SceneObject, ...]:
    """A bowl: a base disc and a ring of wall boxes (a concave shape, so no single hull)."""
    cx, cy = centre
    r = inner_radius + thickness / 2
    width = 2 * r * math.tan(math.pi / walls) + thickness
    out = [SceneObject(Obstacle(f"{name} base", "cylinder", (inner_radius, 0.01),
                                (cx, cy, 0.005)))]
    for k in range(walls):
        a = 2 * math.pi * k / walls
        out.append(SceneObject(Obstacle(f"{name} wall {k}", "box", (thickness, width, height),
                                        (cx + r * math.cos(a), cy + r * math.sin(a),
                                         height / 2), (0.0, 0.0, a)), state=False))
    return tuple(out)


TASKS: dict[str, Task] = {}


def _task(task: Task) -> None:
    TASKS[task.name] = task


_task(Task(
    "pick-and-place",
    "Pick up an upright cup at one end of the workspace, carry it to the other end and "
    "place it upside-down.",
    (TABLE, SceneObject(Obstacle("cup", "cylinder", (0.035, 0.10), (0.120, 0.10, 0.05)),
                        until=4, movable=True)),
    (
        Waypoint("turn the gripper", (0.020, 0.10, 0.16), _rot(SIDE), OPEN, ROUGH, ROUGH_CHECK,
                 route=True),
        Waypoint("behind the cup", (0.020, 0.10, 0.08), route=True),
        Waypoint("at the cup", (0.085, 0.10, 0.08)),
        Waypoint("grasp", gripper=CLOSED, label="Cup picked up?"),
        Waypoint("lift", (0.085, 0.10, 0.17), route=True),
        Waypoint("carry", (0.085, -0.10, 0.17), route=True),
        Waypoint("flip", rotation=FLIP, label="Cup flipped?"),
        Waypoint("lower", (0.085, -0.10, 0.09)),
        Waypoint("release", gripper=OPEN, label="Cup placed down?"),
        Waypoint("retreat", (0.020, -0.10, 0.10), route=True),
    ),
    difficulty={"sip-puff": 0.15, "joystick": 0.1},
))

_task(Task(
    "pour",
    "Pick up a cereal box from a shelf and pour the cereal into a bowl on the table.",
    (TABLE, SceneObject(Obstacle("shelf", "box", (0.20, 0.20, 0.02), (0.180, 0.12, 0.09))),
     SceneObject(Obstacle("cereal box", "box", (0.06, 0.10, 0.14), (0.180, 0.12, 0.17)),
                 until=3, movable=True),
     SceneObject(Obstacle("bowl", "cylinder", (0.07, 0.05), (0.170, -0.12, 0.025)))),
    (
        Waypoint("turn the gripper", (0.040, 0.12, 0.22), _rot(SIDE), OPEN, ROUGH, ROUGH_CHECK,
                 route=True),
        Waypoint("behind the box", (0.040, 0.12, 0.17), route=True),
        Waypoint("at the box", (0.150, 0.12, 0.17)),
        Waypoint("grasp", gripper=CLOSED, label="Cereal picked up?"),
        Waypoint("lift off the shelf", (0.150, 0.12, 0.23), route=True),
        Waypoint("over the bowl", (0.150, -0.10, 0.20)),
        Waypoint("pour", rotation=POUR, label="Cereal in bowl?"),
        Waypoint("upright", rotation=_rot(SIDE), route=True),
    ),
    difficulty={"sip-puff": 0.2, "joystick": 0.1},
))

_task(Task(
    "peg-in-hole",
    "Insert a marker held in the gripper into a pipe on an elevated surface, with a few "
    "millimetres of clearance.",
    (TABLE, SceneObject(Obstacle("stand", "box", (0.20, 0.20, 0.08), (0.04, 0.0, 0.04))),
     SceneObject(Obstacle("pipe", "cylinder", (0.02, 0.06), (0.04, 0.0, 0.11)))),
    (
        Waypoint("above the hole", (0.04, 0.0, 0.20), tolerance=PRECISE, check=PRECISE_CHECK),
        Waypoint("inserted", (0.04, 0.0, 0.13), tolerance=PRECISE, check=PRECISE_CHECK,
                 label="Peg inserted in hole?"),
    ),
    gripper=CLOSED,
    difficulty={"sip-puff": 0.3, "joystick": 0.2},
))

_task(Task(
    "stir",
    "Move the whisk held in the gripper into a bowl and stir one full turn.",
    # the whisk stirs 1.5 cm inside the bowl's wall: closer than δ, so lifting keeps the stir
    (TABLE, *_bowl("bowl", (0.05, 0.0), 0.055, 0.08)),
    (
        Waypoint("above the bowl", (0.05, 0.0, 0.16), route=True),
        Waypoint("in the bowl", (0.09, 0.0, 0.06)),
        *[Waypoint(f"stir {k}", p) for k, p in enumerate(_circle((0.05, 0.0, 0.06), 0.04, 6)[1:])],
        Waypoint("stirred", (0.09, 0.0, 0.06), label="Robot whisked?"),
        Waypoint("out of the bowl", (0.05, 0.0, 0.16), route=True),
    ),
    gripper=CLOSED,
    difficulty={"sip-puff": 0.15, "joystick": 0.1},
))

_task(Task(
    "cut-food",
    "Cut the tofu on a cutting board twice with the knife held in the gripper.",
    (TABLE, SceneObject(Obstacle("board", "box", (0.25, 0.20, 0.02), (0.05, 0.0, 0.01))),
     SceneObject(Obstacle("tofu", "box", (0.08, 0.12, 0.04), (0.05, 0.0, 0.04)))),
    (
        Waypoint("above cut 1", (0.03, 0.0, 0.12), route=True),
        Waypoint("cut 1", (0.03, 0.0, 0.025)),
        Waypoint("up from cut 1", (0.03, 0.0, 0.12), route=True),
        Waypoint("above cut 2", (0.07, 0.0, 0.12), route=True),
        Waypoint("cut 2", (0.07, 0.0, 0.025), label="Food cut?"),
        Waypoint("up from cut 2", (0.07, 0.0, 0.12), route=True),
    ),
    gripper=CLOSED,
    difficulty={"sip-puff": 0.15, "joystick": 0.1},
))

_task(Task(
    "brush-hair",
    "Brush one stroke with the brush held in the gripper, from the top of a head to the ends "
    "of the hair.",
    (TABLE, SceneObject(Obstacle("head", "sphere", (0.09,), (0.12, 0.0, 0.16)))),
    (
        Waypoint("up, clear of the head", (0.0, 0.0, 0.29), route=True),
        Waypoint("above the head", (0.12, 0.0, 0.29), route=True),
        Waypoint("on the head", (0.12, 0.0, 0.255), label="Brush contacted head?"),
        *_meridian((0.12, 0.0, 0.16), 0.10, [30.0, 60.0]),
        Waypoint("hair ends", (0.12 - 0.105, 0.0, 0.09), _rot((0.0, -math.radians(70), 0.0)),
                 label="Hair brushed?"),
    ),
    gripper=CLOSED,
    difficulty={"sip-puff": 0.15, "joystick": 0.1},
))


def task(name: str) -> Task:
    """A task by name; unknown names list the six."""
    if name not in TASKS:
        from ifrecon.exceptions import BadParameter

        raise BadParameter("task", name, f"one of {', '.join(TASKS)}")
    return TASKS[name]

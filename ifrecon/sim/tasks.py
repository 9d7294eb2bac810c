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
from dataclasses import dataclass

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
        rest: A release that sets the carried object down on the table: the operator first
            lowers the tool until the object, as it is actually held, has its lowest point
            :data:`SET_DOWN_AIM` above the table (``position`` is where the tool is for an
            object held as the task plans it), then opens the gripper; the check asks that
            at the release the object's lowest point be within ``rest`` [m] of the table.
    """

    name: str
    position: tuple[float, float, float] | None = None
    rotation: tuple[tuple[float, float, float], ...] | None = None
    gripper: float | None = None
    tolerance: tuple[float, float] = (0.008, math.radians(4))
    check: tuple[float, float] = (0.015, math.radians(8))
    label: str = ""
    route: bool = False
    rest: float | None = None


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
        worked: The tool works on it and so may touch it (a marker in the pipe, a knife
            through the tofu onto the board, a brush on the head): the arm's links must keep
            clear of it, the tool and the hand holding it (the last link) need not. Every
            other object is kept clear of by the links, the tool and what the gripper carries
            (:mod:`ifrecon.sim.contact`); a movable one is worked on until it is grasped (the
            fingers close around it).
    """

    obstacle: Obstacle
    since: int = 0
    until: int = 10**6
    movable: bool = False
    state: bool = True
    worked: bool = False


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
    """

    name: str
    description: str
    objects: tuple[SceneObject, ...]
    waypoints: tuple[Waypoint, ...]
    gripper: float = OPEN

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


def _circle(centre: tuple[float, float, float], radius: float, n: int, turns: int = 1
            ) -> list[tuple[float, float, float]]:
    cx, cy, cz = centre
    return [(cx + radius * math.cos(a), cy + radius * math.sin(a), cz)
            for a in np.linspace(0.0, 2 * math.pi * turns, n + 1)]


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


# The scenes are laid out at the scale of the paper's (Section 4.1.2, Figure 2): the objects
# at the two ends of the workspace, 0.5-0.6 m apart across the table, the shelf and the head
# raised above it, so that the raw demonstrations' paths and durations are those of the
# paper's Tables 2 and 3 (ifrecon.sim.calibration prints them side by side).
CUP_Y, PLACE_Y = 0.29, -0.29
CUP_HEIGHT = 0.16
"""The cup's height [m] (radius 3.5 cm): a tall tumbler, held at mid-height from the side.
Upright, the tool point is then at 8 cm, where the grasp always was; upside down and set
down on its rim, at 8.5 cm. A 10 cm cup held 2 cm below its top (as before) hung only 2 cm
below the tool point upside down, and was let go 57-78 mm above the table; a 12 cm cup held
at 6 cm left the gripper's capsule (radius 4.5 cm, ending at the tool point) clear of the
table, but the arm's wrist and elbow (link4, link5 of the xArm7) met its collision
protection on the way down, and the operator gave up (measured: 4 of 6 attempts timed out)."""
CUP_GRASP_Z = CUP_HEIGHT / 2
"""Height [m] of the tool point at the grasp: the cup's middle."""
SET_DOWN_AIM = 0.005
"""Height [m] above the table of a set-down object's lowest point at which the operator lets
it go: a careful person's "on the table", above the controller's stop gap (3 mm,
:data:`~ifrecon.sim.simulate.STOP_GAP`) so that the protection does not hold the last
millimetres."""
SET_DOWN = (0.004, math.radians(4.0))
"""The operator's tolerance setting an object down: position [m], angle [rad]."""
PLACED_WITHIN = 0.01
"""Height [m] above the table within which a released object's lowest point counts as put
down ("Cup placed down?")."""

_task(Task(
    "pick-and-place",
    "Pick up an upright cup at one end of the workspace, carry it to the other end and "
    "place it upside-down.",
    (TABLE, SceneObject(Obstacle("cup", "cylinder", (0.035, CUP_HEIGHT),
                                 (0.120, CUP_Y, CUP_HEIGHT / 2)), until=4, movable=True)),
    (
        Waypoint("turn the gripper", (0.020, CUP_Y, 0.20), _rot(SIDE), OPEN, ROUGH,
                 ROUGH_CHECK, route=True),
        Waypoint("behind the cup", (0.020, CUP_Y, CUP_GRASP_Z), route=True),
        Waypoint("at the cup", (0.085, CUP_Y, CUP_GRASP_Z)),
        Waypoint("grasp", gripper=CLOSED, label="Cup picked up?"),
        Waypoint("lift", (0.085, CUP_Y, 0.24), route=True),
        Waypoint("carry", (0.085, PLACE_Y, 0.24), route=True),
        Waypoint("flip", rotation=FLIP, label="Cup flipped?"),
        # upside down, the cup hangs from mid-height: its rim 3 cm above the table here
        Waypoint("lower", (0.085, PLACE_Y, CUP_HEIGHT - CUP_GRASP_Z + 0.03)),
        Waypoint("release", (0.085, PLACE_Y, CUP_HEIGHT - CUP_GRASP_Z + SET_DOWN_AIM),
                 gripper=OPEN, tolerance=SET_DOWN, label="Cup placed down?",
                 rest=PLACED_WITHIN),
        Waypoint("retreat", (0.000, PLACE_Y, 0.12), route=True),
    ),
))

SHELF_Y, BOWL_Y = 0.26, -0.24

_task(Task(
    "pour",
    "Pick up a cereal box from a shelf, pour the cereal into a bowl on the table and put the "
    "box back.",
    (TABLE, SceneObject(Obstacle("shelf", "box", (0.20, 0.20, 0.02), (0.180, SHELF_Y, 0.13))),
     SceneObject(Obstacle("cereal box", "box", (0.06, 0.10, 0.14), (0.180, SHELF_Y, 0.21)),
                 until=3, movable=True),
     SceneObject(Obstacle("bowl", "cylinder", (0.07, 0.05), (0.170, BOWL_Y, 0.025)))),
    (
        Waypoint("turn the gripper", (0.040, SHELF_Y, 0.26), _rot(SIDE), OPEN, ROUGH,
                 ROUGH_CHECK, route=True),
        Waypoint("behind the box", (0.040, SHELF_Y, 0.21), route=True),
        Waypoint("at the box", (0.150, SHELF_Y, 0.21)),
        Waypoint("grasp", gripper=CLOSED, label="Cereal picked up?"),
        Waypoint("lift off the shelf", (0.150, SHELF_Y, 0.29), route=True),
        Waypoint("over the bowl", (0.150, BOWL_Y + 0.02, 0.22)),
        Waypoint("pour", rotation=POUR, label="Cereal in bowl?"),
        Waypoint("upright", rotation=_rot(SIDE), route=True),
        Waypoint("back over the shelf", (0.150, SHELF_Y, 0.29), route=True),
        Waypoint("on the shelf", (0.150, SHELF_Y, 0.215), route=True),
        Waypoint("let go", gripper=OPEN, route=True),
        Waypoint("away from the shelf", (0.040, SHELF_Y, 0.215), route=True),
    ),
))

HOLE_X, HOLE_Y = -0.02, -0.34

_task(Task(
    "peg-in-hole",
    "Insert a marker held in the gripper into a pipe on an elevated surface, with a few "
    "millimetres of clearance.",
    # the marker goes into the pipe (worked on); the stand's top is 5 cm below the inserted
    # tool point, where the tool's capsule ends (ifrecon.robot.scene)
    (TABLE, SceneObject(Obstacle("stand", "box", (0.20, 0.20, 0.08), (HOLE_X, HOLE_Y, 0.04))),
     SceneObject(Obstacle("pipe", "cylinder", (0.02, 0.06), (HOLE_X, HOLE_Y, 0.11)),
                 worked=True)),
    (
        Waypoint("clear of the pipe", (0.0, 0.0, 0.24), route=True),
        Waypoint("above the hole", (HOLE_X, HOLE_Y, 0.20), tolerance=PRECISE,
                 check=PRECISE_CHECK),
        Waypoint("inserted", (HOLE_X, HOLE_Y, 0.13), tolerance=PRECISE, check=PRECISE_CHECK,
                 label="Peg inserted in hole?"),
    ),
    gripper=CLOSED,
))

STIR_C, STIR_R = (0.05, 0.20), 0.05
BOWL_R, STIR_Z = 0.115, 0.07
"""The stir's bowl: inner radius [m], and the height [m] the tool point circles at, 1 cm below
the rim. The tool's capsule (the hand holding the whisk: radius 4.5 cm on the xArm7, 5 cm on
the Jaco2, ending at the tool point, :class:`~ifrecon.robot.scene.ClearanceModel`) then circles
at least 2 cm inside the wall, so that an arm can stir without touching the bowl. A bowl of
7.5 cm with the tool point at 6 cm (as before) is touched: the hand reaches 1.2 cm past its
wall's inner face below the rim, a true collision of the modelled hand, which a real whisk's
length would keep above the rim."""


def _stir(turns: int) -> Task:
    return Task(
        "stir",
        f"Move the whisk held in the gripper into a bowl and stir ({turns} turns).",
        # the whisk's point circles 6.5 cm inside the bowl's wall, beyond δ = 2 cm: the lift
        # may compose the stir's moves, as the paper's did (stir -21 % / -35 % time, Tables 2-3)
        (TABLE, *_bowl("bowl", STIR_C, BOWL_R, 0.08)),
        (
            Waypoint("above the bowl", (STIR_C[0], STIR_C[1], 0.16), route=True),
            Waypoint("in the bowl", (STIR_C[0] + STIR_R, STIR_C[1], STIR_Z)),
            *[Waypoint(f"stir {k}", p) for k, p in enumerate(
                _circle((STIR_C[0], STIR_C[1], STIR_Z), STIR_R, 6 * turns, turns)[1:])],
            Waypoint("stirred", (STIR_C[0] + STIR_R, STIR_C[1], STIR_Z),
                     label="Robot whisked?"),
            Waypoint("out of the bowl", (STIR_C[0], STIR_C[1], 0.16), route=True),
        ),
        gripper=CLOSED,
    )


STIR_TURNS = {"sip-puff": 2, "joystick": 5}
"""Turns of the stir: the paper's joystick users stirred about twice as far as its sip/puff
users (2.5 m in 46 s against 1.5 m in 25 s, Tables 2-3), sip/puff drives one axis at a time."""

_task(_stir(STIR_TURNS["sip-puff"]))
VARIANTS: dict[tuple[str, str], Task] = {("stir", "joystick"): _stir(STIR_TURNS["joystick"])}
"""Tasks as the users of one interface performed them, where they did it differently."""

BOARD_Y = 0.22

_task(Task(
    "cut-food",
    "Cut the tofu on a cutting board twice with the knife held in the gripper, sawing as it "
    "goes down.",
    # the knife cuts through the tofu toward the board: the tool works on both (the links
    # keep clear of them); the table is kept clear of by the tool's capsule too
    (TABLE, SceneObject(Obstacle("board", "box", (0.25, 0.20, 0.02), (0.05, BOARD_Y, 0.01)),
                        worked=True),
     SceneObject(Obstacle("tofu", "box", (0.08, 0.12, 0.04), (0.05, BOARD_Y, 0.04)),
                 worked=True)),
    (
        *[w for k, x in enumerate((0.03, 0.07), start=1) for w in (
            Waypoint(f"above cut {k}", (x, BOARD_Y, 0.12), route=True),
            Waypoint(f"saw {k} back", (x, BOARD_Y + 0.03, 0.06), route=True),
            Waypoint(f"saw {k} forth", (x, BOARD_Y - 0.03, 0.045), route=True),
            Waypoint(f"cut {k}", (x, BOARD_Y, 0.035), label="Food cut?" if k == 2 else ""),
            Waypoint(f"up from cut {k}", (x, BOARD_Y, 0.12), route=True),
        )],
    ),
    gripper=CLOSED,
))

HEAD_X, HEAD_Y = 0.0, -0.25

_task(Task(
    "brush-hair",
    "Brush one stroke with the brush held in the gripper, from the top of a head to the ends "
    "of the hair.",
    (TABLE, SceneObject(Obstacle("head", "sphere", (0.09,), (HEAD_X, HEAD_Y, 0.16)),
                        worked=True)),
    (
        Waypoint("up, clear of the head", (0.0, 0.0, 0.30), route=True),
        Waypoint("above the head", (HEAD_X, HEAD_Y, 0.29), route=True),
        Waypoint("on the head", (HEAD_X, HEAD_Y, 0.255), label="Brush contacted head?"),
        *_meridian((HEAD_X, HEAD_Y, 0.16), 0.10, [30.0, 60.0]),
        Waypoint("hair ends", (HEAD_X - 0.105, HEAD_Y, 0.09),
                 _rot((0.0, -math.radians(70), 0.0)), label="Hair brushed?"),
    ),
    gripper=CLOSED,
))


def task(name: str, interface: str | None = None) -> Task:
    """A task by name, as the users of ``interface`` performed it; unknown names list the six."""
    if name not in TASKS:
        from ifrecon.exceptions import BadParameter

        raise BadParameter("task", name, f"one of {', '.join(TASKS)}")
    return VARIANTS.get((name, interface or ""), TASKS[name])

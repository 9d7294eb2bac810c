"""Record simulated demonstrations: the operator commands, the arm executes, the log records.

The arm executes each commanded tool twist through the IK stage at 100 Hz from its home
configuration, so the recorded joints are what a real arm under that controller would do,
limits and all, and the recorded poses are exactly the forward kinematics of the recorded
joints. The recorder writes the demonstration schema: pose, gripper, mode (mask from it),
clearance (distance from the tool centre point to the nearest obstacle of the scene) and
joints. The success check reads only the recording.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ifrecon.core import quaternion as quat
from ifrecon.core.demonstration import Demonstration
from ifrecon.core.interface import DIMENSIONS, Interface, load_interface
from ifrecon.feasibility.check import self_model
from ifrecon.ik.differential_ik import DifferentialIK, IKSettings
from ifrecon.robot.model import Robot, load_robot, pin
from ifrecon.robot.scene import Obstacle, Scene
from ifrecon.sim.contact import TOUCH, describe, first_collision, task_contact
from ifrecon.sim.geometry import TaskFrame, point_clearance
from ifrecon.sim.objects import CLOSED_ABOVE, GRASP_REACH, lowest_point, released_heights
from ifrecon.sim.operator import Operator, OperatorModel
from ifrecon.sim.tasks import SET_DOWN_AIM, Task, rotation_matrix, task

F64 = NDArray[np.float64]
RATE_HZ = 100.0
WAYPOINT_TIMEOUT_S = 30.0
FUMBLES = ("offset", "drop", "abort")


@dataclass(frozen=True)
class Targets:
    """The operator's cumulative goal at each waypoint (base frame)."""

    position: F64
    rotation: F64
    gripper: float


def waypoint_targets(t: Task, tf: TaskFrame) -> list[Targets]:
    """Where each waypoint asks the tool to be; unspecified parts carry over."""
    p, R, g = tf.home_position.copy(), tf.home_rotation.copy(), t.gripper
    out = []
    for w in t.waypoints:
        if w.position is not None:
            p = tf.point(np.array(w.position))
        if w.rotation is not None:
            R = tf.R @ rotation_matrix(w.rotation) @ tf.R.T @ tf.home_rotation
        if w.gripper is not None:
            g = w.gripper
        out.append(Targets(p, R, g))
    return out


SIM_IK = IKSettings(gamma=1e-3, posture_weight=1e-6, damping=1e-8)

STOP_GAP = 0.003
"""Gap [m] that the controller keeps between two bodies of the arm (its links, tool, the table
plane), and between the arm, its tool or what it carries and the task's scene
(:mod:`ifrecon.sim.contact`: the obstacles it must keep clear of, and the links against the
objects the tool works on), as a careful operator under an arm's collision protection does: a
motion that closes a gap is stopped when the gap, less the distance the motion needs to stop
(closing speed² / (2 × the ramp of :data:`SLEW`) plus one sample), would fall below it. So the
simulated operator cannot drive the tool into the table, a carried box into the shelf or the
arm into itself (the recorder would otherwise write a demonstration no arm could have made).
Commands along the stopped directions are refused until the gap opens again, the others pass.
It stops what the commands close, not all drift: an attempt that still ends up inside the
scene fails as a collision (:func:`run_protocol`)."""

SCENE_MARGIN = 0.027
"""The scene's gap is measured again where the bound on it (the last measured gap less how
far the arm may have moved since, :meth:`~ifrecon.sim.contact.TaskContact.travel`) falls
within this [m] of :data:`STOP_GAP`; in between, the bound stands for it. Wider than the
distance a motion at the operators' speeds needs to stop (≤ 1.5 cm at 0.1 m/s), so the
bound's own fall never stops one."""

NEAR_GAP = 0.08
"""Below this gap [m] the gaps are computed every sample, above it every fifth (no body of the
arm closes 8 cm in 5 samples at the arms' speed limits)."""
SLEW = np.array([0.5, 0.5, 0.5, 2.0, 2.0, 2.0])
"""The teleoperation controller's ramp on the commanded twist: [m/s², m/s², m/s², rad/s²…].

A controller does not jump the tool to the commanded speed (the arm could not: the xArm7's
joints accelerate at 20 rad/s² at most, the Jaco2's at 4): each dimension's speed follows the
command within these rates, and a dimension the command stops is brought to rest before a
newly commanded one starts, so the tool still moves along one mode's dimensions at a time."""


def slew(executed: F64, command: F64, dt: float) -> F64:
    """The twist the controller executes after ``executed`` when ``command`` is asked [m/s, rad/s].

    Each dimension moves toward its command by at most :data:`SLEW` · dt [s]; while a
    dimension the command leaves at zero is still moving, dimensions at rest stay there.
    """
    step = np.clip(command - executed, -SLEW * dt, SLEW * dt)
    out: F64 = executed + step
    stopping = (command == 0) & (executed != 0)
    if stopping.any():
        out[(executed == 0) & ~stopping] = 0.0
    out[np.abs(out) < 1e-12] = 0.0
    return out
"""The simulated arm's controller: as the IK stage, with the JParse treatment only at the
edge of singularity, since the commanded twists are pre-scaled (:func:`scale_twist`) so that
the arm follows them along their direction; a recorded one-axis command then moves one axis."""


def simulator_ik(robot: Robot) -> DifferentialIK:
    """The IK stage that executes the operator's commands, within the arm's limits.

    The controller ramps the commanded twist (:data:`SLEW`), as a teleoperation controller
    does, so that the joints can follow it within their acceleration limits and the tool
    moves along the commanded dimensions only; where the arm cannot (a command it cannot
    follow stops at once, or a singularity needs fast joints) it lags for a few samples.
    """
    return DifferentialIK(robot, settings=SIM_IK, solver="active-set")


def scale_twist(ik: DifferentialIK, twist: F64, dt: float, R_world: F64) -> F64:
    """Scale a commanded twist so the arm can follow it along its direction.

    As a teleoperation controller does: where the joint rates the twist needs (J⁺ v) exceed
    a joint's speed limit the whole twist is slowed, and a joint at its position margin that
    the twist would push further stops it. So the tool never moves along dimensions the user
    did not command.
    """
    robot = ik.robot
    L = ik.settings.length_scale
    v = np.r_[R_world @ twist[:3] / L, R_world @ twist[3:]]
    J = ik._J
    margin = ik.settings.limit_margin + 1e-6
    free = np.ones(robot.nv, dtype=bool)
    qdot = np.zeros(robot.nv)
    for _ in range(robot.nv):  # joints that would pass their margin are locked; the rest
        qdot[:] = 0.0          # use the arm's redundancy to keep the commanded direction
        qdot[free] = np.linalg.lstsq(J[:, free], v, rcond=1e-6)[0]
        room = np.where(qdot < 0, ik.angles - (robot.lower + margin),
                        (robot.upper - margin) - ik.angles)
        hitting = free & (np.abs(qdot) * dt > np.maximum(room, 0.0)) & (np.abs(qdot) > 1e-12)
        if not hitting.any():
            break
        free &= ~hitting
        if not free.any():
            break
    scale = max(float(np.linalg.norm(v)), 1e-12)
    if not free.any() or float(np.linalg.norm(J @ qdot - v)) > 1e-3 * scale:
        return np.zeros(6)  # the arm cannot move this way: the command has no effect
    with np.errstate(divide="ignore"):
        ratio = np.abs(qdot) / robot.velocity
    s = min(1.0, 0.95 / ratio.max()) if ratio.max() > 0 else 1.0
    out: F64 = twist * min(s, _accelerated(qdot, ik._vprev, robot.acceleration * dt, s))
    return out


def _accelerated(qdot: F64, previous: F64, step: F64, s: float) -> float:
    """The largest scale ≤ ``s`` of joint rates ``qdot`` [rad/s] that the joints can reach.

    Each joint stays within ``step`` [rad/s] (its acceleration limit times dt) of its
    ``previous`` rate: a controller slows the commanded twist along its direction where the
    joints cannot speed up faster. ``s`` where no scale keeps every joint within (the IK stage
    then lags) or the previous rates are unknown.
    """
    if not np.isfinite(previous).all():
        return s
    lo, hi = 0.0, s
    moving = np.abs(qdot) > 1e-12
    b1 = (previous[moving] - 0.95 * step[moving]) / qdot[moving]
    b2 = (previous[moving] + 0.95 * step[moving]) / qdot[moving]
    lo = max(lo, float(np.minimum(b1, b2).max(initial=0.0)))
    hi = min(hi, float(np.maximum(b1, b2).min(initial=s)))
    return hi if lo <= hi else s


def _closing(was: float, now: float, dt: float, touch: float = 0.0) -> float:
    """How fast [m/s] a gap closed over a step dt [s], from ``was`` to ``now`` [m] (0: opened).

    A change within ``touch`` [m] closes nothing (coal's rounding of a contact,
    :data:`~ifrecon.sim.contact.TOUCH`), nor does one from an unmeasured gap (``was``
    infinite).
    """
    return max(0.0, (was - now - touch) / dt) if np.isfinite(was) else 0.0


def pose_error(target: Targets, position: F64, rotation: F64) -> F64:
    """Base-frame error (dx, dy, dz [m], rotation vector [rad]) from a pose to a target."""
    return np.r_[target.position - position, pin.log3(target.rotation @ rotation.T)]


@dataclass
class Attempt:
    """One simulated attempt.

    Attributes:
        demo: The recording.
        success: The task's success check passed.
        subgoals: The paper's sub-goal questions and whether each was met, in order.
        fumble: Why the attempt failed ("" when it succeeded): a mistake injected with
            :func:`simulate`'s ``fumble`` (tests), or, in the protocol, what the operator's
            own errors made it miss.
        timed_out: The operator gave up on a waypoint after 30 s.
    """

    demo: Demonstration
    success: bool
    subgoals: dict[str, bool]
    fumble: str = ""
    timed_out: bool = False


def check_success(t: Task, robot: Robot, demo: Demonstration, route: bool = True
                  ) -> tuple[bool, dict[str, bool]]:
    """The task's success check: every waypoint met, in order, within its check tolerance.

    Args:
        t: The task.
        robot: The arm the demonstration ran on.
        demo: The demonstration (base frame).
        route: Also require the operator's route via-points (the protocol's check of a
            recorded attempt). ``False`` checks outcomes only, the same for raw and lifted
            demonstrations and learned policies: route waypoints are skipped; every other
            waypoint is checked whole, position, orientation and gripper, a position it keeps
            from a route waypoint included (the cup is flipped where it was carried to).
            A release that sets an object down (``rest``) also asks that the object let go
            be on the table (its lowest point within ``rest`` of it), raw, lifted or learned.

    Returns:
        Overall success and, per reported sub-goal, whether it was met (after all before it).
    """
    tf = TaskFrame(robot)
    targets = waypoint_targets(t, tf)
    R = np.array([pin.Quaternion(q[3], q[0], q[1], q[2]).toRotationMatrix()
                  for q in demo.orientation])
    start = 0
    met: list[bool] = []
    grip_before = t.gripper
    labels: dict[str, bool] = {}
    for w, tg in zip(t.waypoints, targets):
        changes = abs(tg.gripper - grip_before) > 0.5
        grip_before = tg.gripper
        if w.route and not route:
            continue
        if start >= len(demo) or (met and not met[-1]):
            met.append(False)
            labels.setdefault(w.label, False)
            continue
        dp = np.linalg.norm(demo.position[start:] - tg.position, axis=1)
        rel = np.einsum("ij,njk->nik", tg.rotation, np.transpose(R[start:], (0, 2, 1)))
        ang = np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0))
        grip_ok = np.abs(demo.gripper[start:] - tg.gripper) <= 0.1
        ok = (dp <= w.check[0]) & (ang <= w.check[1]) & grip_ok
        if changes:  # a grasp or release counts where the gripper actually acts
            first = np.flatnonzero(grip_ok)
            ok = np.zeros_like(ok)
            if len(first):
                ok[first[0]] = bool(dp[first[0]] <= w.check[0] and ang[first[0]] <= w.check[1])
            if w.rest is not None and ok.any():  # and what it let go of is on the table
                heights = released_heights(demo, robot, start + int(first[0]))
                ok[first[0]] = bool(heights) and max(heights.values()) <= w.rest
        hit = np.flatnonzero(ok)
        met.append(bool(len(hit)))
        labels.setdefault(w.label, met[-1])
        if len(hit):
            start += int(hit[0])
    labels.pop("", None)
    return all(met), labels


def simulate(t: Task | str, interface: str | Interface, robot: str | Robot,
             rng: np.random.Generator, *, fumble: str = "", model: OperatorModel | None = None,
             ik: DifferentialIK | None = None, protect: bool = True
             ) -> tuple[Demonstration, str, bool]:
    """Record one attempt of a task.

    Args:
        t: The task (or its name).
        interface: Interface name, TOML path or object.
        robot: The arm.
        rng: Random generator (the operator's variability).
        fumble: Mistake to make: ``""`` none, ``"offset"`` (miss one waypoint by three check
            tolerances), ``"drop"`` (open the gripper too early), ``"abort"`` (stop early).
        model: Operator speeds and habits.
        ik: An IK stage to reuse (its state is reset).
        protect: The controller's collision protection (:data:`STOP_GAP`); False records
            what an arm without it would do, contacts and all (for tests of the checks).

    Returns:
        The demonstration, a description of the fumble made ("" if none), and whether a
        waypoint timed out.
    """
    iface = load_interface(interface)
    t = task(t, iface.name) if isinstance(t, str) else t
    robot = load_robot(robot)
    tf = TaskFrame(robot)
    ik = ik or simulator_ik(robot)
    ik.reset(robot.home)
    op = Operator(iface, rng, model, 1.0 / RATE_HZ)
    dt = 1.0 / RATE_HZ
    targets = waypoint_targets(t, tf)
    base_inv = robot.to_world(pin.SE3.Identity()).inverse()
    world = base_inv.inverse()
    R_world = world.rotation

    joints: list[F64] = []
    poses: list[F64] = []
    grip: list[float] = []
    modes: list[int] = []
    wp_index: list[int] = []
    g = t.gripper
    current = base_inv * ik.pose
    executed = np.zeros(6)  # the controller's current twist (see SLEW)

    reach_of = [np.array([d in m for d in DIMENSIONS[:6]]) for m in iface.modes]
    contact = self_model(robot, True, 0.0)
    scene = task_contact(t, robot) if protect else None
    if scene is not None:
        scene.reset(g)
    regrip = False  # the gripper picked up or let go since the scene's gap was measured

    def record(k: int) -> None:
        nonlocal regrip
        if scene is not None and scene.follow(current, g):  # picks up, lets go
            regrip = True
        joints.append(ik.angles.copy())
        poses.append(pin.SE3ToXYZQUAT(current))
        grip.append(g)
        # while the controller still brings the last mode's motion to rest, that is the
        # mode the recording shows: the new one moves nothing yet
        moving = executed != 0
        if modes and moving.any() and (moving & ~reach_of[op.mode - 1]).any():
            modes.append(modes[-1])
        else:
            modes.append(op.mode)
        wp_index.append(k)

    def actuate(k: int, goal: float) -> float:
        """Switch to the gripper and drive it to ``goal``, the arm holding its pose."""
        nonlocal g, current
        for _mode, _twist, rate in op.gripper(g, goal):
            g = float(np.clip(g + rate * dt, 0.0, 1.0))
            ik.step(world * current, dt)
            current = base_inv * ik.pose
            record(k)
        return goal

    held: list[tuple[Obstacle, pin.SE3]] = []  # what the gripper holds, in the tool frame
    scene_gap, scene_travel, scene_angles = -np.inf, 0.0, ik.angles.copy()
    record(0)
    gap_was = scene_was = np.inf  # the last gaps [m]: the arm's own, the scene's (inf: far)
    refused = np.zeros(6)  # per dimension: the sign of motion the controller refuses, or 0
    which = -1
    if fumble:
        candidates = {
            "offset": [i for i, w in enumerate(t.waypoints) if w.position is not None and i],
            "drop": [i for i, w in enumerate(t.waypoints) if w.gripper == 0.0 and i > 1],
            "abort": list(range(1, len(t.waypoints))),
        }[fumble]
        if not candidates:
            fumble, candidates = "abort", list(range(1, len(t.waypoints)))
        which = int(rng.choice(candidates))
    made = ""
    timed_out = False
    habit_p = op.m.habit
    for k, (w, tg) in enumerate(zip(t.waypoints, targets)):
        if fumble == "abort" and k == which:
            made = f"abort before '{w.name}'"
            break
        goal = tg
        if fumble == "offset" and k == which:
            direction = rng.normal(size=2)
            direction /= np.linalg.norm(direction)
            shift = 3.0 * w.check[0] * np.r_[direction, 0.0]
            goal = Targets(tg.position + shift, tg.rotation, tg.gripper)
            made = f"offset at '{w.name}'"
        if fumble == "drop" and k == which - 1:
            goal = Targets(tg.position, tg.rotation, 0.0)
            made = f"dropped before '{w.name}'"
        if w.rest is not None:  # set the carried object down: lower it first, then let go
            goal = set_down_goal(goal, held)
        elif abs(goal.gripper - g) > 1e-9:
            g = actuate(k, goal.gripper)
            held = holding(t, tf, current) if g > CLOSED_ABOVE else []
        tol = np.array([w.tolerance[0]] * 3 + [w.tolerance[1]] * 3)
        habit = bool(rng.random() < habit_p)
        seen = op.misjudgement()  # the error the operator sees at the pose itself
        deadline = len(modes) + int(WAYPOINT_TIMEOUT_S * RATE_HZ)
        op.stuck.clear()
        while len(modes) < deadline:
            err = pose_error(goal, current.translation, current.rotation) + seen
            chunk = op.drive(err, tol, habit)
            if not chunk:
                break
            command = current.copy()  # integrated commands: the IK's feedback removes drift
            for _mode, asked, _ in chunk:
                asked = np.where(np.sign(asked) * refused > 0, 0.0, asked)
                twist = slew(executed, asked, dt)
                if np.any(twist):
                    twist = scale_twist(ik, twist, dt, R_world)
                    command = pin.SE3(pin.exp3(twist[3:] * dt) @ command.rotation,
                                      command.translation + twist[:3] * dt)
                executed = twist  # what the controller ran (scaled, or stopped, by the arm)
                ik.step(world * command, dt)
                current = base_inv * ik.pose
                if np.linalg.norm(current.translation - command.translation) > 1e-3:
                    command = current.copy()  # the arm could not follow: no wind-up
                guards: list[tuple[float, float]] = []  # (gap [m], closing speed [m/s])
                if scene is not None:  # the scene's gap: measured where it may have closed
                    scene_travel += scene.travel(ik.angles - scene_angles)
                    scene_angles = ik.angles.copy()
                    if regrip or scene.lifting or \
                            scene_travel >= scene_gap - STOP_GAP - SCENE_MARGIN:
                        lifting = scene.lifting
                        scene_gap, scene_travel = scene.at(ik.angles, current).distance, 0.0
                        # where the pairs measured changed (picked up, let go, lifted off),
                        # the gap jumps: that closes nothing (a lift stopped as it lifted off)
                        was = np.inf if regrip or lifting != scene.lifting else scene_was
                        regrip = False
                        guards.append((scene_gap, _closing(was, scene_gap, dt, TOUCH)))
                        scene_was = scene_gap
                    else:  # proven farther than the stop needs: nothing to guard
                        scene_was = np.inf
                if scene is not None and (gap_was < NEAR_GAP or len(modes) % 5 == 0):
                    gap = contact.at(ik.angles).gap
                    guards.append((gap, _closing(gap_was, gap, dt)))
                    gap_was = gap
                if guards:
                    if any(c > 0 and g - c ** 2 / (2 * SLEW[0]) - c * dt < STOP_GAP
                           for g, c in guards):  # stop the motion closing it
                        refused = np.where(executed != 0, np.sign(executed), refused)
                    elif all(c == 0 for _, c in guards) and \
                            min(gap_was, scene_was) > STOP_GAP + 0.005:
                        refused[:] = 0.0
                record(k)
            op.progress(err, pose_error(goal, current.translation, current.rotation) + seen)
        else:
            timed_out = True
        if w.rest is not None and abs(goal.gripper - g) > 1e-9:
            g = actuate(k, goal.gripper)
            held = []
    if fumble == "offset" and not made:
        made = "offset (not reached)"
    xyzq = np.array(poses)
    wp = np.array(wp_index)
    clearance = np.full(len(xyzq), np.inf)
    for k in np.unique(wp):
        active = [o.obstacle for o in t.objects if o.since <= k < o.until]
        rows = wp == k
        if active:
            clearance[rows] = point_clearance([tf.obstacle(o) for o in active], xyzq[rows, :3])
    demo = Demonstration(
        # one hemisphere from sample to sample: the forward kinematics' sign of a quaternion
        # is arbitrary, and learners read a flip as a full turn
        time=np.arange(len(xyzq)) * dt, position=xyzq[:, :3],
        orientation=quat.continuous(xyzq[:, 3:]),
        gripper=np.array(grip), mode=np.array(modes), interface=iface, clearance=clearance,
        joints=np.array(joints), robot=robot.name,
        source=f"{t.name}/{iface.name}/{robot.name}", task=t.name,
    )
    return demo, made, timed_out


def holding(t: Task, tf: TaskFrame, tool: pin.SE3) -> list[tuple[Obstacle, pin.SE3]]:
    """The movable objects a gripper closed at ``tool`` (base frame) picks up, in its frame.

    Each (shape in the base frame where the task stands it, its pose in the tool frame), for
    the objects within :data:`~ifrecon.sim.objects.GRASP_REACH` [m] of the tool point.
    """
    out = []
    for o in t.objects:
        if o.movable:
            placed = tf.obstacle(o.obstacle)
            if np.linalg.norm(tool.translation - np.array(placed.xyz)) <= GRASP_REACH:
                out.append((placed, tool.inverse() * placed.placement()))
    return out


def set_down_goal(goal: Targets, held: list[tuple[Obstacle, pin.SE3]]) -> Targets:
    """``goal`` with its height set so that what the gripper holds rests on the table.

    The tool's height [m] at which, with the goal's orientation, the lowest held object's
    lowest point is :data:`~ifrecon.sim.tasks.SET_DOWN_AIM` above the table (z = 0 of the
    base frame), as a person lowers a cup until it is on the table whatever its hold; the
    goal unchanged when nothing is held.
    """
    if not held:
        return goal
    below = max(-lowest_point(o, goal.rotation @ T.rotation, goal.rotation @ T.translation)
                for o, T in held)  # how far [m] the held objects reach below the tool point
    position = goal.position.copy()
    position[2] = SET_DOWN_AIM + below
    return Targets(position, goal.rotation, goal.gripper)


SCENE_FILE = "scene.toml"
"""The name of the scene file ``ifrecon simulate`` writes beside its demonstrations."""


def scene_of(t: Task | str, robot: str | Robot) -> Scene:
    """The task's obstacles in the robot's base frame (for ``reconstruct(scene=)``).

    The objects nothing may touch (:mod:`ifrecon.sim.contact`): not those the tool works on
    (a pipe, tofu, a head) nor the movable ones (a cup, a cereal box), which a scene of fixed
    obstacles checked against the tool cannot hold.
    """
    t = task(t) if isinstance(t, str) else t
    tf = TaskFrame(load_robot(robot))
    obstacles: list[Obstacle] = [tf.obstacle(o.obstacle) for o in t.objects
                                 if not o.worked and not o.movable]
    return Scene(tuple(obstacles), f"task {t.name}")


@dataclass
class ProtocolResult:
    """All attempts of one task and interface under the paper's protocol.

    Attributes:
        task: Task name.
        interface: Interface name.
        robot: Robot name.
        attempts: Every attempt, in order.
    """

    task: str
    interface: str
    robot: str
    attempts: list[Attempt] = field(default_factory=list)

    @property
    def successes(self) -> list[Attempt]:
        """The successful attempts."""
        return [a for a in self.attempts if a.success]


def run_protocol(t: Task | str, interface: str | Interface, robot: str | Robot, seed: int,
                 *, successes: int = 5, max_attempts: int = 20,
                 model: OperatorModel | None = None,
                 progress: Callable[[int], None] | None = None) -> ProtocolResult:
    """The paper's protocol: attempt until ``successes`` succeed, at most ``max_attempts``.

    No mistake is injected: an attempt fails where the simulated operator's own errors make
    it fail (a pose misjudged beyond the check's tolerance, an arm driven against its limits
    until the operator gives up on a waypoint, the arm, tool or a carried object inside the
    scene: :func:`~ifrecon.sim.contact.first_collision`). Seeded: the same arguments give
    the same attempts. ``progress`` is called with 1 after each attempt.
    """
    iface = load_interface(interface)
    t = task(t, iface.name) if isinstance(t, str) else t
    robot = load_robot(robot)
    ik = simulator_ik(robot)
    result = ProtocolResult(t.name, iface.name, robot.name)
    for child in protocol_seeds(t, iface, seed, max_attempts):
        result.attempts.append(run_attempt(t, iface, robot, child, model=model, ik=ik))
        if progress is not None:
            progress(1)
        if len(result.successes) >= successes:
            break
    return result


def protocol_seeds(t: Task, iface: Interface, seed: int, attempts: int
                   ) -> list[np.random.SeedSequence]:
    """The seed of each attempt of :func:`run_protocol`, in order (independent streams)."""
    seq = np.random.SeedSequence([seed, sum(map(ord, t.name)), sum(map(ord, iface.name))])
    return seq.spawn(attempts)


def run_attempt(t: Task, iface: Interface, robot: Robot, seed: np.random.SeedSequence, *,
                model: OperatorModel | None = None, ik: DifferentialIK | None = None
                ) -> Attempt:
    """One attempt of :func:`run_protocol`, from its seed (:func:`protocol_seeds`)."""
    demo, _, timed_out = simulate(t, iface, robot, np.random.default_rng(seed), model=model,
                                  ik=ik)
    ok, subgoals = check_success(t, robot, demo)
    missed = [q for q, v in subgoals.items() if not v]
    why = "" if ok else ("timed out at a waypoint" if timed_out else
                         f"missed {missed[0]!r}" if missed else "missed a route waypoint")
    hit = first_collision(t, robot, demo)
    if hit is not None:
        ok, why = False, describe(*hit)
    return Attempt(demo, ok, subgoals, why, timed_out)

"""Roll a policy out on the simulated arm and check the task's sub-goals.

The policy drives the arm through the IK stage from the task's start (the robot's home pose):
at each 100 Hz step it sees the state of the arm's actual tool pose (as in training); its
action — a pose change ``horizon`` samples ahead and a gripper command — is executed for one
sample (1/horizon of the pose change, the gripper closed at ≥ 0.5), then it is asked again.

The controller acts as the xArm7's does on a Cartesian command: it solves for the joints the
commanded pose needs (one Newton step of the pose error from the present joints, J⁺ e, no
limits in it) and, where that needs a joint beyond its limit, stops the arm with an error
instead of clamping it: the rollout ends there (:func:`beyond_limits`).

Checks, as the paper's Appendix tables, the same for raw, lifted and policy data
(:func:`outcome`):

* *Within joint limits?* — no command needed a joint beyond its limit (the controller never
  stopped the arm), and every recorded joint is within its limits;
* *Collision free?* — no arm link, the tool or a carried object is inside the task's scene
  (:func:`~ifrecon.sim.contact.first_collision`, coal, as the lift's clearance);
* the task's sub-goals (:func:`~ifrecon.sim.simulate.check_success` on outcomes, not on
  the operator's route: a policy learned from lifted demonstrations composes the route);
* *Overall success?* — all of them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ifrecon.core import quaternion as quat
from ifrecon.core.demonstration import Demonstration
from ifrecon.core.interface import SIP_PUFF
from ifrecon.ik.differential_ik import DifferentialIK
from ifrecon.robot.model import Robot, load_robot, pin
from ifrecon.sim.contact import describe, first_collision
from ifrecon.sim.geometry import TaskFrame, point_clearance
from ifrecon.sim.simulate import check_success
from ifrecon.sim.tasks import Task, task

F64 = NDArray[np.float64]


@dataclass
class RolloutResult:
    """Outcome of one rollout.

    Attributes:
        demo: The executed trajectory.
        checks: Sub-goal question → passed, in the paper's order (overall first).
        limit_row: The step whose command needed a joint beyond its limit (the controller
            stopped the arm there), or None.
        why: Why each failed check failed, by question.
    """

    demo: Demonstration
    checks: dict[str, bool] = field(default_factory=dict)
    limit_row: int | None = None
    why: dict[str, str] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        """Overall success."""
        return self.checks.get("Overall success?", False)


class Replay:
    """A "policy" that steers back onto a recorded demonstration (for checking the checks).

    At its k-th call it returns the action from the state it is given to the demonstration's
    pose ``horizon`` samples after sample k, with the gripper command behind sample k: the
    perfect policy for that demonstration, in the same closed loop as a learned one. The
    demonstration must start where the rollout does (a simulated demo starts at the robot's
    home pose).
    """

    def __init__(self, demo: Demonstration, horizon: int = 10) -> None:
        from ifrecon.core.dataset import actions_toward, gripper_command, lookahead

        self._toward = actions_toward
        self.demo = demo
        self.horizon = horizon
        self.episode_length = float(len(demo))
        self._ahead = lookahead(len(demo), horizon)
        self._command = gripper_command(demo.gripper)
        self._start = demo.orientation[0]
        self._k = 0

    def __call__(self, state: F64) -> F64:
        """The action toward the demonstration (to stay at its end after the end)."""
        k = min(self._k, len(self.demo) - 1)
        d, j = self.demo, self._ahead[k]
        self._k += 1
        here = quat.multiply(quat.exp(state[3:6]), self._start)  # state rotation is relative
        out: F64 = self._toward(state[None, :3], here[None], d.position[j:j + 1],
                                  d.orientation[j:j + 1], self._command[k:k + 1])[0]
        return out


def beyond_limits(robot: Robot, angles: F64, current: Any, target: Any) -> int | None:
    """The joint a Cartesian command needs beyond its limit, as the xArm7's controller finds it.

    Args:
        robot: The arm.
        angles: The present joint angles (nv,) [rad].
        current: The tool's pose now (pin.SE3, base frame).
        target: The commanded pose (pin.SE3, base frame).

    Returns:
        The index of the first joint the command's joint solution (one Newton step: J⁺ of the
        pose error [m, rad], no limits in it) puts beyond ``robot.lower`` .. ``robot.upper``,
        or None when every joint stays within.
    """
    error = np.r_[target.translation - current.translation,
                  pin.log3(target.rotation @ current.rotation.T)]
    J = robot.jacobian(angles)
    step = np.linalg.lstsq(J, error, rcond=1e-6)[0]
    needed = angles + step
    out = np.flatnonzero((needed < robot.lower) | (needed > robot.upper))
    return int(out[0]) if len(out) else None


def outcome(t: Task, robot: Robot, demo: Demonstration, stopped: str = ""
            ) -> tuple[dict[str, bool], dict[str, str]]:
    """The Appendix's checks of a trajectory on the arm: raw, lifted or a policy's alike.

    Args:
        t: The task.
        robot: The arm.
        demo: The trajectory, with the joints that executed it.
        stopped: Why the controller stopped the arm ("" if it did not).

    Returns:
        Question → passed (overall first, then the limits, collision and the sub-goals),
        and why each failed check failed.
    """
    why: dict[str, str] = {}
    ok, subgoals = check_success(t, robot, demo, route=False)
    joints = np.asarray(demo.joints, dtype=float)
    outside = np.flatnonzero((robot.margins(joints) < 0).any(axis=1))
    if stopped:
        why["Within joint limits?"] = stopped
    elif len(outside):
        r = int(outside[0])
        k = int(np.flatnonzero(robot.margins(joints[r]) < 0)[0])
        why["Within joint limits?"] = f"{robot.joint_names[k]} outside its limits at row {r}"
    hit = first_collision(t, robot, demo)
    if hit is not None:
        why["Collision free?"] = describe(*hit)
    for q, v in subgoals.items():
        if not v:
            why[q] = "not met (or an earlier sub-goal not)"
    within, free = "Within joint limits?" not in why, "Collision free?" not in why
    checks = {"Overall success?": ok and within and free, "Collision free?": free,
              "Within joint limits?": within, **subgoals}
    return checks, why


def rollout(policy: Callable[[F64], F64], t: Task | str, robot: str | Robot, *,
            horizon: float = 1.3, dt: float = 0.01, gripper_rate: float = 1.0
            ) -> RolloutResult:
    """Drive the arm with ``policy`` and check the task (module docstring).

    Args:
        policy: State (8,) → action (7,); its ``episode_length`` attribute [samples] sets the
            phase clock (default 1000), its ``horizon`` [samples] the look-ahead of its
            actions (default 1).
        t: The task.
        robot: The arm.
        horizon: Steps to run, as a multiple of the episode length.
        dt: Step [s].
        gripper_rate: How fast the gripper follows its command [1/s] (the simulated
            interfaces' rate).
    """
    t = task(t) if isinstance(t, str) else t
    robot = load_robot(robot)
    tf = TaskFrame(robot)
    ik = DifferentialIK(robot)
    ik.reset(robot.home)
    base_inv = robot.to_world(pin.SE3.Identity()).inverse()
    world = base_inv.inverse()
    length = float(getattr(policy, "episode_length", 1000.0)) or 1000.0
    ahead = int(getattr(policy, "horizon", 1))
    n = int(horizon * length)
    current = base_inv * ik.pose
    g = t.gripper
    poses, joints, grip = [], [], []
    limit_row = None
    stopped = ""
    q0_inv = quat.conjugate(pin.SE3ToXYZQUAT(current)[3:])
    q_prev = np.array([0.0, 0.0, 0.0, 1.0])
    r_prev = np.zeros(3)  # the last state's rotation vector [rad]
    for k in range(n):
        xyzq = pin.SE3ToXYZQUAT(current)
        poses.append(xyzq)
        joints.append(ik.angles.copy())
        grip.append(g)
        rel = quat.multiply(xyzq[3:], q0_inv)  # rotation from the start, as in training
        if np.dot(rel, q_prev) < 0:
            rel = -rel
        q_prev = rel
        r_prev = quat.log_near(rel[None], r_prev[None])[0]  # continuous, as in training
        state = np.r_[xyzq[:3], r_prev, g, min(1.0, k / max(length - 1, 1))]
        a = np.asarray(policy(state), dtype=float)
        target = pin.SE3(pin.exp3(a[3:6] / ahead) @ current.rotation,
                         current.translation + a[:3] / ahead)
        joint = beyond_limits(robot, ik.angles, current, target)
        if joint is not None:  # the controller stops the arm with an error
            limit_row = k
            stopped = (f"the command at step {k} needs {robot.joint_names[joint]} beyond its "
                       "limit: the controller stopped the arm")
            break
        ik.step(world * target, dt)
        current = base_inv * ik.pose
        command = 1.0 if a[6] >= 0.5 else 0.0
        g += float(np.clip(command - g, -gripper_rate * dt, gripper_rate * dt))
    xyzq = np.array(poses)
    obstacles = [tf.obstacle(o.obstacle) for o in t.objects if o.until >= len(t.waypoints)]
    clearance = point_clearance(obstacles, xyzq[:, :3]) if obstacles else None
    demo = Demonstration(
        time=np.arange(len(xyzq)) * dt, position=xyzq[:, :3], orientation=xyzq[:, 3:],
        gripper=np.array(grip), mode=np.zeros(len(xyzq), dtype=int), interface=SIP_PUFF,
        mask=np.ones((len(xyzq), 7), dtype=bool), clearance=clearance,
        joints=np.array(joints), robot=robot.name, source=f"rollout/{t.name}", task=t.name,
    )
    checks, why = outcome(t, robot, demo, stopped)
    return RolloutResult(demo, checks, limit_row, why)

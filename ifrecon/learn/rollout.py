"""Roll a policy out on the simulated arm and check the task's sub-goals.

The policy drives the arm through the IK stage from the task's start (the robot's home pose):
at each 100 Hz step it sees the state of the arm's actual tool pose (as in training); its
action — a pose change ``horizon`` samples ahead and a gripper command — is executed for one
sample (1/horizon of the pose change, the gripper closed at ≥ 0.5), then it is asked again.
Checks, as the paper's Appendix tables:

* *Within joint limits?* — the arm never needed a joint beyond its limit: fails from the first
  step where tracking falls behind the policy (1 mm / 1°) with a joint held at its limit;
* *Collision free?* — the tool centre point never goes deeper into the scene's obstacles than
  the training demonstrations did (1 cm of slack);
* the task's sub-goals (:func:`~ifrecon.sim.simulate.check_success` on outcomes, not on
  the operator's route: a policy learned from lifted demonstrations composes the route);
* *Overall success?* — all of them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ifrecon.core import quaternion as quat
from ifrecon.core.demonstration import Demonstration
from ifrecon.core.interface import SIP_PUFF
from ifrecon.feasibility.check import Tolerances
from ifrecon.ik.differential_ik import DifferentialIK
from ifrecon.robot.model import Robot, load_robot, pin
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
        limit_row: First step held back by a joint limit, or None.
    """

    demo: Demonstration
    checks: dict[str, bool] = field(default_factory=dict)
    limit_row: int | None = None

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


def rollout(policy: Callable[[F64], F64], t: Task | str, robot: str | Robot, *,
            min_clearance: float = -np.inf, horizon: float = 1.3, dt: float = 0.01,
            gripper_rate: float = 1.0) -> RolloutResult:
    """Drive the arm with ``policy`` and check the task.

    Args:
        policy: State (8,) → action (7,); its ``episode_length`` attribute [samples] sets the
            phase clock (default 1000), its ``horizon`` [samples] the look-ahead of its
            actions (default 1).
        t: The task.
        robot: The arm.
        min_clearance: Deepest penetration [m] the training demos had (for "Collision free?").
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
    tol = Tolerances()
    base_inv = robot.to_world(pin.SE3.Identity()).inverse()
    world = base_inv.inverse()
    length = float(getattr(policy, "episode_length", 1000.0)) or 1000.0
    ahead = int(getattr(policy, "horizon", 1))
    n = int(horizon * length)
    current = base_inv * ik.pose
    g = t.gripper
    poses, joints, grip = [], [], []
    limit_row = None
    q0_inv = quat.conjugate(pin.SE3ToXYZQUAT(current)[3:])
    q_prev = np.array([0.0, 0.0, 0.0, 1.0])
    r_prev = np.zeros(3)  # the last state's rotation vector [rad]
    margin = ik.settings.limit_margin + tol.at_limit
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
        ik.step(world * target, dt)
        current = base_inv * ik.pose
        command = 1.0 if a[6] >= 0.5 else 0.0
        g += float(np.clip(command - g, -gripper_rate * dt, gripper_rate * dt))
        off = np.linalg.norm(current.translation - target.translation) > tol.position or \
            np.linalg.norm(pin.log3(target.rotation @ current.rotation.T)) > tol.orientation
        if limit_row is None and off and (robot.margins(ik.angles) <= margin).any():
            limit_row = k
    xyzq = np.array(poses)
    obstacles = [tf.obstacle(o.obstacle) for o in t.objects if o.until >= len(t.waypoints)]
    clearance = point_clearance(obstacles, xyzq[:, :3]) if obstacles else None
    demo = Demonstration(
        time=np.arange(len(xyzq)) * dt, position=xyzq[:, :3], orientation=xyzq[:, 3:],
        gripper=np.array(grip), mode=np.zeros(len(xyzq), dtype=int), interface=SIP_PUFF,
        mask=np.ones((len(xyzq), 7), dtype=bool), clearance=clearance,
        joints=np.array(joints), robot=robot.name, source=f"rollout/{t.name}", task=t.name,
    )
    ok, subgoals = check_success(t, robot, demo, route=False)
    collision_free = clearance is None or bool(clearance.min() >= min_clearance - 0.01)
    within = limit_row is None
    checks = {"Overall success?": ok and collision_free and within,
              "Collision free?": collision_free, "Within joint limits?": within, **subgoals}
    return RolloutResult(demo, checks, limit_row)

"""ifrecon/learn/rollout.py: rolling a policy out on the simulated arm, and its checks."""

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")


def test_rollout_checks_pass_on_replay_and_fail_on_a_bad_policy(demos):
    from ifrecon.learn.rollout import Replay, rollout

    good = rollout(Replay(demos[0]), "cut-food", "xarm7")
    assert good.success and all(good.checks.values()), good.checks

    def drift(state):
        return np.array([0.002, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])

    drift.episode_length = 600
    bad = rollout(drift, "cut-food", "xarm7")
    assert not bad.success and not bad.checks["Food cut?"]

    def fold(state):  # pull the tool toward the base and down: joint4 runs into its limit
        return np.array([-0.002, 0.0, -0.0015, 0.0, 0.0, 0.0, 0.0])

    fold.episode_length = 600
    folded = rollout(fold, "cut-food", "xarm7")
    assert not folded.checks["Within joint limits?"] and folded.limit_row is not None


def test_a_command_needing_a_joint_beyond_its_limit_stops_the_arm_and_fails_the_limits_check():
    """The xArm7 controller stops the arm with an error, it does not clamp the joint."""
    from ifrecon.learn.rollout import rollout
    from ifrecon.robot.model import load_robot

    arm = load_robot("xarm7")

    def turn(state):  # the tool turned about the vertical, 0.03 rad a step: joint7 winds up
        return np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.03, 0.0])

    turn.episode_length = 1000
    r = rollout(turn, "peg-in-hole", arm)
    assert not r.checks["Within joint limits?"] and not r.success
    assert "joint7 beyond its limit" in r.why["Within joint limits?"]
    # the arm stopped at the command: nothing after it was executed, and every joint it
    # executed is within its limits (joint7 within a step of its lower limit, -2π)
    assert r.limit_row == len(r.demo) - 1 < 1000
    assert (arm.margins(r.demo.joints) >= 0).all()
    assert 0 <= r.demo.joints[-1, 6] - arm.lower[6] < 0.05
    assert r.checks["Collision free?"]  # only the limit failed it


def test_beyond_limits_names_the_joint_the_commands_solution_puts_outside():
    from ifrecon.learn.rollout import beyond_limits
    from ifrecon.robot.model import load_robot, pin

    arm = load_robot("xarm7")
    q = arm.home.copy()
    q[6] = arm.lower[6] + 0.1  # joint7 0.1 rad from its lower limit (turning the tool left
    # about the vertical turns joint7 the other way: its axis points down)
    p, quat = arm.fk(q)
    now = pin.XYZQUATToSE3(np.r_[p, quat])
    assert beyond_limits(arm, q, now, now) is None
    small, large = (pin.SE3(pin.exp3(np.array([0.0, 0.0, a])) @ now.rotation, now.translation)
                    for a in (0.05, 0.3))
    assert beyond_limits(arm, q, now, small) is None
    turned = beyond_limits(arm, q, now, large)
    assert turned is not None and arm.joint_names[turned] == "joint7"

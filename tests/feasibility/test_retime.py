"""Retiming a joint path to the fastest timing within the arm's limits (TOPP-RA), checked."""

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")
pytest.importorskip("toppra", reason="toppra is not installed")

from ifrecon.exceptions import RetimingFailed
from ifrecon.feasibility.check import check_feasibility
from ifrecon.feasibility.motion import motion
from ifrecon.feasibility.retime import retime
from tests.kinematics_helpers import demo_from_joints


def _step(robot, joint, speed, n=90, rest=10, dt=0.01):
    """At rest for ``rest`` rows, then joint ``joint`` at ``speed`` [rad/s] at once."""
    path = np.tile(robot.home, (n, 1))
    path[:, joint] += np.maximum(np.arange(n) - rest, 0) * speed * dt
    return path


@pytest.fixture(params=["xarm", "jaco"])
def robot(request):
    return request.getfixturevalue(request.param)


def test_a_velocity_step_is_retimed_within_the_limits_and_becomes_feasible(robot):
    # from rest to 1 rad/s (xArm7) or half its speed (Jaco2) within 10 ms; the corner is
    # rounded within the 1 mm tolerance (at 1.6 rad/s the xArm7's tool moves 8 mm a sample,
    # and rounding that corner within its limits leaves the polyline by 1.2 mm)
    # (joint2 tilting back on the xArm7, so the tool rises rather than dipping into the table)
    sign = -1.0 if robot.name == "xarm7" else 1.0
    path = _step(robot, 1, sign * min(1.0, 0.5 * robot.velocity[1]))
    demo = demo_from_joints(robot, path)
    before = check_feasibility(demo, robot)
    assert not before.feasible and before.verdict == "too fast"
    out = retime(demo, path, robot)
    # verified at the output's own rate, not trusted: every sample within the limits
    moved = motion(out.demo.joints, out.demo.time, robot.acceleration, robot.velocity)
    assert (moved.peak_velocity <= robot.velocity * (1 + 1e-6)).all()
    assert moved.acceleration_ratio.max() <= 1 + 1e-6
    assert out.peak_acceleration_ratio == pytest.approx(moved.acceleration_ratio.max())
    # the same geometry: endpoints kept, every pose within 1 mm / 1° of the original path
    np.testing.assert_array_equal(out.demo.joints[0], path[0])
    np.testing.assert_array_equal(out.demo.joints[-1], path[-1])
    assert out.path_deviation[0] < 1e-3 and out.path_deviation[1] < np.radians(1)
    # slower where it must be, and never faster than the demonstration
    assert out.duration > demo.duration and out.slowdown > 1
    dt = np.diff(out.demo.time)
    np.testing.assert_allclose(dt, np.median(np.diff(demo.time)), rtol=1e-9)
    # the retimed demo, with its joints or tracked anew, is feasible
    assert check_feasibility(out.demo, robot).feasible
    tracked = check_feasibility(out.demo.with_(joints=None), robot)
    assert tracked.feasible, tracked.reason


def test_retiming_keeps_the_demonstrations_pauses_and_its_gripper(xarm):
    path = _step(xarm, 1, 1.0, n=120, rest=40)
    demo = demo_from_joints(xarm, path)
    gripper = np.r_[np.zeros(20), np.linspace(0, 1, 20), np.ones(80)]  # closes while at rest
    demo = demo.with_(gripper=gripper)
    out = retime(demo, path, xarm)
    # the 0.4 s pause takes its 0.4 s (ṡ ≤ 1): the gripper closes over the same time
    closing = out.demo.time[(out.demo.gripper > 0) & (out.demo.gripper < 1)]
    assert closing.max() - closing.min() == pytest.approx(0.18, abs=0.011)
    assert out.demo.gripper[-1] == 1 and out.demo.gripper[0] == 0
    moving = np.flatnonzero(np.abs(np.diff(out.demo.joints[:, 1])) > 1e-9)
    assert out.demo.time[moving[0]] == pytest.approx(0.4, abs=0.011)


def test_each_retimed_sample_holds_the_input_sample_at_or_before_its_path_parameter(xarm):
    path = _step(xarm, 1, 1.0, n=120, rest=40)
    demo = demo_from_joints(xarm, path)
    out = retime(demo, path, xarm)
    held = out.held
    assert len(held) == len(out.demo) and held[0] == 0 and held[-1] == len(demo) - 1
    assert (np.diff(held) >= 0).all()
    np.testing.assert_array_equal(out.demo.mode, demo.mode[held])
    np.testing.assert_array_equal(out.demo.mask, demo.mask[held])
    # the retimed pose lies between the held sample's and the next one's (the path)
    nxt = np.minimum(held + 1, len(demo) - 1)
    lo = np.minimum(demo.position[held, 0], demo.position[nxt, 0]) - 1e-3
    hi = np.maximum(demo.position[held, 0], demo.position[nxt, 0]) + 1e-3
    assert ((out.demo.position[:, 0] >= lo) & (out.demo.position[:, 0] <= hi)).all()


def test_joints_that_do_not_match_the_demo_are_refused(xarm):
    demo = demo_from_joints(xarm, _step(xarm, 1, 0.5))
    with pytest.raises(RetimingFailed, match=r"joints of shape \(3, 7\)"):
        retime(demo, np.zeros((3, 7)), xarm)


def test_a_too_fast_demo_is_made_executable_by_retiming_its_slowed_down_path(xarm):
    from ifrecon.feasibility.retime import executable

    sign = -1.0
    path = _step(xarm, 1, sign * 1.0)
    demo = demo_from_joints(xarm, path)
    out, report, retiming = executable(demo, xarm)
    assert retiming is not None and report.feasible and report.verdict == "feasible"
    assert out.duration == pytest.approx(retiming.duration) and out.duration > demo.duration
    # a feasible demo comes back as it is
    same, again, none = executable(out, xarm)
    assert none is None and same is out and again.feasible

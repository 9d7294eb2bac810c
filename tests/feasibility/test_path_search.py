"""Search before giving up: a joint path where the tracker lost the poses (path_search.py)."""

import math

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from scipy.spatial.transform import Rotation, Slerp

from ifrecon.exceptions import BadInput, IfreconError
from ifrecon.feasibility.check import track
from ifrecon.feasibility.path_search import PathSearch, search_path, verify_path
from ifrecon.ik.differential_ik import DifferentialIK, IKSettings
from ifrecon.robot.model import pin
from tests.kinematics_helpers import demo_from_joints

ACC = np.full(7, 20.0)  # [rad/s²], the xArm7's (xarm_ros2 joint_limits.yaml)
TOL_P, TOL_R = 1e-3, math.radians(1.0)
MARGIN = math.radians(1.0)  # the IK's default limit margin


def _turn_over_the_wrist(robot, seconds=2.0):
    """From home, the tool turns 86° about the base's y axis from pointing down toward
    pointing forward while it moves 10 cm sideways and down: the motion of the paper-lifted
    pick-and-place demos. The plain tracker drives joint2 to 0 (joints 1 and 3 align) while
    joint6 crosses 0 (joints 5 and 7 align) and loses the poses there."""
    p0, q0 = robot.fk(robot.home)
    n = round(seconds * 100)
    s = 0.5 - 0.5 * np.cos(np.linspace(0.0, math.pi, n))
    r0 = Rotation.from_quat(q0)
    r1 = Rotation.from_rotvec(math.radians(-86.0) * np.array([0.0, 1.0, 0.0])) * r0
    turn = Slerp([0.0, 1.0], Rotation.concatenate([r0, r1]))
    position = p0 + s[:, None] * np.array([0.0, 0.104, -0.1])
    return position, turn(s).as_quat(), np.arange(n) * 0.01


def _first_lost(tr):
    bad = np.flatnonzero((tr.position_error > TOL_P) | (tr.orientation_error > TOL_R))
    return int(bad[0]) if len(bad) else None


def _plain(robot, start, position, orientation, time, settings=None):
    tr = track(DifferentialIK(robot, settings=settings), start, position, orientation, time)
    return tr, _first_lost(tr)


def _assert_executes(robot, joints, position, orientation, time, acceleration=None):
    """The invariant of every found path, checked here with Pinocchio alone: every pose
    within 1 mm / 1°, every joint within its limits, every step within the speed limits
    (and the accelerations within theirs)."""
    assert joints.shape == (len(time), robot.nv) and np.isfinite(joints).all()
    model, data = robot.model, robot.model.createData()
    fid = model.getFrameId(robot.tool_frame)
    base = robot.to_world(pin.SE3.Identity())
    q = np.zeros(robot.nq)
    for k, angles in enumerate(joints):
        robot.q_into(angles, q)
        pin.framesForwardKinematics(model, data, q)
        target = base * pin.XYZQUATToSE3(np.r_[position[k], orientation[k]])
        pose = data.oMf[fid]
        assert np.linalg.norm(target.translation - pose.translation) <= TOL_P, k
        assert np.linalg.norm(pin.log3(target.rotation @ pose.rotation.T)) <= TOL_R, k
    limited = ~robot.continuous
    assert (joints[:, limited] >= robot.lower[limited]).all()
    assert (joints[:, limited] <= robot.upper[limited]).all()
    velocity = np.diff(joints, axis=0) / np.diff(time)[:, None]
    assert (np.abs(velocity) <= robot.velocity * (1 + 1e-6)).all()
    if acceleration is not None:
        acc = np.diff(velocity, axis=0) / np.diff(time[1:])[:, None]
        assert (np.abs(acc) <= acceleration * (1 + 1e-6)).all()


def test_a_turn_the_tracker_loses_at_the_wrist_singularity_is_found(xarm):
    position, orientation, time = _turn_over_the_wrist(xarm)
    tr, lost = _plain(xarm, xarm.home, position, orientation, time)
    assert lost is not None  # the tracker falls behind where joint6 nears 0...
    assert abs(tr.joints[lost, 5]) < math.radians(3.0) and tr.joints[0, 5] > 1.0
    assert tr.joints[:, 5].min() < 0.0  # ...and its path crosses it
    found = search_path(xarm, position, orientation, time, xarm.home, True, tr, lost,
                        acceleration=ACC)
    assert isinstance(found, PathSearch) and found.found
    assert found.broke_at is None and found.cause == ""
    assert "beam" in found.method  # the undamped re-track alone does not get through
    np.testing.assert_array_equal(found.joints[0], xarm.home)  # the fixed start is kept
    _assert_executes(xarm, found.joints, position, orientation, time, ACC)
    assert found.seconds > 0 and found.tries[-1].reached == len(time)


def test_the_beam_is_what_finds_it(xarm):
    position, orientation, time = _turn_over_the_wrist(xarm)
    tr, lost = _plain(xarm, xarm.home, position, orientation, time)
    retrack = search_path(xarm, position, orientation, time, xarm.home, True, tr, lost,
                          acceleration=ACC, strategies=("retrack",))
    assert not retrack.found and retrack.joints is None
    assert lost <= retrack.broke_at < len(time)
    assert "limit of joint" in retrack.cause
    beam = search_path(xarm, position, orientation, time, xarm.home, True, tr, lost,
                       acceleration=ACC, strategies=("beam",))
    assert beam.found and beam.method == "beam"
    _assert_executes(xarm, beam.joints, position, orientation, time, ACC)


def test_a_free_start_is_also_found_by_restarting_from_other_ik_solutions(xarm):
    position, orientation, time = _turn_over_the_wrist(xarm)
    tr, lost = _plain(xarm, xarm.home, position, orientation, time)
    found = search_path(xarm, position, orientation, time, xarm.home, False, tr, lost,
                        acceleration=ACC, strategies=("restart",))
    assert found.found and found.method == "restart"
    _assert_executes(xarm, found.joints, position, orientation, time, ACC)


def test_a_lag_from_the_damping_alone_is_found_by_retracking(xarm):
    # a joint path through the wrist singularity (joint6 from 10° to -10°, joints 5 and 7
    # turning against each other): with JParse acting from σ_min/σ_max 0.05 (the default
    # until 2026-12; the path stays below it throughout) the damped tracker lags, the
    # undamped step does not
    s = 0.5 - 0.5 * np.cos(np.linspace(0.0, math.pi, 80))[:, None]  # starts and ends at rest
    path = np.radians([0, 0, 0, 40, 0, 10, 0] + s * [0, 0, 0, 0, -60, -20, 60])
    demo = demo_from_joints(xarm, path)
    damped = IKSettings(gamma=0.05)
    tr, lost = _plain(xarm, path[0], demo.position, demo.orientation, demo.time, damped)
    assert lost is not None
    found = search_path(xarm, demo.position, demo.orientation, demo.time, path[0], True, tr,
                        lost, settings=damped)
    assert found.found and found.method == "retrack"
    _assert_executes(xarm, found.joints, demo.position, demo.orientation, demo.time)


def _elbow_speeding_up(robot, ratio, n=120, at=60):
    """joint4 at half its speed limit for ``at`` rows, then at ``ratio`` times it. The
    elbow alone sets the shoulder–wrist distance but for the 76 mm offset of the xArm7's
    wrist, which joints 5 and 6 cannot swing fast enough to make up twice the speed."""
    path = np.tile(robot.home, (n, 1))
    speed = np.where(np.arange(n) < at, 0.5, ratio) * robot.velocity[3] * 0.01
    path[:, 3] -= np.r_[0.0, np.cumsum(speed[1:])]
    return demo_from_joints(robot, path), path


def test_a_path_needing_joint4_beyond_its_speed_limit_is_not_found(xarm):
    demo, path = _elbow_speeding_up(xarm, 2.0)
    tr, lost = _plain(xarm, path[0], demo.position, demo.orientation, demo.time)
    result = search_path(xarm, demo.position, demo.orientation, demo.time, path[0], True,
                         tr, lost)
    assert not result.found and result.joints is None and result.method == ""
    assert 60 <= result.broke_at <= 63  # where the speed doubles
    assert result.joint == "joint4"
    assert result.cause == "velocity limit of joint4 (3.14 rad/s)"
    assert all(t.reached <= result.broke_at for t in result.tries)
    assert {t.method for t in result.tries} >= {"retrack", "beam"}


def test_a_jump_in_speed_beyond_the_acceleration_limit_names_it(xarm):
    # 0.5 → 2 × 3.14 rad/s in one 10 ms step is 470 rad/s²: the acceleration breaks first
    demo, path = _elbow_speeding_up(xarm, 2.0)
    tr, lost = _plain(xarm, path[0], demo.position, demo.orientation, demo.time)
    result = search_path(xarm, demo.position, demo.orientation, demo.time, path[0], True,
                         tr, lost, acceleration=ACC)
    assert not result.found and 58 <= result.broke_at <= 63
    assert result.cause == "acceleration limit of joint4 (20 rad/s²)"


def test_verify_path_names_the_first_violation(xarm):
    path = np.radians(np.linspace([0, 10, 0, 70, 0, 60, 0], [20, 10, 0, 70, 0, 60, 0], 50))
    demo = demo_from_joints(xarm, path)
    args = (demo.position, demo.orientation, demo.time)
    assert verify_path(xarm, path, *args, margin=MARGIN, acceleration=ACC) is None
    off = path.copy()
    off[30, 1] += 0.01  # 4 mm off the pose, and a speed spike
    v = verify_path(xarm, off, *args)
    assert (v.row, v.kind) == (30, "pose") and v.cause.startswith("pose error")
    fast = path.copy()
    fast[20:, 0] += 0.05  # joint1 jumps 0.05 rad in 10 ms: the poses follow, the speed not
    fast_demo = demo_from_joints(xarm, fast)
    v = verify_path(xarm, fast, fast_demo.position, fast_demo.orientation, demo.time)
    assert (v.row, v.kind, v.joint) == (20, "velocity", "joint1")
    outside = np.tile(np.radians([0, 10, 0, -5.5, 0, 60, 0]), (5, 1))  # joint4 ≥ -6°
    outside[0, 3] = np.radians(-4.0)
    d = demo_from_joints(xarm, outside)
    v = verify_path(xarm, outside, d.position, d.orientation, d.time, margin=MARGIN)
    assert (v.row, v.kind, v.joint) == (1, "position", "joint4")
    v = verify_path(xarm, path, *args, start=path[0] + 1e-3)
    assert v.kind == "start"


def test_bad_arguments_raise_bad_input(xarm):
    demo, path = _elbow_speeding_up(xarm, 2.0, n=10, at=5)
    tr, _ = _plain(xarm, path[0], demo.position, demo.orientation, demo.time)
    args = (demo.position, demo.orientation, demo.time, path[0], True, tr)
    with pytest.raises(BadInput, match="failure_row 10 outside"):
        search_path(xarm, *args, 10)
    with pytest.raises(BadInput, match="increasing"):
        search_path(xarm, demo.position, demo.orientation, demo.time[::-1], path[0], True,
                    tr, 3)
    with pytest.raises(BadInput, match=r"position \(N, 3\)"):
        search_path(xarm, demo.position[:, :2], demo.orientation, demo.time, path[0], True,
                    tr, 3)
    with pytest.raises(IfreconError, match="acceleration"):
        search_path(xarm, *args, 3, acceleration=np.zeros(7))


def test_a_path_of_continuous_joints_on_the_jaco_is_found_and_executes(jaco):
    # the Gen2 Jaco's joints 1, 3, 5, 7 are continuous (Pinocchio's cos/sin pairs, nq = 11):
    # the search's steps and its verification work on the angles, unwrapped; a slow path the
    # tracker follows, searched from row 500 on as if it had been lost there
    s = 0.5 - 0.5 * np.cos(np.linspace(0.0, math.pi, 1000))[:, None]
    path = jaco.home + s * np.array([2.5, 0.3, -2.5, 0.3, 2.5, -0.3, 3.5])
    assert jaco.nq > jaco.nv and (np.abs(path[:, jaco.continuous]) > math.pi).any()
    demo = demo_from_joints(jaco, path)
    tr, lost = _plain(jaco, path[0], demo.position, demo.orientation, demo.time)
    assert lost is None
    found = search_path(jaco, demo.position, demo.orientation, demo.time, path[0], True, tr,
                        500, acceleration=jaco.acceleration)
    assert found.found
    _assert_executes(jaco, found.joints, demo.position, demo.orientation, demo.time,
                     jaco.acceleration)


def test_a_search_stops_at_its_budget_and_says_so(xarm):
    from ifrecon.feasibility.check import Tolerances, check_feasibility
    from ifrecon.feasibility.path_search import search_path
    from tests.kinematics_helpers import demo_from_joints

    path = np.tile(xarm.home, (200, 1))
    path[:, 3] = np.radians(np.linspace(60, -20, 200))  # joint4 crosses its -6° limit
    demo = demo_from_joints(xarm, path)
    report = check_feasibility(demo, xarm, search_paths=False, self_collision=False)
    tr = report  # the tracker's record: joints and errors up to the failure
    from ifrecon.ik.path_tracking import Tracking

    tracking = Tracking(tr.joints, tr.position_error, tr.orientation_error, tr.singularity,
                        tr.manipulability, tr.time, tr.velocity, [])
    out = search_path(xarm, demo.position, demo.orientation, demo.time, path[0], True,
                      tracking, report.first_failure, tolerances=Tolerances(), budget=0.0)
    assert not out.found and out.tries == ()
    assert "the search stopped at its 0.0 s budget" in out.cause

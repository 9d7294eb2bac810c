"""Pointwise IK from many seeds: the evidence behind "out of reach" (feasibility/reach.py)."""

import math

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from ifrecon.feasibility.check import Tolerances, judge
from ifrecon.feasibility.reach import SEEDS, reach, seed_angles
from ifrecon.ik.path_tracking import Tracking


def test_seeds_lie_within_the_limits_and_repeat(xarm, jaco):
    for robot in (xarm, jaco):
        a = seed_angles(robot, 200, seed=3)
        limited = ~robot.continuous
        assert (a[:, limited] >= robot.lower[limited]).all()
        assert (a[:, limited] <= robot.upper[limited]).all()
        assert (np.abs(a[:, ~limited]) <= math.pi).all()
        np.testing.assert_array_equal(a, seed_angles(robot, 200, seed=3))


def test_a_pose_beyond_the_arms_span_is_out_of_reach_with_the_closest_distance(xarm):
    p, q = xarm.fk(xarm.home)
    found = reach(xarm, p + np.array([2.0, 0.0, 0.0]), q)
    assert not found.reachable and found.seeds == SEEDS
    assert 1.0 < found.position_error < 2.0  # the arm's span is under a metre
    assert "no closer than" in found.evidence()


def test_a_pose_of_a_configuration_within_the_limits_is_reached(jaco):
    angles = seed_angles(jaco, 1, seed=11)[0]
    p, q = jaco.fk(angles)
    found = reach(jaco, p, q, start=jaco.home)
    assert found.reachable and found.position_error <= 1e-3
    assert found.orientation_error <= math.radians(1.0)


def test_solutions_the_caller_refuses_do_not_count_and_the_next_seed_is_tried(jaco):
    angles = seed_angles(jaco, 1, seed=11)[0]
    p, q = jaco.fk(angles)
    seen = []

    def refuse_two(a):
        seen.append(np.array(a))
        return len(seen) > 2
    found = reach(jaco, p, q, start=angles, accept=refuse_two)
    assert found.reachable and found.refused == 2 and found.seeds >= 3
    pos, _ = jaco.fk(found.angles)
    assert np.linalg.norm(pos - p) <= 1e-3
    assert not any(np.array_equal(found.angles, a) for a in seen[:2])
    none = reach(jaco, p, q, start=angles, seeds=5, accept=lambda a: False)
    assert not none.reachable and none.refused >= 1 and none.seeds == 5


def test_reached_from_the_start_says_so(xarm):
    p, q = xarm.fk(xarm.home + 0.05)
    found = reach(xarm, p, q, start=xarm.home + 0.049)
    assert found.from_start and found.seeds == 1
    assert "configuration the tracker had" in found.evidence()


def _record(robot, joints, bad_row, error):
    n = len(joints)
    pos = np.zeros(n)
    pos[bad_row:] = error
    return Tracking(joints, pos, np.zeros(n), np.full(n, 0.1), np.ones(n),
                    np.arange(n) * 0.01, np.asarray(robot.velocity), [])


def test_judge_never_calls_a_reachable_pose_unreachable(xarm):
    # a tracker 5 mm behind at row 3, far from every limit and speed, on a pose that IK
    # reaches from where the tracker was: a lag, not "out of reach"
    joints = np.tile(xarm.home, (6, 1))
    positions, quats = [], []
    for a in joints:
        p, q = xarm.fk(a + 0.02)
        positions.append(p)
        quats.append(q)
    poses = (np.array(positions), np.array(quats))
    tol = Tolerances()
    failure = judge(_record(xarm, joints, 3, 5e-3), xarm, tol, math.radians(1.0), poses=poses)
    assert failure is not None and failure.row == 3
    assert failure.kind in ("lag", "reconfiguration")
    assert "unreachable" not in failure.reason
    far = (poses[0] + np.array([2.0, 0.0, 0.0]), poses[1])
    failure = judge(_record(xarm, joints, 3, 2.0), xarm, tol, math.radians(1.0), poses=far)
    assert failure.kind == "unreachable" and "no closer than" in failure.reason
    assert failure.measure > 1.0

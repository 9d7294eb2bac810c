"""The robot-aware merger: candidate merges accepted, split or rejected by what the arm does."""

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from ifrecon.exceptions import BadParameter
from ifrecon.feasibility.check import check_feasibility
from ifrecon.lift.kinematic_merger import KinematicMerger
from ifrecon.lift.segment import segment_by_mode
from ifrecon.robot.scene import ClearanceModel, Obstacle, Scene
from tests.lift.scripts import TILT_THEN_LOWER, from_home

SMALL = [{"vx": 0.03}, {"vy": 0.03}, {"vz": 0.02}]  # well inside the xArm7's reach


def _tracked_segments(robot, moves):
    """Segments of the script, each with the joints the arm tracked the raw demo with."""
    d = from_home(robot, moves)
    report = check_feasibility(d, robot)
    assert report.feasible
    return segment_by_mode(d.with_(joints=report.joints, robot=robot.name)).segments


@pytest.fixture(scope="module")
def small(xarm):
    return _tracked_segments(xarm, SMALL)


@pytest.fixture(scope="module")
def tilt(xarm):
    return _tracked_segments(xarm, TILT_THEN_LOWER)


def test_an_executable_merge_is_accepted_with_its_joints(xarm, small):
    s1, s2, _ = small
    merger = KinematicMerger(xarm)
    outcome = merger(s1, s2)
    assert outcome.decision == "accepted" and outcome.reason == ""
    (merged,) = outcome.segments
    assert merged.modes == (1, 2) and merged.joints.shape == (merged.steps + 1, 7)
    np.testing.assert_array_equal(merged.joints[0], s1.joints[0])
    assert merger.tracked_steps == merged.steps + 1


def test_a_merge_starts_from_the_joints_where_the_segment_before_ends(xarm, small):
    s1, s2, s3 = small
    (merged,) = KinematicMerger(xarm)(s2, s3, before=s1).segments
    np.testing.assert_array_equal(merged.joints[0], s1.joints[-1])


def test_a_merge_the_tracker_loses_is_accepted_on_the_path_the_search_finds(xarm, tilt):
    left, right = tilt
    merger = KinematicMerger(xarm)
    outcome = merger(left, right)
    assert outcome.decision == "accepted" and merger.searches >= 1
    (merged,) = outcome.segments
    # the joints are the search's: within the limits, and they reproduce the merged poses
    assert (xarm.margins(merged.joints) >= 0).all()
    np.testing.assert_allclose(xarm.fk(merged.joints[-1])[0], merged.p[-1], atol=1e-3)


def test_a_merge_beyond_a_joint_limit_is_split_keeping_the_exact_end_pose(xarm, tilt):
    left, right = tilt
    outcome = KinematicMerger(xarm, search=False)(left, right)
    assert outcome.decision == "split"
    # the merger's tracker holds joint6 at its limit; the pose itself is reachable, so the
    # reason names the tracker's fact, not a joint limit of the arm (no path search here yet)
    assert outcome.reason.startswith("needs reconfiguration: the tracker held joint6 at its "
                                     "lower limit")
    assert outcome.detail["joint"] == "joint6"
    assert outcome.detail["kind"] == "reconfiguration"
    first, rest = outcome.segments
    assert first.modes == (5, 3)  # all of the tilt composed with the first part of lowering
    np.testing.assert_array_equal(rest.p[-1], right.p[-1])
    np.testing.assert_array_equal(first.p[-1], rest.p[0])
    assert first.joints is not None and rest.joints is not None


def test_without_splits_a_merge_beyond_a_limit_is_rejected_unchanged(xarm, tilt):
    left, right = tilt
    outcome = KinematicMerger(xarm, split=False, search=False)(left, right)
    assert outcome.decision == "rejected" and "joint6" in outcome.reason
    assert outcome.segments[0] is left and outcome.segments[1] is right


def test_a_pair_where_the_raw_demo_already_fails_is_rejected_without_tracking(xarm, small):
    s1, s2, _ = small
    merger = KinematicMerger(xarm, raw_failure=(int(s2.rows[-1]), "joint4 at its limit"))
    outcome = merger(s1, s2)
    assert outcome.decision == "rejected" and "joint4 at its limit" in outcome.reason
    assert outcome.detail == {"kind": "raw", "row": int(s2.rows[-1])}
    assert merger.tracked_steps == 0


def test_a_raw_failure_after_the_pair_does_not_stop_its_merge(xarm, small):
    s1, s2, s3 = small
    merger = KinematicMerger(xarm, raw_failure=(int(s3.rows[-1]), "late"))
    assert merger(s1, s2).decision == "accepted"


def test_executing_a_path_closer_than_delta_to_the_scene_fails_on_environment(xarm, small):
    s1 = small[0]
    p = s1.p[0]  # a box whose top is 3 cm below the tool capsule at the segment's start
    top = p[2] - 0.03  # the tool capsule ends at the TCP
    box = Obstacle("block", "box", (0.3, 0.3, 0.1), (p[0], p[1], top - 0.05))
    merger = KinematicMerger(xarm, clearance=ClearanceModel(xarm, Scene((box,))), delta=0.05)
    seg, failure = merger.execute(s1, s1.joints[0])
    assert failure is not None and failure.kind == "environment" and failure.row == 0
    assert "'block'" in failure.reason and seg.joints.shape == (s1.steps + 1, 7)


def test_executing_a_feasible_path_reports_no_failure(xarm, small):
    s1 = small[0]
    seg, failure = KinematicMerger(xarm).execute(s1, s1.joints[0])
    assert failure is None and seg.joints.shape == (s1.steps + 1, 7)
    for k in (0, s1.steps // 2, s1.steps):  # the joints reproduce the path's poses
        np.testing.assert_allclose(xarm.fk(seg.joints[k])[0], s1.p[k], atol=1e-5)


def test_segments_without_joints_have_no_start_to_track_from(xarm):
    s1, s2 = segment_by_mode(from_home(xarm, SMALL[:2])).segments
    with pytest.raises(BadParameter, match="the first segment has none"):
        KinematicMerger(xarm)(s1, s2)


def test_the_merger_needs_a_robot_object():
    with pytest.raises(BadParameter, match="a Robot"):
        KinematicMerger("xarm7")


def test_the_merger_refuses_a_negative_delta(xarm):
    with pytest.raises(BadParameter, match="delta"):
        KinematicMerger(xarm, delta=-0.01)

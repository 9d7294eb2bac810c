"""Assembling the lifted demonstration from its segments, in time order."""

import numpy as np

from ifrecon.core.demonstration import LIFTED_MODE
from ifrecon.lift.assemble import assemble
from ifrecon.lift.compose import merge_segments
from ifrecon.lift.segment import segment_by_mode
from tests.helpers import runs

THREE = [(1, 150, {"vx": 1e-3}), (2, 100, {"vy": 1e-3}), (3, 120, {"vz": 1e-3})]


def _assert_same_demo(a, b):
    for field in ("time", "position", "orientation", "gripper", "mode", "mask"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)


def test_a_lift_of_one_raw_segment_reproduces_the_raw_demo_bit_for_bit():
    raw = runs([(1, 200, {"vx": 1e-3, "vy": 5e-4})])
    (segment,) = segment_by_mode(raw).segments
    _assert_same_demo(assemble(raw, [segment]).demo, raw)


def test_the_unmerged_raw_segments_reproduce_the_raw_demo_bit_for_bit():
    raw = runs(THREE)
    segments = segment_by_mode(raw).segments
    assert len(segments) == 3
    _assert_same_demo(assemble(raw, segments).demo, raw)


def test_the_lifted_demo_keeps_the_raw_clearance_and_has_no_joints():
    raw = runs(THREE, clearance=np.linspace(0.5, 0.1, 371))
    lifted = assemble(raw, segment_by_mode(raw).segments).demo
    np.testing.assert_array_equal(lifted.clearance, raw.clearance)
    assert lifted.joints is None and lifted.interface == raw.interface


def test_starts_and_segment_of_say_where_each_segment_lies():
    raw = runs(THREE)
    out = assemble(raw, segment_by_mode(raw).segments)
    assert out.starts == [1, 151, 251]
    assert out.segment_of[0] == 0  # the start pose belongs to the first segment
    assert np.bincount(out.segment_of).tolist() == [151, 100, 120]


def test_after_a_merge_time_never_runs_backwards_and_the_demo_is_shorter():
    raw = runs(THREE)
    s1, s2, s3 = segment_by_mode(raw).segments
    merged = merge_segments(s1, s2)
    lifted, segment_of, starts, _ = assemble(raw, [merged, s3])
    assert len(lifted) == 1 + merged.steps + s3.steps == 1 + 150 + 120 < len(raw)
    assert (np.diff(lifted.time) > 0).all()
    assert lifted.duration < raw.duration
    # the segment after the merge keeps its own sampling intervals, shifted to follow on
    k = starts[1]
    np.testing.assert_allclose(np.diff(lifted.time[k - 1:]), np.diff(s3.t), atol=1e-12)
    np.testing.assert_array_equal(lifted.position[-1], raw.position[-1])
    assert segment_of[-1] == 1


def test_a_merged_segments_mode_is_lifted_and_its_mask_the_union():
    raw = runs(THREE)
    s1, s2, s3 = segment_by_mode(raw).segments
    lifted, _, starts, _ = assemble(raw, [merge_segments(s1, s2), s3])
    merged_rows = slice(starts[0], starts[1])
    assert (lifted.mode[merged_rows] == LIFTED_MODE).all() and (lifted.mode[starts[1]:] == 3).all()
    assert lifted.mask[merged_rows, :2].all() and not lifted.mask[merged_rows, 2:].any()


def test_each_shifted_clock_starts_from_the_previous_segments_last_time_bit_for_bit():
    raw = runs([*THREE, (4, 90, {"wx": 1e-3})])
    s1, s2, s3, s4 = segment_by_mode(raw).segments
    lifted, _, starts, _ = assemble(raw, [merge_segments(s1, s2), s3, s4])
    for seg, k in ((s3, starts[1]), (s4, starts[2])):
        expected = lifted.time[k - 1] + (seg.t[1:] - seg.t[0])
        assert lifted.time[k:k + seg.steps].tobytes() == expected.tobytes()
    np.testing.assert_array_equal(lifted.time[:starts[1]], merge_segments(s1, s2).t)

import itertools
from dataclasses import replace

import numpy as np
import pytest

from ifrecon import ReconstructionParams, reconstruct, segment_by_mode
from ifrecon.core.interface import Interface
from ifrecon.lift.segment import cycling_samples, gather_segments, layout_by_mode
from tests.helpers import from_steps, runs


def test_single_transient_modes_are_cycling_samples():
    modes = [1] * 10 + [2, 3] + [4] * 10
    d = from_steps(modes, np.zeros((21, 6)))
    assert np.flatnonzero(cycling_samples(d)).tolist() == [10, 11]


def test_direct_selection_interfaces_keep_every_sample():
    iface = Interface("direct", (("vx",), ("vy",), ("vz",), ("g",)), cycles=False)
    modes = [1] * 10 + [2, 3] + [4] * 10
    d = from_steps(modes, np.zeros((21, 6)), iface)
    assert not cycling_samples(d).any()


def test_a_gripper_change_is_never_cycling():
    modes = [1] * 5 + [7] + [2] * 5
    g = [0.0] * 5 + [1.0] * 6
    d = from_steps(modes, np.zeros((10, 6)), gripper=g)
    assert not cycling_samples(d).any()


def test_segments_split_at_mode_switches_and_skip_cycling():
    d = runs([(1, 150, {"vx": 1e-3}), (2, 1, {}), (3, 150, {"vz": 1e-3})])
    seg = segment_by_mode(d)
    assert [s.modes for s in seg.segments] == [(1,), (3,)]
    assert seg.cycling.tolist() == [151]
    assert seg.segments[0].ranges == [(0, 151)]
    assert seg.segments[1].ranges == [(152, 302)]
    # the second segment's path starts at the first one's last pose
    np.testing.assert_array_equal(seg.segments[1].p[0], seg.segments[0].p[-1])


def test_motionless_short_segments_are_dropped_and_their_neighbours_join():
    d = runs([(1, 150, {"vx": 1e-3}), (2, 5, {}), (1, 150, {"vx": 1e-3})])
    seg = segment_by_mode(d)
    assert seg.dropped == [(151, 156)]
    assert len(seg.segments) == 1 and seg.segments[0].modes == (1,)
    assert seg.segments[0].ranges == [(0, 151), (156, 306)]


def test_moving_short_segments_are_kept_and_flagged():
    d = runs([(1, 150, {"vx": 1e-3}), (2, 20, {"vy": 1e-3}), (3, 150, {"vz": 1e-3})])
    seg = segment_by_mode(d)
    assert [s.short for s in seg.segments] == [False, True, False]


def test_epsilon_in_seconds_uses_the_sampling_interval():
    d = runs([(1, 150, {"vx": 1e-3}), (2, 60, {"vy": 1e-3}), (3, 150, {"vz": 1e-3})])
    assert segment_by_mode(d, ReconstructionParams(epsilon_s=0.5)).epsilon == 50
    seg = segment_by_mode(d, ReconstructionParams(epsilon_s=0.5))
    assert [s.short for s in seg.segments] == [False, False, False]
    seg = segment_by_mode(d, ReconstructionParams(epsilon=61))
    assert [s.short for s in seg.segments] == [False, True, False]


def test_the_last_segment_is_kept_even_if_short_and_still():
    d = runs([(1, 150, {"vx": 1e-3}), (2, 5, {})])
    seg = segment_by_mode(d)
    assert len(seg.segments) == 2 and seg.dropped == []


@pytest.mark.parametrize("bad", [{"epsilon": 0}, {"epsilon_s": -1.0}, {"active_linear": -1.0}])
def test_bad_parameters_are_rejected(bad):
    from ifrecon.exceptions import BadParameter

    with pytest.raises(BadParameter, match=next(iter(bad))):
        ReconstructionParams(**bad)


def test_ranges_known_when_segmenting_are_those_read_from_the_rows():
    # cycling samples and a dropped motionless run leave gaps in the rows
    d = runs([(1, 150, {"vx": 1e-3}), (2, 1, {}), (3, 150, {"vz": 1e-3}), (4, 5, {}),
              (3, 120, {"vz": 1e-3}), (5, 1, {}), (6, 130, {"wz": 1e-3})])
    seg = segment_by_mode(d)
    assert seg.dropped and len(seg.cycling)
    for s in seg.segments:
        assert s.ranges == replace(s).ranges  # a copy reads them from its rows
    assert seg.segments[1].ranges == [(152, 302), (307, 427)]


def test_a_run_of_lifted_samples_moves_the_union_of_their_masks():
    d = runs([(1, 150, {"vx": 1e-3}), (2, 150, {"vy": 1e-3}), (3, 150, {"vz": 1e-3})])
    lifted = reconstruct(d, epsilon=50).demo
    for s in segment_by_mode(lifted).segments:
        rows = np.concatenate([np.arange(a, b) for a, b in s.ranges])
        np.testing.assert_array_equal(s.dims, lifted.mask[rows].any(axis=0))
    assert segment_by_mode(lifted).segments[0].dimension_names == ("vx", "vy", "vz")


GAPS = [(1, 150, {"vx": 1e-3}), (2, 1, {}), (3, 150, {"vz": 1e-3}), (4, 5, {}),
        (3, 120, {"vz": 1e-3}), (5, 1, {}), (6, 130, {"wz": 1e-3}), (1, 90, {"vx": 1e-3})]
"""Runs whose paths skip samples (cycling, a dropped run) and runs whose paths do not."""


def _gaps_demo():
    d = runs(GAPS)
    return d.with_(clearance=np.linspace(0.5, 0.1, len(d)),
                   joints=np.random.default_rng(1).uniform(-1, 1, (len(d), 7)))


def test_each_segment_path_is_the_demonstration_at_its_path_rows():
    d = _gaps_demo()
    for s in segment_by_mode(d).segments:
        for name, field in (("t", "time"), ("p", "position"), ("q", "orientation"),
                            ("g", "gripper"), ("c", "clearance"), ("joints", "joints")):
            np.testing.assert_array_equal(getattr(s, name), getattr(d, field)[s.path_rows])


def test_separate_segments_have_the_same_arrays_and_share_none():
    d = _gaps_demo()
    layout = layout_by_mode(d)
    shared = gather_segments(d, layout)
    apart = gather_segments(d, layout, separate=True)
    names = ("t", "p", "q", "g", "c", "joints")
    for a, b in zip(shared, apart, strict=True):
        for name in names:
            x, y = getattr(a, name), getattr(b, name)
            assert x.dtype == y.dtype and np.array_equal(x, y)
        assert a.ranges == b.ranges and a.describe() == b.describe()
    for a, b in itertools.combinations(apart, 2):
        assert not any(np.shares_memory(getattr(a, n), getattr(b, n)) for n in names[:5])


def test_a_separate_segment_over_consecutive_samples_is_a_view_of_the_demonstration():
    d = _gaps_demo()
    segments = gather_segments(d, layout_by_mode(d), separate=True)
    runs_of = [bool(np.all(np.diff(s.path_rows) == 1)) for s in segments]
    assert any(runs_of) and not all(runs_of)  # both kinds occur in GAPS
    for s, run in zip(segments, runs_of):
        assert np.shares_memory(s.p, d.position) == run


def test_a_separate_segment_whose_path_skips_holds_no_samples_and_takes_them_when_read():
    d = _gaps_demo()
    layout = layout_by_mode(d)
    skipping = [s for s in gather_segments(d, layout, separate=True)
                if not np.all(np.diff(s.path_rows) == 1)]
    assert skipping
    for s in skipping:
        assert not {"t", "p", "q", "g", "c"} & set(vars(s))  # nothing held
        first, again = s.p, s.p
        assert first is not again and not first.flags.writeable
        np.testing.assert_array_equal(first, d.position[s.path_rows])
        assert s.steps == len(s.path_rows) - 1 == len(s.t) - 1
        with pytest.raises(AttributeError, match="no attribute 'nothing'"):
            _ = s.nothing


def test_separate_segments_own_their_indices_and_the_shared_ones_are_the_layouts_views():
    d = _gaps_demo()
    layout = layout_by_mode(d)
    for s in gather_segments(d, layout, separate=True):
        assert not np.shares_memory(s.rows, layout.rows)
        assert not np.shares_memory(s.path_rows, layout.path_index)
        assert not (s.rows.flags.writeable or s.path_rows.flags.writeable)
    assert all(np.shares_memory(s.rows, layout.rows) for s in gather_segments(d, layout))


def test_given_joints_go_to_their_segments():
    d = _gaps_demo()
    layout = layout_by_mode(d)
    angles = [np.full((b - a, 2), float(i)) for i, (a, b) in
              enumerate(zip(layout.path_start, layout.path_stop))]
    segments = gather_segments(d, layout, joints=angles, separate=True)
    assert [s.joints is j for s, j in zip(segments, angles)] == [True] * len(segments)


def test_the_layout_is_what_segment_by_mode_gathers():
    d = _gaps_demo()
    layout, seg = layout_by_mode(d), segment_by_mode(d)
    assert len(layout) == len(seg.segments)
    assert layout.cycling.tolist() == seg.cycling.tolist() and layout.dropped == seg.dropped
    np.testing.assert_array_equal(layout.path_index,
                                  np.concatenate([s.path_rows for s in seg.segments]))

import itertools
from dataclasses import replace

import numpy as np
import pytest

from ifrecon import reconstruct
from ifrecon.core import quaternion as quat
from ifrecon.lift import compose
from ifrecon.lift.compose import merge_many, merge_segments, time_warp, warp_grid
from ifrecon.lift.segment import segment_by_mode
from tests.helpers import runs


def test_warp_grid_maps_the_ends_exactly():
    i0, f = warp_grid(7, 10)
    assert i0[0] == 0 and f[0] == 0.0
    assert i0[-1] == 6 and f[-1] == 1.0


def test_time_warp_resamples_linearly_and_keeps_the_ends():
    d = runs([(1, 150, {"vx": 1e-3}), (2, 150, {"vy": 1e-3})])
    s = segment_by_mode(d).segments[1]
    p, q, _g, _c = time_warp(s, 300)
    assert len(p) == 301
    np.testing.assert_array_equal(p[0], s.p[0])
    np.testing.assert_array_equal(p[-1], s.p[-1])
    np.testing.assert_allclose(np.diff(p[:, 1]), 0.5e-3, atol=1e-15)
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0)


def test_two_equal_one_d_segments_merge_into_the_exact_diagonal():
    d = runs([(1, 100, {"vx": 1e-3}), (2, 100, {"vy": 1e-3})])
    rec = reconstruct(d)
    lifted = rec.demo
    # both segments make 100 steps; merged: the start pose + 100 samples moving x and y at once
    assert len(lifted) == 101
    dp = np.diff(lifted.position, axis=0)
    np.testing.assert_allclose(dp[:, 0], 1e-3, atol=1e-12)
    np.testing.assert_allclose(dp[:, 1], 1e-3, atol=1e-12)
    np.testing.assert_allclose(lifted.position[-1], d.position[-1], atol=1e-12)
    assert lifted.duration == pytest.approx(1.0)


def test_merged_segment_takes_the_longer_duration():
    d = runs([(1, 100, {"vx": 1e-3}), (2, 300, {"vy": 1e-3})])
    s1, s2 = segment_by_mode(d).segments
    m = merge_segments(s1, s2)
    assert m.steps == 300
    assert m.t[-1] - m.t[0] == pytest.approx(s2.t[-1] - s2.t[0])


@pytest.mark.parametrize("frame", ["base", "tool"])
def test_rotations_compose_in_demonstrated_order_and_end_exactly(frame):
    from ifrecon.core.interface import Interface

    iface = Interface(f"sp-{frame}", (("vx",), ("vy",), ("vz",), ("wx",), ("wy",), ("wz",),
                                      ("g",)), frame=frame)
    d = runs([(4, 150, {"wx": 4e-3}), (5, 150, {"wy": 4e-3})], interface=iface)
    s1, s2 = segment_by_mode(d).segments
    m = merge_segments(s1, s2, frame)
    assert quat.angle_between(m.q[0], d.orientation[0]) < 1e-12
    assert quat.angle_between(m.q[-1], d.orientation[-1]) < 1e-12
    # both axes turn at once: halfway, each has done half of its rotation
    mid = quat.log(quat.multiply(m.q[75], quat.conjugate(d.orientation[0])))
    if frame == "tool":
        mid = quat.log(quat.multiply(quat.conjugate(d.orientation[0]), m.q[75]))
    assert abs(mid[0]) > 0.1 and abs(mid[1]) > 0.1


def test_reconcile_takes_the_minimum_clearance():
    n = 301
    clearance = np.r_[np.full(151, 0.5), np.linspace(0.5, 0.2, 150)]
    d = runs([(1, 150, {"vx": 1e-3}), (2, 150, {"vy": 1e-3})], clearance=clearance[:n])
    rec = reconstruct(d)
    assert rec.demo.clearance is not None
    assert rec.demo.clearance.min() == pytest.approx(0.2)
    assert rec.demo.clearance[2] < 0.5  # the second segment's closer approach now starts at once


def _varied_pairs(frame="base", clearance=False):
    """Consecutive segment pairs of unequal lengths (each merge warps one side)."""
    from ifrecon.core.interface import Interface

    iface = Interface(f"sp-{frame}", (("vx",), ("vy",), ("vz",), ("wx",), ("wy",), ("wz",),
                                      ("g",)), frame=frame)
    spec = [(1, 150, {"vx": 1e-3}), (4, 90, {"wx": 4e-3}), (2, 230, {"vy": 1e-3}),
            (5, 120, {"wy": 3e-3}), (6, 170, {"wz": -2e-3}), (3, 100, {"vz": -1e-3})]
    n = 1 + sum(k for _, k, _ in spec)
    c = np.linspace(0.3, 0.1, n) if clearance else None
    segments = segment_by_mode(runs(spec, interface=iface, clearance=c)).segments
    return list(itertools.pairwise(segments))


def _assert_same_segment(a, b):
    for field in ("rows", "dims", "t", "p", "q", "g", "c", "joints"):
        x, y = getattr(a, field), getattr(b, field)
        assert (x is None) == (y is None), field
        if x is not None:
            assert x.dtype == y.dtype and x.shape == y.shape, field
            assert x.tobytes() == np.ascontiguousarray(y).tobytes(), field
    assert (a.modes, a.short, a.first, a.ranges, a.describe()) == \
        (b.modes, b.short, b.first, b.ranges, b.describe())
    assert all(p is q for p, q in zip(a.parts, b.parts, strict=True))


@pytest.mark.parametrize("frame", ["base", "tool"])
@pytest.mark.parametrize("clearance", [False, True])
def test_merge_many_is_merge_segments_of_each_pair_bit_for_bit(monkeypatch, frame, clearance):
    pairs = _varied_pairs(frame, clearance)
    expected = [merge_segments(a, b, frame) for a, b in pairs]
    for chunk in (1, 400, 10**6):  # a batch per pair, a few pairs per batch, one batch
        monkeypatch.setattr(compose, "CHUNK_ROWS", chunk)
        for want, got in zip(expected, merge_many(pairs, frame), strict=True):
            _assert_same_segment(want, got)


def test_merge_many_of_merged_segments_is_merge_segments_too():
    pairs = _varied_pairs()
    merged = merge_many(pairs[::2])
    again = list(itertools.pairwise(merged))
    for want, got in zip([merge_segments(a, b) for a, b in again], merge_many(again),
                         strict=True):
        _assert_same_segment(want, got)


def test_merge_many_reconciles_pairs_with_and_without_clearance():
    with_c = _varied_pairs(clearance=True)
    without = _varied_pairs()
    (a1, b1), (a2, b2) = with_c[0], without[1]
    pairs = [(a1, b1), (replace(a2, c=None), replace(b2, c=np.full(len(b2.t), 0.5))),
             (replace(a1, c=None), b1)]
    for want, got in zip([merge_segments(a, b) for a, b in pairs], merge_many(pairs),
                         strict=True):
        _assert_same_segment(want, got)
    assert merge_many(pairs)[1].c is not None and merge_many(pairs)[1].c.min() == 0.5


def test_a_segment_of_no_steps_merges_as_its_one_pose():
    (s1, s2), *_ = _varied_pairs()
    still = replace(s1, t=s1.t[-1:], p=s1.p[-1:], q=s1.q[-1:], g=s1.g[-1:])
    assert still.steps == 0
    (got,) = merge_many([(still, s2)])
    _assert_same_segment(merge_segments(still, s2), got)
    np.testing.assert_allclose(got.p, s2.p, rtol=0, atol=1e-15)  # the still pose adds nothing


def test_a_merged_segments_ranges_are_those_of_its_rows():
    (s1, s2), *_ = _varied_pairs()
    merged = merge_segments(s1, s2)
    assert merged.ranges == replace(merged).ranges  # a copy reads them from its rows
    assert merged.describe() == f"0-{s2.rows[-1]}[vx,wx]"

import numpy as np
import pytest

from ifrecon import reconstruct
from ifrecon.core import quaternion as quat
from ifrecon.lift.compose import merge_segments, time_warp, warp_grid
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

import numpy as np
import pytest

from ifrecon import bspline, butterworth, savitzky_golay, smooth
from ifrecon.compare.metrics import path_length
from ifrecon.exceptions import BadParameter
from tests.helpers import runs


@pytest.fixture(scope="module")
def noisy():
    d = runs([(4, 200, {"wx": 0.02}), (3, 200, {"vz": 1e-3}), (6, 200, {"wz": 0.02})])
    noise = np.random.default_rng(1).normal(scale=2e-4, size=d.position.shape)
    return d.with_(position=d.position + noise)


@pytest.mark.parametrize("f", [butterworth, savitzky_golay, bspline])
def test_baselines_keep_time_gripper_modes_and_unit_quaternions(noisy, f):
    s = f(noisy)
    np.testing.assert_array_equal(s.time, noisy.time)
    np.testing.assert_array_equal(s.mode, noisy.mode)
    np.testing.assert_array_equal(s.gripper, noisy.gripper)
    np.testing.assert_allclose(np.linalg.norm(s.orientation, axis=1), 1.0, atol=1e-12)
    assert path_length(s) < path_length(noisy)  # noise removed


@pytest.mark.parametrize("f", [butterworth, savitzky_golay, bspline])
def test_rotations_past_pi_stay_continuous(f):
    # 4 rad about x in one segment: a component-wise or shortest-arc filter would jump at π
    d = runs([(4, 400, {"wx": 0.01})])
    s = f(d)
    from ifrecon.core import quaternion as quat

    steps = quat.angle_between(s.orientation[1:], s.orientation[:-1])
    assert steps.max() < 0.05
    assert quat.angle_between(s.orientation[200], d.orientation[200]) < 0.01


def test_smooth_dispatches_and_rejects_unknown(noisy):
    assert smooth(noisy, "savgol").equals(savitzky_golay(noisy))
    with pytest.raises(BadParameter, match="butterworth"):
        smooth(noisy, "kalman")


def test_cutoff_above_nyquist_is_rejected(noisy):
    with pytest.raises(BadParameter, match="cutoff_hz"):
        butterworth(noisy, cutoff_hz=80.0)


def test_short_demo_window(noisy):
    d = runs([(1, 5, {"vx": 1e-3})])
    with pytest.raises(BadParameter, match="window"):
        savitzky_golay(d)
    assert len(butterworth(d)) == len(d)

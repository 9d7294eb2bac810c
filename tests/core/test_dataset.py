"""ifrecon.core.dataset: the state and action of each sample, exactly, and Dataset assembly.

The pairs of a simulated task and the gripper command are in tests/learn/test_dataset.py.
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ifrecon import Demonstration
from ifrecon.core.dataset import (
    Episode,
    actions_of,
    actions_toward,
    build,
    lookahead,
    states_of,
)
from ifrecon.exceptions import BadParameter
from tests.conftest import simple_demo

RX90 = Rotation.from_euler("x", 90, degrees=True)
RZ90 = Rotation.from_euler("z", 90, degrees=True)


def _demo(time, position, rotations, gripper):
    n = len(time)
    return Demonstration(time=np.asarray(time, dtype=float), position=np.asarray(position),
                         orientation=np.array([r.as_quat() for r in rotations]),
                         gripper=np.asarray(gripper, dtype=float), mode=np.ones(n, dtype=int),
                         interface="sip-puff")


@pytest.fixture
def two():
    """Two samples 0.5 s apart: moves by (1, 2, 3) m, turns 90° about the base z axis."""
    return _demo([2.0, 2.5], [[0, 0, 0], [1, 2, 3]], [RX90, RZ90 * RX90], [0.0, 1.0])


def test_states_of_a_two_sample_demo(two):
    np.testing.assert_allclose(states_of(two), [[0, 0, 0, 0, 0, 0, 0, 0],
                                                [1, 2, 3, 0, 0, np.pi / 2, 1, 1]], atol=1e-12)


def test_actions_of_a_two_sample_demo(two):
    np.testing.assert_allclose(actions_of(two), [[1, 2, 3, 0, 0, np.pi / 2, 1],
                                                 [0, 0, 0, 0, 0, 0, 1]], atol=1e-12)


def test_state_rotation_is_relative_to_the_first_in_the_base_frame():
    # R_k R_0ᵀ: the base-frame turn about z; R_0ᵀ R_k would give the tool-frame axis (0, 1, 0)
    demo = _demo([0.0, 0.1], np.zeros((2, 3)), [RX90, RZ90 * RX90], [0.0, 0.0])
    np.testing.assert_allclose(states_of(demo)[1, 3:6], [0, 0, np.pi / 2], atol=1e-12)


def test_action_rotation_is_the_base_frame_turn_to_the_target():
    demo = _demo([0.0, 0.1], np.zeros((2, 3)), [RX90, RZ90 * RX90], [0.0, 0.0])
    np.testing.assert_allclose(actions_of(demo)[0, 3:6], [0, 0, np.pi / 2], atol=1e-12)


def test_state_rotation_stays_continuous_past_pi():
    theta = np.linspace(0, 1.5 * np.pi, 40)
    demo = _demo(np.arange(40) * 0.01, np.zeros((40, 3)),
                 [Rotation.from_rotvec([0, 0, t]) for t in theta], np.zeros(40))
    np.testing.assert_allclose(states_of(demo)[:, 5], theta, atol=1e-9)


def test_phase_runs_from_zero_to_one_with_time_not_with_the_sample_index():
    demo = _demo([1.0, 1.1, 2.0], np.zeros((3, 3)), [RX90] * 3, np.zeros(3))
    np.testing.assert_allclose(states_of(demo)[:, 7], [0.0, 0.1, 1.0], atol=1e-12)


def test_actions_look_the_horizon_ahead_and_stop_at_the_last_sample():
    demo = simple_demo(6)  # x grows by 1 mm a sample
    np.testing.assert_allclose(actions_of(demo, horizon=2)[:, 0],
                               [0.002, 0.002, 0.002, 0.002, 0.001, 0.0], atol=1e-15)


def test_the_gripper_action_looks_its_own_horizon_ahead():
    gripper = np.r_[np.zeros(5), np.linspace(0.2, 1.0, 5)]  # closes from sample 5
    demo = simple_demo(10, gripper=gripper)
    np.testing.assert_array_equal(actions_of(demo, horizon=1, gripper_horizon=3)[:, 6],
                                  [0, 1, 1, 1, 1, 1, 1, 1, 1, 1])
    np.testing.assert_array_equal(actions_of(demo, horizon=1, gripper_horizon=1)[:, 6],
                                  [0, 0, 0, 1, 1, 1, 1, 1, 1, 1])


def test_lookahead_of_a_horizon_longer_than_the_demo_is_the_last_sample():
    np.testing.assert_array_equal(lookahead(3, 10), [2, 2, 2])


def test_lookahead_of_one_is_the_next_sample():
    np.testing.assert_array_equal(lookahead(4, 1), [1, 2, 3, 3])


@pytest.mark.parametrize("horizon", [0, -3])
def test_lookahead_refuses_a_horizon_below_one(horizon):
    with pytest.raises(BadParameter) as err:
        lookahead(5, horizon)
    assert err.value.name == "horizon" and err.value.value == horizon


def test_actions_toward_the_same_pose_are_zero_motion_and_the_target_gripper():
    q = Rotation.random(3, random_state=1).as_quat()
    p = np.arange(9.0).reshape(3, 3)
    out = actions_toward(p, q, p, -q, np.array([0.0, 1.0, 0.5]))
    np.testing.assert_allclose(out, np.c_[np.zeros((3, 6)), [0.0, 1.0, 0.5]], atol=1e-12)


def _episodes():
    return [Episode(simple_demo(4), "a.csv", True), Episode(simple_demo(6), "b.csv", False),
            Episode(simple_demo(5, time=np.arange(5) * 0.02), None, None)]


def test_build_makes_a_pair_of_every_sample_indexed_by_episode():
    ds = build(_episodes(), "raw", horizon=2)
    assert ds.states.shape == (15, 8) and ds.actions.shape == (15, 7)
    np.testing.assert_array_equal(ds.episode_index, [0] * 4 + [1] * 6 + [2] * 5)
    assert ds.episode_index.dtype == np.int64
    assert (ds.lift, ds.horizon) == ("raw", 2)


def test_build_uses_the_horizon_for_the_actions():
    ds = build(_episodes(), "raw", horizon=2)
    s, a = ds.episode(1)
    np.testing.assert_array_equal(s, states_of(_episodes()[1].demo))
    np.testing.assert_array_equal(a, actions_of(_episodes()[1].demo, 2))


def test_build_fps_is_the_median_rate_of_the_episodes():
    assert build(_episodes(), "raw").fps == pytest.approx(100.0)


def test_build_of_no_episodes_is_refused():
    with pytest.raises(BadParameter, match="expected at least one demonstration"):
        build([], "raw")


def test_feasible_only_drops_infeasible_episodes_and_keeps_unchecked_ones():
    ds = build(_episodes(), "paper", horizon=3).feasible_only()
    assert [e.source for e in ds.episodes] == ["a.csv", None]
    assert len(ds.states) == 9 and (ds.lift, ds.horizon) == ("paper", 3)
    np.testing.assert_array_equal(ds.episode_index, [0] * 4 + [1] * 5)

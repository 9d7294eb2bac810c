"""ifrecon.core.quaternion: the numpy kernels agree with scipy's Rotation (scalar-last)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ifrecon.core import quaternion as quat

IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


def _same_rotation(a, b, atol=1e-12):
    """a and b are the same rotations (q and -q are one rotation)."""
    dots = np.abs(np.sum(a * b, axis=-1))
    np.testing.assert_allclose(dots, 1.0, atol=atol)


@pytest.fixture(scope="module")
def pairs():
    rng = np.random.default_rng(7)
    return (Rotation.random(50, random_state=rng).as_quat(),
            Rotation.random(50, random_state=rng).as_quat())


def test_multiply_is_scipy_composition_b_first_then_a(pairs):
    a, b = pairs
    expected = (Rotation.from_quat(a) * Rotation.from_quat(b)).as_quat()
    _same_rotation(quat.multiply(a, b), expected)


def test_multiply_applies_b_first_to_a_vector():
    a = Rotation.from_euler("z", 90, degrees=True).as_quat()
    b = Rotation.from_euler("x", 90, degrees=True).as_quat()
    v = np.array([0.0, 1.0, 0.0])  # b takes y to z; a leaves z where it is
    np.testing.assert_allclose(Rotation.from_quat(quat.multiply(a, b)).apply(v), [0, 0, 1],
                               atol=1e-12)


def test_multiply_broadcasts_one_quaternion_over_many(pairs):
    a, _ = pairs
    out = quat.multiply(a, IDENTITY[None, :])
    assert out.shape == a.shape
    np.testing.assert_allclose(out, a, atol=1e-15)


def test_conjugate_is_the_inverse(pairs):
    a, _ = pairs
    np.testing.assert_allclose(quat.multiply(a, quat.conjugate(a)),
                               np.tile(IDENTITY, (len(a), 1)), atol=1e-12)
    _same_rotation(quat.conjugate(a), Rotation.from_quat(a).inv().as_quat())


def test_conjugate_leaves_its_argument_alone(pairs):
    a, _ = pairs
    before = a.copy()
    quat.conjugate(a)
    np.testing.assert_array_equal(a, before)


def test_normalize_gives_unit_norm_and_keeps_the_direction():
    q = np.array([[0.0, 0.0, 0.0, 2.0], [1.0, 1.0, 1.0, 1.0]])
    np.testing.assert_allclose(quat.normalize(q), [[0, 0, 0, 1], [0.5, 0.5, 0.5, 0.5]])


def test_log_is_scipy_rotvec_with_the_angle_in_0_pi(pairs):
    a, _ = pairs
    rv = quat.log(a)
    np.testing.assert_allclose(rv, Rotation.from_quat(a).as_rotvec(), atol=1e-12)
    assert (np.linalg.norm(rv, axis=-1) <= np.pi + 1e-12).all()


def test_log_of_q_and_minus_q_is_the_same(pairs):
    a, _ = pairs
    np.testing.assert_allclose(quat.log(-a), quat.log(a), atol=1e-12)


def test_exp_is_scipy_from_rotvec():
    rv = np.random.default_rng(3).uniform(-3.0, 3.0, (40, 3))
    _same_rotation(quat.exp(rv), Rotation.from_rotvec(rv).as_quat())
    np.testing.assert_allclose(np.linalg.norm(quat.exp(rv), axis=-1), 1.0, atol=1e-15)


def test_exp_of_log_returns_the_quaternion_with_w_made_non_negative(pairs):
    a, _ = pairs
    back = quat.exp(quat.log(a))
    np.testing.assert_allclose(back, np.where(a[:, 3:] < 0, -a, a), atol=1e-12)


def test_log_of_exp_returns_a_rotation_vector_below_pi():
    rv = np.random.default_rng(4).normal(size=(40, 3))
    rv *= (np.pi - 1e-3) * np.random.default_rng(5).uniform(0, 1, (40, 1)) \
        / np.linalg.norm(rv, axis=-1, keepdims=True)
    np.testing.assert_allclose(quat.log(quat.exp(rv)), rv, atol=1e-12)


def test_tiny_rotations_survive_the_round_trip_to_full_relative_precision():
    rv = np.array([[1e-13, -2e-13, 3e-14], [0.0, 0.0, 0.0]])
    q = quat.exp(rv)
    np.testing.assert_array_equal(q[1], IDENTITY)
    np.testing.assert_allclose(quat.log(q), rv, rtol=1e-12, atol=0)


def test_angle_between_is_the_magnitude_of_the_relative_rotation(pairs):
    a, b = pairs
    expected = (Rotation.from_quat(a).inv() * Rotation.from_quat(b)).magnitude()
    np.testing.assert_allclose(quat.angle_between(a, b), expected, atol=1e-12)


def test_angle_between_ignores_the_sign_of_either_quaternion(pairs):
    a, b = pairs
    np.testing.assert_allclose(quat.angle_between(-a, b), quat.angle_between(a, b), atol=1e-12)


def test_angle_between_stays_accurate_for_a_microradian():
    b = Rotation.from_rotvec([0.0, 0.0, 1e-6]).as_quat()
    assert quat.angle_between(IDENTITY, b) == pytest.approx(1e-6, rel=1e-9)


def test_slerp_reproduces_its_ends_exactly(pairs):
    a, b = pairs
    np.testing.assert_array_equal(quat.slerp(a, b, np.zeros(len(a))), a)
    _same_rotation(quat.slerp(a, b, np.ones(len(a))), b)


def test_slerp_halfway_is_half_the_angle_about_the_same_axis():
    q1 = Rotation.from_rotvec([0.0, 0.0, 2.0]).as_quat()
    mid = quat.slerp(IDENTITY, q1, np.array(0.5))
    np.testing.assert_allclose(quat.log(mid), [0.0, 0.0, 1.0], atol=1e-12)


def test_slerp_takes_the_shortest_arc_whatever_the_sign_of_q1():
    q1 = Rotation.from_rotvec([0.0, 1.5, 0.0]).as_quat()
    f = np.linspace(0, 1, 7)
    a = quat.slerp(np.tile(IDENTITY, (7, 1)), np.tile(q1, (7, 1)), f)
    b = quat.slerp(np.tile(IDENTITY, (7, 1)), np.tile(-q1, (7, 1)), f)
    _same_rotation(a, b)
    np.testing.assert_allclose(quat.angle_between(np.tile(IDENTITY, (7, 1)), b), 1.5 * f,
                               atol=1e-12)


def test_slerp_of_nearly_equal_quaternions_stays_unit():
    q1 = Rotation.from_rotvec([1e-12, 0.0, 0.0]).as_quat()
    out = quat.slerp(IDENTITY, q1, np.array(0.3))
    assert np.linalg.norm(out) == pytest.approx(1.0, abs=1e-15)


def test_continuous_removes_every_sign_flip():
    q = Rotation.from_rotvec(np.c_[np.zeros(20), np.zeros(20), np.linspace(0, 1, 20)]).as_quat()
    flipped = q * np.where(np.arange(20) % 3 == 1, -1.0, 1.0)[:, None]
    out = quat.continuous(flipped)
    np.testing.assert_allclose(out, q, atol=1e-15)
    assert (np.sum(out[1:] * out[:-1], axis=-1) >= 0).all()


def test_continuous_keeps_the_first_sample_and_each_rotation():
    q = Rotation.random(30, random_state=np.random.default_rng(1)).as_quat()
    out = quat.continuous(q)
    np.testing.assert_array_equal(out[0], q[0])
    np.testing.assert_array_equal(np.abs(out), np.abs(q))
    assert (np.sum(out[1:] * out[:-1], axis=-1) >= 0).all()


def test_log_unwrapped_follows_a_turn_past_pi_without_jumping():
    theta = np.linspace(0.0, 1.8 * np.pi, 200)
    q = quat.continuous(quat.exp(np.c_[np.zeros(200), np.zeros(200), theta]))
    rv = quat.log_unwrapped(q)
    np.testing.assert_allclose(rv, np.c_[np.zeros(200), np.zeros(200), theta], atol=1e-9)
    assert np.max(np.abs(np.diff(rv[:, 2]))) < 2 * (theta[1] - theta[0])


def test_log_continuous_keeps_turning_past_a_full_turn():
    # two and a half turns about a tilted axis: log_unwrapped jumps back by 2π at each full
    # turn, log_continuous goes on (and equals it, bit for bit, up to the first jump)
    axis = np.array([0.3, -0.2, 0.93]) / np.linalg.norm([0.3, -0.2, 0.93])
    theta = np.linspace(0.0, 5 * np.pi, 800)
    q = quat.continuous(quat.exp(theta[:, None] * axis))
    rv = quat.log_continuous(q)
    np.testing.assert_allclose(rv, theta[:, None] * axis, atol=1e-9)
    jumpy = quat.log_unwrapped(q)
    first = int(np.flatnonzero(np.linalg.norm(np.diff(jumpy, axis=0), axis=1) > np.pi)[0])
    assert jumpy[:first + 1].tobytes() == rv[:first + 1].tobytes()
    # a full turn, then resting at it: the rest is the full turn about the same axis
    rest = np.r_[np.linspace(0.0, 2 * np.pi, 300), np.full(20, 2 * np.pi)]
    q = quat.continuous(quat.exp(rest[:, None] * axis))
    np.testing.assert_allclose(quat.log_continuous(q), rest[:, None] * axis, atol=1e-9)


def test_log_near_is_the_equivalent_nearest_the_reference():
    rng = np.random.default_rng(4)
    r = rng.normal(size=(100, 3))
    r *= (rng.uniform(0.1, 3.0, 100) / np.linalg.norm(r, axis=1))[:, None]
    q = quat.exp(r)
    np.testing.assert_allclose(quat.log_near(q, r), r, atol=1e-12)
    u = r / np.linalg.norm(r, axis=1)[:, None]
    for turns in (1, -1, 2):
        shifted = r + 2 * np.pi * turns * u
        np.testing.assert_allclose(quat.log_near(q, shifted + 0.1), shifted, atol=1e-12)


def test_log_wraps_the_same_turn_to_the_antipodal_vector():
    theta = np.linspace(0.0, 1.8 * np.pi, 200)
    q = quat.continuous(quat.exp(np.c_[np.zeros(200), np.zeros(200), theta]))
    assert np.max(np.abs(np.diff(quat.log(q)[:, 2]))) > np.pi  # what log_unwrapped avoids


def test_log_unwrapped_equals_log_where_w_is_non_negative(pairs):
    a, _ = pairs
    a = np.where(a[:, 3:] < 0, -a, a)
    np.testing.assert_allclose(quat.log_unwrapped(a), quat.log(a), atol=1e-15)


def _numpy_norm(v):
    return np.linalg.norm(v, axis=-1)


@pytest.mark.parametrize("shape", [(4,), (1, 4), (9, 4), (3, 5, 4)])
def test_the_column_sums_are_numpys_norms_bit_for_bit(shape):
    rng = np.random.default_rng(3)
    q = rng.normal(size=shape) * 10.0 ** rng.integers(-6, 6, size=shape)
    assert quat.normalize(q).tobytes() == (q / _numpy_norm(q)[..., None]).tobytes()
    v = q[..., :3]
    s = _numpy_norm(v)
    expected = v * np.where(s > 1e-12, 2.0 * np.arctan2(s, q[..., 3]) / s, 2.0)[..., None]
    assert quat.log_unwrapped(q).tobytes() == expected.tobytes()
    half = 0.5 * s
    w = np.where(s > 1e-12, np.sin(half) / np.where(s > 1e-12, s, 1.0), 0.5)
    assert quat.exp(v)[..., :3].tobytes() == (v * w[..., None]).tobytes()


def test_slerp_weights_are_those_of_the_dot_product_numpy_sums(pairs):
    a, b = pairs
    f = np.linspace(0.0, 1.0, len(a))
    d = np.abs(np.sum(a * b, axis=-1))
    theta = np.arccos(np.clip(d, 0.0, 1.0))
    b_near = np.where((np.sum(a * b, axis=-1) < 0.0)[:, None], -b, b)
    w0 = np.sin((1.0 - f) * theta) / np.sin(theta)
    w1 = np.sin(f * theta) / np.sin(theta)
    expected = w0[:, None] * a + w1[:, None] * b_near
    assert quat.slerp(a, b, f).tobytes() == expected.tobytes()


def test_slerp_between_parallel_quaternions_is_normalised_linear_interpolation():
    a = np.tile([0.0, 0.6, 0.0, 0.8], (7, 1))  # a·a = 1 exactly: the near-parallel branch
    f = np.linspace(0.0, 1.0, 7)
    lerp = (1.0 - f)[:, None] * a + f[:, None] * a
    expected = lerp / _numpy_norm(lerp)[:, None]
    assert quat.slerp(a, a.copy(), f).tobytes() == expected.tobytes()

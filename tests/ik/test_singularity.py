"""Singularity measures and the JParse treatment of the IK step's task."""

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from ifrecon.ik.singularity import singular_task


def _jacobian(s, seed=0):
    """A 6×7 Jacobian with singular values ``s`` and its left singular vectors U."""
    rng = np.random.default_rng(seed)
    U, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    V, _ = np.linalg.qr(rng.normal(size=(7, 7)))
    return (U * np.asarray(s)) @ V[:6], U


def test_jparse_step_is_bounded_and_keeps_useful_directions():
    rng = np.random.default_rng(0)
    U, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    V, _ = np.linalg.qr(rng.normal(size=(7, 7)))
    s = np.array([1.0, 0.8, 0.6, 0.5, 0.4, 1e-6])
    J = (U * s) @ V[:6]
    e = U @ np.ones(6)
    task = singular_task(J, e, 0.1)
    assert task.singular and task.ratio < 1e-5
    dq = np.linalg.lstsq(task.jacobian, task.target, rcond=None)[0]
    assert np.linalg.norm(dq) < 100  # plain pinv would give ~1e6
    # the well-conditioned components of the motion are kept
    np.testing.assert_allclose((U.T @ (J @ dq))[:5], 1.0, atol=1e-6)


def test_a_well_conditioned_jacobian_and_its_task_are_left_unchanged():
    J, U = _jacobian([1.0, 0.9, 0.8, 0.7, 0.6, 0.5])
    e = U @ np.arange(1.0, 7.0)
    task = singular_task(J, e, 0.1)
    assert not task.singular
    np.testing.assert_array_equal(task.jacobian, J)
    np.testing.assert_array_equal(task.target, e)


def test_ratio_and_manipulability_are_those_of_the_singular_values():
    s = np.array([2.0, 1.5, 1.0, 0.8, 0.5, 0.25])
    J, U = _jacobian(s, seed=1)
    task = singular_task(J, U @ np.ones(6), 0.05)
    assert task.ratio == pytest.approx(0.25 / 2.0, rel=1e-9)
    assert task.manipulability == pytest.approx(np.prod(s), rel=1e-9)


def test_small_singular_values_are_raised_to_gamma_times_the_largest():
    s = np.array([1.0, 0.8, 0.6, 0.5, 0.04, 0.01])
    J, U = _jacobian(s, seed=2)
    task = singular_task(J, U @ np.ones(6), 0.1)
    assert task.singular
    raised = np.linalg.svd(task.jacobian, compute_uv=False)
    np.testing.assert_allclose(raised, [1.0, 0.8, 0.6, 0.5, 0.1, 0.1], atol=1e-12)


def test_the_task_along_a_singular_direction_is_scaled_by_phi():
    # φ = (σ / σ_max) / γ: σ = 0.01 and 0.04 with γ = 0.1 keep 10 % and 40 % of the motion
    J, U = _jacobian([1.0, 0.8, 0.6, 0.5, 0.04, 0.01], seed=3)
    task = singular_task(J, U @ np.ones(6), 0.1)
    np.testing.assert_allclose(U.T @ task.target, [1, 1, 1, 1, 0.4, 0.1], atol=1e-12)


def test_given_singular_values_give_the_same_task():
    s = np.array([1.0, 0.8, 0.6, 0.5, 0.4, 1e-4])
    J, U = _jacobian(s, seed=4)
    e = U @ np.ones(6)
    computed, given = singular_task(J, e, 0.1), singular_task(J, e, 0.1, s=s)
    np.testing.assert_allclose(given.jacobian, computed.jacobian, atol=1e-12)
    np.testing.assert_allclose(given.target, computed.target, atol=1e-12)
    assert given.singular == computed.singular


def test_a_zero_jacobian_measures_ratio_zero():
    task = singular_task(np.zeros((6, 7)), np.ones(6), 0.1)
    assert task.ratio == 0.0 and task.manipulability == 0.0

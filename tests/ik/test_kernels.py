"""The compiled arithmetic of the IK step against Pinocchio and numpy references."""

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from ifrecon.ik import kernels as K  # noqa: E402


def _se3(rng):
    return pin.SE3.Random() if rng.random() < 0.9 else pin.SE3(
        pin.exp3(np.array([np.pi - 1e-9, 0.0, 0.0])), rng.normal(size=3))


def test_body_twist_is_pinocchio_log6():
    rng = np.random.default_rng(0)
    xi, work = np.zeros(6), np.zeros((3, 3))
    for _ in range(300):
        T, G = _se3(rng), _se3(rng)
        K.log6_body(T.translation.copy(), T.rotation.copy(), G.translation.copy(),
                    G.rotation.copy(), xi, work)
        np.testing.assert_allclose(xi, pin.log6(T.actInv(G)).vector, atol=1e-8)


def test_rotation_log_near_zero_and_pi():
    out = np.zeros(3)
    for angle in (0.0, 1e-10, 1e-4, 1.0, np.pi - 1e-6, np.pi):
        axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
        K.rotation_log(pin.exp3(angle * axis), out)
        if angle < np.pi:
            np.testing.assert_allclose(out, angle * axis, atol=1e-9)
        else:  # ±axis·π are both right
            assert np.linalg.norm(out) == pytest.approx(np.pi)
            assert abs(abs(out @ axis) - np.pi) < 1e-9


def test_log_jacobian_is_the_derivative_of_the_twist():
    rng = np.random.default_rng(1)
    P, A, A2 = np.zeros((6, 6)), np.zeros((6, 6)), np.zeros((6, 6))
    for norm, tolerance in ((0.01, 1e-6), (0.3, 1e-5), (1.0, 1e-4)):
        xi = rng.normal(size=6)
        xi *= norm / np.linalg.norm(xi)
        K.log_jacobian(xi, P, A, A2)
        # log(exp(−δ) exp(ξ)) ≈ ξ − P δ
        M = pin.exp6(xi)
        d = 1e-7
        fd = np.array([(pin.log6(pin.exp6(-d * e) * M).vector - xi) / -d for e in np.eye(6)]).T
        np.testing.assert_allclose(P, fd, atol=tolerance)


def test_log_jacobian_is_pinocchios_jlog6_of_the_inverse():
    rng = np.random.default_rng(3)
    P, A, A2 = np.zeros((6, 6)), np.zeros((6, 6)), np.zeros((6, 6))
    for norm, tolerance in ((0.01, 1e-10), (0.2, 1e-8)):  # step-sized twists
        xi = rng.normal(size=6)
        xi *= norm / np.linalg.norm(xi)
        K.log_jacobian(xi, P, A, A2)
        np.testing.assert_allclose(P, pin.Jlog6(pin.exp6(-xi)), atol=tolerance)


def test_singular_values_cold_and_warm_match_svd():
    rng = np.random.default_rng(2)
    V, M, B, out = np.eye(6), np.zeros((6, 6)), np.zeros((6, 6)), np.zeros(6)
    J = rng.normal(size=(6, 7))
    for k in range(300):
        J = J + 0.01 * rng.normal(size=(6, 7))  # a trajectory: warm starts
        if k % 50 == 0:
            J[5] = J[4] * (1 + 1e-9)  # and rank-deficient moments
        K.singular_values(J, out, V, M, B)
        ref = np.linalg.svd(J, compute_uv=False)
        np.testing.assert_allclose(out, ref, atol=1e-7 * ref[0])
    np.testing.assert_allclose(V.T @ V, np.eye(6), atol=1e-12)


def test_null_space_projector():
    rng = np.random.default_rng(3)
    Js = rng.normal(size=(6, 7))
    N, C, Y = np.zeros((7, 7)), np.zeros((6, 6)), np.zeros((6, 7))
    assert K.null_space_projector(Js, N, C, Y)
    np.testing.assert_allclose(Js @ N, 0, atol=1e-12)
    np.testing.assert_allclose(N @ N, N, atol=1e-12)
    np.testing.assert_allclose(N, N.T, atol=1e-12)
    assert np.trace(N) == pytest.approx(1.0)
    assert not K.null_space_projector(np.zeros((6, 7)), N, C, Y)
    assert (N == 0).all()


def test_box_qp_reports_a_matrix_that_is_not_positive_definite():
    n = 3
    x, at, W, r, free = (np.zeros(n), np.zeros(n, dtype=np.int64), np.zeros((n, n)),
                         np.zeros(n), np.zeros(n, dtype=np.int64))
    status = K.box_qp(-np.eye(n), np.ones(n), -np.ones(n), np.ones(n), x, at, W, r, free, 50)
    assert status == K.NOT_POSITIVE_DEFINITE

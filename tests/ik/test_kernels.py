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
    xi = np.zeros(6)
    for _ in range(300):
        T, G = _se3(rng), _se3(rng)
        # Pinocchio's own (column-major) views: the kernels read any strides
        K.log6_body(T.translation, T.rotation, G.translation, G.rotation, xi)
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
    P = np.zeros((6, 6))
    for norm, tolerance in ((0.01, 1e-6), (0.3, 1e-5), (1.0, 1e-4)):
        xi = rng.normal(size=6)
        xi *= norm / np.linalg.norm(xi)
        K.log_jacobian(xi, P)
        # log(exp(−δ) exp(ξ)) ≈ ξ − P δ
        M = pin.exp6(xi)
        d = 1e-7
        fd = np.array([(pin.log6(pin.exp6(-d * e) * M).vector - xi) / -d for e in np.eye(6)]).T
        np.testing.assert_allclose(P, fd, atol=tolerance)


def test_log_jacobian_is_pinocchios_jlog6_of_the_inverse():
    rng = np.random.default_rng(3)
    P = np.zeros((6, 6))
    for norm, tolerance in ((0.01, 1e-10), (0.2, 1e-8)):  # step-sized twists
        xi = rng.normal(size=6)
        xi *= norm / np.linalg.norm(xi)
        K.log_jacobian(xi, P)
        np.testing.assert_allclose(P, pin.Jlog6(pin.exp6(-xi)), atol=tolerance)


def test_singular_values_cold_and_warm_match_svd():
    rng = np.random.default_rng(2)
    V, out = np.eye(6), np.zeros(6)
    J = rng.normal(size=(6, 7))
    for k in range(300):
        J = J + 0.01 * rng.normal(size=(6, 7))  # a trajectory: warm starts
        if k % 50 == 0:
            J[5] = J[4] * (1 + 1e-9)  # and rank-deficient moments
        K.singular_values(J, out, V)
        ref = np.linalg.svd(J, compute_uv=False)
        np.testing.assert_allclose(out, ref, atol=1e-7 * ref[0])
    np.testing.assert_allclose(V.T @ V, np.eye(6), atol=1e-12)


def test_null_space_projector():
    rng = np.random.default_rng(3)
    Js = rng.normal(size=(6, 7))
    N = np.zeros((7, 7))
    assert K.null_space_projector(Js, N)
    np.testing.assert_allclose(Js @ N, 0, atol=1e-12)
    np.testing.assert_allclose(N @ N, N, atol=1e-12)
    np.testing.assert_allclose(N, N.T, atol=1e-12)
    assert np.trace(N) == pytest.approx(1.0)
    assert not K.null_space_projector(np.zeros((6, 7)), N)
    assert (N == 0).all()


def test_box_qp_reports_a_matrix_that_is_not_positive_definite():
    n = 3
    x = np.zeros(n)
    status = K.box_qp(-np.eye(n), np.ones(n), -np.ones(n), np.ones(n), x, 50)
    assert status == K.NOT_POSITIVE_DEFINITE


def test_box_qp_is_exact_on_a_small_case():
    # min ½‖x‖² − (2, −0.5, 0.3)·x on [−1, 1]³: x = clip(d) = (1, −0.5, 0.3)
    x = np.zeros(3)
    assert K.box_qp(np.eye(3), -np.array([2.0, -0.5, 0.3]), -np.ones(3), np.ones(3), x) \
        == K.SOLVED
    np.testing.assert_allclose(x, [1.0, -0.5, 0.3], atol=1e-15)


def _jparse_reference(J, e, gamma):
    """JParse through LAPACK's SVD: σ below γσ_max raised, e scaled along those directions."""
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    floor = gamma * s[0]
    Js, es = J.copy(), np.zeros(len(e))
    for k in range(len(s)):
        es += min(1.0, s[k] / floor) * (U[:, k] @ e) * U[:, k]
        Js += (max(s[k], floor) - s[k]) * np.outer(U[:, k], Vt[k])
    return Js, es


@pytest.mark.parametrize("smallest", [1e-1, 1e-3, 1e-6, 1e-9])
def test_jparse_matches_the_svd_reference(smallest):
    rng = np.random.default_rng(int(-np.log10(smallest)))
    for _ in range(50):
        U, s, Vt = np.linalg.svd(rng.normal(size=(6, 7)), full_matrices=False)
        s[-1] = smallest * s[0]
        J, e = U @ np.diag(s) @ Vt, rng.normal(size=6)
        sv = np.linalg.svd(J, compute_uv=False)
        Js, es = np.zeros((6, 7)), np.zeros(6)
        assert K.jparse(J, e, 0.05, sv, Js, es) == (sv[-1] < 0.05 * sv[0])
        ref_Js, ref_es = _jparse_reference(J, e, 0.05)
        # the directions of tiny singular values are only as exact as J: 1e-16 / σ_min
        np.testing.assert_allclose(Js, ref_Js, atol=1e-13 / smallest)
        np.testing.assert_allclose(es, ref_es, atol=1e-13)


def test_jparse_raises_an_exactly_zero_singular_value_to_the_floor():
    rng = np.random.default_rng(7)
    U, s, Vt = np.linalg.svd(rng.normal(size=(6, 7)), full_matrices=False)
    s[-1] = 0.0
    J = U @ np.diag(s) @ Vt
    J[5] = J[4]  # rank 5 exactly, in any rounding
    sv = np.linalg.svd(J, compute_uv=False)
    Js, es = np.zeros((6, 7)), np.zeros(6)
    assert K.jparse(J, np.ones(6), 0.05, sv, Js, es)
    out = np.linalg.svd(Js, compute_uv=False)
    assert out[-1] == pytest.approx(0.05 * sv[0], rel=1e-9)  # raised, not left at 0
    ref = np.maximum(sv, 0.05 * sv[0])
    np.testing.assert_allclose(np.sort(out), np.sort(ref), rtol=1e-9)


def test_jparse_raises_two_exactly_zero_singular_values_both():
    rng = np.random.default_rng(0)
    J = rng.normal(size=(6, 7))
    J[4] = J[5] = 0.0  # two zero rows: two free directions, which must differ
    sv = np.linalg.svd(J, compute_uv=False)
    Js, es = np.zeros((6, 7)), np.zeros(6)
    assert K.jparse(J, np.ones(6), 0.05, sv, Js, es)
    out = np.linalg.svd(Js, compute_uv=False)
    np.testing.assert_allclose(out[-2:], 0.05 * sv[0], rtol=1e-9)
    assert K.null_space_projector(Js, np.zeros((7, 7)))

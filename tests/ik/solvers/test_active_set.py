"""ifrecon's exact compiled active-set solver for small box QPs."""

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from ifrecon.ik.solvers import ActiveSetBoxQP, box_qp_active_set


def test_active_set_fallback_solves_box_qps_exactly():
    from ifrecon.ik.solvers import box_qp_active_set
    qpsolvers = pytest.importorskip("qpsolvers")
    rng = np.random.default_rng(5)
    for _ in range(30):
        A = rng.normal(size=(7, 7))
        H = A @ A.T + 1e-3 * np.eye(7)
        g = rng.normal(size=7)
        lo, hi = -rng.uniform(0, 0.5, 7), rng.uniform(0, 0.5, 7)
        x = box_qp_active_set(H, g, lo, hi)
        ref = qpsolvers.solve_qp(H, g, lb=lo, ub=hi, solver="quadprog")
        np.testing.assert_allclose(x, ref, atol=1e-8)


def test_inactive_bounds_give_the_unconstrained_minimiser():
    H = np.array([[2.0, 0.5], [0.5, 1.0]])
    g = np.array([-1.0, 0.25])
    x = box_qp_active_set(H, g, -10 * np.ones(2), 10 * np.ones(2))
    np.testing.assert_allclose(x, np.linalg.solve(H, -g), atol=1e-14)


def test_a_bound_that_cuts_the_optimum_is_active_exactly():
    # ½·2x² − 4x has its minimum at x = 2; with x ≤ 1 the answer is the bound itself
    H, g = np.array([[2.0]]), np.array([-4.0])
    assert box_qp_active_set(H, g, np.array([-5.0]), np.array([5.0]))[0] == pytest.approx(2.0)
    assert box_qp_active_set(H, g, np.array([-5.0]), np.array([1.0])).tolist() == [1.0]


def test_active_set_gives_none_for_an_indefinite_hessian():
    assert box_qp_active_set(-np.eye(3), np.ones(3), -np.ones(3), np.ones(3)) is None


def test_the_backend_object_solves_as_the_function_does():
    qp = ActiveSetBoxQP()
    assert qp.name == "active-set"
    rng = np.random.default_rng(2)
    A = rng.normal(size=(4, 4))
    H, g = A @ A.T + 0.1 * np.eye(4), rng.normal(size=4)
    lo, hi = -0.2 * np.ones(4), 0.2 * np.ones(4)
    np.testing.assert_array_equal(qp.solve(H, g, lo, hi), box_qp_active_set(H, g, lo, hi))

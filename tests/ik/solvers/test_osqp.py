"""OSQP through its native API, set up once and updated every solve."""

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from ifrecon.ik.solvers import box_qp_active_set, make_qp
from tests.ik.solvers.helpers import assert_finds_the_exact_box_minimiser


def test_osqp_finds_the_exact_box_minimiser():
    pytest.importorskip("osqp")
    # iterative: agrees with the exact solver to its residual tolerance
    assert_finds_the_exact_box_minimiser("osqp", 1e-4)


def test_osqp_reads_every_entry_of_the_upper_triangle():
    # the Hessian's upper triangle goes into OSQP's CSC pattern in column order: a
    # mis-ordered copy would solve a different problem
    pytest.importorskip("osqp")
    H = np.array([[4.0, 1.0, 0.5], [1.0, 3.0, -0.7], [0.5, -0.7, 2.0]])
    g = np.array([1.0, -2.0, 0.5])
    big = np.full(3, 10.0)
    x = make_qp("osqp", 3).solve(H, g, -big, big)
    np.testing.assert_allclose(x, np.linalg.solve(H, -g), atol=1e-6)


@pytest.mark.xfail(strict=True, reason="bug: OsqpBoxQP.solve returns OSQP's 'solved' answer "
                   "after OSQP rejected the update of an indefinite H (it prints 'new KKT "
                   "matrix is not quasidefinite'); the answer is the stationary point (1, 1, 1), "
                   "the maximiser, not None")
def test_osqp_gives_none_for_an_indefinite_hessian():
    pytest.importorskip("osqp")
    qp = make_qp("osqp", 3)
    H, g, lo, hi = -np.eye(3), np.ones(3), -np.ones(3), np.ones(3)
    assert box_qp_active_set(H, g, lo, hi) is None
    assert qp.solve(H, g, lo, hi) is None

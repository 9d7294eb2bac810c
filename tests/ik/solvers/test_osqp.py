"""OSQP through its native API, set up once and updated every solve."""

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from ifrecon.ik.solvers import box_qp_active_set, make_qp
from tests.ik.solvers.helpers import (
    INDEFINITE,
    assert_exact_or_none_on_redundant_problems,
    assert_finds_the_exact_box_minimiser,
    solves_to,
)


def test_osqp_finds_the_exact_box_minimiser():
    pytest.importorskip("osqp")
    # iterative, then polished on the active set its answer suggests: exact
    assert_finds_the_exact_box_minimiser("osqp", 1e-9)


def test_osqp_answers_the_ik_shaped_problems_exactly():
    pytest.importorskip("osqp")
    assert_exact_or_none_on_redundant_problems("osqp", 290)


def test_osqp_reads_every_entry_of_the_upper_triangle():
    # the Hessian's upper triangle goes into OSQP's CSC pattern in column order: a
    # mis-ordered copy would solve a different problem
    pytest.importorskip("osqp")
    H = np.array([[4.0, 1.0, 0.5], [1.0, 3.0, -0.7], [0.5, -0.7, 2.0]])
    g = np.array([1.0, -2.0, 0.5])
    big = np.full(3, 10.0)
    x = make_qp("osqp", 3).solve(H, g, -big, big)
    np.testing.assert_allclose(x, np.linalg.solve(H, -g), atol=1e-6)


def test_osqp_gives_none_for_an_indefinite_hessian():
    # OSQP rejects the update of an indefinite H ("new KKT matrix is not quasidefinite") yet
    # reports the stationary point (1, 1, 1), the maximiser, as solved: the polish refuses it
    pytest.importorskip("osqp")
    assert box_qp_active_set(*INDEFINITE) is None
    assert solves_to("osqp", INDEFINITE) is None

"""quadprog through its public solve_qp: exact minimisers, None where it cannot solve."""

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from ifrecon.ik.solvers import make_qp
from tests.ik.solvers.helpers import (
    INCONSISTENT,
    INDEFINITE,
    assert_finds_the_exact_box_minimiser,
    solves_to,
)


def test_quadprog_finds_the_exact_box_minimiser():
    pytest.importorskip("quadprog")
    # an exact active-set method: agrees with ifrecon's to rounding
    assert_finds_the_exact_box_minimiser("quadprog", 1e-9)


def test_quadprog_gives_none_for_an_indefinite_hessian():
    pytest.importorskip("quadprog")
    assert solves_to("quadprog", INDEFINITE) is None


def test_quadprog_gives_none_for_inconsistent_bounds():
    pytest.importorskip("quadprog")
    assert solves_to("quadprog", INCONSISTENT) is None


def test_quadprog_reuses_its_constraint_rows_for_new_bounds():
    pytest.importorskip("quadprog")
    qp = make_qp("quadprog", 2)
    H, g = np.eye(2), np.array([-2.0, 2.0])  # unconstrained optimum (2, -2)
    np.testing.assert_allclose(qp.solve(H, g, -np.ones(2), np.ones(2)), [1.0, -1.0])
    np.testing.assert_allclose(qp.solve(H, g, -3 * np.ones(2), 3 * np.ones(2)), [2.0, -2.0])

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


def test_quadprogs_linear_terms_are_the_negated_gradient_and_the_box_rows():
    from ifrecon.ik import _ik

    g, lo, hi = np.array([0.5, -2.0, 3.0]), np.array([-1.0, -0.1, 0.0]), np.array([1.0, 0.2, 4.0])
    a, b = np.full(3, np.nan), np.full(6, np.nan)
    _ik.quadprog_terms(g, lo, hi, a, b)
    np.testing.assert_array_equal(a, -g)
    np.testing.assert_array_equal(b, np.r_[lo, -hi])  # C = [I, −I]: x ≥ lo and −x ≥ −hi
    # any strides (a column of a matrix); b one row short is refused, not overrun
    _ik.quadprog_terms(np.c_[g, g][:, 1], lo, hi, a, b)
    np.testing.assert_array_equal(a, -g)
    with pytest.raises(ValueError, match="b: expected at least 6"):
        _ik.quadprog_terms(g, lo, hi, a, np.zeros(5))

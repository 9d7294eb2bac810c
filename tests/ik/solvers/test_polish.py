"""Polishing an iterative solver's answer on the active set it suggests."""

import numpy as np

from ifrecon.ik.solvers import box_qp_active_set
from ifrecon.ik.solvers.polish import polished
from tests.ik.solvers.helpers import INCONSISTENT, INDEFINITE, redundant_problems

# min ½(x₀² + x₁²) − 2x₀ + x₁ on [-1, 1]²: x₀ wants 2 (held at its upper bound 1, multiplier
# 1), x₁ wants −1 (free at the lower bound −1... exactly on it, multiplier 0)
H = np.eye(2)
G = np.array([-2.0, 1.0])
LO, HI = -np.ones(2), np.ones(2)


def test_an_answer_on_the_right_bounds_becomes_the_exact_minimiser():
    H2 = np.array([[2.0, 0.5], [0.5, 1.0]])
    g = np.array([-10.0, 0.2])  # x₀ on its upper bound 1; x₁ free at −(0.2 + 0.5)/1 = −0.7
    out = polished(H2, g, LO, HI, np.array([1.0 - 1e-8, -0.69]))
    np.testing.assert_array_equal(out, [1.0, -0.7])


def test_an_answer_off_its_bound_is_refused_rather_than_trusted():
    # x₀ put 0.1 inside its upper bound: free, its solution is 2, outside the box
    assert polished(H, G, LO, HI, np.array([0.9, -1.0])) is None


def test_a_bound_held_with_the_wrong_multiplier_is_refused():
    # x₁ held at its upper bound 1, but the gradient there (1 + 1 = 2 > 0) pulls it back in
    assert polished(H, G, LO, HI, np.array([1.0, 1.0])) is None


def test_no_minimiser_no_answer():
    assert polished(*INDEFINITE, np.ones(3)) is None  # the maximiser of −½|x|² + Σx
    assert polished(*INCONSISTENT, np.zeros(3)) is None
    assert polished(H, G, LO, HI, np.array([np.nan, 0.0])) is None


def test_the_exact_minimiser_is_kept_and_a_slightly_off_one_is_mended():
    mended = 0
    for H7, g, lo, hi in redundant_problems(100, seed=3):
        exact = box_qp_active_set(H7, g, lo, hi)
        np.testing.assert_allclose(polished(H7, g, lo, hi, exact), exact, rtol=0, atol=1e-12)
        # off by 1e-7 in every coordinate (an iterative solver's residual), bounds kept
        nudged = np.clip(exact + 1e-7, lo, hi)
        out = polished(H7, g, lo, hi, nudged)
        assert out is not None
        np.testing.assert_allclose(out, exact, rtol=0, atol=1e-11)
        mended += int(np.abs(nudged - exact).max() > 1e-8)
    assert mended > 50

"""Random box QPs, and the check that a backend finds their exact minimisers."""

import numpy as np

from ifrecon.ik.solvers import box_qp_active_set, make_qp


def problems(n, count, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        A = rng.normal(size=(n, n))
        H = A @ A.T + 0.1 * np.eye(n)
        g = rng.normal(size=n) * 3
        lo = -rng.uniform(0.05, 1.0, n)
        yield H, g, lo, -lo * rng.uniform(0.2, 1.5, n)


def assert_finds_the_exact_box_minimiser(solver, atol):
    qp = make_qp(solver, 7)
    active = 0
    for H, g, lo, hi in problems(7, 200):
        exact = box_qp_active_set(H, g, lo, hi)
        x = qp.solve(H, g, lo, hi)
        assert x is not None and exact is not None
        np.testing.assert_allclose(x, exact, atol=atol)
        active += int(np.isclose(exact, lo).any() or np.isclose(exact, hi).any())
    assert active > 100  # the bounds were in play, not just the unconstrained optimum


INDEFINITE = (-np.eye(3), np.ones(3), -np.ones(3), np.ones(3))
"""A box QP whose Hessian is negative definite: no minimiser to find."""
INCONSISTENT = (np.eye(3), np.ones(3), np.ones(3), -np.ones(3))
"""A box QP whose lower bounds lie above its upper bounds: no feasible point."""


def solves_to(solver, problem):
    """What the backend ``solver`` returns for a 3-variable ``problem`` (H, g, lo, hi)."""
    return make_qp(solver, 3).solve(*problem)

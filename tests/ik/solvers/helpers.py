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


def assert_finds_the_exact_box_minimiser(solver, atol, answered=200):
    """``solver`` answers at least ``answered`` of 200 random box QPs, each within ``atol``
    of the exact minimiser (an answer it refuses goes to the IK's exact fallback)."""
    qp = make_qp(solver, 7)
    active = got = 0
    for H, g, lo, hi in problems(7, 200):
        exact = box_qp_active_set(H, g, lo, hi)
        assert exact is not None
        x = qp.solve(H, g, lo, hi)
        if x is not None:
            np.testing.assert_allclose(x, exact, atol=atol)
            got += 1
        active += int(np.isclose(exact, lo).any() or np.isclose(exact, hi).any())
    assert active > 100  # the bounds were in play, not just the unconstrained optimum
    assert got >= answered, f"{solver} answered {got} of 200"


def redundant_problems(count, seed=0):
    """Box QPs shaped like the IK step's: H = JᵀJ + 1e-4 I for a random 6×7 Jacobian J.

    The near-null direction (a redundant arm's self-motion) is where an iterative solver's
    residual tolerance leaves its answer far from the minimiser (ProxQP at 1e-7: up to 0.05).
    """
    rng = np.random.default_rng(seed)
    for _ in range(count):
        J = rng.normal(size=(6, 7))
        lo = -0.02 * rng.uniform(0.5, 1.5, 7)
        yield J.T @ J + 1e-4 * np.eye(7), rng.normal(size=7) * 0.1, lo, \
            0.02 * rng.uniform(0.5, 1.5, 7)


def assert_exact_or_none_on_redundant_problems(solver, answered):
    """Every answer of ``solver`` is the exact minimiser (1e-9), or None; at least
    ``answered`` of 300 are answered."""
    qp = make_qp(solver, 7)
    got = 0
    for H, g, lo, hi in redundant_problems(300):
        exact = box_qp_active_set(H, g, lo, hi)
        x = qp.solve(H, g, lo, hi)
        if x is not None:
            np.testing.assert_allclose(x, exact, rtol=0, atol=1e-9)
            got += 1
    assert got >= answered, f"{solver} answered {got} of 300"


INDEFINITE = (-np.eye(3), np.ones(3), -np.ones(3), np.ones(3))
"""A box QP whose Hessian is negative definite: no minimiser to find."""
INCONSISTENT = (np.eye(3), np.ones(3), np.ones(3), -np.ones(3))
"""A box QP whose lower bounds lie above its upper bounds: no feasible point."""


def solves_to(solver, problem):
    """What the backend ``solver`` returns for a 3-variable ``problem`` (H, g, lo, hi)."""
    return make_qp(solver, 3).solve(*problem)

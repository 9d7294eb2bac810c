"""The IK step's box-QP backends agree with the exact active-set solver."""

import numpy as np
import pytest

pytest.importorskip("numba", reason="the robots extra (numba) is not installed")

from ifrecon.ik.solvers import box_qp_active_set, make_qp


def _problems(n, count, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        A = rng.normal(size=(n, n))
        H = A @ A.T + 0.1 * np.eye(n)
        g = rng.normal(size=n) * 3
        lo = -rng.uniform(0.05, 1.0, n)
        yield H, g, lo, -lo * rng.uniform(0.2, 1.5, n)


# exact active-set methods agree to rounding; the iterative ones to their residual tolerance
@pytest.mark.parametrize(("solver", "atol"), [("quadprog", 1e-9), ("daqp", 1e-9),
                                              ("proxqp", 1e-4), ("osqp", 1e-4)])
def test_each_backend_finds_the_exact_box_minimiser(solver, atol):
    pytest.importorskip(solver if solver != "proxqp" else "proxsuite")
    qp = make_qp(solver, 7)
    active = 0
    for H, g, lo, hi in _problems(7, 200):
        exact = box_qp_active_set(H, g, lo, hi)
        x = qp.solve(H, g, lo, hi)
        assert x is not None and exact is not None
        np.testing.assert_allclose(x, exact, atol=atol)
        active += int(np.isclose(exact, lo).any() or np.isclose(exact, hi).any())
    assert active > 100  # the bounds were in play, not just the unconstrained optimum


def test_quadprog_gives_none_for_an_indefinite_hessian():
    pytest.importorskip("quadprog")
    qp = make_qp("quadprog", 3)
    assert qp.solve(-np.eye(3), np.ones(3), -np.ones(3), np.ones(3)) is None


def test_the_cli_offers_exactly_the_registered_solvers():
    from ifrecon.cli.common import SOLVER_NAMES
    from ifrecon.ik.solvers import DEFAULT_SOLVER, SOLVERS

    assert tuple(SOLVERS) == SOLVER_NAMES and SOLVER_NAMES[0] == DEFAULT_SOLVER

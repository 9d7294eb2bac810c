"""ProxQP (proxsuite, dense) through its own API, set up once and warm-started."""

import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from tests.ik.solvers.helpers import INDEFINITE, assert_finds_the_exact_box_minimiser, solves_to


def test_proxqp_finds_the_exact_box_minimiser():
    pytest.importorskip("proxsuite")
    # iterative: agrees with the exact solver to its residual tolerance (and fails by 0.09
    # when the preconditioner is kept from the first problem instead of following H)
    assert_finds_the_exact_box_minimiser("proxqp", 1e-4)


@pytest.mark.xfail(strict=True, reason="bug: ProxqpBoxQP.solve returns ProxQP's 'solved' "
                   "stationary point (1, 1, 1) of an indefinite H, the maximiser, instead of None")
def test_proxqp_gives_none_for_an_indefinite_hessian():
    pytest.importorskip("proxsuite")
    assert solves_to("proxqp", INDEFINITE) is None

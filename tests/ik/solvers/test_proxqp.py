"""ProxQP (proxsuite, dense) through its own API, set up once and warm-started."""

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from ifrecon.ik.solvers import make_qp
from tests.ik.solvers.helpers import assert_finds_the_exact_box_minimiser


def test_proxqp_finds_the_exact_box_minimiser():
    pytest.importorskip("proxsuite")
    # iterative: agrees with the exact solver to its residual tolerance (and fails by 0.09
    # when the preconditioner is kept from the first problem instead of following H)
    assert_finds_the_exact_box_minimiser("proxqp", 1e-4)


@pytest.mark.xfail(strict=True, reason="bug: ProxqpBoxQP.solve returns ProxQP's 'solved' "
                   "stationary point (1, 1, 1) of an indefinite H, the maximiser, instead of None")
def test_proxqp_gives_none_for_an_indefinite_hessian():
    pytest.importorskip("proxsuite")
    qp = make_qp("proxqp", 3)
    assert qp.solve(-np.eye(3), np.ones(3), -np.ones(3), np.ones(3)) is None

"""Any other qpsolvers backend, by name."""

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from ifrecon.exceptions import BadParameter


def test_a_backend_through_qpsolvers_solves_like_its_native_api():
    pytest.importorskip("quadprog")
    from ifrecon.ik.solvers import QpsolversBoxQP, QuadprogBoxQP

    rng = np.random.default_rng(4)
    A = rng.normal(size=(7, 7))
    H, g = A @ A.T + 1e-3 * np.eye(7), rng.normal(size=7)
    lo, hi = -rng.uniform(0, 0.5, 7), rng.uniform(0, 0.5, 7)
    np.testing.assert_allclose(QpsolversBoxQP("quadprog").solve(H, g, lo, hi),
                               QuadprogBoxQP(7).solve(H, g, lo, hi), atol=1e-10)


def test_a_backend_qpsolvers_lacks_is_refused_with_the_installed_ones_listed():
    qpsolvers = pytest.importorskip("qpsolvers")
    from ifrecon.ik.solvers import QpsolversBoxQP

    with pytest.raises(BadParameter, match="gurobi-x") as err:
        QpsolversBoxQP("gurobi-x")
    for name in qpsolvers.available_solvers:
        assert name in str(err.value)


def test_the_backend_is_named_for_its_qpsolvers_solver():
    pytest.importorskip("qpsolvers")
    pytest.importorskip("daqp")
    from ifrecon.ik.solvers import QpsolversBoxQP

    assert QpsolversBoxQP("daqp").name == "daqp"

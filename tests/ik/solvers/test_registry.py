"""The registry of box-QP backends (ifrecon/ik/solvers/__init__.py) and make_qp."""

import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from ifrecon.exceptions import BadParameter
from ifrecon.ik.solvers import SOLVERS, ActiveSetBoxQP, make_qp


def test_the_cli_offers_exactly_the_registered_solvers():
    from ifrecon.cli.common import SOLVER_NAMES
    from ifrecon.ik.solvers import DEFAULT_SOLVER, SOLVERS

    assert tuple(SOLVERS) == SOLVER_NAMES and SOLVER_NAMES[0] == DEFAULT_SOLVER


PACKAGES = {"osqp": "osqp", "active-set": "ifrecon.ik._ik", "daqp": "daqp", "quadprog": "quadprog",
            "proxqp": "proxsuite"}


@pytest.mark.parametrize("name", sorted(SOLVERS))
def test_make_qp_builds_the_registered_backend_of_each_name(name):
    pytest.importorskip(PACKAGES[name])
    qp = make_qp(name, 7)
    assert qp.name == name
    assert callable(qp.solve)


def test_active_set_is_registered_as_ifrecons_own_solver():
    assert isinstance(make_qp("active-set", 3), ActiveSetBoxQP)


def test_every_registered_backend_has_a_description_for_help():
    assert all(isinstance(text, str) and text for _, text in SOLVERS.values())


def test_an_unregistered_name_goes_to_qpsolvers_which_refuses_one_it_lacks():
    pytest.importorskip("qpsolvers")
    with pytest.raises(BadParameter, match="installed qpsolvers backend"):
        make_qp("gurobi-x", 7)

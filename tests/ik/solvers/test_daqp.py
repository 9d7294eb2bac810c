"""DAQP through its own API: exact minimisers, None where it cannot solve."""

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from ifrecon.ik.solvers import make_qp
from tests.ik.solvers.helpers import assert_finds_the_exact_box_minimiser


def test_daqp_finds_the_exact_box_minimiser():
    pytest.importorskip("daqp")
    # an exact active-set method: agrees with ifrecon's to rounding
    assert_finds_the_exact_box_minimiser("daqp", 1e-9)


def test_daqp_gives_none_for_an_indefinite_hessian():
    pytest.importorskip("daqp")
    qp = make_qp("daqp", 3)
    assert qp.solve(-np.eye(3), np.ones(3), -np.ones(3), np.ones(3)) is None


def test_daqp_gives_none_for_inconsistent_bounds():
    pytest.importorskip("daqp")
    qp = make_qp("daqp", 3)
    assert qp.solve(np.eye(3), np.ones(3), np.ones(3), -np.ones(3)) is None

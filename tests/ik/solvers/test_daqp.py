"""DAQP through its own API: exact minimisers, None where it cannot solve."""

import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from tests.ik.solvers.helpers import (
    INCONSISTENT,
    INDEFINITE,
    assert_finds_the_exact_box_minimiser,
    solves_to,
)


def test_daqp_finds_the_exact_box_minimiser():
    pytest.importorskip("daqp")
    # an exact active-set method: agrees with ifrecon's to rounding
    assert_finds_the_exact_box_minimiser("daqp", 1e-9)


def test_daqp_gives_none_for_an_indefinite_hessian():
    pytest.importorskip("daqp")
    assert solves_to("daqp", INDEFINITE) is None


def test_daqp_gives_none_for_inconsistent_bounds():
    pytest.importorskip("daqp")
    assert solves_to("daqp", INCONSISTENT) is None

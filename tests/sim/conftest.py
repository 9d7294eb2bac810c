"""Fixtures of the simulator tests."""

import pytest


@pytest.fixture
def results():
    """Hand-built results of peg-in-hole under both interfaces (see tests/sim/results.py)."""
    pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")
    from tests.sim.results import pair

    return [pair("peg-in-hole", "joystick"), pair("peg-in-hole", "sip-puff")]

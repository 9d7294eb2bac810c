"""ProxQP (proxsuite, dense) through its own API, set up once and warm-started."""

import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from tests.ik.solvers.helpers import (
    INDEFINITE,
    assert_exact_or_none_on_redundant_problems,
    assert_finds_the_exact_box_minimiser,
    solves_to,
)


def test_proxqp_finds_the_exact_box_minimiser():
    pytest.importorskip("proxsuite")
    # iterative, then polished on the active set its answer suggests: exact (unpolished,
    # with the preconditioner kept from the first problem, it is up to 0.09 off). At its
    # tolerance 1e-5 it leaves 12 of these 200 unrelated problems (no warm start helps) to
    # the exact fallback, 5 at 1e-7; of bench_ik's 2,114 IK steps, 6 either way
    assert_finds_the_exact_box_minimiser("proxqp", 1e-9, answered=185)


def test_proxqp_answers_the_ik_shaped_problems_exactly_or_not_at_all():
    # warm-started ProxQP reports "solved" for answers up to 0.05 off on these (eps 1e-7,
    # near-null self-motion direction); polished, each is exact or None (the exact fallback)
    pytest.importorskip("proxsuite")
    assert_exact_or_none_on_redundant_problems("proxqp", 240)


def test_proxqp_gives_none_for_an_indefinite_hessian():
    # ProxQP reports the stationary point (1, 1, 1), the maximiser, as solved
    pytest.importorskip("proxsuite")
    assert solves_to("proxqp", INDEFINITE) is None

import numpy as np
import pytest

quadprog = pytest.importorskip("quadprog", reason="the solvers extra (quadprog) is not installed")
pytest.importorskip("numba", reason="the robots extra (numba) is not installed")

from ifrecon.kinematics import quadprog_qp  # noqa: E402
from ifrecon.kinematics.quadprog_qp import QuadprogBoxQP  # noqa: E402


def _box_qps(n, count, seed):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        A = rng.normal(size=(n, n))
        H = A @ A.T + 1e-3 * np.eye(n)
        # bounds tight enough that most problems have several active
        yield H, rng.normal(size=n), -rng.uniform(0, 0.5, n), rng.uniform(0, 0.5, n)


def _reference(H, g, lo, hi):
    n = len(g)
    return quadprog.solve_qp(H, -g, np.hstack([np.eye(n), -np.eye(n)]), np.r_[lo, -hi], 0)[0]


def test_the_installed_quadprog_is_called_without_its_wrapper():
    # the installed release (pinned range in pyproject) has the routine's known signature
    assert QuadprogBoxQP(7).direct


@pytest.mark.parametrize("n", [3, 7, 9])
def test_the_direct_call_gives_solve_qps_answer_to_the_last_bit(n):
    qp = QuadprogBoxQP(n)
    for H, g, lo, hi in _box_qps(n, 200, seed=n):
        np.testing.assert_array_equal(qp.solve(H, g, lo, hi), _reference(H, g, lo, hi))


def test_inputs_are_not_modified():
    qp = QuadprogBoxQP(7)
    H, g, lo, hi = next(_box_qps(7, 1, seed=1))
    before = [v.copy() for v in (H, g, lo, hi)]
    qp.solve(H, g, lo, hi)
    for v, b in zip((H, g, lo, hi), before):
        np.testing.assert_array_equal(v, b)


def test_infeasible_bounds_and_an_indefinite_hessian_give_none():
    qp = QuadprogBoxQP(4)
    assert qp.solve(np.eye(4), np.zeros(4), np.ones(4), -np.ones(4)) is None
    assert qp.solve(-np.eye(4), np.zeros(4), -np.ones(4), np.ones(4)) is None
    # and the next well-posed problem is solved as usual
    np.testing.assert_allclose(qp.solve(np.eye(4), np.full(4, 2.0), -np.ones(4), np.ones(4)),
                               -np.ones(4))


@pytest.mark.parametrize("version", ["0.1.10", "0.2.0", "1.0", "0.1.x"])
def test_an_unknown_release_falls_back_to_solve_qp(monkeypatch, version):
    monkeypatch.setattr(quadprog_qp.metadata, "version", lambda name: version)
    assert quadprog_qp.quadprog_entry_point() is None
    qp = QuadprogBoxQP(7)
    assert not qp.direct
    for H, g, lo, hi in _box_qps(7, 20, seed=2):
        np.testing.assert_array_equal(qp.solve(H, g, lo, hi), _reference(H, g, lo, hi))


def test_versions_compare_as_numbers_not_strings(monkeypatch):
    # "0.1.9" > "0.1.11" as strings; as numbers 0.1.9 is older and outside the range
    monkeypatch.setattr(quadprog_qp.metadata, "version", lambda name: "0.1.9")
    assert quadprog_qp.quadprog_entry_point() is None
    monkeypatch.setattr(quadprog_qp.metadata, "version", lambda name: "0.1.14")
    assert quadprog_qp.quadprog_entry_point() is not None

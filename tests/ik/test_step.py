"""workspace.Step: a stage's phases on arrays taken once, and the polish fused into a step.

The IK stage steps through a Step; the module functions (prepare_step, integrate_answer, ...)
take every array at every call. On real xArm7 steps the two must give the same bits.
"""

import gc
import weakref

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from ifrecon.ik import workspace as W
from ifrecon.ik.solvers.polish import BAND, KKT_TOLERANCE, ROOM
from ifrecon.robot.model import pin


def _targets(pose, steps=300):
    """A curved 0.2 m sweep of the tool from ``pose``, turning 3.6 rad about world z."""
    for k in range(steps):
        s = k / 100
        yield pin.SE3(pin.exp3(np.array([0.0, 0.0, 1.2 * s])) @ pose.rotation,
                      pose.translation + np.array([0.1 * np.sin(s), 0.15 * s, -0.05 * s]))


def _reference_step(ik, target, dt):
    """One step of ``ik`` through the module functions and the backend's own ``solve``."""
    w, layout, iw, index, q, q_mid = ik.buffers()
    n = ik.robot.nv
    model = ik.robot.model
    rf = pin.ReferenceFrame
    J_mid = pin.computeFrameJacobian(model, model.createData(), q_mid, ik.fid, rf.LOCAL)
    singular = W.prepare_step(w, layout, n, J_mid, target.translation, target.rotation, dt)
    v = W.views(w, n)
    if ik.solver == "active-set":
        solved = W.integrate_exact(w, layout, n, iw, index, q, q_mid)
    else:
        x = ik.qp.solve(v[W.H], v[W.G], v[W.LO], v[W.HI])
        if x is None:
            W.integrate_exact(w, layout, n, iw, index, q, q_mid)
            solved = False
        else:
            solved = W.integrate_answer(w, layout, n, x, iw, index, q, q_mid) < 2
    J = pin.computeFrameJacobian(model, ik.data, q, ik.fid, rf.LOCAL_WORLD_ALIGNED)
    W.measure_step(w, layout, n, J, ik.pose.translation, ik.pose.rotation, target.translation,
                   target.rotation)
    return singular, solved


@pytest.mark.parametrize("solver", ["active-set", "proxqp", "osqp", "quadprog", "daqp"])
def test_a_stage_steps_as_the_module_functions_do_to_the_bit(xarm, solver):
    from ifrecon.ik.differential_ik import DifferentialIK

    if solver in ("proxqp", "quadprog", "daqp"):
        pytest.importorskip({"proxqp": "proxsuite"}.get(solver, solver),
                            reason="the solvers extra is not installed")
    fast = DifferentialIK(xarm, solver=solver)  # the robot's acceleration limits apply
    slow = DifferentialIK(xarm, solver=solver)
    refused = 0
    for target in _targets(fast.pose.copy()):
        fast.step(target, 0.01)
        singular, solved = _reference_step(slow, target, 0.01)
        assert fast.state.singular == singular and fast.state.solved == solved
        np.testing.assert_array_equal(fast.buffers()[0], slow.buffers()[0])  # every array
        np.testing.assert_array_equal(fast.q, slow.q)
        refused += not solved
    assert fast.state.position_error < 1e-6  # it tracked: the steps did real work
    if solver == "proxqp":
        assert refused  # the exact fallback after a refused polish was compared too


def _stage(jaco, H, g, lo, hi):
    """A Step on a buffer holding the box QP (H, g, lo, hi) at the Jaco2's home angles."""
    n = jaco.nv
    w = np.zeros(W.buffer_size(n))
    v = W.views(w, n)
    v[W.H][:], v[W.G][:], v[W.LO][:], v[W.HI][:], v[W.ANGLES][:] = H, g, lo, hi, jaco.home
    v[W.EIGVECS][:] = np.eye(6)
    w[W.INV_LENGTH] = 1 / 0.3
    lin_q, lin_a, cs_q, cs_a = jaco._lin_q, jaco._lin_a, jaco._cs_q, jaco._cs_a
    index = np.r_[len(lin_q), len(cs_q), lin_q, lin_a, cs_q, cs_a].astype(np.int64)
    q, q_mid = np.zeros(jaco.nq), np.zeros(jaco.nq)
    step = W.Step(w, W.layout(n), n, np.zeros(2 * n, dtype=np.int64), index, q, q_mid,
                  np.zeros(3), np.eye(3))
    return step, v, q


def test_a_polished_answer_on_the_right_bounds_is_the_exact_minimiser(jaco):
    n = jaco.nv
    d = np.r_[0.2, np.linspace(-0.05, 0.05, n - 1)]  # joint 0 wants 0.2, beyond hi = 0.1
    step, v, q = _stage(jaco, np.eye(n), -d, -0.1 * np.ones(n), 0.1 * np.ones(n))
    rough = np.r_[0.1 - 1e-8, d[1:] + 1e-7]  # an iterative solver's: near, not at, the answer
    assert step.integrate_polished(rough, BAND, ROOM, KKT_TOLERANCE) == 0
    np.testing.assert_array_equal(v[W.DQ], np.r_[0.1, d[1:]])
    np.testing.assert_allclose(q, jaco.q_of(jaco.home + v[W.DQ]), atol=1e-15)


def test_a_refused_answer_is_replaced_by_the_exact_solution(jaco):
    n = jaco.nv
    d = np.full(n, 0.05)  # inside the box: no bound is active at the minimiser
    step, v, _ = _stage(jaco, np.eye(n), -d, -0.1 * np.ones(n), 0.1 * np.ones(n))
    wrong = np.full(n, -0.1)  # on every lower bound, whose multipliers have the wrong sign
    assert step.integrate_polished(wrong, BAND, ROOM, KKT_TOLERANCE) == 3
    np.testing.assert_allclose(v[W.DQ], d, atol=1e-15)


def test_no_minimiser_no_step(jaco):
    n = jaco.nv
    step, v, _ = _stage(jaco, -np.eye(n), np.ones(n), -0.1 * np.ones(n), 0.1 * np.ones(n))
    assert step.integrate_polished(np.full(n, 0.1), BAND, ROOM, KKT_TOLERANCE) == 2
    assert (v[W.DQ] == 0).all()
    np.testing.assert_array_equal(v[W.ANGLES], jaco.home)


def test_a_step_holds_its_arrays_until_it_is_freed(jaco):
    n = jaco.nv
    d = np.linspace(0.01, -0.02, n)
    step, v, q = _stage(jaco, np.eye(n), -d, -np.ones(n), np.ones(n))
    buffer, config = weakref.ref(v[W.H].base), weakref.ref(q)
    del v, q
    gc.collect()
    assert buffer() is not None and config() is not None  # held by the step alone
    assert step.integrate_exact()
    # no prepare yet: the target is the held pose itself (p = 0, R = I), so no error
    step.measure(np.eye(6, n))
    out = W.views(buffer(), n)
    np.testing.assert_allclose(out[W.DQ], d, atol=1e-15)
    assert out[W.OUT][0] == 0.0 and out[W.OUT][1] == 0.0
    # J = [I 0], its translational rows scaled by 1/L: σ = 1/L three times, then 1
    np.testing.assert_allclose(out[W.SV], np.r_[np.full(3, 1 / 0.3), np.ones(3)], rtol=1e-12)
    del step, out
    gc.collect()
    assert buffer() is None and config() is None  # and released when it is freed


def test_a_step_refuses_what_its_phases_could_not_read(jaco, xarm):
    n = jaco.nv
    step, _, _ = _stage(jaco, np.eye(n), np.zeros(n), -np.ones(n), np.ones(n))
    with pytest.raises(ValueError, match="J_body"):
        step.prepare(np.zeros((6, n + 1)), np.zeros(3), np.eye(3), 0.01)
    with pytest.raises(ValueError, match="x"):
        step.integrate_answer(np.zeros(n - 1))
    with pytest.raises(TypeError, match="tp and tR"):
        step.measure(np.zeros((6, n)), np.zeros(3))
    with pytest.raises(TypeError, match="arguments"):
        step.integrate_exact(1)
    q = np.zeros(jaco.nq)
    args = (np.zeros(W.buffer_size(n)), W.layout(n), n, np.zeros(2 * n, dtype=np.int64))
    index = np.r_[len(jaco._lin_q), len(jaco._cs_q), jaco._lin_q, jaco._lin_a, jaco._cs_q,
                  jaco._cs_a].astype(np.int64)
    with pytest.raises(ValueError, match="R"):
        W.Step(*args, index, q, q.copy(), np.zeros(3), np.eye(4))
    with pytest.raises(ValueError, match="at least"):
        W.Step(np.zeros(10), *args[1:], index, q, q.copy(), np.zeros(3), np.eye(3))
    with pytest.raises(ValueError, match="index"):
        W.Step(*args, index, q[:-1], q.copy(), np.zeros(3), np.eye(3))

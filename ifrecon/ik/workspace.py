"""The IK step's working memory and the compiled phases of a step that run on it.

A :class:`~ifrecon.ik.differential_ik.DifferentialIK` keeps every array of its step in one float
buffer (and one int buffer), laid out by :func:`views`; :func:`layout` gives the compiled
phases (``ifrecon/ik/_ik.c``) the same offsets, so the layout has one definition, here. The
phases take the buffers instead of thirty separate arrays: a compiled call's cost grows with
its argument count, and a step makes four of them. Between the phases the IK stage calls
Pinocchio (the frame's Jacobian and placement) and, unless the exact solver is chosen, an
external QP solver.

Units: angles [rad], positions [m], ``dt`` [s]; Jacobians and errors are scaled as in
:mod:`ifrecon.ik.kernels`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ifrecon.ik import _ik

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

# scalar settings, in this order, in the float buffer's head
# (DT_NOW: the current step's interval [s], which the step's velocity is taken over)
INV_LENGTH, GAMMA, DAMPING, POSTURE_WEIGHT, DT_NOW, N_SCALARS = 0, 1, 2, 3, 4, 5
# positions of the arrays in the tuple `views` returns
(JAC, SV, POS, ROT, ERR, JT, JS, ES, H, G, LO, HI, DQ, PREVIOUS, P, A, A2, NULL, Y, WORK3,
 WORK6, OUT, QP_WORK, QP_RHS, ANGLES, MID, POSTURE, LO_LIMIT, HI_LIMIT, VMAX, EIGVECS,
 WORK6B, AMAX, VPREV) = range(34)


def sizes(n: int) -> tuple[int, ...]:
    """Lengths of the buffer's arrays, in the order of :func:`views`, for ``n`` joints."""
    return (6 * n, 6, 3, 9, 6, 6 * n, 6 * n, 6, n * n, n, n, n, n, n, 36, 36, 36, n * n,
            6 * n, 9, 36, 4, n * n, n, n, n, n, n, n, n, 36, 36, n, n)


def buffer_size(n: int) -> int:
    """Floats in the buffer of an arm with ``n`` joints."""
    return N_SCALARS + sum(sizes(n))


def layout(n: int) -> I64:
    """Offsets of the buffer's arrays (in the order of :func:`views`), then its size."""
    return np.cumsum((N_SCALARS, *sizes(n)), dtype=np.int64)


ROWS = {JAC: 6, ROT: 3, JT: 6, JS: 6, H: 0, P: 6, A: 6, A2: 6, NULL: 0, Y: 6, WORK3: 3,
        WORK6: 6, QP_WORK: 0, EIGVECS: 6, WORK6B: 6}  # 0: n rows


def views(w: F64, n: int) -> tuple[F64, ...]:
    """The named arrays of buffer ``w`` for ``n`` joints (views, no copies), in order.

    J (6, n) scaled world-aligned frame Jacobian; sv (6,) its singular values; p (3,), R
    (3, 3) the frame's pose; e (6,) task error; Jt, Js (6, n) task and JParse Jacobians;
    es (6,) JParse task; H (n, n), g, lo, hi (n,) the QP; dq, previous (n,) this and the
    last step; P, A, A2 (6, 6) log-Jacobian scratch; N (n, n) null-space projector; Y (6, n),
    work3 (3, 3), work6 (6, 6) scratch; out (4,) what a step measured; W (n, n), r (n,) the
    exact solver's scratch; angles (n,); mid, posture, lo_limit, hi_limit, vmax (n,) the
    arm's constants; V (6, 6) eigenvectors of J Jᵀ carried between steps, work6b (6, 6)
    scratch; amax (n,) the acceleration limits [rad/s²] (inf: none), vprev (n,) the last
    step's joint velocity [rad/s].
    """
    offsets = layout(n)
    out = []
    for k, size in enumerate(sizes(n)):
        flat = w[offsets[k]:offsets[k] + size]
        rows = ROWS.get(k)
        out.append(flat if rows is None else flat.reshape((rows or n, -1)))
    return tuple(out)


Step = _ik.Step
"""``Step(w, layout, n, iw, index, q, q_mid, p, R)``: the phases below on one stage's arrays.

It takes the buffer, its layout, the int scratch, the index, q and q_mid (as below) and the
frame's pose (p [m], R: Pinocchio's live views of its placement) once, checks them once and
holds them, so that a step's calls pass only what changes: ``prepare(J_body, tp, tR, dt)``,
``integrate_exact()``, ``integrate_answer(x)`` and ``measure(J_raw)`` (against the target of
the last ``prepare``; ``measure(J_raw, tp, tR)`` names another) do what the functions of
the same names do; ``integrate_polished(x, band, room, ktol)`` polishes an iterative
solver's answer on the buffer's QP (:func:`ifrecon.ik.solvers.polish.polished`, with its
constants) and takes it as ``integrate_answer`` does (0, 1 or 2), or, when the polish
refuses it, solves exactly (3; 2 when that fails too). Each call after a solver first
clears the vector registers' upper halves, which an AVX-512 solver may leave dirty (a
slower rest of the step otherwise; ``ifrecon/ik/_ik.c``).
"""

prepare_step = _ik.prepare_step
"""``prepare_step(w, layout, n, J_body, tp, tR, dt) -> bool``: the QP of a step.

Toward target (tp [m], tR) over ``dt`` [s] from the pose in the buffer, with the body
Jacobian ``J_body`` (6, n) at the step's midpoint; see :func:`ifrecon.ik.kernels.prepare`.
True when the JParse treatment applied.
"""

integrate_exact = _ik.integrate_exact
"""``integrate_exact(w, layout, n, iw, index, q, q_mid) -> bool``: solve exactly, take the step.

``iw`` is 2n ints of scratch; ``index`` holds [len(lin), len(cs), lin_q, lin_a, cs_q, cs_a]
(see :func:`ifrecon.ik.kernels.configuration`); q and q_mid (nq,) receive the configuration
and the next step's midpoint θ + Δθ/2. False when the solver failed (the step is Δθ = 0).
"""

integrate_answer = _ik.integrate_answer
"""``integrate_answer(w, layout, n, x, iw, index, q, q_mid) -> int``: take an answer Δθ [rad].

A solver's answer ``x`` is taken when it lies within the bounds (to 1e-9 rad); otherwise
clipping it would bend the tool's motion, so the QP is solved exactly. Returns 0 when ``x``
was taken, 1 when the exact solver replaced it, 2 when that failed too (Δθ = 0).
"""

measure_step = _ik.measure_step
"""``measure_step(w, layout, n, J_raw, p, R, tp, tR)``: store the pose and what it measures.

The frame's pose (p [m], R) and world-aligned Jacobian ``J_raw`` (6, n, unscaled); the
scaled Jacobian, its singular values (warm-started from the last ones) and the errors to the
target (tp [m], tR) go into the buffer (``out``: [position error [m], orientation error
[rad], σ_min/σ_max, ∏σᵢ]).
"""

"""The IK step's working memory and the compiled phases of a step that run on it.

A :class:`~ifrecon.ik.differential_ik.DifferentialIK` keeps every array of its step in one float
buffer (and one int buffer), laid out by :func:`views`. The phases below take the buffers
instead of thirty separate arrays: a compiled call's cost grows with its argument count
(about 0.1 µs per array), and a step makes five of them. Between the phases the IK stage
calls Pinocchio (the frame's Jacobian and placement) and, unless the exact solver is chosen,
an external QP solver.

Units: angles [rad], positions [m], ``dt`` [s]; Jacobians and errors are scaled as in
:mod:`ifrecon.ik.kernels`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ifrecon.ik.kernels import (
    SOLVED,
    box_qp,
    configuration,
    integrate,
    measure,
    njit,
    prepare,
)

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

# scalar settings, in this order, in the float buffer's head
INV_LENGTH, GAMMA, DAMPING, POSTURE_WEIGHT, N_SCALARS = 0, 1, 2, 3, 4
# positions of the arrays in the tuple `views` returns
(JAC, SV, POS, ROT, ERR, JT, JS, ES, H, G, LO, HI, DQ, PREVIOUS, P, A, A2, NULL, Y, WORK3,
 WORK6, OUT, QP_WORK, QP_RHS, ANGLES, MID, POSTURE, LO_LIMIT, HI_LIMIT, VMAX, EIGVECS,
 WORK6B) = range(32)


@njit(cache=True, nogil=True)
def sizes(n: int) -> tuple[int, ...]:
    """Lengths of the buffer's arrays, in the order of :func:`views`, for ``n`` joints."""
    return (6 * n, 6, 3, 9, 6, 6 * n, 6 * n, 6, n * n, n, n, n, n, n, 36, 36, 36, n * n,
            6 * n, 9, 36, 4, n * n, n, n, n, n, n, n, n, 36, 36)


def buffer_size(n: int) -> int:
    """Floats in the buffer of an arm with ``n`` joints."""
    return N_SCALARS + sum(sizes(n))


@njit(cache=True, nogil=True, inline="always")
def _offset(n: int, k: int) -> int:
    s = sizes(n)
    o = N_SCALARS
    for i in range(k):
        o += s[i]
    return o


@njit(cache=True, nogil=True, inline="always")
def vec(w: F64, n: int, k: int) -> F64:
    """Array number ``k`` of buffer ``w`` (``n`` joints), flat."""
    o = _offset(n, k)
    return w[o:o + sizes(n)[k]]


@njit(cache=True, nogil=True, inline="always")
def mat(w: F64, n: int, k: int, rows: int) -> F64:
    """Array number ``k`` of buffer ``w`` (``n`` joints) as a matrix of ``rows`` rows."""
    o = _offset(n, k)
    size = sizes(n)[k]
    return w[o:o + size].reshape((rows, size // rows))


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
    scratch. The compiled phases reach them through :func:`vec` and :func:`mat`.
    """
    out = []
    for k in range(len(sizes(n))):
        o = N_SCALARS + sum(sizes(n)[:k])
        flat = w[o:o + sizes(n)[k]]
        rows = ROWS.get(k)
        out.append(flat if rows is None else flat.reshape((rows or n, -1)))
    return tuple(out)


@njit(cache=True, nogil=True)
def _index(index: I64) -> tuple[I64, I64, I64, I64]:
    nl, nc = index[0], index[1]
    o = 2
    lin_q = index[o:o + nl]
    lin_a = index[o + nl:o + 2 * nl]
    cs_q = index[o + 2 * nl:o + 2 * nl + nc]
    cs_a = index[o + 2 * nl + nc:o + 2 * nl + 2 * nc]
    return lin_q, lin_a, cs_q, cs_a


@njit(cache=True, nogil=True)
def prepare_step(w: F64, n: int, J_body: F64, tp: F64, tR: F64, dt: float) -> bool:
    """Build the QP of a step toward target (tp [m], tR) over ``dt`` [s]; see ``prepare``.

    Returns:
        True when the JParse treatment applied.
    """
    return prepare(J_body, vec(w, n, SV), vec(w, n, POS), mat(w, n, ROT, 3), tp, tR,
                   w[INV_LENGTH], w[GAMMA], w[DAMPING], w[POSTURE_WEIGHT],
                   vec(w, n, POSTURE), vec(w, n, MID), vec(w, n, ANGLES), vec(w, n, LO_LIMIT),
                   vec(w, n, HI_LIMIT), vec(w, n, VMAX), dt, vec(w, n, ERR),
                   mat(w, n, JT, 6), mat(w, n, JS, 6), vec(w, n, ES), mat(w, n, H, n),
                   vec(w, n, G), vec(w, n, LO), vec(w, n, HI), mat(w, n, P, 6),
                   mat(w, n, A, 6), mat(w, n, A2, 6), mat(w, n, NULL, n), mat(w, n, Y, 6),
                   mat(w, n, WORK3, 3))


@njit(cache=True, nogil=True)
def _solve_exact(w: F64, n: int, iw: I64) -> bool:
    return box_qp(mat(w, n, H, n), vec(w, n, G), vec(w, n, LO), vec(w, n, HI),
                  vec(w, n, DQ), iw[:n], mat(w, n, QP_WORK, n), vec(w, n, QP_RHS), iw[n:],
                  50) == SOLVED


@njit(cache=True, nogil=True)
def _integrate(w: F64, n: int, index: I64, q: F64, q_mid: F64) -> None:
    """Take the step dq: clip, add to the angles, write ``q`` and the next ``q_mid``.

    ``q_mid`` is the configuration of the next step's predicted midpoint θ + Δθ/2.
    """
    lin_q, lin_a, cs_q, cs_a = _index(index)
    angles, dq = vec(w, n, ANGLES), vec(w, n, DQ)
    integrate(dq, vec(w, n, LO), vec(w, n, HI), angles, vec(w, n, PREVIOUS), q, lin_q,
              lin_a, cs_q, cs_a)
    configuration(angles, dq, 0.5, q_mid, lin_q, lin_a, cs_q, cs_a)


@njit(cache=True, nogil=True)
def integrate_exact(w: F64, n: int, iw: I64, index: I64, q: F64, q_mid: F64) -> bool:
    """Solve the step's QP exactly (``iw``: 2n ints of scratch) and take the step.

    ``index`` holds [len(lin), len(cs), lin_q, lin_a, cs_q, cs_a] (see ``configuration``).

    Returns:
        False when the solver failed (the step is then Δθ = 0).
    """
    ok = _solve_exact(w, n, iw)
    if not ok:
        vec(w, n, DQ)[:] = 0.0
    _integrate(w, n, index, q, q_mid)
    return ok


@njit(cache=True, nogil=True)
def integrate_answer(w: F64, n: int, x: F64, iw: I64, index: I64, q: F64,
                     q_mid: F64) -> int:
    """Take a solver's answer ``x`` as the step when it lies within the bounds (to 1e-9 rad).

    Otherwise clipping it would bend the tool's motion, so the QP is solved exactly.

    Returns:
        0 when ``x`` was taken, 1 when the exact solver replaced it, 2 when that failed too.
    """
    lo, hi, dq = vec(w, n, LO), vec(w, n, HI), vec(w, n, DQ)
    inside = True
    for i in range(n):
        if x[i] < lo[i] - 1e-9 or x[i] > hi[i] + 1e-9:
            inside = False
    status = 0
    if inside:
        dq[:] = x
    elif _solve_exact(w, n, iw):
        status = 1
    else:
        dq[:] = 0.0
        status = 2
    _integrate(w, n, index, q, q_mid)
    return status


@njit(cache=True, nogil=True)
def measure_step(w: F64, n: int, J_raw: F64, p: F64, R: F64, tp: F64, tR: F64) -> None:
    """Store the new pose and scaled Jacobian, their singular values and the errors."""
    pos, rot = vec(w, n, POS), mat(w, n, ROT, 3)
    pos[:] = p
    rot[:, :] = R
    measure(J_raw, pos, rot, tp, tR, w[INV_LENGTH], mat(w, n, JAC, 6), vec(w, n, SV),
            vec(w, n, ERR), vec(w, n, OUT), mat(w, n, WORK3, 3), mat(w, n, EIGVECS, 6),
            mat(w, n, WORK6, 6), mat(w, n, WORK6B, 6))

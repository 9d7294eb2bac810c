"""Exact answers from iterative QP solvers: solve again on the active set their answer suggests.

An iterative solver (OSQP, ProxQP, most qpsolvers backends) stops when its residuals fall
below a tolerance ε. On the IK's box QPs that is not enough: their Hessian has a near-null
direction (a redundant arm's self-motion, eigenvalue ~1e-4 of the largest), along which a
dual residual of ε leaves the answer ε/λ_min off the minimiser. Measured on 300 random
7-variable box QPs of that structure, warm-started ProxQP at ε = 1e-7 reported "solved" for
answers up to 0.05 rad from the exact minimiser in 30 of them.

:func:`polished` turns such an answer into the exact minimiser, or into None: the bounds the
answer sits on (within :data:`BAND`) are taken as the active set (failing that, also those
it stopped just short of, with its gradient pushing toward them), the free variables are
solved for exactly, and the result is accepted only if it satisfies the optimality (KKT)
conditions of the whole problem: within the box, and every active bound's multiplier of the
right sign (for a positive-definite Hessian, the unique minimiser). A wrong guess, or a
Hessian that is not positive definite (the exact solver's condition), gives None, which
the IK stage answers with its exact fallback. This is the idea of OSQP's own "solution
polishing" (Stellato et al. 2020, §5.2), with a stricter acceptance test.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]

BAND = 1e-6
"""A variable within this distance [units of x] of a bound counts as on it."""

KKT_TOLERANCE = 1e-9
"""Relative tolerance [1] of the optimality test (the scale is ‖g‖∞ + ‖H‖∞ ‖x‖∞ + 1)."""


def polished(H: F64, g: F64, lo: F64, hi: F64, x: F64) -> F64 | None:
    """The exact minimiser of ½xᵀHx + gᵀx on lo ≤ x ≤ hi on the active set ``x`` suggests.

    Args:
        H: Hessian (n, n), symmetric.
        g: Linear term (n,).
        lo: Lower bounds (n,).
        hi: Upper bounds (n,).
        x: An approximate minimiser (n,) from an iterative solver.

    Returns:
        A new array (n,) satisfying the KKT conditions to :data:`KKT_TOLERANCE`, or None when
        the active set ``x`` suggests is not the minimiser's or H is not positive definite
        on its free variables.
    """
    H, g, lo, hi = (np.asarray(v, dtype=float) for v in (H, g, lo, hi))
    x = np.asarray(x, dtype=float)
    if not np.isfinite(x).all() or (lo > hi).any():
        return None
    try:  # the exact solver's condition: H positive definite (a unique minimiser)
        np.linalg.cholesky(H)
    except np.linalg.LinAlgError:
        return None
    grad = H @ x + g
    room = 1e-3 * (hi - lo)
    # first the bounds x sits on; then also those it is near and its gradient pushes it
    # toward (an answer stopped short of a bound by its tolerance)
    for at_lo, at_hi in ((x - lo <= BAND, hi - x <= BAND),
                         ((x - lo <= BAND) | ((x - lo <= room) & (grad > 0)),
                          (hi - x <= BAND) | ((hi - x <= room) & (grad < 0)))):
        out = _on(H, g, lo, hi, x, at_lo, at_hi & ~at_lo)
        if out is not None:
            return out
    return None


def _on(H: F64, g: F64, lo: F64, hi: F64, x: F64, at_lo: NDArray[np.bool_],
        at_hi: NDArray[np.bool_]) -> F64 | None:
    """The minimiser with the bounds ``at_lo``/``at_hi`` active, or None.

    None when it breaks the KKT conditions: outside the box, or a multiplier of the wrong sign.
    """
    free = ~(at_lo | at_hi)
    out = np.where(at_lo, lo, np.where(at_hi, hi, x))
    if free.any():
        fixed = ~free
        rhs = -(g[free] + H[np.ix_(free, fixed)] @ out[fixed])
        out[free] = np.linalg.solve(H[np.ix_(free, free)], rhs)
    scale = 1.0 + float(np.abs(g).max(initial=0.0)) + \
        float(np.abs(H).sum(axis=1).max(initial=0.0)) * float(np.abs(out).max(initial=0.0))
    tol = KKT_TOLERANCE * scale
    grad = H @ out + g
    slack = KKT_TOLERANCE * (1.0 + np.maximum(np.abs(lo), np.abs(hi)))
    inside = bool(((out >= lo - slack) & (out <= hi + slack)).all())
    if not inside or (grad[at_lo] < -tol).any() or (grad[at_hi] > tol).any():
        return None
    clipped: F64 = np.clip(out, lo, hi)
    return clipped

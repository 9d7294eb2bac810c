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

from ifrecon.ik import _ik

F64 = NDArray[np.float64]

BAND = 1e-6
"""A variable within this distance [units of x] of a bound counts as on it."""

ROOM = 1e-3
"""The second guess also takes a bound within this share [1] of the box's width that the
answer's gradient pushes it toward."""

KKT_TOLERANCE = 1e-9
"""Relative tolerance [1] of the optimality test (the scale is ‖g‖∞ + ‖H‖∞ ‖x‖∞ + 1)."""


def polished(H: F64, g: F64, lo: F64, hi: F64, x: F64) -> F64 | None:
    """The exact minimiser of ½xᵀHx + gᵀx on lo ≤ x ≤ hi on the active set ``x`` suggests.

    Compiled (``_ik.polish``): about a microsecond for the IK's 7 variables.

    Args:
        H: Hessian (n, n), symmetric.
        g: Linear term (n,).
        lo: Lower bounds (n,).
        hi: Upper bounds (n,).
        x: An approximate minimiser (n,) from an iterative solver.

    Returns:
        A new array (n,) satisfying the KKT conditions to :data:`KKT_TOLERANCE`, or None when
        neither guess of the active set is the minimiser's or H is not positive definite.
    """
    f64 = np.ascontiguousarray
    out = np.empty(len(g))
    status = _ik.polish(f64(H, dtype=float), f64(g, dtype=float), f64(lo, dtype=float),
                        f64(hi, dtype=float), f64(x, dtype=float), out, BAND, ROOM,
                        KKT_TOLERANCE)
    return out if status == _ik.SOLVED else None

"""ifrecon's exact compiled active-set solver for small box QPs (also every backend's fallback)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ifrecon.ik.kernels import SOLVED, box_qp

F64 = NDArray[np.float64]


def box_qp_active_set(H: F64, g: F64, lo: F64, hi: F64, max_iter: int = 50) -> F64 | None:
    """Exact minimiser of ½xᵀHx + gᵀx on lo ≤ x ≤ hi for small positive-definite H.

    A primal active-set method (:func:`ifrecon.ik.kernels.box_qp`, compiled):
    solve with the active bounds fixed, add the most violated bound, release a bound whose
    multiplier has the wrong sign, repeat. Exact where an iterative solver gives up (OSQP
    can stall when a bound is active and H is ill conditioned).

    Returns:
        The minimiser, or None when H is not positive definite.
    """
    n = len(g)
    H, g, lo, hi = (np.ascontiguousarray(v, dtype=float) for v in (H, g, lo, hi))
    x = np.zeros(n)
    status = box_qp(H, g, lo, hi, x, max_iter)
    return x if status == SOLVED else None


class ActiveSetBoxQP:
    """ifrecon's exact compiled active-set solver (:func:`box_qp_active_set`)."""

    name = "active-set"

    def solve(self, H: F64, g: F64, lo: F64, hi: F64) -> F64 | None:
        """Solve exactly."""
        return box_qp_active_set(H, g, lo, hi)

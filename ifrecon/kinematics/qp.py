"""Box-constrained QP backends for the differential-IK step: min ½xᵀHx + gᵀx, lo ≤ x ≤ hi.

``osqp`` (default) uses OSQP's own API: the solver is set up once, then each step only
updates H's values, g and the bounds, and starts warm from the previous solution. Any other
name is a qpsolvers backend (``daqp``, ``proxqp``, ``quadprog``…), called through
``qpsolvers.solve_qp`` for comparison.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from ifrecon.exceptions import BadParameter, MissingDependency

F64 = NDArray[np.float64]


class BoxQP(Protocol):
    """A reusable solver for one problem size."""

    name: str

    def solve(self, H: F64, g: F64, lo: F64, hi: F64) -> F64 | None:
        """The minimiser, or None when the solver fails."""
        ...


class OsqpBoxQP:
    """OSQP through its native API, set up once, updated and warm-started every step."""

    name = "osqp"

    def __init__(self, n: int) -> None:
        try:
            import osqp
            from scipy import sparse
        except ImportError as err:
            raise MissingDependency("the osqp IK solver", "robots") from err
        self._rows, self._cols = np.triu_indices(n)
        pattern = sparse.csc_matrix(np.triu(np.ones((n, n))))
        # csc order of the upper triangle: column-major, rows ascending within a column
        order = np.lexsort((self._rows, self._cols))
        self._rows, self._cols = self._rows[order], self._cols[order]
        self._solver = osqp.OSQP()
        self._solver.setup(
            P=pattern, q=np.zeros(n), A=sparse.identity(n, format="csc"), l=-np.ones(n),
            u=np.ones(n), verbose=False, warm_starting=True, polishing=False,
            eps_abs=1e-7, eps_rel=1e-7, max_iter=4000, check_termination=10,
        )
        self._ok = ("solved",)  # an inaccurate answer goes to the exact fallback instead

    def solve(self, H: F64, g: F64, lo: F64, hi: F64) -> F64 | None:
        """Update the problem's numbers and solve it."""
        self._solver.update(Px=H[self._rows, self._cols], q=g, l=lo, u=hi)
        res = self._solver.solve(raise_error=False)
        if res.info.status not in self._ok:
            return None
        out: F64 = res.x
        return out


class QpsolversBoxQP:
    """Any backend of qpsolvers (a new problem every call)."""

    def __init__(self, name: str) -> None:
        try:
            import qpsolvers
        except ImportError as err:
            raise MissingDependency("qpsolvers IK backends", "robots") from err
        if name not in qpsolvers.available_solvers:
            raise BadParameter("solver", name, "osqp or an installed qpsolvers backend: "
                               f"{', '.join(sorted(qpsolvers.available_solvers))}")
        self.name = name
        self._solve = qpsolvers.solve_qp

    def solve(self, H: F64, g: F64, lo: F64, hi: F64) -> F64 | None:
        """Solve with qpsolvers."""
        x = self._solve(H, g, lb=lo, ub=hi, solver=self.name)
        return None if x is None else np.asarray(x, dtype=float)


class ActiveSetBoxQP:
    """ifrecon's exact primal active-set solver (:func:`box_qp_active_set`)."""

    name = "active-set"

    def solve(self, H: F64, g: F64, lo: F64, hi: F64) -> F64 | None:
        """Solve exactly."""
        return box_qp_active_set(H, g, lo, hi)


def make_qp(solver: str, n: int) -> BoxQP:
    """The backend named ``solver`` for problems of ``n`` variables.

    ``"osqp"`` (native API, the default), ``"active-set"`` (exact, small problems) or any
    qpsolvers backend name.
    """
    if solver == "osqp":
        return OsqpBoxQP(n)
    if solver == "active-set":
        return ActiveSetBoxQP()
    return QpsolversBoxQP(solver)


def box_qp_active_set(H: F64, g: F64, lo: F64, hi: F64, max_iter: int = 50) -> F64:
    """Exact minimiser of ½xᵀHx + gᵀx on lo ≤ x ≤ hi for small positive-definite H.

    A primal active-set method: solve with the active bounds fixed, add the most violated
    bound, release a bound whose multiplier has the wrong sign, repeat. Used where an
    iterative solver gives up (OSQP can stall when a bound is active and H is ill
    conditioned).
    """
    n = len(g)
    at = np.zeros(n, dtype=np.int8)  # -1 at lower, +1 at upper, 0 free
    x = np.clip(np.linalg.solve(H, -g), lo, hi)
    for _ in range(max_iter):
        free = at == 0
        x = np.where(at < 0, lo, np.where(at > 0, hi, 0.0))
        if free.any():
            rhs = -(g[free] + H[np.ix_(free, ~free)] @ x[~free])
            x[free] = np.linalg.solve(H[np.ix_(free, free)], rhs)
        over = free & ((x < lo - 1e-12) | (x > hi + 1e-12))
        if over.any():
            viol = np.where(x < lo, lo - x, x - hi) * over
            k = int(np.argmax(viol))
            at[k] = -1 if x[k] < lo[k] else 1
            continue
        grad = H @ x + g  # multipliers of the active bounds
        wrong = ((at < 0) & (grad < -1e-12)) | ((at > 0) & (grad > 1e-12))
        if not wrong.any():
            break
        at[int(np.argmax(np.abs(grad) * wrong))] = 0
    out: F64 = np.clip(x, lo, hi)
    return out

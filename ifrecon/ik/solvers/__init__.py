"""Box-constrained QP backends for the differential-IK step: min ½xᵀHx + gᵀx, lo ≤ x ≤ hi.

``osqp`` (default) uses OSQP's own API: the solver is set up once, then each step only
updates H's values, g and the bounds, and starts warm from the previous solution.
``daqp`` and ``proxqp`` are called through their own APIs too (proxqp set up once and
warm-started), ``quadprog`` through its public ``solve_qp`` with the bound rows built once;
``active-set`` is ifrecon's exact compiled solver, and any other name is a qpsolvers backend
called through ``qpsolvers.solve_qp``. Every backend goes through its package's public API.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from ifrecon.exceptions import BadParameter, MissingDependency
from ifrecon.ik.kernels import SOLVED, box_qp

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


class DaqpBoxQP:
    """DAQP through its own API (simple bounds only, no constraint rows)."""

    name = "daqp"

    def __init__(self, n: int) -> None:
        try:
            import daqp
        except ImportError as err:
            raise MissingDependency("the daqp IK solver", "solvers") from err
        self._solve = daqp.solve
        self._A = np.zeros((0, n))
        self._sense = np.zeros(n, dtype=np.int32)

    def solve(self, H: F64, g: F64, lo: F64, hi: F64) -> F64 | None:
        """Solve; None unless DAQP reports an optimum."""
        x, _, flag, _ = self._solve(H, g, self._A, hi, lo, self._sense)
        return np.asarray(x, dtype=float) if flag in (1, 2) else None


class QuadprogBoxQP:
    """quadprog (Goldfarb–Idnani) through its public ``solve_qp``.

    quadprog takes only inequality rows Cᵀx ≥ b, so the box becomes the 2n rows [I, −I] with
    b = [lo, −hi]; C is built once.
    """

    name = "quadprog"

    def __init__(self, n: int) -> None:
        try:
            import quadprog
        except ImportError as err:
            raise MissingDependency("the quadprog IK solver", "solvers") from err
        self._solve = quadprog.solve_qp
        self._C = np.hstack([np.eye(n), -np.eye(n)])
        self._b = np.zeros(2 * n)

    def solve(self, H: F64, g: F64, lo: F64, hi: F64) -> F64 | None:
        """Solve; None when H is not positive definite or the bounds are inconsistent."""
        n = len(g)
        self._b[:n], self._b[n:] = lo, -hi
        try:
            x = self._solve(H, -g, self._C, self._b, 0)[0]
        except ValueError:  # "matrix G is not positive definite" / "constraints inconsistent"
            return None
        return np.asarray(x, dtype=float)


class ProxqpBoxQP:
    """ProxQP (proxsuite, dense) set up once with box constraints, warm-started each step."""

    name = "proxqp"

    def __init__(self, n: int) -> None:
        try:
            from proxsuite import proxqp
        except ImportError as err:
            raise MissingDependency("the proxqp IK solver", "solvers") from err
        self._qp = proxqp.dense.QP(n, 0, 0, True)
        st = self._qp.settings
        st.eps_abs, st.eps_rel, st.verbose = 1e-7, 0.0, False
        st.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        self._qp.init(np.eye(n), np.zeros(n), None, None, None, None, None,
                      -np.ones(n), np.ones(n))
        self._ok = proxqp.QPSolverOutput.PROXQP_SOLVED
        # live views of the solver's results, which every solve() updates in place
        self._info, self._x = self._qp.results.info, self._qp.results.x
        self._update, self._solve = self._qp.update, self._qp.solve

    def solve(self, H: F64, g: F64, lo: F64, hi: F64) -> F64 | None:
        """Update the problem's numbers and solve it.

        The answer is a view of the solver's result (its next warm start): read, don't write.
        """
        # The preconditioner must follow H: kept from the first problem, proxqp reported
        # "solved" for answers 0.09 off the exact minimiser (tests/test_qp.py).
        self._update(H=H, g=g, l_box=lo, u_box=hi, update_preconditioner=True)
        self._solve()
        if self._info.status != self._ok:
            return None
        return self._x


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
    """ifrecon's exact compiled active-set solver (:func:`box_qp_active_set`)."""

    name = "active-set"

    def solve(self, H: F64, g: F64, lo: F64, hi: F64) -> F64 | None:
        """Solve exactly."""
        return box_qp_active_set(H, g, lo, hi)


def make_qp(solver: str, n: int) -> BoxQP:
    """The backend named ``solver`` for problems of ``n`` variables.

    ``"osqp"`` (native API, the default), ``"active-set"`` (exact, small problems),
    ``"daqp"``, ``"quadprog"``, ``"proxqp"`` (native APIs) or any qpsolvers backend name.
    """
    if solver == "osqp":
        return OsqpBoxQP(n)
    native: dict[str, type[DaqpBoxQP | QuadprogBoxQP | ProxqpBoxQP]] = {
        "daqp": DaqpBoxQP, "quadprog": QuadprogBoxQP, "proxqp": ProxqpBoxQP}
    if solver == "active-set":
        return ActiveSetBoxQP()
    if solver in native:
        return native[solver](n)
    return QpsolversBoxQP(solver)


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
    status = box_qp(H, g, lo, hi, x, np.zeros(n, dtype=np.int64), np.zeros((n, n)),
                    np.zeros(n), np.zeros(n, dtype=np.int64), max_iter)
    return x if status == SOLVED else None

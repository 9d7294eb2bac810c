"""quadprog (Goldfarb–Idnani) through its public ``solve_qp``."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ifrecon.exceptions import MissingDependency

F64 = NDArray[np.float64]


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

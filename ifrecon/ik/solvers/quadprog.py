"""quadprog (Goldfarb–Idnani) through its public ``solve_qp``."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ifrecon.exceptions import MissingDependency
from ifrecon.ik import _ik

F64 = NDArray[np.float64]


class QuadprogBoxQP:
    """quadprog (Goldfarb–Idnani) through its public ``solve_qp``.

    quadprog takes only inequality rows Cᵀx ≥ b, so the box becomes the 2n rows [I, −I] with
    b = [lo, −hi]; C is built once, and its linear term a = −g and b are written in one
    compiled call (``_ik.quadprog_terms``: two NumPy negations and two slice assignments cost
    about a twentieth of an IK step).
    """

    name = "quadprog"

    def __init__(self, n: int) -> None:
        try:
            import quadprog
        except ImportError as err:
            raise MissingDependency("the quadprog IK solver", "solvers") from err
        self._solve = quadprog.solve_qp
        self._C = np.hstack([np.eye(n), -np.eye(n)])
        self._a, self._b = np.zeros(n), np.zeros(2 * n)
        self._terms = _ik.quadprog_terms

    def solve(self, H: F64, g: F64, lo: F64, hi: F64) -> F64 | None:
        """Solve; None when H is not positive definite or the bounds are inconsistent.

        H, g, lo and hi are float64 arrays (any strides).
        """
        self._terms(g, lo, hi, self._a, self._b)
        try:
            x: F64 = self._solve(H, self._a, self._C, self._b, 0)[0]
        except ValueError:  # "matrix G is not positive definite" / "constraints inconsistent"
            return None
        return x  # a new float64 array (quadprog's np.asarray of its solution)

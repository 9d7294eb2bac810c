"""OSQP through its own API: set up once, then updated and warm-started every step."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ifrecon.exceptions import MissingDependency
from ifrecon.ik.solvers.polish import polished

F64 = NDArray[np.float64]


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

    def unpolished(self, H: F64, g: F64, lo: F64, hi: F64) -> F64 | None:
        """Update the problem's numbers and solve it: OSQP's own answer, or None.

        :meth:`solve` polishes it (the IK stage does so in the call that takes the step).
        """
        self._solver.update(Px=H[self._rows, self._cols], q=g, l=lo, u=hi)
        res = self._solver.solve(raise_error=False)
        return res.x if res.info.status in self._ok else None

    def solve(self, H: F64, g: F64, lo: F64, hi: F64) -> F64 | None:
        """Update the problem's numbers, solve it and polish the answer (:mod:`.polish`)."""
        x = self.unpolished(H, g, lo, hi)
        return None if x is None else polished(H, g, lo, hi, x)

"""Any other backend of qpsolvers, by name (a new problem every call)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ifrecon.exceptions import BadParameter, MissingDependency
from ifrecon.ik.solvers.polish import polished

F64 = NDArray[np.float64]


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

    def unpolished(self, H: F64, g: F64, lo: F64, hi: F64) -> F64 | None:
        """Solve with qpsolvers: the backend's own answer, or None.

        :meth:`solve` polishes it (the IK stage does so in the call that takes the step).
        """
        x = self._solve(H, g, lb=lo, ub=hi, solver=self.name)
        return None if x is None else np.asarray(x, dtype=float)

    def solve(self, H: F64, g: F64, lo: F64, hi: F64) -> F64 | None:
        """Solve with qpsolvers and polish the answer (:mod:`.polish`: many are iterative)."""
        x = self.unpolished(H, g, lo, hi)
        return None if x is None else polished(H, g, lo, hi, x)

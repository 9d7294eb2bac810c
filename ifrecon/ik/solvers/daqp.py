"""DAQP through its own API (simple bounds only, no constraint rows)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ifrecon.exceptions import MissingDependency

F64 = NDArray[np.float64]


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

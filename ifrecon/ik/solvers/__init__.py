"""The IK step's box-QP backends, one a file, and the registry the CLI's choices read.

Every backend solves min ½xᵀHx + gᵀx subject to lo ≤ x ≤ hi through its package's public API:
``active-set`` (default), ifrecon's exact compiled solver, the fastest (a whole trajectory
runs in one compiled loop, :mod:`ifrecon.ik.path_tracking`); ``osqp`` set up once, then
updated and warm-started; ``daqp``; ``quadprog``; ``proxqp`` set up once and warm-started.
Any other name is a qpsolvers backend. To add a backend: a file here with a class that has
``name`` and ``solve(H, g, lo, hi) -> x | None`` and a constructor taking the problem size,
and one line in :data:`SOLVERS`. An iterative backend, whose ``solve`` polishes its answer
(:mod:`.polish`), also offers ``unpolished(H, g, lo, hi) -> x | None``, the answer before the
polish, which the IK stage polishes in the compiled call that takes the step.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from ifrecon.ik.solvers.active_set import ActiveSetBoxQP, box_qp_active_set
from ifrecon.ik.solvers.daqp import DaqpBoxQP
from ifrecon.ik.solvers.osqp import OsqpBoxQP
from ifrecon.ik.solvers.proxqp import ProxqpBoxQP
from ifrecon.ik.solvers.qpsolvers_any import QpsolversBoxQP
from ifrecon.ik.solvers.quadprog import QuadprogBoxQP

F64 = NDArray[np.float64]


class BoxQP(Protocol):
    """A reusable solver for one problem size."""

    name: str

    def solve(self, H: F64, g: F64, lo: F64, hi: F64) -> F64 | None:
        """The minimiser, or None when the solver fails."""
        ...


SOLVERS: dict[str, tuple[Callable[[int], BoxQP], str]] = {
    "active-set": (lambda n: ActiveSetBoxQP(), "ifrecon's exact compiled active-set solver "
                   "(default, the fastest)"),
    "osqp": (OsqpBoxQP, "OSQP, native API, warm-started"),
    "daqp": (DaqpBoxQP, "DAQP (solvers extra)"),
    "quadprog": (QuadprogBoxQP, "quadprog, Goldfarb-Idnani (solvers extra)"),
    "proxqp": (ProxqpBoxQP, "ProxQP from proxsuite (solvers extra)"),
}
"""Backends by name, each with a one-line description for ``--help``."""

DEFAULT_SOLVER = "active-set"


def make_qp(solver: str, n: int) -> BoxQP:
    """The backend named ``solver`` for problems of ``n`` variables (see :data:`SOLVERS`)."""
    if solver in SOLVERS:
        return SOLVERS[solver][0](n)
    return QpsolversBoxQP(solver)


__all__ = ["DEFAULT_SOLVER", "SOLVERS", "ActiveSetBoxQP", "BoxQP", "DaqpBoxQP", "OsqpBoxQP",
           "ProxqpBoxQP", "QpsolversBoxQP", "QuadprogBoxQP", "box_qp_active_set", "make_qp"]

"""ProxQP (proxsuite, dense) through its own API, set up once and warm-started."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ifrecon.exceptions import MissingDependency
from ifrecon.ik.solvers.polish import polished

F64 = NDArray[np.float64]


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
        # The polish (below) makes the answer exact, so ProxQP need only find the bounds that
        # are active: at its default 1e-5 (not 1e-7) it takes 0.46 iterations a step against
        # 0.88 on bench_ik's 2,114 IK problems, 16-17 µs a solve against 20-21, and hands
        # the exact fallback the same 6 (at 1e-4: 15 µs, but 14 fallbacks).
        st.eps_abs, st.eps_rel, st.verbose = 1e-5, 0.0, False
        st.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        self._qp.init(np.eye(n), np.zeros(n), None, None, None, None, None,
                      -np.ones(n), np.ones(n))
        self._ok = proxqp.QPSolverOutput.PROXQP_SOLVED
        # live views of the solver's results, which every solve() updates in place
        self._info, self._x = self._qp.results.info, self._qp.results.x
        self._update, self._solve = self._qp.update, self._qp.solve

    def unpolished(self, H: F64, g: F64, lo: F64, hi: F64) -> F64 | None:
        """Update the problem's numbers and solve it: ProxQP's own answer, or None.

        A live view of the solver's result (its next warm start), valid until the next call;
        :meth:`solve` polishes it (the IK stage does so in the call that takes the step).
        """
        # The preconditioner is kept from the first problem: proxqp then reports "solved" for
        # answers up to 0.09 off, which the polish refuses (to the exact fallback), as it
        # refuses those of a preconditioner that follows H, which take 1.8× as long and fall
        # back about as often (26 against 19 of 300 IK-shaped problems).
        self._update(H=H, g=g, l_box=lo, u_box=hi, update_preconditioner=False)
        self._solve()
        return self._x if self._info.status == self._ok else None

    def solve(self, H: F64, g: F64, lo: F64, hi: F64) -> F64 | None:
        """Update the problem's numbers, solve it and polish the answer (:mod:`.polish`).

        ProxQP's answer stays the solver's next warm start; the polished one is a new array.
        """
        x = self.unpolished(H, g, lo, hi)
        return None if x is None else polished(H, g, lo, hi, x)

"""quadprog (Goldfarb–Idnani) as the box-QP backend of the IK step, called without its wrapper.

quadprog's ``solve_qp`` copies its inputs and allocates eight result arrays on every call,
about 9 µs on a 7-variable box QP, of which the solver routine itself takes about 2 µs. This
backend calls that routine, ``qpgen2_``, which the quadprog extension module exports, from
compiled code on buffers allocated once (see :mod:`ifrecon.kinematics.c_function`): the same
algorithm and the same arithmetic, the same answer to the last bit.

The routine's C signature is that of quadprog 0.1.11 up to (not including) 0.2, checked in the
sources of 0.1.11 and the builds of 0.1.12–0.1.14; with any other version, or where the symbol
is missing or the routine disagrees with ``solve_qp`` on a test problem, the backend calls
``solve_qp`` instead (``direct`` says which).
"""

from __future__ import annotations

import ctypes
from importlib import metadata

import numpy as np
from numpy.typing import NDArray

from ifrecon.exceptions import MissingDependency
from ifrecon.kinematics.c_function import call_c
from ifrecon.kinematics.step_kernels import njit

F64 = NDArray[np.float64]
I32 = NDArray[np.int32]

# releases whose qpgen2_ is int qpgen2_(double *G, double *a, int n, double *x, double *lagr,
# double *obj, double *C, double *b, int q, int meq, int *iact, int *nact, int *iter,
# double *work, int factorized)
SIGNATURE_RELEASES = ((0, 1, 11), (0, 2, 0))


@njit(cache=True, nogil=True)
def _layout(n: int) -> tuple[int, int, int, int, int, int, int, int]:
    """Offsets into the float buffer of a, b, x, lagr, obj, work, C and its end (G is first)."""
    q = 2 * n
    o_a = n * n
    o_b = o_a + n
    o_x = o_b + q
    o_lagr = o_x + n
    o_obj = o_lagr + q
    o_work = o_obj + 1
    o_c = o_work + 2 * n + 2 * q + n * (n + 5) // 2 + 1  # the size the routine asks for, + 1
    return o_a, o_b, o_x, o_lagr, o_obj, o_work, o_c, o_c + n * q


@njit(cache=True, nogil=True)
def _solve_direct(address: int, H: F64, g: F64, lo: F64, hi: F64, fw: F64, iw: I32) -> int:
    """Solve min ½xᵀHx + gᵀx on lo ≤ x ≤ hi with qpgen2_ into fw's x; 0 when solved."""
    n = len(g)
    q = 2 * n
    o_a, o_b, o_x, o_lagr, o_obj, o_work, o_c, _ = _layout(n)
    for i in range(n):
        fw[o_a + i] = -g[i]
        fw[o_b + i] = lo[i]
        fw[o_b + n + i] = -hi[i]
        for j in range(n):
            # row-major into a column-major slot: fine, H is symmetric; the routine overwrites
            # G with its factor, so it is copied every call
            fw[i * n + j] = H[i, j]
    return call_c(address, (fw[:o_a], fw[o_a:o_b], n, fw[o_x:o_lagr], fw[o_lagr:o_obj],
                            fw[o_obj:o_work], fw[o_c:], fw[o_b:o_x], q, 0, iw[:q],
                            iw[q:q + 1], iw[q + 1:], fw[o_work:o_c], 0))


def quadprog_entry_point() -> int | None:
    """The address of quadprog's ``qpgen2_``, or None where its signature is not known here."""
    try:
        release = tuple(int(p) for p in metadata.version("quadprog").split(".")[:3])
    except (metadata.PackageNotFoundError, ValueError):
        return None
    if not SIGNATURE_RELEASES[0] <= release < SIGNATURE_RELEASES[1]:
        return None
    import quadprog

    try:
        routine = ctypes.CDLL(quadprog.__file__).qpgen2_
    except (OSError, AttributeError):
        return None
    address: int | None = ctypes.cast(routine, ctypes.c_void_p).value
    return address


class QuadprogBoxQP:
    """quadprog's Goldfarb–Idnani routine on a box QP: bounds as 2n inequality rows Cᵀx ≥ b.

    Attributes:
        direct: The routine is called from compiled code (else through ``solve_qp``).
    """

    name = "quadprog"

    def __init__(self, n: int) -> None:
        try:
            import quadprog
        except ImportError as err:
            raise MissingDependency("the quadprog IK solver", "solvers") from err
        self._solve_qp = quadprog.solve_qp
        self._C = np.hstack([np.eye(n), -np.eye(n)])  # Cᵀx ≥ b: x ≥ lo, −x ≥ −hi
        _, _, o_x, o_lagr, _, _, o_c, end = _layout(n)
        self._fw = np.zeros(end)
        self._fw[o_c:] = self._C.ravel(order="F")  # the routine reads C by columns
        self._iw = np.zeros(2 * n + 3, dtype=np.int32)  # iact (2n), nact, iter (2)
        self._x = self._fw[o_x:o_lagr]
        self._address = quadprog_entry_point() or 0
        self.direct = self._address != 0 and self._agrees(n)

    def _agrees(self, n: int) -> bool:
        """The routine's answer to a QP with active bounds is solve_qp's."""
        H = np.diag(np.arange(1.0, n + 1)) + 0.1
        g = np.linspace(-2.0, 2.0, n)
        lo, hi = np.full(n, -0.3), np.full(n, 0.4)
        x = self._solve_wrapped(H, g, lo, hi)
        direct = self._solve_native(H, g, lo, hi)
        return x is not None and direct is not None and bool(np.array_equal(x, direct))

    def _solve_native(self, H: F64, g: F64, lo: F64, hi: F64) -> F64 | None:
        status = _solve_direct(self._address, H, g, lo, hi, self._fw, self._iw)
        return self._x if status == 0 else None

    def _solve_wrapped(self, H: F64, g: F64, lo: F64, hi: F64) -> F64 | None:
        try:
            x: F64 = self._solve_qp(H, -g, self._C, np.r_[lo, -hi], 0)[0]
        except ValueError:
            return None
        return x

    def solve(self, H: F64, g: F64, lo: F64, hi: F64) -> F64 | None:
        """Solve; None when quadprog finds the problem infeasible or H not definite.

        The answer is a view into the backend's buffer, valid until the next call.
        """
        if self.direct:
            return self._solve_native(H, g, lo, hi)
        return self._solve_wrapped(H, g, lo, hi)

"""The arithmetic of one differential-IK step, compiled C (``ifrecon/ik/_ik.c``).

Pinocchio is the kinematic model; everything around it — the pose error, the SE(3) log and its
Jacobian, the JParse treatment, the QP's terms and bounds, the exact box-QP solve, the
integration and the singularity measure — runs in ``_ik``, compiled once when ifrecon is
installed (setuptools builds it with the platform's C compiler), so no IK use ever waits for
a compiler and a step costs a few calls instead of dozens of numpy operations. Before issue
14 these were numba functions: their first use compiled for 27–44 s on this 2-core machine
(``tools/bench_e2e.py``), and ``ifrecon check`` of a 60 s demo peaked at 282 MB, numba's
LLVM among it, against 126 MB now.

The functions below expose single kernels on ordinary arrays, for tests and small callers;
the IK stage calls the phases of :mod:`ifrecon.ik.workspace` and the whole-trajectory loops
of :mod:`ifrecon.ik.path_tracking`, which run the same C functions on its own buffers.

Conventions: Jacobians are *scaled* (translational rows divided by the length scale L, so both
halves are in rad-like units; see :mod:`ifrecon.ik.singularity`); rotations are 3×3 matrices;
angles [rad], positions [m]. Output arrays must be C-contiguous float64 and are written in
place.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ifrecon.ik import _ik

F64 = NDArray[np.float64]

SOLVED: int = _ik.SOLVED
"""box_qp's status: the minimiser was found."""
NOT_POSITIVE_DEFINITE: int = _ik.NOT_POSITIVE_DEFINITE
"""box_qp's status: a Cholesky factor failed; H is not positive definite."""
MAX_JOINTS: int = _ik.MAX_JOINTS
"""The most joints (velocity dimensions) the compiled step handles."""


def rotation_log(R: F64, out: F64) -> None:
    """Rotation vector [rad] of rotation matrix ``R`` (3, 3) into ``out`` (3,), valid to π.

    Through the quaternion (Shepperd's choice of the largest component), so no branch loses
    precision near 0 or π.
    """
    _ik.rotation_log(R, out)


def pose_error(p: F64, R: F64, tp: F64, tR: F64, inv_length: float, e: F64) -> None:
    """Scaled 6-D error ``e`` (6,) from pose (p [m], R) to target (tp [m], tR), world frame.

    e[:3] = (tp − p) / L with ``inv_length`` = 1/L [1/m], e[3:] = log(tR Rᵀ) [rad].
    """
    _ik.pose_error(p, R, tp, tR, inv_length, e)


def singular_values(J: F64, out: F64, V: F64) -> int:
    """Singular values of ``J`` (m, n), m ≤ n, largest first, into ``out`` (m,).

    The square roots of the eigenvalues of J Jᵀ by cyclic Jacobi rotations, started from
    ``V`` (m, m), the eigenvectors found last time, which it updates: along a trajectory
    J Jᵀ changes little per step, VᵀJJᵀV is nearly diagonal and two sweeps suffice. Pass the
    identity to start cold.

    Returns:
        The number of sweeps taken.
    """
    sweeps: int = _ik.singular_values(J, out, V)
    return sweeps


def jparse(J: F64, e: F64, gamma: float, sv: F64, Js: F64, es: F64) -> bool:
    """JParse: the safety Jacobian ``Js`` and task ``es`` of scaled ``J`` (m, n) and ``e``.

    Every singular value below γ σ_max is raised to γ σ_max in ``Js``; the components of
    ``e`` along those directions are scaled by (σᵢ/σ_max)/γ. ``sv`` are J's singular values,
    largest first. The singular directions come from a one-sided Jacobi SVD (accurate for
    small singular values); a direction with σ = 0 takes the first unit vector orthogonal to
    the others that Gram–Schmidt finds.

    Returns:
        True when the treatment applied (σ_min < γ σ_max); otherwise Js = J and es = e.
    """
    return bool(_ik.jparse(J, e, gamma, sv, Js, es))


def null_space_projector(Js: F64, N: F64) -> bool:
    """N (n, n) = I − Jsᵀ(Js Jsᵀ)⁻¹Js, the projector onto the null space of ``Js`` (m, n).

    Returns:
        False (and N = 0) when Js does not have full row rank.
    """
    return bool(_ik.null_space_projector(Js, N))


def box_qp(H: F64, g: F64, lo: F64, hi: F64, x: F64, max_iter: int = 50) -> int:
    """Exact minimiser ``x`` of ½xᵀHx + gᵀx on lo ≤ x ≤ hi for a positive-definite H (n, n).

    A primal active-set method: solve with the active bounds fixed (Cholesky), add the most
    violated bound, release the bound whose multiplier has the wrong sign, repeat.

    Returns:
        :data:`SOLVED`, or :data:`NOT_POSITIVE_DEFINITE` (x is then undefined).
    """
    status: int = _ik.box_qp(H, g, lo, hi, x, max_iter)
    return status


def log6_body(p: F64, R: F64, tp: F64, tR: F64, xi: F64) -> None:
    """Twist ξ = log(T⁻¹ T_target) = [v [m]; ω [rad]] in the frame's own axes, into ``xi``.

    The constant body twist that carries pose (p [m], R) to the target (tp [m], tR) in unit
    time: Pinocchio's ``log6(T.actInv(T_target))``.
    """
    _ik.log6_body(p, R, tp, tR, xi)


def log_jacobian(xi: F64, P: F64) -> None:
    """P (6, 6) = −∂ log(exp(−δ) exp(ξ)) / ∂δ at δ = 0, the left Jacobian inverse of SE(3).

    A motion δ of the frame (in its own axes) changes the twist to the target by −P δ.
    The Bernoulli series I − ½ ad_ξ + ad_ξ²/12 − ad_ξ⁴/720, exact to O(‖ξ‖⁶), by 3×3 blocks;
    Pinocchio's ``Jlog6(exp6(−ξ))``.
    """
    _ik.log_jacobian(xi, P)

"""The arithmetic of one differential-IK step, compiled with numba.

Pinocchio computes the frame's placement and Jacobian; everything around it — the pose
error, the JParse treatment, the QP's terms and bounds, the exact box-QP solve, the
integration and the singularity measure — runs here as compiled loops over arrays the IK
stage allocates once. A step therefore costs a few Python calls instead of dozens of numpy
operations (see ``tools/bench_ik.py``).

Conventions: the Jacobian ``J`` is *scaled* (translational rows divided by the length scale L,
so both halves are in rad-like units; see :mod:`ifrecon.ik.singularity`), rotations
are 3×3 matrices, angles are in [rad], positions in [m], ``dt`` in [s].
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ifrecon.exceptions import MissingDependency

try:
    from numba import njit
except ImportError as err:  # pragma: no cover - exercised only without the extra
    raise MissingDependency("ifrecon.kinematics", "robots") from err

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

# status codes of box_qp
SOLVED, NOT_POSITIVE_DEFINITE = 0, 1


@njit(cache=True, nogil=True)
def _matmul(A: F64, B: F64, out: F64) -> None:
    for i in range(A.shape[0]):
        for j in range(B.shape[1]):
            s = 0.0
            for k in range(A.shape[1]):
                s += A[i, k] * B[k, j]
            out[i, j] = s


@njit(cache=True, nogil=True)
def rotation_log(R: F64, out: F64) -> None:
    """Rotation vector [rad] of rotation matrix ``R`` into ``out`` (3,), valid up to π.

    Through the quaternion (Shepperd's choice of the largest component), so no branch loses
    precision near 0 or π.
    """
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr >= R[0, 0] and tr >= R[1, 1] and tr >= R[2, 2]:
        w = 0.5 * math.sqrt(max(1.0 + tr, 0.0))
        f = 0.25 / w
        x, y, z = (R[2, 1] - R[1, 2]) * f, (R[0, 2] - R[2, 0]) * f, (R[1, 0] - R[0, 1]) * f
    elif R[0, 0] >= R[1, 1] and R[0, 0] >= R[2, 2]:
        x = 0.5 * math.sqrt(max(1.0 + 2.0 * R[0, 0] - tr, 0.0))
        f = 0.25 / x
        w, y, z = (R[2, 1] - R[1, 2]) * f, (R[0, 1] + R[1, 0]) * f, (R[0, 2] + R[2, 0]) * f
    elif R[1, 1] >= R[2, 2]:
        y = 0.5 * math.sqrt(max(1.0 + 2.0 * R[1, 1] - tr, 0.0))
        f = 0.25 / y
        w, x, z = (R[0, 2] - R[2, 0]) * f, (R[0, 1] + R[1, 0]) * f, (R[1, 2] + R[2, 1]) * f
    else:
        z = 0.5 * math.sqrt(max(1.0 + 2.0 * R[2, 2] - tr, 0.0))
        f = 0.25 / z
        w, x, y = (R[1, 0] - R[0, 1]) * f, (R[0, 2] + R[2, 0]) * f, (R[1, 2] + R[2, 1]) * f
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    s = math.sqrt(x * x + y * y + z * z)
    k = 2.0 * math.atan2(s, w) / s if s > 1e-12 else 2.0 / w
    out[0], out[1], out[2] = k * x, k * y, k * z


@njit(cache=True, nogil=True)
def pose_error(p: F64, R: F64, tp: F64, tR: F64, inv_length: float, e: F64,
               work: F64) -> None:
    """Scaled 6-D error ``e`` from pose (p [m], R) to target (tp [m], tR), world frame.

    e[:3] = (tp − p) / L, e[3:] = log(tR Rᵀ) [rad]; ``work`` is a 3×3 scratch matrix.
    """
    for i in range(3):
        e[i] = (tp[i] - p[i]) * inv_length
        for j in range(3):
            work[i, j] = tR[i, 0] * R[j, 0] + tR[i, 1] * R[j, 1] + tR[i, 2] * R[j, 2]
    rotation_log(work, e[3:])


@njit(cache=True, nogil=True)
def _orthonormalize(V: F64) -> None:
    """Modified Gram–Schmidt on the columns of square ``V``, in place."""
    m = V.shape[0]
    for j in range(m):
        for i in range(j):
            d = 0.0
            for k in range(m):
                d += V[k, i] * V[k, j]
            for k in range(m):
                V[k, j] -= d * V[k, i]
        d = 0.0
        for k in range(m):
            d += V[k, j] * V[k, j]
        d = math.sqrt(d)
        for k in range(m):
            V[k, j] /= d


@njit(cache=True, nogil=True)
def singular_values(J: F64, out: F64, V: F64, M: F64, B: F64) -> int:
    """Singular values of ``J`` (m, n), m ≤ n, largest first, into ``out`` (m,).

    The square roots of the eigenvalues of J Jᵀ by cyclic Jacobi rotations, started from
    ``V`` (m, m), the eigenvectors found last time, which it updates: along a trajectory
    J Jᵀ changes little per step, VᵀJJᵀV is nearly diagonal and two sweeps suffice (0.7 µs
    for a 6×7 J against 2.4 µs for LAPACK's eigensolver). Pass the identity to start cold.
    ``M`` and ``B`` (m, m) are scratch.

    Returns:
        The number of sweeps taken.
    """
    m, n = J.shape
    _orthonormalize(V)  # rounding must not let V drift from orthogonal over long runs
    for i in range(m):
        for j in range(i + 1):
            t = 0.0
            for k in range(n):
                t += J[i, k] * J[j, k]
            M[i, j] = t
            M[j, i] = t
    _matmul(M, V, B)
    scale = 0.0
    for i in range(m):  # M = Vᵀ (J Jᵀ) V
        for j in range(m):
            t = 0.0
            for k in range(m):
                t += V[k, i] * B[k, j]
            M[i, j] = t
        scale += M[i, i]
    sweeps = 0
    while sweeps < 30:
        off = 0.0
        for i in range(m):
            for j in range(i + 1, m):
                off += M[i, j] * M[i, j]
        if off <= 1e-28 * scale * scale:
            break
        sweeps += 1
        for i in range(m - 1):
            for j in range(i + 1, m):
                aij = M[i, j]
                if aij == 0.0:
                    continue
                theta = (M[j, j] - M[i, i]) / (2.0 * aij)
                t = (1.0 if theta >= 0 else -1.0) / (abs(theta) + math.sqrt(theta * theta + 1))
                c = 1.0 / math.sqrt(t * t + 1.0)
                sn = t * c
                for k in range(m):
                    a, b = M[k, i], M[k, j]
                    M[k, i] = c * a - sn * b
                    M[k, j] = sn * a + c * b
                for k in range(m):
                    a, b = M[i, k], M[j, k]
                    M[i, k] = c * a - sn * b
                    M[j, k] = sn * a + c * b
                for k in range(m):
                    a, b = V[k, i], V[k, j]
                    V[k, i] = c * a - sn * b
                    V[k, j] = sn * a + c * b
    for i in range(m):  # insertion sort, largest first
        v = math.sqrt(max(M[i, i], 0.0))
        k = i
        while k > 0 and out[k - 1] < v:
            out[k] = out[k - 1]
            k -= 1
        out[k] = v
    return sweeps


@njit(cache=True, nogil=True)
def jparse(J: F64, e: F64, gamma: float, sv: F64, Js: F64, es: F64) -> bool:
    """JParse: the safety Jacobian ``Js`` and task ``es`` of scaled ``J`` and ``e``.

    Every singular value below γ σ_max is raised to γ σ_max in ``Js``; the components of
    ``e`` along those directions are scaled by (σᵢ/σ_max)/γ. ``sv`` are J's singular values.

    Returns:
        True when the treatment applied (σ_min < γ σ_max); otherwise Js = J and es = e.
    """
    floor = gamma * sv[0]
    Js[:, :] = J
    es[:] = e
    if sv[-1] >= floor:
        return False
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    m = len(s)
    for i in range(m):
        es[i] = 0.0
    for k in range(m):
        raised = max(s[k], floor)
        phi = min(1.0, s[k] / floor) if floor > 0 else 1.0
        c = 0.0
        for i in range(m):
            c += U[i, k] * e[i]
        for i in range(m):
            es[i] += phi * c * U[i, k]
        d = raised - s[k]
        if d != 0.0:
            for i in range(m):
                for j in range(Js.shape[1]):
                    Js[i, j] += d * U[i, k] * Vt[k, j]
    return True


@njit(cache=True, nogil=True)
def null_space_projector(Js: F64, N: F64, C: F64, Y: F64) -> bool:
    """N = I − Jsᵀ(Js Jsᵀ)⁻¹Js, the projector onto the null space of ``Js`` (m, n).

    With Js Jsᵀ = L Lᵀ and Z = L⁻¹ Js, N = I − ZᵀZ. ``C`` (m, m) and ``Y`` (m, n, for Z) are
    scratch space.

    Returns:
        False (and N = 0) when Js does not have full row rank.
    """
    m, n = Js.shape
    for i in range(m):  # Cholesky factor L of Js Jsᵀ, lower triangle of C
        for j in range(i + 1):
            t = 0.0
            for k in range(n):
                t += Js[i, k] * Js[j, k]
            for k in range(j):
                t -= C[i, k] * C[j, k]
            if i == j:
                if t <= 1e-14:
                    N[:, :] = 0.0
                    return False
                C[i, i] = math.sqrt(t)
            else:
                C[i, j] = t / C[j, j]
    for c in range(n):  # Z = L⁻¹ Js by forward substitution, column by column
        for i in range(m):
            t = Js[i, c]
            for k in range(i):
                t -= C[i, k] * Y[k, c]
            Y[i, c] = t / C[i, i]
    for i in range(n):
        for j in range(i + 1):
            t = 1.0 if i == j else 0.0
            for k in range(m):
                t -= Y[k, i] * Y[k, j]
            N[i, j] = t
            N[j, i] = t
    return True


@njit(cache=True, nogil=True)
def qp_terms(Js: F64, es: F64, damping: float, posture_weight: float, posture: F64,
             mid: F64, angles: F64, lo_limit: F64, hi_limit: F64, vmax: F64, dt: float,
             H: F64, g: F64, lo: F64, hi: F64, N: F64, C: F64, Y: F64) -> None:
    """The step's QP, min ½ΔθᵀHΔθ + gᵀΔθ on lo ≤ Δθ ≤ hi [rad], into H, g, lo, hi.

    The objective ½‖JsΔθ − es‖² + ½λ‖Δθ‖² + ½μ‖N(Δθ − d)‖², with N the null-space
    projector of Js and d = k (mid − θ) the posture pull (``posture`` = k per joint, 0 for
    continuous joints): H = JsᵀJs + λI + μN, g = −Jsᵀes − μ N d. The posture term moves the
    joints only where the tool does not move, so it never pulls the tool off its target.
    The bounds keep joint speeds within ``vmax`` [rad/s] over ``dt`` [s] and positions inside
    [lo_limit, hi_limit] [rad]; a joint already outside that band may not move further out
    but is not pushed back in. ``N`` (n, n), ``C`` (6, 6), ``Y`` (6, n) are scratch space.
    """
    m, n = Js.shape
    null_space_projector(Js, N, C, Y)
    for i in range(n):
        lo[i] = posture[i] * (mid[i] - angles[i])  # d, held in lo until the bounds below
    for i in range(n):
        for j in range(i + 1):
            t = 0.0
            for k in range(m):
                t += Js[k, i] * Js[k, j]
            t += posture_weight * N[i, j]
            H[i, j] = t
            H[j, i] = t
        H[i, i] += damping
        t = 0.0
        for k in range(m):
            t += Js[k, i] * es[k]
        nd = 0.0
        for j in range(n):
            nd += N[i, j] * lo[j]
        g[i] = -t - posture_weight * nd
    for i in range(n):
        v = vmax[i] * dt
        lo[i] = max(-v, min(lo_limit[i] - angles[i], 0.0))
        hi[i] = min(v, max(hi_limit[i] - angles[i], 0.0))


@njit(cache=True, nogil=True)
def _solve_free(H: F64, g: F64, at: I64, x: F64, W: F64, r: F64, free: I64) -> bool:
    """Minimise over the free variables (at == 0) with the others fixed at x; Cholesky."""
    n = len(g)
    k = 0
    for i in range(n):
        if at[i] == 0:
            free[k] = i
            k += 1
    for a in range(k):
        i = free[a]
        s = -g[i]
        for j in range(n):
            if at[j] != 0:
                s -= H[i, j] * x[j]
        r[a] = s
        for b in range(a + 1):
            t = H[i, free[b]]
            for c in range(b):
                t -= W[a, c] * W[b, c]
            if a == b:
                if t <= 0.0:
                    return False
                W[a, a] = math.sqrt(t)
            else:
                W[a, b] = t / W[b, b]
    for a in range(k):  # forward: W y = r
        s = r[a]
        for c in range(a):
            s -= W[a, c] * r[c]
        r[a] = s / W[a, a]
    for a in range(k - 1, -1, -1):  # back: Wᵀ x = y
        s = r[a]
        for c in range(a + 1, k):
            s -= W[c, a] * r[c]
        r[a] = s / W[a, a]
    for a in range(k):
        x[free[a]] = r[a]
    return True


@njit(cache=True, nogil=True)
def box_qp(H: F64, g: F64, lo: F64, hi: F64, x: F64, at: I64, W: F64, r: F64,
           free: I64, max_iter: int) -> int:
    """Exact minimiser ``x`` of ½xᵀHx + gᵀx on lo ≤ x ≤ hi for a positive-definite H.

    A primal active-set method: solve with the active bounds fixed, add the most violated
    bound, release the bound whose multiplier has the wrong sign, repeat. ``at`` (n,), ``W``
    (n, n), ``r`` (n,) and ``free`` (n,) are scratch space.

    Returns:
        SOLVED, or NOT_POSITIVE_DEFINITE when a Cholesky factor fails (x is then undefined).
    """
    n = len(g)
    at[:] = 0
    for _ in range(max_iter):
        for i in range(n):
            if at[i] < 0:
                x[i] = lo[i]
            elif at[i] > 0:
                x[i] = hi[i]
        if not _solve_free(H, g, at, x, W, r, free):
            return NOT_POSITIVE_DEFINITE
        worst, k = 1e-12, -1
        for i in range(n):
            if at[i] == 0:
                viol = max(lo[i] - x[i], x[i] - hi[i])
                if viol > worst:
                    worst, k = viol, i
        if k >= 0:
            at[k] = -1 if x[k] < lo[k] else 1
            continue
        worst, k = 1e-12, -1
        for i in range(n):
            if at[i] != 0:
                grad = g[i]
                for j in range(n):
                    grad += H[i, j] * x[j]
                wrong = -grad if at[i] < 0 else grad  # the multiplier's wrong sign
                if wrong > worst:
                    worst, k = wrong, i
        if k < 0:
            break
        at[k] = 0
    for i in range(n):
        x[i] = min(max(x[i], lo[i]), hi[i])
    return SOLVED


@njit(cache=True, nogil=True)
def configuration(angles: F64, dq: F64, fraction: float, q: F64, lin_q: I64, lin_a: I64,
                  cs_q: I64, cs_a: I64) -> None:
    """Write the Pinocchio configuration of joint angles θ + fraction·Δθ [rad] into ``q``.

    Joints ``lin_a`` map to q[lin_q]; continuous joints ``cs_a`` to (cos, sin) at q[cs_q].
    """
    for k in range(len(lin_a)):
        i = lin_a[k]
        q[lin_q[k]] = angles[i] + fraction * dq[i]
    for k in range(len(cs_a)):
        i = cs_a[k]
        a = angles[i] + fraction * dq[i]
        q[cs_q[k]] = math.cos(a)
        q[cs_q[k] + 1] = math.sin(a)


@njit(cache=True, nogil=True)
def integrate(dq: F64, lo: F64, hi: F64, angles: F64, previous: F64, q: F64, lin_q: I64,
              lin_a: I64, cs_q: I64, cs_a: I64) -> None:
    """Clip Δθ into its bounds, add it to the joint angles, keep it in ``previous``, write q."""
    for i in range(len(dq)):
        dq[i] = min(max(dq[i], lo[i]), hi[i])
        angles[i] += dq[i]
        previous[i] = dq[i]
    configuration(angles, dq, 0.0, q, lin_q, lin_a, cs_q, cs_a)


@njit(cache=True, nogil=True)
def measure(J_raw: F64, p: F64, R: F64, tp: F64, tR: F64, inv_length: float,
            J: F64, sv: F64, e: F64, out: F64, work: F64, V: F64, M: F64, B: F64) -> None:
    """After a step: scaled Jacobian ``J``, its singular values, the error to the target.

    ``out`` receives [position error [m], orientation error [rad], σ_min/σ_max, ∏σᵢ];
    ``V`` carries the eigenvectors of J Jᵀ from step to step (see singular_values).
    """
    for i in range(3):
        for j in range(J.shape[1]):
            J[i, j] = J_raw[i, j] * inv_length
            J[i + 3, j] = J_raw[i + 3, j]
    singular_values(J, sv, V, M, B)
    pose_error(p, R, tp, tR, inv_length, e, work)
    out[0] = math.sqrt(e[0] ** 2 + e[1] ** 2 + e[2] ** 2) / inv_length
    out[1] = math.sqrt(e[3] ** 2 + e[4] ** 2 + e[5] ** 2)
    out[2] = sv[-1] / sv[0] if sv[0] > 0 else 0.0
    prod = 1.0
    for s in sv:
        prod *= s
    out[3] = prod


# log6_body and log_jacobian are Pinocchio's log6 and Jlog6 (of the inverse; both tested
# against pin.log6 / pin.Jlog6 in tests/ik/test_kernels.py) compiled into the step, because
# calling Pinocchio from the step costs more than the mathematics: measured on this machine,
# 1.6 µs for both compiled against 3.8 µs for pin.SE3 × 2, actInv, log6 and Jlog6 from
# Python — 2.2 µs of a 13 µs active-set step (17 %), 0.8 s of an hour's `ifrecon check`.
@njit(cache=True, nogil=True)
def log6_body(p: F64, R: F64, tp: F64, tR: F64, xi: F64, work: F64) -> None:
    """Twist ξ = log(T⁻¹ T_target) = [v [m]; ω [rad]] in the frame's own axes, into ``xi``.

    The constant body twist that carries pose (p, R) to the target (tp, tR) in unit time;
    ``work`` is a 3×3 scratch matrix.
    """
    d0, d1, d2 = tp[0] - p[0], tp[1] - p[1], tp[2] - p[2]
    for i in range(3):
        xi[i] = R[0, i] * d0 + R[1, i] * d1 + R[2, i] * d2  # Rᵀ (tp − p)
        for j in range(3):
            work[i, j] = R[0, i] * tR[0, j] + R[1, i] * tR[1, j] + R[2, i] * tR[2, j]
    rotation_log(work, xi[3:])
    w0, w1, w2 = xi[3], xi[4], xi[5]
    t2 = w0 * w0 + w1 * w1 + w2 * w2
    if t2 < 1e-6:
        c = 1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0
    else:
        t = math.sqrt(t2)
        c = (1.0 - t * math.sin(t) / (2.0 * (1.0 - math.cos(t)))) / t2
    # v = V⁻¹(ω) u with V⁻¹ = I − ½[ω]× + c [ω]×², u = Rᵀ (tp − p) held in xi[:3]
    u0, u1, u2 = xi[0], xi[1], xi[2]
    cx0, cx1, cx2 = w1 * u2 - w2 * u1, w2 * u0 - w0 * u2, w0 * u1 - w1 * u0
    cc0, cc1, cc2 = w1 * cx2 - w2 * cx1, w2 * cx0 - w0 * cx2, w0 * cx1 - w1 * cx0
    xi[0] = u0 - 0.5 * cx0 + c * cc0
    xi[1] = u1 - 0.5 * cx1 + c * cc1
    xi[2] = u2 - 0.5 * cx2 + c * cc2


@njit(cache=True, nogil=True)
def log_jacobian(xi: F64, P: F64, A: F64, A2: F64) -> None:
    """P = −∂ log(exp(−δ) exp(ξ)) / ∂δ at δ = 0, the left Jacobian inverse of SE(3).

    A motion δ of the frame (in its own axes) changes the twist to the target by −P δ.
    The Bernoulli series I − ½ ad_ξ + ad_ξ²/12 − ad_ξ⁴/720, exact to O(‖ξ‖⁶).
    ``A`` and ``A2`` are 6×6 scratch matrices.
    """
    v0, v1, v2, w0, w1, w2 = xi[0], xi[1], xi[2], xi[3], xi[4], xi[5]
    A[:, :] = 0.0
    for o in (0, 3):  # ad_ξ = [[ω×, v×], [0, ω×]]
        A[o, o + 1], A[o, o + 2], A[o + 1, o + 2] = -w2, w1, -w0
        A[o + 1, o], A[o + 2, o], A[o + 2, o + 1] = w2, -w1, w0
    A[0, 4], A[0, 5], A[1, 5] = -v2, v1, -v0
    A[1, 3], A[2, 3], A[2, 4] = v2, -v1, v0
    _matmul(A, A, A2)
    _matmul(A2, A2, P)
    for i in range(6):
        for j in range(6):
            P[i, j] = -P[i, j] / 720.0 + A2[i, j] / 12.0 - 0.5 * A[i, j]
        P[i, i] += 1.0


@njit(cache=True, nogil=True)
def prepare(J_body: F64, sv: F64, p: F64, R: F64, tp: F64, tR: F64, inv_length: float,
            gamma: float, damping: float, posture_weight: float, posture: F64, mid: F64,
            angles: F64, lo_limit: F64, hi_limit: F64, vmax: F64, dt: float, e: F64,
            Jt: F64, Js: F64, es: F64, H: F64, g: F64, lo: F64, hi: F64, P: F64, A: F64,
            A2: F64, N: F64, Y: F64, work: F64) -> bool:
    """The QP of one step toward target (tp [m], tR) from pose (p [m], R); see qp_terms.

    The task is the body twist ξ = log(T⁻¹ T_target), scaled (v / L), and its Jacobian
    Jt = S P(ξ) J_body: the frame's body Jacobian ``J_body`` (unscaled, in its own axes)
    through the log's Jacobian P. The JParse test uses the singular values ``sv`` of the
    scaled frame Jacobian. ``e``, ``Jt``, ``Js``, ``es``, ``P``, ``A``, ``A2`` (6×6), ``N``
    (n×n), ``Y`` (6×n) and ``work`` (3×3) are scratch space.

    Returns:
        True when the JParse treatment applied.
    """
    log6_body(p, R, tp, tR, e, work)
    log_jacobian(e, P, A, A2)
    for i in range(3):
        e[i] *= inv_length
    n = J_body.shape[1]
    for i in range(6):
        scale = inv_length if i < 3 else 1.0
        for k in range(n):
            t = 0.0
            for j in range(6):
                t += P[i, j] * J_body[j, k]
            Jt[i, k] = scale * t
    singular = jparse(Jt, e, gamma, sv, Js, es)
    qp_terms(Js, es, damping, posture_weight, posture, mid, angles, lo_limit, hi_limit, vmax,
             dt, H, g, lo, hi, N, A, Y)
    return singular

"""Vectorised unit-quaternion helpers, scalar-last order (x, y, z, w).

These are small numpy kernels used on the hot paths (time warping, merging, metrics), where
building scipy ``Rotation`` objects per call would cost more than the arithmetic itself.
All angles are in [rad]. Arrays broadcast over leading dimensions; the last axis has size 4.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def multiply(a: Array, b: Array) -> Array:
    """Hamilton product ``a ⊗ b`` (rotation ``b`` first, then ``a``)."""
    ax, ay, az, aw = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bx, by, bz, bw = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = aw * bx + ax * bw + ay * bz - az * by
    out[..., 1] = aw * by - ax * bz + ay * bw + az * bx
    out[..., 2] = aw * bz + ax * by - ay * bx + az * bw
    out[..., 3] = aw * bw - ax * bx - ay * by - az * bz
    return out


def conjugate(q: Array) -> Array:
    """Inverse of a unit quaternion."""
    out = q.copy()
    out[..., :3] *= -1.0
    return out


def normalize(q: Array) -> Array:
    """Scale each quaternion to unit norm."""
    out: Array = q / np.sqrt(_dot(q, q))[..., None]
    return out


def _dot(a: Array, b: Array) -> Array:
    """Sum of ``a * b`` over the last axis (4 or 3 long), term by term from the first.

    The value of ``np.sum(a * b, axis=-1)`` and of ``np.linalg.norm`` squared, whose
    reductions add fewer than 8 terms in order; column by column it takes a quarter of
    the time (a reduction along a short last axis is slow in numpy).
    """
    out: Array = a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]
    for k in range(2, a.shape[-1]):
        out = out + a[..., k] * b[..., k]
    return out


def _norm(v: Array) -> Array:
    """Euclidean norm over the last axis: ``np.linalg.norm(v, axis=-1)``, bit for bit."""
    out: Array = np.sqrt(_dot(v, v))
    return out


def log(q: Array) -> Array:
    """Rotation vector [rad] of each unit quaternion, angle in [0, π]."""
    q = np.where(q[..., 3:4] < 0.0, -q, q)
    v = q[..., :3]
    s = _norm(v)
    angle = 2.0 * np.arctan2(s, q[..., 3])
    # angle / s -> 2 as s -> 0; the series keeps tiny rotations exact.
    scale = np.where(s > 1e-12, angle / np.where(s > 1e-12, s, 1.0), 2.0)
    return v * scale[..., None]


def exp(rotvec: Array) -> Array:
    """Unit quaternion of each rotation vector [rad]."""
    angle = _norm(rotvec)
    half = 0.5 * angle
    scale = np.where(angle > 1e-12, np.sin(half) / np.where(angle > 1e-12, angle, 1.0), 0.5)
    out = np.empty((*rotvec.shape[:-1], 4))
    out[..., :3] = rotvec * scale[..., None]
    out[..., 3] = np.cos(half)
    return out


def angle_between(a: Array, b: Array) -> Array:
    """Rotation angle [rad] from ``a`` to ``b``, in [0, π]."""
    # atan2 of the relative rotation stays accurate near 0, where arccos(a·b) loses digits.
    r = multiply(conjugate(a), b)
    out: Array = 2.0 * np.arctan2(_norm(r[..., :3]), np.abs(r[..., 3]))
    return out


def slerp(q0: Array, q1: Array, f: Array) -> Array:
    """Spherical linear interpolation from ``q0`` (f = 0) to ``q1`` (f = 1), shortest arc.

    ``f`` is exactly reproduced at its ends: f = 0 returns ``q0`` and f = 1 returns ``±q1``.
    """
    f = f[..., None]
    d = _dot(q0, q1)[..., None]
    q1 = q1 * np.where(d < 0.0, -1.0, 1.0)  # exactly -q1 where the dot is negative
    d = np.abs(d)
    theta = np.arccos(np.minimum(d, 1.0))
    sin_theta = np.sin(theta)
    small = sin_theta < 1e-9
    safe = np.where(small, 1.0, sin_theta)
    rest = 1.0 - f
    w0 = np.where(small, rest, np.sin(rest * theta) / safe)
    w1 = np.where(small, f, np.sin(f * theta) / safe)
    out: Array = w0 * q0 + w1 * q1
    # Only the near-parallel (linear) branch leaves the unit sphere by more than rounding.
    if small.any():
        out = np.where(small, normalize(out), out)
    return out


def continuous(q: Array) -> Array:
    """Flip signs so consecutive quaternions lie in the same hemisphere (q_k · q_{k-1} ≥ 0)."""
    dots = np.sum(q[1:] * q[:-1], axis=-1)
    sign = np.concatenate(([1.0], np.cumprod(np.where(dots < 0.0, -1.0, 1.0))))
    out: Array = q * sign[:, None]
    return out


def log_unwrapped(q: Array) -> Array:
    """Rotation vectors [rad] of a hemisphere-continuous sequence, angles in [0, 2π).

    Unlike :func:`log`, the sign of w is kept, so a path that turns past π from the reference
    keeps a continuous rotation vector instead of jumping to the antipodal one.
    """
    v = q[..., :3]
    s = _norm(v)
    angle = 2.0 * np.arctan2(s, q[..., 3])
    scale = np.where(s > 1e-12, angle / np.where(s > 1e-12, s, 1.0), 2.0)
    return v * scale[..., None]


def log_near(q: Array, near: Array) -> Array:
    """Rotation vectors [rad] of unit quaternions ``q`` (N, 4) nearest ``near`` [rad] (N, 3).

    A rotation by θ about u is also one by θ + 2πk about u (k whole; a negative one turns the
    other way round). Where :func:`log_unwrapped`'s vector lies within π of ``near`` it is
    kept as it is (a sequence that needs no more gives its values bit for bit); else the k
    nearest ``near`` is taken. A rotation of (nearly) nothing is the whole turns nearest
    ``near``, about its axis.
    """
    first = log_unwrapped(q)
    far = _norm(first - near) > np.pi
    if not far.any():
        return first
    out = first.copy()
    r, ref = log(q[far]), near[far]
    theta = _norm(r)
    turning = theta > 1e-12
    u = np.where(turning[:, None], r / np.where(turning, theta, 1.0)[:, None], 0.0)
    k = np.round((_dot(u, ref) - theta) / (2 * np.pi))
    chosen = (theta + 2 * np.pi * k)[:, None] * u
    size = _norm(ref)
    still = ~turning & (size > 1e-12)
    turns = np.round(size / (2 * np.pi))
    chosen[still] = (ref / np.where(size > 1e-12, size, 1.0)[:, None]
                     * (2 * np.pi * turns)[:, None])[still]
    out[far] = chosen
    return out


def log_continuous(q: Array) -> Array:
    """Rotation vectors [rad] of a sequence of unit quaternions (N, 4), continuous along it.

    :func:`log_unwrapped`'s where that is continuous (a sequence that stays within a full turn
    of the identity: bit for bit); from its first jump of more than π on, each vector is the
    2π-equivalent nearest the one before (:func:`log_near`), so a sequence that turns past a
    full turn keeps turning instead of jumping back by 2π.
    """
    out = log_unwrapped(q)
    if len(out) < 2:
        return out
    jumps = np.flatnonzero(_norm(np.diff(out, axis=0)) > np.pi)
    if not len(jumps):
        return out
    for k in range(int(jumps[0]) + 1, len(out)):  # a rare sequence: sample by sample
        out[k] = log_near(q[k:k + 1], out[k - 1:k])[0]
    return out

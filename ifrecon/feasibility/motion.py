"""Joint speeds and accelerations of a sampled joint trajectory, against the arm's limits.

For joint angles θₖ [rad] at times tₖ [s], the velocity over the interval ending at sample k
is the backward difference θ̇ₖ = (θₖ − θₖ₋₁)/(tₖ − tₖ₋₁) (θ̇₀ = 0), and the acceleration at
sample k ≥ 2 is θ̈ₖ = (θ̇ₖ − θ̇ₖ₋₁)/(tₖ − tₖ₋₁): at a uniform rate the second difference
(θₖ − 2θₖ₋₁ + θₖ₋₂)/Δt². θ̈₀ = θ̈₁ = 0: the velocity before the first sample is unknown (a
recording may start in motion), so the first interval's velocity is taken as it comes.
These are the quantities the
IK step bounds (:mod:`ifrecon.ik.differential_ik`), so a tracked path and a check of it agree
exactly. The arrays are computed a joint at a time: an hour at 100 Hz costs (N,) floats of
scratch, not (N, nv).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]

SLACK = 1e-6
"""Relative slack on a limit [1]: a ratio above 1 + SLACK is a violation (rounding, not motion)."""


@dataclass(frozen=True)
class Motion:
    """The largest speeds and accelerations of a joint trajectory, relative to the limits.

    Attributes:
        acceleration_ratio: max over joints of |θ̈ₖ| / θ̈_max at every sample (N,); 0 where
            no joint has an acceleration limit.
        peak_velocity: Largest |θ̇| of each joint [rad/s] (nv,).
        peak_acceleration: Largest |θ̈| of each joint [rad/s²] (nv,).
        speed_ratio: max over joints of |θ̇ₖ| / θ̇_max at every sample (N,) (row 0 is 0);
            0 where no joint has a velocity limit. Per joint:
            :func:`~ifrecon.ik.path_tracking.velocity_ratio`.
    """

    acceleration_ratio: F64
    peak_velocity: F64
    peak_acceleration: F64
    speed_ratio: F64


def velocity_column(angles: F64, time: F64, out: F64) -> F64:
    """Backward-difference velocity [rad/s] (N,) of one joint's angles [rad] at ``time`` [s]."""
    out[0] = 0.0
    np.subtract(angles[1:], angles[:-1], out=out[1:])
    out[1:] /= np.diff(time)
    return out


def acceleration_column(velocity: F64, time: F64, out: F64) -> F64:
    """Acceleration [rad/s²] (N,) from :func:`velocity_column`'s velocity [rad/s]."""
    out[:2] = 0.0
    np.subtract(velocity[2:], velocity[1:-1], out=out[2:])
    out[2:] /= np.diff(time[1:])
    return out


def motion(joints: F64, time: F64, acceleration: F64, velocity: F64) -> Motion:
    """Speeds and accelerations of ``joints`` [rad] (N, nv) at ``time`` [s] (N,).

    Args:
        joints: Joint angles [rad] (N, nv), continuous joints unwrapped.
        time: Sample times [s] (N,), strictly increasing.
        acceleration: Acceleration limits [rad/s²] (nv,); inf for none.
        velocity: Velocity limits [rad/s] (nv,); inf for none.
    """
    n, nv = joints.shape
    ratio, speed = np.zeros(n), np.zeros(n)
    peak_v, peak_a = np.zeros(nv), np.zeros(nv)
    vel, acc = np.empty(n), np.empty(n)
    for j in range(nv):
        velocity_column(joints[:, j], time, vel)
        acceleration_column(vel, time, acc)
        np.abs(acc, out=acc)
        np.abs(vel, out=vel)
        peak_v[j] = float(vel.max()) if n else 0.0
        peak_a[j] = float(acc.max()) if n else 0.0
        if np.isfinite(acceleration[j]):
            acc /= acceleration[j]
            np.maximum(ratio, acc, out=ratio)
        if np.isfinite(velocity[j]):
            vel /= velocity[j]
            np.maximum(speed, vel, out=speed)
    return Motion(ratio, peak_v, peak_a, speed)


def acceleration_at(joints: F64, time: F64, row: int) -> F64:
    """Acceleration [rad/s²] (nv,) of every joint at sample ``row`` (0 at rows 0 and 1)."""
    if row < 2:
        return np.zeros(joints.shape[1])
    q, t = joints[row - 2:row + 1], time[row - 2:row + 1]
    v = np.diff(q, axis=0) / np.diff(t)[:, None]
    out: F64 = (v[1] - v[0]) / (t[2] - t[1])
    return out

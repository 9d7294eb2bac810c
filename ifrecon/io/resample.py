"""Resampling recorded streams onto one time grid, each by what it is.

* Continuous quantities — positions [m], joint positions, the gripper — interpolate linearly
  between the two messages around each grid time.
* Orientations interpolate by SLERP (:func:`ifrecon.core.quaternion.slerp`) on the shorter arc.
* States — the control mode, an episode counter — hold their last value until the next
  message (zero-order hold): a grid time takes the value of the last message at or before it,
  never an interpolation and never the nearest message.

Streams are given as increasing times [s] and values, one row a message; a grid time outside
a stream's first and last message is refused (the caller chooses a grid the streams cover).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ifrecon.core import quaternion as quat
from ifrecon.exceptions import IfreconError

F64 = NDArray[np.float64]


def _brackets(time: F64, grid: F64) -> tuple[NDArray[np.intp], F64]:
    """For each grid time, the message before it (index k) and the fraction to message k+1."""
    if len(time) == 0 or grid[0] < time[0] or grid[-1] > time[-1]:
        raise IfreconError("internal error: resampling grid outside the stream")
    if len(time) == 1:
        return np.zeros(len(grid), dtype=np.intp), np.zeros(len(grid))
    k = np.clip(np.searchsorted(time, grid, side="right") - 1, 0, len(time) - 2)
    f = (grid - time[k]) / (time[k + 1] - time[k])
    return k, np.clip(f, 0.0, 1.0)


def linear(time: F64, values: F64, grid: F64) -> F64:
    """``values`` (M,) or (M, d) at the grid times, linearly interpolated."""
    k, f = _brackets(time, grid)
    v = np.asarray(values, dtype=float)
    if len(time) == 1:
        return np.repeat(v[:1], len(grid), axis=0)
    ff = f if v.ndim == 1 else f[:, None]
    out: F64 = v[k] + ff * (v[k + 1] - v[k])
    return out


def orientations(time: F64, q: F64, grid: F64) -> F64:
    """Unit quaternions (x, y, z, w) (M, 4) at the grid times, by SLERP; hemisphere-continuous.

    The messages' signs are first made continuous (a quaternion and its negation are the same
    rotation; recorders flip between them), so that each interpolation takes the short way.
    """
    k, f = _brackets(time, grid)
    qc = quat.continuous(quat.normalize(np.asarray(q, dtype=float)))
    if len(time) == 1:
        return np.repeat(qc[:1], len(grid), axis=0)
    out: F64 = quat.continuous(quat.slerp(qc[k], qc[k + 1], f))
    return out


def hold(time: F64, values: NDArray[np.generic], grid: F64) -> NDArray[np.generic]:
    """The last message's value at or before each grid time (zero-order hold)."""
    if len(time) == 0 or grid[0] < time[0]:
        raise IfreconError("internal error: zero-order hold before the stream's first message")
    k = np.searchsorted(time, grid, side="right") - 1
    out: NDArray[np.generic] = np.asarray(values)[k]
    return out


def grid(start: float, stop: float, rate: float) -> F64:
    """Times [s] from ``start`` every 1/``rate`` [Hz] up to ``stop`` (within a nanosecond)."""
    n = int(np.floor((stop - start) * rate + 1e-6)) + 1
    out: F64 = start + np.arange(n) / rate
    return out


__all__ = ["grid", "hold", "linear", "orientations"]

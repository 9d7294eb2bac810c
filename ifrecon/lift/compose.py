"""Algorithm 4 of the paper, ReconstructSegments: time warp, merge, reconcile.

Two consecutive segments S1, S2 share a pose at their junction: S2's entry is S1's last
sample. After warping both paths to the same number of steps n = max(n1, n2):

* positions add their displacements (base frame)::

      p(k) = p1(k) + (p2(k) - p2(0))

* rotations compose in the order they were demonstrated, in the interface's frame.
  Base frame (world increments, S1's first)::

      R(k) = R2(k) R2(0)ᵀ · R1(k)

  Tool frame (body increments)::

      R(k) = R1(k) · R1(n)ᵀ R2(k)

  Either way R(0) = R1(0) and R(n) = R2(n): the merged segment starts where S1 starts and
  ends exactly where S2 ends;
* the mask is the union of the two segments' dimensions (OR);
* clearance reconciles as the pointwise minimum;
* the gripper follows S2 (both are constant and equal when the task constraint holds);
* time follows the longer segment, so the merged segment lasts max(T1, T2).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ifrecon.core import quaternion as quat
from ifrecon.lift.segment import Segment

F64 = NDArray[np.float64]


def warp_grid(n_from: int, n_to: int) -> tuple[NDArray[np.int64], F64]:
    """Lower indices and fractions that resample a path of ``n_from`` steps to ``n_to``.

    Both paths run over the same normalised parameter s ∈ [0, 1]; the end points map exactly
    (fraction 0 at the start, 1 at the end).
    """
    if n_from == 0:
        return np.zeros(n_to + 1, dtype=np.int64), np.zeros(n_to + 1)
    u = np.arange(n_to + 1) * (n_from / n_to)
    i0 = np.minimum(np.floor(u).astype(np.int64), n_from - 1)
    f = u - i0
    f[-1] = 1.0
    return i0, f


def time_warp(seg: Segment, steps: int) -> tuple[F64, F64, F64, F64 | None]:
    """Resample a segment's path to ``steps`` steps.

    Positions, gripper and clearance are interpolated linearly, orientations by SLERP.

    Returns:
        (p, q, g, c) with ``steps + 1`` rows each; ``c`` is None when the segment has none.
    """
    if steps == seg.steps:
        return seg.p, seg.q, seg.g, seg.c
    i0, f = warp_grid(seg.steps, steps)
    i1 = np.minimum(i0 + 1, seg.steps)
    w = f[:, None]
    p = seg.p[i0] * (1.0 - w) + seg.p[i1] * w
    q = quat.slerp(seg.q[i0], seg.q[i1], f)
    g = seg.g[i0] * (1.0 - f) + seg.g[i1] * f
    c = None if seg.c is None else seg.c[i0] * (1.0 - f) + seg.c[i1] * f
    return p, q, g, c


def reconcile(c1: F64 | None, c2: F64 | None) -> F64 | None:
    """Environment reconciliation: the pointwise minimum of two clearances [m]."""
    if c1 is None or c2 is None:
        return c2 if c1 is None else c1
    return np.minimum(c1, c2)


def merge_segments(s1: Segment, s2: Segment, frame: str = "base") -> Segment:
    """Compose two consecutive segments into one (Algorithm 4, formulas in the docstring).

    Args:
        s1: The earlier segment.
        s2: The later segment; its path's entry is ``s1``'s last pose.
        frame: ``"base"`` or ``"tool"``: the frame in which rotations compose.
    """
    steps = max(s1.steps, s2.steps)
    p1, q1, _g1, c1 = time_warp(s1, steps)
    p2, q2, g2, c2 = time_warp(s2, steps)
    p = p1 + (p2 - p2[0])
    if frame == "tool":
        q = quat.multiply(quat.multiply(q1, quat.conjugate(q1[-1])), q2)
    else:
        q = quat.multiply(quat.multiply(q2, quat.conjugate(q2[0])), q1)
    # The algebra gives these ends exactly; set them so rounding does not accumulate.
    p[0], p[-1] = s1.p[0], s2.p[-1]
    q[0], q[-1] = s1.q[0], s2.q[-1]
    longer = s1 if s1.steps >= s2.steps else s2
    return Segment(
        rows=np.concatenate((s1.rows, s2.rows)),
        modes=s1.modes + s2.modes,
        dims=s1.dims | s2.dims,
        short=False,
        t=longer.t,
        p=p,
        q=q,
        g=g2.copy(),
        c=reconcile(c1, c2),
        first=s1.first,
        parts=(s1, s2),
    )


def _rows_at(seg: Segment, steps: int) -> int:
    """How many of a segment's raw rows belong to its first ``steps`` steps (by fraction)."""
    return round(len(seg.rows) * steps / max(seg.steps, 1))


def head(seg: Segment, steps: int) -> Segment:
    """The first ``steps`` steps of a segment: path points 0 … steps.

    Together with :func:`tail` at the same ``steps`` it covers the segment exactly: the tail's
    entry is the head's last point. Raw rows are shared out by fraction (for reporting).
    """
    cut = slice(0, steps + 1)
    r = _rows_at(seg, steps)
    return Segment(
        rows=seg.rows[:r], modes=seg.modes, dims=seg.dims, short=seg.short, t=seg.t[cut],
        p=seg.p[cut], q=seg.q[cut], g=seg.g[cut], c=None if seg.c is None else seg.c[cut],
        first=seg.first, joints=None if seg.joints is None else seg.joints[cut],
    )


def tail(seg: Segment, steps: int) -> Segment:
    """The segment after its first ``steps`` steps: path points steps … n."""
    cut = slice(steps, None)
    r = _rows_at(seg, steps)
    return Segment(
        rows=seg.rows[r:], modes=seg.modes, dims=seg.dims, short=seg.short, t=seg.t[cut],
        p=seg.p[cut], q=seg.q[cut], g=seg.g[cut], c=None if seg.c is None else seg.c[cut],
        first=False, joints=None if seg.joints is None else seg.joints[cut],
    )

"""Assembling the lifted demonstration from its segments, in time order.

Both the paper's lift and the kinematics-aware one end here (and the kinematics-aware one
again after each merge it takes back).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ifrecon.core.demonstration import Demonstration
from ifrecon.core.interface import DIMENSIONS
from ifrecon.lift.segment import Segment


class Assembly(NamedTuple):
    """A lifted demonstration and where its segments lie in it.

    Attributes:
        demo: The lifted demonstration (joints None).
        segment_of: Segment index of every sample (N,); sample 0 belongs to segment 0.
        starts: First sample of each segment.
    """

    demo: Demonstration
    segment_of: NDArray[np.int64]
    starts: list[int]


def assemble(raw: Demonstration, segments: list[Segment]) -> Assembly:
    """Lay ``segments`` end to end after ``raw``'s first sample: the lifted demonstration.

    Each segment's samples follow the one before; where no time has been removed yet, the raw
    clock is kept bit for bit, elsewhere each segment keeps its own intervals [s].
    """
    sizes = [s.steps for s in segments]
    n = 1 + sum(sizes)
    t = np.empty(n)
    p = np.empty((n, 3))
    q = np.empty((n, 4))
    g = np.empty(n)
    c = None if raw.clearance is None else np.empty(n)
    mode = np.empty(n, dtype=np.int64)
    mask = np.empty((n, len(DIMENSIONS)), dtype=bool)
    seg_of = np.empty(n, dtype=np.int64)
    # Sample 0 is the raw start pose: every segment's motion is relative to the one before.
    t[0], p[0], q[0], g[0] = raw.time[0], raw.position[0], raw.orientation[0], raw.gripper[0]
    mode[0], mask[0], seg_of[0] = raw.mode[0], raw.mask[0], 0
    if c is not None and raw.clearance is not None:
        c[0] = raw.clearance[0]
    starts = []
    k = 1
    clock = float(raw.time[0])
    for i, s in enumerate(segments):
        starts.append(k)
        m = s.steps
        if m == 0:
            continue
        # Where no time has been removed yet the raw clock is kept bit for bit.
        t[k:k + m] = s.t[1:] if s.t[0] == clock else clock + (s.t[1:] - s.t[0])
        p[k:k + m], q[k:k + m], g[k:k + m] = s.p[1:], s.q[1:], s.g[1:]
        if c is not None and s.c is not None:
            c[k:k + m] = s.c[1:]
        mode[k:k + m] = s.mode
        mask[k:k + m] = s.dims
        seg_of[k:k + m] = i
        k += m
        clock = float(t[k - 1])
    lifted = Demonstration(
        time=t, position=p, orientation=q, gripper=g, mode=mode, interface=raw.interface,
        mask=mask, clearance=c, joints=None, robot=raw.robot, source=raw.source,
    )
    return Assembly(lifted, seg_of, starts)

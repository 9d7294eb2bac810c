"""Assembling the lifted demonstration from its segments, in time order.

Both the paper's lift and the kinematics-aware one end here (and the kinematics-aware one
again after each merge it takes back).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ifrecon.core.demonstration import Demonstration
from ifrecon.lift.segment import Segment


class Assembly(NamedTuple):
    """A lifted demonstration and where its segments lie in it.

    Attributes:
        demo: The lifted demonstration (joints None).
        segment_of: Segment index of every sample (N,); sample 0 belongs to segment 0.
        starts: First sample of each segment.
        source_rows: The raw sample every lifted sample comes from (N,), each segment's
            :attr:`~ifrecon.lift.segment.Segment.source_rows` (sample 0 is raw sample 0);
            None when a segment does not know its own.
    """

    demo: Demonstration
    segment_of: NDArray[np.int64]
    starts: list[int]
    source_rows: NDArray[np.int64] | None = None


def assemble(raw: Demonstration, segments: list[Segment]) -> Assembly:
    """Lay ``segments`` end to end after ``raw``'s first sample: the lifted demonstration.

    Each segment's samples follow the one before; where no time has been removed yet, the raw
    clock is kept bit for bit, elsewhere each segment keeps its own intervals [s].
    """
    sizes = [s.steps for s in segments]
    starts = np.cumsum([1, *sizes[:-1]]).tolist() if segments else []
    live = [i for i, m in enumerate(sizes) if m > 0]
    counts = [1] + [sizes[i] for i in live]
    # Sample 0 is the raw start pose: every segment's motion is relative to the one before.
    t = np.concatenate([raw.time[:1], *(segments[i].t[1:] for i in live)])
    # Where no time has been removed yet the raw clock is kept bit for bit; elsewhere a
    # segment's clock is shifted to start at the previous one's end. The scalar arithmetic
    # below is the array arithmetic's, so each end is the shifted array's last value.
    clock = float(raw.time[0])
    clocks, origins, shifted = [clock], [clock], [False]
    for i in live:
        s = segments[i]
        t0 = s.t[0]
        moved = bool(t0 != clock)
        clocks.append(clock)
        origins.append(float(t0))
        shifted.append(moved)
        clock = float(clock + (s.t[-1] - t0)) if moved else float(s.t[-1])
    if any(shifted):
        rows = np.repeat(shifted, counts)
        base = np.repeat(clocks, counts)[rows]
        t[rows] = base + (t[rows] - np.repeat(origins, counts)[rows])
    p = np.concatenate([raw.position[:1], *(segments[i].p[1:] for i in live)])
    q = np.concatenate([raw.orientation[:1], *(segments[i].q[1:] for i in live)])
    g = np.concatenate([raw.gripper[:1], *(segments[i].g[1:] for i in live)])
    c = None
    if raw.clearance is not None:
        pieces = [raw.clearance[:1]]
        for i in live:
            seg_c = segments[i].c
            pieces.append(np.empty(sizes[i]) if seg_c is None else seg_c[1:])
        c = np.concatenate(pieces)
    mode = np.repeat(np.array([raw.mode[0], *(segments[i].mode for i in live)],
                              dtype=np.int64), counts)
    mask = np.repeat(np.array([raw.mask[0], *(segments[i].dims for i in live)], dtype=bool),
                     counts, axis=0)
    seg_of = np.repeat(np.array([0, *live], dtype=np.int64), counts)
    for a in (t, p, q, g, c, mode):
        if a is not None:  # read-only: the demonstration takes them without copying
            a.flags.writeable = False
    lifted = Demonstration(
        time=t, position=p, orientation=q, gripper=g, mode=mode, interface=raw.interface,
        mask=mask, clearance=c, joints=None, robot=raw.robot, source=raw.source, task=raw.task,
        scene=raw.scene,
    )
    sources = None
    if all(segments[i].source_rows is not None for i in live):
        sources = np.concatenate([np.zeros(1, dtype=np.int64),
                                  *(np.asarray(segments[i].source_rows)[1:] for i in live)])
        sources.flags.writeable = False
    return Assembly(lifted, seg_of, starts, sources)

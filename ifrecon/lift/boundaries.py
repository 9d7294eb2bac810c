"""Segment boundaries of a lifted demonstration, read back from its control-mode mask.

A lifted file records which dimensions each sample moves; where that changes, one segment
ends and the next begins. The reasons are found again with the lift's own constraints
(:mod:`ifrecon.lift.constraints`), so a viewer marks exactly what the lift kept apart.
"""

from __future__ import annotations

import itertools

import numpy as np

from ifrecon.core.demonstration import Demonstration
from ifrecon.core.params import ReconstructionParams
from ifrecon.lift.constraints import EnvironmentConstraint, TaskConstraint, violations_many
from ifrecon.lift.segment import Segment


def mask_segments(demo: Demonstration) -> list[Segment]:
    """The runs of equal mask as segments, each with its entry sample as the lift builds them.

    A lifted demonstration's sample 0 is the raw start pose, with the raw first mode: it
    belongs to the first segment whatever its mask.
    """
    change = np.flatnonzero((demo.mask[1:] != demo.mask[:-1]).any(axis=1)) + 1
    if demo.is_lifted:
        change = change[change > 1]
    edges = [0, *change.tolist(), len(demo)]
    out = []
    for k, (a, b) in enumerate(itertools.pairwise(edges)):
        entry = a if k == 0 else a - 1
        path = slice(entry, b)
        out.append(Segment(
            rows=np.arange(a, b), modes=tuple(dict.fromkeys(demo.mode[a:b].tolist())),
            dims=demo.mask[a].copy(), short=False, t=demo.time[path], p=demo.position[path],
            q=demo.orientation[path], g=demo.gripper[path],
            c=None if demo.clearance is None else demo.clearance[path], first=k == 0))
    return out


def read_boundaries(demo: Demonstration, params: ReconstructionParams | None = None
                    ) -> list[tuple[int, tuple[str, ...]]]:
    """Each boundary's first sample and why it is there, as the lift reports it.

    ``task`` where the gripper changes on either side, ``environment`` where either side comes
    closer than δ [m] to an obstacle, else ``interface-preserved`` (a merge the lift did not
    make, or took back).
    """
    params = params or ReconstructionParams()
    checks = (EnvironmentConstraint(params.delta), TaskConstraint(params.gripper_tolerance))
    segments = mask_segments(demo)
    reasons = violations_many(segments, checks)
    return [(int(segments[i].rows[0]),
             tuple(dict.fromkeys(reasons[i - 1] + reasons[i])) or ("interface-preserved",))
            for i in range(1, len(segments))]

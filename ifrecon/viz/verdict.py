"""What the viewer marks on the robot: where a demonstration fails, or how close it comes.

From a :class:`~ifrecon.feasibility.check.FeasibilityReport`: for an infeasible one, the first
failing row, the joint or link to highlight and the reason; for a feasible one, the joint that
comes nearest its limit (and where) and the least singular moment (the smallest σ_min/σ_max
of the scaled Jacobian). From a :class:`~ifrecon.lift.reconstruction.Reconstruction`: the
lift's decision on each final segment (accepted, split, rejected, kept for a constraint).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

DECISIONS = ("accepted", "split", "rejected", "kept", "unchanged")
"""A final segment's decision: composed by an accepted merge, a merged piece of a split, left
as demonstrated by a rejected merge, kept apart for a constraint (task, environment, short),
or unchanged (nothing proposed to merge it)."""


@dataclass(frozen=True)
class Marks:
    """The facts a view marks.

    Attributes:
        feasible: The report's verdict.
        row: The first failing row (infeasible), else the row of the nearest approach to a
            limit; None when there is nothing to mark.
        reason: The failure's sentence, or what the mark says for a feasible demo.
        links: Links to highlight at ``row`` (the failing joint's link, or the links the
            reason names).
        joint: The joint involved, if any.
        singular_row: For a feasible demo, the row of the least singular moment (smallest
            σ_min/σ_max), else None.
        singular: That smallest σ_min/σ_max.
    """

    feasible: bool
    row: int | None
    reason: str
    links: tuple[str, ...] = ()
    joint: str | None = None
    singular_row: int | None = None
    singular: float = math.nan


def _child_links(robot: Any, joint: str) -> tuple[str, ...]:
    """The links moved directly by ``joint`` (its child link in the model)."""
    model = robot.model
    if joint not in model.names:
        return ()
    j = model.getJointId(joint)
    return tuple(f.name for f in model.frames
                 if f.parentJoint == j and str(f.type).endswith("BODY"))


def _flange_links(robot: Any) -> tuple[str, ...]:
    """The link the robot's flange (and so its tool) is fixed to."""
    model = robot.model
    if not model.existFrame(robot.flange_frame):
        return ()
    j = model.frames[model.getFrameId(robot.flange_frame)].parentJoint
    return tuple(f.name for f in model.frames
                 if f.parentJoint == j and str(f.type).endswith("BODY"))[:1]


def marks(report: Any, robot: Any, links: tuple[str, ...] = ()) -> Marks:
    """What to mark for ``report`` on ``robot`` (whose drawn links are ``links``)."""
    if not len(report.joints):
        return Marks(bool(report.feasible), None, "")
    if not report.feasible:
        failure = report.failure
        row = report.first_failure if report.first_failure is not None else \
            (failure.row if failure is not None else None)
        reason = failure.reason if failure is not None else report.reason
        joint = failure.joint if failure is not None else None
        named = tuple(k for k in links if re.search(rf"\b{re.escape(k)}\b", reason))
        if not named and re.search(r"\btool\b", reason):  # the tool hangs on the flange's link
            named = _flange_links(robot)
        hit = named or (_child_links(robot, joint) if joint else ())
        return Marks(False, row, reason, tuple(k for k in hit if k in links) or hit, joint)
    margin = np.where(np.isfinite(report.margin), report.margin, np.inf)
    row = joint = None
    reason = ""
    if np.isfinite(margin).any():
        r, j = np.unravel_index(int(np.argmin(margin)), margin.shape)
        row, joint = int(r), report.joint_names[int(j)]
        reason = (f"{joint} nearest its limit: {math.degrees(float(margin[r, j])):.1f}° "
                  f"at row {row}")
    s = np.asarray(report.singularity, dtype=float)
    srow = int(np.nanargmin(s)) if np.isfinite(s).any() else None
    hit = _child_links(robot, joint) if joint else ()
    return Marks(True, row, reason, tuple(k for k in hit if k in links) or hit, joint, srow,
                 float(s[srow]) if srow is not None else math.nan)


def segment_decisions(rec: Any) -> list[str]:
    """The lift's decision on each final segment of a reconstruction (see :data:`DECISIONS`)."""
    def label(s: Any) -> str:
        return "+".join(f"{a}-{b - 1}" for a, b in s.raw_ranges) + \
            f"[{','.join(s.dimensions)}]"

    split = {r for rec_ in rec.log if rec_.decision == "split" for r in rec_.result}
    rejected = {side for rec_ in rec.log if rec_.decision == "rejected"
                for side in (rec_.left, rec_.right)}
    preserved = set()
    for k, b in enumerate(rec.boundaries):
        if any(r.startswith("interface-preserved") for r in b.reasons):
            preserved |= {k, k + 1}
    out = []
    for k, s in enumerate(rec.segments):
        name = label(s)
        if s.merged and name in split:
            out.append("split")
        elif s.merged:
            out.append("accepted")
        elif name in rejected or k in preserved:
            out.append("rejected")
        elif s.constraints:
            out.append("kept")
        else:
            out.append("unchanged")
    return out

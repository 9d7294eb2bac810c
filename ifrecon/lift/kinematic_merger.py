"""The robot-aware merger: every candidate merge is tracked on the arm before it is accepted.

:class:`KinematicMerger` plugs into Algorithm 2
(:func:`ifrecon.lift.apply_constraints.apply_constraints`).
For a candidate pair (L, R) it composes the pair (Algorithm 4), tracks the merged path with
the IK stage from the joint state at which it begins in the reconstruction so far (the end of
the segment before L), and checks joint position, velocity and acceleration limits,
singularity, contact of the arm with itself and the table, and — with a scene — clearance to
the obstacles. Then:

* **accepted** — the merged segment executes; or it fails only on its timing (speed,
  acceleration, lag) and executes slowed down by one of the check's factors: it is then
  **retimed** — its times stretched by the smallest that executes — rather than split, as
  long as that still takes less time than the two segments one after the other;
* **split** — it does not, so only the part the arm can execute is composed. Two shapes keep
  the exact end pose: compose all of L with the first part of R, then the rest of R
  (``[L ⊕ R₁, R₂]``); or the first part of L, then its rest composed with R
  (``[L₁, L₂ ⊕ R]``). The split point starts from where tracking failed and moves back until
  the composed part executes, trying the larger composition first;
* **rejected** — no split executes: L and R stay sequential, as demonstrated.

A merged segment keeps its parts, so that a later check can take the merge back. Given the
demonstration the segments are stretches of (``source``, as
:class:`~ifrecon.lift.kinematic_lift.RobotStage` gives it), the parts are kept folded
(:mod:`ifrecon.lift.folding`): their path arrays (and a raw segment's joints) are built
again only if the merge is taken back.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from ifrecon.core.params import number_parameter
from ifrecon.exceptions import BadParameter, IfreconError
from ifrecon.feasibility.check import (
    SEARCHED,
    SLOWDOWNS,
    TIMING,
    Failure,
    Tolerances,
    judge,
    self_contact,
    self_model,
    track,
)
from ifrecon.feasibility.path_search import search_path
from ifrecon.ik.differential_ik import DifferentialIK, IKSettings
from ifrecon.lift.apply_constraints import MergeOutcome
from ifrecon.lift.compose import head, merge_segments, tail
from ifrecon.lift.folding import Stretches, fold
from ifrecon.lift.segment import Segment
from ifrecon.robot.model import Robot
from ifrecon.robot.scene import ClearanceModel

F64 = NDArray[np.float64]


class KinematicMerger:
    """Accept, split or reject candidate merges by what the arm can execute.

    Args:
        robot: The arm.
        frame: Frame the demonstration poses are of (default: the robot's tool frame).
        tolerances: What counts as executing.
        settings: IK settings.
        solver: QP backend.
        rotation_frame: Frame in which merged rotations compose (the interface's).
        clearance: Scene clearance model, or None to ignore obstacles.
        delta: Smallest clearance [m] a merged path may have to the scene.
        split: Try splits before rejecting.
        raw_failure: Row and reason where the raw demonstration itself fails on the arm, if
            it does: candidates with samples from there on are rejected without tracking,
            since the arm's state there is not known.
        search: When tracking a candidate fails on lag, a lost pose, speed or acceleration,
            search for a joint path (:func:`~ifrecon.feasibility.path_search.search_path`)
            before splitting or rejecting it: a tracker that lost its way is no reason. The
            search keeps clear of the arm itself and the table.
        self_collision: Judge every merged path for contact between the arm's links, the
            tool and the base, and with the table (as :func:`check_feasibility` does): a
            merge that folds the arm into itself or onto the table is split or rejected,
            with the contact as its reason.
        table: Height [m] of the table plane in the base frame, or None for no table.
        source: The demonstration the segments are stretches of, with its raw segments
            (:class:`~ifrecon.lift.folding.Stretches`), every composed segment among them
            composed in ``rotation_frame``: the parts of each merge are then kept folded.
            None keeps them whole.

    Raises:
        BadParameter: ``robot`` is not a :class:`Robot`, or ``delta`` is negative or not
            finite.
    """

    def __init__(self, robot: Robot, frame: str | None = None,
                 tolerances: Tolerances | None = None, settings: IKSettings | None = None,
                 solver: str = "active-set", rotation_frame: str = "base",
                 clearance: ClearanceModel | None = None, delta: float = 0.02,
                 split: bool = True, raw_failure: tuple[int, str] | None = None,
                 source: Stretches | None = None, search: bool = True,
                 self_collision: bool = True, table: float | None = 0.0) -> None:
        if not isinstance(robot, Robot):
            raise BadParameter("robot", robot, "a Robot (ifrecon.load_robot(name) builds one)")
        number_parameter("delta", delta, "a finite clearance ≥ 0 [m]", lowest=0.0)
        self.robot = robot
        self.ik = DifferentialIK(robot, frame, settings, solver)
        self.tol = tolerances or Tolerances()
        self.rotation_frame = rotation_frame
        self.clearance = clearance
        self.delta = delta
        self.split = split
        self.raw_failure = raw_failure
        self.source = source
        self.tracked_steps = 0  # work done, for benchmarks
        self.search = search
        self.searches = 0  # path searches run (each ≈ 0.05–0.5 s)
        # of the last execute(): the tracker's failure a path search found a way past
        self.searched: tuple[Failure, str] | None = None
        self.self_collision = self_collision
        self.table = table

    def __repr__(self) -> str:
        return f"KinematicMerger(robot={self.robot.name!r})"

    def execute(self, seg: Segment, start: F64) -> tuple[Segment, Failure | None]:
        """Track a segment's path from joint angles ``start``.

        Returns:
            The segment with its joints, and the first failure (None if the arm executes it).
        """
        self.searched = None
        tr = track(self.ik, start, seg.p, seg.q, seg.t, stop_at=self.tol)
        self.tracked_steps += len(tr.joints)
        failure = judge(tr, self.robot, self.tol, self.ik.settings.limit_margin,
                        poses=(seg.p, seg.q), frame=self.ik.frame, settings=self.ik.settings,
                        time=seg.t)
        if failure is None and not tr.complete:  # stopped early on a failure judge missed
            failure = Failure(len(tr.joints) - 1, "unreachable", "tracking stopped")
        joints = tr.joints
        if failure is not None and self.search and failure.kind in SEARCHED:
            # a tracker's failure is no reason to split or reject: search as the check does,
            # and take a path found unless it collides (the search knows no obstacles)
            found = search_path(self.robot, seg.p, seg.q, seg.t, start, True, tr, failure.row,
                                frame=self.ik.frame, tolerances=self.tol,
                                settings=self.ik.settings, acceleration=self.robot.acceleration,
                                avoid=self_model(self.robot, True, self.table))
            self.searches += 1
            if found.found and found.joints is not None:
                self.searched = (failure, found.method)
                joints, failure = found.joints, None
        if failure is None and self.clearance is not None:
            dist, pairs = self.clearance.along(joints)
            bad = np.flatnonzero(dist < self.delta)
            if len(bad):
                k = int(bad[0])
                part, obst = pairs[k]
                failure = Failure(k, "environment", f"clearance {dist[k]:.3f} m < δ "
                                  f"{self.delta:g} m between {part} and {obst!r} at row {k}",
                                  part, float(dist[k]))
        if failure is None and self.self_collision:
            failure = self_contact(self.robot, True, self.table, joints, len(joints))
        return replace(seg, joints=joints), failure

    def _start(self, left: Segment, before: Segment | None) -> F64:
        src = before if before is not None and before.joints is not None else None
        if src is not None and src.joints is not None:
            return np.array(src.joints[-1])
        if left.joints is None:
            # The caller's doing, not a bug: segments carry joints only when the demonstration
            # has them, which reconstruct(..., robot=...) sees to by tracking it first.
            raise BadParameter("merger", self, "a KinematicMerger used with "
                               "reconstruct(demo, robot=...) or on a demonstration with joint "
                               "angles: the first segment has none to start from")
        return np.array(left.joints[0])

    def __call__(self, left: Segment, right: Segment, before: Segment | None = None
                 ) -> MergeOutcome:
        """Decide one candidate merge (see the module docstring)."""
        if self.raw_failure is not None:
            row, why = self.raw_failure
            if any(len(s.rows) and s.rows[-1] >= row for s in (left, right)):
                return MergeOutcome("rejected", (left, right),
                                    f"the raw demonstration already fails here (row {row}: "
                                    f"{why})", {"kind": "raw", "row": row})
        start = self._start(left, before)
        merged, failure = self.execute(merge_segments(left, right, self.rotation_frame), start)
        if failure is None:
            # The parts stay with the merge (the final check may take it apart), but a merged
            # part's own joints are not needed again: taken apart, it is tracked anew from
            # where the arm is then. Raw parts keep theirs (views of the raw joints, free).
            # Without this the joints of every intermediate merge stayed alive: 57 MB of an
            # hour's reconstruct --robot.
            lean = tuple(replace(p, joints=None) if isinstance(p, Segment) and p.parts else p
                         for p in merged.parts)
            kept = self._folded(replace(merged, parts=lean))
            if self.searched is None:
                return MergeOutcome("accepted", (kept,))
            lost, method = self.searched
            return MergeOutcome("accepted", (kept,), f"searched: {lost.reason} of the merged "
                                f"segment ({lost.row}/{merged.steps}); a path search "
                                f"({method}) found a path", lost.to_dict() | {
                                    "of": merged.steps, "search": method})
        detail = failure.to_dict() | {"of": merged.steps}
        reason = f"{failure.reason} of the merged segment ({failure.row}/{merged.steps})"
        if failure.kind in TIMING:  # retimed rather than split: the geometry may execute
            slowed = self._slowed(merged, start, left, right)
            if slowed is not None:
                seg, factor = slowed
                return MergeOutcome("accepted", (self._folded(seg),),
                                    f"retimed: {reason}; it executes slowed down "
                                    f"{factor:g}×", detail | {"slowdown": factor})
        if self.split:
            pieces = self._split(left, right, start, failure.row / max(merged.steps, 1))
            if pieces is not None:
                return MergeOutcome("split", pieces, reason, detail)
        return MergeOutcome("rejected", (left, right), reason, detail)

    def _slowed(self, merged: Segment, start: F64, left: Segment, right: Segment
                ) -> tuple[Segment, float] | None:
        """The merged segment at the smallest slow-down of :data:`SLOWDOWNS` that executes.

        Its times stretched by the factor about its start; None when none executes, or when
        the slowed merge would take as long as the two segments one after the other (then
        merging gains nothing).
        """
        sequential = (left.t[-1] - left.t[0]) + (right.t[-1] - right.t[0])
        t0 = merged.t[0]
        for factor in SLOWDOWNS:
            t = t0 + factor * (merged.t - t0)
            if t[-1] - t0 >= sequential:
                return None
            seg, failure = self.execute(replace(merged, t=t, joints=None), start)
            if failure is None:
                return seg, factor
        return None

    def _split(self, left: Segment, right: Segment, start: F64, at: float
               ) -> tuple[Segment, ...] | None:
        """Largest executable split of the pair, or None (see the module docstring)."""
        for f in (0.9 * at, 0.6 * at, 0.3 * at):
            k = int(f * right.steps)
            if 1 <= k < right.steps:  # [L ⊕ R₁, R₂]
                m, fail = self.execute(merge_segments(left, head(right, k),
                                                      self.rotation_frame), start)
                if fail is None:
                    rest, fail = self.execute(tail(right, k), _end(m))
                    if fail is None:
                        return (self._folded(m), rest)
            k = int((1.0 - f) * left.steps)
            if 1 <= k < left.steps:  # [L₁, L₂ ⊕ R]
                first, fail = self.execute(head(left, k), start)
                if fail is None:
                    m, fail = self.execute(merge_segments(tail(left, k), right,
                                                          self.rotation_frame), _end(first))
                    if fail is None:
                        return (first, self._folded(m))
        return None

    def _folded(self, merged: Segment) -> Segment:
        """``merged`` with its parts folded, when the source is known (module docstring)."""
        if self.source is None:
            return merged
        return replace(merged, parts=tuple(fold(p, self.source, self.rotation_frame)
                                           for p in merged.parts))


def _end(seg: Segment) -> F64:
    """Joint angles at a tracked segment's last point."""
    if seg.joints is None:
        # Internal invariant: _split only passes segments that execute() returned, and
        # execute() always sets their joints. Not an input error, hence IfreconError.
        raise IfreconError(f"internal error: segment {seg.describe()} has not been tracked")
    return np.array(seg.joints[-1])

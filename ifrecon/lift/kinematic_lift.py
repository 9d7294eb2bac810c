"""The robot-aware stage of reconstruction.

It gives the raw demo its joints, runs the kinematic merger, and checks the whole lifted
demonstration at the end.

:class:`RobotStage` wraps one reconstruction:

1. it tracks the raw demonstration once (from its recorded joints, or IK from home), so every
   raw segment knows its joint angles, and — with a scene — recomputes the raw clearance from
   the scene, so the environment constraint sees the arm's links as well as the tool. Of
   that check it keeps the verdict (:class:`~ifrecon.lift.feasibility_summary.FeasibilitySummary`),
   and the joints until :meth:`RobotStage.segments` has given each raw segment its own;
2. it provides the :class:`~ifrecon.lift.kinematic_merger.KinematicMerger` for Algorithm 2,
   which keeps the parts of its merges folded (:mod:`ifrecon.lift.folding`);
3. :meth:`finalize` walks the assembled output in time order from the raw start, keeping each
   segment's joints where they start at the current state and tracking the rest. Where that
   fails inside a composed segment (its start state differs from the one its candidate check
   assumed), the segment is taken apart into the segments it was composed from; where it fails
   in a raw segment, the nearest composed segment before it is; so too where the walked
   joints bring the arm into contact with itself or the table. Each step removes a merge, and
   with none left the output carries the raw joints: it is never less feasible than the input.
   The output's joints reproduce its poses, so ``check_feasibility`` judges them as recorded
   and passes wherever the final walk did (:meth:`RobotStage.judge`, once the segments are
   let go).

Memory, for the hour of ``tools/bench_e2e.py`` (360 000 samples): the stage's peak is now its
raw check's — the demonstration and the full report, as for ``ifrecon check`` — and every
later step stays below it; it held the report, two more copies of the samples and of the raw
joints, and every intermediate merge to the end before (1020 bytes a sample for the whole
command then, about 575 now). The one cost: a merge taken back in the final walk whose raw
parts were folded gets their joints back by running the raw check once more (the same check
of the same demonstration, so the same joints, bit for bit); the benchmark's hour takes no
merge back.
"""

from __future__ import annotations

import itertools
from functools import partial
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ifrecon.core.demonstration import Demonstration
from ifrecon.core.heap import release_freed_memory
from ifrecon.exceptions import IfreconError
from ifrecon.feasibility.check import (
    Failure,
    FeasibilityReport,
    Tolerances,
    check_feasibility,
    judge,
    self_contact,
    track,
)
from ifrecon.feasibility.retime import Retiming, executable
from ifrecon.ik.differential_ik import IKSettings
from ifrecon.lift.apply_constraints import MergeRecord
from ifrecon.lift.assemble import assemble
from ifrecon.lift.feasibility_summary import FeasibilitySummary
from ifrecon.lift.folding import Stretches
from ifrecon.lift.kinematic_merger import KinematicMerger
from ifrecon.lift.segment import Segment, SegmentLayout, gather_segments
from ifrecon.robot.model import Robot, load_robot
from ifrecon.robot.scene import ClearanceModel, Scene, load_scene

F64 = NDArray[np.float64]


class FinalCheck(NamedTuple):
    """What :meth:`RobotStage.finalize` ends with.

    Attributes:
        segments: The final segments (merges taken back where the arm could not execute).
        demo: The lifted demonstration, its joints (and, with a scene, clearance) filled in;
            :meth:`RobotStage.judge` gives its verdict.
        segment_of: Segment index of every lifted sample (N,).
        starts: First lifted sample of each segment.
        log: Records of the merges taken back.
        vetoed: The boundaries those created, with their reasons, by segment-pair identity.
        source_rows: The raw sample every lifted sample comes from (N,)
            (:class:`~ifrecon.lift.assemble.Assembly`), or None.
    """

    segments: list[Segment]
    demo: Demonstration
    segment_of: NDArray[np.int64]
    starts: list[int]
    log: list[MergeRecord]
    vetoed: dict[tuple[int, int], tuple[Segment, Segment, str]]
    source_rows: NDArray[np.int64] | None = None


class Judged(NamedTuple):
    """What :meth:`RobotStage.judge` ends with.

    Attributes:
        demo: The lifted demonstration with the joints its verdict is about.
        report: Its feasibility report.
        retiming: When the lifted demonstration was too fast for the arm, how it was retimed
            (:func:`~ifrecon.feasibility.retime.executable`); ``demo`` is then the retimed one.
    """

    demo: Demonstration
    report: FeasibilityReport
    retiming: Retiming | None = None


class RobotStage:
    """Robot-aware reconstruction of one demonstration (steps in the module docstring).

    Args:
        robot: The arm (name, TOML path or :class:`Robot`).
        demo: The raw demonstration.
        frame: Frame its poses are of (default: the robot's tool frame).
        scene: Obstacles (a :class:`Scene` or a scene file), or None.
        delta: Environment-constraint clearance δ [m].
        rotation_frame: Frame in which merged rotations compose (the interface's).
        tolerances: What counts as executing.
        settings: IK settings.
        solver: QP backend.
    """

    def __init__(self, robot: str | Robot, demo: Demonstration, *, frame: str | None = None,
                 scene: str | Scene | None = None, delta: float = 0.02,
                 rotation_frame: str = "base", tolerances: Tolerances | None = None,
                 settings: IKSettings | None = None, solver: str = "active-set") -> None:
        self.robot = load_robot(robot)
        self.frame = frame or self.robot.tool_frame
        self.robot.frame_id(self.frame)
        self.tol = tolerances or Tolerances()
        self.settings = settings
        self.solver = solver
        self.delta = delta
        self.clearance = None
        if scene is not None:
            self.clearance = ClearanceModel(self.robot, load_scene(scene), self.frame)
        report = self._check(demo)
        self.raw_report = FeasibilitySummary.of(report)
        # The demonstration the segments are stretches of, and its joints (until segments()
        # has copied them to the segments); the rest of the report goes now.
        self.prepared = demo
        if self.clearance is not None:
            dist, _ = self.clearance.along(report.joints)
            self.prepared = demo.with_(clearance=dist)
        self.start = np.array(report.joints[0])  # joint angles [rad] at the raw start
        self._joints: NDArray[np.float64] | None = report.joints
        # A raw segment folded into a merge drops its joints; should the merge be taken back,
        # they are the raw check's again: the same check of the same demonstration. (Not a
        # method of self: the stage and its stretches would hold each other, and whatever
        # they hold would outlive the lift until the garbage collector ran.)
        again = partial(check_feasibility, demo, self.robot, frame=self.frame, solver=solver,
                        tolerances=self.tol, settings=settings, scene=self.clearance)
        self.stretches = Stretches(self.prepared, lambda: again().joints)
        rep = self.raw_report
        raw_failure = None if rep.feasible else (int(rep.first_failure or 0), rep.reason)
        # The merger searches as the check does before it splits or rejects a merge the
        # tracker lost. It leaves contact to the final walk (finalize), which takes back a
        # merge whose joints touch the arm itself or the table: judged per candidate too, the
        # lift of tools/bench_lifting.py cost 3.23× its raw check instead of 2.5×.
        self.merger = KinematicMerger(self.robot, self.frame, self.tol, settings, solver,
                                      rotation_frame, self.clearance, delta,
                                      raw_failure=raw_failure, source=self.stretches,
                                      search=True, self_collision=False)

    def _check(self, demo: Demonstration, q0: Any = None) -> FeasibilityReport:
        return check_feasibility(demo, self.robot, q0=q0, frame=self.frame, solver=self.solver,
                                 tolerances=self.tol, settings=self.settings,
                                 scene=self.clearance)

    def segments(self, layout: SegmentLayout) -> list[Segment]:
        """The raw segments of ``layout`` (of :attr:`prepared`), each with its raw joints.

        No two share an array: each has copies of its joints, and views of the
        demonstration's samples (copies where its path skips some), so that Algorithm 2 frees
        what a segment held once it is merged (:mod:`ifrecon.lift.folding`). The joints are
        copied first and the raw check's let go, then the samples: the joints are never held
        twice. Call it once.

        Raises:
            IfreconError: called again (the raw check's joints are gone).
        """
        raw = self._joints
        if raw is None:
            raise IfreconError("internal error: RobotStage.segments() called twice: the raw "
                               "check's joints went to the first call's segments")
        joints = [np.take(raw, layout.path_index[a:b], axis=0)
                  for a, b in zip(layout.path_start.tolist(), layout.path_stop.tolist())]
        self._joints = raw = None
        segments = gather_segments(self.prepared, layout, joints=joints, separate=True)
        self.stretches.register(segments)
        return segments

    def finalize(self, segments: list[Segment], repair: bool = True) -> FinalCheck:
        """Give the assembled output its joints and take merges apart until it executes.

        Segments are walked in time order from the raw start configuration. A segment whose
        stored joint path starts at the current joint state (a raw segment after raw ones, a
        merge whose candidate check began there) keeps it; any other is tracked from the
        current state. Where that fails — or, with a scene, a composed segment comes closer
        than δ — a merge is taken apart (the failing composed segment, else the nearest one
        before the failing raw segment) and the walk starts over.

        Args:
            segments: The segments after Algorithm 2.
            repair: False to only judge the output (no merge is taken back): how the arm
                fares with a lift that was not checked, e.g. the paper's.
        """
        segments = list(segments)
        log: list[MergeRecord] = []
        vetoed: dict[tuple[int, int], tuple[Segment, Segment, str]] = {}
        ik = self.merger.ik
        margin = ik.settings.limit_margin
        raw_fail = self.raw_report.first_failure
        release_freed_memory()  # what Algorithm 2 freed, before the lifted arrays (core/heap.py)
        while True:
            lifted, seg_of, starts, sources = assemble(self.prepared, segments)
            joints = np.empty((len(lifted), self.robot.nv))
            state = self.start.copy()
            joints[0] = state
            failure: tuple[int, str, int] | None = None
            k = 1
            for j, seg in enumerate(segments):
                n = seg.steps
                if n == 0:
                    continue
                if seg.joints is not None and np.allclose(seg.joints[0], state, atol=1e-9) \
                        and _joins(joints, k, seg.joints, lifted.time, self.robot):
                    joints[k:k + n] = seg.joints[1:]
                else:
                    sl = slice(k - 1, k + n)
                    # the motion goes on across the seam: its velocity there bounds the
                    # first step's change (the acceleration limits hold at every seam)
                    moving = None if k < 2 else (joints[k - 1] - joints[k - 2]) / (
                        lifted.time[k - 1] - lifted.time[k - 2])
                    tr = track(ik, state, lifted.position[sl], lifted.orientation[sl],
                               lifted.time[sl], stop_at=self.tol, velocity=moving)
                    f = judge(tr, self.robot, self.tol, margin,
                              poses=(lifted.position[sl], lifted.orientation[sl]),
                              frame=self.frame, settings=self.settings,
                              time=lifted.time[sl])
                    if f is None and not tr.complete:
                        f = Failure(len(tr.joints) - 1, "unreachable", "tracking stopped")
                    # a raw stretch where the raw demonstration fails too is no reason to
                    # take merges back: the output is then as feasible as the input
                    raw_fails_here = (not seg.parts and raw_fail is not None
                                      and len(seg.rows) > 0 and seg.rows[-1] >= raw_fail)
                    if f is not None and repair and not raw_fails_here and (
                            seg.parts or any(x.parts for x in segments[:j])):
                        failure = (j, f.reason, k - 1 + f.row)
                        break
                    got = tr.joints[1:]
                    joints[k:k + len(got)] = got
                    if len(got) < n:  # a raw stretch that fails as the raw demo does
                        joints[k + len(got):k + n] = got[-1]
                k += n
                state = np.array(joints[k - 1])
            dist = None
            if failure is None and self.clearance is not None and repair:
                dist, pairs = self.clearance.along(joints)
                merged_rows = np.array([len(segments[j].parts) > 0 for j in seg_of])
                close = np.flatnonzero((dist < self.delta) & merged_rows)
                if len(close):
                    r = int(close[0])
                    failure = (int(seg_of[r]), f"clearance {dist[r]:.3f} m < δ {self.delta:g} "
                               f"m between {pairs[r][0]} and {pairs[r][1]!r} at row {r}", r)
            if failure is None and repair:
                failure = self._contact(segments, seg_of, joints)
            if failure is None:
                break
            j, reason, row = failure
            target = j if segments[j].parts else next(
                (i for i in range(j - 1, -1, -1) if segments[i].parts), None)
            if target is None:
                break
            seg = segments[target]
            parts = [p.unfold() for p in seg.parts]  # kept folded until now
            for a, b in itertools.pairwise(parts):
                vetoed[(id(a), id(b))] = (a, b, f"final check: {reason}")
            log.append(MergeRecord(0, seg.describe(), "", "rejected", f"final check: {reason}",
                                   tuple(p.describe() for p in parts),
                                   {"row": row, "segment": target}))
            segments[target:target + 1] = parts
        self.stretches.release()  # nothing is taken apart after this walk
        joints.flags.writeable = False  # the demonstration takes it as it is, not a copy
        final = lifted.with_(joints=joints, robot=self.robot.name,
                             clearance=dist if dist is not None else lifted.clearance)
        return FinalCheck(segments, final, seg_of, starts, log, vetoed, sources)

    def _contact(self, segments: list[Segment], seg_of: NDArray[np.intp], joints: F64
                 ) -> tuple[int, str, int] | None:
        """The first contact of the walked ``joints`` [rad] a merge is to blame for, if any.

        As (segment, reason, row). A contact in a raw stretch where the raw demonstration
        already fails, or before any merge, is the input's own: no merge is taken back.
        """
        m = self.merger
        found = self_contact(self.robot, True, m.table, joints, len(joints))
        if found is None:
            return None
        j = int(seg_of[found.row])
        seg, raw_fail = segments[j], self.raw_report.first_failure
        if not seg.parts and (not any(s.parts for s in segments[:j]) or (
                raw_fail is not None and len(seg.rows) > 0 and seg.rows[-1] >= raw_fail)):
            return None
        return j, found.reason, found.row

    def judge(self, demo: Demonstration) -> Judged:
        """The final check of the lifted demonstration :meth:`finalize` gave."""
        release_freed_memory()  # the segments', gone by now (core/heap.py)
        report = check_feasibility(demo, self.robot, frame=self.frame, solver=self.solver,
                                   tolerances=self.tol, settings=self.settings,
                                   scene=self.clearance)
        retiming = None
        if report.verdict == "too fast":  # retimed rather than given up (issue 15)
            demo, report, retiming = executable(
                demo, self.robot, report, frame=self.frame, solver=self.solver,
                tolerances=self.tol, settings=self.settings, scene=self.clearance)
        if report.joints is not demo.joints:
            # the check did not take them as recorded (their poses do not all match, e.g. a
            # raw stretch that fails as the raw demo does), so it tracked anew: the output
            # carries the joints the verdict is about, never others
            demo = demo.with_(joints=report.joints)
        return Judged(demo, report, retiming)


def _joins(joints: F64, k: int, following: F64, time: F64, robot: Robot) -> bool:
    """Whether ``following`` [rad] continues ``joints``' motion within the acceleration limits.

    ``following``'s row 0 is ``joints``' row k − 1, the seam; times [s] are ``time``'s.
    """
    if k < 2 or len(following) < 2:
        return True
    before = (joints[k - 1] - joints[k - 2]) / (time[k - 1] - time[k - 2])
    dt = time[k] - time[k - 1]
    after = (following[1] - following[0]) / dt
    return bool((np.abs(after - before) <= robot.acceleration * dt * (1 + 1e-6)).all())

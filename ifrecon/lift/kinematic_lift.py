"""The robot-aware stage of reconstruction.

It gives the raw demo its joints, runs the kinematic merger, and checks the whole lifted
demonstration at the end.

:class:`RobotStage` wraps one reconstruction:

1. it tracks the raw demonstration once (from its recorded joints, or IK from home), so every
   raw segment knows its joint angles, and — with a scene — recomputes the raw clearance from
   the scene, so the environment constraint sees the arm's links as well as the tool;
2. it provides the :class:`~ifrecon.lift.kinematic_merger.KinematicMerger` for Algorithm 2;
3. :meth:`finalize` walks the assembled output in time order from the raw start, keeping each
   segment's joints where they start at the current state and tracking the rest. Where that
   fails inside a composed segment (its start state differs from the one its candidate check
   assumed), the segment is taken apart into the segments it was composed from; where it fails
   in a raw segment, the nearest composed segment before it is. Each step removes a merge, and
   with none left the output carries the raw joints: it is never less feasible than the input.
   The output's joints reproduce its poses, so ``check_feasibility`` judges them as recorded
   and passes wherever the final walk did.
"""

from __future__ import annotations

import itertools
from typing import Any, NamedTuple

import numpy as np

from ifrecon.core.demonstration import Demonstration
from ifrecon.feasibility.check import (
    Failure,
    FeasibilityReport,
    Tolerances,
    check_feasibility,
    judge,
    track,
)
from ifrecon.ik.differential_ik import IKSettings
from ifrecon.lift.apply_constraints import MergeRecord
from ifrecon.lift.assemble import assemble
from ifrecon.lift.kinematic_merger import KinematicMerger
from ifrecon.lift.segment import Segment
from ifrecon.robot.model import Robot, load_robot
from ifrecon.robot.scene import ClearanceModel, Scene, load_scene


class FinalCheck(NamedTuple):
    """What :meth:`RobotStage.finalize` ends with.

    Attributes:
        segments: The final segments (merges taken back where the arm could not execute).
        demo: The lifted demonstration, its joints (and, with a scene, clearance) filled in.
        report: Its feasibility report.
        log: Records of the merges taken back.
        vetoed: The boundaries those created, with their reasons, by segment-pair identity.
    """

    segments: list[Segment]
    demo: Demonstration
    report: FeasibilityReport
    log: list[MergeRecord]
    vetoed: dict[tuple[int, int], tuple[Segment, Segment, str]]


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
        self.raw_report = self._check(demo)
        prepared = demo.with_(joints=self.raw_report.joints, robot=self.robot.name)
        if self.clearance is not None:
            dist, _ = self.clearance.along(self.raw_report.joints)
            prepared = prepared.with_(clearance=dist)
        self.prepared = prepared
        rep = self.raw_report
        raw_failure = None if rep.feasible else (int(rep.first_failure or 0), rep.reason)
        self.merger = KinematicMerger(self.robot, self.frame, self.tol, settings, solver,
                                      rotation_frame, self.clearance, delta,
                                      raw_failure=raw_failure)

    def _check(self, demo: Demonstration, q0: Any = None) -> FeasibilityReport:
        return check_feasibility(demo, self.robot, q0=q0, frame=self.frame, solver=self.solver,
                                 tolerances=self.tol, settings=self.settings,
                                 scene=self.clearance)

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
        while True:
            lifted, seg_of, _ = assemble(self.prepared, segments)
            joints = np.empty((len(lifted), self.robot.nv))
            state = np.array(self.raw_report.joints[0])
            joints[0] = state
            failure: tuple[int, str, int] | None = None
            k = 1
            for j, seg in enumerate(segments):
                n = seg.steps
                if n == 0:
                    continue
                if seg.joints is not None and np.allclose(seg.joints[0], state, atol=1e-9):
                    joints[k:k + n] = seg.joints[1:]
                else:
                    sl = slice(k - 1, k + n)
                    tr = track(ik, state, lifted.position[sl], lifted.orientation[sl],
                               lifted.time[sl], stop_at=self.tol)
                    f = judge(tr, self.robot, self.tol, margin,
                              poses=(lifted.position[sl], lifted.orientation[sl]),
                              frame=self.frame, settings=self.settings)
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
            if failure is None:
                break
            j, reason, row = failure
            target = j if segments[j].parts else next(
                (i for i in range(j - 1, -1, -1) if segments[i].parts), None)
            if target is None:
                break
            seg = segments[target]
            parts = list(seg.parts)
            for a, b in itertools.pairwise(parts):
                vetoed[(id(a), id(b))] = (a, b, f"final check: {reason}")
            log.append(MergeRecord(0, seg.describe(), "", "rejected", f"final check: {reason}",
                                   tuple(p.describe() for p in parts),
                                   {"row": row, "segment": target}))
            segments[target:target + 1] = parts
        final = lifted.with_(joints=joints, robot=self.robot.name,
                             clearance=dist if dist is not None else lifted.clearance)
        report = check_feasibility(final, self.robot, frame=self.frame, solver=self.solver,
                                   tolerances=self.tol, settings=self.settings,
                                   scene=self.clearance)
        if report.joints is not final.joints:
            # the check did not take them as recorded (their poses do not all match, e.g. a
            # raw stretch that fails as the raw demo does), so it tracked anew: the output
            # carries the joints the verdict is about, never others
            final = final.with_(joints=report.joints)
        return FinalCheck(segments, final, report, log, vetoed)

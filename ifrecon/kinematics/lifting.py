"""The robot-aware stage of reconstruction.

It gives the raw demo its joints, runs the kinematic merger, and checks the whole lifted
demonstration at the end.

:class:`RobotStage` wraps one reconstruction:

1. it tracks the raw demonstration once (from its recorded joints, or IK from home), so every
   raw segment knows its joint angles, and — with a scene — recomputes the raw clearance from
   the scene, so the environment constraint sees the arm's links as well as the tool;
2. it provides the :class:`~ifrecon.kinematics.merger.KinematicMerger` for Algorithm 2;
3. :meth:`finalize` tracks the assembled lifted demonstration from the raw start, in one
   continuous run — the same computation ``check_feasibility`` makes on the output, so the
   output passes it. Where that run fails inside a composed segment (its start state differs
   from the one its candidate check assumed), the segment is taken apart into the segments it
   was composed from; where it fails in a raw segment, the nearest composed segment before it
   is taken apart. Each step removes a merge, and with none left the output is the raw
   demonstration: the output is never less feasible than the input.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from typing import Any

import numpy as np

from ifrecon.demonstration import Demonstration
from ifrecon.kinematics.feasibility import FeasibilityReport, Tolerances, check_feasibility
from ifrecon.kinematics.ik import IKSettings
from ifrecon.kinematics.merger import KinematicMerger
from ifrecon.kinematics.robot import Robot, load_robot
from ifrecon.kinematics.scene import ClearanceModel, Scene, load_scene
from ifrecon.merge import MergeRecord
from ifrecon.segment import Segment

Assemble = Callable[[list[Segment]], tuple[Demonstration, Any]]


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
                 scene: str | Scene | None = None, delta: float = 0.05,
                 rotation_frame: str = "base", tolerances: Tolerances | None = None,
                 settings: IKSettings | None = None, solver: str = "osqp") -> None:
        self.robot = load_robot(robot)
        self.frame = frame or self.robot.tool_frame
        self.robot.frame_id(self.frame)
        self.tol = tolerances or Tolerances()
        self.settings = settings
        self.solver = solver
        self.delta = delta
        self.raw_report = self._check(demo)
        self.clearance = None
        prepared = demo.with_(joints=self.raw_report.joints, robot=self.robot.name)
        if scene is not None:
            self.clearance = ClearanceModel(self.robot, load_scene(scene), self.frame)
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
                                 tolerances=self.tol, settings=self.settings)

    def finalize(self, segments: list[Segment], assemble: Assemble
                 ) -> tuple[list[Segment], Demonstration, FeasibilityReport, list[MergeRecord],
                            dict[tuple[int, int], tuple[Segment, Segment, str]]]:
        """Check the assembled output and take merges apart until it executes.

        Returns:
            The final segments, the lifted demonstration (joints and, with a scene, clearance
            filled in), its feasibility report, log records of merges taken back, and the
            boundaries those created with their reasons.
        """
        segments = list(segments)
        log: list[MergeRecord] = []
        vetoed: dict[tuple[int, int], tuple[Segment, Segment, str]] = {}
        q0 = self.raw_report.joints[0]
        raw_fail = self.raw_report.first_failure
        while True:
            lifted, seg_of = assemble(segments)
            report = self._check(lifted.with_(joints=None), q0)
            row, reason = report.first_failure, report.reason
            dist = None
            if self.clearance is not None:
                dist, pairs = self.clearance.along(report.joints)
                merged_rows = np.array([len(segments[j].parts) > 0 for j in seg_of])
                close = np.flatnonzero((dist < self.delta) & merged_rows)
                if len(close) and (row is None or close[0] < row):
                    k = int(close[0])
                    row = k
                    reason = (f"clearance {dist[k]:.3f} m < δ {self.delta:g} m between "
                              f"{pairs[k][0]} and {pairs[k][1]!r} at row {k}")
            if row is None:
                break
            j = int(seg_of[row])
            if not segments[j].parts and raw_fail is not None and segments[j].rows[-1] >= raw_fail:
                break  # a raw segment where the raw demonstration fails too
            target = j if segments[j].parts else next(
                (i for i in range(j - 1, -1, -1) if segments[i].parts), None)
            if target is None:
                break  # only raw segments up to the failure
            seg = segments[target]
            parts = list(seg.parts)
            for a, b in itertools.pairwise(parts):
                vetoed[(id(a), id(b))] = (a, b, f"final check: {reason}")
            log.append(MergeRecord(0, seg.describe(), "", "rejected", f"final check: {reason}",
                                   tuple(p.describe() for p in parts),
                                   {"row": row, "segment": target}))
            segments[target:target + 1] = parts
        final = lifted.with_(joints=report.joints, robot=self.robot.name,
                             clearance=dist if dist is not None else lifted.clearance)
        return segments, final, report, log, vetoed

"""The paper's interface-aware reconstruction end to end, and its result object."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ifrecon.core.demonstration import Demonstration, require_demonstration
from ifrecon.core.interface import Interface, load_interface
from ifrecon.core.params import ReconstructionParams
from ifrecon.core.table import format_table
from ifrecon.exceptions import BadParameter, IfreconError
from ifrecon.lift.apply_constraints import Merger, MergeRecord, PaperMerger, apply_constraints
from ifrecon.lift.assemble import assemble
from ifrecon.lift.constraints import (
    Constraint,
    EnvironmentConstraint,
    ShortConstraint,
    TaskConstraint,
    checked_constraints,
    violations_many,
)
from ifrecon.lift.segment import layout_by_mode, segment_by_mode

if TYPE_CHECKING:
    from ifrecon.lift.kinematic_lift import RobotStage


@dataclass(frozen=True)
class SegmentSummary:
    """One segment of the lifted demonstration.

    Attributes:
        index: Position among the final segments (0-based).
        start: First lifted sample of the segment.
        stop: One past its last lifted sample.
        raw_ranges: Raw sample ranges ``(start, stop)`` composed into it.
        modes: Raw modes composed, in demonstrated order.
        dimensions: Dimension names it may move.
        constraints: Constraints it violates (``"task"``, ``"environment"``, ``"short"``...).
    """

    index: int
    start: int
    stop: int
    raw_ranges: tuple[tuple[int, int], ...]
    modes: tuple[int, ...]
    dimensions: tuple[str, ...]
    constraints: tuple[str, ...]

    @property
    def merged(self) -> bool:
        """True when it composes more than one raw segment."""
        return len(self.modes) > 1

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {"index": self.index, "start": self.start, "stop": self.stop,
                "raw_ranges": [list(r) for r in self.raw_ranges], "modes": list(self.modes),
                "dimensions": list(self.dimensions), "constraints": list(self.constraints)}


@dataclass(frozen=True)
class Boundary:
    """Why two consecutive final segments were not composed.

    Attributes:
        sample: First lifted sample after the boundary.
        raw_sample: First raw sample after the boundary.
        reasons: ``"task"``, ``"environment"``, ``"short"`` or a user constraint's name for a
            constrained side, and ``"interface-preserved: …"`` when the merger rejected the
            merge, keeping the sequence the interface imposed.
    """

    sample: int
    raw_sample: int
    reasons: tuple[str, ...]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {"sample": self.sample, "raw_sample": self.raw_sample,
                "reasons": list(self.reasons)}


@dataclass(frozen=True, eq=False)
class Reconstruction:
    """Result of :func:`reconstruct`.

    Attributes:
        raw: The demonstration as given.
        demo: The lifted demonstration.
        segments: The final segments, in time order.
        boundaries: The boundary between each pair of consecutive final segments.
        log: Every candidate merge of Algorithm 2, in the order proposed.
        segment_of: For each lifted sample, the index of its final segment, (N_lifted,).
        initial_segments: Number of segments Algorithm 1 produced.
        cycling: Raw samples dropped as transient mode cycling.
        dropped: Raw ranges of motionless segments shorter than ε that were dropped.
        passes: Passes of Algorithm 2.
        params: Parameters used.
        feasibility: With a robot: the final check of the lifted demonstration on it.
        raw_feasibility: With a robot: the verdict of the raw demonstration's check, a
            :class:`~ifrecon.lift.feasibility_summary.FeasibilitySummary` (its per-sample
            arrays are let go once the lift has its joints).
        retiming: With a robot, when the lifted demonstration was too fast for the arm: its
            :class:`~ifrecon.feasibility.retime.Retiming` (TOPP-RA within the limits; ``demo``
            is then the retimed one, and the paper's time-warped duration is
            ``retiming.original_duration``). None otherwise.
        source_rows: For each lifted sample, the raw sample it comes from (N_lifted,): the
            raw sample itself where the lift kept it; in a merged segment, the sample of the
            longer part at the same step of Algorithm 4's time warp (whose time the lifted
            sample carries; see :attr:`~ifrecon.lift.segment.Segment.source_rows`); after a
            retiming, that of the lifted sample at or before the retimed one's path
            parameter. Sample 0 comes from raw sample 0. A lift that merges nothing maps
            every sample to itself.
    """

    raw: Demonstration
    demo: Demonstration
    segments: tuple[SegmentSummary, ...]
    boundaries: tuple[Boundary, ...]
    log: tuple[MergeRecord, ...]
    segment_of: NDArray[np.int64]
    initial_segments: int
    cycling: NDArray[np.int64]
    dropped: tuple[tuple[int, int], ...]
    passes: int
    params: ReconstructionParams
    feasibility: Any = None
    raw_feasibility: Any = None
    retiming: Any = None
    source_rows: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))

    def count(self, decision: str) -> int:
        """Number of candidate merges with the given decision."""
        return sum(1 for r in self.log if r.decision == decision)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (the lifted arrays themselves are saved with ``ifrecon.save``)."""
        return {
            "source": self.raw.source,
            "interface": self.raw.interface.name,
            "raw": {"samples": len(self.raw), "duration_s": self.raw.duration},
            "lifted": {"samples": len(self.demo), "duration_s": self.demo.duration},
            "initial_segments": self.initial_segments,
            "cycling_samples_dropped": len(self.cycling),
            "short_segments_dropped": [list(r) for r in self.dropped],
            "passes": self.passes,
            "merges": {d: self.count(d) for d in ("accepted", "rejected", "split")},
            "segments": [s.to_dict() for s in self.segments],
            "boundaries": [b.to_dict() for b in self.boundaries],
            "log": [r.to_dict() for r in self.log],
            "robot": None if self.feasibility is None else {
                "raw": self.raw_feasibility.summary(), "lifted": self.feasibility.summary(),
                "retimed": None if self.retiming is None else {
                    "lifted_duration_s": self.retiming.original_duration,
                    "executable_duration_s": self.retiming.duration,
                    "limit_scale": self.retiming.scale, "seconds": self.retiming.seconds}},
        }

    def to_json(self) -> str:
        """``to_dict`` as indented JSON."""
        return json.dumps(self.to_dict(), indent=2)

    def __str__(self) -> str:
        """A human-readable summary with one row per final segment."""
        head = (
            f"{self.raw.source or 'demonstration'} ({self.raw.interface.name}): "
            f"{len(self.raw)} → {len(self.demo)} samples, "
            f"{self.raw.duration:.2f} s → {self.demo.duration:.2f} s\n"
            f"Algorithm 1: {self.initial_segments} segments, {len(self.cycling)} cycling "
            f"samples and {len(self.dropped)} motionless short segments dropped\n"
            f"Algorithm 2: {self.count('accepted')} merges accepted, "
            f"{self.count('rejected')} rejected, {self.count('split')} split "
            f"in {self.passes} passes → {len(self.segments)} segments\n"
        )
        rows = [
            [str(s.index), f"{s.start}-{s.stop - 1}",
             " ".join(f"{a}-{b - 1}" for a, b in s.raw_ranges),
             ",".join(map(str, s.modes)), ",".join(s.dimensions), ",".join(s.constraints) or "-"]
            for s in self.segments
        ]
        text = head + format_table(
            ["#", "lifted rows", "raw rows", "modes", "dims", "constraints"], rows
        )
        decided = [r for r in self.log if r.decision != "accepted"]
        if decided:
            text += "\nMerges not accepted:\n" + format_table(
                ["pass", "candidate", "decision", "reason"],
                [[str(r.pass_index or "final"), f"{r.left} + {r.right}".rstrip(" +"),
                  r.decision, r.reason] for r in decided])
        if self.feasibility is not None:
            for label, rep in (("raw", self.raw_feasibility), ("lifted", self.feasibility)):
                verdict = "feasible" if rep.feasible else \
                    f"INFEASIBLE from row {rep.first_failure}: {rep.reason}"
                text += f"{label} on {rep.robot}: {verdict}\n"
        return text


def default_constraints(params: ReconstructionParams) -> tuple[Constraint, ...]:
    """The paper's checks (Algorithm 3): environment (clearance < δ) then task (gripper)."""
    return (EnvironmentConstraint(params.delta), TaskConstraint(params.gripper_tolerance))


def reconstruct(
    demo: Demonstration,
    interface: str | Interface | None = None,
    *,
    params: ReconstructionParams | None = None,
    constraints: tuple[Constraint, ...] | None = None,
    merger: Merger | None = None,
    robot: Any = None,
    scene: Any = None,
    frame: str | None = None,
    solver: str = "active-set",
    tolerances: Any = None,
    repair: bool = True,
    **overrides: Any,
) -> Reconstruction:
    """Lift a demonstration into the robot's full control space (the paper's Algorithms 1–4).

    Args:
        demo: The demonstration, recorded through a limited interface.
        interface: Interface name, TOML path or object; defaults to ``demo.interface``. When
            given, the mask is re-derived from the modes under it.
        params: Parameters; defaults to :class:`ReconstructionParams()`.
        constraints: Checks that keep segments as demonstrated; default: the paper's
            environment (clearance < δ) and task (gripper change) constraints. Segments flagged
            short by Algorithm 1 are always kept.
        merger: Decides candidate merges; default
            :class:`~ifrecon.lift.apply_constraints.PaperMerger`, or with ``robot`` the
            :class:`~ifrecon.lift.kinematic_merger.KinematicMerger`.
        robot: None (the paper's algorithm), or a robot name / TOML path /
            :class:`~ifrecon.Robot`: every candidate merge is then tracked on the arm and
            accepted, split or rejected, and the output carries the joints that execute it.
        scene: With a robot, a scene file or :class:`~ifrecon.robot.scene.Scene`:
            clearance is computed from it for the tool and the arm's links, merges that come
            closer than δ are split or rejected, and the output's clearance is recomputed.
        frame: With a robot, the frame the demonstration's poses are of (default: the
            robot's tool frame).
        solver: With a robot, the IK's QP backend.
        tolerances: With a robot, :class:`~ifrecon.Tolerances` of the feasibility checks.
        repair: With a robot: True (default) checks every merge on the arm and takes back
            those the arm cannot execute; False lifts as the paper does (every merge accepted
            unchecked) and only judges the result on the arm — ``feasibility`` then says how
            the arm fares with the paper's lift.
        **overrides: Fields of :class:`ReconstructionParams` to change (``epsilon=50``...);
            ``epsilon`` and ``epsilon_s`` may not both be given.

    Returns:
        The lifted demonstration with its segments, boundaries and merge log. Without a
        robot its joints are None (a lifted path's joint angles are not guessed).

    Raises:
        BadParameter: ``demo`` is not a :class:`Demonstration` (a path, say), ``params`` is
            not :class:`ReconstructionParams`, a constraint lacks ``name`` or ``violated``,
            ``merger`` is not callable, or an override is unknown or out of range.
    """
    demo = require_demonstration(demo)
    if params is not None and not isinstance(params, ReconstructionParams):
        raise BadParameter("params", params, "a ReconstructionParams (or None for the defaults)")
    if merger is not None and not callable(merger):
        raise BadParameter("merger", merger, "a callable merger(left, right, before=None) "
                           "returning a MergeOutcome, such as ifrecon.PaperMerger()")
    if interface is not None:
        iface = load_interface(interface)
        if iface != demo.interface:
            demo = demo.with_(interface=iface, mask=None)
    params = (params or ReconstructionParams()).updated(**overrides)
    checks = (ShortConstraint(),) + (
        default_constraints(params) if constraints is None else checked_constraints(constraints)
    )
    raw = demo
    stage = None
    if robot is not None:
        from ifrecon.lift.kinematic_lift import RobotStage

        stage = RobotStage(robot, demo, frame=frame, scene=scene, delta=params.delta,
                           rotation_frame=demo.interface.frame, tolerances=tolerances,
                           solver=solver)
        demo = stage.prepared
        merger = merger or (stage.merger if repair else None)
    elif scene is not None:
        raise BadParameter("scene", scene, "a robot as well: clearance to a scene needs the "
                           "arm's geometry (pass robot=)")
    lift = _lift(demo, params, checks, merger or PaperMerger(demo.interface.frame), stage,
                 repair)
    lifted, feasibility, retiming = lift.demo, None, None
    sources = lift.source_rows
    if stage is not None:  # the segments are gone: the final check has the memory they had
        lifted, feasibility, retiming = stage.judge(lifted)
        if retiming is not None:
            sources = sources[retiming.held]
    return Reconstruction(
        raw=raw, demo=lifted, segments=lift.segments, boundaries=lift.boundaries,
        log=lift.log, segment_of=lift.segment_of, initial_segments=lift.initial_segments,
        cycling=lift.cycling, dropped=lift.dropped, passes=lift.passes, params=params,
        feasibility=feasibility,
        raw_feasibility=None if stage is None else stage.raw_report, retiming=retiming,
        source_rows=sources,
    )


class _Lift(NamedTuple):
    """What :func:`_lift` ends with: what a :class:`Reconstruction` keeps of the segments."""

    demo: Demonstration
    segments: tuple[SegmentSummary, ...]
    boundaries: tuple[Boundary, ...]
    log: tuple[MergeRecord, ...]
    segment_of: NDArray[np.int64]
    initial_segments: int
    cycling: NDArray[np.int64]
    dropped: tuple[tuple[int, int], ...]
    passes: int
    source_rows: NDArray[np.int64]


def _lift(demo: Demonstration, params: ReconstructionParams, checks: tuple[Constraint, ...],
          merger: Merger, stage: RobotStage | None, repair: bool) -> _Lift:
    """Algorithms 1 and 2 (with a robot stage, its final walk), summarised.

    The segments are this function's alone, so they go when it returns.
    """
    if stage is None:
        seg = segment_by_mode(demo, params)
        initial, cycling, dropped = len(seg.segments), seg.cycling, tuple(seg.dropped)
        result = apply_constraints(seg.segments, checks, merger)
    else:
        layout = layout_by_mode(demo, params)
        initial, cycling, dropped = len(layout), layout.cycling, tuple(layout.dropped)
        # A list nothing here keeps: Algorithm 2 lets each raw segment go as it merges it.
        # The layout goes first: the segments have indices of their own, and its are 5.8 MB
        # an hour (held in a list only to be popped off it into the call).
        held = [stage.segments(layout)]
        del layout
        result = apply_constraints(held.pop(), checks, merger)
    segments, log, vetoed = result.segments, list(result.log), dict(result.vetoed)
    if stage is not None:
        final = stage.finalize(segments, repair=repair)
        segments, lifted, seg_of, starts = final.segments, final.demo, final.segment_of, \
            final.starts
        sources = final.source_rows
        log += final.log
        vetoed.update(final.vetoed)
    else:
        lifted, seg_of, starts, sources = assemble(demo, segments)
    if sources is None:  # every segment the lift builds knows its sources: a bug if not
        raise IfreconError("internal error: a lifted segment does not know its raw samples")
    # The merge loop checked its final segments; the robot stage may have replaced some.
    reasons = result.reasons if stage is None else violations_many(segments, checks)
    stops = [*starts[1:], len(lifted)]
    summaries = tuple(
        SegmentSummary(i, 0 if i == 0 else starts[i], stops[i], tuple(s.ranges), s.modes,
                       s.dimension_names, reasons[i])
        for i, s in enumerate(segments)
    )
    boundaries = []
    for i in range(1, len(segments)):
        why = tuple(dict.fromkeys(reasons[i - 1] + reasons[i]))
        key = (id(segments[i - 1]), id(segments[i]))
        if key in vetoed:
            why += (f"interface-preserved: {vetoed[key][2]}",)
        row = int(segments[i].rows[0]) if len(segments[i].rows) else -1
        boundaries.append(Boundary(starts[i], row, why))
    return _Lift(lifted, summaries, tuple(boundaries), tuple(log), seg_of, initial, cycling,
                 dropped, result.passes, sources)

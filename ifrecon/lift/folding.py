"""Parts of composed segments kept without their arrays, and built again when needed.

The kinematics-aware lift keeps the parts of every merge it accepts, so that its final check
can take the merge back (:mod:`ifrecon.lift.kinematic_lift`). Until then a part's arrays
serve nothing, yet they were most of what the lift held: the raw segments' copies of the
demonstration's samples and of its joint angles, and the composed path of every
intermediate merge — for the hour of ``tools/bench_e2e.py`` about 70 MB at the end of
Algorithm 2, twice the demonstration itself. All follow from what the lift keeps anyway: a
raw stretch's path is the demonstration's samples at its path rows
(:attr:`~ifrecon.lift.segment.Segment.path_rows`), a raw segment's joints are the raw
check's there, and a composed segment's path is Algorithm 4 of its two parts. A folded part
keeps those (and any joints it was tracked with, which follow from nothing), and
:meth:`FoldedStretch.unfold` / :meth:`FoldedMerge.unfold` build the segment again, bit for
bit the arrays it had.

While the segment itself is still alive elsewhere — a pair that Algorithm 2 kept apart holds
its two segments, so that their boundary can be named — unfolding returns that very object,
so that lookups by identity find it as they did before it was folded.
"""

from __future__ import annotations

import weakref
from collections.abc import Callable, Iterable
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from ifrecon.core.demonstration import Demonstration
from ifrecon.lift.compose import merge_segments
from ifrecon.lift.segment import Part, Segment

F64 = NDArray[np.float64]


class Stretches:
    """The demonstration raw segments are stretches of, and their raw joint angles.

    Args:
        demo: The demonstration (with the clearance the lift uses).
        raw_joints: Gives the raw check's joint angles [rad] of every sample (N, nv) again;
            called only when a folded raw segment is built again (a merge taken back), at
            most once until :meth:`release`.
    """

    def __init__(self, demo: Demonstration, raw_joints: Callable[[], F64]) -> None:
        self.demo = demo
        self._raw_joints = raw_joints
        self._joints: F64 | None = None
        self._raw: weakref.WeakSet[Segment] = weakref.WeakSet()

    def register(self, segments: Iterable[Segment]) -> None:
        """Mark ``segments`` as raw: their joints are the raw ones at their path rows."""
        self._raw.update(segments)

    def is_raw(self, seg: Segment) -> bool:
        """True for a segment :meth:`register` marked (the object itself, not a copy)."""
        return seg in self._raw

    def joints_at(self, path_rows: NDArray[np.int64]) -> F64:
        """The raw joint angles [rad] at ``path_rows`` (len, nv)."""
        if self._joints is None:
            self._joints = self._raw_joints()
        return np.take(self._joints, path_rows, axis=0)

    def release(self) -> None:
        """Let go of the raw joints :meth:`joints_at` got (nothing is unfolded after this)."""
        self._joints = None


@dataclass(frozen=True, eq=False)
class FoldedStretch:
    """A stretch of the demonstration without its path arrays: its samples, taken again.

    Its raw and path indices are kept as runs of consecutive integers (:func:`runs_of`): a
    raw segment's rows skip only at cycling samples, so a few pairs stand for hundreds of
    indices (for the hour of ``tools/bench_e2e.py``, 5.8 MB of indices in 2,513 segments).

    Attributes:
        source: The demonstration it is a stretch of, and its raw joints.
        path_runs: The raw sample of every path point (n+1,), as runs (:func:`runs_of`).
        row_runs: The segment's raw sample indices, as runs.
        modes: Its raw modes.
        dims: Its control dimensions, (7,) bool.
        short: Its short flag.
        first: Whether it is the demonstration's first segment.
        joints: Its joint angles [rad] (n+1, nv) when they are not the raw ones, else None.
        raw_joints: Its joints are the raw ones at ``path_rows`` (taken again when unfolded).
        kept: The segment, for as long as something else keeps it alive.
    """

    source: Stretches
    path_runs: NDArray[np.int64]
    row_runs: NDArray[np.int64]
    modes: tuple[int, ...]
    dims: NDArray[np.bool_]
    short: bool
    first: bool
    joints: F64 | None
    raw_joints: bool
    kept: weakref.ref[Segment]

    def unfold(self) -> Segment:
        """The segment again, with the arrays it had (the same object while it lives)."""
        alive = self.kept()
        if alive is not None:
            return alive
        src, idx = self.source.demo, indices_of(self.path_runs)
        return Segment(
            rows=indices_of(self.row_runs), modes=self.modes, dims=self.dims, short=self.short,
            t=np.take(src.time, idx), p=np.take(src.position, idx, axis=0),
            q=np.take(src.orientation, idx, axis=0), g=np.take(src.gripper, idx),
            c=None if src.clearance is None else np.take(src.clearance, idx), first=self.first,
            joints=self.source.joints_at(idx) if self.raw_joints else self.joints,
            path_rows=idx, source_rows=idx)


@dataclass(frozen=True, eq=False)
class FoldedMerge:
    """A composed segment without its path arrays: its two parts, composed again.

    Attributes:
        parts: The two parts it was composed from, each a segment or folded.
        frame: The frame its rotations composed in (``"base"`` or ``"tool"``).
        joints: Its joint angles [rad] (n+1, nv), or None.
        kept: The segment, for as long as something else keeps it alive.
    """

    parts: tuple[Part, Part]
    frame: str
    joints: F64 | None
    kept: weakref.ref[Segment]

    def unfold(self) -> Segment:
        """The segment again, with the arrays it had (the same object while it lives)."""
        alive = self.kept()
        if alive is not None:
            return alive
        first, second = self.parts
        merged = merge_segments(first.unfold(), second.unfold(), self.frame)
        return replace(merged, joints=self.joints, parts=self.parts)


def fold(part: Part, source: Stretches, frame: str) -> Part:
    """``part`` as a composed segment keeps it: folded where it can be built again.

    A segment composed of two parts (by :func:`~ifrecon.lift.compose.merge_segments` in
    ``frame``: the caller's promise) folds with its parts folded in turn; a stretch of
    ``source`` (one with ``path_rows``) folds to its rows, dropping its joints if they are the
    raw ones (:meth:`Stretches.is_raw`); anything else — a stretch of a composed path, say —
    is kept as it is, and so is a part already folded.

    Args:
        part: A part of a composed segment.
        source: The demonstration the raw segments are stretches of.
        frame: The frame the composed segments' rotations composed in.
    """
    if not isinstance(part, Segment):
        return part
    if len(part.parts) == 2:
        first, second = (fold(p, source, frame) for p in part.parts)
        return FoldedMerge((first, second), frame, part.joints, weakref.ref(part))
    if not part.parts and part.path_rows is not None:
        raw = source.is_raw(part) and part.joints is not None
        return FoldedStretch(source, runs_of(part.path_rows), runs_of(part.rows), part.modes,
                             part.dims, part.short, part.first,
                             None if raw else part.joints, raw, weakref.ref(part))
    return part


def runs_of(index: NDArray[np.int64]) -> NDArray[np.int64]:
    """``index`` (n,) as its runs of consecutive integers: rows [start, stop) (runs, 2).

    Any integer sequence: a run is a stretch where each entry is the one before plus 1.
    :func:`indices_of` gives ``index`` back, the same int64 values.
    """
    index = np.asarray(index, dtype=np.int64)
    if len(index) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    breaks = np.flatnonzero(np.diff(index) != 1) + 1
    out = np.empty((len(breaks) + 1, 2), dtype=np.int64)
    out[:, 0] = index[np.r_[0, breaks]]
    out[:, 1] = index[np.r_[breaks - 1, len(index) - 1]] + 1
    return out


def indices_of(runs: NDArray[np.int64]) -> NDArray[np.int64]:
    """The integers of ``runs`` (runs, 2) [start, stop), in order (:func:`runs_of`'s inverse).

    Read-only, as the segments' indices are.
    """
    lengths = runs[:, 1] - runs[:, 0]
    out = np.arange(int(lengths.sum()), dtype=np.int64)
    out += np.repeat(runs[:, 0] - (np.cumsum(lengths) - lengths), lengths)
    out.flags.writeable = False
    return out

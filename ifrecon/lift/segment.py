"""Segments and Algorithm 1 of the paper, SegmentByMode.

A :class:`Segment` is a stretch of the demonstration recorded in one control mode (or, after
merging, several modes composed). It stores its *path*: the pose it starts from (its entry,
the last sample of the segment before it) followed by its own samples. Index 0 of every path
array is the entry; the segment's output samples are ``[1:]``. Storing the entry makes the
merge exact: two paths that share a pose at their junction compose into one that starts where
the first starts and ends where the second ends.

Deviations from the paper's Algorithm 1, each deliberate:

* A segment shorter than ε whose tool moves (more than ``still_position`` /
  ``still_rotation``) or whose gripper changes is **kept**, flagged ``short`` and never merged.
  Dropping it would lose displacement and break the trajectory's continuity. Only motionless
  short segments are dropped, and any residual motion they had is carried by the next kept
  segment's first step, so nothing is lost.
* The final segment is never dropped, so the lifted demonstration ends at the raw end pose.
* A one-sample transient is not dropped as mode cycling when the gripper changes at it.
* Consecutive segments of the same mode (left when a short segment between them is dropped, or
  the paper's 1,2,1 case) are one segment: the user never left that mode, and composing the two
  would erase a sequence the interface allowed to be simultaneous.
* Mode switches are detected between consecutive *kept* samples; this is the paper's
  comparison with one extra rule (the joining above).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ifrecon.core import quaternion as quat
from ifrecon.core.demonstration import LIFTED_MODE, Demonstration
from ifrecon.core.interface import DIMENSIONS
from ifrecon.core.params import ReconstructionParams

F64 = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Segment:
    """A stretch of trajectory, raw or composed, with its path arrays.

    Attributes:
        rows: Raw sample indices this segment's motion comes from, ascending (N_raw,).
        modes: Raw modes composed in it, in demonstrated order.
        dims: Control dimensions it may move, (7,) bool over ``DIMENSIONS``.
        short: Shorter than ε yet moving: kept but never merged.
        t: Path times [s] (n+1,), in the clock of the segment's longest raw part.
        p: Path positions [m] (n+1, 3).
        q: Path orientations, quaternions (x, y, z, w) (n+1, 4).
        g: Path gripper commands (n+1,).
        c: Path clearances [m] (n+1,), or None.
        first: True for the demonstration's first segment, whose entry is its own first
            sample (raw sample 0) rather than the previous segment's last.
        joints: Joint angles [rad] along the path (n+1, nv), when a robot-aware stage has
            tracked it (or the demonstration recorded them); else None.
        parts: The segments this one was composed from (empty for a raw segment), so that a
            later stage can take a merge back.
    """

    rows: NDArray[np.int64]
    modes: tuple[int, ...]
    dims: NDArray[np.bool_]
    short: bool
    t: F64
    p: F64
    q: F64
    g: F64
    c: F64 | None
    first: bool = False
    joints: F64 | None = None
    parts: tuple[Segment, ...] = ()

    @property
    def steps(self) -> int:
        """Number of output samples n (path length minus the entry)."""
        return len(self.t) - 1

    @property
    def raw_length(self) -> int:
        """Raw samples composed into this segment (the paper's length(S))."""
        return len(self.rows)

    @property
    def mode(self) -> int:
        """The raw mode if the segment is one mode, else 0 (lifted)."""
        return self.modes[0] if len(set(self.modes)) == 1 else LIFTED_MODE

    @property
    def own(self) -> slice:
        """Slice of the path arrays that holds the segment's own samples."""
        return slice(0, None) if self.first else slice(1, None)

    @property
    def ranges(self) -> list[tuple[int, int]]:
        """Raw sample ranges ``[(start, stop), ...]`` (half-open) covered by ``rows``."""
        breaks = np.flatnonzero(np.diff(self.rows) != 1) + 1
        starts = np.concatenate(([0], breaks))
        stops = np.concatenate((breaks, [len(self.rows)]))
        return [(int(self.rows[a]), int(self.rows[b - 1]) + 1) for a, b in zip(starts, stops)]

    @property
    def dimension_names(self) -> tuple[str, ...]:
        """Names of the dimensions in ``dims``."""
        return tuple(d for d, on in zip(DIMENSIONS, self.dims) if on)

    def describe(self) -> str:
        """Compact label, e.g. ``"120-340[vx]"`` or ``"120-340+341-500[vx,vy]"``."""
        parts = "+".join(f"{a}-{b - 1}" for a, b in self.ranges)
        return f"{parts}[{','.join(self.dimension_names)}]"


@dataclass(frozen=True)
class Segmentation:
    """Result of :func:`segment_by_mode`.

    Attributes:
        segments: The kept segments, in time order.
        cycling: Raw indices dropped as transient mode cycling.
        dropped: Raw index ranges ``(start, stop)`` of motionless segments shorter than ε.
        epsilon: ε used [samples].
    """

    segments: list[Segment]
    cycling: NDArray[np.int64]
    dropped: list[tuple[int, int]]
    epsilon: int


def cycling_samples(demo: Demonstration) -> NDArray[np.bool_]:
    """Samples of transient mode cycling, μ^{t−1} ≠ μ^t ≠ μ^{t+1} (Algorithm 1, line 5).

    Empty for interfaces with direct mode selection (``cycles = False``). A sample at which the
    gripper changes is never cycling.
    """
    m, g = demo.mode, demo.gripper
    out = np.zeros(len(m), dtype=bool)
    if not demo.interface.cycles or len(m) < 3:
        return out
    out[1:-1] = (m[:-2] != m[1:-1]) & (m[1:-1] != m[2:]) & (g[:-2] == g[1:-1]) & (g[1:-1] == g[2:])
    return out


def _moves(demo: Demonstration, entry: int, rows: NDArray[np.int64],
           params: ReconstructionParams) -> bool:
    dp = np.linalg.norm(demo.position[rows] - demo.position[entry], axis=1).max()
    da = quat.angle_between(demo.orientation[rows], demo.orientation[entry]).max()
    dg = np.abs(demo.gripper[rows] - demo.gripper[entry]).max()
    return bool(dp > params.still_position or da > params.still_rotation
                or dg > params.gripper_tolerance)


def path_of(demo: Demonstration, entry: int, rows: NDArray[np.int64]) -> NDArray[np.int64]:
    """Path indices: the entry sample followed by ``rows`` (without repeating the entry)."""
    body = rows[1:] if rows[0] == entry else rows
    return np.concatenate(([entry], body)).astype(np.int64)


def make_segment(demo: Demonstration, entry: int, rows: NDArray[np.int64], short: bool,
                 first: bool) -> Segment:
    """Build a one-mode segment of ``demo`` from its entry sample and its raw rows."""
    idx = path_of(demo, entry, rows)
    mode = int(demo.mode[rows[0]])
    return Segment(
        rows=rows, modes=(mode,), dims=np.asarray(demo.mask[rows].any(axis=0)), short=short,
        t=demo.time[idx], p=demo.position[idx], q=demo.orientation[idx], g=demo.gripper[idx],
        c=None if demo.clearance is None else demo.clearance[idx], first=first,
        joints=None if demo.joints is None else demo.joints[idx],
    )


def segment_by_mode(demo: Demonstration, params: ReconstructionParams | None = None
                    ) -> Segmentation:
    """Algorithm 1: split ``demo`` at mode switches (deviations in the module docstring).

    Runs in O(N) over samples plus O(1) numpy calls per segment.
    """
    params = params or ReconstructionParams()
    eps = params.min_samples(demo.time)
    cyc = cycling_samples(demo)
    kept = np.flatnonzero(~cyc)
    km = demo.mode[kept]
    starts = np.concatenate(([0], np.flatnonzero(km[1:] != km[:-1]) + 1))
    stops = np.concatenate((starts[1:], [len(kept)]))

    runs: list[list[NDArray[np.int64]]] = []  # kept runs; a joined run holds several parts
    shorts: list[bool] = []
    dropped: list[tuple[int, int]] = []
    last = 0  # last raw sample of the previous kept run: the next run's entry
    n_runs = len(starts)
    for k, (a, b) in enumerate(zip(starts, stops)):
        rows = kept[a:b]
        mode = km[a]
        if runs and demo.mode[runs[-1][0][0]] == mode:
            runs[-1].append(rows)  # same mode again after a dropped run: one segment
            shorts[-1] = sum(len(r) for r in runs[-1]) < eps
            last = int(rows[-1])
            continue
        if len(rows) < eps and k < n_runs - 1 and not _moves(demo, last, rows, params):
            dropped.append((int(rows[0]), int(rows[-1]) + 1))
            continue
        runs.append([rows])
        shorts.append(len(rows) < eps)
        last = int(rows[-1])

    segments: list[Segment] = []
    entry = 0
    for i, (parts, short) in enumerate(zip(runs, shorts)):
        rows = np.concatenate(parts)
        segments.append(make_segment(demo, entry, rows, short, first=i == 0))
        entry = int(rows[-1])
    return Segmentation(segments, np.flatnonzero(cyc), dropped, eps)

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

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ifrecon.core import quaternion as quat
from ifrecon.core.demonstration import LIFTED_MODE, Demonstration
from ifrecon.core.interface import DIMENSIONS
from ifrecon.core.params import ReconstructionParams

F64 = NDArray[np.float64]


_NAMES: dict[bytes, tuple[str, ...]] = {}
"""Dimension names by mask (as bytes): a mask has at most 2⁷ values, a lift many segments."""


class Part(Protocol):
    """One of the segments a composed segment was made of, as the composed segment keeps it.

    Either the :class:`Segment` itself or a stand-in without its path arrays that builds it
    again (:mod:`ifrecon.lift.folding`); :meth:`unfold` gives the segment either way.
    """

    def unfold(self) -> Segment:
        """The part as a segment, with its path arrays."""
        ...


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
            later stage can take a merge back; each may be kept folded (:class:`Part`).
        path_rows: The raw sample of every path point (n+1,) when the path is the
            demonstration's own samples (a raw segment, or a stretch of one); None for a
            composed or resampled path.
        source_rows: The raw sample every path point comes from (n+1,): its path row in a
            stretch of the demonstration; in a composed segment the longer part's source at
            the same step (Algorithm 4 keeps that part's samples and clock, and warps the
            other onto them; the first part's when both are as long), so that a composed
            point stands for the raw sample whose time it carries. None where unknown (a
            segment read back from a lifted file's mask).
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
    parts: tuple[Part, ...] = ()
    path_rows: NDArray[np.int64] | None = None
    source_rows: NDArray[np.int64] | None = None

    def unfold(self) -> Segment:
        """The segment itself (see :class:`Part`)."""
        return self

    if not TYPE_CHECKING:  # mypy would take any attribute of a Segment for this one
        def __getattr__(self, name: str) -> Any:
            # Reached only for an attribute the instance lacks: a path field of a segment
            # that takes its samples from the demonstration when read (gather_segments).
            source = self.__dict__.get("_taken_from")
            if source is not None and name in _TAKEN:
                return _take(source[0], _TAKEN[name], source[1])
            raise AttributeError(f"'Segment' object has no attribute {name!r}")

    @property
    def steps(self) -> int:
        """Number of output samples n (path length minus the entry)."""
        taken = self.__dict__.get("_taken_from")  # its path, not its time taken for this
        return len(self.t if taken is None else taken[1]) - 1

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
        return list(self._spans())

    def _spans(self) -> tuple[tuple[int, int], ...]:
        # Cached in the instance's __dict__ (a frozen dataclass has one): the merge log
        # describes every segment it proposes, and a merged segment's ranges are its parts'
        # joined (known_ranges), not read again from its rows.
        spans: tuple[tuple[int, int], ...] | None = self.__dict__.get("_spans_cache")
        if spans is None:
            breaks = np.flatnonzero(np.diff(self.rows) != 1) + 1
            starts = np.concatenate(([0], breaks))
            stops = np.concatenate((breaks, [len(self.rows)]))
            spans = tuple((int(self.rows[a]), int(self.rows[b - 1]) + 1)
                          for a, b in zip(starts, stops))
            self.__dict__["_spans_cache"] = spans
        return spans

    @property
    def dimension_names(self) -> tuple[str, ...]:
        """Names of the dimensions in ``dims``."""
        key = np.asarray(self.dims, dtype=bool).tobytes()
        names = _NAMES.get(key)
        if names is None:
            names = _NAMES[key] = tuple(d for d, on in zip(DIMENSIONS, self.dims) if on)
        return names

    def describe(self) -> str:
        """Compact label, e.g. ``"120-340[vx]"`` or ``"120-340+341-500[vx,vy]"``."""
        label: str | None = self.__dict__.get("_label_cache")
        if label is None:
            parts = "+".join(f"{a}-{b - 1}" for a, b in self._spans())
            label = f"{parts}[{','.join(self.dimension_names)}]"
            self.__dict__["_label_cache"] = label
        return label


def known_ranges(seg: Segment, ranges: tuple[tuple[int, int], ...]) -> Segment:
    """Give ``seg`` the raw ranges its builder already knows, so they are not read from rows.

    ``ranges`` must be what :attr:`Segment.ranges` would compute from ``seg.rows`` (maximal
    runs of consecutive raw indices, half-open); returns ``seg``.
    """
    seg.__dict__["_spans_cache"] = ranges
    return seg


def joined_ranges(first: Segment, second: Segment) -> tuple[tuple[int, int], ...] | None:
    """The raw ranges of ``first``'s rows followed by ``second``'s, or None if either has none.

    A run that crosses the join is one range, as :attr:`Segment.ranges` reads it.
    """
    if not (len(first.rows) and len(second.rows)):
        return None
    a, b = first._spans(), second._spans()
    if a[-1][1] == b[0][0]:
        return (*a[:-1], (a[-1][0], b[0][1]), *b[1:])
    return a + b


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


@dataclass(frozen=True)
class SegmentLayout:
    """Where Algorithm 1's segments lie in the demonstration, before any array is gathered.

    :func:`gather_segments` builds the segments from it. A stage that gives the segments
    joint angles of its own gathers them for :attr:`path_index` first, so that it can let go
    of its source before the other arrays are gathered.

    Attributes:
        rows: The raw samples the segments tile, in order (N_kept,): segment i has
            ``rows[offsets[i]:offsets[i + 1]]``.
        offsets: Where each segment's rows start, and one past the last (segments + 1,).
        modes: Each segment's raw mode.
        short: Each segment's flag: shorter than ε, yet moving.
        path_index: The raw sample of every path point, each segment's path (its entry, then
            its rows) laid end to end.
        path_start: Where each segment's path starts in ``path_index`` (segments,).
        path_stop: One past where it ends (segments,).
        cycling: Raw indices dropped as transient mode cycling.
        dropped: Raw index ranges ``(start, stop)`` of motionless segments shorter than ε.
        epsilon: ε used [samples].
    """

    rows: NDArray[np.int64]
    offsets: NDArray[np.int64]
    modes: list[int]
    short: list[bool]
    path_index: NDArray[np.int64]
    path_start: NDArray[np.int64]
    path_stop: NDArray[np.int64]
    cycling: NDArray[np.int64]
    dropped: list[tuple[int, int]]
    epsilon: int

    def __len__(self) -> int:
        """Number of segments."""
        return len(self.modes)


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
        joints=None if demo.joints is None else demo.joints[idx], path_rows=idx,
        source_rows=idx,
    )


def segment_by_mode(demo: Demonstration, params: ReconstructionParams | None = None
                    ) -> Segmentation:
    """Algorithm 1: split ``demo`` at mode switches (deviations in the module docstring).

    Runs in O(N) over samples: one Python step per run of equal mode (numpy only for the
    short runs tested for motion), then a fixed number of numpy calls for all segments.
    Each segment's arrays are views of one array per field (:func:`gather_segments`).
    """
    layout = layout_by_mode(demo, params)
    return Segmentation(gather_segments(demo, layout), layout.cycling, layout.dropped,
                        layout.epsilon)


def layout_by_mode(demo: Demonstration, params: ReconstructionParams | None = None
                   ) -> SegmentLayout:
    """Algorithm 1's segments of ``demo`` as raw sample indices (see :func:`segment_by_mode`)."""
    params = params or ReconstructionParams()
    eps = params.min_samples(demo.time)
    cyc = cycling_samples(demo)
    kept = np.flatnonzero(~cyc)
    km = demo.mode[kept]
    starts = np.concatenate(([0], np.flatnonzero(km[1:] != km[:-1]) + 1))
    stops = np.concatenate((starts[1:], [len(kept)]))

    lengths: list[int] = []  # raw samples of each segment (a joined one sums its parts)
    modes: list[int] = []
    dropped: list[tuple[int, int]] = []
    dropped_runs: list[int] = []
    last = 0  # last raw sample of the previous kept run: the next run's entry
    n_runs = len(starts)
    for k, (a, b, mode) in enumerate(zip(starts.tolist(), stops.tolist(),
                                         km[starts].tolist())):
        if modes and modes[-1] == mode:
            lengths[-1] += b - a  # same mode again after a dropped run: one segment
            last = int(kept[b - 1])
            continue
        if b - a < eps and k < n_runs - 1 and not _moves(demo, last, kept[a:b], params):
            dropped.append((int(kept[a]), int(kept[b - 1]) + 1))
            dropped_runs.append(k)
            continue
        lengths.append(b - a)
        modes.append(mode)
        last = int(kept[b - 1])

    rows = kept
    if dropped_runs:
        keep = np.ones(len(kept), dtype=bool)
        for k in dropped_runs:
            keep[starts[k]:stops[k]] = False
        rows = kept[keep]
    n_seg = len(lengths)
    off = np.zeros(n_seg + 1, dtype=np.int64)
    np.cumsum(lengths, out=off[1:])
    first_rows = rows[off[:-1]]
    entry = np.zeros(n_seg, dtype=np.int64)
    entry[1:] = rows[off[1:-1] - 1]
    need = first_rows != entry  # the entry precedes the rows unless it is their first
    idx = np.insert(rows, off[:-1][need], entry[need])
    path_start = off[:-1] + np.cumsum(need) - need
    path_stop = path_start + (off[1:] - off[:-1]) + need
    for a in (rows, off, idx, path_start, path_stop):
        a.flags.writeable = False  # segments keep views of them
    return SegmentLayout(rows, off, modes, [n < eps for n in lengths], idx, path_start,
                         path_stop, np.flatnonzero(cyc), dropped, eps)


def gather_segments(demo: Demonstration, layout: SegmentLayout,
                    joints: Sequence[F64] | None = None, separate: bool = False
                    ) -> list[Segment]:
    """The one-mode segments of ``layout``, with their path arrays from ``demo``.

    Args:
        demo: The demonstration ``layout`` was made of.
        layout: Where the segments lie (:func:`layout_by_mode`).
        joints: Each segment's joint angles [rad] along its path ((n+1, nv) each, in order),
            or None to take ``demo.joints`` at the path rows (views of one array gathered for
            all; the segments have none if the demonstration has none).
        separate: Let no two segments share an array: each has views of ``demo``'s samples
            (time, poses, gripper, clearance) where its path is a run of consecutive samples,
            else takes them from ``demo`` each time they are read (new read-only arrays, the
            values :func:`numpy.take` gives), rather than views of one gathered array per
            field; and copies of its own raw and path indices rather than views of
            ``layout``'s. A stage that lets a segment go then frees what it held
            (:mod:`ifrecon.lift.folding`), and once it lets ``layout`` go too, nothing holds
            its indices. For the hour of ``tools/bench_e2e.py`` that is 5.8 MB of indices,
            and 18 MB of samples that 1,615 of its 2,513 segments would otherwise hold as
            copies (their paths skip cycling samples). The same values either way.

    Gathering is a fixed number of numpy calls per field (``separate``: per segment and
    field); the rest costs Python per segment.
    """
    modes, off, rows = layout.modes, layout.offsets, layout.rows
    idx, path_start, path_stop = layout.path_index, layout.path_start, layout.path_stop
    if joints is None and demo.joints is not None:
        gathered = np.take(demo.joints, idx, axis=0)
        joints = [gathered[a:b] for a, b in zip(path_start.tolist(), path_stop.tolist())]
    fields = [demo.time, demo.position, demo.orientation, demo.gripper]
    clear = demo.clearance
    if not separate:
        # np.take gathers rows several times faster than demo.position[idx] (same values).
        fields = [np.take(x, idx, axis=0) for x in fields]
        clear = None if clear is None else np.take(clear, idx)
    # A one-mode run's mask rows are its mode's (the demonstration checks that); only runs
    # of lifted samples (mode 0, each with its own mask) need their rows' union.
    dims = demo.interface.mask(np.array(modes, dtype=np.int64))
    for i in np.flatnonzero(np.array(modes) == LIFTED_MODE).tolist():
        dims[i] = demo.mask[rows[off[i]:off[i + 1]]].any(axis=0)
    segments = []
    for i, (a, b, r0, r1) in enumerate(zip(path_start.tolist(), path_stop.tolist(),
                                           off[:-1].tolist(), off[1:].tolist())):
        path, own_rows = idx[a:b], rows[r0:r1]
        if not separate:
            t, p, q, g = (x[a:b] for x in fields)
            c = None if clear is None else clear[a:b]
        else:
            path, own_rows = _own(path), _own(own_rows)
            if path[-1] - path[0] == b - a - 1:  # consecutive samples: the demo's, as views
                run = slice(int(path[0]), int(path[-1]) + 1)
                t, p, q, g = (x[run] for x in fields)
                c = None if clear is None else clear[run]
            else:  # taken from the demo when read (stand-ins until then)
                t = p = q = g = c = _LATER
        segments.append(Segment(
            rows=own_rows, modes=(modes[i],), dims=dims[i], short=layout.short[i],
            t=t, p=p, q=q, g=g, c=c, first=i == 0,
            joints=None if joints is None else joints[i], path_rows=path, source_rows=path))
        if t is _LATER:
            later = segments[-1].__dict__
            for name in _TAKEN:
                del later[name]
            later["_taken_from"] = (demo, path)
    # Raw ranges: breaks where the rows skip (cycling or dropped samples) or a segment starts.
    span_start = np.union1d(np.flatnonzero(np.diff(rows) != 1) + 1, off[:-1])
    span_stop = np.append(span_start[1:], len(rows))
    owner = np.searchsorted(off, span_start, side="right") - 1
    spans: list[list[tuple[int, int]]] = [[] for _ in segments]
    for i, a, b in zip(owner.tolist(), rows[span_start].tolist(),
                       (rows[span_stop - 1] + 1).tolist()):
        spans[i].append((a, b))
    for seg, ranges in zip(segments, spans):
        known_ranges(seg, tuple(ranges))
    return segments


def _own(index: NDArray[np.int64]) -> NDArray[np.int64]:
    """A read-only copy of ``index`` (a segment's own, not a view of the layout's)."""
    out = np.array(index)
    out.flags.writeable = False
    return out


_TAKEN = {"t": "time", "p": "position", "q": "orientation", "g": "gripper", "c": "clearance"}
"""The path fields of a :class:`Segment`, by the demonstration field they are taken from."""

_LATER = np.zeros(0)
"""Stand-in for the path fields of a segment that takes them from the demonstration."""


def _take(demo: Demonstration, field: str, path: NDArray[np.int64]) -> F64 | None:
    """``demo``'s ``field`` at the samples ``path`` (a new read-only array), or None."""
    values = getattr(demo, field)
    if values is None:
        return None
    out: F64 = np.take(values, path, axis=0)
    out.flags.writeable = False
    return out

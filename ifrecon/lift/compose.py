"""Algorithm 4 of the paper, ReconstructSegments: time warp, merge, reconcile.

Two consecutive segments S1, S2 share a pose at their junction: S2's entry is S1's last
sample. After warping both paths to the same number of steps n = max(n1, n2):

* positions add their displacements (base frame)::

      p(k) = p1(k) + (p2(k) - p2(0))

* rotations compose in the order they were demonstrated, in the interface's frame.
  Base frame (world increments, S1's first)::

      R(k) = R2(k) R2(0)ᵀ · R1(k)

  Tool frame (body increments)::

      R(k) = R1(k) · R1(n)ᵀ R2(k)

  Either way R(0) = R1(0) and R(n) = R2(n): the merged segment starts where S1 starts and
  ends exactly where S2 ends;
* the mask is the union of the two segments' dimensions (OR);
* clearance reconciles as the pointwise minimum;
* the gripper follows S2 (both are constant and equal when the task constraint holds);
* time follows the longer segment, so the merged segment lasts max(T1, T2).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ifrecon.core import quaternion as quat
from ifrecon.lift.segment import Segment, joined_ranges, known_ranges

F64 = NDArray[np.float64]


CHUNK_ROWS = 8192
"""Merged samples composed per numpy batch by :func:`merge_many`.

Batching pays for itself within a few hundred samples (a numpy call costs about 1 µs, as
much as a few thousand elementwise operations); beyond tens of thousands the temporaries
leave the CPU caches and each operation runs slower per element. Merging the 1-hour demo of
``tools/bench_e2e.py`` (1793 merges) on the 2-core test machine, other work running: 159 ms
in batches of 2048 samples, 137 ms of 4096, 136 ms of 8192, 150 ms of 16384, 160 ms of
32768 and 168 ms in one batch per pass (best of 6).
"""


def warp_grid(n_from: int, n_to: int) -> tuple[NDArray[np.int64], F64]:
    """Lower indices and fractions that resample a path of ``n_from`` steps to ``n_to``.

    Both paths run over the same normalised parameter s ∈ [0, 1]; the end points map exactly
    (fraction 0 at the start, 1 at the end).
    """
    if n_from == 0:
        return np.zeros(n_to + 1, dtype=np.int64), np.zeros(n_to + 1)
    u = np.arange(n_to + 1) * (n_from / n_to)
    i0 = np.minimum(np.floor(u).astype(np.int64), n_from - 1)
    f = u - i0
    f[-1] = 1.0
    return i0, f


def _grid(k: NDArray[np.int64], n_from: NDArray[np.int64], n_to: NDArray[np.int64]
          ) -> tuple[NDArray[np.int64], F64]:
    """:func:`warp_grid` of many paths at once, the same values: step ``k`` of each row's path.

    ``k``, ``n_from`` and ``n_to`` have one entry per row (n_to ≥ 1); a path of 0 steps gets
    index 0 and fraction 0 throughout, as :func:`warp_grid` gives it.
    """
    u = k * (n_from / n_to)
    i0 = np.minimum(np.floor(u).astype(np.int64), np.maximum(n_from - 1, 0))
    f = u - i0
    f[(k == n_to) & (n_from > 0)] = 1.0
    return i0, f


def time_warp(seg: Segment, steps: int) -> tuple[F64, F64, F64, F64 | None]:
    """Resample a segment's path to ``steps`` steps.

    Positions, gripper and clearance are interpolated linearly, orientations by SLERP.

    Returns:
        (p, q, g, c) with ``steps + 1`` rows each; ``c`` is None when the segment has none.
    """
    if steps == seg.steps:
        return seg.p, seg.q, seg.g, seg.c
    i0, f = warp_grid(seg.steps, steps)
    i1 = np.minimum(i0 + 1, seg.steps)
    return (_lerp(seg.p, i0, i1, f), quat.slerp(seg.q[i0], seg.q[i1], f),
            _lerp(seg.g, i0, i1, f), None if seg.c is None else _lerp_clearance(seg.c, i0, i1, f))


def _lerp(x: F64, i0: NDArray[np.int64], i1: NDArray[np.int64], f: F64) -> F64:
    """Rows of ``x`` a fraction ``f`` (per row) of the way from rows ``i0`` to rows ``i1``."""
    w = f.reshape(-1, *(1,) * (x.ndim - 1))
    # np.take gathers rows several times faster than x[i0] for 2-D x (same values).
    out: F64 = x.take(i0, axis=0) * (1.0 - w) + x.take(i1, axis=0) * w
    return out


def _lerp_clearance(c: F64, i0: NDArray[np.int64], i1: NDArray[np.int64], f: F64) -> F64:
    """:func:`_lerp` of clearances [m] (N,), where +inf means no obstacle in the scene.

    Between two finite clearances, linear; where an end is infinite (inf·0 would be NaN, and
    inf is no distance to interpolate), the smaller of the two ends: the nearer obstacle's.
    """
    a, b = c.take(i0), c.take(i1)
    out: F64 = np.minimum(a, b)
    finite = np.isfinite(a) & np.isfinite(b)
    out[finite] = a[finite] * (1.0 - f[finite]) + b[finite] * f[finite]
    return out


def reconcile(c1: F64 | None, c2: F64 | None) -> F64 | None:
    """Environment reconciliation: the pointwise minimum of two clearances [m]."""
    if c1 is None or c2 is None:
        return c2 if c1 is None else c1
    return np.minimum(c1, c2)


def merge_segments(s1: Segment, s2: Segment, frame: str = "base") -> Segment:
    """Compose two consecutive segments into one (Algorithm 4, formulas in the docstring).

    Args:
        s1: The earlier segment.
        s2: The later segment; its path's entry is ``s1``'s last pose.
        frame: ``"base"`` or ``"tool"``: the frame in which rotations compose.
    """
    steps = max(s1.steps, s2.steps)
    p1, q1, _g1, c1 = time_warp(s1, steps)
    p2, q2, g2, c2 = time_warp(s2, steps)
    turn = quat.conjugate(q1[-1] if frame == "tool" else q2[0])
    p, q = _compose(p1, q1, p2, q2, p2[0], turn, frame)
    # The algebra gives these ends exactly; set them so rounding does not accumulate.
    p[0], p[-1] = s1.p[0], s2.p[-1]
    q[0], q[-1] = s1.q[0], s2.q[-1]
    return _merged(s1, s2, np.concatenate((s1.rows, s2.rows)), p, q, g2.copy(),
                   reconcile(c1, c2), s1.steps < s2.steps)


def _compose(p1: F64, q1: F64, p2: F64, q2: F64, p2_start: F64, turn: F64, frame: str
             ) -> tuple[F64, F64]:
    """The merged path of two paths warped to the same steps (the module docstring's formulas).

    Args:
        p1: Positions [m] of the earlier path (rows, 3).
        q1: Its orientations, quaternions (x, y, z, w) (rows, 4).
        p2: Positions [m] of the later path (rows, 3).
        q2: Its orientations (rows, 4).
        p2_start: p2(0) [m], one row or one per row.
        turn: R2(0)ᵀ in the base frame or R1(n)ᵀ in the tool frame, as a quaternion; one
            row or one per row.
        frame: ``"base"`` or ``"tool"``.
    """
    p = p1 + (p2 - p2_start)
    if frame == "tool":
        return p, quat.multiply(quat.multiply(q1, turn), q2)
    return p, quat.multiply(quat.multiply(q2, turn), q1)


def _merged(s1: Segment, s2: Segment, rows: NDArray[np.int64], p: F64, q: F64, g: F64,
            c: F64 | None, second_longer: bool) -> Segment:
    """The segment composed of ``s1`` and ``s2`` with the given path and raw ``rows``."""
    longer = s2 if second_longer else s1  # its samples and clock are kept, the other warped
    merged = Segment(rows=rows, modes=s1.modes + s2.modes, dims=s1.dims | s2.dims, short=False,
                     t=longer.t, p=p, q=q, g=g, c=c, first=s1.first, parts=(s1, s2),
                     source_rows=longer.source_rows)
    ranges = joined_ranges(s1, s2)
    return merged if ranges is None else known_ranges(merged, ranges)


def merge_many(pairs: Sequence[tuple[Segment, Segment]], frame: str = "base") -> list[Segment]:
    """:func:`merge_segments` of every pair, vectorised over the pairs: the same bits.

    Each pair is two consecutive segments (the second's entry is the first's last pose); the
    pairs need not be related. They are composed in batches of about :data:`CHUNK_ROWS`
    merged samples, so a pass of Algorithm 2 costs a fixed number of numpy calls per batch
    rather than per pair.
    """
    out: list[Segment] = []
    batch: list[tuple[Segment, Segment]] = []
    rows = 0
    for pair in pairs:
        batch.append(pair)
        rows += max(len(pair[0].t), len(pair[1].t))
        if rows >= CHUNK_ROWS:
            out += _merge_batch(batch, frame)
            batch, rows = [], 0
    if batch:
        out += _merge_batch(batch, frame)
    return out


class _Paths(NamedTuple):
    """One side of a batch of pairs: its segments' paths, warped and laid end to end.

    Attributes:
        p: Positions [m] (rows, 3).
        q: Orientations, quaternions (x, y, z, w) (rows, 4).
        g: Gripper commands (rows,).
        c: Clearances [m] (rows,), or None.
        p_first: Each segment's own first position [m] (pairs, 3), before warping.
        q_first: Its own first orientation (pairs, 4).
        p_last: Its own last position [m] (pairs, 3).
        q_last: Its own last orientation (pairs, 4).
    """

    p: F64
    q: F64
    g: F64
    c: F64 | None
    p_first: F64
    q_first: F64
    p_last: F64
    q_last: F64


def _ragged(lengths: NDArray[np.int64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """For runs of the given lengths laid end to end: each row's run and index within it."""
    owner = np.repeat(np.arange(len(lengths)), lengths)
    first = np.cumsum(lengths) - lengths
    return owner, np.arange(len(owner)) - first[owner]


def _warped(segments: list[Segment], own: list[int], steps: NDArray[np.int64],
            start: NDArray[np.int64]) -> _Paths:
    """:func:`time_warp` of each segment (of ``own`` steps) to ``steps``, laid end to end.

    ``start`` is where each result begins (the cumulative sum of ``steps + 1``). The
    segments must all have clearance or all have none.
    """
    warped = [i for i, (n, m) in enumerate(zip(own, steps.tolist())) if n != m]
    pieces: dict[str, list[F64]] = {"p": [s.p for s in segments], "q": [s.q for s in segments],
                                    "g": [s.g for s in segments]}
    if segments[0].c is not None:  # then every segment has clearance (see _merge_batch)
        pieces["c"] = [s.c for s in segments if s.c is not None]
    fields = list(pieces)
    src: dict[str, F64] = {}
    src_start = src_stop = np.zeros(0, dtype=np.int64)
    if warped:
        # Only the shorter side of a pair is resampled; the others are laid out as they are.
        sources = [segments[i] for i in warped]
        src = {f: np.concatenate([getattr(s, f) for s in sources]) for f in fields}
        n_from = np.array([own[i] for i in warped], dtype=np.int64)
        src_start = np.cumsum(n_from + 1) - (n_from + 1)
        src_stop = src_start + n_from
        j, k = _ragged(steps[warped] + 1)
        i0, f = _grid(k, n_from[j], steps[warped][j])
        base = src_start[j]
        i1 = base + np.minimum(i0 + 1, n_from[j])
        i0 = base + i0
        cut = np.cumsum(steps[warped] + 1).tolist()
        for name in fields:
            x = src[name]
            out = (quat.slerp(np.take(x, i0, axis=0), np.take(x, i1, axis=0), f)
                   if name == "q" else _lerp(x, i0, i1, f))
            for i, a, b in zip(warped, [0, *cut[:-1]], cut):
                pieces[name][i] = out[a:b]
    laid = {f: np.concatenate(pieces[f]) for f in fields}
    last = start + steps
    ends = []
    for name in ("p", "q"):
        first, final = np.take(laid[name], start, axis=0), np.take(laid[name], last, axis=0)
        if warped:  # a resampled path's ends are set from its own, not from the resampling
            first[warped] = np.take(src[name], src_start, axis=0)
            final[warped] = np.take(src[name], src_stop, axis=0)
        ends += [first, final]
    return _Paths(laid["p"], laid["q"], laid["g"], laid.get("c"), ends[0], ends[2], ends[1],
                  ends[3])


def _merge_batch(pairs: list[tuple[Segment, Segment]], frame: str) -> list[Segment]:
    """:func:`merge_many` of one batch: every path of each side laid end to end."""
    lefts = [a for a, _ in pairs]
    rights = [b for _, b in pairs]
    for side in (lefts, rights):
        with_c = [s.c is not None for s in side]
        if len(pairs) > 1 and any(with_c) and not all(with_c):  # reconcile pair by pair
            return [_merge_batch([pair], frame)[0] for pair in pairs]
    n1, n2 = [s.steps for s in lefts], [s.steps for s in rights]
    steps = np.maximum(n1, n2)
    lengths = steps + 1
    stop = np.cumsum(lengths)
    start = stop - lengths
    last = stop - 1
    s1, s2 = _warped(lefts, n1, steps, start), _warped(rights, n2, steps, start)
    if frame == "tool":
        turn = quat.conjugate(np.take(s1.q, last, axis=0))
    else:
        turn = quat.conjugate(np.take(s2.q, start, axis=0))
    p, q = _compose(s1.p, s1.q, s2.p, s2.q,
                    np.repeat(np.take(s2.p, start, axis=0), lengths, axis=0),
                    np.repeat(turn, lengths, axis=0), frame)
    # The algebra gives these ends exactly; set them so rounding does not accumulate.
    p[start], p[last] = s1.p_first, s2.p_last
    q[start], q[last] = s1.q_first, s2.q_last
    c = reconcile(s1.c, s2.c)
    raw = np.concatenate([r for a, b in pairs for r in (a.rows, b.rows)])
    raw_stop = np.cumsum([len(a.rows) + len(b.rows) for a, b in pairs]).tolist()
    return [_merged(a, b, raw[r0:r1], p[i:j], q[i:j], s2.g[i:j], None if c is None else c[i:j],
                    longer)
            for (a, b), longer, i, j, r0, r1 in zip(pairs, np.less(n1, n2).tolist(),
                                                    start.tolist(), stop.tolist(),
                                                    [0, *raw_stop[:-1]], raw_stop)]


def _rows_at(seg: Segment, steps: int) -> int:
    """How many of a segment's raw rows belong to its first ``steps`` steps (by fraction)."""
    return round(len(seg.rows) * steps / max(seg.steps, 1))


def head(seg: Segment, steps: int) -> Segment:
    """The first ``steps`` steps of a segment: path points 0 … steps.

    Together with :func:`tail` at the same ``steps`` it covers the segment exactly: the tail's
    entry is the head's last point. Raw rows are shared out by fraction (for reporting).
    """
    cut = slice(0, steps + 1)
    r = _rows_at(seg, steps)
    return Segment(
        rows=seg.rows[:r], modes=seg.modes, dims=seg.dims, short=seg.short, t=seg.t[cut],
        p=seg.p[cut], q=seg.q[cut], g=seg.g[cut], c=None if seg.c is None else seg.c[cut],
        first=seg.first, joints=None if seg.joints is None else seg.joints[cut],
        path_rows=None if seg.path_rows is None else seg.path_rows[cut],
        source_rows=None if seg.source_rows is None else seg.source_rows[cut],
    )


def tail(seg: Segment, steps: int) -> Segment:
    """The segment after its first ``steps`` steps: path points steps … n."""
    cut = slice(steps, None)
    r = _rows_at(seg, steps)
    return Segment(
        rows=seg.rows[r:], modes=seg.modes, dims=seg.dims, short=seg.short, t=seg.t[cut],
        p=seg.p[cut], q=seg.q[cut], g=seg.g[cut], c=None if seg.c is None else seg.c[cut],
        first=False, joints=None if seg.joints is None else seg.joints[cut],
        path_rows=None if seg.path_rows is None else seg.path_rows[cut],
        source_rows=None if seg.source_rows is None else seg.source_rows[cut],
    )

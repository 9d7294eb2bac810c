"""Algorithm 2 of the paper, ApplyConstraints: pairwise merging of unconstrained segments.

The loop is the paper's: walk the segments, merge each consecutive pair in which neither
segment is constrained, skip past the merged pair, and repeat passes until a pass merges
nothing. Each pass halves every run of mergeable segments, so a run of k segments needs
⌈log₂ k⌉ passes, and each accepted merge builds the arrays of its merged segment once.
With the paper's merger, which accepts every candidate, a pass's candidates do not depend on
one another: they are composed together (:func:`~ifrecon.lift.compose.merge_many`), and
each pass checks the constraints of all its new segments at once.

Which merges happen is decided by a :class:`Merger`. :class:`PaperMerger` accepts every
candidate (the paper). A robot-aware merger may instead **reject** a candidate (the pair stays
sequential and is not proposed again) or **split** it (replace the pair by several segments,
e.g. a merged part and a sequential remainder).
"""

from __future__ import annotations

import itertools
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol

from ifrecon.lift.compose import merge_many, merge_segments
from ifrecon.lift.constraints import Constraint, violations_many
from ifrecon.lift.segment import Segment

Decision = Literal["accepted", "rejected", "split"]


@dataclass(frozen=True)
class MergeOutcome:
    """What a merger made of a candidate pair.

    Attributes:
        decision: ``"accepted"`` (one merged segment), ``"rejected"`` (the pair unchanged) or
            ``"split"`` (the pair replaced by ``segments``, at least one of them merged).
        segments: What replaces the pair, in time order.
        reason: Why a merge was rejected or split, or what made an accepted one execute
            (``"retimed: …"``, ``"searched: …"``); empty for a merge the tracker executes.
        detail: Structured facts behind the reason (joint, sample, measure…), JSON-ready.
    """

    decision: Decision
    segments: tuple[Segment, ...]
    reason: str = ""
    detail: dict[str, Any] = field(default_factory=dict)


class Merger(Protocol):
    """Decides one candidate merge of two consecutive unconstrained segments.

    ``before`` is the segment that precedes ``left`` in the reconstruction so far (None for
    the first), so that a robot-aware merger knows the joint state the pair starts from.
    """

    def __call__(self, left: Segment, right: Segment, before: Segment | None = None
                 ) -> MergeOutcome:
        """Merge, reject or split the pair ``(left, right)``."""
        ...


@dataclass(frozen=True)
class PaperMerger:
    """The paper's merge: always compose (Algorithm 4), in the interface's rotation frame."""

    frame: str = "base"

    def __call__(self, left: Segment, right: Segment, before: Segment | None = None
                 ) -> MergeOutcome:
        """Accept the candidate and return the composed segment."""
        return MergeOutcome("accepted", (merge_segments(left, right, self.frame),))


@dataclass(frozen=True)
class MergeRecord:
    """One candidate merge as the log records it.

    Attributes:
        pass_index: 1-based pass of Algorithm 2 in which it was proposed.
        left: ``Segment.describe()`` of the earlier segment.
        right: The same for the later segment.
        decision: The merger's decision.
        reason: The merger's reason (empty when accepted).
        result: ``describe()`` of the segments that replaced the pair.
        detail: Structured facts behind the reason (joint, sample, measure…), JSON-ready.
    """

    pass_index: int
    left: str
    right: str
    decision: Decision
    reason: str
    result: tuple[str, ...]
    detail: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        return {"pass": self.pass_index, "left": self.left, "right": self.right,
                "decision": self.decision, "reason": self.reason, "result": list(self.result),
                "detail": self.detail}


@dataclass
class MergeResult:
    """Output of :func:`apply_constraints`.

    Attributes:
        segments: The final segments, in time order.
        reasons: For each final segment, the constraints it violates (empty if none).
        log: Every candidate merge, in the order proposed.
        rejected: For each final segment, the rejection reason on its boundary with the next
            one, or "" when no merge across it was rejected.
        passes: Number of passes the loop ran.
        vetoed: Every pair kept apart, keyed by ``(id(a), id(b))``: (a, b, reason).
    """

    segments: list[Segment]
    reasons: list[tuple[str, ...]]
    log: list[MergeRecord] = field(default_factory=list)
    rejected: list[str] = field(default_factory=list)
    passes: int = 0
    vetoed: dict[tuple[int, int], tuple[Segment, Segment, str]] = field(default_factory=dict)


def apply_constraints(segments: list[Segment], constraints: tuple[Constraint, ...],
                      merger: Merger) -> MergeResult:
    """Algorithm 2: merge consecutive unconstrained segments until no merge applies.

    Args:
        segments: Output of Algorithm 1, in time order. Nothing here holds on to the list or
            to a segment that leaves the loop, so a caller that passes a list it does not keep
            (``apply_constraints(gather_segments(...), ...)``) lets each segment's arrays go
            once it is merged (see :mod:`ifrecon.lift.folding`).
        constraints: Checks that keep a segment as demonstrated (Algorithm 3 and the user's).
        merger: Decides each candidate; see :class:`Merger`.
    """
    # Keyed by id() and held for the current segments only: each value keeps its segment
    # alive, so an id is never reused while its entry exists.
    reasons: dict[int, tuple[Segment, tuple[str, ...]]] = {}
    vetoed: dict[tuple[int, int], tuple[Segment, Segment, str]] = {}

    def blocked(s: Segment) -> tuple[str, ...]:
        return reasons[id(s)][1]

    def check(segments: list[Segment]) -> None:
        known = {id(s): reasons[id(s)] for s in segments if id(s) in reasons}
        new = [s for s in segments if id(s) not in known]
        for s, why in zip(new, violations_many(new, constraints)):
            known[id(s)] = (s, why)
        reasons.clear()
        reasons.update(known)

    log: list[MergeRecord] = []
    current = list(segments)
    del segments  # the caller's list, if it kept none itself, goes now (see Args)
    passes = 0
    if type(merger) is PaperMerger:  # accepts every candidate: a pass composes them together
        while True:
            passes += 1
            check(current)
            pairs, keep = _candidates(current, blocked)
            if not pairs:
                break
            merged = merge_many(pairs, merger.frame)
            for (a, b), m in zip(pairs, merged):
                log.append(MergeRecord(passes, a.describe(), b.describe(), "accepted", "",
                                       (m.describe(),), {}))
            current = _laid_out(keep, merged)
        return MergeResult(current, [blocked(s) for s in current], log, [""] * len(current),
                           passes, vetoed)
    changed = True
    while changed:
        changed = False
        passes += 1
        check(current)
        # Taken from the front as the pass walks: a merged pair is let go at once, so that
        # what a merger keeps of it (see KinematicMerger) is all that stays of it.
        pending = deque(current)
        del current
        out: list[Segment] = []
        while pending:
            left = pending.popleft()
            right = pending[0] if pending else None
            if (right is None or blocked(left) or blocked(right)
                    or (id(left), id(right)) in vetoed):
                out.append(left)
                continue
            outcome = merger(left, right, before=out[-1] if out else None)
            log.append(MergeRecord(passes, left.describe(), right.describe(), outcome.decision,
                                   outcome.reason, tuple(s.describe() for s in outcome.segments),
                                   outcome.detail))
            out.extend(outcome.segments)
            if outcome.decision == "rejected":
                vetoed[(id(left), id(right))] = (left, right, outcome.reason)
                out.pop()  # the right segment may still merge with its other neighbour
                continue
            if outcome.decision == "split":  # the split's own boundaries are final
                pieces = outcome.segments
                for a, b in itertools.pairwise(pieces):
                    vetoed[(id(a), id(b))] = (a, b, outcome.reason)
            pending.popleft()
            del reasons[id(left)], reasons[id(right)]  # gone from the loop (see check)
            changed = True
        current = out
    check(current)
    rejected = [
        vetoed[(id(a), id(b))][2] if (id(a), id(b)) in vetoed else ""
        for a, b in itertools.pairwise(current)
    ] + [""]
    return MergeResult(current, [blocked(s) for s in current], log, rejected, passes, vetoed)


def _candidates(current: list[Segment], blocked: Callable[[Segment], tuple[str, ...]]
                ) -> tuple[list[tuple[Segment, Segment]], list[Segment | None]]:
    """One pass's candidate pairs when every candidate is accepted, and what stays.

    Returns the pairs in order, and ``current`` with each pair replaced by one None (the
    place of its merged segment).
    """
    pairs: list[tuple[Segment, Segment]] = []
    keep: list[Segment | None] = []
    i = 0
    while i < len(current):
        left = current[i]
        if i + 1 < len(current) and not blocked(left) and not blocked(current[i + 1]):
            pairs.append((left, current[i + 1]))
            keep.append(None)
            i += 2
        else:
            keep.append(left)
            i += 1
    return pairs, keep


def _laid_out(keep: list[Segment | None], merged: list[Segment]) -> list[Segment]:
    """``keep`` with its places (None) filled by ``merged``, in order."""
    fill = iter(merged)
    return [next(fill) if s is None else s for s in keep]

"""Algorithm 3 of the paper: task and environment constraint checks, and the protocol for more.

A constraint marks a segment that must stay as demonstrated: it is never merged with its
neighbours. Write your own by giving a class a ``name`` and a ``violated(segment)`` method::

    class SlowNearHead:
        name = "near-head"
        def violated(self, segment: Segment) -> bool:
            return bool((segment.p[segment.own, 2] > 1.2).any())
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from ifrecon.segment import Segment


@runtime_checkable
class Constraint(Protocol):
    """A reason to keep a segment as demonstrated."""

    @property
    def name(self) -> str:
        """Short label reported as the boundary reason (``"task"``, ``"environment"``...)."""
        ...

    def violated(self, segment: Segment) -> bool:
        """True when ``segment`` must not be merged."""
        ...


@dataclass(frozen=True)
class EnvironmentConstraint:
    """The tool came closer than ``delta`` [m] to an obstacle anywhere in the segment.

    Segments without clearance data never violate it.
    """

    delta: float = 0.02
    name: str = "environment"

    def violated(self, segment: Segment) -> bool:
        """True when the segment's clearance falls below ``delta`` at any of its samples."""
        if segment.c is None:
            return False
        return bool((segment.c[segment.own] < self.delta).any())


@dataclass(frozen=True)
class TaskConstraint:
    """The gripper opens or closes within the segment.

    The step from the segment's entry (the previous segment's last sample) to its first
    sample counts as within the segment, so a gripper change exactly at a mode switch still
    keeps the two sides apart. Changes up to ``tolerance`` (command units) are noise.
    """

    tolerance: float = 1e-3
    name: str = "task"

    def violated(self, segment: Segment) -> bool:
        """True when the gripper command changes by more than ``tolerance`` along the path."""
        return bool((np.abs(np.diff(segment.g)) > self.tolerance).any())


@dataclass(frozen=True)
class ShortConstraint:
    """A segment shorter than ε that moves: kept so that no displacement is lost."""

    name: str = "short"

    def violated(self, segment: Segment) -> bool:
        """True for segments flagged short by :func:`~ifrecon.segment.segment_by_mode`."""
        return segment.short


def violations(segment: Segment, constraints: tuple[Constraint, ...]) -> tuple[str, ...]:
    """Names of the constraints ``segment`` violates, in the order given."""
    return tuple(c.name for c in constraints if c.violated(segment))

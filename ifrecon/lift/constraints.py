"""Algorithm 3 of the paper: task and environment constraint checks, and the protocol for more.

A constraint marks a segment that must stay as demonstrated: it is never merged with its
neighbours. Write your own by giving a class a ``name`` and a ``violated(segment)`` method::

    class SlowNearHead:
        name = "near-head"
        def violated(self, segment: Segment) -> bool:
            return bool((segment.p[segment.own, 2] > 1.2).any())
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ifrecon.core.params import number_parameter
from ifrecon.exceptions import BadParameter
from ifrecon.lift.segment import Segment

CONSTRAINT = ("a constraint: an object with a `name` (str) and a `violated(segment)` method "
              "(see ifrecon.lift.constraints)")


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

    def __post_init__(self) -> None:
        number_parameter("delta", self.delta, "a finite clearance threshold ≥ 0 [m]", lowest=0.0)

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

    def __post_init__(self) -> None:
        number_parameter("tolerance", self.tolerance, "a finite gripper change ≥ 0 "
                         "(command units)", lowest=0.0)

    def violated(self, segment: Segment) -> bool:
        """True when the gripper command changes by more than ``tolerance`` along the path."""
        return bool((np.abs(np.diff(segment.g)) > self.tolerance).any())


@dataclass(frozen=True)
class ShortConstraint:
    """A segment shorter than ε that moves: kept so that no displacement is lost."""

    name: str = "short"

    def violated(self, segment: Segment) -> bool:
        """True for segments flagged short by :func:`~ifrecon.lift.segment.segment_by_mode`."""
        return segment.short


def violations(segment: Segment, constraints: tuple[Constraint, ...]) -> tuple[str, ...]:
    """Names of the constraints ``segment`` violates, in the order given."""
    return tuple(c.name for c in constraints if c.violated(segment))


def checked_constraints(constraints: Any, name: str = "constraints") -> tuple[Constraint, ...]:
    """``constraints`` as a tuple, each checked to follow the :class:`Constraint` protocol.

    Raises:
        BadParameter: ``constraints`` is not a sequence, or an item has no string ``name`` or
            no callable ``violated``; the message names the item's index.
    """
    if isinstance(constraints, str | bytes) or not isinstance(constraints, Iterable):
        raise BadParameter(name, constraints, f"a sequence of constraints, each {CONSTRAINT}")
    out = tuple(constraints)
    for k, c in enumerate(out):
        # Checked by hand rather than with isinstance(c, Constraint): the runtime protocol
        # check only asks that the attributes exist, not that name is a str or violated callable.
        if not (isinstance(getattr(c, "name", None), str)
                and callable(getattr(c, "violated", None))):
            raise BadParameter(f"{name}[{k}]", c, CONSTRAINT)
    return out


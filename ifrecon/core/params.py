"""Reconstruction parameters with units, in one place so the API, CLI and reports agree."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from numbers import Real
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ifrecon.exceptions import BadParameter, plain


@dataclass(frozen=True)
class ReconstructionParams:
    """Parameters of segmentation, constraint checks and activity metrics.

    Attributes:
        epsilon: Minimum segment length ε [samples] (the paper's 100, about 1 s at 100 Hz).
        epsilon_s: Minimum segment length [s]; when set it replaces ``epsilon``, converted with
            the demonstration's median sample interval.
        delta: Environment-constraint threshold δ [m], ≥ 0: a segment whose clearance falls
            below it anywhere is not lifted. 0.02 m by default (the paper gives no value): the
            paper's tasks work within centimetres of objects (stirring in a bowl, a peg with
            millimetres of play), so a larger δ would freeze whole tasks, while 2 cm still
            keeps every approach and contact phase as demonstrated (under half a second from
            contact at sip/puff speeds of about 5 cm/s).
        gripper_tolerance: A gripper change larger than this (command units, in [0, 1]) counts
            as the gripper opening or closing (task constraint); smaller ones are sensor noise.
        still_position: A short segment that moves the tool less than this [m] from where it
            began is "motionless" and dropped.
        still_rotation: The same for rotation [rad].
        active_linear: A linear dimension is active where its speed exceeds this [m/s].
        active_angular: An angular dimension is active where its speed exceeds this [rad/s].
    """

    epsilon: int = 100
    epsilon_s: float | None = None
    delta: float = 0.02
    gripper_tolerance: float = 1e-3
    still_position: float = 1e-3
    still_rotation: float = 1e-2
    active_linear: float = 0.005
    active_angular: float = 0.02

    def __post_init__(self) -> None:
        integer_parameter("epsilon", self.epsilon, "an integer number of samples ≥ 1", 1)
        if self.epsilon_s is not None:
            number_parameter("epsilon_s", self.epsilon_s, "a positive finite duration [s]",
                             above=0.0)
        for name, unit in (("delta", "[m]"), ("gripper_tolerance", "(command units)"),
                           ("still_position", "[m]"), ("still_rotation", "[rad]"),
                           ("active_linear", "[m/s]"), ("active_angular", "[rad/s]")):
            number_parameter(name, getattr(self, name), f"a finite value ≥ 0 {unit}", lowest=0.0)

    def min_samples(self, time: NDArray[np.float64]) -> int:
        """ε in samples for a demonstration sampled at ``time`` [s]."""
        if self.epsilon_s is None:
            return int(self.epsilon)
        dt = float(np.median(np.diff(time)))
        return max(1, round(self.epsilon_s / dt))

    def updated(self, **changes: Any) -> ReconstructionParams:
        """A copy with the given fields changed; ``None`` values are ignored.

        ``epsilon`` [samples] and ``epsilon_s`` [s] set the same length, so giving both (not
        None) is refused. Giving ``epsilon`` clears an ``epsilon_s`` set before, since
        ``epsilon_s`` would otherwise silently win over the value just asked for.

        Raises:
            BadParameter: an unknown field, both ``epsilon`` and ``epsilon_s``, or a value
                out of range.
        """
        names = {f.name for f in fields(self)}
        unknown = sorted(set(changes) - names)
        if unknown:
            raise BadParameter(unknown[0], changes[unknown[0]], "a field of ReconstructionParams: "
                               f"one of {', '.join(sorted(names))}")
        given = {k: v for k, v in changes.items() if v is not None}
        if "epsilon" in given and "epsilon_s" in given:
            raise BadParameter("epsilon_s", given["epsilon_s"],
                               f"either epsilon [samples] or epsilon_s [s], not both "
                               f"(epsilon={plain(given['epsilon'])} was given too)")
        if "epsilon" in given:
            given["epsilon_s"] = None
        return replace(self, **given)


def number_parameter(name: str, value: Any, expected: str, lowest: float | None = None,
                     above: float | None = None) -> float:
    """``value`` as a finite float, or :class:`BadParameter` naming ``name``.

    Strings, bools, None and NaN or infinite numbers are refused, so that they are reported as
    the parameter they are rather than failing later inside int(), numpy or scipy.

    Args:
        name: The parameter, for the message.
        value: What the caller gave.
        expected: What is expected, in words (with the unit), for the message.
        lowest: Smallest value allowed, if any.
        above: A value the parameter must exceed, if any.
    """
    if isinstance(value, bool) or not isinstance(value, Real):
        raise BadParameter(name, value, expected)
    number = float(value)
    if not math.isfinite(number) or (lowest is not None and number < lowest) \
            or (above is not None and number <= above):
        raise BadParameter(name, value, expected)
    return number


def integer_parameter(name: str, value: Any, expected: str, lowest: int) -> int:
    """``value`` as an int ≥ ``lowest`` (a whole float such as 4.0 counts), or BadParameter."""
    number = number_parameter(name, value, expected, lowest=lowest)
    if number != int(number):
        raise BadParameter(name, value, expected)
    return int(number)

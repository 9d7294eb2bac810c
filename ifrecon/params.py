"""Reconstruction parameters with units, in one place so the API, CLI and reports agree."""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ifrecon.exceptions import BadParameter


@dataclass(frozen=True)
class ReconstructionParams:
    """Parameters of segmentation, constraint checks and activity metrics.

    Attributes:
        epsilon: Minimum segment length ε [samples] (the paper's 100, about 1 s at 100 Hz).
        epsilon_s: Minimum segment length [s]; when set it replaces ``epsilon``, converted with
            the demonstration's median sample interval.
        delta: Environment-constraint threshold δ [m]: a segment whose clearance falls below
            it anywhere is not lifted. 0.02 m by default (the paper gives no value): the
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
        if isinstance(self.epsilon, bool) or int(self.epsilon) != self.epsilon or self.epsilon < 1:
            raise BadParameter("epsilon", self.epsilon, "an integer number of samples ≥ 1")
        if self.epsilon_s is not None and not (np.isfinite(self.epsilon_s) and self.epsilon_s > 0):
            raise BadParameter("epsilon_s", self.epsilon_s, "a positive duration [s]")
        for name in ("gripper_tolerance", "still_position", "still_rotation",
                     "active_linear", "active_angular"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise BadParameter(name, value, "a finite value ≥ 0")
        if not np.isfinite(self.delta):
            raise BadParameter("delta", self.delta, "a finite distance [m]")

    def min_samples(self, time: NDArray[np.float64]) -> int:
        """ε in samples for a demonstration sampled at ``time`` [s]."""
        if self.epsilon_s is None:
            return int(self.epsilon)
        dt = float(np.median(np.diff(time)))
        return max(1, round(self.epsilon_s / dt))

    def updated(self, **changes: Any) -> ReconstructionParams:
        """A copy with the given fields changed; ``None`` values are ignored."""
        names = {f.name for f in fields(self)}
        unknown = set(changes) - names
        if unknown:
            raise BadParameter(sorted(unknown)[0], changes[sorted(unknown)[0]],
                               f"one of {', '.join(sorted(names))}")
        return replace(self, **{k: v for k, v in changes.items() if v is not None})

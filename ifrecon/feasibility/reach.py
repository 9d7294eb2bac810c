"""Is a pose reachable at all? Pointwise IK from many seeds: the evidence behind "out of reach".

A differential tracker that loses a pose has not shown that the arm cannot reach it: near the
xArm7's wrist singularity it can fall behind a target that another configuration reaches
within the limits (issue 15). Before a check calls a pose out of reach, :func:`reach` solves
for it from ``seeds`` start configurations — the tracker's own configuration where it failed,
then configurations drawn uniformly within the joint limits (continuous joints over
[−π, π)) by ``numpy.random.default_rng(seed)``, so a verdict is reproducible — each with the
same exact IK step the tracker uses, iterated toward the fixed pose within the position limits
(less the IK's 1° margin). A pose is reached when some solution comes within the check's
tolerances.

Units: positions [m], angles [rad].
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ifrecon.ik.differential_ik import DifferentialIK, IKSettings
from ifrecon.robot.model import Robot, pin

F64 = NDArray[np.float64]

SEEDS = 40
"""Start configurations tried per pose (the first is the caller's, if given)."""
STEPS = 400
"""IK steps from each seed toward the pose (0.05 s each, at the joints' speed limits)."""


@dataclass(frozen=True)
class Reach:
    """What pointwise IK from many seeds found for one pose.

    Attributes:
        seeds: Start configurations tried (the search stops at the first that reaches).
        reached: How many of them ended within the tolerances (0 or 1).
        position_error: Closest distance [m] to the pose's position found (of the best try).
        orientation_error: Angle [rad] to its orientation, of the same try.
        angles: The best configuration found [rad] (nv,).
        refused: Configurations that reached the pose but were refused by the caller's
            ``accept`` (e.g. in contact with the arm itself or the table).
    """

    seeds: int
    reached: int
    position_error: float
    orientation_error: float
    angles: F64
    refused: int = 0

    @property
    def reachable(self) -> bool:
        """Some configuration within the limits reaches the pose."""
        return self.reached > 0

    @property
    def from_start(self) -> bool:
        """It was reached from the first seed (the caller's ``start``, when given)."""
        return self.reached > 0 and self.seeds == 1

    def evidence(self) -> str:
        """One clause: which seed reached it, or how close the best of all came."""
        if self.from_start:
            return "IK from the configuration the tracker had reaches it within the limits"
        if self.reachable:
            return (f"IK from seed {self.seeds} of up to {SEEDS} reaches it within the limits")
        return (f"IK from {self.seeds} seeds within the limits comes no closer than "
                f"{1e3 * self.position_error:.1f} mm, {math.degrees(self.orientation_error):.1f}°")


def seed_angles(robot: Robot, count: int, seed: int = 0) -> F64:
    """``count`` configurations [rad] (count, nv) uniform within the limits (continuous: ±π)."""
    rng = np.random.default_rng(seed)
    lo = np.where(robot.continuous, -math.pi, robot.lower)
    hi = np.where(robot.continuous, math.pi, robot.upper)
    out: F64 = rng.uniform(lo, hi, size=(count, robot.nv))
    return out


def reach(robot: Robot, position: F64, orientation: F64, *, frame: str | None = None,
          position_tolerance: float = 1e-3, orientation_tolerance: float = math.radians(1.0),
          start: F64 | None = None, seeds: int = SEEDS, settings: IKSettings | None = None,
          seed: int = 0, within_limits: bool = True,
          accept: Callable[[F64], bool] | None = None) -> Reach:
    """Pointwise IK for one pose (base frame) of ``frame`` from many seeds (module docstring).

    Args:
        robot: The arm.
        position: The pose's position [m] (3,).
        orientation: Its quaternion (x, y, z, w) (4,).
        frame: Frame the pose is of (default: the tool frame).
        position_tolerance: Reached within this distance [m].
        orientation_tolerance: And this angle [rad].
        start: A first seed [rad] (nv,), e.g. where the tracker was.
        seeds: Start configurations in all.
        settings: IK settings (the tracker's).
        seed: Seed of the random draw.
        within_limits: Hold the joints within their position limits (False: free them, to
            ask whether the limits are what keeps the pose out of reach).
        accept: A configuration [rad] that reaches the pose counts only if this says so
            (e.g. free of contact); the others are counted in :attr:`Reach.refused` and the
            next seed is tried.

    Returns:
        The count of seeds that reached it and the best try; tries stop at the first that
        reaches.
    """
    ik = DifferentialIK(robot, frame, settings, solver="active-set")
    if not within_limits:
        free = np.full(robot.nv, math.inf)
        ik.set_position_limits(-free, free)
    target = robot.to_world(pin.XYZQUATToSE3(np.r_[position, orientation]))
    draws = seed_angles(robot, seeds, seed)
    if start is not None:
        draws[0] = start
    best = (math.inf, math.inf, draws[0])
    reached = refused = 0
    tried = 0
    for angles in draws:
        tried += 1
        ik.reset(angles)
        ik.solve(target, max_steps=STEPS, position_tolerance=position_tolerance / 10,
                 orientation_tolerance=orientation_tolerance / 10)
        st = ik.state
        on = st.position_error <= position_tolerance and \
            st.orientation_error <= orientation_tolerance
        if on and accept is not None and not accept(ik.angles):
            refused += 1
            continue
        if (st.position_error, st.orientation_error) < best[:2]:
            best = (st.position_error, st.orientation_error, ik.angles.copy())
        if on:
            reached += 1
            break  # one configuration is the proof
    return Reach(tried, reached, float(best[0]), float(best[1]), np.array(best[2]), refused)

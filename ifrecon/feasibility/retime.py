"""Retiming instead of rejection: the fastest timing of a joint path within the arm's limits.

A path the arm can follow but not at the demonstration's timing (a ``too fast`` verdict) is
retimed rather than given up: :func:`retime` keeps the geometry — the joint path θ(s) through
the given joint waypoints, s being the demonstration's own time [s] — and finds the fastest
s(t) within every joint's velocity and acceleration limits with TOPP-RA (time-optimal path
parametrisation by reachability analysis, Pham & Pham 2018; the ``toppra`` package), starting
and ending at rest, and nowhere faster than the demonstration itself (ṡ ≤ 1).

That last bound is a choice: the time-optimal parametrisation alone would race through the
demonstration's slow parts — a fine alignment, a spoon near a face — at the joints' limits,
and through its pauses in no time, dropping what the gripper did there. An assistive
demonstration's timing is the intent wherever the arm can keep it, so retiming only slows
down, where the limits demand it. It is imposed as the speed limit 1 of one more path
coordinate equal to s (which also keeps TOPP-RA well posed where the joints stand still).

The new trajectory is sampled at the demonstration's own rate, and
nothing of it is trusted: spline parametrisations are known to overshoot acceleration limits
between grid points (toppra's issue tracker), so the samples' speeds and accelerations are
measured (:mod:`ifrecon.feasibility.motion`) and the pose of every sample compared with the
original path at the same s. A retiming that breaks a limit is redone with limits scaled by
:data:`SCALE_STEP` (up to :data:`TRIES` times); one that still fails raises
:class:`~ifrecon.exceptions.RetimingFailed`.

How it is computed, and why:

* θ(s) is the modified Akima spline through the waypoints on their own times (scipy's
  ``Akima1DInterpolator(method="makima")``, given to toppra as a geometric path): piecewise
  cubic and C¹, and flat where the waypoints are — a not-a-knot cubic spline rings through a
  pause before a step in speed, moving the arm 0.1 s early while it should rest. The
  TOPP-RA grid is the waypoints' times and the midpoints between them (:data:`REFINE`; for
  long paths every ``stride``-th waypoint), where the velocity constraint and the
  first-order-interpolated acceleration constraint hold. On the waypoints alone, a path
  that steps from rest to 1 rad/s broke the 20 rad/s² limit 2.4× between grid points when
  sampled at 100 Hz; with the midpoints it holds to 1e-13 at 100 and 250 Hz.
* s(t) is taken from toppra's path velocities ṡ on the grid: between grid points ṡ² is linear
  in s (constant path acceleration), so each interval takes 2Δs/(ṡᵢ + ṡᵢ₊₁) and s(t) is a
  quadratic there. Evaluating it here, rather than through toppra's own trajectory object,
  gives the gripper and control mode their s as well.
* The poses written are the forward kinematics of the retimed joints, so joints and poses of
  the result agree exactly; their distance to the original path at the same s (positions
  interpolated linearly, orientations by SLERP between the two nearest samples) is reported
  and must stay within the tolerances.

Units: angles [rad], times [s], positions [m].
"""

from __future__ import annotations

import math
import time as clock
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ifrecon.core.demonstration import Demonstration
from ifrecon.core.quaternion import slerp
from ifrecon.exceptions import RetimingFailed
from ifrecon.feasibility.motion import SLACK, motion
from ifrecon.robot.model import Robot

F64 = NDArray[np.float64]

TRIES = 5
"""Retimings tried, each with the limits scaled by :data:`SCALE_STEP` more than the last."""
SCALE_STEP = 0.9
"""Factor on the velocity and acceleration limits after a retiming broke one at a sample."""
UNLIMITED = 1e9
"""Acceleration bound [rad/s²] standing for none (a joint without a limit, and ṡ's own)."""
REFINE = 2
"""TOPP-RA grid points per waypoint interval."""
MAX_GRID = 40_000
"""Largest TOPP-RA grid; longer paths use every ``stride``-th waypoint."""


@dataclass(frozen=True)
class Retiming:
    """A demonstration retimed to the fastest timing its joint path allows.

    Attributes:
        demo: The retimed demonstration: new times, the joints and their poses (forward
            kinematics), gripper and control mode at the same path parameter.
        duration: Its duration [s] (executable).
        original_duration: The input's duration [s].
        scale: The factor the limits were scaled by for the accepted retiming (1 at first).
        tries: Retimings computed.
        path_deviation: Largest distance [m] of a retimed pose to the original path at the
            same s, and the largest angle [rad].
        peak_velocity_ratio: Largest |θ̇|/θ̇_max of a sample, measured.
        peak_acceleration_ratio: Largest |θ̈|/θ̈_max of a sample, measured.
        seconds: Wall time of the retiming [s].
        held: For each retimed sample, the input sample at or before its path parameter
            (N_out,): the one whose control mode, mask and clearance it holds.
    """

    demo: Demonstration
    duration: float
    original_duration: float
    scale: float
    tries: int
    path_deviation: tuple[float, float]
    peak_velocity_ratio: float
    peak_acceleration_ratio: float
    seconds: float
    held: NDArray[np.int64]

    @property
    def slowdown(self) -> float:
        """Executable duration over the original's [1]."""
        return self.duration / self.original_duration if self.original_duration else math.inf


def _s_of_t(grid: F64, sd: F64, t: F64) -> tuple[F64, F64]:
    """Path parameter s(t) at times ``t`` [s], and the grid's times [s], from ṡ on ``grid``."""
    ds = np.diff(grid)
    speed = sd[:-1] + sd[1:]
    with np.errstate(divide="ignore"):
        dt = np.where(speed > 0, 2.0 * ds / np.where(speed > 0, speed, 1.0), math.inf)
    times = np.r_[0.0, np.cumsum(dt)]
    k = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(ds) - 1)
    tau = t - times[k]
    sdd = (sd[k + 1] ** 2 - sd[k] ** 2) / (2.0 * ds[k])
    s = grid[k] + sd[k] * tau + 0.5 * sdd * tau * tau
    return np.clip(s, grid[k], grid[k + 1]), times


def _path_class() -> type:
    """:class:`toppra.interpolator.AbstractGeometricPath` over a modified Akima spline."""
    from scipy.interpolate import Akima1DInterpolator
    from toppra.interpolator import AbstractGeometricPath

    class AkimaPath(AbstractGeometricPath):
        """θ(s) through waypoints (N, m) at path positions s (N,) [s]."""

        def __init__(self, s: F64, waypoints: F64) -> None:
            self._s = s
            self._spline = Akima1DInterpolator(s, waypoints, axis=0, method="makima")
            self._d1 = self._spline.derivative(1)
            self._d2 = self._spline.derivative(2)

        def __call__(self, path_positions: F64 | float, order: int = 0) -> F64:
            f = (self._spline, self._d1, self._d2)[order]
            return np.asarray(f(np.clip(path_positions, self._s[0], self._s[-1])))

        @property
        def dof(self) -> int:
            return int(self._spline.c.shape[-1])

        @property
        def path_interval(self) -> F64:
            return np.array([self._s[0], self._s[-1]])

    return AkimaPath


def _Path(s: F64, waypoints: F64) -> object:
    global _PATH
    if _PATH is None:
        _PATH = _path_class()
    return _PATH(s, waypoints)


_PATH: type | None = None


def _toppra(joints: F64, s: F64, grid: F64, velocity: F64, acceleration: F64
            ) -> tuple[object, F64] | None:
    """The path spline and TOPP-RA's path velocities on ``grid``, or None when it fails."""
    import toppra.algorithm as algo  # a few hundred ms: imported when a retiming is asked for
    import toppra.constraint as constraint

    # the extra coordinate s itself: its speed limit 1 is ṡ ≤ 1 (module docstring)
    path = _Path(s, np.c_[joints, s])
    vmax = np.r_[velocity, 1.0]
    amax = np.r_[np.where(np.isfinite(acceleration), acceleration, UNLIMITED), UNLIMITED]
    limits = [constraint.JointVelocityConstraint(np.c_[-vmax, vmax]),
              constraint.JointAccelerationConstraint(np.c_[-amax, amax])]
    instance = algo.TOPPRA(limits, path, gridpoints=grid, parametrizer="ParametrizeConstAccel")
    _, sd, _ = instance.compute_parameterization(0.0, 0.0)
    if sd is None or not np.isfinite(sd).all():
        return None
    return path, np.maximum(np.asarray(sd, dtype=float), 0.0)


def retime(demo: Demonstration, joints: F64, robot: Robot, *, frame: str | None = None,
           position_tolerance: float = 1e-3, orientation_tolerance: float = math.radians(1.0),
           rate: float | None = None) -> Retiming:
    """The fastest timing of ``joints`` within ``robot``'s limits (module docstring).

    Args:
        demo: The demonstration whose poses ``joints`` follow (time [s], gripper, mode).
        joints: Joint angles [rad] (N, nv), continuous joints unwrapped, that reproduce
            ``demo``'s poses: the geometry kept.
        robot: The arm: velocity and acceleration limits.
        frame: Frame of the poses (default: the robot's tool frame).
        position_tolerance: Largest distance [m] of a retimed pose to the original path.
        orientation_tolerance: Largest angle [rad] of it.
        rate: Output sample rate [Hz] (default: the demonstration's, from its median
            interval).

    Raises:
        RetimingFailed: TOPP-RA found no parametrisation, or none passed the checks.
    """
    started = clock.perf_counter()
    n = len(demo)
    if joints.shape != (n, robot.nv):
        raise RetimingFailed(demo.source, f"joints of shape {joints.shape}; expected "
                             f"({n}, {robot.nv})")
    s = np.asarray(demo.time, dtype=float) - float(demo.time[0])
    dt_out = 1.0 / rate if rate else float(np.median(np.diff(s)))
    stride = max(1, math.ceil(REFINE * n / MAX_GRID))
    knots = s[::stride] if s[-1] == s[::stride][-1] else np.r_[s[::stride], s[-1]]
    grid = np.interp(np.arange((len(knots) - 1) * REFINE + 1) / REFINE,
                     np.arange(len(knots)), knots)
    frame_name = frame or robot.tool_frame
    scale, why = 1.0, "no parametrisation"
    for tries in range(1, TRIES + 1):
        found = _toppra(joints, s, grid, scale * robot.velocity, scale * robot.acceleration)
        if found is None:
            why = "TOPP-RA found no parametrisation within the limits"
            break
        path, sd = found
        total = _s_of_t(grid, sd, np.array([grid[-1]]))[1][-1]
        if not np.isfinite(total):
            why = "TOPP-RA's path velocity is 0 inside the path"
            break
        # a whole number of output intervals: the arm rests at the end for the remainder of
        # the last one (a shorter last interval would skew its finite differences)
        t = np.arange(math.ceil(total / dt_out - 1e-9) + 1) * dt_out
        s_t, _ = _s_of_t(grid, sd, t)
        s_t[t >= total] = grid[-1]
        q: F64 = np.asarray(path(s_t), dtype=np.float64)[:, :-1]  # type: ignore[operator]
        q[0], q[-1] = joints[0], joints[-1]  # endpoints kept exactly
        moved = motion(q, t, robot.acceleration, robot.velocity)
        vel = moved.peak_velocity / robot.velocity
        acc = float(moved.acceleration_ratio.max())
        if vel.max() <= 1.0 + SLACK and acc <= 1.0 + SLACK:
            out = _retimed(demo, robot, frame_name, s, s_t, t, q)
            held = np.clip(np.searchsorted(s, s_t, side="right") - 1, 0, len(s) - 1)
            dev = _deviation(demo, robot, out, s, s_t)
            if dev[0] > position_tolerance or dev[1] > orientation_tolerance:
                raise RetimingFailed(demo.source, f"the retimed path leaves the original by "
                                     f"{1e3 * dev[0]:.2f} mm, {math.degrees(dev[1]):.2f}°")
            return Retiming(out, float(t[-1]), float(s[-1]), scale, tries, dev,
                            float(vel.max()), acc, clock.perf_counter() - started,
                            held.astype(np.int64))
        why = (f"a sample still needs {max(vel.max(), acc):.3f}× a limit after {tries} "
               "retimings")
        scale *= SCALE_STEP
    raise RetimingFailed(demo.source, why)


def _retimed(demo: Demonstration, robot: Robot, frame: str, s: F64, s_t: F64, t: F64, q: F64
             ) -> Demonstration:
    """The demonstration at times ``t`` [s] with joints ``q`` [rad] and their poses.

    The gripper is interpolated and the control mode held at path parameter ``s_t`` [s].
    """
    position, orientation = robot.poses(q, frame)
    k = np.clip(np.searchsorted(s, s_t, side="right") - 1, 0, len(s) - 1)
    gripper = np.interp(s_t, s, demo.gripper)
    clearance = None if demo.clearance is None else np.asarray(demo.clearance)[k]
    return demo.with_(time=t + float(demo.time[0]), position=position, orientation=orientation,
                      gripper=gripper, mode=np.asarray(demo.mode)[k],
                      mask=np.asarray(demo.mask)[k], clearance=clearance, joints=q,
                      robot=robot.name)


def _deviation(demo: Demonstration, robot: Robot, out: Demonstration, s: F64, s_t: F64
               ) -> tuple[float, float]:
    """Largest distance [m] and angle [rad] of ``out``'s poses to ``demo``'s path at ``s_t``."""
    k = np.clip(np.searchsorted(s, s_t, side="right") - 1, 0, len(s) - 2)
    span = s[k + 1] - s[k]
    u = np.where(span > 0, (s_t - s[k]) / np.where(span > 0, span, 1.0), 0.0)
    p = demo.position[k] + u[:, None] * (demo.position[k + 1] - demo.position[k])
    r = slerp(demo.orientation[k], demo.orientation[k + 1], u)
    dp = float(np.linalg.norm(out.position - p, axis=1).max())
    dot = np.abs(np.sum(out.orientation * r, axis=1))
    da = float((2.0 * np.arccos(np.clip(dot, -1.0, 1.0))).max())
    return dp, da


def executable(demo: Demonstration, robot: Robot, report: Any = None,
               **check: Any) -> tuple[Demonstration, Any, Retiming | None]:
    """``demo`` as the arm can execute it: retimed when its verdict is ``too fast``.

    The geometry is the joint path the check found at the smallest slow-down that executes
    (``report.slowdown``), or the report's own joints when they were taken as recorded and
    fail on speed or acceleration alone; it is retimed (:func:`retime`) and the result
    checked again.

    Args:
        demo: The demonstration.
        robot: The arm.
        report: Its :class:`~ifrecon.feasibility.check.FeasibilityReport`, if already made.
        **check: Keyword arguments of :func:`~ifrecon.feasibility.check.check_feasibility`.

    Returns:
        The demonstration to execute (``demo`` itself unless retimed), its report, and the
        retiming (None when none was needed or possible).
    """
    from ifrecon.feasibility.check import check_feasibility

    first = report if report is not None else check_feasibility(demo, robot, **check)
    if getattr(first, "verdict", "") != "too fast":
        return demo, first, None
    slowdown = getattr(first, "slowdown", None)
    tol = first.tolerances
    if slowdown is None:
        # joints taken as recorded: they reproduce the poses and fail on speed alone, so they
        # are the geometry
        if len(first.joints) != len(demo) or first.position_error.max() > tol.position \
                or first.orientation_error.max() > tol.orientation:
            return demo, first, None
        path = np.asarray(first.joints)
    else:
        t0 = float(demo.time[0])
        slowed = demo.with_(time=t0 + slowdown * (demo.time - t0))
        geometry = check_feasibility(slowed, robot, **check)
        if not geometry.feasible:
            return demo, first, None
        path = np.asarray(geometry.joints)
    try:
        out = retime(demo, path, robot,
                     frame=check.get("frame") if isinstance(check.get("frame"), str) else None)
    except RetimingFailed:
        return demo, first, None
    after = check_feasibility(out.demo, robot, **check)
    if not after.feasible:
        return demo, first, None
    return out.demo, after, out

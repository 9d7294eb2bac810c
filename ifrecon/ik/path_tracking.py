"""A whole pose trajectory tracked in one compiled loop: the exact solver's fast path.

:func:`track_path` runs the same step as :meth:`DifferentialIK.step
<ifrecon.ik.differential_ik.DifferentialIK.step>` with the exact active-set solver — the
midpoint body Jacobian, :func:`~ifrecon.ik.workspace.prepare_step`,
:func:`~ifrecon.ik.workspace.integrate_exact`, the new placement and Jacobian,
:func:`~ifrecon.ik.workspace.measure_step` — for every sample of a trajectory without
returning to Python in between, with the frame's kinematics from
:mod:`ifrecon.ik.chain`. Per sample it records the joint angles, the tracking errors, the
singularity measures and the joint speeds. Measured on this 2-core machine: ≈ 9 µs a sample
against ≈ 70 µs stepping from Python with OSQP (``tools/bench_e2e.py``).

Units: angles [rad], positions [m], times [s].
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ifrecon.ik import _ik
from ifrecon.ik.chain import SerialChain

if TYPE_CHECKING:
    from ifrecon.ik.differential_ik import DifferentialIK

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]


def velocity_ratio(joints: F64, time: F64, velocity: F64, start: int = 0,
                   stop: int | None = None) -> F64:
    """|θ̇ₖ| / θ̇_max of every joint at rows [start, stop) (rows, nv) [1]; row 0 is 0.

    The numbers whose per-row maximum :class:`ifrecon.feasibility.motion.Motion` keeps,
    computed only for the rows asked for: an hour of them for every joint is 20 MB that a
    verdict rarely needs.

    Args:
        joints: Joint angles [rad] (N, nv).
        time: Sample times [s] (N,).
        velocity: Velocity limits [rad/s] (nv,); inf for none (ratio 0).
        start: First row.
        stop: Row after the last (default N).
    """
    stop = len(joints) if stop is None else min(stop, len(joints))
    start = min(max(start, 0), stop)
    out = np.zeros((stop - start, joints.shape[1]))
    first = max(start, 1)  # row 0 has no interval before it
    if stop > first:
        done = out[first - start:]
        np.subtract(joints[first:stop], joints[first - 1:stop - 1], out=done)
        done /= np.subtract(time[first:stop], time[first - 1:stop - 1])[:, None]
        np.abs(done, out=done)
        done /= velocity
    return out


@dataclass
class Tracking:
    """Per-sample record of one IK tracking run (arrays have one row per tracked sample).

    Attributes:
        joints: Joint angles [rad] (n, nv).
        position_error: Distance from the frame to its target [m] (n,).
        orientation_error: Angle from the frame's orientation to the target's [rad] (n,).
        ratio: σ_min/σ_max of the scaled Jacobian (n,).
        manipulability: ∏σᵢ of the scaled Jacobian (n,).
        time: The tracked samples' times [s] (n,) (a view of the caller's).
        velocity: The joints' velocity limits [rad/s] (nv,).
        failed_steps: Rows where the QP backend failed (its exact fallback was used).
        complete: False when tracking stopped early at a failure.
    """

    joints: F64
    position_error: F64
    orientation_error: F64
    ratio: F64
    manipulability: F64
    time: F64
    velocity: F64
    failed_steps: list[int]
    complete: bool = True

    def speeds(self, start: int = 0, stop: int | None = None) -> F64:
        """|θ̇| / θ̇_max of every joint at rows [start, stop) (rows, nv) [1]; row 0 is 0.

        Derived from the joints when asked (:func:`velocity_ratio`), not kept: an hour of
        them is 20 MB.
        """
        return velocity_ratio(self.joints, self.time, self.velocity, start, stop)


def track_path(ik: DifferentialIK, chain: SerialChain, start: F64, position: F64,
               orientation: F64, time: F64, base_R: F64, base_t: F64,
               stop: tuple[float, float, float] | None = None,
               velocity: F64 | None = None) -> Tracking:
    """Track base-frame poses of ``ik.frame`` from joint angles ``start`` in one compiled loop.

    Args:
        ik: The IK stage (exact solver); it is reset to ``start`` and left at the last
            tracked sample.
        chain: The frame's :class:`~ifrecon.ik.chain.SerialChain`.
        start: Joint angles [rad] (nv,) at sample 0.
        position: Target positions [m] (n, 3) in the base frame.
        orientation: Target quaternions (x, y, z, w) (n, 4) in the base frame.
        time: Sample times [s] (n,).
        base_R: Rotation of the base frame in the world (3, 3).
        base_t: Position of the base frame in the world [m] (3,).
        stop: (position [m], orientation [rad], singular ratio) at which tracking stops after
            the first sample beyond them; None tracks every sample.
        velocity: Joint velocities [rad/s] (nv,) at sample 0, when known (a segment that
            continues a motion): the first step's change of velocity then keeps the
            acceleration limits too.
    """
    n_rows, nv = len(time), ik.robot.nv
    joints = np.zeros((n_rows, nv))
    pos_err, rot_err = np.zeros(n_rows), np.zeros(n_rows)
    ratio, manip = np.zeros(n_rows), np.zeros(n_rows)
    failed = np.zeros(n_rows, dtype=np.uint8)
    ik.reset(start, velocity)
    w, layout, iw, index, q, q_mid = ik.buffers()
    stop_p, stop_r, stop_s = stop if stop is not None else (np.inf, np.inf, -np.inf)
    f64 = np.ascontiguousarray
    done = _ik.track(w, layout, nv, iw, index, q, q_mid, tuple(chain), base_R, base_t,
                     f64(position, dtype=float), f64(orientation, dtype=float),
                     f64(time, dtype=float), stop is not None, float(stop_p), float(stop_r),
                     float(stop_s), joints, pos_err, rot_err, ratio, manip, failed)
    ik.sync()
    ik.state.solved = not failed[done - 1]  # as a last step from Python would leave it
    if done < n_rows:  # copies of the rows tracked, so that the rest is freed
        joints, pos_err, rot_err, ratio, manip = (
            a[:done].copy() for a in (joints, pos_err, rot_err, ratio, manip))
    for a in (joints, pos_err, rot_err, ratio, manip):
        a.flags.writeable = False  # a record: shared, not copied, by what is built from it
    return Tracking(joints, pos_err, rot_err, ratio, manip, np.asarray(time[:done]),
                    np.asarray(ik.robot.velocity, dtype=float),
                    np.flatnonzero(failed[:done]).tolist(), done == n_rows)


def measure_path(ik: DifferentialIK, chain: SerialChain, joints: F64, position: F64,
                 orientation: F64, base_R: F64, base_t: F64
                 ) -> tuple[F64, F64, F64, F64]:
    """Recorded joint angles against their poses, every row in one compiled loop.

    Args:
        ik: An IK stage of the robot (its buffers hold the singular values' warm start).
        chain: The frame's :class:`~ifrecon.ik.chain.SerialChain`.
        joints: Joint angles [rad] (n, nv).
        position: The recorded positions [m] (n, 3) in the base frame.
        orientation: The recorded quaternions (x, y, z, w) (n, 4) in the base frame.
        base_R: Rotation of the base frame in the world (3, 3).
        base_t: Position of the base frame in the world [m] (3,).

    Returns:
        Per row: the frame's distance to the recorded position [m], the angle to the recorded
        orientation [rad], σ_min/σ_max and ∏σᵢ of the scaled Jacobian.
    """
    n_rows = len(joints)
    pos_err, rot_err = np.zeros(n_rows), np.zeros(n_rows)
    ratio, manip = np.zeros(n_rows), np.zeros(n_rows)
    w, layout, _, index, q, _ = ik.buffers()
    f64 = np.ascontiguousarray
    _ik.measure_path(w, layout, ik.robot.nv, index, tuple(chain), base_R, base_t,
                     f64(position, dtype=float), f64(orientation, dtype=float),
                     f64(joints, dtype=float), q, pos_err, rot_err, ratio, manip)
    ik.reset(ik.angles.copy())
    return pos_err, rot_err, ratio, manip

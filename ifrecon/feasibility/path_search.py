"""Search before giving up: a joint path for poses the differential tracker lost (issue 15).

When :func:`~ifrecon.feasibility.check.check_feasibility`'s tracker falls behind a pose at row
N (a ``"lag"`` or ``"reconfiguration"`` failure), that is no proof that the arm cannot execute
the demonstration. :func:`search_path` looks for a joint path θ₀ … θₙ₋₁ [rad] that

* reproduces every pose of the frame within the tolerances (default 1 mm, 1°);
* keeps every joint within its position limits less the IK's margin m (a joint that starts
  inside that band may not go deeper), |θₖ − θₖ₋₁| ≤ v_max Δtₖ for every joint, and, with
  acceleration limits a_max [rad/s²], |θ̇ₖ − θ̇ₖ₋₁| ≤ a_max Δtₖ for k ≥ 2, where
  θ̇ₖ = (θₖ − θₖ₋₁)/Δtₖ (at a uniform rate |Δ²θ| ≤ a_max Δt²; the velocity before row 0 is
  unknown, as in the check);
* starts at the given configuration when the start is fixed (recorded joints), else at any
  configuration that reaches the first pose,

and, given a self-collision model (``avoid``), keeps the arm clear of its own links and the
table at every row and on the motions between rows, or reports where the best path it found
breaks off and what broke it. A found path is verified
independently (:func:`verify_path`: Pinocchio's forward kinematics at every row, the limits,
the speeds and accelerations) before it is returned.

How it searches: the caller's tracking is kept up to its failure; a window around the failure
is searched and the rest is tracked again from the window's end (a later failure starts
another round, up to :data:`ROUNDS`). A try counts when its path passes the window's end.
The strategies of :data:`CHAIN`, in order (figures: the 18 paper-lifted pick-and-place and pour
demos of the xArm7 that fail with ``"tracking lag"``, 2,300–3,100 rows at 100 Hz, with the
xArm7's 20 rad/s² acceleration limits, on a 2-core machine; each strategy alone):

1. ``retrack``: the window [N − 1 s, N + 1 s] tracked again with the exact step
   (:class:`_Stepper`: the IK's QP without its JParse damping near singularities). 4 of 18
   (the pours whose failure is the damping alone), 0.01–0.1 s.
2. ``beam``: a layered search over configurations (Descartes-style, grown instead of
   sampled): at every row each configuration of the layer takes one step toward the next pose
   per self-motion action of :data:`DRIFTS` — its null-space motion pushed at −full, zero or
   +full speed along the Jacobian's null space, so the redundant arm swivels its elbow while
   the tool follows the poses. Children off their pose are dropped; of the rest the layer
   keeps :data:`WIDTHS` (3 over a window from 1 s before the failure, then 12 from 3 s),
   spread by farthest-point selection in joint space, so that it covers the self-motion
   manifold instead of clustering. Every edge is one step within the velocity, position and
   acceleration bounds, so any surviving branch is a valid path. 18 of 18 in 0.2–0.6 s
   (width 1: 15; 3: 18 in 0.34 s on average; 12: 18 in 0.9 s). These demos fail where the
   plain tracker drives joint2 to 0 (the shoulder singularity: joints 1 and 3 align) while
   joint6 crosses 0 (the wrist singularity: joints 5 and 7 align), two degrees of freedom
   lost at once; a swivel of 60–90° in joints 1 and 3 begun a second earlier avoids it. The
   tracker cannot find it: at its planar configurations the null space has no joint2
   component, so joint2 moves off 0 only at second order.
3. ``restart`` (free start only): the whole demonstration tracked from other IK solutions of
   the first pose (:func:`~ifrecon.feasibility.reach.seed_angles`, nearest the start first).
   18 of 18 in 0.15–0.3 s — but only from solutions with some joint a turn (2π) from where
   the same pose puts it nearer 0, whose mid-range posture pull then drives the swivel the
   beam chooses on purpose (with every angle moved to its nearest turn: 0 of 18). It starts
   the path in an odd multi-turn configuration, so it comes after the beam.
4. ``beam from start``: the wide beam from row 0 (from every IK solution of the first pose
   when the start is free). 18 of 18 in 1.1–2 s.

Also measured and not kept: the plain tracker with a smaller JParse γ (0.02 … 0.001: the
pours pass, every pick-and-place fails 10–20 rows later, joints 5 and 7 at their speed
limits); sub-stepping (4 IK steps a sample, the speed bound split over them: 0–3 rows
further); a stronger posture term (no change, see 2.); a trajectory optimisation (SQP over
the window, OSQP, speed and acceleration constraints linear): it stalls at 2 mm in 2–5 s, at
the saddle of 2. — the swivel either way has zero gradient from the planar configuration.

The default chain finds all 18 (and the one demo failing on acceleration): 0.05–0.45 s a
search, 0.24 s on average (twice that while other jobs load the machine), of which the
independent verification takes 30–60 ms (≈ 20 µs a row).

Units: angles [rad], positions [m], times [s], speeds [rad/s], accelerations [rad/s²].
"""

from __future__ import annotations

import math
import time as _clock
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ifrecon.exceptions import BadInput
from ifrecon.feasibility.reach import STEPS, seed_angles
from ifrecon.ik import kernels as K
from ifrecon.ik.differential_ik import DifferentialIK, IKSettings
from ifrecon.ik.path_tracking import Tracking, track_path
from ifrecon.robot.model import Robot, pin
from ifrecon.robot.self_collision import SelfCollisionModel

F64 = NDArray[np.float64]

WIDTHS = (3, 12)
"""Configurations kept per row by the beam: a narrow window first, then a wide one."""
DRIFTS = (-1.0, 0.0, 1.0)
"""Self-motion actions of the beam, as fractions of full speed along the null space."""
NULL_WEIGHT = 1e-4
"""Weight of the self-motion term against the pose term (scaled units): the poses come first."""
BACK = (1.0, 3.0)
"""How far [s] before the failure the narrow and the wide window start (then row 0)."""
AHEAD = 1.0
"""How far [s] past the failure a window reaches before the plain tracker takes over."""
BRIDGE = 0.25
"""Time [s] the exact step tracks after a window, so the self-motion settles before the
compiled tracker (whose first step's velocity change is free) takes over."""
RESTARTS = 40
"""IK solutions of the first pose tried by ``restart`` (seeds of ``seed_angles``)."""
CARRIED = 4
"""Survivors of a window carried on to the end, nearest their pose first, until one gets there."""
ROUNDS = 8
"""Rounds of repair (a window around the current failure, the rest tracked again)."""
SLACK = 1e-6
NEAR = 0.03
"""Avoiding contact, the gap [m] above which the beam's motion bound spares a measurement."""
"""Relative slack on a speed or acceleration limit: rounding, not motion."""
BUDGET_S = 5.0
"""Wall time [s] a search may take, plus :data:`BUDGET_PER_ROW_S` a row: a demonstration that
truly cannot execute is not searched without end (on the Jaco2, one minute that fails at
every window took 40 s unbounded; now at most 6.2 s)."""
BUDGET_PER_ROW_S = 2e-4
"""Wall time [s] added to the budget per row of the demonstration (77 s for an hour)."""


class PoseTolerances(Protocol):
    """What counts as on the pose (``check.Tolerances`` is one)."""

    @property
    def position(self) -> float:
        """Largest distance [m] from the frame to its target."""

    @property
    def orientation(self) -> float:
        """Largest angle [rad] from the frame's orientation to its target's."""


@dataclass(frozen=True)
class _DefaultTolerances:
    position: float = 1e-3
    orientation: float = math.radians(1.0)


@dataclass(frozen=True)
class Violation:
    """Where and why a joint path fails to execute its poses.

    Attributes:
        row: The first failing row.
        kind: ``"pose"``, ``"position"``, ``"velocity"``, ``"acceleration"`` or ``"start"``
            (row 0 is not the fixed start).
        joint: The joint involved, if any.
        cause: A phrase naming the limit and the joint, or the pose error.
    """

    row: int
    kind: str
    joint: str | None
    cause: str


@dataclass(frozen=True)
class Try:
    """One strategy's attempt.

    Attributes:
        method: ``"retrack"``, ``"beam"``, ``"restart"`` or ``"beam from start"``.
        start_row: First row it changed (0 for a restart or a beam from the start).
        reached: First row its best path does not execute (the length when it executes all).
        cause: What broke its best path there ("" when none did).
        seconds: Wall time [s].
    """

    method: str
    start_row: int
    reached: int
    cause: str
    seconds: float


@dataclass(frozen=True, eq=False)
class PathSearch:
    """What :func:`search_path` found.

    Attributes:
        found: A path executing every pose within the limits was found and verified.
        joints: That path [rad] (N, nv), or None.
        method: The strategies whose windows make up the path, joined by ``+`` (e.g.
            ``"beam"``), or ``""`` when none was found.
        broke_at: When not found: the row where the path that got furthest breaks off.
        cause: What broke it there (``"velocity limit of joint5 (3.14 rad/s)"``,
            ``"position limit of joint4 (lower)"``, ``"pose error 1.3 mm, 0.2°"``); ""
            when found.
        joint: The joint that cause names, if any.
        tries: Every attempt, in order.
        seconds: Wall time of the search [s].
    """

    found: bool
    joints: F64 | None
    method: str
    broke_at: int | None
    cause: str
    joint: str | None
    tries: tuple[Try, ...]
    seconds: float


# ----------------------------------------------------------------------------- verification
def _bands(robot: Robot, margin: float, start: F64) -> tuple[F64, F64]:
    """Lowest and highest angle [rad] (nv,) each joint may take.

    The limits less ``margin`` [rad], or as deep inside that band as ``start`` already is:
    a joint that starts there may not go deeper (as in the IK step).
    """
    lo = np.where(robot.continuous, -np.inf, robot.lower + margin)
    hi = np.where(robot.continuous, np.inf, robot.upper - margin)
    return np.minimum(lo, start), np.maximum(hi, start)


def limit_violation(robot: Robot, joints: F64, time: F64, *, margin: float = 0.0,
                    acceleration: F64 | None = None, first: int = 0,
                    band: tuple[F64, F64] | None = None) -> Violation | None:
    """The first row ≥ ``first`` of ``joints`` [rad] (n, nv) at ``time`` [s] beyond a limit.

    Position limits less ``margin`` [rad] (or ``band``, from :func:`_bands`), speeds, and with
    ``acceleration`` [rad/s²] (nv,) the accelerations (module docstring). Rows before
    ``first`` count only as the history of the speeds and accelerations at ``first``.
    """
    n = len(joints)
    lo, hi = band if band is not None else _bands(robot, margin, joints[0])
    found: list[tuple[int, int, str, int]] = []  # (row, priority, kind, joint)
    seg = joints[first:]
    with np.errstate(invalid="ignore"):
        out = (seg < lo - 1e-12) | (seg > hi + 1e-12)
    rows = np.flatnonzero(out.any(axis=1))
    if len(rows):
        r = int(rows[0])
        found.append((first + r, 0, "position", int(np.flatnonzero(out[r])[0])))
    a = max(first, 1) - 1
    if n - a >= 2:
        dt = np.diff(time[a:])[:, None]
        vel = np.diff(joints[a:], axis=0) / dt  # velocity of rows a+1 … n-1
        over = np.abs(vel) > robot.velocity * (1 + SLACK)
        rows = np.flatnonzero(over.any(axis=1))
        if len(rows):
            r = int(rows[0])
            found.append((a + 1 + r, 1, "velocity", int(np.argmax(np.abs(vel[r])
                                                                    / robot.velocity))))
        if acceleration is not None:
            b = max(first, 2) - 2
            if n - b >= 3:
                v2 = np.diff(joints[b:], axis=0) / np.diff(time[b:])[:, None]
                acc = np.diff(v2, axis=0) / np.diff(time[b + 1:])[:, None]  # rows b+2 … n-1
                over = np.abs(acc) > acceleration * (1 + SLACK)
                rows = np.flatnonzero(over.any(axis=1))
                if len(rows):
                    r = int(rows[0])
                    found.append((b + 2 + r, 2, "acceleration",
                                  int(np.argmax(np.abs(acc[r]) / acceleration))))
    if not found:
        return None
    row, _, kind, j = min(found)
    name = robot.joint_names[j]
    if kind == "position":
        side = "lower" if joints[row, j] < lo[j] else "upper"
        return Violation(row, kind, name, _cause(side, name, robot, acceleration, None))
    return Violation(row, kind, name, _cause(kind, name, robot, acceleration, None))


def verify_path(robot: Robot, joints: F64, position: F64, orientation: F64, time: F64, *,
                frame: str | None = None, tolerances: PoseTolerances | None = None,
                margin: float = 0.0, acceleration: F64 | None = None,
                start: F64 | None = None) -> Violation | None:
    """Check a joint path against its poses and the limits; the first violation, or None.

    Independent of the search: Pinocchio's forward kinematics
    (``pin.framesForwardKinematics``) of ``frame`` at every row against the pose (position
    [m] (n, 3), quaternion x, y, z, w (n, 4), base frame) within ``tolerances``, then
    :func:`limit_violation` (limits less ``margin`` [rad], speeds, accelerations [rad/s²]).
    With ``start`` [rad] (nv,), row 0 must be that configuration.
    """
    tol = tolerances or _DefaultTolerances()
    joints = np.asarray(joints, dtype=float)
    n = len(position)
    if joints.shape != (n, robot.nv) or not np.isfinite(joints).all():
        return Violation(0, "start", None, f"joints of shape {joints.shape}, expected finite "
                         f"({n}, {robot.nv})")
    if start is not None and not np.array_equal(joints[0], start):
        return Violation(0, "start", None, "row 0 is not the fixed start configuration")
    model, data = robot.model, robot.model.createData()
    fid = robot.frame_id(frame)
    base = robot.to_world(pin.SE3.Identity())
    q = np.zeros(robot.nq)
    for k in range(n):
        robot.q_into(joints[k], q)
        pin.framesForwardKinematics(model, data, q)
        pose = data.oMf[fid]
        target = base * pin.XYZQUATToSE3(np.concatenate((position[k], orientation[k])))
        dp = float(np.linalg.norm(target.translation - pose.translation))
        dr = float(np.linalg.norm(pin.log3(target.rotation @ pose.rotation.T)))
        if dp > tol.position or dr > tol.orientation:
            return Violation(k, "pose", None, _pose_cause(dp, dr))
    band = _bands(robot, margin, joints[0] if start is None else start)
    return limit_violation(robot, joints, time, acceleration=acceleration, band=band)


def _pose_cause(dp: float, dr: float) -> str:
    return f"pose error {1e3 * dp:.2f} mm, {math.degrees(dr):.2f}°"


# ----------------------------------------------------------------------------- the step
class _Node:
    """A configuration of the beam: angles, last step, Jacobian and pose there."""

    __slots__ = ("J", "R", "basis", "dq", "gap", "p", "parent", "score", "theta")

    def __init__(self, theta: F64, dq: F64 | None, J: F64, p: F64, R: F64, parent: int,
                 score: float) -> None:
        self.theta, self.dq, self.J, self.p, self.R = theta, dq, J, p, R
        self.parent, self.score = parent, score
        self.basis: F64 | None = None
        self.gap = math.inf  # a lower bound of its smallest self/table gap [m], when avoided


class _Stepper:
    """The exact step the search grows its paths with (one box QP per sample).

    The IK stage's QP without its JParse damping (the damping is what lags near a
    singularity), with the pose error and Jacobian in world-aligned axes, an optional
    self-motion term μ‖N(Δθ − d)‖² (N the Jacobian's null-space projector, d the asked
    self-motion), and bounds for position (less the margin), speed and acceleration
    (the caller's; :class:`DifferentialIK` takes the robot configuration's). The kernels are
    the IK's (:mod:`ifrecon.ik.kernels`).
    """

    def __init__(self, robot: Robot, fid: int, position: F64, orientation: F64, time: F64,
                 band: tuple[F64, F64], settings: IKSettings, acceleration: F64 | None,
                 tol: PoseTolerances) -> None:
        self.robot, self.fid = robot, fid
        self.model, self.data = robot.model, robot.model.createData()
        self.base = robot.to_world(pin.SE3.Identity())
        self.position, self.orientation, self.time = position, orientation, time
        self.lo_band, self.hi_band = band
        self.inv_length = 1.0 / settings.length_scale
        self.damping = settings.damping
        limited = ~robot.continuous
        # the IK's posture term (mid-range pull of limited joints in the null space), for the
        # steps that hand over to the compiled tracker: equal null-space speeds on both sides
        self.mid = np.where(limited, 0.5 * (np.where(limited, robot.lower, 0.0)
                                            + np.where(limited, robot.upper, 0.0)), 0.0)
        self.posture_gain = np.where(limited, settings.posture_gain, 0.0)
        self.posture_weight = settings.posture_weight
        self._N = np.zeros((robot.nv, robot.nv))
        self.acceleration = acceleration
        self.tol = tol
        self.q = np.zeros(robot.nq)
        self.e = np.zeros(6)
        self._target: tuple[int, Any] = (-1, None)
        self.steps = 0

    def target(self, k: int) -> Any:
        """The world-frame target of row ``k`` (the last one asked for is kept)."""
        if self._target[0] != k:
            xyzquat = np.concatenate((self.position[k], self.orientation[k]))
            T = self.base * pin.XYZQUATToSE3(xyzquat)
            self._target = (k, T)
        return self._target[1]

    def node(self, theta: F64, dq: F64 | None, k: int, parent: int) -> _Node:
        """``theta`` measured against row ``k``'s pose: score ≤ 1 is within the tolerances."""
        self.robot.q_into(theta, self.q)
        J = pin.computeFrameJacobian(self.model, self.data, self.q, self.fid,
                                     pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        pin.updateFramePlacement(self.model, self.data, self.fid)
        pose = self.data.oMf[self.fid]
        p, R = np.array(pose.translation), np.array(pose.rotation)
        T = self.target(k)
        K.pose_error(p, R, T.translation, T.rotation, self.inv_length, self.e)
        dp = float(np.linalg.norm(self.e[:3])) / self.inv_length
        dr = float(np.linalg.norm(self.e[3:]))
        Js = np.ascontiguousarray(np.vstack((J[:3] * self.inv_length, J[3:])))
        return _Node(theta, dq, Js, p, R, parent,
                     max(dp / self.tol.position, dr / self.tol.orientation))

    def errors(self, node: _Node, k: int) -> tuple[float, float]:
        """Position [m] and orientation [rad] error of ``node`` to row ``k``'s pose."""
        T = self.target(k)
        K.pose_error(node.p, node.R, T.translation, T.rotation, self.inv_length, self.e)
        return (float(np.linalg.norm(self.e[:3])) / self.inv_length,
                float(np.linalg.norm(self.e[3:])))

    def null_basis(self, node: _Node, parent: _Node | None = None) -> F64:
        """Orthonormal basis (nv − 6, nv) of the Jacobian's null space at ``node``.

        Each vector's sign is chosen along ``parent``'s, so that a drift keeps its direction
        along a branch. Computed once per node.
        """
        if node.basis is None:
            _, _, vt = np.linalg.svd(node.J)
            basis = vt[6:].copy()
            if parent is not None and parent.basis is not None:
                basis[np.einsum("ij,ij->i", basis, parent.basis) < 0] *= -1
            node.basis = basis
        return node.basis

    def step(self, node: _Node, k: int, drift: float, parent: int, posture: bool = False
             ) -> tuple[_Node | None, tuple[str, str | None]]:
        """One step from ``node`` (at row k − 1) toward row ``k``'s pose.

        ``drift`` asks for self-motion at that fraction of full speed along the null space
        (:data:`DRIFTS`); ``posture`` for the IK's own mid-range pull instead.

        Returns:
            The child, None when the acceleration window misses the position and speed box
            (the joint cannot brake or turn in time); and, when the child is off its pose,
            the bound that binds hardest — the active bound with the largest multiplier
            |∇ⱼ| of the QP, the one whose relief would cut the pose error most — as
            (kind, joint name) — kind ``"velocity"``, ``"acceleration"``, ``"lower"`` or
            ``"upper"`` (position), or ``"pose"`` with no joint — else ("", None).
        """
        self.steps += 1
        robot, nv = self.robot, self.robot.nv
        dt = float(self.time[k] - self.time[k - 1])
        T = self.target(k)
        K.pose_error(node.p, node.R, T.translation, T.rotation, self.inv_length, self.e)
        J = node.J
        H = J.T @ J
        H.flat[::nv + 1] += self.damping
        g = -(J.T @ self.e)
        if drift and nv > 6:
            basis = self.null_basis(node)
            n = basis[0]
            speed = float(np.min(robot.velocity * dt / np.maximum(np.abs(n), 1e-12)))
            N = basis.T @ basis
            H += NULL_WEIGHT * N
            g -= NULL_WEIGHT * (N @ (drift * speed * n))
        elif posture and K.null_space_projector(J, self._N):
            H += self.posture_weight * self._N
            g -= self.posture_weight * (self._N @ (self.posture_gain * (self.mid - node.theta)))
        vdt = robot.velocity * dt
        pos_lo = np.minimum(self.lo_band - node.theta, 0.0)
        pos_hi = np.maximum(self.hi_band - node.theta, 0.0)
        lo, hi = np.maximum(-vdt, pos_lo), np.minimum(vdt, pos_hi)
        a_lo = a_hi = None
        if self.acceleration is not None and node.dq is not None and k >= 2:
            center = node.dq * (dt / float(self.time[k - 1] - self.time[k - 2]))
            width = self.acceleration * dt * dt
            a_lo, a_hi = center - width, center + width
            miss = (a_lo > hi) | (a_hi < lo)
            if miss.any():
                return None, ("acceleration", robot.joint_names[int(np.flatnonzero(miss)[0])])
            lo, hi = np.maximum(lo, a_lo), np.minimum(hi, a_hi)
        x = np.zeros(nv)
        if K.box_qp(H, g, lo, hi, x) != K.SOLVED:
            return None, ("pose", None)
        child = self.node(node.theta + x, x, k, parent)
        if child.score <= 1.0:
            return child, ("", None)
        grad = H @ x + g
        at_lo, at_hi = x <= lo + 1e-12, x >= hi - 1e-12
        push = np.where(at_lo, np.maximum(grad, 0.0), 0.0) + \
            np.where(at_hi, np.maximum(-grad, 0.0), 0.0)
        if not push.max() > 0:
            return child, ("pose", None)
        j = int(np.argmax(push))
        bound = (lo if at_lo[j] else hi)[j]
        if a_lo is not None and a_hi is not None and bound == (a_lo if at_lo[j] else a_hi)[j]:
            kind = "acceleration"
        elif abs(bound) == vdt[j]:
            kind = "velocity"
        else:
            kind = "lower" if at_lo[j] else "upper"
        return child, (kind, robot.joint_names[j])


def _cause(kind: str, joint: str | None, robot: Robot, acceleration: F64 | None,
           errors: tuple[float, float] | None) -> str:
    """The phrase for what broke a path.

    A bound of ``joint`` (``kind`` ``"velocity"``, ``"acceleration"``, ``"lower"`` or
    ``"upper"``), else the pose ``errors`` (position [m], orientation [rad]).
    """
    if joint is not None:
        j = robot.joint_names.index(joint)
        if kind == "velocity":
            return f"velocity limit of {joint} ({robot.velocity[j]:.3g} rad/s)"
        if kind == "acceleration" and acceleration is not None:
            return f"acceleration limit of {joint} ({acceleration[j]:.3g} rad/s²)"
        if kind in ("lower", "upper"):
            return f"position limit of {joint} ({kind})"
    return _pose_cause(*errors) if errors is not None else "pose error"


def _kind(bound: str) -> str:
    """A :class:`Violation`'s kind for the bound a step names."""
    return "position" if bound in ("lower", "upper") else bound


# ----------------------------------------------------------------------------- the searches
@dataclass
class _Outcome:
    """A candidate path: rows [0, reached) execute; ``reached == n`` when all do."""

    joints: F64
    reached: int
    cause: str
    joint: str | None


class _Search:
    """One call of :func:`search_path`: the problem, the stepper, the tracker, the tries."""

    def __init__(self, robot: Robot, position: F64, orientation: F64, time: F64, start: F64,
                 fixed_start: bool, frame: str | None, tol: PoseTolerances,
                 settings: IKSettings, acceleration: F64 | None,
                 avoid: SelfCollisionModel | None = None) -> None:
        self.robot, self.position, self.orientation, self.time = (robot, position,
                                                                  orientation, time)
        self.avoid = avoid
        self.n = len(time)
        self.start, self.fixed_start = start, fixed_start
        self.tol, self.settings, self.acceleration = tol, settings, acceleration
        self.ik = DifferentialIK(robot, frame, settings, solver="active-set")
        self.frame = self.ik.frame
        self.margin = settings.limit_margin
        self.band = _bands(robot, self.margin, start)
        self.stepper = _Stepper(robot, self.ik.fid, position, orientation, time, self.band,
                                settings, acceleration, tol)
        base = robot.to_world(pin.SE3.Identity())
        self.base_R, self.base_t = np.array(base.rotation), np.array(base.translation)
        self.tries: list[Try] = []
        self._solutions: list[F64] | None = None

    # -- helpers
    def row_at(self, seconds: float) -> int:
        """First row at or after time ``seconds`` [s] (clipped to the demo)."""
        return min(self.n - 1, max(0, int(np.searchsorted(self.time, seconds))))

    def limits(self, joints: F64, first: int) -> Violation | None:
        return limit_violation(self.robot, joints, self.time[:len(joints)],
                               acceleration=self.acceleration, first=first, band=self.band)

    def tracked(self, start: F64, first: int) -> tuple[F64, int, Violation | None]:
        """The compiled plain tracker from ``start`` at row ``first``, to its first lost row.

        Returns:
            Its rows from ``first`` on that execute, the first row that does not (n when all
            do) and why: a joint at its speed limit or at the band's edge, else the pose error.
        """
        if self.ik.chain is None:  # not a chain the compiled loop knows: step from Python
            return self.stepped(self.stepper.node(start, None, first, -1), first, self.n - 1)
        tr: Tracking = track_path(
            self.ik, self.ik.chain, start, self.position[first:], self.orientation[first:],
            self.time[first:], self.base_R, self.base_t,
            (self.tol.position, self.tol.orientation, -math.inf))
        joints = np.array(tr.joints)
        if tr.complete:
            return joints, self.n, None
        last = len(joints) - 1
        errors = (float(tr.position_error[last]), float(tr.orientation_error[last]))
        # what held the tracker back: a joint at its speed limit or at the band's edge
        recent = slice(max(0, last - 5), last + 1)
        speed = tr.speeds(recent.start, recent.stop).max(axis=0)
        with np.errstate(invalid="ignore"):
            low = (joints[recent] - self.band[0]).min(axis=0) <= 1e-6
            high = (self.band[1] - joints[recent]).min(axis=0) <= 1e-6
        kind, joint = "pose", None
        if speed.max() >= 1 - 1e-3:
            kind, joint = "velocity", self.robot.joint_names[int(np.argmax(speed))]
        elif (low | high).any():
            j = int(np.flatnonzero(low | high)[0])
            kind, joint = ("lower" if low[j] else "upper"), self.robot.joint_names[j]
        cause = _cause(kind, joint, self.robot, self.acceleration, errors)
        return joints[:last], first + last, Violation(first + last, _kind(kind), joint, cause)

    def stepped(self, node: _Node, first: int, last: int) -> tuple[F64, int, Violation | None]:
        """The exact step with the IK's posture term from ``node`` at row ``first`` to ``last``."""
        rows = [node.theta]
        for k in range(first + 1, last + 1):
            child, binding = self.stepper.step(node, k, 0.0, 0, posture=True)
            if child is None or child.score > 1.0:
                errs = None if child is None else self.stepper.errors(child, k)
                cause = _cause(*binding, self.robot, self.acceleration, errs)
                return np.array(rows), k, Violation(k, _kind(binding[0]), binding[1], cause)
            node = child
            rows.append(node.theta)
        return np.array(rows), last + 1, None

    def carried_on(self, prefix: F64, node: _Node, e: int) -> _Outcome:
        """``prefix`` (rows 0 … e, ending at ``node``) carried on to the demo's end.

        The exact step for :data:`BRIDGE`, then the compiled tracker; where the tracker
        breaks a speed or acceleration limit of the caller's (its own are the robot
        configuration's), the exact step for the rest instead.
        """
        if e == self.n - 1:
            return self.judged(prefix, e + 1, None)
        b = min(self.n - 1, max(e + 1, self.row_at(self.time[e] + BRIDGE)))
        bridge, reached, why = self.stepped(node, e, b)
        joints = np.concatenate((prefix, bridge[1:]))
        if why is not None:
            return self.judged(joints, reached, why)
        rest, reached, why = self.tracked(joints[-1], b)
        full = np.concatenate((joints, rest[1:]))
        over = self.limits(full, b)
        if over is not None and over.row < reached:  # the tracker's limits are not ours
            last = self.stepper.node(joints[-1], joints[-1] - joints[-2], b, -1)
            rest, reached, why = self.stepped(last, b, self.n - 1)
            full = np.concatenate((joints, rest[1:]))
        return self.judged(full, reached, why)

    def judged(self, joints: F64, reached: int, why: Violation | None) -> _Outcome:
        """An outcome, cut at its first limit violation if that comes before ``reached``.

        Avoiding contact, also at the first row in contact or whose motion from the row
        before touches.
        """
        over = self.limits(joints, 0)
        if over is not None and over.row < reached:
            reached, why = over.row, over
        if self.avoid is not None and reached > 0:
            touch = self.avoid.along(joints[:reached]).contact
            if touch is not None:
                row = touch.row + (1 if touch.fraction > 0 else 0)
                if row < reached:
                    reached, why = row, Violation(row, "collision", None, f"collision: {touch}")
        joints = joints[:reached]
        if why is None:
            return _Outcome(joints, reached, "", None)
        return _Outcome(joints, reached, why.cause, why.joint)

    # -- strategies
    def beam(self, prefix: F64, s: int, e: int, width: int, drifts: Sequence[float],
             starts: Sequence[F64] | None = None) -> _Outcome:
        """The layered search over rows s … e, then carried on from its best survivors.

        It starts from ``prefix[s]`` (with the velocity it arrived with), or from every
        configuration of ``starts`` on the first pose at row 0.
        """
        st = self.stepper
        if starts is None:
            dq = prefix[s] - prefix[s - 1] if s > 0 else None
            layer = [st.node(prefix[s].copy(), dq, s, -1)]
        else:
            layer = [st.node(np.array(a), None, 0, -1) for a in starts]
            layer = [nd for nd in layer if nd.score <= 1.0]
        if self.avoid is not None:
            for nd in layer:
                nd.gap = self.avoid.at(nd.theta).gap
            layer = [nd for nd in layer if nd.gap > self.avoid.resolution]
        if not layer:
            return _Outcome(prefix[:s], s, "no start configuration on the first pose", None)
        history: list[list[_Node]] = [layer]
        touched: Any = None  # the last contact a child was dropped for
        scale = 1.0 / self.robot.velocity
        redundant = self.robot.nv > 6 and any(drifts)
        for k in range(s + 1, e + 1):
            children: list[_Node] = []
            # the child nearest its pose among those lost, and what bound it
            worst: tuple[float, str, str | None, tuple[float, float] | None] = (
                math.inf, "pose", None, None)
            for i, node in enumerate(layer):
                for c in drifts:
                    child, binding = st.step(node, k, c, i)
                    if child is not None and child.score <= 1.0:
                        near = self._near(node, child)
                        if near is None:
                            children.append(child)
                            continue
                        touched = near
                        continue
                    score = math.inf if child is None else child.score
                    if score < worst[0] or (worst[2] is None and binding[1] is not None):
                        worst = (score, *binding,
                                 None if child is None else st.errors(child, k))
            if not children:
                rows = self.backtrack(history, 0)
                cause = _cause(worst[1], worst[2], self.robot, self.acceleration, worst[3])
                if touched is not None and worst[0] == math.inf:
                    cause = f"collision: {touched.body1} touches {touched.body2}"
                return _Outcome(np.concatenate((prefix[:s], rows)), k, cause, worst[2])
            chosen = self.spread(children, width, scale)
            if redundant:
                for child in chosen:
                    st.null_basis(child, layer[child.parent])
            layer = chosen
            history.append(layer)
        outcomes = []
        for i in sorted(range(len(layer)), key=lambda i: layer[i].score)[:CARRIED]:
            rows = self.backtrack(history, i)
            outcomes.append(self.carried_on(np.concatenate((prefix[:s], rows)), layer[i], e))
            if outcomes[-1].reached == self.n:
                break
        return max(outcomes, key=lambda out: out.reached)

    def _near(self, parent: _Node, child: _Node) -> Any:
        """The closest pair that touches at ``child`` (a ``Proximity``), or None when free.

        None too when contact is not avoided. The gap is measured only where the motion
        bound from the parent's cannot prove it above :data:`NEAR`: away from the table and
        the arm's own links a child costs nothing.
        """
        avoid = self.avoid
        if avoid is None:
            return None
        child.gap = avoid.moved_gap(parent.gap, child.theta - parent.theta)
        if child.gap >= NEAR:
            return None
        near = avoid.at(child.theta)
        child.gap = near.gap
        return near if near.gap <= avoid.resolution else None

    @staticmethod
    def spread(children: list[_Node], width: int, scale: F64) -> list[_Node]:
        """Up to ``width`` children spread over joint space.

        Farthest-point selection, from the child nearest its pose; the distance is the
        largest |Δθⱼ|/v_maxⱼ, the time [s] to move between them at full speed.
        """
        if len(children) <= width:
            return children
        X = np.array([c.theta for c in children]) * scale
        first = int(np.argmin([c.score for c in children]))
        chosen = [first]
        dist = np.abs(X - X[first]).max(axis=1)
        while len(chosen) < width:
            j = int(np.argmax(dist))
            if dist[j] <= 1e-9:
                break
            chosen.append(j)
            np.minimum(dist, np.abs(X - X[j]).max(axis=1), out=dist)
        return [children[j] for j in chosen]

    @staticmethod
    def backtrack(history: list[list[_Node]], i: int) -> F64:
        """The path (rows of the window) that ends at node ``i`` of the last layer."""
        rows = []
        for layer in reversed(history):
            node = layer[i]
            rows.append(node.theta)
            i = node.parent
        return np.array(rows[::-1])

    def solutions(self) -> list[F64]:
        """IK solutions of the first pose within the band: the start, then from seeds."""
        if self._solutions is not None:
            return self._solutions
        out = [self.start]
        target = self.stepper.target(0)
        for seed in seed_angles(self.robot, RESTARTS, 0):
            self.ik.reset(seed)
            self.ik.solve(target, max_steps=STEPS, position_tolerance=self.tol.position / 10,
                          orientation_tolerance=self.tol.orientation / 10)
            st = self.ik.state
            a = self.ik.angles.copy()
            if (st.position_error <= self.tol.position
                    and st.orientation_error <= self.tol.orientation
                    and (a >= self.band[0]).all() and (a <= self.band[1]).all()
                    and all(np.abs(a - b).max() > 1e-3 for b in out)):
                out.append(a)
        # nearest the tracker's start first (time at full speed): the least different path
        out[1:] = sorted(out[1:], key=lambda b: float(np.max(np.abs(b - self.start)
                                                              / self.robot.velocity)))
        self._solutions = out
        return out

    def restart(self) -> _Outcome:
        """The whole demonstration tracked from each IK solution of the first pose."""
        best: _Outcome | None = None
        for a in self.solutions()[1:]:
            joints, reached, why = self.tracked(a, 0)
            out = self.judged(joints, reached, why)
            if best is None or out.reached > best.reached:
                best = out
            if out.reached == self.n:
                break
        return best or _Outcome(self.start[None, :], 0, "no other IK solution of the first "
                                "pose within the limits", None)


@dataclass(frozen=True)
class _Link:
    """One strategy of the chain: its name, what it runs, and when it applies."""

    method: str
    run: Callable[[_Search, F64, int], _Outcome]
    free_only: bool = False  # only when the start configuration is free
    from_start: bool = False  # rebuilds the path from row 0 (so needs no valid prefix)


def _window(search: _Search, r: int, back: float) -> tuple[int, int]:
    """Rows of the window from ``back`` [s] before row ``r`` to :data:`AHEAD` after it."""
    return (search.row_at(search.time[r] - back), search.row_at(search.time[r] + AHEAD))


def _retrack(search: _Search, path: F64, r: int) -> _Outcome:
    return search.beam(path, *_window(search, r, BACK[0]), 1, (0.0,))


def _beam(back: float, width: int) -> Callable[[_Search, F64, int], _Outcome]:
    def run(search: _Search, path: F64, r: int) -> _Outcome:
        return search.beam(path, *_window(search, r, back), width, DRIFTS)
    return run


def _beam_from_start(search: _Search, path: F64, r: int) -> _Outcome:
    starts = None if search.fixed_start else search.solutions()
    return search.beam(path, 0, _window(search, r, 0.0)[1], WIDTHS[-1], DRIFTS, starts)


def _restart(search: _Search, path: F64, r: int) -> _Outcome:
    return search.restart()


CHAIN = (
    _Link("retrack", _retrack),
    _Link("beam", _beam(BACK[0], WIDTHS[0])),
    _Link("beam", _beam(BACK[1], WIDTHS[1])),
    _Link("restart", _restart, free_only=True, from_start=True),
    _Link("beam from start", _beam_from_start, from_start=True),
)
"""The strategies in the order tried (module docstring)."""
STRATEGIES = tuple(dict.fromkeys(link.method for link in CHAIN))
"""Their names: ``retrack``, ``beam``, ``restart``, ``beam from start``."""


def search_path(robot: Robot, position: F64, orientation: F64, time: F64, start: F64,
                fixed_start: bool, tracking: Tracking, failure_row: int, *,
                frame: str | None = None, tolerances: PoseTolerances | None = None,
                settings: IKSettings | None = None, acceleration: F64 | None = None,
                strategies: Sequence[str] = STRATEGIES, budget: float | None = None,
                avoid: SelfCollisionModel | None = None) -> PathSearch:
    """Search harder for a joint path where the differential tracker failed (module docstring).

    Args:
        robot: The arm.
        position: Target positions of ``frame`` [m] (N, 3), base frame.
        orientation: Target quaternions (x, y, z, w) (N, 4).
        time: Sample times [s] (N,), increasing.
        start: Joint angles [rad] (nv,) the tracking started from.
        fixed_start: The path must start there (recorded joints); else any configuration
            reaching the first pose may.
        tracking: The tracker's run from ``start`` (its rows before ``failure_row`` are kept
            as they are, up to the search's window).
        failure_row: The first row the tracking failed (its error beyond the tolerances).
        frame: Frame the poses are of (default: the tool frame).
        tolerances: Largest position [m] and orientation [rad] error (default 1 mm, 1°);
            ``check.Tolerances`` will do.
        settings: The IK's settings (its limit margin, length scale and damping apply).
        acceleration: Acceleration limits [rad/s²] (nv,), e.g. 20 for every xArm7 joint;
            None for none.
        strategies: The methods of :data:`CHAIN` to try (default all), e.g. ``("beam",)``
            to measure one alone.
        budget: Wall time [s] after which no new try starts (default :data:`BUDGET_S` +
            :data:`BUDGET_PER_ROW_S` a row); a search stopped by it says so in ``cause``.
        avoid: Contact to keep out of (the arm's own links, the tool and the table): every
            path is cut at its first contact, rows or the motions between them, and the beam
            drops configurations in contact. None: contact is not looked at.

    Returns:
        The path when found (verified by :func:`verify_path`), else where the path that got
        furthest breaks off and why, with every try.

    Raises:
        BadInput: arrays of the wrong shape, non-increasing times, or a failure row outside
            the demonstration.
    """
    t0 = _clock.perf_counter()
    position, orientation, time, start, acc = _checked(robot, position, orientation, time,
                                                       start, tracking, failure_row,
                                                       acceleration)
    tol = tolerances or _DefaultTolerances()
    settings = settings or IKSettings()
    search = _Search(robot, position, orientation, time, start, fixed_start, frame, tol,
                     settings, acc, avoid)
    if failure_row == 0:
        dp, dr = search.stepper.errors(search.stepper.node(start, None, 0, -1), 0)
        current = _Outcome(start[None, :], 0, "the start configuration is off the first "
                           f"pose ({_pose_cause(dp, dr)})", None)
    else:
        why = None
        if len(tracking.position_error) > failure_row:
            why = Violation(failure_row, "pose", None, _pose_cause(
                float(tracking.position_error[failure_row]),
                float(tracking.orientation_error[failure_row])))
        current = search.judged(np.array(tracking.joints[:failure_row], dtype=float),
                                failure_row, why)
    methods: list[str] = []
    best = current
    limit = BUDGET_S + BUDGET_PER_ROW_S * len(position) if budget is None else budget
    spent = False
    for _ in range(ROUNDS):
        r = current.reached
        # a try helps when its path passes the failure's window, where tracking takes over
        past = search.row_at(search.time[min(r, search.n - 1)] + AHEAD)
        progressed = False
        for link in CHAIN:
            if link.method not in strategies or (link.free_only and fixed_start) \
                    or (r == 0 and not link.from_start):
                continue
            method = link.method
            t1 = _clock.perf_counter()
            if t1 - t0 > limit:
                spent = True
                break
            out = link.run(search, current.joints, r)
            if out.reached == search.n:
                why = verify_path(robot, out.joints, position, orientation, time,
                                  frame=search.frame, tolerances=tol, margin=search.margin,
                                  acceleration=acc, start=start if fixed_start else None)
                if why is not None:  # what the independent check rejects is cut where it fails
                    out = _Outcome(out.joints[:why.row], why.row, why.cause, why.joint)
            search.tries.append(Try(method, _first_change(current.joints, out.joints),
                                    out.reached, out.cause, _clock.perf_counter() - t1))
            if out.reached == search.n:
                methods.append(method)
                return PathSearch(True, out.joints, "+".join(methods), None, "", None,
                                  tuple(search.tries), _clock.perf_counter() - t0)
            if out.reached > best.reached or (out.reached == best.reached
                                              and best.joint is None
                                              and out.joint is not None):
                best = out  # at the same row, a cause that names a joint says more
            if out.reached > past:
                current, progressed = out, True
                methods.append(method)
                break
        if not progressed:
            break
    cause = best.cause or "pose error"
    if spent:
        cause += f" (the search stopped at its {limit:.1f} s budget)"
    return PathSearch(False, None, "", best.reached, cause, best.joint,
                      tuple(search.tries), _clock.perf_counter() - t0)


def _first_change(before: F64, after: F64) -> int:
    """First row where two paths differ (the shorter one's length when one extends the other)."""
    m = min(len(before), len(after))
    diff = np.flatnonzero(np.any(before[:m] != after[:m], axis=1))
    return int(diff[0]) if len(diff) else m


def _checked(robot: Robot, position: Any, orientation: Any, time: Any, start: Any,
             tracking: Tracking, failure_row: int, acceleration: Any
             ) -> tuple[F64, F64, F64, F64, F64 | None]:
    """The arguments as float arrays, or BadInput naming the first that is wrong."""
    p = np.asarray(position, dtype=float)
    o = np.asarray(orientation, dtype=float)
    t = np.asarray(time, dtype=float)
    n = len(t)
    if t.ndim != 1 or n < 2 or not np.isfinite(t).all() or not (np.diff(t) > 0).all():
        raise BadInput(f"search_path: time must be N ≥ 2 increasing finite times [s]; found "
                       f"shape {t.shape}")
    if p.shape != (n, 3) or o.shape != (n, 4):
        raise BadInput(f"search_path: expected position (N, 3) and orientation (N, 4) with "
                       f"N = {n} (the times); found {p.shape} and {o.shape}")
    a = robot.check_joints(start, "search_path")
    if not 0 <= failure_row < n:
        raise BadInput(f"search_path: failure_row {failure_row} outside the demonstration's "
                       f"rows 0 … {n - 1}")
    tracked = np.shape(tracking.joints)
    if len(tracked) != 2 or tracked[1] != robot.nv or tracked[0] < failure_row:
        raise BadInput(f"search_path: the tracking's joints {tracked} must hold the "
                       f"{failure_row} rows before the failure, {robot.nv} joints wide")
    acc = None
    if acceleration is not None:
        acc = np.broadcast_to(np.asarray(acceleration, dtype=float), (robot.nv,)).copy()
        if not (acc > 0).all():
            raise BadInput(f"search_path: acceleration limits must be > 0 [rad/s²]; found "
                           f"{acc.tolist()}")
    return p, o, t, a, acc

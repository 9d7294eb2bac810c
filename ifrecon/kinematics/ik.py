"""Differential inverse kinematics as one QP per time step.

Each step moves the joints by Δθ [rad] toward the next target pose of a frame, solving::

    min_Δθ  ½‖J_s Δθ − e'‖² + ½λ‖Δθ‖² + ½μ‖Δθ − k (θ_mid − θ)‖²
    s.t.    max(−v dt, θ_lo + m − θ) ≤ Δθ ≤ min(v dt, θ_hi − m − θ)

* e is the 6-D pose error from the *current* pose to the next target (position [m] divided
  by the length scale L, rotation vector [rad]), so the step carries the target's motion and
  feedback on whatever error has accumulated: tracking does not drift;
* J_s and e' are the JParse treatment of the scaled frame Jacobian (see
  :mod:`ifrecon.kinematics.singularity`); away from singularities they are J and e;
* λ is damping; the μ term pulls limited joints toward the middle of their range, weakly,
  so it acts mostly in the arm's null space and keeps joints away from their limits;
* the bounds hold joint positions a margin m inside their limits and joint speeds at or
  below their limits v (dt is the sample interval [s]). A joint inside its margin band may
  not move further toward its limit, but is not forced back.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ifrecon.exceptions import BadParameter
from ifrecon.kinematics.qp import box_qp_active_set, make_qp
from ifrecon.kinematics.robot import Robot, pin
from ifrecon.kinematics.singularity import singular_task

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class IKSettings:
    """Weights, margins and thresholds of the IK step.

    Attributes:
        length_scale: L [m]; a rotation of 1 rad weighs like a displacement of L.
        damping: λ, weight of ‖Δθ‖² (scaled task units per rad²).
        posture_weight: μ, weight of the mid-range posture term.
        posture_gain: k, fraction of the distance to mid-range asked for per step.
        limit_margin: m [rad], distance kept from every position limit (default 1°).
        gamma: JParse threshold γ on σ_min/σ_max of the scaled Jacobian. 0.05, half of the
            JParse paper's 0.1: at a tool frame 0.17 m beyond the xArm7's flange, ordinary
            table-top configurations measure 0.07–0.11, and the treatment should act only
            where the arm nears a singularity (0.02 at the wrist singularity).
    """

    length_scale: float = 0.3
    damping: float = 1e-6
    posture_weight: float = 1e-4
    posture_gain: float = 0.02
    limit_margin: float = math.radians(1.0)
    gamma: float = 0.05

    def __post_init__(self) -> None:
        for name in ("length_scale", "gamma"):
            if not getattr(self, name) > 0:
                raise BadParameter(name, getattr(self, name), "a positive value")
        for name in ("damping", "posture_weight", "posture_gain", "limit_margin"):
            if not getattr(self, name) >= 0:
                raise BadParameter(name, getattr(self, name), "a value ≥ 0")


@dataclass
class StepState:
    """What one step measured; overwritten by every :meth:`DifferentialIK.step`.

    Attributes:
        position_error: Distance [m] from the frame to its target after the step.
        orientation_error: Angle [rad] from the frame's orientation to the target's.
        ratio: σ_min/σ_max of the scaled Jacobian at the new configuration.
        manipulability: ∏σᵢ of the scaled Jacobian at the new configuration.
        singular: JParse treatment was applied in this step.
        solved: The QP solver succeeded (else the exact active-set fallback was used).
    """

    position_error: float = 0.0
    orientation_error: float = 0.0
    ratio: float = 1.0
    manipulability: float = 0.0
    singular: bool = False
    solved: bool = True


class DifferentialIK:
    """Tracks target poses of one frame with one box-constrained QP per step.

    Args:
        robot: The robot.
        frame: Frame whose pose is tracked (default: the robot's tool frame).
        settings: Weights, margins and thresholds.
        solver: ``"osqp"`` (native API, warm-started) or a qpsolvers backend name.
    """

    def __init__(self, robot: Robot, frame: str | None = None,
                 settings: IKSettings | None = None, solver: str = "osqp") -> None:
        self.robot = robot
        self.frame = frame or robot.tool_frame
        self.fid = robot.frame_id(self.frame)
        self.settings = settings or IKSettings()
        self.solver = solver
        self.qp = make_qp(solver, robot.nv)
        n = robot.nv
        s = self.settings
        self._scale = np.array([1 / s.length_scale] * 3 + [1.0] * 3)
        m = s.limit_margin
        self._lo = robot.lower + m
        self._hi = robot.upper - m
        limited = ~robot.continuous
        self._limited = limited
        self._mid = 0.5 * (np.where(limited, robot.lower, 0.0)
                           + np.where(limited, robot.upper, 0.0))
        self._reg = (s.damping + s.posture_weight) * np.eye(n)
        self._posture = np.where(limited, s.posture_weight * s.posture_gain, 0.0)
        self.data = robot.model.createData()  # own data: several IK stages may interleave
        self.angles = robot.home.copy()
        self.q = robot.q_of(self.angles)
        self.state = StepState()
        self._J = np.zeros((6, n))
        self._e = np.zeros(6)
        self._update_kinematics()

    def _update_kinematics(self) -> None:
        r = self.robot
        self.robot.q_into(self.angles, self.q)
        J = pin.computeFrameJacobian(r.model, self.data, self.q, self.fid,
                                     pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        pin.updateFramePlacement(r.model, self.data, self.fid)
        np.multiply(J, self._scale[:, None], out=self._J)
        self.pose = self.data.oMf[self.fid]
        # One set of singular values per configuration serves the singularity measure and
        # the next step's JParse test; singular vectors are computed only when it applies.
        self.singular_values: F64 = np.asarray(np.linalg.svd(self._J, compute_uv=False),
                                               dtype=np.float64)

    def reset(self, angles: F64) -> None:
        """Start from joint angles ``angles`` (nv,) [rad]."""
        self.angles = np.array(angles, dtype=float)
        self._update_kinematics()

    def error(self, target: object) -> F64:
        """Scaled 6-D error from the current pose to ``target`` (a world-frame SE3)."""
        e = self._e
        e[:3] = (target.translation - self.pose.translation) * self._scale[:3]  # type: ignore[attr-defined]
        e[3:] = pin.log3(target.rotation @ self.pose.rotation.T)  # type: ignore[attr-defined]
        return e

    def step(self, target: object, dt: float) -> F64:
        """Move toward ``target`` (world-frame SE3) within one sample interval ``dt`` [s].

        Returns:
            Δθ [rad] (nv,); ``self.angles`` holds the new joint angles and ``self.state``
            what the step measured.
        """
        s = self.settings
        task = singular_task(self._J, self.error(target), s.gamma, self.singular_values)
        Js = task.jacobian
        H = Js.T @ Js + self._reg
        g = -(Js.T @ task.target)
        g -= self._posture * (self._mid - self.angles)
        vmax = self.robot.velocity * dt
        # Inside the margin band (or beyond a limit) a joint may not move further out, but is
        # not forced back in: pushing it back at full speed would jerk the tool off its path.
        lo = np.maximum(-vmax, np.minimum(self._lo - self.angles, 0.0))
        hi = np.minimum(vmax, np.maximum(self._hi - self.angles, 0.0))
        dq = self.qp.solve(H, g, lo, hi)
        solved = dq is not None
        if dq is None or float(np.max(np.maximum(lo - dq, dq - hi))) > 1e-9:
            # no answer, or one outside the bounds by more than rounding: clipping it would
            # bend the tool's motion, so solve the box QP exactly instead
            dq = box_qp_active_set(H, g, lo, hi)
            solved = dq is not None and solved
        np.clip(dq, lo, hi, out=dq)  # rounding must never leave the limits
        self.angles += dq
        self._update_kinematics()
        e = self.error(target)
        st = self.state
        st.position_error = float(np.linalg.norm(e[:3])) * s.length_scale
        st.orientation_error = float(np.linalg.norm(e[3:]))
        sv = self.singular_values
        st.ratio = float(sv[-1] / sv[0]) if sv[0] > 0 else 0.0
        st.manipulability = float(np.prod(sv))
        st.singular = task.singular
        st.solved = solved
        return dq

    def solve(self, target: object, *, max_steps: int = 500, dt: float = 0.05,
              position_tolerance: float = 1e-5, orientation_tolerance: float = 1e-4) -> bool:
        """Iterate steps toward a fixed target until within tolerance [m], [rad].

        Returns:
            True when it converged within ``max_steps`` steps of ``dt`` [s] each.
        """
        for _ in range(max_steps):
            self.step(target, dt)
            if (self.state.position_error < position_tolerance
                    and self.state.orientation_error < orientation_tolerance):
                return True
        return False

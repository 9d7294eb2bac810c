"""Differential inverse kinematics as one QP per time step.

Each step moves the joints by Δθ [rad] toward the next target pose of a frame, solving::

    min_Δθ  ½‖J_s Δθ − e'‖² + ½λ‖Δθ‖² + ½μ‖N (Δθ − k (θ_mid − θ))‖²
    s.t.    max(−v dt, θ_lo + m − θ) ≤ Δθ ≤ min(v dt, θ_hi − m − θ)

* e is the pose error from the *current* pose to the next target as a body twist,
  ξ = log(T⁻¹ T_target) in SE(3) (its translational part [m] divided by the length scale L,
  its rotation [rad]), so the step carries the target's motion and feedback on whatever
  error has accumulated: tracking does not drift. The twist, rather than separate position
  and rotation-vector errors, accounts for the tool frame sweeping an arc while it turns;
  on a lifted demo it halves the per-step tracking error;
* J is the scaled body Jacobian of the frame, taken through the log's own Jacobian (exact
  Gauss–Newton, so a far target also converges quickly), and evaluated at the step's
  predicted midpoint θ + Δθ_prev/2 rather than at θ: the frame's displacement over a step is
  J(θ + Δθ/2) Δθ to second order, so a steadily moving target is tracked with no lag from
  the path's curvature (on a lifted demo the median per-step error drops from 0.2 µm to
  below 0.001 µm). J_s and e' are its JParse treatment (see
  :mod:`ifrecon.ik.singularity`); away from singularities they are J and e;
* λ is damping; the μ term pulls limited joints toward the middle of their range, inside
  the null space of J_s (N is its projector), so it keeps joints away from their limits
  without ever pulling the tool off its target;
* the bounds hold joint positions a margin m inside their limits and joint speeds at or
  below their limits v (dt is the sample interval [s]). A joint inside its margin band may
  not move further toward its limit, but is not forced back;
* with acceleration limits a [rad/s²] (the robot configuration's ``acceleration``), the step
  also keeps the joint velocity within a·dt of the last step's, |Δθ/dt − θ̇_prev| ≤ a dt, and
  toward a position limit d [rad] away only speeds from which the joint can still brake
  before it, the viability bound θ̇ ≤ √(2 a d) taken at the step's end
  (θ̇² = 2a (d − θ̇ dt)). Where the acceleration window and the position/speed box do not
  meet, the box wins: positions and speeds are kept, and the check reports the
  acceleration. The velocity before a tracker's first step (:meth:`DifferentialIK.reset`)
  is unknown — a recording may start in motion — so that step's change is free.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial

import numpy as np
from numpy.typing import NDArray

from ifrecon.exceptions import BadParameter
from ifrecon.ik import kernels as K
from ifrecon.ik import workspace as W
from ifrecon.ik.chain import SerialChain
from ifrecon.ik.solvers import DEFAULT_SOLVER, make_qp
from ifrecon.ik.solvers.polish import BAND, KKT_TOLERANCE, ROOM
from ifrecon.robot.model import Robot, pin

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]


@dataclass(frozen=True)
class IKSettings:
    """Weights, margins and thresholds of the IK step.

    Attributes:
        length_scale: L [m]; a rotation of 1 rad weighs like a displacement of L.
        damping: λ, weight of ‖Δθ‖² (scaled task units per rad²).
        posture_weight: μ, weight of the mid-range posture term.
        posture_gain: k, fraction of the distance to mid-range asked for per step.
        limit_margin: m [rad], distance kept from every position limit (default 1°).
        gamma: JParse threshold γ on σ_min/σ_max of the scaled Jacobian. 0.02, a fifth of
            the JParse paper's 0.1: at a tool frame 0.17 m beyond the xArm7's flange,
            ordinary table-top configurations measure 0.07–0.11, and a 7-DoF arm keeps rank
            6 at its wrist singularity (0.025 there), where the bounded QP step tracks
            without help; at 0.05 the treatment lagged the tool by 0.07 mm along a line
            through it (``tools/bench_ik.py``). It acts nearer a loss of rank.
    """

    length_scale: float = 0.3
    damping: float = 1e-6
    posture_weight: float = 1e-4
    posture_gain: float = 0.02
    limit_margin: float = math.radians(1.0)
    gamma: float = 0.02

    def __post_init__(self) -> None:
        for name in ("length_scale", "gamma"):
            if not getattr(self, name) > 0:
                raise BadParameter(name, getattr(self, name), "a positive value")
        for name in ("damping", "posture_weight", "posture_gain", "limit_margin"):
            if not getattr(self, name) >= 0:
                raise BadParameter(name, getattr(self, name), "a value ≥ 0")


class StepState:
    """What the last :meth:`DifferentialIK.step` measured; read from the stage's buffer.

    Attributes:
        position_error: Distance [m] from the frame to its target after the step.
        orientation_error: Angle [rad] from the frame's orientation to the target's.
        ratio: σ_min/σ_max of the scaled Jacobian at the new configuration.
        manipulability: ∏σᵢ of the scaled Jacobian at the new configuration.
        singular: JParse treatment was applied in this step.
        solved: The QP solver succeeded (else the exact active-set fallback was used).
    """

    __slots__ = ("_out", "singular", "solved")

    def __init__(self, out: F64) -> None:
        self._out = out
        self.singular = False
        self.solved = True

    @property
    def position_error(self) -> float:
        """Distance [m] from the frame to its target after the step."""
        return float(self._out[0])

    @property
    def orientation_error(self) -> float:
        """Angle [rad] from the frame's orientation to the target's after the step."""
        return float(self._out[1])

    @property
    def ratio(self) -> float:
        """σ_min/σ_max of the scaled Jacobian at the new configuration."""
        return float(self._out[2])

    @property
    def manipulability(self) -> float:
        """∏σᵢ of the scaled Jacobian at the new configuration."""
        return float(self._out[3])


class DifferentialIK:
    """Tracks target poses of one frame with one box-constrained QP per step.

    Pinocchio computes the frame's placement and Jacobian; the rest of a step runs as
    compiled kernels (:mod:`ifrecon.ik.kernels`) on arrays allocated here once. With the
    exact solver on a chain of one-DoF joints, :meth:`track` runs a whole trajectory in one
    compiled loop (:mod:`ifrecon.ik.path_tracking`), the same steps without Python between
    them.

    Args:
        robot: The robot.
        frame: Frame whose pose is tracked (default: the robot's tool frame).
        settings: Weights, margins and thresholds.
        solver: ``"active-set"`` (ifrecon's exact compiled solver; the default and the
            fastest), ``"osqp"`` (native API, warm-started), ``"daqp"``, ``"quadprog"``,
            ``"proxqp"`` (their native APIs) or any other qpsolvers backend name.
    """

    def __init__(self, robot: Robot, frame: str | None = None,
                 settings: IKSettings | None = None, solver: str = DEFAULT_SOLVER) -> None:
        self.robot = robot
        self.frame = frame or robot.tool_frame
        self.fid = robot.frame_id(self.frame)
        self.settings = settings or IKSettings()
        self.solver = solver
        self.qp = make_qp(solver, robot.nv)
        self._exact = solver == "active-set"
        # the frame's kinematics for the compiled path loop (None: not a one-DoF chain)
        self.chain = SerialChain.of(robot.model, self.fid) if self._exact else None
        n = self._n = robot.nv
        s = self.settings
        # all of the step's arrays live in one buffer (see ik_workspace); these are views
        self._w = np.zeros(W.buffer_size(n))
        self._layout = W.layout(n)
        self._iw = np.zeros(2 * n, dtype=np.int64)
        self._w[[W.INV_LENGTH, W.GAMMA, W.DAMPING, W.POSTURE_WEIGHT]] = (
            1.0 / s.length_scale, s.gamma, s.damping, s.posture_weight)
        v = W.views(self._w, n)
        limited = ~robot.continuous
        m = s.limit_margin
        v[W.LO_LIMIT][:] = robot.lower + m
        v[W.HI_LIMIT][:] = robot.upper - m
        v[W.MID][:] = 0.5 * (np.where(limited, robot.lower, 0.0)
                             + np.where(limited, robot.upper, 0.0))
        v[W.POSTURE][:] = np.where(limited, s.posture_gain, 0.0)
        v[W.VMAX][:] = robot.velocity
        v[W.AMAX][:] = robot.acceleration
        self._amax: F64 = v[W.AMAX]
        self._vprev: F64 = v[W.VPREV]
        self._J: F64 = v[W.JAC]
        self._sv: F64 = v[W.SV]
        self._angles: F64 = v[W.ANGLES]
        self._H, self._g, self._qlo, self._qhi = v[W.H], v[W.G], v[W.LO], v[W.HI]
        self._dq, self._measured = v[W.DQ], v[W.OUT]
        self._previous = v[W.PREVIOUS]
        self._eigvecs = v[W.EIGVECS]
        lin_q, lin_a, cs_q, cs_a = robot._lin_q, robot._lin_a, robot._cs_q, robot._cs_a
        self._index = np.r_[len(lin_q), len(cs_q), lin_q, lin_a, cs_q, cs_a].astype(np.int64)
        self.data = robot.model.createData()  # own data: several IK stages may interleave
        self._mid_data = robot.model.createData()  # the midpoint Jacobian's, apart
        self.q = robot.q_of(robot.home)
        self._q_mid = self.q.copy()
        # live views of the frame's placement in self.data, which Pinocchio's
        # computeFrameJacobian updates along with the Jacobian
        self.pose = self.data.oMf[self.fid]
        self._p, self._R = self.pose.translation, self.pose.rotation
        self.state = StepState(self._measured)
        # the arguments of the step's calls, bound once (a step is ~15 µs; lookups count)
        jac = pin.computeFrameJacobian
        rf = pin.ReferenceFrame
        model = robot.model
        self._mid_jacobian = partial(jac, model, self._mid_data, self._q_mid, self.fid,
                                     rf.LOCAL)
        self._jacobian = partial(jac, model, self.data, self.q, self.fid,
                                 rf.LOCAL_WORLD_ALIGNED)
        # the phases on this stage's arrays, which the Step takes once (workspace.Step)
        steps = W.Step(self._w, self._layout, n, self._iw, self._index, self.q, self._q_mid,
                       self._p, self._R)
        self._steps = steps
        self._prepare, self._integrate_exact = steps.prepare, steps.integrate_exact
        self._integrate_answer, self._measure_step = steps.integrate_answer, steps.measure
        self._integrate_polished = steps.integrate_polished
        # an iterative backend's raw answer, polished in the same compiled call that takes it
        # (None: the backend's answers are exact, or it polishes them itself)
        self._unpolished = getattr(self.qp, "unpolished", None)
        self._qp_args = (self._H, self._g, self._qlo, self._qhi)
        self.reset(robot.home)

    def set_position_limits(self, lower: F64, upper: F64) -> None:
        """Hold the joints within ``lower`` .. ``upper`` [rad] (nv,), less the margin.

        ±inf frees a joint. Used to ask whether a pose is reachable at all when the limits
        are lifted (the evidence behind a ``joint limit`` verdict).
        """
        v = W.views(self._w, self._n)
        m = self.settings.limit_margin
        limited = np.isfinite(lower) & np.isfinite(upper)
        v[W.LO_LIMIT][:] = np.asarray(lower, dtype=float) + m
        v[W.HI_LIMIT][:] = np.asarray(upper, dtype=float) - m
        v[W.MID][:] = np.where(limited, 0.5 * (np.where(limited, lower, 0.0)
                                               + np.where(limited, upper, 0.0)), 0.0)
        v[W.POSTURE][:] = np.where(limited, self.settings.posture_gain, 0.0)

    def set_acceleration_limits(self, acceleration: F64) -> None:
        """Bound each joint's change of velocity by ``acceleration`` [rad/s²] (nv,) from now on.

        inf frees a joint; the robot's own limits are the default.
        """
        self._amax[:] = acceleration

    @property
    def angles(self) -> F64:
        """The joint angles (nv,) [rad]: a live view, updated by every step (use reset)."""
        return self._angles

    @property
    def singular_values(self) -> F64:
        """Singular values of the scaled frame Jacobian at the current angles, largest first."""
        return self._sv

    def reset(self, angles: F64, velocity: F64 | None = None) -> None:
        """Start from joint angles ``angles`` (nv,) [rad], moving at ``velocity`` [rad/s] (nv,).

        Without a velocity it is unknown (a recording may start in motion): the first step's
        change of velocity is then free of the acceleration limits.
        """
        self.angles[:] = angles
        self._previous[:] = 0.0
        self._vprev[:] = math.nan if velocity is None else velocity
        self._eigvecs[:] = np.eye(6)
        self.robot.q_into(self.angles, self.q)
        self._q_mid[:] = self.q
        self._measure(self._p, self._R)

    @property
    def compiled(self) -> bool:
        """:meth:`track` runs in one compiled loop (the exact solver on a one-DoF chain)."""
        return self.chain is not None

    def buffers(self) -> tuple[F64, I64, I64, I64, F64, F64]:
        """The step's working memory for compiled loops (see :mod:`.workspace`).

        The float buffer and its layout, the int scratch, the configuration index, and q and
        the midpoint configuration (nq,).
        """
        return self._w, self._layout, self._iw, self._index, self.q, self._q_mid

    def sync(self) -> None:
        """Bring Pinocchio's data (``self.pose``) up to the angles after a compiled loop."""
        self._jacobian()
        pin.updateFramePlacement(self.robot.model, self.data, self.fid)

    def _measure(self, tp: F64, tR: F64) -> None:
        """Jacobian and placement at ``self.q``; singular values, error to (tp [m], tR)."""
        self._measure_step(self._jacobian(), tp, tR)

    def error(self, target: object) -> F64:
        """Scaled 6-D error from the current pose to ``target`` (a world-frame SE3).

        Position [m] divided by the length scale L, then the rotation vector [rad], both in
        the world frame.
        """
        e = np.zeros(6)
        K.pose_error(self._p, self._R, target.translation,  # type: ignore[attr-defined]
                     target.rotation, 1.0 / self.settings.length_scale,  # type: ignore[attr-defined]
                     e)
        return e

    def step(self, target: object, dt: float) -> F64:
        """Move toward ``target`` (world-frame SE3) within one sample interval ``dt`` [s].

        Returns:
            Δθ [rad] (nv,), a view into the stage's buffer valid until the next step;
            ``self.angles`` holds the new joint angles and ``self.state`` what the step
            measured.
        """
        tp = target.translation  # type: ignore[attr-defined]
        tR = target.rotation  # type: ignore[attr-defined]
        st = self.state
        # the Jacobian at the step's predicted midpoint θ + Δθ_prev/2 (exact to second order
        # when the joints move steadily), not at θ: see the module docstring
        st.singular = self._prepare(self._mid_jacobian(), tp, tR, dt)
        if self._exact:
            st.solved = self._integrate_exact()
        elif self._unpolished is not None:
            # the same as qp.solve (the polish of :mod:`.solvers.polish`, then the answer)
            # in one call: 3 when the polish refused the answer (the exact fallback took it)
            x = self._unpolished(*self._qp_args)
            if x is None:
                self._integrate_exact()
                st.solved = False
            else:
                st.solved = self._integrate_polished(x, BAND, ROOM, KKT_TOLERANCE) < 2
        else:
            x = self.qp.solve(*self._qp_args)
            if x is None:
                self._integrate_exact()
                st.solved = False
            else:
                st.solved = self._integrate_answer(x) < 2
        self._measure_step(self._jacobian())
        return self._dq

    def solve(self, target: object, *, max_steps: int = 500, dt: float = 0.05,
              position_tolerance: float = 1e-5, orientation_tolerance: float = 1e-4) -> bool:
        """Iterate steps toward a fixed target until within tolerance [m], [rad].

        A solve searches for a configuration rather than executing a motion, so the
        acceleration limits do not apply to its steps (speeds and positions do); the next
        step's velocity change is free, as after :meth:`reset`.

        Returns:
            True when it converged within ``max_steps`` steps of ``dt`` [s] each.
        """
        limits = self._amax.copy()
        self._amax[:] = math.inf
        try:
            for _ in range(max_steps):
                self.step(target, dt)
                if (self.state.position_error < position_tolerance
                        and self.state.orientation_error < orientation_tolerance):
                    return True
            return False
        finally:
            self._amax[:] = limits
            self._vprev[:] = math.nan

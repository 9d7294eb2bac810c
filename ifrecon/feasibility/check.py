"""Can the arm execute a demonstration? Track its poses with the IK stage and judge.

:func:`check_feasibility` starts from the demonstration's recorded joints (or an IK solution
from the home pose), tracks every sample's pose of the given frame with one QP step per
sample interval, and records what the arm did. A sample fails when

* the tracking error exceeds the tolerance (default 1 mm, 1°) — the reason names the cause:
  a joint held at its position limit (``"joint4 at its lower limit from row 1234"``), a joint
  at its velocity limit (``"velocity: joint2 at its limit 3.14 rad/s from row 88"``) or its
  acceleration limit (``"acceleration: joint2 at its limit 20 rad/s² from row 88"``), a pose
  out of reach, or a tracker that lagged or lost its way;
* a joint's speed or acceleration (:mod:`ifrecon.feasibility.motion`) exceeds its limit —
  the IK step keeps both, except where braking for a position limit needs more;
* the arm is singular there (σ_min/σ_max of the scaled Jacobian below
  ``Tolerances.singular``);
* the recorded start configuration lies outside the joint limits;
* the arm touches itself or the table (:mod:`ifrecon.robot.self_collision`), or — with a
  scene — an obstacle.

A tracker's failure is no proof: before the check says infeasible it searches for a joint
path (:mod:`ifrecon.feasibility.path_search`, keeping clear of contact), for contact too, and
asks pointwise IK from many seeds whether any configuration reaches the pose (free of
contact). The verdict names the first failing sample and its reason. The tracked joint trajectory is
part of the report, so a feasible demonstration comes back with the joints that execute it.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, replace
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ifrecon.core.demonstration import Demonstration
from ifrecon.core.table import format_table
from ifrecon.core.trajectory import PoseTrajectory
from ifrecon.exceptions import BadDemonstration
from ifrecon.feasibility.motion import SLACK, Motion, acceleration_at, motion
from ifrecon.feasibility.path_search import PathSearch, search_path
from ifrecon.feasibility.reach import SEEDS, Reach, reach
from ifrecon.ik.differential_ik import DifferentialIK, IKSettings
from ifrecon.ik.path_tracking import Tracking, measure_path, track_path, velocity_ratio
from ifrecon.robot.model import Robot, load_robot, pin
from ifrecon.robot.scene import ClearanceModel, Scene, load_scene
from ifrecon.robot.self_collision import Contact, SelfCollisionModel

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class Tolerances:
    """What counts as executing a demonstration.

    Attributes:
        position: Largest tracking error of the frame's position [m] (1 mm).
        orientation: Largest tracking error of its orientation [rad] (1°).
        singular: Samples where σ_min/σ_max of the scaled Jacobian falls below this are
            flagged singular (``FeasibilityReport.singular_from``). Measured at the xArm7's
            tool frame (L = 0.3 m): 0.126 at home, 0.031 at joint6 = 0.1 rad and 0.019 at
            the wrist singularity joint6 = 0, where joints 5 and 7 align.
        fail_on_singular: Also fail where a sample is singular. Off by default: the JParse
            step keeps tracking bounded near singularities, so a redundant arm usually passes
            through one (the xArm7 must, to turn its tool from pointing down to pointing
            forward); a flagged sample fails when tracking suffers there anyway.
        at_limit: A joint within this [rad] of the IK's limit margin counts as at its limit.
        velocity_ratio: A joint at or above this share of its velocity (or acceleration)
            limit counts as saturated.
    """

    position: float = 1e-3
    orientation: float = math.radians(1.0)
    singular: float = 0.025
    at_limit: float = 1e-4
    velocity_ratio: float = 0.999
    fail_on_singular: bool = False


@dataclass(frozen=True, eq=False)
class FeasibilityReport:
    """Per-sample record of tracking a demonstration, and the verdict.

    Attributes:
        robot: Robot name.
        frame: Frame whose poses were tracked.
        source: The demonstration's source.
        feasible: True when no sample failed.
        first_failure: Row of the first failing sample, or None.
        reason: Why it failed ("" when feasible).
        joint_names: Joint names (nv,).
        joints: Tracked joint angles [rad] (N, nv), continuous joints unwrapped.
        position_error: Tracking error of the position [m] (N,).
        orientation_error: Tracking error of the orientation [rad] (N,).
        speed_ratio: max over joints of |θ̇| / θ̇_max at every row (N,) (row 0 is 0;
            per joint: :attr:`velocity_ratio`).
        acceleration_ratio: max over joints of |θ̈| / θ̈_max at every row (N,)
            (:mod:`ifrecon.feasibility.motion`); 0 without acceleration limits.
        singularity: σ_min/σ_max of the scaled Jacobian (N,).
        manipulability: ∏σᵢ of the scaled Jacobian (N,).
        tolerances: The tolerances applied.
        solver: QP backend used.
        failed_steps: Rows where the QP backend failed and its exact fallback was used.
        singular_from: First row flagged singular (σ_min/σ_max below the tolerance), or None.
        lower: The joints' lower limits [rad] (nv,).
        upper: Their upper limits [rad] (nv,).
        time: The checked rows' times [s] (N,).
        velocity: The joints' velocity limits [rad/s] (nv,).
        slowdown: When the demo fails on speed or tracking lag, the smallest uniform
            slow-down factor (of :data:`SLOWDOWNS`) at which the same path executes, or None.
        clearance: With a scene, the joint path's clearance [m] to it at every row checked
            (up to the first failure), negative inside an obstacle; else None.
        failure: The first failure's facts (kind, row, joint, measure), or None.
        search: When the tracker failed, what the path search
            (:mod:`ifrecon.feasibility.path_search`) found: the joints of a feasible report
            are then its path; else where its best path broke off. None when not run.
    """

    robot: str
    frame: str
    source: str | None
    feasible: bool
    first_failure: int | None
    reason: str
    joint_names: tuple[str, ...]
    joints: F64
    position_error: F64
    orientation_error: F64
    speed_ratio: F64
    acceleration_ratio: F64
    singularity: F64
    manipulability: F64
    tolerances: Tolerances
    solver: str
    failed_steps: tuple[int, ...] = field(default=())
    singular_from: int | None = None
    lower: F64 = field(default_factory=lambda: np.zeros(0), repr=False)
    upper: F64 = field(default_factory=lambda: np.zeros(0), repr=False)
    time: F64 = field(default_factory=lambda: np.zeros(0), repr=False)
    velocity: F64 = field(default_factory=lambda: np.zeros(0), repr=False)
    slowdown: float | None = None
    clearance: F64 | None = None
    failure: Failure | None = None
    search: PathSearch | None = field(default=None, repr=False)

    @property
    def verdict(self) -> str:
        """The verdict's class: ``feasible``, or what the failure is (see :data:`VERDICTS`)."""
        if self.failure is None:
            return "feasible" if self.feasible else "infeasible"
        if self.slowdown is not None:
            return "too fast"
        return VERDICTS.get(self.failure.kind, self.failure.kind)

    @cached_property
    def margin(self) -> F64:
        """Distance of each joint to its nearer limit [rad] (N, nv); inf if continuous.

        Computed when first asked for (an hour at 100 Hz is 20 MB that a verdict does not need).
        """
        with np.errstate(invalid="ignore"):
            out: F64 = np.subtract(self.joints, self.lower)
            np.minimum(out, np.subtract(self.upper, self.joints), out=out)
        return out

    @cached_property
    def velocity_ratio(self) -> F64:
        """|θ̇| / θ̇_max of every joint at every row (N, nv) [1]; row 0 is 0.

        Computed from :attr:`joints` and :attr:`time` when first asked for (an hour at 100 Hz
        is 20 MB that a verdict does not need: :attr:`speed_ratio` is its maximum per row).
        """
        return velocity_ratio(self.joints, self.time, self.velocity)

    @property
    def worst_margin(self) -> tuple[float, str]:
        """Smallest distance to a limit [rad] over the trajectory, and the joint."""
        if not len(self.joints):
            return math.inf, "-"
        with np.errstate(invalid="ignore"):  # per joint, from its extremes: no (N, nv) copy
            m = np.minimum(self.joints.min(axis=0) - self.lower,
                           self.upper - self.joints.max(axis=0))
        m = np.where(np.isnan(m), np.inf, m)
        if not np.isfinite(m).any():
            return math.inf, "-"
        k = int(np.argmin(m))
        return float(m[k]), self.joint_names[k]

    def summary(self) -> dict[str, Any]:
        """The table row as a dict."""
        margin, joint = self.worst_margin
        return {
            "source": self.source, "robot": self.robot, "frame": self.frame,
            "feasible": self.feasible, "verdict": self.verdict,
            "failure": None if self.failure is None else self.failure.to_dict(),
            "first_failure": self.first_failure,
            "reason": self.reason, "worst_margin_rad": margin, "worst_margin_joint": joint,
            "min_singularity": float(self.singularity.min()),
            "max_position_error_m": float(self.position_error.max()),
            "max_orientation_error_rad": float(self.orientation_error.max()),
            "max_velocity_ratio": float(self.speed_ratio.max()) if len(self.speed_ratio)
            else 0.0,
            "max_acceleration_ratio": float(self.acceleration_ratio.max())
            if len(self.acceleration_ratio) else 0.0,
            "solver": self.solver, "samples": len(self.joints),
            "singular_from": self.singular_from, "slowdown": self.slowdown,
            "min_clearance_m": None if self.clearance is None or not len(self.clearance)
            else float(self.clearance.min()),
            "path_search": None if self.search is None else {
                "found": self.search.found, "method": self.search.method,
                "broke_at": self.search.broke_at, "cause": self.search.cause or None,
                "seconds": self.search.seconds},
        }

    def to_dict(self, per_sample: bool = False) -> dict[str, Any]:
        """JSON-ready form; ``per_sample`` adds the arrays."""
        out = self.summary() | {"tolerances": asdict(self.tolerances)}
        if per_sample:
            for name in ("joints", "position_error", "orientation_error", "margin",
                         "velocity_ratio", "acceleration_ratio", "singularity",
                         "manipulability"):
                values = np.asarray(getattr(self, name), dtype=object)
                values[~np.isfinite(getattr(self, name))] = None  # JSON has no inf
                out[name] = values.tolist()
        return out

    def to_json(self) -> str:
        """``to_dict`` as indented JSON."""
        return json.dumps(self.to_dict(), indent=2)

    def __str__(self) -> str:
        """One table row."""
        return format_table(*summary_table([self]))

    def with_joints(self, demo: Demonstration | PoseTrajectory
                    ) -> Demonstration | PoseTrajectory:
        """``demo`` with this report's tracked joint angles as its joints."""
        return demo.with_(joints=self.joints, robot=self.robot)


def summary_table(reports: list[FeasibilityReport]) -> tuple[list[str], list[list[str]]]:
    """Header and rows of the feasibility table, one row per report."""
    header = ["demo", "feasible", "worst margin", "min sing.", "max err", "first failure",
              "singular from"]
    rows = []
    for r in reports:
        s = r.summary()
        margin = "inf" if math.isinf(s["worst_margin_rad"]) else \
            f"{math.degrees(s['worst_margin_rad']):.1f}° {s['worst_margin_joint']}"
        err = f"{1e3 * s['max_position_error_m']:.2f} mm " \
              f"{math.degrees(s['max_orientation_error_rad']):.2f}°"
        fail = "-" if r.feasible else f"row {r.first_failure}: {r.reason}"
        sing = "-" if r.singular_from is None else f"row {r.singular_from}"
        rows.append([str(r.source or "-"), "yes" if r.feasible else "NO", margin,
                     f"{s['min_singularity']:.3f}", err, fail, sing])
    return header, rows


def _since(flags: NDArray[np.bool_], row: int) -> int:
    """First row of the run of True values in ``flags`` that ends at ``row``."""
    k = row
    while k > 0 and flags[k - 1]:
        k -= 1
    return k


@dataclass(frozen=True)
class Failure:
    """Why and where a tracked path fails.

    Attributes:
        row: Index of the first failing sample of the path.
        kind: ``"limit"``, ``"velocity"``, ``"acceleration"``, ``"singular"``,
            ``"unreachable"`` (no
            configuration within the limits reaches the pose: searched from many seeds),
            ``"collision"`` (inside an obstacle of the scene),
            ``"lag"`` (the tracker fell behind a pose that IK reaches from where it was),
            ``"reconfiguration"`` (another configuration reaches it, the tracker's path does
            not) or ``"outside"`` (the start configuration lies outside the limits).
        reason: A sentence naming the joint, the row and the measure.
        joint: The joint involved, if any.
        measure: The quantity that failed: margin [rad], velocity or acceleration ratio,
            σ_min/σ_max or the tracking error [m].
    """

    row: int
    kind: str
    reason: str
    joint: str | None = None
    measure: float = math.nan

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready facts (the measure is None where there is none)."""
        return {"kind": self.kind, "joint": self.joint, "row": self.row,
                "measure": None if math.isnan(self.measure) else self.measure}


def track(ik: DifferentialIK, start: F64, position: F64, orientation: F64, time: F64,
          stop_at: Tolerances | None = None, velocity: F64 | None = None) -> Tracking:
    """Track poses (base frame) of ``ik.frame`` from joint angles ``start``.

    Args:
        ik: The IK stage; it is reset to ``start``.
        start: Joint angles [rad] (nv,) at sample 0.
        position: Target positions [m] (n, 3).
        orientation: Target quaternions (x, y, z, w) (n, 4).
        time: Sample times [s] (n,).
        stop_at: When given, stop at the first sample that fails these tolerances.
        velocity: Joint velocities [rad/s] (nv,) at sample 0 when the path continues a
            motion (else unknown: the first step's change of velocity is free).

    With the exact solver on a chain of one-DoF joints (``ik.compiled``) the whole run is one
    compiled loop (:func:`ifrecon.ik.path_tracking.track_path`); otherwise one Python call
    of :meth:`DifferentialIK.step` a sample.
    """
    robot = ik.robot
    if ik.chain is not None:
        base = robot.to_world(pin.SE3.Identity())
        stop = None if stop_at is None else (
            stop_at.position, stop_at.orientation,
            stop_at.singular if stop_at.fail_on_singular else -math.inf)
        return track_path(ik, ik.chain, start, position, orientation, time, base.rotation,
                          base.translation, stop, velocity)
    n, nv = len(position), robot.nv
    joints = np.zeros((n, nv))
    pos_err, rot_err = np.zeros(n), np.zeros(n)
    ratio, manip = np.zeros(n), np.zeros(n)
    failed: list[int] = []
    base = robot.to_world(pin.SE3.Identity())
    targets = np.concatenate((position, orientation), axis=1)
    ik.reset(start, velocity)
    joints[0] = start
    e0 = ik.error(base * pin.XYZQUATToSE3(targets[0]))
    pos_err[0] = float(np.linalg.norm(e0[:3])) * ik.settings.length_scale
    rot_err[0] = float(np.linalg.norm(e0[3:]))
    sv = ik.singular_values
    ratio[0], manip[0] = float(sv[-1] / sv[0]), float(np.prod(sv))
    dts = np.diff(time)
    st = ik.state
    done = n
    for k in range(1, n):
        ik.step(base * pin.XYZQUATToSE3(targets[k]), float(dts[k - 1]))
        joints[k] = ik.angles
        pos_err[k], rot_err[k] = st.position_error, st.orientation_error
        ratio[k], manip[k] = st.ratio, st.manipulability
        if not st.solved:
            failed.append(k)
        if stop_at is not None and (st.position_error > stop_at.position
                                    or st.orientation_error > stop_at.orientation
                                    or (stop_at.fail_on_singular
                                        and st.ratio < stop_at.singular)):
            done = k + 1
            break
    cut = slice(0, done)
    return Tracking(joints[cut], pos_err[cut], rot_err[cut], ratio[cut], manip[cut],
                    np.asarray(time[cut]), np.asarray(robot.velocity, dtype=float), failed,
                    done == n)


def judge(tr: Tracking, robot: Robot, tol: Tolerances, ik_margin: float,
          poses: tuple[F64, F64] | None = None, frame: str | None = None,
          settings: IKSettings | None = None, *, time: F64 | None = None,
          moved: Motion | None = None) -> Failure | None:
    """The first failing sample of a tracking run and why, or None if it executes.

    ``poses`` (positions [m] (n, 3), quaternions (n, 4), the tracked targets) let a failure
    that no limit explains be told apart: out of reach (no configuration within the limits
    reaches that pose, :func:`ifrecon.feasibility.reach.reach`) or lost by the tracker
    (``needs reconfiguration``). Without them it is reported as unreachable by tracking.
    ``time`` [s] (at least the tracked rows) gives the accelerations; ``moved`` is their
    :func:`~ifrecon.feasibility.motion.motion` when already computed.
    """
    n = len(tr.joints)
    bad_track = (tr.position_error > tol.position) | (tr.orientation_error > tol.orientation)
    bad_sing = (tr.ratio < tol.singular) if tol.fail_on_singular else np.zeros_like(bad_track)
    rows = np.flatnonzero(bad_track | bad_sing)
    if time is not None:  # TODO(issue 15): the lift's calls pass their times
        moved = moved or motion(tr.joints, time[:n], robot.acceleration, robot.velocity)
        over = _over_limits(tr, moved, robot, time[:n],
                            upto=int(rows[0]) + 1 if len(rows) else n)
        if over is not None and (not len(rows) or over.row <= rows[0]):
            return over
    if not len(rows):
        return None
    first = int(rows[0])
    if not bad_track[first]:
        return Failure(first, "singular", f"singular: σ_min/σ_max {tr.ratio[first]:.3f} < "
                       f"{tol.singular} from row {first}", None, float(tr.ratio[first]))
    return _diagnose(first, robot, tr, tol, ik_margin, poses=poses, frame=frame,
                     settings=settings, time=time)


def _over_limits(tr: Tracking, moved: Motion, robot: Robot, time: F64, upto: int
                 ) -> Failure | None:
    """The first of rows [0, upto) where a joint exceeds its speed or acceleration limit."""
    fast = np.flatnonzero(moved.speed_ratio[:upto] > 1.0 + SLACK)
    jerky = np.flatnonzero(moved.acceleration_ratio[:upto] > 1.0 + SLACK)
    if len(fast) and (not len(jerky) or fast[0] <= jerky[0]):
        row = int(fast[0])
        speeds = tr.speeds(row, row + 1)[0]
        k = int(np.argmax(speeds))
        name = robot.joint_names[k]
        ratio = float(speeds[k])
        return Failure(row, "velocity", f"velocity: {name} needs "
                       f"{ratio * robot.velocity[k]:.3g} rad/s, {ratio:.2f}× its limit "
                       f"{robot.velocity[k]:.3g} rad/s, at row {row}", name, ratio)
    if len(jerky):
        row = int(jerky[0])
        acc = np.abs(acceleration_at(tr.joints, time, row)) / robot.acceleration
        k = int(np.argmax(acc))
        name = robot.joint_names[k]
        ratio = float(acc[k])
        return Failure(row, "acceleration", f"acceleration: {name} needs "
                       f"{ratio * robot.acceleration[k]:.3g} rad/s², {ratio:.2f}× its limit "
                       f"{robot.acceleration[k]:.3g} rad/s², at row {row}", name, ratio)
    return None


def _diagnose(row: int, robot: Robot, tr: Tracking, tol: Tolerances, ik_margin: float,
              window: int = 25, poses: tuple[F64, F64] | None = None,
              frame: str | None = None, settings: IKSettings | None = None, *,
              time: F64 | None = None) -> Failure:
    """Why tracking failed at ``row``.

    With ``poses``, the pose is first searched for (:func:`~ifrecon.feasibility.reach.reach`):
    one that no configuration within the limits reaches is a ``joint limit`` when IK with the
    limits lifted reaches it (naming the joint that solution puts furthest beyond its
    limit), else out of reach — whatever the tracker's joints did. A reachable pose makes a
    joint the tracker held at its limit a tracker's fact, not the arm's: the verdict is then
    ``needs reconfiguration`` (or tracking lag, when IK from where the tracker was reaches
    it). Else a joint at its velocity limit, or at its acceleration limit (from ``time``
    [s]). Without ``poses``, a joint held at its limit is reported as such. Causes up to
    ``window`` rows earlier count, since the error grows for a few samples after a joint
    stops.
    """
    angles, vel = tr.joints[:row + 1], tr.speeds(0, row + 1)  # nothing later counts
    slack = ik_margin + tol.at_limit
    with np.errstate(invalid="ignore"):
        at_lower = angles - robot.lower <= slack
        at_upper = robot.upper - angles <= slack
    saturated = vel >= tol.velocity_ratio
    rows = range(row, max(-1, row - window), -1)
    held = None  # (joint index, "lower limit"/"upper limit", since row, margin) the tracker hit
    for flags, what in ((at_lower, "lower limit"), (at_upper, "upper limit")):
        for r in rows:
            hit = np.flatnonzero(flags[r])
            if len(hit) and held is None:
                k = int(hit[0])
                held = (k, what, _since(flags[:, k], r), float(robot.margins(angles[r])[k]))
    found = None
    if poses is not None:  # is the pose reachable at all? (the evidence for what follows)
        found = reach(robot, poses[0][row], poses[1][row], frame=frame,
                      position_tolerance=tol.position, orientation_tolerance=tol.orientation,
                      start=tr.joints[row], settings=settings)
    error = float(tr.position_error[row])
    if found is not None and not found.reachable:
        assert poses is not None
        free = reach(robot, poses[0][row], poses[1][row], frame=frame,
                     position_tolerance=tol.position, orientation_tolerance=tol.orientation,
                     start=tr.joints[row], settings=settings, within_limits=False)
        if free.reachable:
            margins = robot.margins(free.angles)
            k = int(np.argmin(margins))
            name = robot.joint_names[k]
            a = free.angles[k]
            side = robot.lower[k] if abs(a - robot.lower[k]) < abs(a - robot.upper[k]) \
                else robot.upper[k]
            where = "beyond" if margins[k] < 0 else \
                f"within the IK's {math.degrees(ik_margin):g}° margin of"
            return Failure(row, "joint limit", f"joint limit: at row {row} no configuration "
                           f"within the limits reaches the pose ({found.evidence()}); with "
                           f"the limits lifted IK reaches it with {name} at "
                           f"{math.degrees(a):.1f}°, {where} its limit "
                           f"{math.degrees(side):.1f}°", name, float(margins[k]))
        return Failure(row, "unreachable", f"unreachable: out of reach at row {row}; "
                       f"{found.evidence()}, and {free.seeds} with the limits lifted no "
                       f"closer than {1e3 * free.position_error:.1f} mm", None,
                       found.position_error)
    if held is not None:
        k, what, since, margin = held
        name = robot.joint_names[k]
        if found is None:
            return Failure(row, "limit", f"{name} at its {what} from row {since}", name,
                           margin)
        how = ("IK from the configuration the tracker had" if found.from_start else
               f"IK from seed {found.seeds} of up to {SEEDS}")
        return Failure(row, "reconfiguration", f"needs reconfiguration: the tracker held "
                       f"{name} at its {what} from row {since} and lost the pose at row "
                       f"{row}, but {how} reaches it within the limits", name, margin)
    for r in rows:
        hit = np.flatnonzero(saturated[r])
        if len(hit):
            k = int(hit[0])
            name = robot.joint_names[k]
            return Failure(row, "velocity", f"velocity: {name} at its limit "
                           f"{robot.velocity[k]:.3g} rad/s from row {_since(saturated[:, k], r)}",
                           name, float(vel[r, k]))
    limited = np.isfinite(robot.acceleration)
    if limited.any() and time is not None:
        for r in rows:
            acc = np.abs(acceleration_at(tr.joints, time, r)) / robot.acceleration
            hit = np.flatnonzero(limited & (acc >= tol.velocity_ratio))
            if len(hit):
                k = int(hit[np.argmax(acc[hit])])
                name = robot.joint_names[k]
                return Failure(row, "acceleration", f"acceleration: {name} at its limit "
                               f"{robot.acceleration[k]:.3g} rad/s² at row {r}, "
                               f"{1e3 * error:.2f} mm behind the pose at row {row}", name,
                               float(acc[k]))
    if found is None:
        return Failure(row, "unreachable", "unreachable by tracking (not searched further)",
                       None, error)
    if found.from_start:  # it fell behind a pose it can reach from where it was
        return Failure(row, "lag", f"tracking lag: {1e3 * error:.2f} mm behind the pose at "
                       f"row {row} (σ_min/σ_max {tr.ratio[row]:.3f}), and {found.evidence()}: "
                       "reachable, but not followed at this timing", None, error)
    # the tracker lost its way: no proof the arm cannot
    return Failure(row, "reconfiguration", f"needs reconfiguration: the tracker lost the pose "
                   f"at row {row} from the start configuration, but {found.evidence()}", None,
                   error)


def recorded(demo: Demonstration | PoseTrajectory, robot: Robot, frame: str | None, tol: Tolerances
             ) -> Tracking | None:
    """The demonstration's own recorded joints as a tracking record, if they match its poses.

    A demonstration that recorded joint angles ran on the arm: its joints are judged as they
    are (limits, speeds, singularity) instead of re-solved. They must reproduce the recorded
    poses (forward kinematics within the tolerances) at every row; otherwise None, and the
    poses are tracked from the first recorded configuration instead.
    """
    if demo.joints is None or demo.joints.shape[1] != robot.nv:
        return None
    tr = measured(np.asarray(demo.joints, dtype=float), demo, robot, frame)
    if (tr.position_error > tol.position).any() or (tr.orientation_error > tol.orientation).any():
        return None
    return tr


def measured(joints: F64, demo: Demonstration | PoseTrajectory, robot: Robot,
             frame: str | None) -> Tracking:
    """A tracking record of joint angles ``joints`` [rad] (N, nv) against ``demo``'s poses.

    Their errors, singularity measures and speeds, as if a tracker had produced them.
    """
    n = len(demo)
    base = robot.to_world(pin.SE3.Identity())
    ik = DifferentialIK(robot, frame, solver="active-set")
    if ik.chain is not None:  # every row in one compiled loop
        pos_err, rot_err, ratio, manip = measure_path(
            ik, ik.chain, joints, demo.position, demo.orientation, base.rotation,
            base.translation)
    else:
        pos_err, rot_err, ratio, manip = _measured_by_pinocchio(joints, demo, robot, ik.fid,
                                                                base)
    return Tracking(joints, pos_err, rot_err, ratio, manip, np.asarray(demo.time[:n]),
                    np.asarray(robot.velocity, dtype=float), [])


def _measured_by_pinocchio(joints: F64, demo: Demonstration | PoseTrajectory, robot: Robot,
                           fid: int, base: Any) -> tuple[F64, F64, F64, F64]:
    """:func:`measure_path` through Pinocchio, one Python step a row, for any other model."""
    model, data = robot.model, robot.model.createData()
    n = len(demo)
    pos_err, rot_err = np.zeros(n), np.zeros(n)
    ratio, manip = np.zeros(n), np.zeros(n)
    scale = np.array([1 / IKSettings().length_scale] * 3 + [1.0] * 3)[:, None]
    q = np.zeros(robot.nq)
    for k in range(n):
        robot.q_into(joints[k], q)
        J = pin.computeFrameJacobian(model, data, q, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        pin.updateFramePlacement(model, data, fid)
        target = base * pin.XYZQUATToSE3(np.r_[demo.position[k], demo.orientation[k]])
        pose = data.oMf[fid]
        pos_err[k] = float(np.linalg.norm(target.translation - pose.translation))
        rot_err[k] = float(np.linalg.norm(pin.log3(target.rotation @ pose.rotation.T)))
        s = np.linalg.svd(J * scale, compute_uv=False)
        ratio[k], manip[k] = float(s[-1] / s[0]), float(np.prod(s))
    return pos_err, rot_err, ratio, manip


def judge_recorded(tr: Tracking, robot: Robot, tol: Tolerances, moved: Motion, time: F64
                   ) -> Failure | None:
    """First row where recorded joints leave their limits or exceed a speed or acceleration.

    ``moved`` holds their accelerations, from ``time`` [s].
    """
    out = np.zeros(len(tr.joints), dtype=bool)  # joint by joint: no (N, nv) float copies
    for j in np.flatnonzero(~robot.continuous):
        col = tr.joints[:, j]
        out |= (col < robot.lower[j]) | (col > robot.upper[j])
    outside = np.flatnonzero(out)
    sing = np.flatnonzero(tr.ratio < tol.singular) if tol.fail_on_singular else np.array([], int)
    over = _over_limits(tr, moved, robot, time, len(tr.joints))
    rows = [(int(r[0]), kind) for r, kind in ((outside, "outside"), (sing, "singular"))
            if len(r)]
    if over is not None and (not rows or over.row < min(rows)[0]):
        return over
    if not rows:
        return None
    row, kind = min(rows)
    if kind == "outside":
        margins = robot.margins(tr.joints[row])
        k = int(np.argmin(margins))
        name = robot.joint_names[k]
        return Failure(row, "limit", f"{name} outside its limits at row {row}", name,
                       float(margins[k]))
    return Failure(row, "singular", f"singular: σ_min/σ_max {tr.ratio[row]:.3f} < "
                   f"{tol.singular} from row {row}", None, float(tr.ratio[row]))


def initial_angles(ik: DifferentialIK, demo: Demonstration | PoseTrajectory, robot: Robot
                   ) -> F64 | None:
    """Start configuration: the demo's first recorded joints, else IK from home (or None)."""
    if demo.joints is not None:
        if demo.joints.shape[1] != robot.nv:
            raise BadDemonstration("joints", None, f"{demo.joints.shape[1]} joint columns",
                                   f"{robot.nv} for robot {robot.name}", demo.source)
        return np.array(demo.joints[0], dtype=float)
    ik.reset(robot.home)
    target = robot.to_world(pin.XYZQUATToSE3(np.r_[demo.position[0], demo.orientation[0]]))
    if ik.solve(target, max_steps=2000):
        return ik.angles.copy()
    return None


def check_feasibility(
    demo: Demonstration | PoseTrajectory,
    robot: str | Robot,
    q0: F64 | None = None,
    frame: str | None = None,
    *,
    solver: str = "active-set",
    tolerances: Tolerances | None = None,
    settings: IKSettings | None = None,
    scene: str | Scene | ClearanceModel | None = None,
    search_paths: bool = True,
    self_collision: bool | SelfCollisionModel = True,
    table: float | None = 0.0,
) -> FeasibilityReport:
    """Track ``demo``'s poses on ``robot`` and judge whether the arm can execute them.

    Args:
        demo: The demonstration, or any :class:`~ifrecon.core.trajectory.PoseTrajectory` (time and
            poses are all a check needs); its poses are of ``frame``, in the robot's base
            frame.
        robot: A :class:`Robot` or a name / TOML path for :func:`load_robot`.
        q0: Start joint angles [rad] (nv,); default the demo's first recorded joints, else
            an IK solution for the first pose found from the home configuration. When the
            demo records joints that reproduce its poses and no q0 is given, those joints are
            judged as recorded (the demonstration ran on the arm) instead of re-tracked.
        frame: Frame the poses are of (default: the robot's tool frame).
        solver: QP backend (see :data:`ifrecon.ik.solvers.SOLVERS`); the default exact
            ``"active-set"`` tracks the whole demonstration in one compiled loop.
        tolerances: What counts as executing (defaults: 1 mm, 1°, singularity 0.025).
        settings: IK weights, margins and thresholds.
        scene: Obstacles (a scene file, a :class:`~ifrecon.robot.scene.Scene`, or a
            :class:`~ifrecon.robot.scene.ClearanceModel` already built): the joint path's
            clearance to them is measured at every row, and a row where the tool or a moving
            link is inside an obstacle (clearance < 0) is a ``collision``, at row 0 when the
            arm starts inside one.
        search_paths: When the tracker fails on lag, a lost pose, speed or acceleration,
            search harder for a joint path (:func:`~ifrecon.feasibility.path_search.search_path`)
            before calling the demonstration infeasible; its path, when found, is the report's.
        self_collision: Check contact between the arm's links, the tool and the base, and
            with the table plane (:class:`~ifrecon.robot.self_collision.SelfCollisionModel`:
            the pairs a MoveIt SRDF of the arm does not disable, every row proven free or the
            first contact named); a model already built may be given. False: off.
        table: Height [m] of the table plane in the base frame (default 0: the plane the
            base stands on), or None for no table.

    Returns:
        The report, with the tracked joint trajectory and the verdict.
    """
    robot = load_robot(robot)
    if self_collision is not False:
        # built before the tracking's arrays exist, the meshes it reads and frees take no
        # room above a long check's peak (an hour of CSV: 237-251 MB before, 229-232 after)
        self_collision = self_model(robot, self_collision, table)
    tol = tolerances or Tolerances()
    ik = DifferentialIK(robot, frame, settings, solver)
    failure: Failure | None = None
    start = np.asarray(q0, dtype=float) if q0 is not None else initial_angles(ik, demo, robot)
    if start is None:
        failure = Failure(0, "unreachable",
                          "unreachable: no IK solution for the first pose from home")
        start = ik.angles.copy()
    margins0 = robot.margins(start)
    if failure is None and (margins0 < 0).any():
        k = int(np.flatnonzero(margins0 < 0)[0])
        failure = Failure(0, "outside", f"{robot.joint_names[k]} outside its limits at row 0",
                          robot.joint_names[k], float(margins0[k]))
    own = recorded(demo, robot, frame, tol) if q0 is None else None
    tr = own if own is not None else track(ik, start, demo.position, demo.orientation,
                                           demo.time)
    moved = motion(tr.joints, demo.time[:len(tr.joints)], robot.acceleration, robot.velocity)
    if own is not None:
        failure = judge_recorded(tr, robot, tol, moved, demo.time)
    elif failure is None:
        failure = judge(tr, robot, tol, ik.settings.limit_margin,
                        poses=(demo.position, demo.orientation), frame=frame, settings=settings,
                        time=demo.time, moved=moved)
    search = None
    fixed = q0 is not None or demo.joints is not None
    avoid = self_collision if isinstance(self_collision, SelfCollisionModel) else None
    if failure is not None and failure.kind in SEARCHED and own is None and search_paths:
        search = search_path(robot, demo.position, demo.orientation, demo.time, start,
                             fixed, tr, failure.row, frame=ik.frame, tolerances=tol,
                             settings=ik.settings, acceleration=robot.acceleration,
                             avoid=avoid)
        if search.found and search.joints is not None:  # verified by the search; judged
            tr = measured(search.joints, demo, robot, frame)
            moved = motion(tr.joints, demo.time, robot.acceleration, robot.velocity)
            failure = judge_recorded(tr, robot, tol, moved, demo.time)
        else:
            failure = replace(failure, reason=f"{failure.reason}; a path search "
                              f"({', '.join(t.method for t in search.tries)}) broke off at "
                              f"row {search.broke_at}: {search.cause}")
    if avoid is not None:
        touch = first_contact(avoid, tr.joints,
                              len(tr.joints) if failure is None else failure.row + 1)
        if touch is not None and (failure is None or touch.row < failure.row):
            failure = _contact_failure(touch)
            at_start = (touch.row == 0 and touch.fraction == 0 and fixed) or len(demo.time) < 2
            if own is None and search_paths and not at_start:
                # one tracked path in contact is no proof: search for one free of it, and
                # say "collision" only when no configuration on the pose is free of it
                found, failure = _free_path(avoid, demo, robot, start, fixed, tr, touch,
                                            failure, ik, tol)
                search = found or search
                if found is not None and found.found and found.joints is not None:
                    tr = measured(found.joints, demo, robot, frame)
                    moved = motion(tr.joints, demo.time, robot.acceleration, robot.velocity)
                    failure = judge_recorded(tr, robot, tol, moved, demo.time)
    clearance = None
    if scene is not None:
        model = scene if isinstance(scene, ClearanceModel) else \
            ClearanceModel(robot, load_scene(scene), frame)
        upto = len(tr.joints) if failure is None else failure.row + 1
        clearance, pairs = model.along(tr.joints[:upto])
        inside = np.flatnonzero(clearance < 0)
        if len(inside):  # earlier than any other failure, by construction of `upto`
            r = int(inside[0])
            part, obstacle = pairs[r]
            failure = Failure(r, "collision", f"collision: {part} inside {obstacle!r} at row "
                              f"{r} (clearance {1e3 * clearance[r]:.1f} mm)", part,
                              float(clearance[r]))
    slowdown = None
    if failure is not None and failure.kind in TIMING and own is None:
        slowdown = slowest_needed(ik, start, demo, tol, search=search_paths, fixed_start=fixed,
                                  avoid=avoid)
        if slowdown is not None:
            failure = replace(failure, reason=f"{failure.reason}; too fast: the same path "
                              f"executes slowed down {slowdown:g}× ({slowdown:g}× the duration)")
        elif search_paths:
            # searched and slowed down up to the largest factor, still no path: each pose is
            # reachable, a continuous path through them was not found at any timing tried
            # ("too fast" would claim one exists)
            failure = replace(failure, kind="reconfiguration", reason=f"needs "
                              f"reconfiguration: {failure.reason}; no slower timing (up to "
                              f"{SLOWDOWNS[-1]:g}×) executes either")
    flagged = np.flatnonzero(tr.ratio < tol.singular)
    return FeasibilityReport(
        robot=robot.name, frame=ik.frame, source=demo.source, feasible=failure is None,
        first_failure=None if failure is None else failure.row,
        reason="" if failure is None else failure.reason, joint_names=robot.joint_names,
        joints=tr.joints, position_error=tr.position_error,
        orientation_error=tr.orientation_error,
        speed_ratio=moved.speed_ratio, acceleration_ratio=moved.acceleration_ratio,
        singularity=tr.ratio,
        manipulability=tr.manipulability, tolerances=tol, solver=solver,
        failed_steps=tuple(tr.failed_steps),
        singular_from=int(flagged[0]) if len(flagged) else None,
        lower=np.array(robot.lower), upper=np.array(robot.upper),
        time=np.asarray(demo.time[:len(tr.joints)]), velocity=np.array(robot.velocity),
        slowdown=slowdown,
        clearance=clearance, failure=failure, search=search,
    )


_SELF_MODELS: dict[tuple[int, float | None], SelfCollisionModel] = {}


def self_model(robot: Robot, model: bool | SelfCollisionModel, table: float | None
               ) -> SelfCollisionModel:
    """The self-collision model to check with: ``model`` itself, or the robot's own.

    For ``model`` True, the robot's model for a table at ``table`` [m] (None: no table),
    built once per robot and table height (0.3 s).
    """
    if isinstance(model, SelfCollisionModel):
        return model
    key = (id(robot), table)
    cached = _SELF_MODELS.get(key)
    if cached is None or cached.robot is not robot:
        cached = _SELF_MODELS[key] = SelfCollisionModel(robot, table=table)
    return cached


def self_contact(robot: Robot, model: bool | SelfCollisionModel, table: float | None,
                  joints: F64, upto: int) -> Failure | None:
    """The first self or table contact of ``joints`` [rad] in rows [0, upto), as a failure.

    ``model`` is a :class:`SelfCollisionModel`, or True for the robot's own
    (:func:`self_model`).
    """
    found = self_model(robot, model, table).along(joints[:upto]).contact
    if found is None:
        return None
    return Failure(found.row, "collision", f"collision: {found}", found.body1, found.gap)


def first_contact(model: SelfCollisionModel, joints: F64, upto: int) -> Contact | None:
    """The first self or table contact of ``joints`` [rad] in rows [0, upto), or None."""
    return model.along(joints[:upto]).contact


def _contact_failure(touch: Contact) -> Failure:
    return Failure(touch.row, "collision", f"collision: {touch}", touch.body1, touch.gap)


def _free_path(model: SelfCollisionModel, demo: Demonstration | PoseTrajectory, robot: Robot,
               start: F64, fixed: bool, tr: Tracking, touch: Contact, failure: Failure,
               ik: DifferentialIK, tol: Tolerances) -> tuple[PathSearch | None, Failure]:
    """A path free of contact where the tracked one touches, or the verdict with evidence.

    First pointwise IK from many seeds on the pose where the contact is: when no
    configuration that reaches it is free of contact, the failure is ``collision``, with the
    count of solutions found, all touching, and no search is needed. Else the path search
    avoids contact from the row of ``touch`` on. Found, the failure is returned unchanged
    (the caller judges the path). Not found, the question is asked again where the search's
    best path broke off on a contact: ``reconfiguration`` when a configuration free of
    contact reaches that pose (the poses can be held apart from the table and the arm, the
    paths found cannot), else ``collision`` there.
    """
    row = min(touch.row + (1 if touch.fraction > 0 else 0), len(demo.time) - 1)
    free = _free_on_pose(model, demo, robot, row, tr.joints[min(row, len(tr.joints) - 1)],
                         ik, tol)
    if not free.reachable:
        return None, _touching(row, free, touch, "no path search is needed")
    found = search_path(robot, demo.position, demo.orientation, demo.time, start, fixed, tr,
                        touch.row, frame=ik.frame, tolerances=tol, settings=ik.settings,
                        acceleration=robot.acceleration, avoid=model)
    if found.found:
        return found, failure
    tries = ", ".join(dict.fromkeys(t.method for t in found.tries)) or "none"
    broke = f"a path search ({tries}) broke off at row {found.broke_at}: {found.cause}"
    if found.broke_at is not None and found.broke_at > row and found.cause.startswith(
            "collision"):
        # the search got past the tracked path's contact and met another: that one is the
        # question (the configuration the tracker had there is no better seed than any)
        row = min(found.broke_at, len(demo.time) - 1)
        free = _free_on_pose(model, demo, robot, row, None, ik, tol)
        if not free.reachable:
            return found, _touching(row, free, touch, broke)
    return found, Failure(
        row, "reconfiguration", f"needs reconfiguration: on the tracked path {touch}; IK from "
        f"seed {free.seeds} of up to {SEEDS} reaches the pose at row {row} free of contact, "
        f"but {broke}", touch.body1, touch.gap)


def _free_on_pose(model: SelfCollisionModel, demo: Demonstration | PoseTrajectory,
                  robot: Robot, row: int, start: F64 | None, ik: DifferentialIK,
                  tol: Tolerances) -> Reach:
    """Pointwise IK for the pose at ``row`` counting only configurations free of contact."""
    return reach(robot, demo.position[row], demo.orientation[row], frame=ik.frame,
                 position_tolerance=tol.position, orientation_tolerance=tol.orientation,
                 start=start, settings=ik.settings,
                 accept=lambda a: model.at(a).gap > model.resolution)


def _touching(row: int, free: Reach, touch: Contact, then: str) -> Failure:
    """The ``collision`` failure at ``row``, where every configuration found touches."""
    return Failure(row, "collision", f"collision at row {row}: every configuration found on "
                   f"its pose touches the arm or the table (IK from {free.seeds} seeds within "
                   f"the limits reached it {free.refused} times, each in contact); on the "
                   f"tracked path {touch}; {then}", touch.body1, touch.gap)


VERDICTS = {"unreachable": "out of reach", "outside": "joint limit", "limit": "joint limit",
            "joint limit": "joint limit",
            "velocity": "too fast", "acceleration": "too fast", "lag": "tracking lag",
            "reconfiguration": "needs reconfiguration", "collision": "collision",
            "singular": "singular"}
"""The verdict class of each failure kind (issue 15's classes).

A failure on speed, acceleration or lag that a slower timing cures is ``too fast``; one that
neither the search nor slower timings cure is ``needs reconfiguration``, so ``tracking lag``
(and ``too fast`` without a slow-down factor) is left only by checks that do not search.
``joint limit`` is a pose that no configuration within the limits reaches but one beyond
them does (kind ``"joint limit"``), recorded joints outside
their limits (``"outside"``), or, in checks that do not search (no poses given to
:func:`judge`), a joint the tracker held at its limit (``"limit"``).
"""

TIMING = ("velocity", "acceleration", "lag")
"""Failures a slower timing of the same path may cure."""
SEARCHED = ("lag", "reconfiguration", "velocity", "acceleration")
"""Failures the path search looks past: a tracker's facts until a search fails too."""
SLOWDOWNS = (1.25, 1.5, 2.0, 3.0, 4.0)
"""Uniform slow-down factors :func:`slowest_needed` tries, in order."""


def slowest_needed(ik: DifferentialIK, start: F64, demo: Demonstration | PoseTrajectory,
                   tol: Tolerances, *, search: bool = True, fixed_start: bool = True,
                   avoid: SelfCollisionModel | None = None) -> float | None:
    """The smallest of :data:`SLOWDOWNS` at which the demo's path, retimed, executes.

    The same poses at times t₀ + s (t − t₀): every speed divided by s. Each try tracks the
    whole demonstration from ``start`` (stopping at its first failure), and when tracking
    fails — or, with ``avoid``, its path touches the arm itself or the table — searches for
    a path as the check does (``fixed_start``). None when none does.
    """
    for s in SLOWDOWNS:
        time = demo.time[0] + s * (demo.time - demo.time[0])
        tr = track(ik, start, demo.position, demo.orientation, time, stop_at=tol)
        failure = judge(tr, ik.robot, tol, ik.settings.limit_margin, time=time)
        if failure is None and not tr.complete:
            continue  # stopped at a row judge does not fail: no search to anchor
        row = None if failure is None else failure.row
        if avoid is not None:
            touch = first_contact(avoid, tr.joints, len(tr.joints) if row is None else row + 1)
            if touch is not None:
                row = touch.row
        if row is None:
            return s
        if search and (failure is None or failure.kind in SEARCHED) and search_path(
                ik.robot, demo.position, demo.orientation, time, start, fixed_start, tr,
                row, frame=ik.frame, tolerances=tol, settings=ik.settings,
                acceleration=ik.robot.acceleration, avoid=avoid).found:
            return s
    return None

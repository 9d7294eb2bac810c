"""Benchmark: ifrecon's QP differential IK against pink and mink, side by side in one run.

Three systems track the same target streams of the tool frame (100 Hz) on the same robot:

* **ifrecon** — :class:`ifrecon.ik.differential_ik.DifferentialIK`;
* **pink** — differential IK on the same Pinocchio model;
* **mink** — the same design on MuJoCo, on a MuJoCo model compiled from the robot's URDF
  (visuals, collisions and meshes stripped: kinematics is all that matters), with a site at
  the tool frame. Before timing, its joint axes, limits and tool-frame forward kinematics
  are checked against Pinocchio's at random configurations.

All three start from the same configuration, take one QP per step and are given the same
limits: joint positions shrunk by the same 1° margin and the robot's joint speeds. ifrecon's
acceleration limits (issue 15), which pink and mink have no counterpart for, are lifted for
the comparison: with them the tool lags by up to 0.7 mm where a path's speed changes faster
than the arm can follow, a limit of the arm and not of the solver. pink and
mink keep their own default limit gains (pink 0.5, mink 0.95: the fraction of the distance
to a position bound a step may cover); ifrecon's bound is the distance itself. pink and
mink weigh position 1.0 and orientation 0.3 (ifrecon's length scale, 0.3 m).

Paths (``--paths``), each one target stream:

* ``pick-place`` — a lifted pick-and-place demonstration placed at the home pose;
* ``joint-limit`` — the tool spins about its own axis from home, 390° at 1.5 rad/s, so the
  last joint runs into its limit and the arm must hold it there while the spin goes on
  (the run checks that ifrecon's joint comes within 1e-3 rad of its margin-shrunk limit);
* ``singular`` — a straight line of the tool, 0.2 m at 0.05 m/s, orientation fixed,
  through the wrist singularity (on the xArm7 joint6 = 0, which aligns joints 5 and 7) and
  with a sideways component, so the wrist must turn while it passes; the run checks that
  σ_min/σ_max of ifrecon's scaled Jacobian dips below 0.03 along it.

The last two are designed on the xArm7; on another robot the notes printed with them say
whether they still reach a limit and a singularity.

For every path × solver × system it prints the median and p99 per-step time (kinematics +
QP + integration; each the lowest over ``--repeat`` runs, the systems interleaved so they
see the same machine load), the median and max position error [mm] and orientation error
[deg] after each step, and checks of the output: the smallest distance of any joint to its
margin-shrunk position limit [deg] and how many configurations leave those limits by more
than 1e-9 rad, and how many steps move a joint by more than v·dt + 1e-9 rad. Then the ratio
of medians ours / pink and ours / mink, per solver, and after each table that of ifrecon's
default solver to the fastest solver of pink and of mink that kept the limits. The goal
(issues 3 and 14): ratio ≤ 0.25 with equal or better tracking (ours' median and max errors
each at most theirs + 1 µm and + 0.001°). A system that violates its limits, or whose QP
solver fails (the run stops there), is reported as such and not ranked. Errors and checks
are those of the worst repeat, should the repeats ever differ (the table says so).

Every pink and mink figure goes through qpsolvers, and so includes its per-call setup:
qpsolvers builds the problem anew each step (for OSQP: sparse CSC matrices from the dense
ones and a new OSQP problem set up and factorised), while ifrecon's ``osqp`` backend sets
OSQP up once and then updates and warm-starts it. pink and mink pass qpsolvers no solver
settings, so their OSQP runs at its defaults (eps_abs = eps_rel = 1e-3, no polishing), and
its answers may leave the bounds by about that much; ifrecon's runs at 1e-7. ifrecon's
``active-set`` solver (its exact compiled solver) has no pink or mink counterpart and is
timed alone.

Run: ``python tools/bench_ik.py [--robot xarm7] [--solvers osqp,daqp,quadprog,proxqp,
active-set] [--paths pick-place,joint-limit,singular] [--repeat 3]`` (needs the ``bench``
extra: ``pip install pin-pink mink``).
"""

from __future__ import annotations

import argparse
import gc
import inspect
import logging
import math
import os
import time
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ifrecon import reconstruct
from ifrecon.ik.differential_ik import DifferentialIK, IKSettings
from ifrecon.robot.model import Robot, load_robot, pin
from ifrecon.sim.synthetic import PICK_AND_PLACE, staircase

F64 = NDArray[np.float64]

MARGIN = IKSettings().limit_margin  # [rad] kept from every position limit, by all three
GOAL = 0.25  # ratio of median step times ours / theirs to meet
POSITION_TOLERANCE = 1e-6  # [m] "equal tracking" allowance on position errors
ORIENTATION_TOLERANCE = math.radians(1e-3)  # [rad] the same on orientation errors
LIMIT_SLACK = 1e-9  # [rad] rounding allowed past a position or velocity bound
SYSTEMS = ("ifrecon", "pink", "mink")


@dataclass(frozen=True)
class TargetPath:
    """One target stream: where the systems start and the poses they track.

    Attributes:
        name: Short name (the ``--paths`` choice).
        description: One line for the report.
        start: Joint angles (nv,) [rad] every system starts from.
        targets: World-frame SE3 poses of the tool; ``targets[0]`` is the start's pose.
        dts: Sample intervals (N,) [s]; step k moves toward ``targets[k + 1]``.
    """

    name: str
    description: str
    start: F64
    targets: list[Any]
    dts: F64


@dataclass(frozen=True)
class Run:
    """What one system did along one path.

    Attributes:
        times: Per-step wall time (N,) [s].
        position_error: Distance [m] from the tool to its target after each step (N,).
        orientation_error: Angle [rad] from the tool's orientation to the target's (N,).
        angles: Joint angles (N + 1, nv) [rad], the start included, continuous joints
            unwrapped.
        ratio: σ_min/σ_max of the scaled Jacobian after each step (N,); ifrecon only.
        failure: Why the run stopped early (its solver found no solution), else None; the
            arrays then hold the steps before.
    """

    times: F64
    position_error: F64
    orientation_error: F64
    angles: F64
    ratio: F64 | None = None
    failure: str | None = None


@dataclass(frozen=True)
class Checks:
    """Limit checks of a run's output.

    Attributes:
        min_margin: Smallest distance [rad] of a limited joint to its margin-shrunk limit
            (negative: outside it).
        position_violations: Configurations with a joint outside its margin-shrunk limits
            by more than :data:`LIMIT_SLACK`.
        velocity_violations: Steps with a joint moving by more than v·dt + LIMIT_SLACK.
    """

    min_margin: float
    position_violations: int
    velocity_violations: int

    @property
    def ok(self) -> bool:
        """The run kept every limit."""
        return self.position_violations == 0 and self.velocity_violations == 0

    def problem(self, failure: str | None) -> str | None:
        """Why a run with these checks and ``failure`` is not ranked, or None."""
        if failure:
            return f"failed: {failure}"
        if not self.ok:
            return "violates limits"
        return None


@dataclass(frozen=True)
class Result:
    """One system × solver × path: timing over the repeats, errors and checks.

    Attributes:
        median: The lowest median per-step time [s] over the repeats.
        p99: The lowest 99th-percentile per-step time [s] over the repeats.
        run: The worst run (see :func:`worst`), whose errors and checks are reported.
        checks: Its limit checks.
        differ: The repeats' joint paths were not all identical (all the solvers here
            are deterministic as configured, so this flags a surprise).
    """

    median: float
    p99: float
    run: Run
    checks: Checks
    differ: bool


# ---------------------------------------------------------------------------- paths
def pick_place_path(robot: Robot) -> TargetPath:
    """A lifted pick-and-place demonstration starting at the home pose."""
    p, q = robot.fk(robot.home)
    demo = reconstruct(staircase(PICK_AND_PLACE, "sip-puff", start_position=p,
                                 start_orientation=q, speed=0.05)).demo
    targets = [robot.to_world(pin.XYZQUATToSE3(np.r_[x, o]))
               for x, o in zip(demo.position, demo.orientation)]
    return TargetPath("pick-place", "lifted pick-and-place demonstration from home",
                      robot.home.copy(), targets, np.diff(demo.time))


def joint_limit_path(robot: Robot, rate: float = 1.5, total: float = math.radians(390.0),
                     dt: float = 0.01) -> TargetPath:
    """The tool spinning about its own z axis from home at ``rate`` [rad/s] by ``total`` [rad].

    On the xArm7 the last joint (±360°) reaches its limit after 359° of spin; the rest of
    the spin must come from the other joints while it is held there.
    """
    T0 = robot.to_world(robot.placement(robot.home))
    n = round(total / rate / dt)
    targets = [T0 * pin.SE3(pin.exp3(np.array([0.0, 0.0, rate * k * dt])), np.zeros(3))
               for k in range(n + 1)]
    return TargetPath("joint-limit", f"tool spins {math.degrees(total):.0f}° about its axis "
                      f"at {rate} rad/s from home", robot.home.copy(), targets, np.full(n, dt))


def wrist_singular_angles(robot: Robot) -> F64:
    """Home with the wrist joint (the second-to-last) where the joints either side align.

    On the xArm7, joint6 = 0 makes the axes of joints 5 and 7 collinear: the wrist loses a
    direction. Found by scanning the joint's range for the smallest angle between the axes.
    """
    j = robot.nv - 2
    lo = max(robot.lower[j] + MARGIN, -math.pi)
    hi = min(robot.upper[j] - MARGIN, math.pi)
    best, angles = math.inf, robot.home.copy()
    for value in np.linspace(lo, hi, 3601):
        a = robot.home.copy()
        a[j] = value
        J = robot.jacobian(a)
        gap = float(np.linalg.norm(np.cross(J[3:, j - 1], J[3:, j + 1])))
        if gap < best:
            best, angles = gap, a
    return angles


def singular_path(robot: Robot, half_length: float = 0.1, speed: float = 0.05,
                  dt: float = 0.01) -> TargetPath:
    """A straight line of the tool, orientation fixed, through the wrist singularity.

    The line passes the singular pose (:func:`wrist_singular_angles`) in the direction
    halfway between the one that moves the wrist joint through that angle with the tool's
    orientation held and the base's y axis: so the wrist must also turn sideways while it
    passes (a line in the arm's plane alone is tracked without ever using the lost
    direction). ``half_length`` [m] either side, at ``speed`` [m/s].
    """
    qs = wrist_singular_angles(robot)
    Ts = robot.placement(qs)
    J = robot.jacobian(qs)
    wrist = np.eye(robot.nv)[robot.nv - 2]
    rate = np.linalg.lstsq(np.vstack([J[3:], wrist]), np.r_[0.0, 0.0, 0.0, 1.0],
                           rcond=None)[0]
    along = J[:3] @ rate
    d = along / np.linalg.norm(along) + np.array([0.0, 1.0, 0.0])
    d /= np.linalg.norm(d)
    n = round(2 * half_length / speed / dt)
    targets = [robot.to_world(pin.SE3(Ts.rotation, Ts.translation + s * d))
               for s in np.linspace(-half_length, half_length, n + 1)]
    ik = DifferentialIK(robot)
    ik.reset(qs)
    if not ik.solve(targets[0]):
        raise RuntimeError(f"{robot.name}: no IK solution found for the start of the "
                           "singular path; shorten half_length")
    name = robot.joint_names[robot.nv - 2]
    return TargetPath("singular", f"line {2 * half_length:.2f} m at {speed} m/s through "
                      f"{name} = {math.degrees(qs[-2]):.0f}° (the wrist singularity)",
                      ik.angles.copy(), targets, np.full(n, dt))


PATHS: dict[str, Callable[[Robot], TargetPath]] = {
    "pick-place": pick_place_path,
    "joint-limit": joint_limit_path,
    "singular": singular_path,
}


# ---------------------------------------------------------------------------- systems
def rotation_error(R: F64, target: Any) -> float:
    """Angle [rad] between rotation ``R`` and the target pose's."""
    return float(np.linalg.norm(pin.log3(target.rotation.T @ R)))


def run_ifrecon(robot: Robot, path: TargetPath, solver: str) -> Run:
    """Run ifrecon's DifferentialIK along ``path`` with QP solver ``solver``."""
    ik = DifferentialIK(robot, solver=solver)
    # pink and mink know no acceleration limits: ifrecon's (20 rad/s² on the xArm7) are
    # lifted here so that all three keep the same limits (module docstring)
    ik.set_acceleration_limits(np.full(robot.nv, np.inf))
    ik.reset(path.start)
    n = len(path.dts)
    times, pe, oe, ratio = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    angles = np.zeros((n + 1, robot.nv))
    angles[0] = ik.angles
    step, clock, state, sv = ik.step, time.perf_counter, ik.state, ik.singular_values
    for k in range(n):
        target, dt = path.targets[k + 1], float(path.dts[k])
        t0 = clock()
        step(target, dt)
        times[k] = clock() - t0
        pe[k], oe[k] = state.position_error, state.orientation_error
        ratio[k] = sv[-1] / sv[0]
        angles[k + 1] = ik.angles
    return Run(times, pe, oe, angles, ratio)


def pink_model(robot: Robot) -> Any:
    """A copy of the robot's Pinocchio model with ifrecon's limits written into it."""
    model = robot.model.copy()
    for k, name in enumerate(robot.joint_names):
        j = model.joints[model.getJointId(name)]
        if j.nq == 1 and not robot.continuous[k]:
            model.lowerPositionLimit[j.idx_q] = robot.lower[k] + MARGIN
            model.upperPositionLimit[j.idx_q] = robot.upper[k] - MARGIN
        model.velocityLimit[j.idx_v] = robot.velocity[k]
    return model


def _stopped(err: Exception, k: int, n: int) -> str:
    """The failure note of a run whose step ``k`` (0-based) of ``n`` raised ``err``."""
    return f"{type(err).__name__} at step {k + 1} of {n}"


def run_pink(robot: Robot, path: TargetPath, solver: str) -> Run:
    """Run pink along ``path`` with qpsolvers backend ``solver``; stops if the QP fails."""
    import pink
    from pink.exceptions import NoSolutionFound
    from pink.limits import ConfigurationLimit, VelocityLimit
    from pink.tasks import FrameTask

    model = pink_model(robot)
    config = pink.Configuration(model, model.createData(), robot.q_of(path.start))
    task = FrameTask(robot.tool_frame, position_cost=1.0, orientation_cost=0.3)
    limits = [ConfigurationLimit(model), VelocityLimit(model)]
    pose = config.data.oMf[model.getFrameId(robot.tool_frame)]

    def step(target: Any, dt: float) -> None:
        task.set_target(target)
        v = pink.solve_ik(config, [task], dt, solver=solver, limits=limits, safety_break=False)
        config.integrate_inplace(v, dt)

    times, pe, oe, angles, failure = timed_loop(
        path, robot.nv, step, lambda: (pose.translation, pose.rotation, robot.angles_of(config.q)),
        NoSolutionFound)
    return Run(times, pe, oe, Robot.unwrap(angles, robot.continuous), failure=failure)


def timed_loop(path: TargetPath, nv: int, step: Any, measure: Any, no_solution: type
               ) -> tuple[F64, F64, F64, F64, str | None]:
    """Time ``step(target, dt)`` along ``path``; after each, ``measure()`` → (p, R, angles).

    Returns the step times [s], position [m] and orientation [rad] errors, the joint angles
    [rad] (start included) and the failure note of a step that raised ``no_solution``.
    """
    n = len(path.dts)
    times, pe, oe = np.zeros(n), np.zeros(n), np.zeros(n)
    angles = np.zeros((n + 1, nv))
    angles[0] = path.start
    clock = time.perf_counter
    failure, k = None, 0
    for k in range(n):
        target, dt = path.targets[k + 1], float(path.dts[k])
        t0 = clock()
        try:
            step(target, dt)
        except no_solution as err:
            failure = _stopped(err, k, n)
            break
        times[k] = clock() - t0
        p, R, a = measure()
        pe[k] = np.linalg.norm(p - target.translation)
        oe[k] = rotation_error(R, target)
        angles[k + 1] = a
    else:
        k = n
    return times[:k], pe[:k], oe[:k], angles[:k + 1], failure


def _urdf_for_mujoco(robot: Robot) -> str:
    """The robot's URDF as MuJoCo should compile it: links and joints, no geometry."""
    root = ET.parse(robot.urdf_path).getroot()
    for child in list(root):
        if child.tag not in ("link", "joint"):  # ros2_control, transmission, gazebo…
            root.remove(child)
    for link in root.iter("link"):
        for tag in ("visual", "collision"):
            for el in link.findall(tag):
                link.remove(el)
    mj = ET.SubElement(root, "mujoco")
    # keep every link a body, so the tool site's parent is the same link as Pinocchio's;
    # bound masses and inertias from below, as some URDFs leave them zero (kinematics only)
    ET.SubElement(mj, "compiler", fusestatic="false", discardvisual="true",
                  boundmass="1e-6", boundinertia="1e-12")
    return ET.tostring(root, encoding="unicode")


def mujoco_model(robot: Robot) -> Any:
    """A MuJoCo model of the robot's chain, ifrecon's limits and a site at the tool frame.

    Joints that ifrecon locks are removed (locked at 0, the neutral angle). The site sits
    at the tool frame's placement in the body of its parent joint; MuJoCo puts a URDF
    joint at its child body's origin, as Pinocchio puts it at its joint frame's.
    """
    import mujoco

    spec = mujoco.MjSpec.from_string(_urdf_for_mujoco(robot))
    controlled = dict(zip(robot.joint_names, range(robot.nv)))
    for joint in list(spec.joints):
        if joint.name not in controlled:
            spec.delete(joint)
            continue
        k = controlled[joint.name]
        if robot.continuous[k]:
            joint.limited = mujoco.mjtLimited.mjLIMITED_FALSE
        else:
            joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
            joint.range = [robot.lower[k], robot.upper[k]]
    frame = robot.model.frames[robot.frame_id()]
    parent_joint = robot.model.names[frame.parentJoint]
    body = spec.joint(parent_joint).parent
    quat = pin.Quaternion(frame.placement.rotation)
    body.add_site(name=robot.tool_frame, pos=frame.placement.translation,
                  quat=[quat.w, quat.x, quat.y, quat.z])
    return spec.compile()


def mujoco_qpos_index(robot: Robot, model: Any) -> NDArray[np.int64]:
    """MuJoCo qpos address of each of the robot's joints, in ifrecon's order."""
    return np.array([model.joint(name).qposadr[0] for name in robot.joint_names])


def check_mujoco_model(robot: Robot, model: Any, samples: int = 20, seed: int = 0) -> str:
    """Compare MuJoCo's kinematics with Pinocchio's; raise on a mismatch, else say how close.

    At ``samples`` random configurations it compares each joint's world axis and anchor
    and the tool frame's pose; it also compares the joint limits.
    """
    import mujoco

    if model.nq != robot.nv:
        raise RuntimeError(f"MuJoCo model of {robot.name} has nq={model.nq}, expected "
                           f"{robot.nv} (one hinge per joint {robot.joint_names})")
    idx = mujoco_qpos_index(robot, model)
    for k, name in enumerate(robot.joint_names):
        jid = model.joint(name).id
        if robot.continuous[k]:
            if model.jnt_limited[jid]:
                raise RuntimeError(f"MuJoCo joint {name} is limited; {robot.name}'s is "
                                   "continuous")
        elif not np.allclose(model.jnt_range[jid], [robot.lower[k], robot.upper[k]],
                             rtol=0, atol=1e-12):
            raise RuntimeError(f"MuJoCo joint {name} range {model.jnt_range[jid]} differs "
                               f"from {robot.name}'s [{robot.lower[k]}, {robot.upper[k]}]")
    data = mujoco.MjData(model)
    pdata = robot.model.createData()
    site = model.site(robot.tool_frame).id
    fid = robot.frame_id()
    rng = np.random.default_rng(seed)
    lo = np.where(robot.continuous, -math.pi, robot.lower)
    hi = np.where(robot.continuous, math.pi, robot.upper)
    dp = dr = da = 0.0
    for _ in range(samples):
        a = rng.uniform(lo, hi)
        q = robot.q_of(a)
        data.qpos[idx] = a
        mujoco.mj_kinematics(model, data)
        pin.framesForwardKinematics(robot.model, pdata, q)
        J = pin.computeJointJacobians(robot.model, pdata, q)
        T = pdata.oMf[fid]
        dp = max(dp, float(np.linalg.norm(data.site_xpos[site] - T.translation)))
        dr = max(dr, float(np.linalg.norm(pin.log3(T.rotation.T
                                                   @ data.site_xmat[site].reshape(3, 3)))))
        for name in robot.joint_names:
            jid = model.joint(name).id
            pj = robot.model.getJointId(name)
            axis = J[3:, robot.model.joints[pj].idx_v]
            da = max(da, float(np.linalg.norm(data.xaxis[jid] - axis)),
                     float(np.linalg.norm(np.cross(data.xanchor[jid]
                                                   - pdata.oMi[pj].translation, axis))))
    if max(dp, dr, da) > 1e-9:
        raise RuntimeError(f"MuJoCo model of {robot.name} disagrees with Pinocchio: tool "
                           f"position by {dp:.3g} m, orientation by {dr:.3g} rad, joint axes "
                           f"by {da:.3g}")
    return (f"mink's MuJoCo model: joint ranges equal; at {samples} random configurations "
            f"joint axes within {da:.1e}, tool frame within {dp:.1e} m and {dr:.1e} rad "
            "of Pinocchio's")


def run_mink(robot: Robot, path: TargetPath, solver: str, model: Any) -> Run:
    """Run mink along ``path`` with qpsolvers backend ``solver`` on MuJoCo ``model``.

    Stops if the QP fails.
    """
    import mink
    from mink.exceptions import NoSolutionFound

    idx = mujoco_qpos_index(robot, model)
    qpos = np.zeros(model.nq)
    qpos[idx] = path.start
    config = mink.Configuration(model, q=qpos)
    task = mink.FrameTask(robot.tool_frame, "site", position_cost=1.0, orientation_cost=0.3)
    limits = [mink.ConfigurationLimit(model, min_distance_from_limits=MARGIN),
              mink.VelocityLimit(model, dict(zip(robot.joint_names, robot.velocity)))]
    site = model.site(robot.tool_frame).id
    data = config.data

    def step(target: Any, dt: float) -> None:
        task.set_target(mink.SE3.from_rotation_and_translation(
            mink.SO3.from_matrix(target.rotation), target.translation))
        v = mink.solve_ik(config, [task], dt, solver, limits=limits)
        config.integrate_inplace(v, dt)

    times, pe, oe, angles, failure = timed_loop(
        path, robot.nv, step,
        lambda: (data.site_xpos[site], data.site_xmat[site].reshape(3, 3), data.qpos[idx]),
        NoSolutionFound)
    return Run(times, pe, oe, angles, failure=failure)


# ---------------------------------------------------------------------------- checks
def check_limits(robot: Robot, path: TargetPath, run: Run) -> Checks:
    """Position and velocity limit checks of a run's joint angles."""
    limited = ~robot.continuous
    a = run.angles[:, limited]
    margin = np.minimum(a - (robot.lower[limited] + MARGIN),
                        (robot.upper[limited] - MARGIN) - a)
    step = np.abs(np.diff(run.angles, axis=0))
    allowed = path.dts[:len(step), None] * robot.velocity[None, :] + LIMIT_SLACK
    return Checks(float(margin.min()) if margin.size else math.inf,
                  int((margin < -LIMIT_SLACK).any(axis=1).sum()),
                  int((step > allowed).any(axis=1).sum()))


def tracks_no_worse(ours: Run, theirs: Run) -> bool:
    """Ours' median and max errors are each at most theirs plus the tolerances."""
    pairs = ((ours.position_error, theirs.position_error, POSITION_TOLERANCE),
             (ours.orientation_error, theirs.orientation_error, ORIENTATION_TOLERANCE))
    return all(stat(a) <= stat(b) + tol for a, b, tol in pairs for stat in (np.median, np.max))


# ---------------------------------------------------------------------------- report
def bench_path(robot: Robot, path: TargetPath, solvers: list[str], repeat: int,
               runners: dict[str, Callable[[Robot, TargetPath, str], Run]],
               shared: set[str]) -> dict[tuple[str, str], Result]:
    """Every system × solver on one path, the systems interleaved within each repeat."""
    results: dict[tuple[str, str], Result] = {}
    for solver in solvers:
        systems = [s for s in runners if s == "ifrecon" or solver in shared]
        medians: dict[str, float] = dict.fromkeys(systems, math.inf)
        p99s = dict(medians)
        runs: dict[str, list[tuple[Run, Checks]]] = {s: [] for s in systems}
        for r in range(repeat):
            # rotate the order, so no system always runs first (or after a given one)
            for system in systems[r % len(systems):] + systems[:r % len(systems)]:
                run = runners[system](robot, path, solver)
                if len(run.times):
                    medians[system] = min(medians[system], float(np.median(run.times)))
                    p99s[system] = min(p99s[system], float(np.percentile(run.times, 99)))
                runs[system].append((run, check_limits(robot, path, run)))
        for system in systems:
            run, checks = worst(runs[system])
            first = runs[system][0][0].angles
            differ = any(not np.array_equal(r.angles, first) for r, _ in runs[system])
            results[system, solver] = Result(medians[system], p99s[system], run, checks,
                                             differ)
    return results


def worst(runs: list[tuple[Run, Checks]]) -> tuple[Run, Checks]:
    """The run to report, so that repeats that differ never hide a problem.

    A failed run first, then the one with the most limit violations, then the one with the
    largest position error.
    """
    return max(runs, key=lambda rc: (rc[0].failure is not None,
                                     rc[1].position_violations + rc[1].velocity_violations,
                                     float(rc[0].position_error.max(initial=0.0))))


def verdict(ours: Result, theirs: Result, system: str) -> tuple[str, bool | None]:
    """The ratio column's text, and whether the goal is met (None: not ranked)."""
    for name, res in ((system, theirs), ("ifrecon", ours)):
        problem = res.checks.problem(res.run.failure)
        if problem:
            return f"not ranked: {name} {problem}", None
    ratio = ours.median / theirs.median
    better = tracks_no_worse(ours.run, theirs.run)
    reasons = ([f"> {GOAL}"] if ratio > GOAL else []) + ([] if better else ["tracks worse"])
    return f"{ratio:6.3f} {', '.join(reasons) or 'meets'}", not reasons


def _stat(stat: Callable[[F64], Any], values: F64) -> str:
    """``stat(values)`` for the table, or "-" when a run stopped before its first step."""
    return f"{float(stat(values)):.3g}" if len(values) else "-"


def print_path(path: TargetPath, solvers: list[str], results: dict[tuple[str, str], Result],
               default_solver: str, notes: list[str]) -> list[tuple[str, str, str, bool | None]]:
    """Print one path's table; return (solver, system, ratio text, met) of each pair."""
    print(f"\npath {path.name}: {path.description}; {len(path.dts)} steps at "
          f"{1 / float(np.median(path.dts)):.0f} Hz")
    for note in notes:
        print(f"  {note}")
    print(f"  {'solver':11s} {'system':8s} {'med µs':>8s} {'p99 µs':>8s} "
          f"{'pos err mm med / max':>21s} {'ori err ° med / max':>21s} {'margin °':>9s} "
          f"{'pos✗':>5s} {'vel✗':>5s}  ours / it (goal ≤ 0.25)")
    pairs = []
    for solver in solvers:
        label = solver + ("*" if solver == default_solver else "")
        for system in SYSTEMS:
            res = results.get((system, solver))
            if res is None:
                continue
            run, c = res.run, res.checks
            if system == "ifrecon":
                problem = c.problem(run.failure)
                ratio = f"not ranked: {problem}" if problem else ""
            else:
                ratio, met = verdict(results["ifrecon", solver], res, system)
                pairs.append((solver, system, ratio, met))
            if res.differ:
                ratio += " (repeats differ: worst shown)"
            pe, oe = 1e3 * run.position_error, np.degrees(run.orientation_error)
            print(f"  {label:11s} {system:8s} {1e6 * res.median:8.1f} {1e6 * res.p99:8.1f} "
                  f"{_stat(np.median, pe):>10s} / {_stat(np.max, pe):>8s} "
                  f"{_stat(np.median, oe):>10s} / {_stat(np.max, oe):>8s} "
                  f"{np.degrees(c.min_margin):9.3g} {c.position_violations:5d} "
                  f"{c.velocity_violations:5d}  {ratio}")
            label = ""
    return pairs


def print_best(results: dict[tuple[str, str], Result], default_solver: str) -> None:
    """Print ifrecon's default solver's time over each other system's fastest that kept limits."""
    ours = results.get(("ifrecon", default_solver))
    if ours is None:
        return
    for system in SYSTEMS[1:]:
        kept = [(res.median, solver) for (s, solver), res in results.items()
                if s == system and res.checks.problem(res.run.failure) is None]
        if kept:
            median, solver = min(kept)
            print(f"  ifrecon {default_solver} / {system}'s fastest limit-keeping solver "
                  f"({solver}): {ours.median / median:.3f}")


def path_notes(robot: Robot, path: TargetPath, ours: Run) -> list[str]:
    """What the path is meant to exercise, verified on ifrecon's run."""
    if path.name == "joint-limit":
        limited = ~robot.continuous
        a = ours.angles[:, limited]
        gap = np.minimum(a - (robot.lower[limited] + MARGIN), (robot.upper[limited] - MARGIN) - a)
        j = int(np.argmin(gap.min(axis=0)))
        name = np.array(robot.joint_names)[limited][j]
        held = int((gap[:, j] < 1e-3).sum())
        ok = "verified" if held else "NOT verified"
        return [f"{ok}: ifrecon holds {name} within 1e-3 rad of its margin-shrunk limit for "
                f"{held} of {len(a)} configurations (closest {gap[:, j].min():.1e} rad)"]
    if path.name == "singular" and ours.ratio is not None:
        low = float(ours.ratio.min())
        ok = "verified" if low < 0.03 else "NOT verified"
        wrist = robot.joint_names[robot.nv - 2]
        w = np.degrees(ours.angles[:, robot.nv - 2])
        return [f"{ok}: σ_min/σ_max of ifrecon's scaled Jacobian dips to {low:.4f} (goal < 0.03) "
                f"as {wrist} goes from {w[0]:.1f}° to {w[-1]:.1f}°"]
    return []


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robot", default="xarm7")
    parser.add_argument("--solvers", default="osqp,daqp,quadprog,proxqp,active-set",
                        help="comma-separated; those qpsolvers has run on all three systems")
    parser.add_argument("--paths", default=",".join(PATHS),
                        help=f"comma-separated, of {', '.join(PATHS)}")
    parser.add_argument("--repeat", type=int, default=3,
                        help="interleaved runs per solver and path; the lowest median and "
                        "p99 are printed")
    args = parser.parse_args()
    unknown = sorted(set(args.paths.split(",")) - set(PATHS))
    if unknown:
        parser.error(f"unknown paths {unknown}; available: {', '.join(PATHS)}")
    if args.repeat < 1:
        parser.error("--repeat must be at least 1")
    import qpsolvers
    from qpsolvers.warnings import SparseConversionWarning

    # pink and mink hand qpsolvers dense matrices; it converts them for OSQP every call
    # and says so each time (the conversion is part of their measured time)
    warnings.filterwarnings("ignore", category=SparseConversionWarning)
    # pink logs a warning for each configuration past its limits; the checks count them
    logging.disable(logging.WARNING)
    started = time.perf_counter()
    load = os.getloadavg()
    robot = load_robot(args.robot)
    solvers = args.solvers.split(",")
    shared = set(qpsolvers.available_solvers)
    default_solver = inspect.signature(DifferentialIK).parameters["solver"].default
    model = mujoco_model(robot)
    model_check = check_mujoco_model(robot, model)
    runners: dict[str, Callable[[Robot, TargetPath, str], Run]] = {
        "ifrecon": run_ifrecon,
        "pink": run_pink,
        "mink": lambda r, p, s: run_mink(r, p, s, model),
    }
    # the imports leave ~400 000 objects that every full garbage collection would walk,
    # some milliseconds each time one falls inside a timed step; none of them is the
    # systems' own, so they are moved out of the collector's sight
    gc.collect()
    gc.freeze()
    print(f"robot {robot.name}, tool frame {robot.tool_frame}; load average "
          f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f} on {os.cpu_count()} cores; "
          f"fastest of {args.repeat} interleaved runs")
    print(model_check)
    print("Every pink and mink time (all their solvers go through qpsolvers) includes "
          "qpsolvers' per-call setup:\nthe problem built anew each step, for OSQP sparse "
          "matrices and a new OSQP set-up at its default\ntolerance 1e-3; ifrecon's osqp "
          "backend sets OSQP up once (tolerance 1e-7) and updates it.\n"
          "Limits, the same for all: positions shrunk by 1°, joint speeds. margin °: "
          "smallest distance to a\nshrunk limit; pos✗ / vel✗: configurations / steps past "
          "a limit by > 1e-9 rad. Errors and checks:\nthe worst repeat. * ifrecon's default "
          f"solver. Goal: ours / it ≤ {GOAL} with equal or better tracking.")
    pairs = []
    for name in args.paths.split(","):
        path = PATHS[name](robot)
        results = bench_path(robot, path, solvers, args.repeat, runners, shared)
        ours = results.get(("ifrecon", default_solver), results["ifrecon", solvers[0]])
        notes = path_notes(robot, path, ours.run)
        for solver, system, ratio, met in print_path(path, solvers, results, default_solver,
                                                     notes):
            pairs.append((name, solver, system, ratio, met))
        print_best(results, default_solver)
    ranked = [p for p in pairs if p[4] is not None]
    met = [p for p in ranked if p[4]]
    print(f"\ngoal ours / it ≤ {GOAL} with equal or better tracking: met by {len(met)} of "
          f"{len(ranked)} ranked pairs ({len(pairs) - len(ranked)} not ranked)")
    for name, solver, system, ratio, ok in pairs:
        if ok is False:
            print(f"  not met: {name:11s} {solver:9s} vs {system}: {ratio.strip()}")
    for name, solver, _, ratio, ok in pairs:
        if ok is None:
            print(f"  {ratio.strip().replace(': ', f' ({name}, {solver}): ', 1)}")
    load = os.getloadavg()
    print(f"done in {time.perf_counter() - started:.0f} s; load average {load[0]:.2f} "
          f"{load[1]:.2f} {load[2]:.2f}")


if __name__ == "__main__":
    main()

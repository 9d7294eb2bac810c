"""Benchmark: ifrecon's QP differential IK against pink, side by side in one run.

Both track the same target stream (a lifted pick-and-place demonstration placed at the
robot's home pose, 100 Hz) on the same robot model with the same joint position and velocity
limits, one QP per step, starting from the same configuration. For each QP solver that both
support, it prints the median per-step time (kinematics + QP + integration; the fastest of
``--repeat`` interleaved runs) and the tracking error after each step, and the ratio ours /
pink; then ifrecon's own exact solver, which pink does not have. The goal of issue 3:
ratio ≤ 0.25 with equal or better tracking.

Run: ``python tools/bench_ik.py [--robot xarm7] [--solvers osqp,daqp,quadprog,proxqp]``
(needs the ``bench`` extra: ``pip install pin-pink``).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from ifrecon import reconstruct
from ifrecon.ik.differential_ik import DifferentialIK
from ifrecon.robot.model import load_robot, pin
from ifrecon.sim.synthetic import PICK_AND_PLACE, staircase


def target_stream(robot):
    """World-frame SE3 targets of the tool: a lifted demo starting at the home pose."""
    p, q = robot.fk(robot.home)
    demo = reconstruct(staircase(PICK_AND_PLACE, "sip-puff", start_position=p,
                                 start_orientation=q, speed=0.05)).demo
    targets = [robot.to_world(pin.XYZQUATToSE3(np.r_[x, o]))
               for x, o in zip(demo.position, demo.orientation)]
    return targets, np.diff(demo.time)


def run_ours(robot, targets, dts, solver):
    ik = DifferentialIK(robot, solver=solver)
    times, errors = [], []
    for k in range(1, len(targets)):
        t0 = time.perf_counter()
        ik.step(targets[k], float(dts[k - 1]))
        times.append(time.perf_counter() - t0)
        errors.append(ik.state.position_error)
    return times, errors


def run_pink(robot, targets, dts, solver):
    import pink
    from pink.limits import ConfigurationLimit, VelocityLimit
    from pink.tasks import FrameTask

    model = robot.model.copy()
    # the same limits as ours: the configuration's, shrunk by the same 1° margin
    margin = np.radians(1.0)
    for k, name in enumerate(robot.joint_names):
        j = model.joints[model.getJointId(name)]
        if j.nq == 1:
            model.lowerPositionLimit[j.idx_q] = robot.lower[k] + margin
            model.upperPositionLimit[j.idx_q] = robot.upper[k] - margin
        model.velocityLimit[j.idx_v] = robot.velocity[k]
    data = model.createData()
    config = pink.Configuration(model, data, robot.q_of(robot.home))
    task = FrameTask(robot.tool_frame, position_cost=1.0, orientation_cost=0.3)
    limits = [ConfigurationLimit(model), VelocityLimit(model)]
    fid = model.getFrameId(robot.tool_frame)
    times, errors = [], []
    for k in range(1, len(targets)):
        t0 = time.perf_counter()
        task.set_target(targets[k])
        v = pink.solve_ik(config, [task], float(dts[k - 1]), solver=solver, limits=limits,
                          safety_break=False)
        config.integrate_inplace(v, float(dts[k - 1]))
        times.append(time.perf_counter() - t0)
        pose = config.data.oMf[fid]
        errors.append(float(np.linalg.norm(pose.translation - targets[k].translation)))
    return times, errors


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--robot", default="xarm7")
    parser.add_argument("--solvers", default="osqp,daqp,quadprog,proxqp")
    parser.add_argument("--repeat", type=int, default=3,
                        help="runs per solver; the fastest run's median is printed")
    args = parser.parse_args()
    robot = load_robot(args.robot)
    targets, dts = target_stream(robot)
    print(f"robot {robot.name}, {len(targets)} targets at 100 Hz, tool frame {robot.tool_frame}")
    print(f"{'solver':10s} {'ours µs':>9s} {'pink µs':>9s} {'ratio':>7s} "
          f"{'ours err µm (med/max)':>22s} {'pink err µm (med/max)':>22s}")
    for solver in args.solvers.split(","):
        a = b = float("inf")
        for _ in range(args.repeat):  # interleaved, so both see the same machine load
            ours_t, ours_e = run_ours(robot, targets, dts, solver)
            pink_t, pink_e = run_pink(robot, targets, dts, solver)
            a = min(a, statistics.median(ours_t) * 1e6)
            b = min(b, statistics.median(pink_t) * 1e6)
        print(f"{solver:10s} {a:9.1f} {b:9.1f} {a / b:7.3f} "
              f"{1e6 * statistics.median(ours_e):11.4f} / {1e6 * max(ours_e):7.4f} "
              f"{1e6 * statistics.median(pink_e):11.4f} / {1e6 * max(pink_e):7.4f}")
    a = float("inf")
    for _ in range(args.repeat):
        ours_t, ours_e = run_ours(robot, targets, dts, "active-set")
        a = min(a, statistics.median(ours_t) * 1e6)
    print(f"{'active-set':10s} {a:9.1f} {'-':>9s} {'-':>7s} "
          f"{1e6 * statistics.median(ours_e):11.4f} / {1e6 * max(ours_e):7.4f}"
          "   (ifrecon's exact solver; pink has none)")


if __name__ == "__main__":
    main()

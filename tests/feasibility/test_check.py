import json
import math

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from ifrecon import Demonstration, save
from ifrecon.cli import main
from ifrecon.feasibility.check import SLOWDOWNS, Tolerances, check_feasibility
from tests.kinematics_helpers import demo_from_joints


def _sweep(robot, joint, start_deg, stop_deg, n=400):
    path = np.tile(robot.home, (n, 1))
    path[:, joint] = np.radians(np.linspace(start_deg, stop_deg, n))
    return path


def test_a_feasible_path_is_feasible_and_returns_its_joints(xarm):
    path = _sweep(xarm, 0, 0, 40)
    report = check_feasibility(demo_from_joints(xarm, path), xarm)
    assert report.feasible and report.first_failure is None and report.reason == ""
    assert report.verdict == "feasible" and report.summary()["failure"] is None
    assert report.position_error.max() < 1e-4
    assert (report.margin >= 0).all()
    # the tracked joints reproduce the poses
    p, _ = xarm.fk(report.joints[-1])
    np.testing.assert_allclose(p, xarm.fk(path[-1])[0], atol=1e-4)


def test_a_path_whose_joint_crosses_its_limit_is_not_called_a_joint_limit_if_others_reach(xarm):
    path = _sweep(xarm, 3, 60, -20)  # joint4's manual limit is -6°
    demo = demo_from_joints(xarm, path)
    # the path search finds the 7-DoF arm another way along the poses: feasible, within limits
    # (without the self-collision and table checks: this sweep folds the tool down toward
    # the base, which they would rightly call a collision; limits are the point here)
    found = check_feasibility(demo, xarm, self_collision=False)
    assert found.feasible and found.search is not None and found.search.found
    assert (found.margin >= 0).all() and found.position_error.max() <= 1e-3
    assert found.summary()["path_search"]["found"] is True
    # the tracker alone (no search) does not, and does not call it a joint limit
    report = check_feasibility(demo, xarm, search_paths=False, self_collision=False)
    assert not report.feasible
    # the tracker holds joint4 at its limit and loses the pose, but the 7-DoF arm reaches it
    # within the limits another way: the tracker's fact, not a joint limit of the arm
    assert report.reason.startswith("needs reconfiguration: the tracker held joint4 at its "
                                    "lower limit from row ")
    assert report.verdict == "needs reconfiguration" and report.failure.joint == "joint4"
    crossing = int(np.flatnonzero(np.degrees(path[:, 3]) < -6.0)[0])
    margin_row = int(np.flatnonzero(np.degrees(path[:, 3]) < -5.0)[0])
    assert margin_row - 2 <= report.first_failure <= crossing + 5
    since = int(report.reason.split("from row ")[1].split(" ")[0])
    assert margin_row - 5 <= since <= report.first_failure
    # never beyond the limit, whatever the demo asks
    assert (report.margin >= 0).all()


def test_the_wrist_singularity_is_flagged(xarm):
    path = _sweep(xarm, 5, 30, -30)  # joint6 through 0: joints 5 and 7 align
    demo = demo_from_joints(xarm, path)
    report = check_feasibility(demo, xarm)
    zero = int(np.argmin(np.abs(path[:, 5])))
    # flagged: the redundant arm need not follow the demo's joint path exactly, so it meets
    # the singular region near, not exactly at, the row where the demo's joint6 crosses 0
    assert report.singular_from is not None and zero - 40 <= report.singular_from <= zero + 40
    assert report.singularity.min() < 0.025 and report.singularity[0] > 0.05
    # JParse keeps tracking within tolerance through it, so by default it is not a failure...
    assert report.feasible and report.position_error.max() < 1e-3
    assert f"row {report.singular_from}" in str(report)
    # ...unless asked for
    strict = check_feasibility(demo, xarm, tolerances=Tolerances(fail_on_singular=True))
    assert not strict.feasible and strict.reason.startswith("singular")
    assert strict.first_failure == report.singular_from


def _ramp(robot, joint, accel, top, n, dt=0.01, rest=10):
    """After ``rest`` rows at rest, joint ``joint`` speeds up at ``accel`` [rad/s²] to
    ``top`` [rad/s]."""
    t = np.maximum(np.arange(n) - rest, 0) * dt
    speed = np.sign(top) * np.minimum(accel * t, abs(top))
    path = np.tile(robot.home, (n, 1))
    path[:, joint] += np.r_[0.0, np.cumsum(speed[1:] * dt)]
    return path


@pytest.mark.slow  # out of the default run (issue 14: under 4 minutes); make test runs it
def test_too_fast_a_path_fails_on_velocity(xarm):
    # joint1 speeds up at 15 rad/s² (within 20) to 12 rad/s, beyond its 3.14 rad/s from row
    # 31; at home joint3 turns about the same vertical axis and takes up to half the motion
    path = _ramp(xarm, 0, 15.0, 12.0, n=90)
    report = check_feasibility(demo_from_joints(xarm, path), xarm)
    assert not report.feasible
    assert report.reason.startswith("velocity: joint1 at its limit 3.14 rad/s from row ")
    assert 31 <= int(report.reason.split("from row ")[1].split(";")[0]) <= 57
    assert report.velocity_ratio.max() <= 1 + 1e-9
    # the per-row maximum the report keeps is the per-joint ratio's, derived when asked
    np.testing.assert_array_equal(report.speed_ratio, report.velocity_ratio.max(axis=1))
    # the same path, slowed down by the factor reported, executes; by the one before, not
    s = report.slowdown
    assert s in SLOWDOWNS and f"slowed down {s:g}×" in report.reason
    assert report.verdict == "too fast"
    assert report.summary()["failure"] == {"kind": "velocity", "joint": "joint1",
                                           "row": report.first_failure,
                                           "measure": report.failure.measure}
    assert report.summary()["slowdown"] == s
    demo = demo_from_joints(xarm, path)

    def slowed(f):
        return demo.with_(time=demo.time[0] + f * (demo.time - demo.time[0]))

    assert check_feasibility(slowed(s), xarm).feasible
    before = SLOWDOWNS.index(s) - 1
    if before >= 0:
        assert not check_feasibility(slowed(SLOWDOWNS[before]), xarm).feasible


def test_a_velocity_step_beyond_the_acceleration_limit_is_too_fast_naming_the_joint(xarm):
    # joint2 steps from rest to 1 rad/s within one 10 ms sample at row 11: 100 rad/s² > 20
    # (a 0.5 rad/s step lags the tool by 0.9 mm for a few samples: within the 1 mm tolerance).
    # It tilts back, the tool rising: tilted forward, the tool reaches the table at row 44,
    # which no slower timing cures (the check then rightly says "collision").
    path = _ramp(xarm, 1, 1e9, -1.0, n=90)
    report = check_feasibility(demo_from_joints(xarm, path), xarm)
    assert not report.feasible and report.verdict == "too fast"
    assert report.failure.kind == "acceleration" and report.failure.joint == "joint2"
    assert report.reason.startswith("acceleration: joint2 at its limit 20 rad/s² at row ")
    assert 11 <= report.first_failure <= 16
    # the tracker itself never exceeds the limits it reports
    assert report.acceleration_ratio.max() <= 1 + 1e-6
    assert report.summary()["max_acceleration_ratio"] <= 1 + 1e-6
    assert report.slowdown is not None and report.slowdown in SLOWDOWNS


def test_recorded_joints_beyond_the_acceleration_limit_are_too_fast(xarm):
    # the arm "recorded" a 50 rad/s² step at row 11 (joint2 tilting back: the tool rises)
    path = _ramp(xarm, 1, 1e9, -0.5, n=90)
    report = check_feasibility(demo_from_joints(xarm, path, with_joints=True), xarm)
    assert not report.feasible and report.failure.kind == "acceleration"
    assert report.failure.row == 11 and report.failure.joint == "joint2"
    assert report.failure.measure == pytest.approx(50 / 20)
    assert "needs 50 rad/s², 2.50× its limit 20 rad/s², at row 11" in report.reason
    assert report.verdict == "too fast"
    gentle = _ramp(xarm, 1, 10.0, -0.5, n=90)  # 10 rad/s²: within the limit
    assert check_feasibility(demo_from_joints(xarm, gentle, with_joints=True), xarm).feasible


def test_a_path_out_of_reach_gets_no_slowdown(xarm):
    demo = demo_from_joints(xarm, _sweep(xarm, 0, 0, 10, n=50))
    far = demo.position.copy()
    far[25:] += [2.0, 0.0, 0.0]
    report = check_feasibility(demo.with_(position=far), xarm)
    assert not report.feasible and report.slowdown is None
    assert "out of reach" in report.reason and report.verdict == "out of reach"


def test_jaco_continuous_joints_wrap_across_pi(jaco):
    path = np.tile(jaco.home, (300, 1))
    path[:, 0] = np.radians(np.linspace(150, 210, 300))  # joint 1 passes 180°
    path[:, 6] = np.radians(np.linspace(-170, -190, 300))  # joint 7 passes -180°
    demo = demo_from_joints(jaco, path, with_joints=True)
    report = check_feasibility(demo, jaco)
    assert report.feasible, report.reason
    # the redundant arm may share the motion among joints, but joints 1 and 7 carry it
    # across ±π without a 2π jump: the angles are unwrapped, not folded into (-π, π]
    assert np.abs(np.diff(report.joints, axis=0)).max() < 0.01
    assert report.joints[-1, 0] > math.pi + 0.3
    assert report.joints[-1, 6] < -math.pi - 0.1
    assert not math.isinf(report.worst_margin[0])


def test_start_from_ik_when_no_joints_are_recorded(jaco):
    path = _sweep(jaco, 1, 208, 190, n=200)
    report = check_feasibility(demo_from_joints(jaco, path), jaco)
    assert report.feasible and report.position_error[0] < 1e-4


def test_recorded_start_outside_the_limits_fails_at_row_0(xarm):
    path = _sweep(xarm, 3, -10, 20, n=100)  # starts at joint4 = -10° < -6°
    report = check_feasibility(demo_from_joints(xarm, path, with_joints=True), xarm)
    assert not report.feasible and report.first_failure == 0
    assert report.reason == "joint4 outside its limits at row 0"


def test_unreachable_first_pose(xarm):
    path = _sweep(xarm, 0, 0, 10, n=50)
    demo = demo_from_joints(xarm, path)
    demo = demo.with_(position=demo.position + np.array([2.0, 0, 0]))
    report = check_feasibility(demo, xarm)
    assert not report.feasible and report.first_failure == 0
    assert report.reason.startswith("unreachable")


def test_report_serialises(xarm):
    report = check_feasibility(demo_from_joints(xarm, _sweep(xarm, 0, 0, 5, n=20)), xarm)
    data = json.loads(report.to_json())
    assert data["feasible"] and data["robot"] == "xarm7" and data["frame"] == "tcp"
    assert "feasible" in str(report)
    assert len(report.to_dict(per_sample=True)["joints"]) == 20


# ---------------------------------------------------------------- the CLI
def test_check_cli_exit_statuses(tmp_path, xarm, capsys):
    good = tmp_path / "good.csv"
    bad = tmp_path / "bad.csv"
    save(demo_from_joints(xarm, _sweep(xarm, 0, 0, 20, n=100)), good)
    far = demo_from_joints(xarm, _sweep(xarm, 0, 0, 10, n=50))
    position = far.position.copy()
    position[25:] += [2.0, 0.0, 0.0]
    save(far.with_(position=position), bad)
    assert main(["check", str(good), "--robot", "xarm7"]) == 0
    assert "yes" in capsys.readouterr().out
    assert main(["check", str(good), str(bad), "--robot", "xarm7"]) == 3
    out = capsys.readouterr().out
    assert "NO" in out and "out of reach" in out
    assert main(["check", str(good), "--robot", "xarm9"]) == 2
    assert "Available robots" in capsys.readouterr().err
    assert main(["check", str(good), "--robot", "xarm7", "--frame", "nose"]) == 2
    assert "Available frames" in capsys.readouterr().err
    assert main(["check", str(tmp_path / "none.csv"), "--robot", "xarm7"]) == 2


def test_check_cli_json_and_write_joints(tmp_path, xarm, capsys):
    good = tmp_path / "good.csv"
    save(demo_from_joints(xarm, _sweep(xarm, 0, 0, 20, n=100)), good)
    out = tmp_path / "with_joints.csv"
    assert main(["check", str(good), "--robot", "xarm7", "--json", "--solver", "osqp",
                 "--write-joints", str(out)]) == 0
    assert json.loads(capsys.readouterr().out)["feasible"] is True
    from ifrecon import load

    written = load(out)
    assert written.joints is not None and written.joints.shape == (100, 7)
    # the written joints are a valid start: checking the file again passes
    assert main(["check", str(out), "--robot", "xarm7", "--frame", "tcp"]) == 0


# ---------------------------------------------------------------- a scene
def _block_through_the_tool(xarm, depth):
    """A box whose top is ``depth`` [m] above the tool capsule's lowest point at home."""
    from ifrecon.robot.scene import Obstacle, Scene

    p, _ = xarm.fk(xarm.home)  # at home the xArm7's tool points straight down
    top = p[2] + depth  # the tool capsule ends at the TCP
    return Scene((Obstacle("block", "box", (0.2, 0.2, 0.1), (p[0], p[1], top - 0.05)),))


def test_a_tool_inside_an_obstacle_is_a_collision_at_row_0(xarm):
    demo = demo_from_joints(xarm, _sweep(xarm, 0, 0, 5, n=50))
    report = check_feasibility(demo, xarm, scene=_block_through_the_tool(xarm, 0.02))
    assert not report.feasible and report.first_failure == 0
    assert report.reason.startswith("collision: ") and "'block'" in report.reason
    assert report.clearance[0] < 0 and report.summary()["min_clearance_m"] < 0
    assert report.verdict == "collision" and report.failure.joint is not None
    clear = check_feasibility(demo, xarm, scene=_block_through_the_tool(xarm, -0.05))
    assert clear.feasible and clear.clearance.min() > 0.04  # 5 cm below: no collision


def test_check_cli_takes_a_scene(tmp_path, xarm, capsys):
    import json as json_

    demo_file, scene_file = tmp_path / "d.csv", tmp_path / "scene.json"
    save(demo_from_joints(xarm, _sweep(xarm, 0, 0, 5, n=50)), demo_file)
    block = _block_through_the_tool(xarm, 0.02).obstacles[0]
    scene_file.write_text(json_.dumps({"obstacles": [
        {"name": "block", "type": "box", "size": list(block.size), "xyz": list(block.xyz)}]}))
    assert main(["check", str(demo_file), "--robot", "xarm7", "--scene", str(scene_file),
                 "--json"]) == 3
    data = json_.loads(capsys.readouterr().out)
    assert data["reason"].startswith("collision") and data["verdict"] == "collision"


def _poses_of(robot, path):
    """Tool poses of joint angles (N, nv), even beyond the limits (robot.fk refuses none)."""
    return robot.poses(path)


def test_a_pose_reachable_only_beyond_a_joint_limit_is_a_joint_limit_naming_it(jaco):
    # the Jaco2's elbow (joint 4) may not close below 30°; this arm configuration, folded to
    # 10°, reaches a pose no configuration within the limits reaches (searched: 40 seeds)
    a = np.radians([263.3, 213.1, 209.5, 10.0, 318.3, 121.2, 16.7])
    path = np.tile(a, (200, 1))
    path[:, 3] = np.radians(np.linspace(60, 10, 200))
    position, orientation = _poses_of(jaco, path)
    demo = Demonstration(time=np.arange(200) * 0.05, position=position,
                         orientation=orientation, gripper=np.zeros(200),
                         mode=np.ones(200, dtype=int), interface="sip-puff")
    report = check_feasibility(demo, jaco, q0=path[0])
    assert report.verdict == "joint limit" and report.failure.kind == "joint limit"
    assert report.failure.joint == "j2s7s300_joint_4"
    assert "no configuration within the limits reaches the pose" in report.reason
    assert "with the limits lifted IK reaches it with j2s7s300_joint_4" in report.reason
    # where the demo's elbow passes its limit less the IK's 1° margin, give or take
    row = report.first_failure
    assert 25 <= math.degrees(path[row, 3]) <= 32
    out = json.loads(report.to_json())
    assert out["verdict"] == "joint limit" and out["failure"]["joint"] == "j2s7s300_joint_4"


def test_a_path_folding_the_gripper_into_the_upper_arm_is_a_collision_naming_both(xarm):
    # the elbow closes from 90° to 20° with the wrist folded back: the gripper meets link2
    folded = np.radians([0.0, 10.0, 0.0, 20.0, 0.0, 160.0, 0.0])
    path = np.tile(folded, (300, 1))
    path[:, 3] = np.radians(np.linspace(90.0, 20.0, 300))
    demo = demo_from_joints(xarm, path, with_joints=True)
    report = check_feasibility(demo, xarm)
    assert report.verdict == "collision" and report.failure.kind == "collision"
    assert "link2" in report.reason and "tool" in report.reason
    assert 0 < report.first_failure < 299
    # without the self-collision check the same joints are within every limit
    assert check_feasibility(demo, xarm, self_collision=False).feasible


def test_the_table_plane_is_a_collision_unless_turned_off_or_lowered(xarm):
    low = np.radians([0.0, 20.0, 0.0, 40.0, 0.0, 60.0, 0.0])  # the tool 26 mm below the base
    path = np.tile(low, (50, 1))
    path[:, 0] = np.radians(np.linspace(0.0, 10.0, 50))
    demo = demo_from_joints(xarm, path, with_joints=True)
    report = check_feasibility(demo, xarm)
    assert report.verdict == "collision" and report.first_failure == 0
    assert "table" in report.reason
    assert check_feasibility(demo, xarm, table=None).feasible
    assert check_feasibility(demo, xarm, table=-0.2).feasible


def test_every_verdict_class_through_the_cli_and_json(tmp_path, xarm, jaco, capsys):
    def verdict(demo, robot, *flags):
        path = tmp_path / f"d{len(list(tmp_path.iterdir()))}.csv"
        save(demo, path)
        status = main(["check", str(path), "--robot", robot.name, "--json", *flags])
        out = json.loads(capsys.readouterr().out)
        assert status == (0 if out["feasible"] else 3)
        return out["verdict"], out

    assert verdict(demo_from_joints(xarm, _sweep(xarm, 0, 0, 20, n=100)), xarm)[0] == "feasible"
    far = demo_from_joints(xarm, _sweep(xarm, 0, 0, 10, n=50))
    position = far.position.copy()
    position[25:] += [2.0, 0.0, 0.0]
    assert verdict(far.with_(position=position), xarm)[0] == "out of reach"
    fast, out = verdict(demo_from_joints(xarm, _ramp(xarm, 1, 1e9, -0.5, n=90),
                                         with_joints=True), xarm)
    assert fast == "too fast" and out["failure"]["kind"] == "acceleration"
    assert out["failure"]["joint"] == "joint2" and out["max_acceleration_ratio"] > 1
    folded = np.radians([0.0, 10.0, 0.0, 20.0, 0.0, 160.0, 0.0])
    path = np.tile(folded, (300, 1))
    path[:, 3] = np.radians(np.linspace(90.0, 20.0, 300))
    hit, out = verdict(demo_from_joints(xarm, path, with_joints=True), xarm)
    assert hit == "collision" and "link2" in out["reason"] and "tool" in out["reason"]
    assert verdict(demo_from_joints(xarm, path, with_joints=True), xarm,
                   "--no-self-collision")[0] == "feasible"
    sweep = demo_from_joints(xarm, _sweep(xarm, 3, 60, -20))
    assert verdict(sweep, xarm, "--no-search", "--no-self-collision")[0] == \
        "needs reconfiguration"
    a = np.radians([263.3, 213.1, 209.5, 10.0, 318.3, 121.2, 16.7])
    elbow = np.tile(a, (200, 1))
    elbow[:, 3] = np.radians(np.linspace(60, 10, 200))
    p, q = jaco.poses(elbow)
    demo = Demonstration(time=np.arange(200) * 0.05, position=p, orientation=q,
                         gripper=np.zeros(200), mode=np.ones(200, dtype=int),
                         interface="sip-puff", joints=elbow, robot="jaco2")
    # recorded joints beyond the elbow's limit: a joint limit, named
    limit, out = verdict(demo, jaco)
    assert limit == "joint limit" and out["failure"]["joint"] == "j2s7s300_joint_4"
    low = np.radians([0.0, 20.0, 0.0, 40.0, 0.0, 60.0, 0.0])
    table = demo_from_joints(xarm, np.tile(low, (20, 1)), with_joints=True)
    assert verdict(table, xarm)[0] == "collision"
    assert verdict(table, xarm, "--table-height", "-0.2")[0] == "feasible"
    assert verdict(table, xarm, "--no-table")[0] == "feasible"


def test_a_recorded_path_on_the_table_is_a_collision_but_its_poses_have_a_free_path(xarm):
    # an arm without collision protection, driven as the simulated operator drives, puts
    # link6 on the table: the recording's joints collide, a fact of the recording. The same
    # poses are executable, though: the path search keeps clear of the table, and the path
    # it finds is free of contact and within every limit.
    from ifrecon.feasibility.motion import motion
    from ifrecon.feasibility.path_search import verify_path
    from ifrecon.robot.self_collision import SelfCollisionModel
    from ifrecon.sim.simulate import simulate

    demo, _, _ = simulate("pick-and-place", "joystick", xarm, np.random.default_rng(2),
                          protect=False)
    recorded = check_feasibility(demo, xarm)
    assert recorded.verdict == "collision" and "table touches link4" in recorded.reason
    poses = demo.with_(joints=None)
    report = check_feasibility(poses, xarm)
    assert report.feasible, report.reason
    assert SelfCollisionModel(xarm).along(report.joints).free
    assert verify_path(xarm, report.joints, poses.position, poses.orientation, poses.time,
                       acceleration=xarm.acceleration) is None
    moved = motion(report.joints, poses.time, xarm.acceleration, xarm.velocity)
    assert moved.acceleration_ratio.max() <= 1 + 1e-6


@pytest.mark.slow  # out of the default run (issue 14: under 4 minutes); make test runs it
def test_winding_past_the_base_joints_range_needs_reconfiguration_naming_the_break(xarm):
    # the tool circles the base 2.5 times at the home pose's radius and height, turning with
    # it: every pose is reachable on its own, but joint1 (±360°) and the joints that can
    # share its turn run out of range; the search swivels further than the tracker, then
    # breaks off at joint1's limit
    from scipy.spatial.transform import Rotation

    from ifrecon.core.trajectory import PoseTrajectory
    from ifrecon.feasibility.reach import reach

    p0, q0 = xarm.fk(xarm.home)
    n = 650
    phi = np.linspace(0.0, 2.5 * 2 * np.pi, n)
    radius = math.hypot(p0[0], p0[1])
    position = np.c_[radius * np.cos(phi), radius * np.sin(phi), np.full(n, p0[2])]
    turn = Rotation.from_rotvec(np.c_[np.zeros(n), np.zeros(n), phi])
    demo = PoseTrajectory(time=np.arange(n) * 0.1, position=position,
                          orientation=(turn * Rotation.from_quat(q0)).as_quat())
    report = check_feasibility(demo, xarm)
    assert report.verdict == "needs reconfiguration", report.reason
    broke = int(report.reason.split("broke off at row ")[1].split(":")[0])
    assert report.first_failure < broke < n and "joint1" in report.reason
    # the poses where it fails and where the search broke off are each reachable
    for row in (report.first_failure, broke):
        assert reach(xarm, position[row], demo.orientation[row], seed=5).reachable

"""Kinematics-aware lifting (issue 4): merges the arm cannot execute are split or rejected."""

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from ifrecon import PaperMerger, reconstruct, save
from ifrecon.cli import main
from ifrecon.feasibility.check import check_feasibility
from ifrecon.robot.model import load_robot
from ifrecon.robot.scene import ClearanceModel, Obstacle, Scene
from ifrecon.sim.synthetic import PICK_AND_PLACE, staircase
from tests.lift.scripts import TILT_THEN_LOWER, one_axis_scripts
from tests.lift.scripts import from_home as _from_home


@pytest.fixture(scope="module")
def xarm_case(xarm):
    d = _from_home(xarm, TILT_THEN_LOWER)
    return d, reconstruct(d), reconstruct(d, robot=xarm)


def test_naive_lift_breaks_the_xarm7_joint_limit_but_the_raw_demo_does_not(xarm, xarm_case):
    d, paper, _ = xarm_case
    assert check_feasibility(d, xarm).feasible
    # the tracker alone holds joint6 at its limit and loses the naive lift's poses...
    naive = check_feasibility(paper.demo, xarm, search_paths=False)
    assert not naive.feasible
    assert naive.reason.startswith("needs reconfiguration: the tracker held joint6 at its "
                                   "lower limit")
    # ...but the path search finds the arm another way: joint6's limit was not the truth
    searched = check_feasibility(paper.demo, xarm)
    assert searched.search is not None and searched.search.found
    assert searched.feasible, searched.reason


def test_a_merge_the_tracker_loses_at_a_joint_limit_is_kept_on_the_searched_path(
        xarm, xarm_case):
    # the tracker alone holds joint6 at its limit on the merged tilt-and-lower (the naive
    # check's "needs reconfiguration" above); that is no reason to split the merge: the
    # merger searches as the check does, keeps the merge and logs what the search overcame
    _, paper, rec = xarm_case
    assert rec.feasibility.feasible
    assert check_feasibility(rec.demo, xarm).feasible
    assert rec.demo.joints is not None and rec.demo.joints.shape == (len(rec.demo), 7)
    assert rec.count("accepted") == paper.count("accepted") == 1
    (record,) = [r for r in rec.log if r.decision == "accepted"]
    assert record.reason.startswith("searched: needs reconfiguration: the tracker held joint6")
    assert record.detail["kind"] == "reconfiguration" and record.detail["search"]
    assert rec.demo.duration == pytest.approx(paper.demo.duration)
    assert rec.demo.duration < rec.raw.duration
    assert (xarm.margins(rec.demo.joints) >= 0).all()


def test_the_same_script_lifts_fully_on_jaco2(jaco):
    d = _from_home(jaco, TILT_THEN_LOWER)
    paper = reconstruct(d)
    rec = reconstruct(d, robot=jaco)
    assert rec.count("accepted") == paper.count("accepted") == 1
    assert rec.count("split") == rec.count("rejected") == 0
    # all merges accepted: the poses are exactly the paper's
    np.testing.assert_array_equal(rec.demo.position, paper.demo.position)
    np.testing.assert_array_equal(rec.demo.orientation, paper.demo.orientation)
    assert rec.feasibility.feasible


def test_without_a_robot_the_result_is_the_paper_faithful_one(pick_place):
    plain = reconstruct(pick_place)
    paper = reconstruct(pick_place, merger=PaperMerger())
    assert plain.demo.equals(paper.demo) and plain.feasibility is None
    assert plain.demo.joints is None


def test_a_merge_through_a_box_is_split_and_the_output_keeps_its_clearance(xarm):
    p, q = xarm.fk(xarm.home)
    box = Obstacle("box", "box", (0.10, 0.10, 0.14), tuple(p + np.array([0.0, 0.16, 0.04])))
    scene = Scene((box,))
    d = staircase([{"vz": 0.2}, {"vy": 0.2}], "sip-puff", start_position=p,
                  start_orientation=q, speed=0.05)
    cm = ClearanceModel(xarm, scene)
    raw_clear, _ = cm.along(check_feasibility(d, xarm).joints)
    delta = 0.05
    assert raw_clear.min() >= delta  # the staircase went around the box
    naive, _ = cm.along(check_feasibility(reconstruct(d).demo, xarm).joints)
    assert naive.min() < 0  # the naive diagonal cuts through it
    rec = reconstruct(d, robot=xarm, scene=scene, delta=delta)
    decided = [r for r in rec.log if r.decision in ("split", "rejected")]
    assert decided and "'box'" in decided[0].reason and decided[0].detail["kind"] == "environment"
    assert rec.demo.clearance is not None and rec.demo.clearance.min() >= delta
    assert rec.feasibility.feasible


def test_scene_without_robot_is_refused():
    from ifrecon.exceptions import BadParameter
    from tests.helpers import runs

    with pytest.raises(BadParameter, match="robot"):
        reconstruct(runs([(1, 150, {"vx": 1e-3})]), scene=Scene(()))


def test_cli_reconstruct_with_robot_writes_joints_that_check_passes(tmp_path, xarm, capsys):
    src = tmp_path / "in.csv"
    save(_from_home(xarm, TILT_THEN_LOWER), src)
    out = tmp_path / "out.csv"
    assert main(["reconstruct", str(src), "-o", str(out), "--robot", "xarm7"]) == 0
    text = capsys.readouterr().out
    assert "1 merges accepted" in text and "lifted on xarm7: feasible" in text
    header = next(line for line in out.read_text().splitlines() if not line.startswith("#"))
    assert "joint_7" in header
    assert main(["check", str(out), "--robot", "xarm7"]) == 0
    # the naive lift of the same input passes only with the path search's other way
    naive = tmp_path / "naive.csv"
    assert main(["reconstruct", str(src), "-o", str(naive)]) == 0
    capsys.readouterr()
    assert main(["check", str(naive), "--robot", "xarm7", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["path_search"]["found"] is True
    assert main(["reconstruct", str(src), "-o", str(naive), "--scene", "x.toml"]) == 2


def test_cli_scene_file(tmp_path, xarm, capsys):
    p, q = xarm.fk(xarm.home)
    c = p + np.array([0.0, 0.16, 0.02])
    scene = tmp_path / "scene.toml"
    scene.write_text(f'[[obstacle]]\nname = "box"\ntype = "box"\nsize = [0.1, 0.1, 0.14]\n'
                     f"xyz = [{c[0]}, {c[1]}, {c[2]}]\n")
    src = tmp_path / "in.csv"
    save(staircase([{"vz": 0.2}, {"vy": 0.2}], "sip-puff", start_position=p,
                   start_orientation=q, speed=0.05), src)
    out = tmp_path / "out.csv"
    assert main(["reconstruct", str(src), "-o", str(out), "--robot", "xarm7",
                 "--scene", str(scene)]) == 0
    assert "clearance" in capsys.readouterr().out
    assert main(["check", str(out), "--robot", "xarm7"]) == 0
    bad = tmp_path / "bad.toml"
    bad.write_text('[[obstacle]]\ntype = "cone"\n')
    assert main(["reconstruct", str(src), "-o", str(out), "--robot", "xarm7",
                 "--scene", str(bad)]) == 2
    assert "cone" not in capsys.readouterr().out


def scripts():
    """Moves the arm can make from near home."""
    return one_axis_scripts(0.15, 1.2, 0.08)


# the Jaco2 case is slow (out of the default run, issue 14: under 4 minutes; make test runs it)
@pytest.mark.parametrize("name", ["xarm7", pytest.param("jaco2", marks=pytest.mark.slow)])
def test_property_every_robot_aware_output_passes_check(name):
    robot = load_robot(name)

    @settings(max_examples=25, deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.too_slow])
    @given(scripts())
    def run(script):
        moves, offset = script
        d = _from_home(robot, moves, offset, speed=0.04, angular_speed=0.25, pause=5)
        # the raw demo ran on the arm: the tracker alone executes it (a raw demo only the
        # path search executes is left out; judging the others' searches costs seconds)
        assume(check_feasibility(d, robot, search_paths=False).feasible)
        rec = reconstruct(d, robot=robot, epsilon=20)
        assert rec.feasibility.feasible
        report = check_feasibility(rec.demo, robot)
        assert report.feasible, report.reason
        np.testing.assert_allclose(report.joints, rec.demo.joints, atol=1e-9)

    run()


def test_a_raw_demo_that_starts_inside_an_obstacle_is_a_collision_at_row_0(xarm):
    p, q = xarm.fk(xarm.home)  # the tool points straight down at home
    top = p[2] + 0.02  # the tool capsule ends at the TCP
    block = Obstacle("block", "box", (0.2, 0.2, 0.1), (p[0], p[1], top - 0.05))
    d = staircase([{"vx": 0.05}], "sip-puff", start_position=p, start_orientation=q,
                  speed=0.05)
    rec = reconstruct(d, robot=xarm, scene=Scene((block,)))
    raw = rec.raw_feasibility
    assert not raw.feasible and raw.first_failure == 0
    assert raw.reason.startswith("collision: ") and "'block'" in raw.reason
    assert not rec.feasibility.feasible  # and the lifted one starts there too


@pytest.mark.parametrize("name", ["xarm", "jaco"])
def test_a_feasible_lift_carries_joints_whose_poses_are_the_written_ones(name, request):
    robot = request.getfixturevalue(name)
    p, q = robot.fk(robot.home)
    d = staircase(PICK_AND_PLACE, "sip-puff", start_position=p, start_orientation=q,
                  speed=0.05)
    rec = reconstruct(d, robot=robot)
    assert rec.feasibility.feasible
    out = rec.demo
    assert out.joints is not None and out.joints is rec.feasibility.joints
    tol = rec.feasibility.tolerances
    for k in range(0, len(out), 7):
        pos, quat = robot.fk(out.joints[k])
        assert np.linalg.norm(pos - out.position[k]) <= tol.position
        angle = 2 * np.arccos(min(1.0, abs(float(np.dot(quat, out.orientation[k])))))
        assert angle <= tol.orientation


@pytest.mark.slow  # out of the default run (issue 14: under 4 minutes); make test runs it
def test_a_merge_too_fast_for_the_arm_is_retimed_rather_than_split(jaco):
    # on the Jaco2 (4 rad/s²) tilting while lowering needs joint 5 beyond its acceleration
    # limit at the lift's timing; slowed down, the same merged path executes
    d = _from_home(jaco, [{"wy": -1.1934}, {"vz": -0.1399}], speed=0.05, angular_speed=0.5)
    assert check_feasibility(d, jaco).feasible
    paper = reconstruct(d)
    rec = reconstruct(d, robot=jaco)
    retimed = [r for r in rec.log if r.reason.startswith("retimed")]
    assert retimed and retimed[0].decision == "accepted"
    assert retimed[0].detail["kind"] == "acceleration" and retimed[0].detail["slowdown"] > 1
    assert rec.feasibility.feasible
    # still lifted, though slower than the paper's lift: what the arm can do
    assert paper.demo.duration < rec.demo.duration < d.duration


def test_a_lifted_demo_too_fast_for_the_arm_is_retimed_with_toppra_and_checked(jaco):
    d = _from_home(jaco, [{"wz": 0.39}, {"vx": 0.0969}, {"wy": -1.047}, {"vz": 0.0556}],
                   speed=0.05, angular_speed=0.5)
    rec = reconstruct(d, robot=jaco)
    assert rec.retiming is not None and rec.feasibility.feasible
    assert rec.demo.duration == pytest.approx(rec.retiming.duration)
    assert rec.retiming.duration > rec.retiming.original_duration
    out = json.loads(rec.to_json())["robot"]["retimed"]
    assert out["executable_duration_s"] == pytest.approx(rec.demo.duration)
    assert out["lifted_duration_s"] == pytest.approx(rec.retiming.original_duration)
    # the output as written: its joints keep every limit, its poses are theirs
    again = check_feasibility(rec.demo, jaco)
    assert again.feasible and again.summary()["max_acceleration_ratio"] <= 1 + 1e-6


def test_a_merge_that_puts_the_arm_on_the_table_is_taken_back_with_that_reason(xarm):
    # found by the property test's draws: tilting twice, then moving in y and x; merged,
    # link6 comes down onto the table the arm stands on
    d = _from_home(xarm, [{"wy": -1.0426}, {"wy": -0.8594}, {"vy": -0.1444}, {"vx": 0.2056}],
                   np.array([0.0174, 0.0455, -0.014]), speed=0.04, angular_speed=0.25,
                   pause=5)
    assert check_feasibility(d, xarm).feasible
    rec = reconstruct(d, robot=xarm, epsilon=20)
    assert rec.feasibility.feasible
    assert any(r.decision == "rejected" and "collision: table touches link6" in r.reason
               for r in rec.log)
    assert check_feasibility(rec.demo, xarm).feasible


def test_an_empty_scene_leaves_the_clearance_infinite_through_the_lift(xarm, pick_place):
    # inf·0 in a time warp's interpolation once made NaN clearances, which the lifted
    # demonstration refused
    rec = reconstruct(pick_place, robot=xarm, scene=Scene(()))
    assert rec.demo.clearance is not None and np.isposinf(rec.demo.clearance).all()

"""The teleoperation simulator (issue 5)."""

import dataclasses

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from ifrecon import load
from ifrecon.cli import main
from ifrecon.compare.metrics import active_dimensions
from ifrecon.robot.model import load_robot, pin
from ifrecon.sim.geometry import TaskFrame
from ifrecon.sim.objects import released_heights
from ifrecon.sim.simulate import (
    Targets,
    check_success,
    pose_error,
    run_protocol,
    scale_twist,
    scene_of,
    simulate,
    simulator_ik,
    waypoint_targets,
)
from ifrecon.sim.tasks import CUP_GRASP_Z, CUP_Y, PLACED_WITHIN, TASKS
from ifrecon.sim.tasks import task as task_of

ROBOTS = {name: load_robot(name) for name in ("xarm7", "jaco2")}


DEFAULT_RUN = {("brush-hair", "joystick"), ("cut-food", "joystick"), ("peg-in-hole", "joystick"),
               ("pick-and-place", "sip-puff"), ("pour", "sip-puff"), ("stir", "sip-puff")}
"""The cases of the matrix below in the default run (issue 14: it stays under 4 minutes):
every task once, on the xArm7, under the interface whose attempts take less time; the rest
are slow, and ``make test`` runs all 24."""


@pytest.mark.parametrize(("task", "interface", "robot"), [
    pytest.param(t, i, r, marks=() if r == "xarm7" and (t, i) in DEFAULT_RUN else
                 pytest.mark.slow)
    for t in sorted(TASKS) for i in ("sip-puff", "joystick") for r in sorted(ROBOTS)])
def test_every_task_succeeds_under_both_interfaces_on_both_arms(task, interface, robot):
    # the operator's own errors fail an attempt now and then (a pose misjudged, an arm
    # driven against its limits): the protocol tries again, as the paper's did
    arm = ROBOTS[robot]
    result = run_protocol(task, interface, arm, 0, successes=1, max_attempts=4)
    assert result.successes, [a.fumble for a in result.attempts]
    for a in result.attempts[:-1]:
        assert not a.success and a.fumble and (a.timed_out or "missed" in a.fumble
                                               or a.fumble.startswith("collision: "))
    demo = result.successes[0].demo
    ok, subgoals = check_success(task_of(task, interface), arm, demo)
    assert ok and all(subgoals.values()), subgoals
    # recorded poses are the forward kinematics of the recorded joints
    for k in np.linspace(0, len(demo) - 1, 25).astype(int):
        p, q = arm.fk(demo.joints[k])
        np.testing.assert_allclose(p, demo.position[k], atol=1e-9)
        assert abs(abs(np.dot(q, demo.orientation[k])) - 1.0) < 1e-9
    # the interface's limits: no more dimensions at once than one mode reaches, but for the
    # few samples where the arm cannot follow the controller within its acceleration limits
    # (a command it cannot follow stops at once, or rotating near the wrist singularity),
    # measured: at most 1.06 % of samples (pour / sip-puff / Jaco2), 0 in 16 of 24 demos
    counts = active_dimensions(demo).sum(axis=1)
    assert (counts > (1 if interface == "sip-puff" else 2)).mean() <= 0.015
    # and the dimensions that move are the active mode's (a step across a mode switch may
    # belong to either side's mode); a fast rotation's tracking error can show as a few mm/s
    # of translation on an odd step (measured: 1 of 3533 in pour / joystick / xArm7)
    moving = active_dimensions(demo)
    allowed = demo.mask[1:, :6] | demo.mask[:-1, :6]
    assert (moving & ~allowed).any(axis=1).mean() <= 0.015
    assert (arm.margins(demo.joints) >= 0).all()
    assert demo.clearance is not None and np.isfinite(demo.clearance).all()


@pytest.mark.slow  # out of the default run (issue 14: under 4 minutes); make test runs it
def test_the_success_check_fails_on_fumbled_attempts():
    arm = ROBOTS["xarm7"]
    for fumble in ("offset", "drop", "abort"):
        demo, made, _ = simulate("pick-and-place", "sip-puff", arm, np.random.default_rng(3),
                                 fumble=fumble)
        assert made
        ok, subgoals = check_success(TASKS["pick-and-place"], arm, demo)
        assert not ok and not all(subgoals.values()), (fumble, made)


@pytest.mark.slow  # out of the default run (issue 14: under 4 minutes); make test runs it
@pytest.mark.parametrize("interface", ["sip-puff", "joystick"])
def test_the_simulated_operator_sets_the_cup_down_on_the_table(interface):
    # as a person does: lowered until it rests on its rim, let go within 1 cm of the table
    # (measured 2.9-8.9 mm), not 6-8 cm above it as the operator once did
    arm = ROBOTS["xarm7"]
    result = run_protocol("pick-and-place", interface, arm, 0, successes=2, max_attempts=6)
    assert len(result.successes) == 2
    for a in result.successes:
        heights = released_heights(a.demo, arm, len(a.demo) - 1)
        assert heights.keys() == {"cup"} and 0.0 < heights["cup"] <= PLACED_WITHIN, heights


@pytest.mark.slow  # out of the default run (issue 14: under 4 minutes); make test runs it
def test_protocol_counts_successes_and_is_seeded():
    a = run_protocol("peg-in-hole", "sip-puff", "xarm7", seed=1)
    b = run_protocol("peg-in-hole", "sip-puff", "xarm7", seed=1)
    assert len(a.successes) == 5 and len(a.attempts) <= 20
    assert [x.success for x in a.attempts] == [x.success for x in b.attempts]
    np.testing.assert_array_equal(a.attempts[-1].demo.position, b.attempts[-1].demo.position)
    for attempt in a.attempts:  # counted successful exactly when the check passes
        assert attempt.success == check_success(TASKS["peg-in-hole"], ROBOTS["xarm7"],
                                                attempt.demo)[0]


def test_simulate_cli_writes_demos(tmp_path, capsys):
    assert main(["simulate", "--task", "cut-food", "--interface", "joystick", "--robot",
                 "jaco2", "-n", "2", "--out", str(tmp_path), "--seed", "4"]) == 0
    assert "2 of" in capsys.readouterr().out
    demo = load(tmp_path / "demo_0.csv")
    assert demo.joints is not None and demo.joints.shape[1] == 7 and demo.robot == "jaco2"
    assert main(["simulate", "--task", "knit", "--out", str(tmp_path)]) == 2


def test_pose_error_is_the_offset_and_the_rotation_vector_to_the_target():
    target = Targets(np.array([0.1, -0.2, 0.3]), pin.exp3(np.array([0.0, 0.0, 0.4])), 0.0)
    np.testing.assert_allclose(pose_error(target, np.zeros(3), np.eye(3)),
                               [0.1, -0.2, 0.3, 0.0, 0.0, 0.4], atol=1e-15)


def test_a_waypoint_keeps_whatever_it_does_not_specify():
    t = TASKS["pick-and-place"]
    tf = TaskFrame(ROBOTS["xarm7"])
    names = [w.name for w in t.waypoints]
    targets = dict(zip(names, waypoint_targets(t, tf)))
    # the grasp only closes the gripper: the tool stays at the cup, as it was turned
    np.testing.assert_array_equal(targets["grasp"].position, targets["at the cup"].position)
    np.testing.assert_array_equal(targets["grasp"].rotation, targets["at the cup"].rotation)
    assert (targets["at the cup"].gripper, targets["grasp"].gripper) == (0.0, 1.0)
    np.testing.assert_allclose(targets["at the cup"].position,
                               tf.point(np.array([0.085, CUP_Y, CUP_GRASP_Z])), atol=1e-15)


def test_the_scene_of_a_task_is_its_obstacles_in_the_base_frame():
    arm = ROBOTS["jaco2"]
    scene = scene_of("peg-in-hole", arm)
    tf = TaskFrame(arm)
    assert scene.source == "task peg-in-hole"
    # what nothing may touch: the table and the stand, not the pipe the marker goes into
    assert scene.obstacles == tuple(tf.obstacle(o.obstacle) for o in TASKS["peg-in-hole"].objects
                                    if o.obstacle.name != "pipe")
    assert [o.name for o in scene.obstacles] == ["table", "stand"]
    assert [o.name for o in scene_of("pick-and-place", arm).obstacles] == ["table"]  # no cup


def test_a_twist_the_joints_can_follow_is_commanded_unchanged():
    arm = ROBOTS["xarm7"]
    ik = simulator_ik(arm)
    twist = np.array([0.05, 0.0, 0.0, 0.0, 0.0, 0.0])
    R_world = arm.to_world(pin.SE3.Identity()).rotation
    np.testing.assert_array_equal(scale_twist(ik, twist, 0.01, R_world), twist)


@pytest.mark.parametrize("twist", [[5.0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 20.0]])
def test_a_twist_too_fast_for_a_joint_is_slowed_along_its_direction(twist):
    arm = ROBOTS["xarm7"]
    ik = simulator_ik(arm)
    twist = np.array(twist)
    R_world = arm.to_world(pin.SE3.Identity()).rotation
    out = scale_twist(ik, twist, 0.01, R_world)
    scale = out @ twist / (twist @ twist)
    np.testing.assert_allclose(out, scale * twist, atol=1e-15)  # same direction
    assert 0 < scale < 1
    # slowed until the fastest joint runs at 95 % of its limit
    v = np.r_[R_world @ out[:3] / ik.settings.length_scale, R_world @ out[3:]]
    rates = np.linalg.lstsq(ik._J, v, rcond=1e-6)[0]
    assert np.max(np.abs(rates) / arm.velocity) == pytest.approx(0.95)


def _through(t, arm, targets, samples=10):
    """A demonstration that drives straight to each target in turn, as a lifted one would.

    Each move is ``samples`` rows (position linear, rotation along its geodesic); a change of
    the gripper is made at rest, ramped over as many rows: before the waypoint's move, but
    after it where the gripper opens (a set-down: lowered, then let go, as the operator does).
    """
    from ifrecon.core.demonstration import Demonstration
    from ifrecon.core.interface import JOYSTICK

    tf = TaskFrame(arm)
    p, R, g = tf.home_position, tf.home_rotation, t.gripper
    rows = [(p, R, g)]
    steps = np.linspace(0.0, 1.0, samples + 1)[1:]
    for tg in targets:
        def move(grip, p=p, R=R, tg=tg):
            return [(p + s * (tg.position - p), pin.exp3(s * pin.log3(tg.rotation @ R.T)) @ R,
                     grip) for s in steps]

        grip = [(tg.position if tg.gripper < g else p, tg.rotation if tg.gripper < g else R,
                 g + s * (tg.gripper - g)) for s in steps] if abs(tg.gripper - g) > 1e-9 else []
        rows += move(g) + grip if tg.gripper < g else grip + move(tg.gripper)
        p, R, g = tg.position, tg.rotation, tg.gripper
    n = len(rows)
    return Demonstration(
        time=np.arange(n) * 0.01, position=np.array([r[0] for r in rows]),
        orientation=np.array([pin.Quaternion(r[1]).coeffs() for r in rows]),
        gripper=np.array([r[2] for r in rows]), mode=np.ones(n, dtype=int),
        interface=JOYSTICK, robot=arm.name, task=t.name)


def _wrong(t, tf, how):
    """The task's waypoint targets with one mistake (see the parametrisation below)."""
    targets = waypoint_targets(t, tf)
    names = [w.name for w in t.waypoints]
    at = dict(zip(names, targets))
    out = []
    for name, tg in zip(names, targets):
        if how == "not flipped" and names.index(name) >= names.index("flip"):
            tg = Targets(tg.position, at["carry"].rotation, tg.gripper)
        elif how == "flipped where picked" and name == "flip":
            tg = Targets(at["lift"].position, tg.rotation, tg.gripper)
        elif how == "let go above the table" and name == "release":  # where it once was
            tg = Targets(tg.position + np.array([0.0, 0.0, 0.065]), tg.rotation, tg.gripper)
        elif how == "held high" and name in ("at the cup", "grasp"):
            # grasped 12 mm above the cup's middle (within the check): set down at the
            # planned tool pose, the cup hangs 12 mm higher, its rim 17 mm above the table
            tg = Targets(tg.position + np.array([0.0, 0.0, 0.012]), tg.rotation, tg.gripper)
        elif how == "poured over the shelf" and name in ("over the bowl", "pour"):
            tg = Targets(at["lift off the shelf"].position, tg.rotation, tg.gripper)
        elif how == "beside the hole" and name == "inserted":
            tg = Targets(tg.position + tf.R @ np.array([0.0, 0.01, 0.0]), tg.rotation,
                         tg.gripper)
        elif how == "not stirred" and name.startswith("stir "):
            continue
        elif how == "cut short" and name.startswith("cut "):
            tg = Targets(tg.position + np.array([0.0, 0.0, 0.02]), tg.rotation, tg.gripper)
        elif how == "off the head" and names.index(name) > names.index("above the head"):
            tg = at["above the head"]
        out.append(tg)
    return out


@pytest.mark.parametrize(("task", "how", "question"), [
    ("pick-and-place", "not flipped", "Cup flipped?"),
    ("pick-and-place", "flipped where picked", "Cup flipped?"),
    ("pick-and-place", "let go above the table", "Cup placed down?"),
    ("pick-and-place", "held high", "Cup placed down?"),
    ("pour", "poured over the shelf", "Cereal in bowl?"),
    ("peg-in-hole", "beside the hole", "Peg inserted in hole?"),
    ("stir", "not stirred", "Robot whisked?"),
    ("cut-food", "cut short", "Food cut?"),
    ("brush-hair", "off the head", "Brush contacted head?"),
])
@pytest.mark.parametrize("route", [True, False])
def test_each_tasks_success_check_fails_on_a_deliberately_wrong_trajectory(task, how, question,
                                                                          route):
    # route=False is the check of lifted demonstrations and policies: it skips the route's
    # via-points but judges every other waypoint whole, so a cup flipped back where it was
    # picked up is not flipped where it was to be placed
    arm = ROBOTS["xarm7"]
    t, tf = TASKS[task], TaskFrame(arm)
    ok, subgoals = check_success(t, arm, _through(t, arm, waypoint_targets(t, tf)), route)
    assert ok and all(subgoals.values()), subgoals  # the right trajectory passes
    wrong = _through(t, arm, _wrong(t, tf, how))
    ok, subgoals = check_success(t, arm, wrong, route)
    assert not ok and not subgoals[question], subgoals
    if how == "held high":  # the tool's release pose is right: the cup's height fails it
        loose = dataclasses.replace(t, waypoints=tuple(
            dataclasses.replace(w, rest=None) for w in t.waypoints))
        assert check_success(loose, arm, wrong, route)[1][question]

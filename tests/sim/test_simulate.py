"""The teleoperation simulator (issue 5)."""

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from ifrecon import load
from ifrecon.cli import main
from ifrecon.compare.metrics import active_dimensions
from ifrecon.robot.model import load_robot
from ifrecon.sim.simulate import check_success, run_protocol, simulate
from ifrecon.sim.tasks import TASKS

ROBOTS = {name: load_robot(name) for name in ("xarm7", "jaco2")}


@pytest.mark.parametrize("robot", sorted(ROBOTS))
@pytest.mark.parametrize("interface", ["sip-puff", "joystick"])
@pytest.mark.parametrize("task", sorted(TASKS))
def test_every_task_succeeds_under_both_interfaces_on_both_arms(task, interface, robot):
    arm = ROBOTS[robot]
    demo, fumble, _ = simulate(task, interface, arm, np.random.default_rng(0))
    assert fumble == ""
    ok, subgoals = check_success(TASKS[task], arm, demo)
    assert ok and all(subgoals.values()), subgoals
    # recorded poses are the forward kinematics of the recorded joints
    for k in np.linspace(0, len(demo) - 1, 25).astype(int):
        p, q = arm.fk(demo.joints[k])
        np.testing.assert_allclose(p, demo.position[k], atol=1e-9)
        assert abs(abs(np.dot(q, demo.orientation[k])) - 1.0) < 1e-9
    # the interface's limits: never more dimensions at once than one mode reaches
    counts = active_dimensions(demo).sum(axis=1)
    assert counts.max() <= (1 if interface == "sip-puff" else 2)
    # and the dimensions that move are the active mode's (a step across a mode switch may
    # belong to either side's mode); a fast rotation's tracking error can show as a few mm/s
    # of translation on an odd step (measured: 1 of 3533 in pour / joystick / xArm7)
    moving = active_dimensions(demo)
    allowed = demo.mask[1:, :6] | demo.mask[:-1, :6]
    assert (moving & ~allowed).any(axis=1).mean() <= 1e-3
    assert (arm.margins(demo.joints) >= 0).all()
    assert demo.clearance is not None and np.isfinite(demo.clearance).all()


def test_the_success_check_fails_on_fumbled_attempts():
    arm = ROBOTS["xarm7"]
    for fumble in ("offset", "drop", "abort"):
        demo, made, _ = simulate("pick-and-place", "sip-puff", arm, np.random.default_rng(3),
                                 fumble=fumble)
        assert made
        ok, subgoals = check_success(TASKS["pick-and-place"], arm, demo)
        assert not ok and not all(subgoals.values()), (fumble, made)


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


def test_demo_cli_prints_the_tables_and_writes_results(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    out = tmp_path / "res"
    assert main(["demo", "--tasks", "peg-in-hole", "--successes", "2", "--out", str(out),
                 "--workers", "1"]) == 0
    text = capsys.readouterr().out
    for title in ("Table 1", "Table 2", "Table 3", "Feasibility on xarm7"):
        assert title in text
    names = {p.name for p in out.iterdir()}
    assert {"results.json", "table1.csv", "metrics.csv", "figure4_heatmaps.png",
            "figure5_dimensions_over_time.png", "figure6_paths.png"} <= names
    assert (out / "figure4_heatmaps.png").stat().st_size > 10_000

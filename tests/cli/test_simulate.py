"""ifrecon.cli.simulate: which attempts become which files, the table and the JSON.

The simulator is replaced by a fixed protocol result here; a real run is in
tests/sim/test_simulate.py.
"""

import json

import pytest

import ifrecon.sim.simulate as sim
from ifrecon import load
from ifrecon.cli import main
from ifrecon.io.atomic import MARKER
from ifrecon.sim.simulate import Attempt, ProtocolResult
from tests.conftest import simple_demo


@pytest.fixture
def protocol(monkeypatch):
    """run_protocol gives: success, failure (drop), success, failure; records its arguments."""
    calls = []

    def fake(task, interface, robot, seed, *, successes, max_attempts, progress=None):
        calls.append((task, interface, robot, seed, successes, max_attempts))
        attempts = [Attempt(simple_demo(5 + k), k % 2 == 0,
                            {"Grasped?": True, "Placed?": k % 2 == 0},
                            "" if k % 2 == 0 else f"drop at waypoint {k}") for k in range(4)]
        return ProtocolResult(task, interface, robot, attempts)

    monkeypatch.setattr(sim, "run_protocol", fake)
    monkeypatch.setattr("ifrecon.cli.simulate.usable_cores", lambda: 1)  # the serial path
    return calls


def test_successes_are_numbered_demo_files_in_order(tmp_path, protocol, capsys):
    out = tmp_path / "demos"
    assert main(["simulate", "--task", "pour", "-n", "2", "-o", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "demo_0.csv", "demo_1.csv",
                                                     "scene.toml"]
    assert len(load(out / "demo_0.csv")) == 5 and len(load(out / "demo_1.csv")) == 7


def test_keep_failures_writes_them_named_by_attempt(tmp_path, protocol, capsys):
    out = tmp_path / "demos"
    assert main(["simulate", "--task", "pour", "-o", str(out), "--keep-failures"]) == 0
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "demo_0.csv", "demo_1.csv",
                                                     "failed_1.csv", "failed_3.csv",
                                                     "scene.toml"]
    assert len(load(out / "failed_3.csv")) == 8


def test_the_protocol_gets_four_attempts_per_demonstration(tmp_path, protocol, capsys):
    main(["simulate", "--task", "stir", "--interface", "joystick", "--robot", "jaco2", "-n",
          "3", "--seed", "9", "-o", str(tmp_path / "o")])
    assert protocol == [("stir", "joystick", "jaco2", 9, 3, 12)]


def test_the_table_lists_every_attempt(tmp_path, protocol, capsys):
    out = tmp_path / "demos"
    assert main(["simulate", "--task", "pour", "-o", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "pour / sip-puff / xarm7: 2 of 4 attempts succeeded"
    assert lines[3] == "0        yes      0.0       Grasped? ✓, Placed? ✓  -                   " \
        "demo_0.csv"
    assert lines[4] == "1        no       0.1       Grasped? ✓, Placed? ✗  drop at waypoint 1  -"
    assert lines[-1] == f"wrote {out}"


def test_json_gives_each_attempt_with_its_file(tmp_path, protocol, capsys):
    out = tmp_path / "demos"
    assert main(["simulate", "--task", "pour", "-o", str(out), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert (data["task"], data["output"]) == ("pour", str(out))
    assert [(a["attempt"], a["success"], a["file"], a["mistake"]) for a in data["attempts"]] == [
        (0, True, "demo_0.csv", None), (1, False, None, "drop at waypoint 1"),
        (2, True, "demo_1.csv", None), (3, False, None, "drop at waypoint 3")]
    assert data["attempts"][1]["subgoals"] == {"Grasped?": True, "Placed?": False}


def test_zero_demonstrations_are_refused_by_the_parser(tmp_path, protocol, capsys):
    with pytest.raises(SystemExit) as stop:
        main(["simulate", "--task", "pour", "-n", "0", "-o", str(tmp_path / "o")])
    assert stop.value.code == 2 and protocol == []


def test_the_output_is_claimed_before_simulating(tmp_path, protocol, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    assert main(["simulate", "--task", "pour", "-o", str(out), "--force"]) == 2
    assert protocol == [] and (out / "notes.txt").read_text() == "mine"


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    """A real ``simulate --task stir -n 1`` folder (with its scene.toml)."""
    pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")
    out = tmp_path_factory.mktemp("sim") / "stir"
    assert main(["simulate", "--task", "stir", "-n", "1", "-o", str(out)]) == 0
    return out


@pytest.mark.parametrize("name", ["pour", "brush-hair"])
def test_the_scene_file_holds_the_tasks_obstacles_in_the_robots_base_frame(tmp_path, protocol,
                                                                          capsys, name):
    from ifrecon.robot.scene import load_scene
    from ifrecon.sim.simulate import scene_of

    out = tmp_path / "demos"
    assert main(["simulate", "--task", name, "-n", "1", "-o", str(out), "--robot",
                 "jaco2"]) == 0
    assert load_scene(out / "scene.toml").obstacles == scene_of(name, "jaco2").obstacles
    assert load(out / "demo_0.csv").scene == "scene.toml"


@pytest.mark.slow  # out of the default run (issue 14: under 4 minutes); make test runs it
def test_the_demos_name_their_scene_and_reconstruct_uses_it(simulated, tmp_path, capsys):
    from ifrecon.robot.scene import load_scene, recorded_scene

    demo = load(simulated / "demo_0.csv")
    assert recorded_scene(demo) == simulated / "scene.toml"
    assert {o.name for o in load_scene(simulated / "scene.toml").obstacles} >= {
        "table", "bowl base", "bowl wall 0"}
    capsys.readouterr()
    # the recorded scene and the same file given with --scene: the same verdicts
    out = tmp_path / "auto.csv"
    auto = main(["reconstruct", str(simulated / "demo_0.csv"), "-o", str(out),
                 "--robot", "xarm7"])
    said = capsys.readouterr().out
    given = main(["reconstruct", str(simulated / "demo_0.csv"), "-o", str(tmp_path / "g.csv"),
                  "--robot", "xarm7", "--scene", str(simulated / "scene.toml")])
    assert auto == given and said.split("wrote")[0] == capsys.readouterr().out.split("wrote")[0]
    # the task's bowl is an obstacle of the check: its clearance is the bowl's, not the
    # table's (the stir is feasible in the 11.5 cm bowl, so no verdict names it)
    import json

    from ifrecon.robot.scene import Scene, format_scene

    def clearance(*scene):
        capsys.readouterr()
        main(["reconstruct", str(simulated / "demo_0.csv"), "-o", str(tmp_path / "j.csv"),
              "--robot", "xarm7", "--force", "--json", *scene])
        return json.loads(capsys.readouterr().out)["robot"]["lifted"]["min_clearance_m"]

    table = tmp_path / "table.toml"
    table.write_text(format_scene(Scene(tuple(
        o for o in load_scene(simulated / "scene.toml").obstacles if o.name == "table"))))
    assert clearance() < 0.02 < clearance("--scene", str(table))
    # the lifted file names the same scene, relative to its own folder
    assert recorded_scene(load(out)).resolve() == (simulated / "scene.toml").resolve()


def test_a_recorded_scene_that_is_gone_is_exit_2_naming_it(simulated, tmp_path, capsys):
    import shutil

    moved = tmp_path / "moved"
    moved.mkdir()
    shutil.copy(simulated / "demo_0.csv", moved / "demo_0.csv")
    assert main(["reconstruct", str(moved / "demo_0.csv"), "-o", str(tmp_path / "o.csv"),
                 "--robot", "xarm7"]) == 2
    err = capsys.readouterr().err
    assert "metadata scene: scene.toml" in err and "--scene FILE" in err
    assert main(["reconstruct", str(moved / "demo_0.csv"), "-o", str(tmp_path / "o.csv"),
                 "--robot", "xarm7", "--scene", str(simulated / "scene.toml")]) in (0, 3)

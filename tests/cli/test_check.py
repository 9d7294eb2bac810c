"""ifrecon.cli.check: ``ifrecon check IN… --robot R`` (verdicts are tested in tests/feasibility)."""

import json

from ifrecon import load, save
from ifrecon.cli import main
from ifrecon.io.atomic import MARKER


def test_the_text_report_names_robot_frame_and_solver(reachable, capsys):
    assert main(["check", str(reachable / "a.csv"), "--robot", "xarm7"]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first == "robot xarm7, frame tcp, solver active-set"  # the default


def test_one_input_as_json_is_one_report(reachable, capsys):
    assert main(["check", str(reachable / "a.csv"), "--robot", "xarm7", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert isinstance(data, dict) and data["feasible"] is True


def test_several_inputs_as_json_are_a_list_in_order(reachable, capsys):
    assert main(["check", str(reachable), "--robot", "xarm7", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [d["feasible"] for d in data] == [True, True]


def test_several_inputs_refuse_a_file_for_the_joints(reachable, tmp_path, capsys):
    out = tmp_path / "joints.csv"
    assert main(["check", str(reachable), "--robot", "xarm7", "--write-joints", str(out)]) == 2
    assert "several inputs, so --write-joints must name a directory" in capsys.readouterr().err
    assert not out.exists()


def test_several_inputs_write_their_joints_into_a_folder(reachable, tmp_path, capsys):
    out = tmp_path / "joints"
    assert main(["check", str(reachable), "--robot", "xarm7", "-o", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "a.csv", "b.csv"]
    demo = load(out / "b.csv")
    assert demo.joints is not None and demo.joints.shape == (50, 7)



def test_the_table_and_the_json_are_those_of_the_reports(reachable, capsys):
    from ifrecon.core.table import format_table
    from ifrecon.feasibility.check import check_feasibility, summary_table
    from ifrecon.io import load_trajectory

    reports = [check_feasibility(load_trajectory(reachable / f"{n}.csv"), "xarm7")
               for n in "ab"]
    assert main(["check", str(reachable), "--robot", "xarm7"]) == 0
    text = capsys.readouterr().out
    assert text.split("\n", 1)[1] == format_table(*summary_table(reports)) + "\n"
    assert main(["check", str(reachable), "--robot", "xarm7", "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == json.loads(
        json.dumps([r.to_dict() for r in reports]))


def test_the_joints_written_are_the_reports(reachable, tmp_path):
    from ifrecon.feasibility.check import check_feasibility
    from ifrecon.io import load_trajectory

    demo = load_trajectory(reachable / "a.csv", keep_all=True)
    save(check_feasibility(demo, "xarm7").with_joints(demo), tmp_path / "expected.csv")
    out = tmp_path / "written.csv"
    assert main(["check", str(reachable / "a.csv"), "--robot", "xarm7", "-o", str(out)]) == 0
    assert out.read_bytes() == (tmp_path / "expected.csv").read_bytes()

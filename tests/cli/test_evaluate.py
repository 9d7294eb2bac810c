"""ifrecon.cli.evaluate: what the command does around the learning evaluation.

The evaluation (simulate, lift, train, roll out every pair) is replaced by fakes that record
their arguments; the learning itself is tested in tests/learn.
"""

import json

import pytest

import ifrecon.learn.evaluate as evaluate
from ifrecon.cli import main
from ifrecon.learn.evaluate import LearnResult
from ifrecon.version import GENERATOR

RESULT = LearnResult("stir", "joystick", "raw", 5, mse=[0.5, 0.25], feasible=5)


@pytest.fixture
def fakes(monkeypatch):
    calls = {}

    def run_all(robot, tasks, seed, epochs, workers, progress):
        calls["run_all"] = (robot, tasks, seed, epochs, workers)
        return [RESULT]

    monkeypatch.setattr(evaluate, "run_all", run_all)
    monkeypatch.setattr(evaluate, "report", lambda results, robot: f"TABLE 4 of {robot}")
    return calls


def test_the_options_reach_the_evaluation(fakes, capsys):
    assert main(["evaluate", "--tasks", "stir", "pour", "--robot", "jaco2", "--epochs", "3",
                 "--seed", "2", "--workers", "1"]) == 0
    assert fakes["run_all"] == ("jaco2", ["stir", "pour"], 2, 3, 1)
    assert capsys.readouterr().out == "TABLE 4 of jaco2\n"


def test_json_prints_the_results_with_the_settings(fakes, capsys):
    assert main(["evaluate", "--tasks", "stir", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert (data["generator"], data["robot"], data["epochs"], data["seed"]) == \
        (GENERATOR, "xarm7", 20, 0)
    assert data["results"] == [{"task": "stir", "interface": "joystick", "lift": "raw",
                                "demos": 5, "mse": [0.5, 0.25], "checks": {},
                                "limit_row": None, "feasible": 5, "rollouts": [],
                                "held_out": True, "failures": [], "data": [],
                                "data_failures": []}]


def test_output_writes_the_same_json_to_a_file(tmp_path, fakes, capsys):
    out = tmp_path / "r.json"
    assert main(["evaluate", "--tasks", "stir", "-o", str(out), "--json"]) == 0
    assert json.loads(out.read_text()) == json.loads(capsys.readouterr().out)


def test_the_text_report_says_where_it_wrote(tmp_path, fakes, capsys):
    out = tmp_path / "r.json"
    assert main(["evaluate", "--tasks", "stir", "-o", str(out)]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == f"wrote {out}"


def test_an_earlier_results_file_is_replaced_only_with_force(tmp_path, fakes, capsys):
    out = tmp_path / "r.json"
    assert main(["evaluate", "--tasks", "stir", "-o", str(out)]) == 0
    assert main(["evaluate", "--tasks", "stir", "-o", str(out)]) == 2
    assert "pass --force" in capsys.readouterr().err
    assert main(["evaluate", "--tasks", "stir", "-o", str(out), "--force"]) == 0


def test_a_json_file_it_did_not_write_is_refused_before_any_work(tmp_path, fakes, capsys):
    out = tmp_path / "r.json"
    out.write_text('{"mine": 1}')
    assert main(["evaluate", "--tasks", "stir", "-o", str(out), "--force"]) == 2
    assert "run_all" not in fakes and out.read_text() == '{"mine": 1}'


def test_an_unknown_task_is_refused_before_any_work(fakes, capsys):
    assert main(["evaluate", "--tasks", "knit"]) == 2
    assert "parameter task='knit'" in capsys.readouterr().err
    assert "run_all" not in fakes


def test_json_file_stays_a_hidden_alias_of_output(tmp_path, fakes, capsys):
    out = tmp_path / "r.json"
    assert main(["evaluate", "--tasks", "stir", "--json-file", str(out)]) == 0
    assert json.loads(out.read_text())["generator"] == GENERATOR
    from ifrecon.cli import command_parsers

    assert "--json-file" not in command_parsers()["evaluate"].format_help()

"""ifrecon.cli.demo: what the command does around the evaluation (a real run is in tests/sim).

The evaluation itself (simulate, lift, check every pair) is replaced by fakes that record
their arguments and write one file each, so these tests see the command's own logic: the
arguments passed on, the atomic output folder and the paths it reports.
"""

import json
import sys
import types

import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

import ifrecon.sim.evaluation as evaluation
from ifrecon.cli import main
from ifrecon.io.atomic import MARKER


@pytest.fixture
def fakes(monkeypatch):
    calls = {}

    def run_all(robot, tasks, seed, out, workers, progress, successes):
        calls["run_all"] = (robot, tasks, seed, workers, successes)
        return ["result"]

    def report(results, robot):
        return f"TABLES of {results} on {robot}", {"robot": robot}

    def write_results(out, data, results):
        path = f"{out}/results.json"
        with open(path, "w") as f:
            json.dump(data, f)
        return [path]

    def write_figures(results, out):
        calls["figures"] = True
        path = f"{out}/figure.png"
        with open(path, "wb") as f:
            f.write(b"png")
        return [path]

    monkeypatch.setattr(evaluation, "run_all", run_all)
    monkeypatch.setattr(evaluation, "report", report)
    monkeypatch.setattr(evaluation, "write_results", write_results)
    figures = types.ModuleType("ifrecon.sim.figures")
    figures.write_figures = write_figures
    monkeypatch.setitem(sys.modules, "ifrecon.sim.figures", figures)
    return calls


def test_the_options_reach_the_evaluation(tmp_path, fakes, capsys):
    assert main(["demo", "--tasks", "stir", "pour", "--seed", "3", "--successes", "2",
                 "--workers", "1", "-o", str(tmp_path / "res")]) == 0
    assert fakes["run_all"] == ("xarm7", ["stir", "pour"], 3, 1, 2)


def test_all_six_tasks_in_the_papers_order_by_default(tmp_path, fakes, capsys):
    from ifrecon.sim.paper import TASK_ORDER

    assert main(["demo", "-o", str(tmp_path / "res")]) == 0
    assert fakes["run_all"][1] == list(TASK_ORDER)
    assert sorted(TASK_ORDER) == ["brush-hair", "cut-food", "peg-in-hole", "pick-and-place",
                                  "pour", "stir"]


def test_results_and_figures_land_in_the_output_folder(tmp_path, fakes, capsys):
    out = tmp_path / "res"
    assert main(["demo", "--tasks", "stir", "-o", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "figure.png", "results.json"]
    text = capsys.readouterr().out
    assert text.startswith("TABLES of ['result'] on xarm7\n")
    assert f"wrote {out / 'results.json'}, {out / 'figure.png'} and the demonstrations " \
           f"under {out / 'demos'}" in text


def test_no_figures_skips_them(tmp_path, fakes, capsys):
    out = tmp_path / "res"
    assert main(["demo", "--tasks", "stir", "-o", str(out), "--no-figures"]) == 0
    assert "figures" not in fakes
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "results.json"]


def test_json_names_the_files_in_the_output_folder_not_the_staging_one(tmp_path, fakes,
                                                                       capsys):
    out = tmp_path / "res"
    assert main(["demo", "--tasks", "stir", "-o", str(out), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["files"] == [str(out / "results.json"), str(out / "figure.png")]
    assert data["output"] == str(out) and data["robot"] == "xarm7" and data["seconds"] >= 0


def test_an_unknown_task_is_refused_before_any_work(tmp_path, fakes, capsys):
    out = tmp_path / "res"
    assert main(["demo", "--tasks", "knit", "-o", str(out)]) == 2
    assert "parameter task='knit': expected one of pick-and-place" in capsys.readouterr().err
    assert "run_all" not in fakes and not out.exists()


def test_an_earlier_output_is_replaced_only_with_force(tmp_path, fakes, capsys):
    out = tmp_path / "res"
    assert main(["demo", "--tasks", "stir", "-o", str(out), "--no-figures"]) == 0
    assert main(["demo", "--tasks", "stir", "-o", str(out)]) == 2
    assert "pass --force" in capsys.readouterr().err
    assert main(["demo", "--tasks", "stir", "-o", str(out), "--force"]) == 0
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "figure.png", "results.json"]

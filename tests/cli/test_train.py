"""ifrecon.cli.train: lifts, interface groups, policy files and notes (tiny real trainings).

Training with a robot and rollouts is in tests/learn/test_bc.py (slow).
"""

import json

import pytest

from ifrecon import save
from ifrecon.cli import main
from ifrecon.io.atomic import MARKER
from tests.conftest import simple_demo

FAST = ["--epochs", "1", "--augment", "0"]


@pytest.fixture
def folder(tmp_path):
    """Two sip/puff demonstrations and one joystick demonstration."""
    pytest.importorskip("torch", reason="the learn extra (torch) is not installed")
    folder = tmp_path / "in"
    save(simple_demo(60), folder / "a.csv")
    save(simple_demo(80), folder / "b.csv")
    save(simple_demo(70, interface="joystick"), folder / "c.csv")
    return folder


def test_without_a_robot_it_trains_raw_and_paper_per_interface(tmp_path, folder, capsys):
    out = tmp_path / "policies"
    assert main(["train", str(folder), *FAST, "--no-holdout", "-o", str(out), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [(r["interface"], r["lift"], r["demos"]) for r in data["results"]] == [
        ("sip-puff", "raw", 2), ("sip-puff", "paper", 2), ("joystick", "raw", 1),
        ("joystick", "paper", 1)]
    assert sorted(p.name for p in out.iterdir()) == [
        MARKER, "joystick_paper.pt", "joystick_raw.pt", "sip-puff_paper.pt", "sip-puff_raw.pt"]
    assert data["policies"] == [str(out / n) for n in ("sip-puff_raw.pt", "sip-puff_paper.pt",
                                                       "joystick_raw.pt", "joystick_paper.pt")]


def test_leave_one_out_scores_each_demo_of_a_group_of_two_or_more(folder, capsys):
    assert main(["train", str(folder), *FAST, "--lift", "raw", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    mse = {r["interface"]: r["mse"] for r in data["results"]}
    assert len(mse["sip-puff"]) == 2 and mse["joystick"] == []
    assert data["policies"] == []  # nothing written without -o


def test_no_holdout_skips_the_scores(folder, capsys):
    assert main(["train", str(folder), *FAST, "--lift", "raw", "--no-holdout", "--json"]) == 0
    assert [r["mse"] for r in json.loads(capsys.readouterr().out)["results"]] == [[], []]


def test_a_simulator_task_without_a_robot_notes_that_there_are_no_rollouts(folder, capsys):
    assert main(["train", str(folder / "a.csv"), *FAST, "--lift", "raw", "--task", "stir"]) == 0
    assert "--task stir without --robot: no rollouts" in capsys.readouterr().err


def test_nothing_readable_is_refused(tmp_path, capsys):
    folder = tmp_path / "in"
    folder.mkdir()
    (folder / "a.csv").write_text("time\n1\n")
    (folder / "b.csv").write_text("time\n1\n")
    assert main(["train", str(folder), *FAST]) == 2
    assert "expected at least one readable demonstration" in capsys.readouterr().err

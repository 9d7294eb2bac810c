"""The paper's evaluation on simulated data: the tables, their data and the files written."""

import csv
import json

import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from ifrecon.cli import main
from ifrecon.sim.evaluation import _ms, _pct, report, write_results


def test_mean_and_std_are_shown_as_the_tables_show_them():
    assert _ms([]) == "-"
    assert _ms([4.0]) == "4.0"
    assert _ms([1.0, 3.0]) == "2.0 ± 1.0"


def test_percent_change_is_of_the_means():
    assert _pct([8.0, 9.0], [10.0, 12.0]) == pytest.approx(100 * (8.5 - 11.0) / 11.0)
    assert _pct([1.0], []) == 0.0


def test_table1_lists_ours_beside_the_papers(results):
    text, data = report(results, "xarm7")
    assert "Table 1" in text and "3.5 ± 0.5" in text  # ours: 3 and 4
    assert "2.5 ± 0.5" in text  # the paper's sip/puff peg-in-hole
    assert data["table1"]["sip-puff/peg-in-hole"] == {"ours": [3, 4], "paper": (2.5, 0.5)}
    assert data["protocol"]["joystick/peg-in-hole"]["failures"] == ["offset at 'x'"]


def test_tables_2_and_3_give_the_change_from_raw(results):
    text, data = report(results, "xarm7")
    assert "Table 2 - joystick" in text and "Table 3 - sip-puff" in text
    assert "8.5 ± 0.5 (-22.7%)" in text  # reconstructed time: 8.5 s against raw 11 s
    assert "2.0 ± 0.5 (-20.0%)" in text  # reconstructed path: 2.0 m against raw 2.5 m
    assert data["tables23"]["joystick/peg-in-hole"]["time"]["raw"] == [10.0, 12.0]


def test_the_feasibility_table_counts_executable_demos(results):
    text, data = report(results, "jaco2")
    assert "Feasibility on jaco2" in text
    assert "1/2" in text and "5/1/2" in text
    assert "1 feasible, 1 joint limit" in text and "2 feasible" in text
    assert data["feasibility"]["sip-puff/peg-in-hole"]["verdicts"]["reconstructed"] == [
        "feasible", "joint limit"]
    assert data["feasibility"]["sip-puff/peg-in-hole"]["decisions"]["split"] == 1


def test_results_are_written_as_json_and_csv(tmp_path, results):
    _, data = report(results, "xarm7")
    paths = write_results(str(tmp_path), data, results)
    assert [p.name for p in paths] == ["results.json", "table1.csv", "metrics.csv"]
    written = json.loads((tmp_path / "results.json").read_text())
    assert written["robot"] == "xarm7" and len(written["pairs"]) == 2
    assert "figure" not in written["pairs"][0]
    rows = list(csv.DictReader((tmp_path / "table1.csv").open()))
    assert [(r["interface"], r["max_block_dimensions"]) for r in rows] == [
        ("joystick", "3"), ("joystick", "4"), ("sip-puff", "3"), ("sip-puff", "4")]
    metrics = list(csv.DictReader((tmp_path / "metrics.csv").open()))
    assert len(metrics) == 2 * 4 * 2  # pairs × datasets × demos
    recon = [m for m in metrics if m["dataset"] == "reconstructed"]
    assert [m["feasible"] for m in recon[:2]] == ["True", "False"]
    assert {m["feasible"] for m in metrics if m["dataset"] == "smoothed"} == {""}


@pytest.mark.slow  # out of the default run (issue 14: under 4 minutes); make test runs it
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

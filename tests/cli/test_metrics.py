"""ifrecon.cli.metrics: ``ifrecon metrics IN…``."""

import json

from ifrecon.cli import main


def test_metrics_table_and_json(demo_csv, capsys):
    assert main(["metrics", str(demo_csv), "--interface", "sip-puff"]) == 0
    text = capsys.readouterr().out
    assert "reconstructed" in text and "Table 1" in text
    assert main(["metrics", str(demo_csv), "--json", "--baseline", "savgol"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["summary"]["reconstructed"]["duration_s"]["change_pct"] < 0


def test_metrics_on_the_shipped_examples(capsys):
    from ifrecon.examples import example_paths

    assert main(["metrics", *map(str, example_paths())]) == 0
    out = capsys.readouterr().out
    assert "2 demonstration(s)" in out and "Table 1" in out


def test_json_lists_the_inputs_in_the_order_of_the_entries(tmp_path, capsys):
    from ifrecon import save
    from tests.conftest import simple_demo

    folder = tmp_path / "in"
    save(simple_demo(300), folder / "b.csv")
    save(simple_demo(200), folder / "a.npz")
    assert main(["metrics", str(folder), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["inputs"] == [str(folder / "a.npz"), str(folder / "b.csv")]
    assert data["errors"] == []


def test_a_folder_of_unreadable_files_prints_no_results_and_exits_2(tmp_path, capsys):
    folder = tmp_path / "in"
    folder.mkdir()
    (folder / "a.csv").write_text("time\n1\n")
    (folder / "b.csv").write_text("time\n1\n")
    assert main(["metrics", str(folder)]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert "0 of 2 files done; 2 bad" in err


def test_the_text_report_names_the_baseline(demo_csv, capsys):
    assert main(["metrics", str(demo_csv), "--baseline", "savgol"]) == 0
    assert capsys.readouterr().out.startswith("1 demonstration(s); smoothed = savgol\n")

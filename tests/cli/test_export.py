"""ifrecon.cli.export: the lift it picks, what it reports, and a batch with bad files.

What may be overwritten is in tests/test_data_safety.py; the formats in tests/learn.
"""

import json

import pytest

from ifrecon.cli import main


@pytest.fixture
def folder(two_demos_folder):
    return two_demos_folder


def _bad(path):
    path.write_text("time\n1\n")
    return path


def test_the_default_lift_without_a_robot_is_the_papers(tmp_path, folder, capsys):
    pytest.importorskip("h5py", reason="the learn extra (h5py) is not installed")
    out = tmp_path / "d.hdf5"
    assert main(["export", str(folder), "--format", "robomimic", "-o", str(out), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert (data["output"], data["format"], data["lift"]) == (str(out), "robomimic", "paper")
    assert (data["episodes"], data["feasible"], data["errors"]) == (2, None, [])


def test_the_raw_lift_keeps_every_sample_as_a_frame(tmp_path, folder, capsys):
    pytest.importorskip("h5py", reason="the learn extra (h5py) is not installed")
    out = tmp_path / "d.hdf5"
    assert main(["export", str(folder), "--format", "robomimic", "-o", str(out), "--lift",
                 "raw"]) == 0
    assert capsys.readouterr().out == f"wrote {out}: 2 episodes, 500 frames (raw lift)\n"


def test_nothing_readable_is_refused_and_nothing_written(tmp_path, capsys):
    folder = tmp_path / "in"
    folder.mkdir()
    _bad(folder / "a.csv")
    _bad(folder / "b.csv")
    out = tmp_path / "d.hdf5"
    assert main(["export", str(folder), "--format", "robomimic", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "no demonstration could be read; nothing exported" in err
    assert "0 of 2 files done; 2 bad" in err
    assert not out.exists()


def test_a_bad_file_is_reported_and_the_others_exported(tmp_path, folder, capsys):
    pytest.importorskip("h5py", reason="the learn extra (h5py) is not installed")
    bad = _bad(folder / "c.csv")
    out = tmp_path / "d.hdf5"
    assert main(["export", str(folder), "--format", "robomimic", "-o", str(out), "--json",
                 "--lift", "raw"]) == 2
    data = json.loads(capsys.readouterr().out)
    assert data["episodes"] == 2 and data["frames"] == 500
    assert [(e["input"], e["kind"]) for e in data["errors"]] == [(str(bad), "bad-input")]
    assert out.is_file()


def test_an_unknown_format_is_refused_by_the_parser(tmp_path, folder, capsys):
    with pytest.raises(SystemExit) as stop:
        main(["export", str(folder), "--format", "parquet", "-o", str(tmp_path / "o")])
    assert stop.value.code == 2
    assert "invalid choice: 'parquet'" in capsys.readouterr().err

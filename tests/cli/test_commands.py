import json
import subprocess
import sys

import numpy as np
import pytest

from ifrecon import load, save
from ifrecon.cli import main
from tests.conftest import simple_demo


@pytest.fixture
def demo_csv(tmp_path, pick_place):
    f = tmp_path / "in" / "pp.csv"
    save(pick_place, f)
    return f


def test_reconstruct_writes_a_lifted_file(tmp_path, demo_csv, capsys):
    out = tmp_path / "out.csv"
    assert main(["reconstruct", str(demo_csv), "-o", str(out), "--epsilon", "50"]) == 0
    lifted = load(out)
    assert lifted.is_lifted and len(lifted) < len(load(demo_csv))
    assert "Algorithm 2" in capsys.readouterr().out


def test_reconstruct_a_directory_as_json(tmp_path, demo_csv, capsys):
    save(simple_demo(300), demo_csv.parent / "b.npz")
    out = tmp_path / "out"
    assert main(["reconstruct", str(demo_csv.parent), "-o", str(out), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert len(data) == 2
    assert sorted(p.name for p in out.iterdir()) == [".ifrecon-output", "b.npz", "pp.csv"]


def test_metrics_table_and_json(demo_csv, capsys):
    assert main(["metrics", str(demo_csv), "--interface", "sip-puff"]) == 0
    text = capsys.readouterr().out
    assert "reconstructed" in text and "Table 1" in text
    assert main(["metrics", str(demo_csv), "--json", "--baseline", "savgol"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["summary"]["reconstructed"]["duration_s"]["change_pct"] < 0


def _write(path, text):
    path.write_text(text)
    return path


HEADER = "time,x,y,z,qx,qy,qz,qw,gripper,mode\n"


@pytest.mark.parametrize(
    ("body", "args", "message"),
    [
        (HEADER + "0,0,0,0,0,0,0,1,0,1\n0,0,0,0,0,0,0,1,0,1\n", [], "'time' row 1 (line 4)"),
        (HEADER + "0,0,0,0,0,0,0,1,0,1\n0.1,nan,0,0,0,0,0,1,0,1\n", [],
         "'x' row 1 (line 4): found nan"),
        ("time,x,y,z,qx,qy,qz,gripper,mode\n0,0,0,0,0,0,0,0,1\n", [], "no column 'qw'"),
        (HEADER + "0,0,0,0,0,0,0,0,0,1\n0.1,0,0,0,0,0,0,1,0,1\n", [], "'orientation' row 0"),
        (HEADER + "0,0,0,0,0,0,0,1,0,1\n0.1,0,0,0,0,0,0,1,0,9\n", [], "'mode' row 1"),
        (HEADER + "0,0,0,0,0,0,0,1,0,1\n0.1,0,0,0,0,0,0,1,0,1\n", ["--interface", "puff"],
         "unknown interface 'puff'"),
    ],
)
def test_bad_input_exits_2_with_a_message_naming_it(tmp_path, capsys, body, args, message):
    f = _write(tmp_path / "bad.csv", "# interface: sip-puff\n" + body)
    for command in (["reconstruct", str(f), "-o", str(tmp_path / "o.csv")], ["metrics", str(f)]):
        assert main(command + args) == 2
        err = capsys.readouterr().err
        assert message in err
        assert args or str(f) in err
    assert not (tmp_path / "o.csv").exists()


def test_missing_input_and_bad_parameter_exit_2(tmp_path, capsys):
    assert main(["metrics", str(tmp_path / "none.csv")]) == 2
    assert "no such file" in capsys.readouterr().err
    f = tmp_path / "d.csv"
    save(simple_demo(), f)
    assert main(["reconstruct", str(f), "-o", str(tmp_path / "o.csv"), "--epsilon", "0"]) == 2
    assert "epsilon" in capsys.readouterr().err


def test_internal_errors_exit_1(monkeypatch, tmp_path, capsys):
    import ifrecon.cli.reconstruct as cmd

    def boom(*a, **k):
        raise RuntimeError("kaboom")

    monkeypatch.setattr(cmd, "reconstruct", boom)
    f = tmp_path / "d.csv"
    save(simple_demo(), f)
    assert main(["reconstruct", str(f), "-o", str(tmp_path / "o.csv")]) == 1
    assert "internal error" in capsys.readouterr().err


def test_metrics_on_the_shipped_examples(capsys):
    from ifrecon.examples import example_paths

    assert main(["metrics", *map(str, example_paths())]) == 0
    out = capsys.readouterr().out
    assert "2 demonstration(s)" in out and "Table 1" in out


def test_console_script_is_installed():
    exe = __import__("shutil").which("ifrecon", path=str(__import__("pathlib").Path(
        sys.executable).parent))
    assert exe is not None
    r = subprocess.run([exe, "--version"], capture_output=True, text=True, check=False)
    assert r.returncode == 0 and "ifrecon" in r.stdout


def test_input_files_are_not_modified(tmp_path, demo_csv):
    before = demo_csv.read_bytes()
    main(["reconstruct", str(demo_csv), "-o", str(tmp_path / "o.npz")])
    assert demo_csv.read_bytes() == before
    assert np.isfinite(load(tmp_path / "o.npz").position).all()

"""ifrecon.cli (main): exit status 2 for bad input, 1 for internal errors; the console script.

The commands' own tests are in tests/cli/test_<command>.py.
"""

import subprocess
import sys

import pytest

from ifrecon import save
from ifrecon.cli import main
from tests.conftest import simple_demo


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


def test_console_script_is_installed():
    exe = __import__("shutil").which("ifrecon", path=str(__import__("pathlib").Path(
        sys.executable).parent))
    assert exe is not None
    r = subprocess.run([exe, "--version"], capture_output=True, text=True, check=False)
    assert r.returncode == 0 and "ifrecon" in r.stdout

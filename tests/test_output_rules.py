"""The output rules at their edges: symlinked inputs, failed batches, races, permissions."""

import os
import stat
import subprocess
import sys

import pytest

from ifrecon import save
from ifrecon.cli import main
from ifrecon.io.atomic import MARKER, atomic_write, remove_stale
from tests.conftest import simple_demo


@pytest.fixture
def demos(tmp_path, pick_place):
    folder = tmp_path / "demos"
    save(pick_place, folder / "a.csv")
    save(simple_demo(300), folder / "b.csv")
    return folder


def test_an_output_holding_an_input_through_a_symlink_is_refused(tmp_path, demos, capsys):
    lifted = tmp_path / "lifted"
    assert main(["reconstruct", str(demos), "-o", str(lifted)]) == 0
    curated = tmp_path / "curated"
    curated.mkdir()
    (curated / "p01.csv").symlink_to(lifted / "a.csv")
    before = (lifted / "a.csv").read_bytes()
    assert main(["reconstruct", str(curated), "-o", str(lifted), "--force"]) == 2
    assert "holds the input" in capsys.readouterr().err
    assert (curated / "p01.csv").read_bytes() == before


def test_a_batch_where_every_file_fails_leaves_the_earlier_output(tmp_path, demos, capsys):
    lifted = tmp_path / "lifted"
    assert main(["reconstruct", str(demos), "-o", str(lifted)]) == 0
    before = sorted(p.name for p in lifted.iterdir())
    assert main(["reconstruct", str(demos), "-o", str(lifted), "--force",
                 "--interface", str(tmp_path / "none.toml")]) == 2
    assert "nothing was written" in capsys.readouterr().err
    assert sorted(p.name for p in lifted.iterdir()) == before == [MARKER, "a.csv", "b.csv"]


def test_inputs_of_the_same_name_cannot_share_a_joints_folder(tmp_path, xarm, capsys):
    import numpy as np

    from tests.kinematics_helpers import demo_from_joints

    path = np.tile(xarm.home, (30, 1))
    path[:, 0] = np.linspace(0, 0.1, 30)
    for d in ("s1", "s2"):
        save(demo_from_joints(xarm, path), tmp_path / d / "p1.csv")
    assert main(["check", str(tmp_path / "s1" / "p1.csv"), str(tmp_path / "s2" / "p1.csv"),
                 "--robot", "xarm7", "-o", str(tmp_path / "j"), "--force"]) == 2
    assert "two inputs are named p1.csv" in capsys.readouterr().err
    assert not (tmp_path / "j").exists()


def test_an_undone_swap_is_an_existing_output_that_needs_force(tmp_path, demos, capsys):
    lifted = tmp_path / "lifted"
    assert main(["reconstruct", str(demos), "-o", str(lifted)]) == 0
    with atomic_write(tmp_path / "probe.txt") as f:  # this host's tag, from a real temporary
        tag = next(p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")).split("-")[1]
        f.write("")
    dead = int(subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                              capture_output=True, text=True, check=True).stdout)
    lifted.rename(tmp_path / f".lifted.ifrecon-{tag}-{dead}-old-abcd.tmpdir")
    inode = os.stat(tmp_path / f".lifted.ifrecon-{tag}-{dead}-old-abcd.tmpdir").st_ino
    assert main(["reconstruct", str(demos), "-o", str(lifted)]) == 2
    assert "pass --force" in capsys.readouterr().err
    assert lifted.stat().st_ino == inode  # the earlier output is back, untouched


def test_replacing_keeps_a_files_and_a_folders_permissions(tmp_path, demos):
    src = demos / "a.csv"
    out = tmp_path / "private.csv"
    assert main(["reconstruct", str(src), "-o", str(out)]) == 0
    out.chmod(0o600)
    assert main(["reconstruct", str(src), "-o", str(out), "--force"]) == 0
    assert stat.S_IMODE(out.stat().st_mode) == 0o600
    shared = tmp_path / "shared"
    shared.mkdir()
    shared.chmod(0o2770)
    assert main(["reconstruct", str(demos), "-o", str(shared)]) == 0
    assert stat.S_IMODE(shared.stat().st_mode) == 0o2770


def test_an_inline_comment_is_refused_whatever_else_the_file_holds(tmp_path, pick_place,
                                                                    capsys):
    base = tmp_path / "base.csv"
    save(pick_place, base)
    lines = base.read_text().splitlines()
    lines[5] += "  # operator sneezed"
    plain = tmp_path / "inline.csv"
    plain.write_text("\n".join(lines) + "\n")
    with_text = tmp_path / "inline_notes.csv"
    head = next(k for k, line in enumerate(lines) if not line.startswith("#"))
    noted = [line + (",notes" if k == head else (",ok" if k > head else ""))
             for k, line in enumerate(lines)]
    with_text.write_text("\n".join(noted) + "\n")
    messages = []
    for f in (plain, with_text):
        assert main(["metrics", str(f)]) == 2
        messages.append(capsys.readouterr().err.split(": field ", 1)[1])
    assert messages[0] == messages[1] and "(line 6)" in messages[0]


def test_a_temporary_name_with_an_impossible_pid_is_left_alone(tmp_path):
    target = tmp_path / "o.csv"
    odd = tmp_path / ".o.csv.ifrecon-00000000-99999999999999999999-x.tmp"
    odd.write_text("someone's")
    remove_stale(target)
    save(simple_demo(), target)
    assert odd.read_text() == "someone's"

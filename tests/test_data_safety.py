"""Nothing a user owns is destroyed; outputs never land on inputs; batches survive bad files."""

import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from ifrecon import load, save
from ifrecon.cli import main
from ifrecon.exceptions import OutputRefused
from ifrecon.io.atomic import MARKER
from ifrecon.io.ownership import claim_output, written_by_ifrecon
from tests.conftest import simple_demo


def snapshot(root: Path) -> dict[str, bytes]:
    """Every file under ``root`` (names relative to it) with its bytes."""
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file()}


def temporaries(root: Path) -> list[Path]:
    return [p for p in root.rglob("*") if ".ifrecon-" in p.name
            and p.name.endswith((".tmp", ".tmpdir"))]


@pytest.fixture
def demos(tmp_path, pick_place):
    folder = tmp_path / "demos"
    save(pick_place, folder / "a.csv")
    save(simple_demo(300), folder / "b.csv")
    return folder


@pytest.fixture
def foreign(tmp_path):
    """A folder of the user's that ifrecon did not write."""
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "notes.txt").write_text("study notes, only copy\n")
    return folder


# ------------------------------------------------------------- 1. outputs never destroy
def test_export_onto_a_folder_ifrecon_did_not_write_is_refused(tmp_path, demos, foreign,
                                                               capsys):
    before = snapshot(tmp_path)
    assert main(["export", str(demos), "--format", "lerobot", "-o", str(foreign)]) == 2
    err = capsys.readouterr().err
    assert str(foreign) in err and "not written by ifrecon" in err
    assert main(["export", str(demos), "--format", "lerobot", "-o", str(foreign),
                 "--force"]) == 2
    assert snapshot(tmp_path) == before


def test_export_onto_its_own_input_folder_is_refused(tmp_path, demos, capsys):
    before = snapshot(tmp_path)
    assert main(["export", str(demos), "--format", "lerobot", "-o", str(demos), "--force"]) == 2
    assert "is the input" in capsys.readouterr().err
    assert main(["export", str(demos), "--format", "lerobot", "-o",
                 str(demos / "sub")]) == 2
    assert "inside the input folder" in capsys.readouterr().err
    assert main(["export", str(demos / "a.csv"), "--format", "lerobot", "-o",
                 str(tmp_path), "--force"]) == 2
    assert "holds the input" in capsys.readouterr().err
    assert snapshot(tmp_path) == before


def test_export_onto_an_existing_file_is_refused_and_the_file_kept(tmp_path, demos, capsys):
    mine = tmp_path / "results.hdf5"
    mine.write_bytes(b"someone's data")
    assert main(["export", str(demos), "--format", "lerobot", "-o", str(mine)]) == 2
    assert "existing file" in capsys.readouterr().err
    assert main(["export", str(demos), "--format", "robomimic", "-o", str(mine),
                 "--force"]) == 2
    assert "not written by ifrecon" in capsys.readouterr().err
    assert mine.read_bytes() == b"someone's data"
    assert not (tmp_path / "results.hdf5.old").exists()


def test_an_earlier_output_is_replaced_only_with_force(tmp_path, demos, capsys):
    out = tmp_path / "lerobot"
    assert main(["export", str(demos), "--format", "lerobot", "-o", str(out)]) == 0
    assert (out / MARKER).is_file() and written_by_ifrecon(out)
    first = snapshot(out)
    assert main(["export", str(demos), "--format", "lerobot", "-o", str(out)]) == 2
    assert "pass --force" in capsys.readouterr().err
    assert snapshot(out) == first
    (out / "meta" / "tasks.parquet").unlink()  # a file of ifrecon's, gone: nothing to destroy
    assert main(["export", str(demos), "--format", "lerobot", "-o", str(out), "--force"]) == 0
    assert snapshot(out).keys() == first.keys()  # replaced as a whole, not merged into
    assert not temporaries(tmp_path)
    h5 = tmp_path / "d.hdf5"
    assert main(["export", str(demos), "--format", "robomimic", "-o", str(h5)]) == 0
    assert written_by_ifrecon(h5)
    assert main(["export", str(demos), "--format", "robomimic", "-o", str(h5)]) == 2
    assert main(["export", str(demos), "--format", "robomimic", "-o", str(h5), "--force"]) == 0


def test_an_empty_folder_is_a_free_output(tmp_path, demos):
    out = tmp_path / "empty"
    out.mkdir()
    assert main(["reconstruct", str(demos), "-o", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "a.csv", "b.csv"]


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_reconstruct_onto_its_input_is_refused(tmp_path, demos, capsys, suffix):
    src = tmp_path / f"x{suffix}"
    save(simple_demo(300), src)
    before = snapshot(tmp_path)
    for extra in ([], ["--force"]):
        assert main(["reconstruct", str(src), "-o", str(src), *extra]) == 2
        assert "is the input" in capsys.readouterr().err
        assert main(["reconstruct", str(demos), "-o", str(demos), *extra]) == 2
        assert main(["reconstruct", str(demos), "-o", str(demos / "lifted"), *extra]) == 2
    assert snapshot(tmp_path) == before


def test_a_user_file_is_never_replaced_by_reconstruct(tmp_path, demos, capsys):
    mine = tmp_path / "lifted.csv"
    mine.write_text("time,x\n0,1\n")
    assert main(["reconstruct", str(demos / "a.csv"), "-o", str(mine), "--force"]) == 2
    assert "not written by ifrecon" in capsys.readouterr().err
    assert mine.read_text() == "time,x\n0,1\n"
    ours = tmp_path / "ours.csv"
    assert main(["reconstruct", str(demos / "a.csv"), "-o", str(ours)]) == 0
    assert main(["reconstruct", str(demos / "a.csv"), "-o", str(ours)]) == 2
    assert "pass --force" in capsys.readouterr().err
    assert main(["reconstruct", str(demos / "a.csv"), "-o", str(ours), "--force"]) == 0


def test_check_write_joints_onto_its_input_is_refused(tmp_path, xarm, capsys):
    from tests.kinematics_helpers import demo_from_joints

    src = tmp_path / "x.csv"
    path = np.tile(xarm.home, (50, 1))
    path[:, 0] = np.linspace(0, 0.2, 50)
    save(demo_from_joints(xarm, path), src)
    before = src.read_bytes()
    assert main(["check", str(src), "--robot", "xarm7", "--write-joints", str(src),
                 "--force"]) == 2
    assert "is the input" in capsys.readouterr().err
    assert src.read_bytes() == before


def test_view_html_onto_its_input_is_refused(tmp_path, capsys):
    src = tmp_path / "x.csv"
    save(simple_demo(300), src)
    before = src.read_bytes()
    assert main(["view", str(src), "--robot", "xarm7", "--html", str(src), "--force"]) == 2
    assert "is the input" in capsys.readouterr().err
    assert src.read_bytes() == before


def test_export_robomimic_onto_its_input_is_refused(tmp_path, capsys):
    src = tmp_path / "x.csv"
    save(simple_demo(300), src)
    before = src.read_bytes()
    assert main(["export", str(src), "--format", "robomimic", "-o", str(src), "--force"]) == 2
    assert src.read_bytes() == before


def test_simulate_onto_a_file_or_a_user_folder_is_refused(tmp_path, foreign, capsys):
    f = tmp_path / "f.csv"
    f.write_text("mine")
    for out in (f, foreign):
        assert main(["simulate", "--task", "pick-and-place", "--interface", "sip-puff",
                     "-n", "1", "--out", str(out)]) == 2
        assert str(out) in capsys.readouterr().err
    assert f.read_text() == "mine" and snapshot(foreign) == {"notes.txt":
                                                             b"study notes, only copy\n"}


def test_library_save_and_exports_follow_the_same_rules(tmp_path, pick_place):
    out = tmp_path / "d.csv"
    save(pick_place, out)
    with pytest.raises(OutputRefused, match="overwrite=True"):
        save(pick_place, out)
    save(pick_place, out, overwrite=True)
    loaded = load(out)
    with pytest.raises(OutputRefused, match="is the input"):
        save(loaded, out, overwrite=True)  # the file it was read from
    foreign = tmp_path / "f.csv"
    foreign.write_text("not ours")
    with pytest.raises(OutputRefused, match="not written by ifrecon"):
        save(pick_place, foreign, overwrite=True)
    (tmp_path / "dir.csv").mkdir()
    with pytest.raises(OutputRefused, match="existing folder"):
        save(pick_place, tmp_path / "dir.csv", overwrite=True)


# ------------------------------------------------------------- 2. batches survive bad files
def _bad_file(folder: Path) -> Path:
    bad = folder / "c_bad.csv"
    bad.write_text("# interface: sip-puff\ntime,x,y,z,qx,qy,qz,qw,gripper,mode\n"
                   "0,0,0,0,0,0,0,1,0,1\n0.01,oops,0,0,0,0,0,1,0,1\n")
    return bad


def test_reconstruct_a_folder_processes_every_good_file(tmp_path, demos, capsys):
    bad = _bad_file(demos)
    save(simple_demo(200), demos / "d.csv")  # after the bad one, in name order
    out = tmp_path / "out"
    assert main(["reconstruct", str(demos), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"{bad}: field 'x' row 1 (line 4)" in err and "3 of 4 files done; 1 bad" in err
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "a.csv", "b.csv", "d.csv"]
    assert main(["reconstruct", str(demos), "-o", str(tmp_path / "out2"), "--json"]) == 2
    entries = json.loads(capsys.readouterr().out)
    errors = [e for e in entries if "error" in e]
    assert len(entries) == 4 and errors == [{"input": str(bad), "error": errors[0]["error"],
                                             "kind": "bad-input"}]


def test_fail_fast_stops_at_the_first_bad_file(tmp_path, demos, capsys):
    _bad_file(demos)
    out = tmp_path / "out"
    assert main(["reconstruct", str(demos), "-o", str(out), "--fail-fast"]) == 2
    assert not out.exists() and not temporaries(tmp_path)


def test_metrics_of_a_folder_with_a_bad_file(demos, capsys):
    _bad_file(demos)
    assert main(["metrics", str(demos)]) == 2
    out, err = capsys.readouterr()
    assert "2 demonstration(s)" in out and "c_bad.csv" in err


def test_check_a_folder_with_a_bad_file_checks_the_rest(tmp_path, xarm, capsys):
    from tests.kinematics_helpers import demo_from_joints

    folder = tmp_path / "in"
    path = np.tile(xarm.home, (50, 1))
    path[:, 0] = np.linspace(0, 0.2, 50)
    save(demo_from_joints(xarm, path), folder / "a.csv")
    save(demo_from_joints(xarm, path[::-1].copy()), folder / "d.csv")
    _bad_file(folder)
    assert main(["check", str(folder), "--robot", "xarm7", "--json"]) == 2
    data = json.loads(capsys.readouterr().out)
    assert [d.get("feasible") for d in data] == [True, True, None]
    assert data[2]["input"].endswith("c_bad.csv")


# ------------------------------------------------------------- 3. temporaries are cleaned
def test_sigterm_during_a_write_removes_the_temporary(tmp_path):
    src = tmp_path / "x.csv"
    save(simple_demo(3000), src)
    out = tmp_path / "o.csv"
    script = textwrap.dedent(f"""
        import os, signal, sys
        import ifrecon.io.csv_format as fmt
        from ifrecon.cli import main
        real = fmt._floats
        def slow(a):
            os.kill(os.getpid(), signal.SIGTERM)   # arrives while the file is half written
            return real(a)
        fmt._floats = slow
        sys.exit(main(["reconstruct", {str(src)!r}, "-o", {str(out)!r}]))
    """)
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                       timeout=120, check=False)
    assert r.returncode == 143, r.stderr
    assert "Traceback" not in r.stderr
    assert not out.exists() and not temporaries(tmp_path)


# ------------------------------------------------------------- 4. every bad input is exit 2
def test_output_under_an_unwritable_place_is_exit_2(tmp_path, capsys):
    src = tmp_path / "x.csv"
    save(simple_demo(300), src)
    assert main(["reconstruct", str(src), "-o", "/proc/ifrecon/o.csv"]) == 2
    assert "/proc/ifrecon/o.csv" in capsys.readouterr().err
    (tmp_path / "dir.csv").mkdir()
    assert main(["reconstruct", str(src), "-o", str(tmp_path / "dir.csv")]) == 2
    assert "existing folder" in capsys.readouterr().err


def test_a_closed_pipe_ends_quietly(tmp_path):
    src = tmp_path / "x.csv"
    save(simple_demo(300), src)
    read, write = os.pipe()
    os.close(read)  # the reader is gone before the first line is written (``| head -0``)
    r = subprocess.run([sys.executable, "-c", "from ifrecon.cli import entry_point; "
                        "entry_point()", "metrics", str(src)],
                       stdout=write, stderr=subprocess.PIPE, timeout=60, check=False)
    os.close(write)
    assert r.returncode == 141
    assert r.stderr == b""


def test_messages_print_plain_numbers(tmp_path, capsys):
    f = tmp_path / "t.csv"
    f.write_text("# interface: sip-puff\ntime,x,y,z,qx,qy,qz,qw,gripper,mode\n"
                 "0.5,0,0,0,0,0,0,1,0,1\n0.25,0,0,0,0,0,0,1,0,1\n")
    assert main(["metrics", str(f)]) == 2
    err = capsys.readouterr().err
    assert "np.float64" not in err and "0.25 after 0.5" in err


def test_a_byte_order_mark_is_accepted(tmp_path, pick_place):
    f = tmp_path / "bom.csv"
    save(pick_place, tmp_path / "plain.csv")
    f.write_bytes(b"\xef\xbb\xbf" + (tmp_path / "plain.csv").read_bytes())
    assert load(f).equals(pick_place)


def test_thousands_of_unknown_columns_make_a_short_warning(tmp_path, capsys):
    base = tmp_path / "b.csv"
    save(simple_demo(20), base)
    lines = base.read_text().splitlines()
    extra = [f"extra{k}" for k in range(5000)]
    body = [lines[0], lines[1], lines[2] + "," + ",".join(extra)]
    body += [line + "," + ",".join(["1"] * len(extra)) for line in lines[3:]]
    f = tmp_path / "wide.csv"
    f.write_text("\n".join(body) + "\n")
    assert main(["metrics", str(f)]) == 0
    err = capsys.readouterr().err
    assert "… and 4992 more" in err and len(err) < 2000


@pytest.mark.parametrize(("content", "message"), [
    (b"", "an empty file"),
    (b"\x93NUMPY\x01\x00v\x00{'descr': '<f8', 'fortran_order': False, 'shape': (3,), }" +
     b" " * 50 + b"\n" + b"\0" * 24, "a single .npy array"),
    (b"PK\x03\x04garbage", "damaged or foreign archive"),
])
def test_npz_files_that_are_not_archives(tmp_path, capsys, content, message):
    f = tmp_path / "x.npz"
    f.write_bytes(content)
    assert main(["metrics", str(f)]) == 2
    err = capsys.readouterr().err
    assert message in err and str(f) in err


def _npz(path: Path, **replace: np.ndarray) -> Path:
    demo = simple_demo(10)
    save(demo, path)
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    arrays.update(replace)
    np.savez(path, **arrays)
    return path


def test_npz_meta_must_be_a_json_object(tmp_path, capsys):
    f = _npz(tmp_path / "x.npz", meta=np.array("[1, 2]"))
    assert main(["metrics", str(f)]) == 2
    assert "field 'meta': found JSON list; expected a JSON object" in capsys.readouterr().err


@pytest.mark.parametrize("bad", [
    np.array([1 + 2j] * 10), np.array(["a"] * 10), np.zeros(10, dtype=[("a", "f8")]),
    np.array(["2020-01-01"] * 10, dtype="datetime64[D]"),
])
def test_npz_arrays_of_the_wrong_kind_are_refused(tmp_path, capsys, bad):
    f = _npz(tmp_path / "x.npz", gripper=bad)
    assert main(["metrics", str(f)]) == 2
    assert "field 'gripper'" in capsys.readouterr().err


def test_npz_object_arrays_are_refused_without_unpickling(tmp_path, capsys):
    import zipfile

    f = _npz(tmp_path / "x.npz")
    with zipfile.ZipFile(f, "a") as z, z.open("joints.npy", "w") as member:
        np.lib.format.write_array(member, np.array([object()] * 10), allow_pickle=True)
    assert main(["metrics", str(f)]) == 2
    assert "field 'joints': found an array of dtype object" in capsys.readouterr().err


def test_npz_header_that_declares_more_data_than_the_file_holds(tmp_path, capsys):
    import io
    import zipfile

    f = _npz(tmp_path / "x.npz")
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": "<f8", "fortran_order": False,
                                               "shape": (10**12,)})
    buf.write(b"\0" * 80)
    with zipfile.ZipFile(f, "a") as z:
        z.writestr("clearance.npy", buf.getvalue())
    assert main(["metrics", str(f)]) == 2
    assert "(1000000000000,)" in capsys.readouterr().err


# ------------------------------------------------------------- 5. metadata is data
def _with_interface_line(tmp_path: Path, value: str) -> Path:
    src = tmp_path / "base.csv"
    save(simple_demo(200), src)
    lines = src.read_text().splitlines(keepends=True)
    f = tmp_path / "data" / "d.csv"
    f.parent.mkdir(exist_ok=True)
    f.write_text("".join(f"# interface: {value}\n" if line.startswith("# interface")
                         else line for line in lines))
    return f


HEAD_ARRAY = 'modes = [["vx", "vy"], ["vz"], ["wx", "wy", "wz"], ["g"]]\n'


def test_a_metadata_interface_file_is_read_beside_the_csv(tmp_path, monkeypatch):
    f = _with_interface_line(tmp_path, "head.toml")
    (f.parent / "head.toml").write_text(HEAD_ARRAY)
    monkeypatch.chdir(tmp_path)
    assert load(f).interface.name == "head"


def test_a_metadata_interface_never_resolves_from_the_working_directory(tmp_path, monkeypatch,
                                                                         capsys):
    f = _with_interface_line(tmp_path, "head.toml")
    (tmp_path / "head.toml").write_text(HEAD_ARRAY)  # in the cwd, not beside the file
    monkeypatch.chdir(tmp_path)
    assert main(["metrics", str(f)]) == 2
    err = capsys.readouterr().err
    assert f"{f}: line 2: '# interface: head.toml'" in err and "unknown interface" in err
    assert main(["metrics", str(f), "--interface", "head.toml"]) == 0


@pytest.mark.parametrize("value", ["/etc/passwd", "../head.toml"])
def test_a_metadata_interface_may_not_leave_the_csv_folder(tmp_path, capsys, value):
    f = _with_interface_line(tmp_path, value)
    (tmp_path / "head.toml").write_text(HEAD_ARRAY)
    assert main(["metrics", str(f)]) == 2
    assert "must lie in that file's folder" in capsys.readouterr().err


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_a_lifted_output_of_a_custom_interface_reads_back_anywhere(tmp_path, suffix):
    f = _with_interface_line(tmp_path, "head.toml")
    (f.parent / "head.toml").write_text(HEAD_ARRAY)
    out = tmp_path / f"elsewhere/lifted{suffix}"
    assert main(["reconstruct", str(f), "-o", str(out)]) == 0
    (f.parent / "head.toml").unlink()
    back = load(out)
    assert back.interface.name == "head" and back.interface.modes[0] == ("vx", "vy")


def test_unknown_and_duplicate_metadata_keys_warn(tmp_path):
    from ifrecon.io import MetadataWarning

    f = _with_interface_line(tmp_path, "sip-puff")
    f.write_text("# colour: blue\n# robot: a\n# robot: b\n" + f.read_text())
    with pytest.warns(MetadataWarning) as record:
        demo = load(f)
    text = " ".join(str(w.message) for w in record)
    assert "colour" in text and "robot" in text and demo.robot == "b"


def test_an_interface_with_a_dimension_in_two_modes_is_refused(tmp_path, capsys):
    f = tmp_path / "dup.toml"
    f.write_text('modes = [["vx", "vy"], ["vy"]]\n')
    src = tmp_path / "x.csv"
    save(simple_demo(), src)
    assert main(["metrics", str(src), "--interface", str(f)]) == 2
    assert "'vy' is in mode 1 and mode 2" in capsys.readouterr().err


# ------------------------------------------------------------- 7. memory
def test_reading_a_csv_peaks_under_three_times_its_size(tmp_path):
    import tracemalloc

    from ifrecon.sim.synthetic import PICK_AND_PLACE, staircase

    demo = staircase(PICK_AND_PLACE * 10, "sip-puff")
    f = tmp_path / "long.csv"
    save(demo, f)
    size = f.stat().st_size
    tracemalloc.start()
    load(f)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert size > 2_000_000
    assert peak < 3 * size, (peak, size)


# ------------------------------------------------------------- every README command
def _commands(src: Path, folder: Path, out: Path) -> list[list[str]]:
    """Every writing command of the README, its output pointed at ``out``."""
    return [
        ["reconstruct", str(src), "-o", str(out)],
        ["reconstruct", str(folder), "-o", str(out)],
        ["check", str(src), "--robot", "xarm7", "--write-joints", str(out)],
        ["check", str(folder), "--robot", "xarm7", "--write-joints", str(out)],
        ["view", str(src), "--robot", "xarm7", "--html", str(out)],
        ["export", str(folder), "--format", "lerobot", "-o", str(out)],
        ["export", str(src), "--format", "robomimic", "-o", str(out)],
        ["train", str(folder), "--out", str(out), "--epochs", "1"],
        ["simulate", "--task", "pour", "--interface", "joystick", "-n", "1", "--out", str(out)],
        ["demo", "--tasks", "pour", "--out", str(out)],
        ["evaluate", "--tasks", "pour", "-o", str(out)],
    ]


@pytest.mark.parametrize("force", [False, True])
def test_no_readme_command_writes_onto_its_input_or_a_user_folder(tmp_path, demos, foreign,
                                                                  capsys, force):
    src = demos / "a.csv"
    mine = foreign / "notes.txt"
    before = snapshot(tmp_path)
    flag = ["--force"] if force else []
    for out in (src, demos, foreign, mine):
        for command in _commands(src, demos, out):
            status = main(command + flag)
            err = capsys.readouterr().err
            assert status == 2, (command, err)
            assert "Traceback" not in err and str(out) in err, (command, err)
            assert snapshot(tmp_path) == before, command
    assert not temporaries(tmp_path)


def test_force_never_destroys_a_file_the_user_added_to_an_earlier_output(tmp_path, demos,
                                                                          capsys):
    out = tmp_path / "lifted"
    assert main(["reconstruct", str(demos), "-o", str(out)]) == 0
    (out / "my_notes.txt").write_text("the only copy")
    assert main(["reconstruct", str(demos), "-o", str(out), "--force"]) == 2
    err = capsys.readouterr().err
    assert "my_notes.txt" in err and "did not write" in err
    assert (out / "my_notes.txt").read_text() == "the only copy"


def test_force_never_destroys_a_users_edit_of_an_earlier_output(tmp_path, demos, capsys):
    out = tmp_path / "lifted"
    assert main(["reconstruct", str(demos), "-o", str(out)]) == 0
    edited = out / "a.csv"
    edited.write_text(edited.read_text() + "\n")  # hand-corrected since
    before = snapshot(out)
    assert main(["reconstruct", str(demos), "-o", str(out), "--force"]) == 2
    assert "a.csv" in capsys.readouterr().err
    assert snapshot(out) == before
    edited.unlink()  # with the edit gone, what is left is ifrecon's again
    assert main(["reconstruct", str(demos), "-o", str(out), "--force"]) == 0


# ------------------------------------------------------------- found by the hostile pass
def test_names_of_built_ins_are_not_inputs(tmp_path, monkeypatch, demos):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "joystick"
    assert main(["reconstruct", str(demos), "-o", str(out), "--interface", "sip-puff"]) == 0
    claim_output(tmp_path / "sip-puff", inputs=[], folder=True)  # no file of that name


def test_a_read_only_place_is_refused_before_any_work(tmp_path, demos, capsys):
    place = tmp_path / "ro"
    place.mkdir()
    place.chmod(0o500)
    try:
        if os.access(place, os.W_OK):
            pytest.skip("running as a user who may write anywhere (root)")
        assert main(["reconstruct", str(demos), "-o", str(place / "out")]) == 2
        assert "no permission to write" in capsys.readouterr().err
    finally:
        place.chmod(0o700)


def test_an_unwritable_place_is_refused_before_the_work_even_for_root(tmp_path, demos, capsys,
                                                                     monkeypatch):
    import ifrecon.io.ownership as ownership

    calls = []

    def no_write(path, mode):  # what a user without write permission there sees
        calls.append(path)
        return False

    monkeypatch.setattr(ownership.os, "access", no_write)
    assert main(["reconstruct", str(demos), "-o", str(tmp_path / "new" / "out")]) == 2
    assert "no permission to write in" in capsys.readouterr().err
    assert calls == [tmp_path] and not (tmp_path / "new").exists()


def test_a_closed_pipe_during_a_folder_batch_is_quiet_and_leaves_nothing(tmp_path, demos):
    out = tmp_path / "out"
    read, write = os.pipe()
    os.close(read)
    r = subprocess.run([sys.executable, "-c", "from ifrecon.cli import entry_point; "
                        "entry_point()", "reconstruct", str(demos), "-o", str(out)],
                       stdout=write, stderr=subprocess.PIPE, timeout=120, check=False)
    os.close(write)
    assert r.returncode == 141 and b"internal error" not in r.stderr
    assert not out.exists() and not temporaries(tmp_path)


def test_errors_raised_in_worker_processes_reach_the_user(capsys):
    assert main(["evaluate", "--tasks", "pour", "--robot", "nope", "--epochs", "1"]) == 2
    err = capsys.readouterr().err
    assert "unknown robot 'nope'" in err and "Traceback" not in err


def test_library_errors_survive_pickling():
    import pickle

    from ifrecon.exceptions import BadDemonstration, RobotNotFound

    for err in (RobotNotFound("x", ["xarm7"]), BadDemonstration("time", 3, "a", "b", "f.csv", 5)):
        back = pickle.loads(pickle.dumps(err))
        assert type(back) is type(err) and str(back) == str(err)


def test_sigterm_stops_a_pool_of_workers_at_once(tmp_path):
    import time

    # every task: a run long enough to be stopped however fast the machine (pour and stir
    # alone finished within 8 s once the IK step was compiled C)
    proc = subprocess.Popen([sys.executable, "-c", "from ifrecon.cli import entry_point; "
                             "entry_point()", "demo", "-o", str(tmp_path / "d"),
                             "--no-figures"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    children = Path(f"/proc/{proc.pid}/task/{proc.pid}/children")
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None and not (
            children.exists() and children.read_text().split()):
        time.sleep(0.1)  # until the pool's workers exist
    time.sleep(1.0)  # and are simulating
    assert proc.poll() is None, "the demo ended before it could be stopped"
    proc.send_signal(signal.SIGTERM)
    started = time.monotonic()
    assert proc.wait(timeout=30) == 143
    assert time.monotonic() - started < 10
    assert not (tmp_path / "d").exists() and not temporaries(tmp_path)


def test_npz_decompression_bomb_is_refused_before_it_is_allocated(tmp_path, capsys):
    import tracemalloc
    import zipfile

    f = _npz(tmp_path / "x.npz")
    with zipfile.ZipFile(f, "a", compression=zipfile.ZIP_DEFLATED) as z, \
            z.open("joints.npy", "w", force_zip64=True) as member:
        np.lib.format.write_array_header_1_0(
            member, {"descr": "<f8", "fortran_order": False, "shape": (10, 5_242_880)})
        block = bytes(1 << 20)
        for _ in range(400):  # 400 MiB of zeros, some 400 kB compressed: over 64× the file
            member.write(block)
    assert f.stat().st_size < 10_000_000
    tracemalloc.start()
    assert main(["metrics", str(f)]) == 2
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert "decompression bomb" in capsys.readouterr().err and peak < 200_000_000

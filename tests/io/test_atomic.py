"""ifrecon/io/atomic.py: atomic files and folders, stale temporaries, the ownership marker."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from ifrecon import save
from ifrecon.exceptions import OutputRefused
from ifrecon.io.atomic import (
    MARKER,
    STALE_FOREIGN_AGE,
    atomic_directory,
    atomic_write,
    deferred_signals,
    foreign_entries,
    remove_stale,
)
from tests.conftest import simple_demo


def test_atomic_write_leaves_no_temporary_and_keeps_old_file_on_error(tmp_path):
    f = tmp_path / "d.csv"
    save(simple_demo(), f)
    before = f.read_bytes()

    class Boom(Exception):
        pass

    from ifrecon.io.atomic import atomic_write

    with pytest.raises(Boom), atomic_write(f) as handle:
        handle.write("partial")
        raise Boom
    assert f.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.csv"]


def test_stale_temporaries_of_dead_processes_are_removed_on_the_next_write(tmp_path):
    target = tmp_path / "o.csv"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)
    pid = int(dead.stdout)
    tag = next(iter(temporaries_tag(tmp_path)))  # this host's tag, from a real temporary
    save(simple_demo(), target)
    stale = tmp_path / f".o.csv.ifrecon-{tag}-{pid}-abc.tmp"
    live = tmp_path / f".o.csv.ifrecon-{tag}-{os.getppid()}-abc.tmp"
    other = tmp_path / f".other.csv.ifrecon-{tag}-{pid}-abc.tmp"
    unmarked = tmp_path / f".o.csv.ifrecon-{tag}-{pid}-xyz.tmpdir"
    for p in (stale, live, other):
        p.write_text("partial")
    unmarked.mkdir()
    (unmarked / "user.txt").write_text("keep")
    save(simple_demo(), target, overwrite=True)
    assert not stale.exists()
    assert live.exists() and other.exists() and (unmarked / "user.txt").exists()


def test_an_interrupted_folder_swap_is_undone(tmp_path):
    out = tmp_path / "out"
    with atomic_directory(out, "test") as stage:
        (stage / "v1.txt").write_text("1")
    dead = int(subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                              capture_output=True, text=True, check=True).stdout)
    tag = next(iter(temporaries_tag(tmp_path)))
    aside = tmp_path / f".out.ifrecon-{tag}-{dead}-old-q.tmpdir"
    out.rename(aside)  # as if killed between setting the old output aside and the rename
    remove_stale(out)
    assert (out / "v1.txt").read_text() == "1" and not aside.exists()


def temporaries_tag(folder: Path) -> set[str]:
    with atomic_write(folder / "probe.txt") as f:
        tags = {p.name.split("-")[1] for p in folder.iterdir() if p.name.endswith(".tmp")}
        f.write("")
    (folder / "probe.txt").unlink()
    return tags


def test_a_kill_during_the_old_folders_removal_is_finished_by_the_next_write(tmp_path):
    out = tmp_path / "out"
    with atomic_directory(out, "test") as stage:  # the new output is in place ...
        (stage / "new.txt").write_text("new")
    with atomic_directory(tmp_path / "old", "test") as stage:
        for k in range(40):
            (stage / f"f{k}.txt").write_text(str(k))
    dead = int(subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                              capture_output=True, text=True, check=True).stdout)
    tag = next(iter(temporaries_tag(tmp_path)))
    aside = tmp_path / f".out.ifrecon-{tag}-{dead}-old-q.tmpdir"
    (tmp_path / "old").rename(aside)
    for k in range(25):  # ... and the old one was half removed when the process died
        (aside / f"f{k}.txt").unlink()
    remove_stale(out)
    assert not aside.exists() and (out / "new.txt").exists()


# ------------------------------------------------------------- atomic_write
def test_atomic_write_refuses_a_folder_path(tmp_path):
    (tmp_path / "d.csv").mkdir()
    with pytest.raises(OutputRefused, match="is a folder"), atomic_write(tmp_path / "d.csv"):
        pass
    assert list((tmp_path / "d.csv").iterdir()) == []


def test_atomic_write_gives_the_file_the_permissions_open_would(tmp_path):
    previous = os.umask(0o027)
    try:
        with atomic_write(tmp_path / "f.txt") as f:
            f.write("x")
    finally:
        os.umask(previous)
    assert (tmp_path / "f.txt").stat().st_mode & 0o777 == 0o640


def test_atomic_write_creates_missing_parent_folders(tmp_path):
    target = tmp_path / "a" / "b" / "f.txt"
    with atomic_write(target) as f:
        f.write("x")
    assert target.read_text() == "x"


# ------------------------------------------------------------- atomic_directory
def test_atomic_directory_marks_the_folder_with_a_manifest_of_its_files(tmp_path):
    out = tmp_path / "out"
    with atomic_directory(out, "test output") as stage:
        (stage / "sub").mkdir()
        (stage / "sub" / "v.txt").write_text("12345")
    marker = json.loads((out / MARKER).read_text())
    st = (out / "sub" / "v.txt").stat()
    assert marker["content"] == "test output" and marker["generator"].startswith("ifrecon")
    assert marker["files"] == {"sub/v.txt": [5, st.st_mtime_ns]}


def test_atomic_directory_replaces_an_earlier_output_as_a_whole(tmp_path):
    out = tmp_path / "out"
    with atomic_directory(out, "test") as stage:
        (stage / "old.txt").write_text("old")
    with atomic_directory(out, "test", overwrite=True) as stage:
        (stage / "new.txt").write_text("new")
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "new.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_atomic_directory_without_overwrite_refuses_an_output_that_appeared_meanwhile(
        tmp_path):
    out = tmp_path / "out"
    with pytest.raises(OutputRefused, match="appeared while"), \
            atomic_directory(out, "test") as stage:
        with atomic_directory(out, "test") as other:  # another run, finished first
            (other / "theirs.txt").write_text("theirs")
        (stage / "mine.txt").write_text("mine")
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "theirs.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_atomic_directory_refuses_to_replace_a_folder_without_the_marker(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "mine.txt").write_text("keep")
    with pytest.raises(OutputRefused, match="no ifrecon marker"), \
            atomic_directory(out, "test", overwrite=True) as stage:
        (stage / "new.txt").write_text("new")
    assert sorted(p.name for p in out.iterdir()) == ["mine.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_atomic_directory_keeps_the_old_folder_when_the_work_fails(tmp_path):
    out = tmp_path / "out"
    with atomic_directory(out, "test") as stage:
        (stage / "v1.txt").write_text("1")

    class Boom(Exception):
        pass

    with pytest.raises(Boom), atomic_directory(out, "test") as stage:
        (stage / "v2.txt").write_text("2")
        raise Boom
    assert (out / "v1.txt").read_text() == "1" and not (out / "v2.txt").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


# ------------------------------------------------------------- foreign_entries
def test_foreign_entries_name_added_and_edited_files_but_not_ifrecon_s_own(tmp_path):
    out = tmp_path / "out"
    with atomic_directory(out, "test") as stage:
        for name in ("kept.txt", "edited.txt"):
            (stage / name).write_text("ifrecon's")
    assert foreign_entries(out) == []
    (out / "edited.txt").write_text("the user's edit")
    (out / "added.txt").write_text("the user's")
    (out / "folder").mkdir()
    assert foreign_entries(out) == ["added.txt", "edited.txt", "folder/"]


def test_foreign_entries_of_a_folder_with_an_unreadable_marker_is_everything(tmp_path):
    (tmp_path / MARKER).write_text("not json")
    assert foreign_entries(tmp_path) == ["(no readable ifrecon marker)"]


# ------------------------------------------------------------- remove_stale
def test_remove_stale_keeps_another_hosts_temporary_until_it_is_old(tmp_path):
    own = next(iter(temporaries_tag(tmp_path)))
    other = "0" * 8 if own != "0" * 8 else "1" * 8
    target = tmp_path / "o.csv"
    temp = tmp_path / f".o.csv.ifrecon-{other}-{os.getpid()}-abc.tmp"
    temp.write_text("partial")
    assert remove_stale(target) == [] and temp.exists()
    old = time.time() - STALE_FOREIGN_AGE - 60
    os.utime(temp, (old, old))
    assert remove_stale(target) == [temp] and not temp.exists()


def test_remove_stale_never_removes_a_temporary_of_this_process(tmp_path):
    tag = next(iter(temporaries_tag(tmp_path)))
    temp = tmp_path / f".o.csv.ifrecon-{tag}-{os.getpid()}-abc.tmp"
    temp.write_text("being written")
    assert remove_stale(tmp_path / "o.csv") == [] and temp.exists()


# ------------------------------------------------------------- deferred_signals
@pytest.fixture
def sighup_seen():
    seen = []
    previous = signal.signal(signal.SIGHUP, lambda signum, frame: seen.append(signum))
    yield seen
    signal.signal(signal.SIGHUP, previous)


def test_deferred_signals_hold_a_signal_to_this_thread_until_the_block_ends(sighup_seen):
    with deferred_signals():
        signal.pthread_kill(threading.main_thread().ident, signal.SIGHUP)
        time.sleep(0.01)
        held = list(sighup_seen)
    time.sleep(0.01)
    assert held == [] and sighup_seen == [signal.SIGHUP]


def test_deferred_signals_hold_a_signal_to_the_process_until_the_block_ends(sighup_seen):
    done = threading.Event()
    other = threading.Thread(target=done.wait)  # a thread, as every ifrecon process has
    other.start()
    try:
        with deferred_signals():
            os.kill(os.getpid(), signal.SIGHUP)
            time.sleep(0.05)
            held = list(sighup_seen)
        time.sleep(0.01)
    finally:
        done.set()
        other.join()
    assert held == [] and sighup_seen == [signal.SIGHUP]

"""Outputs at fsspec URLs (io/remote.py): ``reconstruct -o memory://…`` and ``file://…`` on
fsspec's own filesystems, with the local outputs' rules (built under a temporary name, moved
into place, never replacing what ifrecon did not write)."""

import json

import pytest

pytest.importorskip("fsspec", reason="fsspec (the remote extra) is not installed")

import fsspec

from ifrecon.cli import main
from ifrecon.io.atomic import MARKER
from tests.conftest import simple_demo


@pytest.fixture
def memory():
    """fsspec's in-memory filesystem, emptied before and after the test."""
    fs = fsspec.filesystem("memory")
    fs.store.clear()
    fs.pseudo_dirs[:] = [""]
    yield fs
    fs.store.clear()
    fs.pseudo_dirs[:] = [""]


@pytest.fixture
def inputs(two_demos_folder):
    return two_demos_folder


def test_a_folder_lifted_to_a_url_holds_the_files_a_local_folder_gets(tmp_path, inputs,
                                                                       memory):
    local = tmp_path / "local"
    assert main(["reconstruct", str(inputs), "-o", str(local), "--jobs", "1"]) == 0
    assert main(["reconstruct", str(inputs), "-o", "memory://bucket/lifted"]) == 0
    names = sorted(p.rsplit("/", 1)[1] for p in memory.find("/bucket"))
    assert names == sorted([MARKER, "a.csv", "b.csv"])  # and no temporary left beside it
    for name in ("a.csv", "b.csv"):
        assert memory.cat_file(f"/bucket/lifted/{name}") == (local / name).read_bytes()
    marker = json.loads(memory.cat_file(f"/bucket/lifted/{MARKER}"))
    assert marker["files"] == {n: [(local / n).stat().st_size] for n in ("a.csv", "b.csv")}


def test_a_url_output_is_replaced_only_with_force_and_only_when_ifrecon_wrote_it(
        inputs, memory, capsys):
    url = "memory://bucket/lifted"
    assert main(["reconstruct", str(inputs), "-o", url]) == 0
    assert main(["reconstruct", str(inputs), "-o", url]) == 2
    assert "pass --force to replace it" in capsys.readouterr().err
    assert main(["reconstruct", str(inputs), "-o", url, "--force"]) == 0
    memory.pipe_file("/bucket/lifted/notes.txt", b"mine")  # the user's own file, added
    assert main(["reconstruct", str(inputs), "-o", url, "--force"]) == 2
    err = capsys.readouterr().err
    assert "holds what ifrecon did not write (notes.txt)" in err and "Traceback" not in err
    assert memory.cat_file("/bucket/lifted/notes.txt") == b"mine"
    assert memory.cat_file("/bucket/lifted/a.csv").startswith(b"#")  # the earlier output


def test_a_file_at_a_url_is_never_replaced_unless_ifrecon_wrote_it(inputs, memory, capsys):
    memory.pipe_file("/bucket/theirs.csv", b"time,x\n0,1\n")
    for force in ([], ["--force"]):
        assert main(["reconstruct", str(inputs / "a.csv"), "-o", "memory://bucket/theirs.csv",
                     *force]) == 2
        assert "was not written by ifrecon" in capsys.readouterr().err
    assert memory.cat_file("/bucket/theirs.csv") == b"time,x\n0,1\n"
    url = "memory://bucket/ours.csv"
    assert main(["reconstruct", str(inputs / "a.csv"), "-o", url]) == 0
    first = memory.cat_file("/bucket/ours.csv")
    assert main(["reconstruct", str(inputs / "b.csv"), "-o", url, "--force"]) == 0
    assert memory.cat_file("/bucket/ours.csv") != first
    assert sorted(memory.find("/bucket")) == ["/bucket/ours.csv", "/bucket/theirs.csv"]


def test_a_file_url_follows_the_local_rules_and_may_not_name_an_input(tmp_path, inputs,
                                                                      capsys):
    out = tmp_path / "lifted"
    assert main(["reconstruct", str(inputs), "-o", f"file://{out}", "--jobs", "2"]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted([MARKER, "a.csv", "b.csv"])
    before = (inputs / "a.csv").read_bytes()
    assert main(["reconstruct", str(inputs / "a.csv"), "-o", f"file://{inputs / 'a.csv'}",
                 "--force"]) == 2
    assert "is the input" in capsys.readouterr().err
    assert (inputs / "a.csv").read_bytes() == before


def test_an_unknown_scheme_is_bad_input_naming_it(inputs, capsys):
    assert main(["reconstruct", str(inputs), "-o", "nosuch://x/y"]) == 2
    err = capsys.readouterr().err
    assert "nosuch://x/y" in err and "Traceback" not in err


def _bag(tmp_path):
    """A bag of two episodes (tests/cli/recordings.py) and its topic map."""
    pytest.importorskip("rosbags", reason="the bags extra (rosbags) is not installed")
    from tests.cli.recordings import topics_toml, write_bag

    topics = tmp_path / "topics.toml"
    topics.write_text(topics_toml())
    return write_bag(tmp_path / "rec", [simple_demo(300), simple_demo(250)]), topics


def test_a_bags_episodes_lifted_to_a_url_are_the_files_a_local_folder_gets(tmp_path, memory):
    # each episode's worker writes its file into the staging folder at the URL (one process
    # here: memory:// is this process's own)
    bag, topics = _bag(tmp_path)
    local = tmp_path / "local"
    argv = ["reconstruct", str(bag), "--topics", str(topics), "--jobs", "1", "-o"]
    assert main([*argv, str(local)]) == 0
    assert main([*argv, "memory://bucket/episodes"]) == 0
    names = sorted(p.name for p in local.iterdir())
    assert names == [MARKER, "episode_000.csv", "episode_001.csv"]
    for name in names[1:]:
        assert memory.cat_file(f"/bucket/episodes/{name}") == (local / name).read_bytes()


def test_a_bag_converted_to_a_url_is_the_files_a_local_folder_gets(tmp_path, memory):
    bag, topics = _bag(tmp_path)
    local = tmp_path / "local"
    argv = ["convert", str(bag), "--topics", str(topics), "--format", "npz", "-o"]
    assert main([*argv, str(local)]) == 0
    assert main([*argv, "memory://bucket/converted"]) == 0
    for name in ("episode_000.npz", "episode_001.npz"):
        assert memory.cat_file(f"/bucket/converted/{name}") == (local / name).read_bytes()
    assert main([*argv, "memory://bucket/converted"]) == 2  # not again without --force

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


def _download(fs, root, to):
    """The folder ``root`` of ``fs`` copied to the local folder ``to`` (to read it back)."""
    for p in fs.find(root):
        dest = to / p[len(root) + 1:]
        dest.parent.mkdir(parents=True, exist_ok=True)
        dest.write_bytes(fs.cat_file(p))
    return to


def _bytes_of(folder):
    """Every file under a local folder but ifrecon's marker (it holds modification times)."""
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and p.name != MARKER}


def test_joints_written_to_a_url_are_the_files_a_local_check_writes(tmp_path, reachable,
                                                                   memory, capsys):
    argv = ["check", str(reachable), "--robot", "xarm7", "--jobs", "1", "--write-joints"]
    assert main([*argv, str(tmp_path / "local")]) == 0
    assert main([*argv, "memory://bucket/joints"]) == 0
    local = _bytes_of(tmp_path / "local")
    assert sorted(local) == ["a.csv", "b.csv"]
    assert _bytes_of(_download(memory, "/bucket/joints", tmp_path / "back")) == local
    assert main([*argv, "memory://bucket/joints"]) == 2  # not again without --force
    assert "pass --force to replace it" in capsys.readouterr().err
    # one input: one file at the URL, the local file's bytes
    one = ["check", str(reachable / "a.csv"), "--robot", "xarm7", "--write-joints"]
    assert main([*one, "memory://bucket/a.csv"]) == 0
    assert memory.cat_file("/bucket/a.csv") == local["a.csv"]
    memory.pipe_file("/bucket/theirs.csv", b"time,x\n0,1\n")
    assert main([*one, "memory://bucket/theirs.csv", "--force"]) == 2
    assert "was not written by ifrecon" in capsys.readouterr().err
    assert memory.cat_file("/bucket/theirs.csv") == b"time,x\n0,1\n"


def test_a_lerobot_export_to_a_url_reads_back_and_has_lerobots_schema(tmp_path, inputs,
                                                                       memory):
    pytest.importorskip("pyarrow", reason="pyarrow (the learn extra) is not installed")
    from ifrecon.io.feature_map import feature_map
    from ifrecon.io.lerobot_dataset import read_lerobot
    from tests.io.lerobot_schema import assert_reference_schema

    argv = ["export", str(inputs), "--format", "lerobot", "--jobs", "1", "-o"]
    assert main([*argv, str(tmp_path / "local")]) == 0
    assert main([*argv, "memory://bucket/ds"]) == 0
    back = _download(memory, "/bucket/ds", tmp_path / "back")
    assert _bytes_of(back) == _bytes_of(tmp_path / "local")
    marker = json.loads((back / MARKER).read_text())
    assert set(marker["files"]) == set(_bytes_of(back))  # the manifest: every file, sizes
    assert_reference_schema(back, ("timestamp", "frame_index", "episode_index", "index",
                                   "task_index", "observation.state"))
    fmap = feature_map({"position": {"feature": "observation.state",
                                     "names": ["x", "y", "z"]},
                        "orientation": {"feature": "observation.state",
                                        "names": ["rx", "ry", "rz"], "rotation": "rotvec"}})
    assert [len(e) for e in read_lerobot(back, fmap)] == [300, 200]
    assert main([*argv, "memory://bucket/ds"]) == 2  # not again without --force
    memory.pipe_file("/bucket/ds/notes.txt", b"mine")
    assert main([*argv, "memory://bucket/ds", "--force"]) == 2
    assert memory.cat_file("/bucket/ds/notes.txt") == b"mine"


def test_a_robomimic_export_to_a_url_is_the_file_a_local_export_writes(tmp_path, inputs,
                                                                       memory, capsys):
    h5py = pytest.importorskip("h5py", reason="h5py (the learn extra) is not installed")
    argv = ["export", str(inputs), "--format", "robomimic", "--jobs", "1", "-o"]
    assert main([*argv, str(tmp_path / "local.hdf5")]) == 0
    assert main([*argv, "memory://bucket/d.hdf5"]) == 0
    (tmp_path / "back.hdf5").write_bytes(memory.cat_file("/bucket/d.hdf5"))

    def contents(path):
        out = {}
        with h5py.File(path, "r") as f:
            f.visititems(lambda name, item: out.__setitem__(name, item[()].tolist())
                         if isinstance(item, h5py.Dataset) else None)
            out["attrs"] = dict(f["data"].attrs)
        return out
    assert contents(tmp_path / "back.hdf5") == contents(tmp_path / "local.hdf5")
    assert sorted(memory.find("/bucket")) == ["/bucket/d.hdf5"]  # no temporary left
    assert main([*argv, "memory://bucket/d.hdf5", "--force"]) == 0  # its own: replaced
    memory.pipe_file("/bucket/theirs.hdf5", b"\x89HDF\r\n\x1a\n")
    assert main([*argv, "memory://bucket/theirs.hdf5", "--force"]) == 2
    assert "was not written by ifrecon" in capsys.readouterr().err


def test_an_export_a_url_cannot_take_is_refused_naming_the_formats_that_can(inputs, memory,
                                                                             capsys):
    assert main(["export", str(inputs), "--format", "joint-csv", "-o",
                 "memory://bucket/j"]) == 2
    err = capsys.readouterr().err
    assert "memory://bucket/j" in err and "lerobot or robomimic" in err
    assert memory.find("/bucket") == []


def _lerobot_dataset(tmp_path):
    pytest.importorskip("pyarrow", reason="pyarrow (the learn extra) is not installed")
    from ifrecon.sim.synthetic import PICK_AND_PLACE, staircase
    from tests.io.lerobot_datasets import MAP, write_dataset

    root = write_dataset(tmp_path / "ds", [staircase(PICK_AND_PLACE, "sip-puff"),
                                           staircase(PICK_AND_PLACE[:5], "sip-puff", pause=3)])
    features = tmp_path / "features.toml"
    features.write_text(MAP + "interface = 'sip-puff'\n")
    return root, features


def test_a_lifted_dataset_at_a_url_is_the_dataset_a_local_folder_gets(tmp_path, memory):
    from ifrecon.io.feature_map import load_feature_map
    from ifrecon.io.lerobot_dataset import read_lerobot
    from tests.io.lerobot_schema import assert_reference_schema

    root, features = _lerobot_dataset(tmp_path)
    argv = ["reconstruct", str(root), "--features", str(features), "--jobs", "1", "-o"]
    assert main([*argv, str(tmp_path / "local")]) == 0
    assert main([*argv, "memory://bucket/lifted"]) == 0
    back = _download(memory, "/bucket/lifted", tmp_path / "back")
    local = _bytes_of(tmp_path / "local")
    assert _bytes_of(back) == local and "data/chunk-000/file-000.parquet" in local
    assert not [p for p in memory.find("/bucket") if ".parts" in p or ".tmp" in p]
    assert_reference_schema(back, ("timestamp", "frame_index", "episode_index", "index",
                                   "task_index", "observation.state"),
                            carried_stats=("observation.image",))
    lifted_map = tmp_path / "lifted.toml"
    lifted_map.write_text(features.read_text() + "mask = { feature = 'observation.commanded' }\n")
    episodes = read_lerobot(back, load_feature_map(lifted_map))
    info = json.loads((back / "meta" / "info.json").read_text())
    import pyarrow.parquet as pq

    lengths = pq.read_table(back / "meta" / "episodes" / "chunk-000" / "file-000.parquet"
                            ).column("length").to_pylist()
    assert [len(e) for e in episodes] == lengths and len(lengths) == 2
    assert sum(lengths) == info["total_frames"]
    assert main([*argv, "memory://bucket/lifted"]) == 2  # not again without --force


def test_a_lifted_dataset_at_a_file_url_is_written_by_the_workers_as_a_local_one(tmp_path):
    root, features = _lerobot_dataset(tmp_path)
    argv = ["reconstruct", str(root), "--features", str(features), "-o"]
    assert main([*argv, str(tmp_path / "local"), "--jobs", "1"]) == 0
    out = tmp_path / "at-url"
    assert main([*argv, f"file://{out}", "--jobs", "2"]) == 0
    assert _bytes_of(out) == _bytes_of(tmp_path / "local")
    assert sorted(p.name for p in tmp_path.iterdir() if ".tmp" in p.name) == []
    # a file:// URL may not land in its input
    assert main([*argv, f"file://{root / 'lifted'}", "--jobs", "1"]) == 2
    assert not (root / "lifted").exists()

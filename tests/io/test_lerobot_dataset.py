"""LeRobot v3 datasets in (io/lerobot_dataset.py): the reference dataset lerobot itself wrote
(tests/io/data/lerobot-v3-reference, a copy of shared/fixtures'), and variants of it."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pyarrow", reason="pyarrow (the learn extra) is not installed")

import pyarrow as pa
import pyarrow.parquet as pq

from ifrecon.core import quaternion as quat
from ifrecon.core.demonstration import Demonstration
from ifrecon.core.trajectory import PoseTrajectory
from ifrecon.exceptions import BadInput
from ifrecon.io.feature_map import feature_map, load_feature_map
from ifrecon.io.lerobot_dataset import read_lerobot

REFERENCE = Path(__file__).parent / "data" / "lerobot-v3-reference"
POSE = {"position": {"feature": "observation.state", "names": ["x", "y", "z"]},
        "orientation": {"feature": "observation.state", "names": ["rx", "ry", "rz"],
                        "rotation": "rotvec"}}


def _frames():
    table = pq.read_table(REFERENCE / "data" / "chunk-000" / "file-000.parquet").to_pydict()
    return {k: np.array(v) for k, v in table.items()}


def test_the_reference_datasets_episodes_are_its_frames(tmp_path):
    eps = read_lerobot(REFERENCE, feature_map(POSE | {"joints": {
        "feature": "observation.joints"}}))
    frames = _frames()
    assert [len(e) for e in eps] == [30, 30] and all(isinstance(e, PoseTrajectory) for e in eps)
    for k, e in enumerate(eps):
        rows = frames["episode_index"] == k
        state = frames["observation.state"][rows].astype(np.float64)
        np.testing.assert_array_equal(e.time, np.arange(30) / 100)
        np.testing.assert_array_equal(e.position, state[:, :3])
        expected = quat.exp(state[:, 3:6])
        assert quat.angle_between(e.orientation, expected).max() <= 1e-9
        np.testing.assert_array_equal(e.joints,
                                      frames["observation.joints"][rows].astype(np.float64))
        assert e.robot == "xarm7" and e.source.endswith(f"#episode{k}")


def _variant(tmp_path, rows=None, info_edit=None):
    """A copy of the reference with a mode feature and quaternion / rpy poses in float64."""
    root = tmp_path / "ds"
    shutil.copytree(REFERENCE, root)
    data = root / "data" / "chunk-000" / "file-000.parquet"
    table = pq.read_table(data)
    n = table.num_rows
    rng = np.random.default_rng(3)
    rpy = rng.uniform(-1.0, 1.0, (n, 3))
    mode = np.where(np.arange(n) % 30 < 12, 1, 2)
    gripper = np.linspace(0.0, 1.0, n)
    cols = {"observation.rpy": rpy, "observation.mode": mode[:, None].astype(np.int64),
            "observation.gripper": gripper[:, None]}
    for name, v in cols.items():
        table = table.append_column(name, pa.array(v.tolist(), pa.list_(
            pa.from_numpy_dtype(v.dtype), v.shape[1])))
    if rows is not None:
        table = rows(table)
    pq.write_table(table, data)
    info = json.loads((root / "meta" / "info.json").read_text())
    info["features"]["observation.rpy"] = {"dtype": "float64", "shape": [3],
                                           "names": ["roll", "pitch", "yaw"]}
    info["features"]["observation.mode"] = {"dtype": "int64", "shape": [1], "names": None}
    info["features"]["observation.gripper"] = {"dtype": "float64", "shape": [1],
                                               "names": None}
    if info_edit is not None:
        info_edit(info)
    (root / "meta" / "info.json").write_text(json.dumps(info))
    return root, rpy, mode, gripper


LIFTABLE = {"position": {"feature": "observation.state", "index": [0, 1, 2]},
            "orientation": {"feature": "observation.rpy", "rotation": "rpy"},
            "gripper": {"feature": "observation.gripper"},
            "mode": {"feature": "observation.mode"}, "interface": "sip-puff"}


def test_mode_and_gripper_make_demonstrations_and_rpy_is_about_the_fixed_axes(tmp_path):
    from scipy.spatial.transform import Rotation

    root, rpy, mode, gripper = _variant(tmp_path)
    eps = read_lerobot(root, feature_map(LIFTABLE))
    assert all(isinstance(e, Demonstration) for e in eps)
    both = np.concatenate([e.orientation for e in eps])
    expected = Rotation.from_euler("xyz", rpy).as_quat()  # extrinsic x, y, z: ROS's RPY
    assert quat.angle_between(both, expected).max() <= 1e-9
    np.testing.assert_array_equal(np.concatenate([e.mode for e in eps]), mode)
    np.testing.assert_array_equal(np.concatenate([e.gripper for e in eps]), gripper)
    assert eps[0].interface.name == "sip-puff"


def test_frames_in_any_order_are_put_in_episode_and_frame_order(tmp_path):
    root, _, mode, _ = _variant(tmp_path, rows=lambda t: t.take(pa.array(
        np.random.default_rng(0).permutation(t.num_rows))))
    eps = read_lerobot(root, feature_map(LIFTABLE))
    np.testing.assert_array_equal(np.concatenate([e.mode for e in eps]), mode)
    np.testing.assert_array_equal(eps[1].time, np.arange(30) / 100)


def test_bad_datasets_and_maps_name_the_file_feature_and_frame(tmp_path):
    with pytest.raises(BadInput, match=r"no feature 'observation.pose' \(position\); the "
                                       r"dataset's features: action, "):
        read_lerobot(REFERENCE, feature_map(POSE | {"position": {
            "feature": "observation.pose"}}))
    with pytest.raises(BadInput, match=r"no element 'qx'; its elements: x, y, z, rx"):
        read_lerobot(REFERENCE, feature_map(POSE | {"position": {
            "feature": "observation.state", "names": ["qx", "y", "z"]}}))
    with pytest.raises(BadInput, match="has 8 elements; index 9 is beyond them"):
        read_lerobot(REFERENCE, feature_map(POSE | {"position": {
            "feature": "observation.state", "index": [0, 1, 9]}}))
    with pytest.raises(BadInput, match="no meta/info.json"):
        read_lerobot(tmp_path, feature_map(POSE))

    def v2(info):
        info["codebase_version"] = "v2.1"
    root, *_ = _variant(tmp_path / "a", info_edit=v2)
    with pytest.raises(BadInput, match="codebase_version 'v2.1'; expected a LeRobot v3"):
        read_lerobot(root, feature_map(POSE))

    def dropped(t):
        keep = np.ones(t.num_rows, bool)
        keep[40] = False  # episode 1, frame 10
        return t.filter(pa.array(keep))
    root, *_ = _variant(tmp_path / "b", rows=dropped)
    eps = read_lerobot(root, feature_map(POSE))  # a dropped frame: time follows frame_index
    assert len(eps[1]) == 29 and eps[1].time[10] == pytest.approx(0.11)

    def late(t):  # episode 1's frames from 11 on stamped a frame late
        ts = np.array(t.column("timestamp").to_pylist())
        ts[41:60] += 0.01
        return t.set_column(t.column_names.index("timestamp"), "timestamp", pa.array(
            ts.astype(np.float32)))
    root, *_ = _variant(tmp_path / "d", rows=late)
    with pytest.raises(BadInput, match=r"episode 1, frame 11: timestamp 0.12 s is not its "
                                       r"frame's 0.11 s at 100 fps"):
        read_lerobot(root, feature_map(POSE))

    def nan(t):
        state = np.array(t.column("observation.state").to_pylist())
        state[35, 1] = np.nan
        return t.set_column(t.column_names.index("observation.state"), "observation.state",
                            pa.array(state.tolist(), pa.list_(pa.float32(), 8)))
    root, *_ = _variant(tmp_path / "c", rows=nan)
    with pytest.raises(BadInput, match=r"'observation.state' \(position\) of episode 1, "
                                       r"frame 5: \[.*nan"):
        read_lerobot(root, feature_map(POSE))


@pytest.mark.parametrize("text, match", [
    ("position = { feature = 'a' }", "'position' without 'orientation'"),
    ("joints = { feature = 'j', names = ['a'], index = [0] }", "both 'names' and 'index'"),
    ("position = { feature = 'a' }\norientation = { feature = 'b', rotation = 'euler' }",
     "'orientation.rotation' is 'euler'"),
    ("position = { feature = 'a' }\n"
     "orientation = { feature = 'b', rotation = 'quaternion', index = [0, 1, 2] }",
     "takes 3 elements; a quaternion has 4"),
    ("gripper = { feature = 'g' }", "neither 'position' and 'orientation' nor 'joints'"),
    ("joints = { feature = 'j', index = [-1] }", "'joints.index' is \\[-1\\]"),
    ("joints = 1", "'joints' is 1; expected a table"),
    ("joints = { feature = 'j' }\nmask = { feature = 'm', index = [0, 1] }",
     "'mask' takes 2 elements; expected 7"),
    (f"joints = {{ feature = 'j' }}\nx = {'9' * 5000}", "not valid TOML"),
])
def test_a_bad_feature_map_names_the_key(tmp_path, text, match):
    f = tmp_path / "features.toml"
    f.write_text(text)
    with pytest.raises(BadInput, match=match) as err:
        load_feature_map(f)
    assert str(f) in str(err.value)


def test_convert_and_check_read_a_dataset_through_the_feature_map(tmp_path, capsys):
    from ifrecon.cli import main
    from ifrecon.io import load

    root, _, mode, _ = _variant(tmp_path)
    features = tmp_path / "features.toml"
    features.write_text(
        "position = { feature = 'observation.state', index = [0, 1, 2] }\n"
        "orientation = { feature = 'observation.rpy', rotation = 'rpy' }\n"
        "gripper = { feature = 'observation.gripper' }\n"
        "mode = { feature = 'observation.mode' }\ninterface = 'sip-puff'\n")
    out = tmp_path / "demos"
    assert main(["convert", str(root), "-o", str(out), "--features", str(features)]) == 0
    files = sorted(out.glob("*.csv"))
    assert [f.name for f in files] == ["episode_000.csv", "episode_001.csv"]
    np.testing.assert_array_equal(load(files[0]).mode, mode[:30])
    assert main(["convert", str(root), "-o", str(tmp_path / "x"), "--topics",
                 str(features)]) == 2
    assert "a LeRobot dataset; give --features" in capsys.readouterr().err
    assert main(["convert", str(root), "-o", str(root / "inside"), "--features",
                 str(features)]) == 2  # never into the input
    assert main(["check", str(root), "--robot", "xarm7", "--features", str(features),
                 "--json", "--no-search"]) in (0, 3)
    reports = json.loads(capsys.readouterr().out)
    assert len(reports) == 2 and all(r["samples"] == 30 for r in reports)


def test_columns_are_checked_before_they_are_read(tmp_path):
    # a plain column is one element; lists of differing lengths and duplicate frames are
    # refused naming the column or the episode; an episode of one frame is skipped
    root, _, _, gripper = _variant(tmp_path / "a", rows=lambda t: t.set_column(
        t.column_names.index("observation.gripper"), "observation.gripper",
        pa.array(np.linspace(0.0, 1.0, t.num_rows))))
    eps = read_lerobot(root, feature_map(LIFTABLE))
    np.testing.assert_array_equal(np.concatenate([e.gripper for e in eps]), gripper)

    def ragged(t):
        state = [list(r) for r in t.column("observation.state").to_pylist()]
        state[3] = state[3] + [0.0]
        return t.set_column(t.column_names.index("observation.state"), "observation.state",
                            pa.array(state, pa.list_(pa.float32())))
    root, *_ = _variant(tmp_path / "b", rows=ragged)
    with pytest.raises(BadInput, match=r"column 'observation.state' row 3 holds 9 elements, "
                                       r"row 0 8"):
        read_lerobot(root, feature_map(POSE))

    def twice(t):
        fi = np.array(t.column("frame_index").to_pylist())
        fi[5] = 4
        return t.set_column(t.column_names.index("frame_index"), "frame_index", pa.array(fi))
    root, *_ = _variant(tmp_path / "c", rows=twice)
    with pytest.raises(BadInput, match="episode 0 has frame 4 twice"):
        read_lerobot(root, feature_map(POSE))

    def lonely(t):
        ep = np.array(t.column("episode_index").to_pylist())
        ep[-1] = 2
        return t.set_column(t.column_names.index("episode_index"), "episode_index",
                            pa.array(ep))
    root, *_ = _variant(tmp_path / "d", rows=lonely)
    with pytest.warns(UserWarning, match="episode 2 has one frame; it is skipped"):
        eps = read_lerobot(root, feature_map(POSE))
    assert [len(e) for e in eps] == [30, 29]


def test_view_shows_one_episode_of_a_dataset(tmp_path, capsys):
    pytest.importorskip("meshcat")
    from ifrecon.cli import main

    features = tmp_path / "features.toml"
    features.write_text("position = { feature = 'observation.state', names = ['x', 'y', "
                        "'z'] }\norientation = { feature = 'observation.state', names = "
                        "['rx', 'ry', 'rz'], rotation = 'rotvec' }\n")
    page = tmp_path / "view.html"
    assert main(["view", str(REFERENCE), "--robot", "xarm7", "--features", str(features),
                 "--episode", "1", "-o", str(page)]) == 0
    assert "MeshCat" in page.read_text()
    assert main(["view", str(REFERENCE), "--robot", "xarm7", "--features", str(features),
                 "--episode", "2", "-o", str(tmp_path / "no.html")]) == 2
    assert "episodes 0 … 1" in capsys.readouterr().err


def _demos(n, frames=40):
    """``n`` small demonstrations of differing lengths (a staircase each, modes 1–3)."""
    from tests.helpers import from_steps

    rng = np.random.default_rng(3)
    out = []
    for e in range(n):
        m = frames + 7 * e
        modes = 1 + (np.arange(m) * 3 // m)
        steps = np.zeros((m - 1, 6))
        steps[:, e % 6] = rng.uniform(0.0, 1e-3, m - 1)
        out.append(from_steps(modes, steps, gripper=np.linspace(0.0, 1.0, m)))
    return out


def _rewrite(root, dest, *, files, row_group):
    """``root``'s dataset with its frames split into ``files`` data files of row groups of
    ``row_group`` rows (the same frames; lerobot writes a row group an episode)."""
    shutil.copytree(root, dest)
    data = dest / "data" / "chunk-000"
    table = pq.read_table(data / "file-000.parquet")
    (data / "file-000.parquet").unlink()
    cut = np.linspace(0, table.num_rows, files + 1).astype(int)
    for k in range(files):
        part = table.slice(cut[k], cut[k + 1] - cut[k])
        pq.write_table(part, data / f"file-{k:03d}.parquet", row_group_size=row_group)
    return dest


def test_an_episode_reads_the_same_from_any_files_and_row_groups(tmp_path):
    # an episode's rows are read from the row groups that hold them, across files
    from tests.io.lerobot_datasets import MAP, write_dataset

    demos = _demos(5)
    root = write_dataset(tmp_path / "one", demos)
    fmap = feature_map(__import__("tomllib").loads(MAP) | {"interface": "sip-puff"})
    whole = read_lerobot(root, fmap)
    split = read_lerobot(_rewrite(root, tmp_path / "split", files=2, row_group=37), fmap)
    assert [len(e) for e in whole] == [len(d) for d in demos]
    for a, b in zip(whole, split, strict=True):
        for name in ("time", "position", "orientation", "gripper", "mode"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    np.testing.assert_array_equal(whole[3].mode, demos[3].mode)
    np.testing.assert_allclose(whole[3].position, demos[3].position, atol=1e-7)  # float32


def test_a_datasets_episodes_are_read_one_at_a_time_as_they_are_taken(tmp_path,
                                                                      monkeypatch):
    # listing reads the index columns only; holding episode k, no feature of a later
    # episode has been read (a row group an episode, as lerobot writes them)
    from ifrecon.io.lerobot_dataset import iter_lerobot
    from tests.io.lerobot_datasets import MAP, write_dataset

    demos = _demos(6)
    sizes = [len(d) for d in demos]
    root = write_dataset(tmp_path / "one", demos)
    data = root / "data" / "chunk-000" / "file-000.parquet"
    table = pq.read_table(data)
    with pq.ParquetWriter(data, table.schema) as w:  # a row group an episode
        for s, n in zip(np.r_[0, np.cumsum(sizes)][:-1], sizes, strict=True):
            w.write_table(table.slice(int(s), int(n)))
    read_rows: list[tuple[tuple[str, ...], int]] = []
    real_groups, real_table = pq.ParquetFile.read_row_groups, pq.read_table

    def groups(self, *args, columns=None, **kwargs):
        t = real_groups(self, *args, columns=columns, **kwargs)
        read_rows.append((tuple(columns or ()), t.num_rows))
        return t

    def whole(*args, columns=None, **kwargs):
        t = real_table(*args, columns=columns, **kwargs)
        read_rows.append((tuple(columns or ()), t.num_rows))
        return t
    monkeypatch.setattr(pq.ParquetFile, "read_row_groups", groups)
    monkeypatch.setattr(pq, "read_table", whole)
    fmap = feature_map(__import__("tomllib").loads(MAP) | {"interface": "sip-puff"})
    for k, episode in enumerate(iter_lerobot(root, fmap)):
        assert len(episode) == sizes[k]
        features = sum(n for cols, n in read_rows if "observation.state" in cols)
        assert features == sum(sizes[:k + 1])
        index = [cols for cols, _ in read_rows if "observation.state" not in cols]
        assert all(set(cols) <= {"episode_index", "frame_index", "timestamp"}
                   for cols in index)


def test_an_episode_whose_frames_alternate_between_files_reads_in_frame_order(tmp_path):
    from tests.io.lerobot_datasets import MAP, write_dataset

    root = write_dataset(tmp_path / "one", _demos(3))
    fmap = feature_map(__import__("tomllib").loads(MAP) | {"interface": "sip-puff"})
    whole = read_lerobot(root, fmap)
    data = root / "data" / "chunk-000"
    table = pq.read_table(data / "file-000.parquet")
    (data / "file-000.parquet").unlink()
    rows = np.arange(table.num_rows)
    for k in (0, 1):  # even rows in one file, odd rows in the other
        pq.write_table(table.take(pa.array(rows[rows % 2 == k])), data / f"file-00{k}.parquet")
    for a, b in zip(whole, read_lerobot(root, fmap), strict=True):
        np.testing.assert_array_equal(a.time, b.time)
        np.testing.assert_array_equal(a.position, b.position)

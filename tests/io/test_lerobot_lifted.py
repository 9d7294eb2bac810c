"""A LeRobot dataset through ``reconstruct`` (io/lerobot_lifted.py): its features carried,
its poses lifted (issue 16's round trip), on datasets written with pyarrow."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pyarrow", reason="pyarrow (the learn extra) is not installed")

import pyarrow.parquet as pq

from ifrecon.cli import main
from ifrecon.core import quaternion as quat
from ifrecon.core.demonstration import Demonstration
from ifrecon.exceptions import BadInput
from ifrecon.io import load
from ifrecon.io.lerobot_dataset import read_lerobot
from ifrecon.io.lerobot_lifted import roll_pitch_yaw
from ifrecon.sim.synthetic import PICK_AND_PLACE, staircase
from tests.io.lerobot_datasets import MAP, REFERENCE, image_stats, read_frames, write_dataset
from tests.io.lerobot_schema import assert_no_bool_observation, assert_reference_schema, schema

DATA = Path("data") / "chunk-000" / "file-000.parquet"


def _map(tmp_path, interface, extra="", name="features.toml"):
    f = tmp_path / name
    f.write_text(MAP + f"interface = '{interface}'\n" + extra)
    return f


@pytest.fixture(scope="module")
def lifted(tmp_path_factory):
    """A dataset of two sip-puff pick-and-places, lifted through reconstruct, and its CSVs."""
    tmp = tmp_path_factory.mktemp("lifted")
    demos = [staircase(PICK_AND_PLACE, "sip-puff"),
             staircase(PICK_AND_PLACE[:5], "sip-puff", pause=3)]
    root = write_dataset(tmp / "ds", demos)
    features = _map(tmp, "sip-puff")
    out = tmp / "out"
    assert main(["reconstruct", str(root), "-o", str(out), "--features", str(features)]) == 0
    # the same episodes converted to CSV and lifted from there
    assert main(["convert", str(root), "-o", str(tmp / "csv"), "--features",
                 str(features)]) == 0
    assert main(["reconstruct", str(tmp / "csv"), "-o", str(tmp / "via")]) == 0
    via = [load(f) for f in sorted((tmp / "via").glob("*.csv"))]
    return root, out, via


def _moving(modes):
    """A joystick demonstration at 100 Hz in these modes, its tool moving in every one."""
    n = len(modes)
    k = np.arange(n)
    turn = np.column_stack([np.zeros(n), np.zeros(n), 0.01 * k])
    return Demonstration(time=k / 100, position=np.column_stack(
        [0.4 + 1e-3 * k, 0.1 - 5e-4 * k, 0.3 + 2e-4 * k]), orientation=quat.exp(turn),
        gripper=np.where(np.asarray(modes) == 4, np.linspace(0, 1, n), 0.0),
        mode=np.asarray(modes), interface="joystick")


def test_an_identity_lift_gives_every_feature_back_unchanged(tmp_path):
    # every segment short (ε huge) yet moving: nothing merges or is dropped, lifted == raw
    demos = [_moving([1] * 20 + [2] * 25 + [3] * 20 + [1] * 15),
             _moving([2] * 30 + [4] * 12 + [1] * 18)]
    root = write_dataset(tmp_path / "ds", demos)
    out = tmp_path / "out"
    assert main(["reconstruct", str(root), "-o", str(out), "--features",
                 str(_map(tmp_path, "joystick")), "--epsilon", "1000000"]) == 0
    given, got = read_frames(root), read_frames(out)
    assert set(got) == set(given) | {"observation.commanded"}
    for name, values in given.items():
        assert values.dtype == got[name].dtype and values.shape == got[name].shape, name
        np.testing.assert_array_equal(got[name], values, err_msg=name)
    assert {c: t for c, t in schema(out / DATA).items() if c in given} == schema(root / DATA)
    info, source = (json.loads((p / "meta" / "info.json").read_text()) for p in (out, root))
    assert {k: v for k, v in info["features"].items() if k != "observation.commanded"} == \
        source["features"]
    commanded = got["observation.commanded"]
    d0 = demos[0]
    np.testing.assert_array_equal(commanded[:len(d0)], d0.mask)


def test_a_lift_carries_every_other_feature_from_each_frames_source_frame(lifted):
    root, out, _ = lifted
    given, got = read_frames(root), read_frames(out)
    src = got["observation.frame_id"]  # the input row each output frame carries
    in_ep, out_ep = given["episode_index"], got["episode_index"]
    assert (in_ep[src] == out_ep).all()  # from its own episode
    for k in np.unique(out_ep):
        assert (np.diff(src[out_ep == k]) >= 0).all()  # in the raw order
    for name in ("action", "observation.image", "task_index"):
        np.testing.assert_array_equal(got[name], given[name][src], err_msg=name)
    # the state's unmapped element (phase) too
    np.testing.assert_array_equal(got["observation.state"][:, 7],
                                  given["observation.state"][src, 7])
    assert len(got["index"]) < len(given["index"])  # the lift did remove time
    lifted_rows = (got["observation.mode"] == 0)
    assert lifted_rows.any() and got["observation.commanded"][lifted_rows].sum(axis=1).max() > 1
    # where the pose is the source frame's, its stored values are kept bit for bit
    same = (got["observation.state"][:, :7] == given["observation.state"][src, :7]).all(axis=1)
    assert same.mean() > 0.3


def test_the_lifted_poses_are_those_reconstruct_gives_for_the_converted_csv(lifted):
    _, out, via = lifted
    got = read_frames(out)
    info = json.loads((out / "meta" / "info.json").read_text())
    for k, demo in enumerate(via):
        rows = got["episode_index"] == k
        state = got["observation.state"][rows].astype(float)
        t = demo.time - demo.time[0]
        frames = got["frame_index"][rows] / info["fps"]
        assert frames[-1] <= t[-1] + 1e-9 and t[-1] - frames[-1] < 1 / info["fps"]
        for j in range(3):  # positions on the fps grid, linear between lifted samples
            np.testing.assert_allclose(state[:, j], np.interp(frames, t, demo.position[:, j]),
                                       atol=2e-6, rtol=0)
        np.testing.assert_allclose(state[:, 6], np.interp(frames, t, demo.gripper),
                                   atol=1e-6, rtol=0)
        at = np.flatnonzero(np.isclose(t[:, None], frames[None, :], atol=1e-9, rtol=0).any(1))
        on = np.searchsorted(frames, t[at] - 1e-9)
        q = quat.exp(state[on, 3:6])
        assert quat.angle_between(q, demo.orientation[at]).max() < 1e-5  # float32
        # the rotation vectors stay continuous: no 2π jump
        assert np.abs(np.diff(state[:, 3:6], axis=0)).max() < 0.1


def test_the_lifted_dataset_has_the_schema_lerobot_itself_writes(lifted):
    _, out, _ = lifted
    ref_info = json.loads((REFERENCE / "meta" / "info.json").read_text())
    info, stats = assert_reference_schema(out, ("timestamp", "frame_index", "episode_index",
                                                "index", "task_index", "observation.state"),
                                          carried_stats=("observation.image",))
    assert info["features"]["action"]["dtype"] == ref_info["features"]["action"]["dtype"]
    assert_no_bool_observation(out)
    assert info["features"]["observation.commanded"]["dtype"] == "float32"
    assert schema(out / DATA)["observation.commanded"] == schema(REFERENCE / DATA)["action"]
    # an image's stats are the input's: its frames are among the input's
    assert stats["observation.image"] == image_stats(-1)
    got = read_frames(out)
    np.testing.assert_allclose(stats["action"]["mean"], got["action"].mean(axis=0),
                               rtol=1e-6, atol=1e-7)
    episodes = pq.read_table(out / "meta" / "episodes" / "chunk-000" /
                             "file-000.parquet").to_pydict()
    assert sum(episodes["length"]) == info["total_frames"] == len(got["index"])
    assert episodes["tasks"] == [["stir"], ["pour"]]
    assert episodes["stats/observation.image/mean"] == [image_stats(k)["mean"] for k in (0, 1)]
    assert info["ifrecon"]["rotation"] == {
        "feature": "observation.state", "elements": ["rx", "ry", "rz"], "encoding": "rotvec",
        "meaning": "rotation vector [rad] (axis × angle), the 2π-equivalent nearest the raw "
                   "frame's"}
    ts, fi = got["timestamp"], got["frame_index"]
    assert np.abs(ts - fi / info["fps"]).max() <= 1e-4  # lerobot's check
    assert np.array_equal(got["index"], np.arange(len(ts)))


def test_the_datasets_stats_are_its_episodes_aggregated_as_lerobot_does(lifted):
    # written as the episodes come, the whole's stats are the episodes' aggregated: exact
    # but for the quantiles, the count-weighted mean of the episodes' (lerobot's rule)
    _, out, _ = lifted
    stats = json.loads((out / "meta" / "stats.json").read_text())
    got = read_frames(out)
    episodes = pq.read_table(out / "meta" / "episodes" / "chunk-000" /
                             "file-000.parquet").to_pydict()
    lengths = np.array(episodes["length"], dtype=float)
    for name in ("observation.state", "action", "index", "observation.commanded"):
        v = got[name].reshape(len(got[name]), -1).astype(np.float64)
        s = stats[name]
        assert s["count"] == [len(v)] and s["min"] == v.min(axis=0).tolist()
        assert s["max"] == v.max(axis=0).tolist()
        np.testing.assert_allclose(s["mean"], v.mean(axis=0), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(s["std"], v.std(axis=0), rtol=1e-9, atol=1e-12)
        per = np.array(episodes[f"stats/{name}/q50"])
        np.testing.assert_allclose(s["q50"], (per * lengths[:, None]).sum(0) / lengths.sum(),
                                   rtol=1e-12, atol=1e-12)
    # each episode's own statistics are exact: index counted on from the episodes before
    second = got["episode_index"] == 1
    assert episodes["stats/index/min"][1] == [int(got["index"][second].min())]
    assert episodes["stats/index/q50"][1] == [float(np.quantile(got["index"][second], 0.5))]
    assert not (out / ".parts").exists()


def test_aggregated_stats_of_two_episodes_are_the_whole_ones_but_for_quantiles():
    from ifrecon.io.lerobot import feature_stats
    from ifrecon.io.lerobot_lifted import aggregate_stats

    a = np.array([[1.0, 10.0], [3.0, 14.0]])
    b = np.array([[0.0, 7.0], [5.0, 7.0], [10.0, 7.0]])
    got = aggregate_stats([feature_stats(a), feature_stats(b)])
    whole = feature_stats(np.vstack([a, b]))
    for key in ("count", "min", "max"):
        assert got[key] == whole[key], key
    np.testing.assert_allclose(got["mean"], whole["mean"], rtol=1e-15)
    np.testing.assert_allclose(got["std"], whole["std"], rtol=1e-15)
    # q50: a's 2.0 and 12.0 weighted 2, b's 5.0 and 7.0 weighted 3
    assert got["q50"] == [(2 * 2.0 + 3 * 5.0) / 5, (2 * 12.0 + 3 * 7.0) / 5]
    ints = aggregate_stats([feature_stats(np.array([3, 9])), feature_stats(np.array([1]))])
    assert ints["min"] == [1] and ints["max"] == [9] and isinstance(ints["min"][0], int)


def test_a_lifted_dataset_cannot_overwrite_its_input_or_a_folder_ifrecon_did_not_write(
        lifted, tmp_path, capsys):
    root, _, _ = lifted
    features = _map(tmp_path, "sip-puff")
    assert main(["reconstruct", str(root), "-o", str(root), "--features", str(features),
                 "--force"]) == 2
    assert main(["reconstruct", str(root), "-o", str(root / "meta" / "x"), "--features",
                 str(features)]) == 2
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    assert main(["reconstruct", str(root), "-o", str(foreign), "--features", str(features),
                 "--force"]) == 2
    assert (foreign / "notes.txt").read_text() == "mine"
    capsys.readouterr()


def test_bad_datasets_exit_2_naming_the_file_and_feature(tmp_path, capsys):
    demos = [staircase(PICK_AND_PLACE[:3], "sip-puff")]
    root = write_dataset(tmp_path / "ds", demos)
    info_file = root / "meta" / "info.json"
    info = json.loads(info_file.read_text())
    features = _map(tmp_path, "sip-puff")
    # joints mapped, but the paper's lift knows no joint angles for the lifted poses
    joints = _map(tmp_path, "sip-puff", "joints = { feature = 'action' }\n", "joints.toml")
    assert main(["reconstruct", str(root), "-o", str(tmp_path / "a"), "--features",
                 str(joints)]) == 2
    err = capsys.readouterr().err
    assert f"{info_file}: feature 'action' holds the joints" in err and "--robot" in err
    # a feature of the name the output writes the mask under
    info["features"]["observation.commanded"] = {"dtype": "bool", "shape": [7], "names": None}
    info_file.write_text(json.dumps(info))
    assert main(["reconstruct", str(root), "-o", str(tmp_path / "b"), "--features",
                 str(features)]) == 2
    assert "has a feature 'observation.commanded'" in capsys.readouterr().err
    # a video feature: its frames are not in the data files
    del info["features"]["observation.commanded"]
    info["features"]["observation.images.front"] = {"dtype": "video", "shape": [8, 8, 3],
                                                    "names": None}
    info_file.write_text(json.dumps(info))
    assert main(["reconstruct", str(root), "-o", str(tmp_path / "c"), "--features",
                 str(features)]) == 2
    err = capsys.readouterr().err
    assert f"{info_file}: feature 'observation.images.front' is a video" in err
    # a mapped feature the dataset lacks, and one of the wrong width
    del info["features"]["observation.images.front"]
    info["features"]["observation.state"]["shape"] = [9]
    info_file.write_text(json.dumps(info))
    assert main(["reconstruct", str(root), "-o", str(tmp_path / "d"), "--features",
                 str(features)]) == 2
    assert "column 'observation.state' holds 8 elements a frame; meta/info.json gives it " \
        "shape 9" in capsys.readouterr().err
    missing = tmp_path / "missing.toml"
    missing.write_text(features.read_text().replace("position = { feature = "
                                                    "'observation.state'",
                                                    "position = { feature = 'observation.pose'"))
    assert main(["reconstruct", str(root), "-o", str(tmp_path / "e"), "--features",
                 str(missing)]) == 2
    assert f"{info_file}: no feature 'observation.pose' (position); the dataset's features: " \
        in capsys.readouterr().err
    assert not any((tmp_path / x).exists() for x in "abcde")


def test_roll_pitch_yaw_inverts_the_readers_convention(tmp_path):
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(2)
    rpy = rng.uniform([-3.0, -1.5, -3.0], [3.0, 1.5, 3.0], (100, 3))
    q = Rotation.from_euler("xyz", rpy).as_quat()  # the reader's: about the fixed axes
    np.testing.assert_allclose(roll_pitch_yaw(q, rpy), rpy, atol=1e-9)
    np.testing.assert_allclose(roll_pitch_yaw(q, rpy + 2 * math.pi), rpy + 2 * math.pi,
                               atol=1e-9)


def test_a_lifted_dataset_reads_back_through_its_map_and_mask_as_the_lifted_episodes(
        lifted, tmp_path):
    # reconstruct → read_lerobot with the map (and the mask) → the lifted demonstrations on
    # the fps grid: modes 0 where lifted, their masks, their poses to float32
    from ifrecon.io.feature_map import load_feature_map
    from ifrecon.io.lerobot_lifted import LiftedEpisode, on_grid

    _, out, via = lifted
    with_mask = _map(tmp_path, "sip-puff", "mask = { feature = 'observation.commanded' }\n")
    back = read_lerobot(out, load_feature_map(with_mask))
    assert len(back) == len(via)
    for e, d in zip(back, via):
        grid = on_grid(LiftedEpisode(d, d, np.arange(len(d))), 100.0)
        assert e.is_lifted and len(e) == len(grid.held)
        np.testing.assert_array_equal(e.time, np.arange(len(e)) / 100)
        np.testing.assert_array_equal(e.mode, grid.mode)
        np.testing.assert_array_equal(e.mask, grid.mask)
        np.testing.assert_array_equal(e.position, grid.position.astype(np.float32))
        np.testing.assert_array_equal(e.gripper, grid.gripper.astype(np.float32))
        assert quat.angle_between(e.orientation, grid.orientation).max() < 1e-5
    # lifted again through that map, the mask goes back into its own feature
    again = tmp_path / "again"
    assert main(["reconstruct", str(out), "-o", str(again), "--features", str(with_mask)]) == 0
    assert json.loads((again / "meta" / "info.json").read_text())["features"] == \
        json.loads((out / "meta" / "info.json").read_text())["features"]
    # without the mask, a lifted sample's mode 0 is refused, naming what is missing
    with pytest.raises(BadInput, match=r"in 1 … 7 \(0, a lifted sample, only with a 'mask'"):
        read_lerobot(out, load_feature_map(_map(tmp_path, "sip-puff", name="plain.toml")))


def test_with_a_robot_the_joints_that_execute_the_lifted_poses_are_written(tmp_path, xarm,
                                                                           capsys):
    root = write_dataset(tmp_path / "ds", [staircase(PICK_AND_PLACE[:4], "sip-puff")])
    features = _map(tmp_path, "sip-puff")
    out = tmp_path / "out"
    assert main(["reconstruct", str(root), "-o", str(out), "--features", str(features),
                 "--robot", "xarm7"]) == 0
    got = read_frames(out)
    info = json.loads((out / "meta" / "info.json").read_text())
    assert info["features"]["observation.joints"]["shape"] == [xarm.nv]
    assert info["ifrecon"]["lift"] == "kinematic"
    position, _ = xarm.poses(got["observation.joints"].astype(float))
    assert np.abs(position - got["observation.state"][:, :3]).max() < 2e-3  # [m]
    episodes = pq.read_table(out / "meta" / "episodes" / "chunk-000" /
                             "file-000.parquet").to_pydict()
    assert episodes["feasible"] == [True]
    # an unmapped feature of the name the joints would go under is not overwritten
    info = json.loads((root / "meta" / "info.json").read_text())
    info["features"]["observation.joints"] = info["features"]["action"]
    (root / "meta" / "info.json").write_text(json.dumps(info))
    assert main(["reconstruct", str(root), "-o", str(tmp_path / "again"), "--features",
                 str(features), "--robot", "xarm7"]) == 2
    assert "has a feature 'observation.joints'" in capsys.readouterr().err


def test_a_dataset_in_several_data_files_is_carried_whole(tmp_path):
    # lerobot splits big datasets over chunk-*/file-*.parquet; the rows of all of them count,
    # in file order, whatever file an episode's frames are in
    demos = [_moving([1] * 20 + [2] * 25), _moving([3] * 15 + [1] * 30)]
    root = write_dataset(tmp_path / "ds", demos)
    given = read_frames(root)
    data = root / DATA
    table = pq.read_table(data)
    data.unlink()
    (root / "data" / "chunk-001").mkdir()
    pq.write_table(table.slice(0, 30), root / "data" / "chunk-000" / "file-000.parquet")
    pq.write_table(table.slice(30), root / "data" / "chunk-001" / "file-000.parquet")
    out = tmp_path / "out"
    assert main(["reconstruct", str(root), "-o", str(out), "--features",
                 str(_map(tmp_path, "joystick")), "--epsilon", "1000000"]) == 0
    got = read_frames(out)
    for name, values in given.items():
        np.testing.assert_array_equal(got[name], values, err_msg=name)


def test_a_dataset_without_an_index_column_gets_none(tmp_path):
    root = write_dataset(tmp_path / "ds", [_moving([1] * 20 + [2] * 25)])
    table = pq.read_table(root / DATA)
    pq.write_table(table.drop_columns(["index"]), root / DATA)
    info = json.loads((root / "meta" / "info.json").read_text())
    del info["features"]["index"]
    (root / "meta" / "info.json").write_text(json.dumps(info))
    out = tmp_path / "out"
    assert main(["reconstruct", str(root), "-o", str(out), "--features",
                 str(_map(tmp_path, "joystick"))]) == 0
    got = read_frames(out)
    assert "index" not in got and len(got["frame_index"]) == 45

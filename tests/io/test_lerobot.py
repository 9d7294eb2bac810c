"""ifrecon/io/lerobot.py: the LeRobot v3-layout export."""

import json

import numpy as np
import pytest

from ifrecon import load, save
from ifrecon.core.dataset import STATE_NAMES, Episode, build
from ifrecon.io.lerobot import episode_sources
from ifrecon.learn.dataset import prepare_dataset
from tests.conftest import simple_demo
from tests.io.lerobot_schema import (
    REFERENCE,
    assert_no_bool_observation,
    assert_reference_schema,
    schema,
)
from tests.io.simulated import simulated_export


def test_lerobot_export_round_trips(dataset, tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    from ifrecon.io.lerobot import to_lerobot

    out = to_lerobot(dataset, tmp_path / "lerobot", robot_type="xarm7")
    info = json.loads((out / "meta" / "info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["total_episodes"] == 3
    assert info["features"]["observation.state"]["names"] == list(STATE_NAMES)
    table = pq.read_table(out / "data" / "chunk-000" / "file-000.parquet").to_pydict()
    np.testing.assert_allclose(np.array(table["observation.state"]), dataset.states, atol=1e-6)
    np.testing.assert_allclose(np.array(table["action"]), dataset.actions, atol=1e-6)
    assert table["episode_index"] == dataset.episode_index.tolist()
    eps = pq.read_table(out / "meta" / "episodes" / "chunk-000" / "file-000.parquet").to_pydict()
    assert sum(eps["length"]) == info["total_frames"] == len(dataset.states)
    assert eps["tasks"][0] == ["cut food"]


@pytest.fixture(scope="module")
def two(pick_place):
    """A raw dataset of two episodes of two tasks, the second starting at 5 s."""
    later = simple_demo(30, time=5 + np.arange(30) * 0.01)
    return build([Episode(pick_place, None, None, "", "pick"),
                  Episode(later, None, None, "", "another")], "raw")


def test_episode_sources_are_the_episodes_files_that_exist(tmp_path):
    save(simple_demo(20), tmp_path / "a.csv")
    ds = prepare_dataset([load(tmp_path / "a.csv"), simple_demo(20, source="gone.csv"),
                          simple_demo(20)], lift="raw")
    assert episode_sources(ds) == [str(tmp_path / "a.csv")]


def test_frame_index_and_timestamp_restart_with_each_episode(two, tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    from ifrecon.io.lerobot import to_lerobot

    out = to_lerobot(two, tmp_path / "lr")
    table = pq.read_table(out / "data" / "chunk-000" / "file-000.parquet").to_pydict()
    n0 = len(two.episodes[0].demo)
    assert table["frame_index"] == [*range(n0), *range(30)]
    assert table["index"] == list(range(n0 + 30))
    assert table["timestamp"][n0] == 0.0
    assert table["timestamp"][-1] == pytest.approx(0.29, abs=1e-6)


def test_tasks_are_indexed_in_name_order(two, tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    from ifrecon.io.lerobot import to_lerobot

    out = to_lerobot(two, tmp_path / "lr")
    tasks = pq.read_table(out / "meta" / "tasks.parquet").to_pydict()
    # the task strings are the (pandas) index, as lerobot writes and reads them
    assert tasks == {"task_index": [0, 1], "__index_level_0__": ["another", "pick"]}
    table = pq.read_table(out / "data" / "chunk-000" / "file-000.parquet").to_pydict()
    n0 = len(two.episodes[0].demo)
    assert table["task_index"] == [1] * n0 + [0] * 30


def test_episodes_table_gives_each_episodes_frame_range(two, tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    from ifrecon.io.lerobot import to_lerobot

    out = to_lerobot(two, tmp_path / "lr")
    eps = pq.read_table(out / "meta" / "episodes" / "chunk-000" / "file-000.parquet")
    eps = eps.to_pydict()
    n0 = len(two.episodes[0].demo)
    assert eps["dataset_from_index"] == [0, n0]
    assert eps["dataset_to_index"] == [n0, n0 + 30]
    assert eps["feasible"] == [None, None]


def test_info_records_the_robot_type_and_the_folder_is_marked_as_ifrecon_s(two, tmp_path):
    pytest.importorskip("pyarrow")
    from ifrecon.io.lerobot import to_lerobot
    from ifrecon.io.ownership import written_by_ifrecon

    out = to_lerobot(two, tmp_path / "lr", robot_type="jaco2")
    info = json.loads((out / "meta" / "info.json").read_text())
    # lerobot wants an integer rate; the dataset's median is 100 Hz up to rounding
    assert info["robot_type"] == "jaco2" and info["fps"] == 100 == round(two.fps)
    assert isinstance(info["fps"], int)
    assert info["splits"] == {"train": "0:2"} and written_by_ifrecon(out)


def test_an_export_onto_an_episodes_own_file_is_refused(tmp_path):
    pytest.importorskip("pyarrow")
    from ifrecon.exceptions import OutputRefused
    from ifrecon.io.lerobot import to_lerobot

    src = tmp_path / "a.csv"
    save(simple_demo(20), src)
    ds = prepare_dataset([load(src)], lift="raw")
    with pytest.raises(OutputRefused, match="is the input"):
        to_lerobot(ds, src, overwrite=True)
    assert load(src).equals(simple_demo(20))


def test_the_export_has_the_schema_lerobot_itself_writes(two, tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    from ifrecon.io.lerobot import to_lerobot

    out = to_lerobot(two, tmp_path / "lr", robot_type="xarm7")
    info, stats = assert_reference_schema(out, ("timestamp", "frame_index", "episode_index",
                                                "index", "task_index", "observation.state",
                                                "action"))
    assert_no_bool_observation(out)
    data = out / "data" / "chunk-000" / "file-000.parquet"
    table = pq.read_table(data).to_pydict()
    state = np.array(table["observation.state"])
    np.testing.assert_allclose(stats["observation.state"]["mean"], state.mean(axis=0),
                               rtol=1e-6, atol=1e-7)
    assert stats["observation.state"]["count"] == [len(state)]
    # every frame on the fixed-rate grid within lerobot's tolerance
    ts, fi = np.array(table["timestamp"]), np.array(table["frame_index"])
    assert np.abs(ts - fi / info["fps"]).max() <= 1e-4
    # which dimensions the person commanded: the lift's mask, per frame
    commanded = np.array(table["observation.commanded"])
    n0 = len(two.episodes[0].demo)
    assert set(np.unique(commanded)) <= {0.0, 1.0}
    # float32 × 7 as lerobot stores one (the reference's action)
    assert schema(data)["observation.commanded"] == schema(
        REFERENCE / "data" / "chunk-000" / "file-000.parquet")["action"]
    np.testing.assert_array_equal(commanded[:n0], two.episodes[0].demo.mask)
    assert info["features"]["observation.commanded"]["dtype"] == "float32"


def test_the_kinematic_lifts_joints_are_exported(tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    from ifrecon.io.lerobot import to_lerobot

    d = simple_demo(40)
    joints = np.linspace(0.0, 1.0, 40)[:, None] * np.ones(7)
    ds = build([Episode(d.with_(joints=joints), None, True, task="t")], "kinematic")
    out = to_lerobot(ds, tmp_path / "lr")
    info = json.loads((out / "meta" / "info.json").read_text())
    assert info["features"]["observation.joints"]["shape"] == [7]
    table = pq.read_table(out / "data" / "chunk-000" / "file-000.parquet").to_pydict()
    np.testing.assert_allclose(np.array(table["observation.joints"]),
                               joints[:len(table["observation.joints"])], atol=1e-7)


def test_an_episode_off_the_grid_is_resampled_onto_it(tmp_path):
    # the paper's lift drops samples: its times jump; lerobot wants t = frame / fps
    pq = pytest.importorskip("pyarrow.parquet")
    from ifrecon.io.lerobot import to_lerobot

    d = simple_demo(40)
    time = d.time - d.time[0]
    time[20:] += 0.05  # five samples dropped
    d = d.with_(time=time)
    ds = build([Episode(d, None, None, task="t")], "paper")
    out = to_lerobot(ds, tmp_path / "lr")
    info = json.loads((out / "meta" / "info.json").read_text())
    table = pq.read_table(out / "data" / "chunk-000" / "file-000.parquet").to_pydict()
    n = len(table["frame_index"])
    assert n == 45 and info["total_frames"] == 45 and info["fps"] == 100
    ts = np.array(table["timestamp"])
    np.testing.assert_allclose(ts, np.arange(45) / 100, atol=1e-6)
    state = np.array(table["observation.state"])
    s, _ = ds.episode(0)
    for j in range(8):
        np.testing.assert_allclose(state[:, j], np.interp(np.arange(45) / 100, time, s[:, j]),
                                   rtol=1e-6, atol=1e-6)
    commanded = np.array(table["observation.commanded"])
    held = np.searchsorted(time, np.arange(45) / 100 + 1e-9, side="right") - 1
    np.testing.assert_array_equal(commanded, d.mask[held])


@pytest.mark.slow  # out of the default run (issue 14: under 4 minutes); make test runs it
def test_exports_of_simulated_pours_have_continuous_rotations_on_a_fixed_grid(tmp_path, xarm):
    # the pour turns the tool by more than half a radian: the exported rotation vectors must
    # not jump by 2π, the quaternions not flip, and every frame must sit on the fps grid
    pq = pytest.importorskip("pyarrow.parquet")
    from ifrecon.io.lerobot import to_lerobot
    from ifrecon.learn.dataset import prepare_dataset
    from ifrecon.sim.simulate import simulate

    demos = [simulate("pour", "sip-puff", xarm, np.random.default_rng(s))[0] for s in (0, 1)]
    for lift in ("raw", "paper"):
        ds = prepare_dataset(demos, lift=lift, task="pour")
        out = to_lerobot(ds, tmp_path / lift)
        info = json.loads((out / "meta" / "info.json").read_text())
        table = pq.read_table(out / "data" / "chunk-000" / "file-000.parquet").to_pydict()
        state = np.array(table["observation.state"])
        episode = np.array(table["episode_index"])
        ts, fi = np.array(table["timestamp"]), np.array(table["frame_index"])
        assert np.abs(ts - fi / info["fps"]).max() <= 1e-4
        for k in np.unique(episode):
            rv = state[episode == k, 3:6]
            assert np.abs(np.diff(rv, axis=0)).max() < 0.05, lift  # rad per frame
            assert np.linalg.norm(rv, axis=1).max() > 0.5  # it does turn
        for e in ds.episodes:  # the simulator's quaternions keep to one hemisphere
            q = e.demo.orientation
            assert (np.sum(q[1:] * q[:-1], axis=1) > 0).all(), lift


def test_an_export_reads_back_through_a_feature_map_as_the_frames_it_wrote(tmp_path):
    # export → read_lerobot → the same demonstrations, as far as float32 features hold them:
    # times frame_index / fps exactly, positions, gripper and joints the float32 values bit
    # for bit, orientations the rotation vectors' (relative to the episode's first, which is
    # the identity here, so the original orientations to float32)
    pytest.importorskip("pyarrow")
    from ifrecon.core import quaternion as quat
    from ifrecon.io.feature_map import feature_map
    from ifrecon.io.lerobot import to_lerobot
    from ifrecon.io.lerobot_dataset import read_lerobot

    n = 60
    turn = np.column_stack([0.02 * np.arange(n), np.zeros(n), 0.01 * np.arange(n)])
    joints = np.linspace(0.0, 1.0, n)[:, None] * np.linspace(0.1, 0.7, 7)
    demos = [simple_demo(n, orientation=quat.exp(turn), gripper=np.linspace(0, 1, n),
                         joints=joints),
             simple_demo(40, joints=joints[:40])]
    ds = build([Episode(d, None, True, task="t") for d in demos], "kinematic")
    out = to_lerobot(ds, tmp_path / "lr")
    fmap = feature_map({
        "position": {"feature": "observation.state", "names": ["x", "y", "z"]},
        "orientation": {"feature": "observation.state", "names": ["rx", "ry", "rz"],
                        "rotation": "rotvec"},
        "joints": {"feature": "observation.joints"}})
    back = read_lerobot(out, fmap)
    assert [len(e) for e in back] == [len(d) for d in demos]
    for k, (e, d) in enumerate(zip(back, demos)):
        states, _ = ds.episode(k)
        f32 = states.astype(np.float32).astype(np.float64)
        np.testing.assert_array_equal(e.time, np.arange(len(d)) / 100)
        np.testing.assert_array_equal(e.position, f32[:, :3])
        np.testing.assert_array_equal(e.position, d.position.astype(np.float32))
        np.testing.assert_array_equal(e.joints, d.joints.astype(np.float32))
        assert quat.angle_between(e.orientation, d.orientation).max() < 1e-6  # float32


@pytest.mark.slow  # out of the default run (issue 14: under 4 minutes); make test runs it
def test_a_simulated_export_has_the_objects_poses_as_its_environment_state(
        tmp_path, simulated_folder):
    # simulate → export: observation.environment_state (what ACT and Diffusion Policy take
    # without images) holds the cup's pose, frame by frame, with stats like every feature
    pq = pytest.importorskip("pyarrow.parquet")
    sims = simulated_folder
    out = simulated_export(sims, tmp_path, "lerobot", "lr")
    from ifrecon.sim.objects import environment_state

    info = json.loads((out / "meta" / "info.json").read_text())
    names = [f"cup.{c}" for c in ("x", "y", "z", "qx", "qy", "qz", "qw")]
    assert info["features"]["observation.environment_state"] == {
        "dtype": "float32", "shape": [7], "names": names}
    about = info["ifrecon"]["observation.environment_state"]
    assert about["objects"] == ["cup"] and about["task"] == "pick-and-place"
    assert "quaternion (x, y, z, w)" in about["layout"]
    data = out / "data" / "chunk-000" / "file-000.parquet"
    ref_data = REFERENCE / "data" / "chunk-000" / "file-000.parquet"
    assert schema(data)["observation.environment_state"] == \
        schema(ref_data)["observation.state"].replace("[8]", "[7]")
    hf = json.loads(pq.read_schema(data).metadata[b"huggingface"])["info"]["features"]
    assert hf["observation.environment_state"] == {
        "feature": {"dtype": "float32", "_type": "Value"}, "length": 7, "_type": "List"}
    ref_stats = json.loads((REFERENCE / "meta" / "stats.json").read_text())
    stats = json.loads((out / "meta" / "stats.json").read_text())["observation.environment_state"]
    assert set(stats) == set(ref_stats["observation.state"])
    table = pq.read_table(data).to_pydict()
    env = np.array(table["observation.environment_state"])
    np.testing.assert_allclose(stats["mean"], env.mean(axis=0), rtol=1e-6, atol=1e-7)
    ref_eps = schema(REFERENCE / "meta" / "episodes" / "chunk-000" / "file-000.parquet")
    eps = schema(out / "meta" / "episodes" / "chunk-000" / "file-000.parquet")
    for c, t in ref_eps.items():
        if c.startswith("stats/observation.state/"):
            assert eps[c.replace("observation.state", "observation.environment_state")] == t
    # the cup's pose: where the task stands it, then carried (the lifted demo's own, on the grid)
    demo = load(next(sims.glob("*.csv")))
    lifted = prepare_dataset([demo], lift="paper").episodes[0]
    assert lifted.environment is not None
    expected = environment_state(lifted.demo).values
    np.testing.assert_allclose(env[0], expected[0], atol=1e-6)
    np.testing.assert_allclose(env[-1], expected[-1], atol=1e-5)
    assert np.linalg.norm(env[-1, :3] - env[0, :3]) > 0.15
    np.testing.assert_allclose(np.linalg.norm(env[:, 3:], axis=1), 1.0, atol=1e-6)


def test_an_unlabelled_episode_takes_the_task_its_demonstration_records(tmp_path):
    # `ifrecon export` of simulated demos without --task gave ds[0]["task"] == "" (lerobot
    # 0.4.4, tools/check_exports_with_lerobot.py): the prompt of a language-conditioned policy
    pq = pytest.importorskip("pyarrow.parquet")
    h5py = pytest.importorskip("h5py")
    from ifrecon.io.lerobot import to_lerobot
    from ifrecon.io.robomimic import to_robomimic

    ds = build([Episode(simple_demo(20, task="pour"), None, None, task=""),
                Episode(simple_demo(20, task="pour"), None, None, task="my label"),
                Episode(simple_demo(20), None, None, task="")], "raw")
    out = to_lerobot(ds, tmp_path / "lr")
    tasks = pq.read_table(out / "meta" / "tasks.parquet").to_pydict()
    assert tasks["__index_level_0__"] == ["", "my label", "pour"]
    eps = pq.read_table(out / "meta" / "episodes" / "chunk-000" / "file-000.parquet")
    assert eps.column("tasks").to_pylist() == [["pour"], ["my label"], [""]]
    frames = pq.read_table(out / "data" / "chunk-000" / "file-000.parquet").to_pydict()
    assert frames["task_index"][0] == 2 and frames["task_index"][-1] == 0
    with h5py.File(to_robomimic(ds, tmp_path / "rm.hdf5"), "r") as f:
        assert [f[f"data/demo_{k}"].attrs["task"] for k in range(3)] == ["pour", "my label", ""]
        assert json.loads(f["data"].attrs["tasks"]) == ["", "my label", "pour"]

"""ifrecon/io/lerobot.py: the LeRobot v3-layout export."""

import json

import numpy as np
import pytest

from ifrecon import load, save
from ifrecon.core.dataset import STATE_NAMES, Episode, build
from ifrecon.io.lerobot import episode_sources
from ifrecon.learn.dataset import prepare_dataset
from tests.conftest import simple_demo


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
    assert tasks == {"task_index": [0, 1], "task": ["another", "pick"]}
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
    assert info["robot_type"] == "jaco2" and info["fps"] == two.fps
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

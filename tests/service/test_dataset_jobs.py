"""Export jobs, and jobs over a ROS bag's or a LeRobot dataset's episodes (their maps inline,
or in an archive sent with the recordings), on a real uvicorn: the files and reports the
command line gives of the same recordings — ROS bags written by rosbags (a ROS 2 bag folder, a
bare MCAP file) and a LeRobot dataset written by lerobot itself; bad maps and recordings
refused naming them; the client's archive jobs; the views of files', recordings' episodes'
(checked in place) and exports' results."""

import io
import json
import shutil
import tarfile
import zipfile
from pathlib import Path

import pytest

pytest.importorskip("rosbags", reason="the bags extra (rosbags) is not installed")
pytest.importorskip("pyarrow", reason="the learn extra (pyarrow) is not installed")

from ifrecon.cli import main
from ifrecon.client import Client
from ifrecon.examples import example_paths
from ifrecon.exceptions import BadParameter, RequestRefused
from ifrecon.io.atomic import MARKER
from ifrecon.io.exports import EXPORTERS
from ifrecon.service.schema import EXPORT_FORMATS
from tests.cli.recordings import TOPICS, features, short_demos, topics_toml, write_bag
from tests.io.lerobot_datasets import MAP, write_dataset
from tests.service.serving import TOKEN, Server

REFERENCE = Path(__file__).parents[1] / "io" / "data" / "lerobot-v3-reference"
"""A LeRobot v3 dataset written by lerobot 0.4.4 (two episodes of 30 frames)."""
POSES = {"position": {"feature": "observation.state", "names": ["x", "y", "z"]},
         "orientation": {"feature": "observation.state", "names": ["rx", "ry", "rz"],
                         "rotation": "rotvec"}}
"""The reference dataset's feature map for its poses (a check needs no more)."""
POSES_TOML = ("position = { feature = 'observation.state', names = ['x', 'y', 'z'] }\n"
              "orientation = { feature = 'observation.state', names = ['rx', 'ry', 'rz'], "
              "rotation = 'rotvec' }\n")


@pytest.fixture(scope="module")
def demos(xarm):
    """Three short simulated demonstrations (3 s at 100 Hz each)."""
    return short_demos(xarm, ("pour", "stir", "cut-food"))


@pytest.fixture(scope="module")
def root(tmp_path_factory, demos):
    """A --data-dir: demos/ (the two examples), a bag of three episodes, a LeRobot dataset."""
    data = tmp_path_factory.mktemp("datasets").resolve()
    (data / "demos").mkdir()
    for path in example_paths():
        shutil.copy(path, data / "demos" / path.name)
    write_bag(data / "bag", demos)
    write_dataset(data / "lerobot", demos)
    return data


@pytest.fixture(scope="module")
def server(root):
    s = Server("--data-dir", str(root), "--time-limit", "120")
    yield s
    s.stop()


@pytest.fixture(scope="module")
def client(server):
    with Client(server.url, token=TOKEN) as c:
        yield c


@pytest.fixture(scope="module")
def bags(tmp_path_factory, demos):
    """``study/``: ``run1`` (a ROS 2 bag folder of two episodes), ``run2.mcap`` (a bare MCAP
    file of one episode) and ``topics.toml``, their topic map."""
    folder = tmp_path_factory.mktemp("bags") / "study"
    folder.mkdir()
    write_bag(folder / "run1", demos[:2])
    write_bag(folder.parent / "run2", demos[2:])
    shutil.move(folder.parent / "run2" / "run2.mcap", folder / "run2.mcap")
    (folder / "topics.toml").write_text(topics_toml())
    return folder


def _files(folder):
    return {p.relative_to(folder).as_posix(): p.read_bytes()
            for p in sorted(folder.rglob("*")) if p.is_file() and p.name != MARKER}


def test_the_schemas_export_formats_are_the_exporters():
    assert list(EXPORT_FORMATS) == list(EXPORTERS)


def test_an_export_job_writes_the_dataset_ifrecon_export_writes(client, root, tmp_path,
                                                                capsys):
    job = client.submit_job("export", "demos", robot="xarm7", format="lerobot",
                            task="pick and place")
    state = client.wait(job, timeout=300)
    assert state["status"] == "done", state
    results = client.results(job)
    assert [r["status"] for r in results] == ["done", "done"]
    written = root / results[0]["output"]
    assert written == root / "jobs" / job / "dataset"
    out = tmp_path / "cli"
    assert main(["export", str(root / "demos"), "--format", "lerobot", "--robot", "xarm7",
                 "--task", "pick and place", "-o", str(out), "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    assert _files(written) == _files(out)
    assert f"{cli['episodes']} episodes, {cli['frames']} frames" in state["message"]


def test_a_bag_job_with_its_topic_map_inline_gives_the_clis_files(client, server, root,
                                                                  tmp_path, capsys):
    job = client.submit_job("reconstruct", "bag", topics=TOPICS, robot="xarm7")
    state = client.wait(job, timeout=300)
    assert state["status"] == "done" and state["progress"]["total"] == 3, state
    results = client.results(job)
    assert [r["file"] for r in results] == [f"bag#episode{k}" for k in range(3)]
    (tmp_path / "map.toml").write_text(topics_toml())
    out = tmp_path / "cli"
    assert main(["reconstruct", str(root / "bag"), "-o", str(out), "--topics",
                 str(tmp_path / "map.toml"), "--robot", "xarm7", "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    for entry, served in zip(cli, results, strict=True):
        name = f"episode_{results.index(served):03d}.csv"
        assert (root / served["output"]).read_bytes() == (out / name).read_bytes()
        assert served["result"] | {"output": None} == entry | {"output": None}
    page = client.view(results[1]["id"])  # the lifted episode alone: its raw is in the bag
    assert page.lstrip().lower().startswith("<!doctype html")


def test_a_lerobot_job_with_its_feature_map_inline_gives_the_clis_reports(client, root,
                                                                          tmp_path, capsys):
    job = client.submit_job("check", "lerobot", features=features(), robot="xarm7")
    assert client.wait(job, timeout=300)["status"] == "done"
    results = client.results(job)
    (tmp_path / "features.toml").write_text(MAP + "interface = 'sip-puff'\n")
    main(["check", str(root / "lerobot"), "--robot", "xarm7", "--features",
          str(tmp_path / "features.toml"), "--json"])
    cli = json.loads(capsys.readouterr().out)
    assert [r["result"] for r in results] == cli


def test_a_bad_inline_map_or_export_option_is_422_naming_it(server):
    post = server.client.post
    r = post("/v1/jobs", json={"kind": "check", "path": "bag", "robot": "xarm7",
                               "topics": {"pose": 5}})
    assert r.status_code == 422 and "request: 'topics'" in r.json()["detail"], r.text
    r = post("/v1/jobs", json={"kind": "check", "path": "bag", "robot": "xarm7",
                               "topics": "map.toml"})
    assert r.status_code == 422 and "'topics'" in r.json()["detail"]
    r = post("/v1/jobs", json={"kind": "export", "path": "demos", "format": "zip"})
    assert r.status_code == 422 and "'format'" in r.json()["detail"]
    r = post("/v1/jobs", json={"kind": "check", "path": "demos", "robot": "xarm7",
                               "format": "lerobot"})
    assert r.status_code == 422 and "export job's option" in r.json()["detail"]
    assert server.client.get("/healthz").status_code == 200


def test_the_client_submits_an_archive_and_refuses_what_is_none(client, tmp_path, capsys):
    archive = tmp_path / "demos.tar.gz"
    with tarfile.open(archive, "w:gz") as tar:
        for path in example_paths():
            tar.add(path, arcname=f"study/{path.name}")
    job = client.submit_archive("check", archive, robot="xarm7", table=0.0)
    assert client.wait(job, timeout=300)["status"] == "done"
    assert [r["status"] for r in client.results(job)] == ["done", "done"]
    with pytest.raises(RequestRefused, match="'kind'"):
        client.submit_archive("sort", archive)
    with pytest.raises(BadParameter, match="archive"):
        client.submit_archive("check", tmp_path / "demos.rar")


def _zip(folder, top=None):
    """``folder``'s files zipped (under ``top/`` when given), as bytes."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as z:
        for p in sorted(folder.rglob("*")):
            if p.is_file():
                name = p.relative_to(folder).as_posix()
                z.write(p, f"{top}/{name}" if top else name)
    return buffer.getvalue()


def _uploads(root):
    folder = root / "uploads"
    return sorted(folder.iterdir()) if folder.is_dir() else []


def test_a_zip_of_bags_with_their_map_in_it_gives_the_clis_files(client, server, root,
                                                                 bags, tmp_path, capsys):
    archive = tmp_path / "study.zip"
    archive.write_bytes(_zip(bags, "study"))
    job = client.submit_archive("reconstruct", archive, topics="topics.toml", epsilon=50)
    state = client.wait(job, timeout=300)
    assert state["status"] == "done" and state["progress"]["total"] == 3, state
    results = client.results(job)
    files = [r["file"].split("/study/", 1)[1] for r in results]
    assert files == ["run1#episode0", "run1#episode1", "run2.mcap"]
    outputs = [Path(r["output"]).relative_to(f"jobs/{job}").as_posix() for r in results]
    assert outputs == ["run1/episode_000.csv", "run1/episode_001.csv",
                       "run2/episode_000.csv"]
    for bag, name in (("run1", "run1"), ("run2.mcap", "run2")):
        out = tmp_path / name
        assert main(["reconstruct", str(bags / bag), "-o", str(out), "--topics",
                     str(bags / "topics.toml"), "--epsilon", "50"]) == 0
        capsys.readouterr()
        for entry in results:
            if Path(entry["output"]).parent.name == name:
                written = root / entry["output"]
                assert written.read_bytes() == (out / written.name).read_bytes()


def test_a_tar_of_a_lerobot_written_dataset_with_its_map_as_json_gives_the_clis_reports(
        client, tmp_path, capsys):
    archive = tmp_path / "reference.tar.gz"
    with tarfile.open(archive, "w:gz") as tar:
        tar.add(REFERENCE, arcname="reference")
    job = client.submit_archive("check", archive, robot="xarm7", features=POSES)
    state = client.wait(job, timeout=300)
    assert state["status"] == "done" and state["progress"]["done"] == 2, state
    results = client.results(job)
    assert [r["file"].rsplit("/", 1)[1] for r in results] == [
        "reference#episode0", "reference#episode1"]
    (tmp_path / "features.toml").write_text(POSES_TOML)
    main(["check", str(REFERENCE), "--robot", "xarm7", "--features",
          str(tmp_path / "features.toml"), "--json"])
    cli = json.loads(capsys.readouterr().out)
    assert len(cli) == 2
    for served, entry in zip(results, cli, strict=True):
        assert served["result"]["source"].split("#")[1] == entry["source"].split("#")[1]
        assert served["result"] | {"source": None} == entry | {"source": None}


def test_a_recording_that_cannot_be_read_fails_alone(client, root, bags, tmp_path):
    folder = tmp_path / "study"
    shutil.copytree(bags, folder)
    (folder / "broken.mcap").write_bytes(b"not an mcap file at all")
    archive = tmp_path / "study.zip"
    archive.write_bytes(_zip(folder))
    job = client.submit_archive("check", archive, robot="xarm7", topics=TOPICS)
    state = client.wait(job, timeout=300)
    assert state["status"] == "done" and state["progress"] == {"done": 3, "failed": 1,
                                                               "total": 4}, state
    (broken,) = [r for r in client.results(job) if r["status"] == "failed"]
    assert broken["file"].endswith("broken.mcap") and "broken.mcap" in broken["error"]
    assert str(root) not in broken["error"]  # the server's own folders are not said


@pytest.mark.parametrize("members,query,named", [
    ({"a.csv": b"time\n"}, {"topics": json.dumps(TOPICS)}, "no ROS bag"),
    ({"meta.txt": b"x"}, {"features": json.dumps(POSES)}, "no LeRobot dataset"),
    ({"b.mcap": b"junk"}, {"topics": "map.toml"}, "'map.toml' names no file"),
    ({"b.mcap": b"junk", "map.toml": b"pose = ["}, {"topics": "map.toml"},
     "map.toml: not a TOML topic map"),
    ({"b.mcap": b"junk"}, {"topics": "{not json"}, "query parameter 'topics' is not JSON"),
    ({"b.mcap": b"junk"}, {"topics": json.dumps(TOPICS | {"interface": "/etc/iface.toml"})},
     "a server reads no interface file"),
    ({"b.mcap": b"junk"}, {"topics": json.dumps(TOPICS)}, "b.mcap"),
])
def test_an_archive_job_refused_is_422_naming_why_and_keeps_nothing(server, root, members,
                                                                    query, named):
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as z:
        for name, data in members.items():
            z.writestr(name, data)
    before = _uploads(root)
    r = server.client.post("/v1/jobs", params={"kind": "check", "robot": "xarm7"} | query,
                           content=buffer.getvalue(), headers={"content-type": "application/zip"})
    assert r.status_code == 422, r.text
    assert named in r.json()["detail"]
    assert str(root) not in r.json()["detail"]
    assert _uploads(root) == before
    assert server.client.get("/healthz").status_code == 200


def _panel(page):
    """A view page's panel (the verdict, the legend, the plots of the trajectories shown):
    the same for the same demonstrations, where the 3-D scene's objects have fresh uuids."""
    start = page.index('<div id="ifrecon-panel">')
    return page[start:page.index("<script", start)]


def _shown(demo, robot, compare=None):
    from ifrecon.viz.show import show

    return _panel(show(demo, robot, compare=compare).html("ifrecon: x"))


def test_an_episode_checked_in_place_is_viewed_from_its_recording(client, root, bags, xarm):
    from ifrecon.io.bag_format import read_bag
    from ifrecon.io.topic_map import topic_map

    shutil.copytree(bags, root / "study", dirs_exist_ok=True)
    job = client.submit_job("check", "study/run1", robot="xarm7", topics=TOPICS)
    assert client.wait(job, timeout=300)["status"] == "done"
    second = client.results(job)[1]
    assert second["output"] is None  # checked in place: no file written
    page = client.view(second["id"])
    assert f"<title>ifrecon: {second['file']}</title>" in page
    episode = read_bag(root / "study" / "run1", topic_map(TOPICS))[1]
    first = read_bag(root / "study" / "run1", topic_map(TOPICS))[0]
    assert _panel(page) == _shown(episode, xarm)
    assert _panel(page) != _shown(first, xarm)  # the other episode's
    with pytest.raises(RequestRefused, match="viewed on that arm"):
        client.view(second["id"], robot="jaco2")


def test_a_lifted_episodes_view_has_its_raw_episode_as_the_ghost(client, root, bags, xarm):
    from ifrecon.io import load_trajectory
    from ifrecon.io.bag_format import read_bag
    from ifrecon.io.topic_map import topic_map

    shutil.copytree(bags, root / "study", dirs_exist_ok=True)
    job = client.submit_job("reconstruct", "study/run2.mcap", topics=TOPICS,
                            params={"epsilon": 50})
    assert client.wait(job, timeout=300)["status"] == "done"
    (entry,) = client.results(job)
    page = client.view(entry["id"], robot="xarm7")
    lifted = load_trajectory(root / entry["output"])
    (raw,) = read_bag(root / "study" / "run2.mcap", topic_map(TOPICS))
    assert _panel(page) == _shown(lifted, xarm, raw)
    assert _panel(page) != _shown(lifted, xarm)  # without the ghost


def _exported_view(client, root, arm):
    """An export job of demos/ with no robot (so the paper lift), its first result viewed on
    ``arm``: the page's panel, and the panels of the paper lift and the raw file on it."""
    from ifrecon.io import load
    from ifrecon.learn.dataset import prepare_dataset
    from ifrecon.robot.model import load_robot

    job = client.submit_job("export", "demos", format="lerobot", params={"epsilon": 50})
    assert client.wait(job, timeout=300)["status"] == "done"
    entry = client.results(job)[0]
    with pytest.raises(RequestRefused, match=r"\?robot="):
        client.view(entry["id"])
    page = client.view(entry["id"], robot=arm)
    assert client.view(entry["id"], robot=arm) == page  # kept, not made again
    raw, robot = load(root / entry["file"]), load_robot(arm)
    (episode,) = prepare_dataset([raw], lift="paper", epsilon=50).episodes
    return _panel(page), _shown(episode.demo, robot, raw), _shown(raw, robot)


def test_an_export_jobs_result_is_viewed_as_the_dataset_holds_it(client, root):
    page, lifted, raw = _exported_view(client, root, "xarm7")
    assert page == lifted
    assert page != raw  # the raw file alone


@pytest.mark.slow
def test_an_export_without_a_robot_is_viewed_as_its_paper_lift_on_any_arm(client, root):
    # the kinematic lift of these demonstrations on the Jaco2 differs from the paper's (on
    # the xArm7 they agree); 74 s: the checks of its view on an arm that cannot reach them, here
    page, lifted, _ = _exported_view(client, root, "jaco2")
    assert page == lifted


def test_a_job_over_a_folder_of_bags_runs_every_bags_episodes(client, root, bags):
    shutil.copytree(bags, root / "study", dirs_exist_ok=True)
    job = client.submit_job("check", "study", robot="xarm7", topics=TOPICS)
    state = client.wait(job, timeout=300)
    assert state["status"] == "done" and state["progress"]["done"] == 3, state
    assert [r["file"] for r in client.results(job)] == [
        "study/run1#episode0", "study/run1#episode1", "study/run2.mcap"]


def test_an_export_of_a_bags_episodes_is_viewed_from_the_bag(client, root, xarm):
    from ifrecon.io.bag_format import read_bag
    from ifrecon.io.topic_map import topic_map
    from ifrecon.learn.dataset import prepare_dataset

    job = client.submit_job("export", "bag", topics=TOPICS, format="lerobot", lift="paper")
    assert client.wait(job, timeout=300)["status"] == "done"
    entry = client.results(job)[2]
    raw = read_bag(root / "bag", topic_map(TOPICS))[2]
    (episode,) = prepare_dataset([raw], lift="paper").episodes
    assert _panel(client.view(entry["id"], robot="xarm7")) == _shown(episode.demo, xarm, raw)

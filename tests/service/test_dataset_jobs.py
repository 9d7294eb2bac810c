"""Export jobs, and jobs over a ROS bag's or a LeRobot dataset's episodes (their maps inline),
on a real uvicorn: the files and reports the command line gives; the client's archive jobs and
result views."""

import json
import shutil
import tarfile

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


@pytest.fixture(scope="module")
def root(tmp_path_factory, xarm):
    """A --data-dir: demos/ (the two examples), a bag of three episodes, a LeRobot dataset."""
    data = tmp_path_factory.mktemp("datasets").resolve()
    (data / "demos").mkdir()
    for path in example_paths():
        shutil.copy(path, data / "demos" / path.name)
    demos = short_demos(xarm, ("pour", "stir", "cut-food"))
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

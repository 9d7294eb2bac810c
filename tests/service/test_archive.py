"""Jobs from an uploaded archive on a real uvicorn: real zip and tar files extracted under
--data-dir give the CLI's results; hostile ones (a member climbing out, a link, a bomb, too
many members) are refused with a 4xx naming the member, and nothing of them is kept."""

import io
import json
import tarfile
import time
import zipfile
from pathlib import Path

import pytest

from ifrecon.cli import main
from ifrecon.examples import example_paths
from tests.service.serving import Server

httpx = pytest.importorskip("httpx")

ZIP = {"content-type": "application/zip"}
TGZ = {"content-type": "application/gzip"}


def _wait(client, job, seconds=120):
    for _ in range(int(seconds / 0.05)):
        state = client.get(f"/v1/jobs/{job}").json()
        if state["status"] in ("done", "failed", "cancelled", "interrupted"):
            return state
        time.sleep(0.05)
    raise AssertionError(f"job {job} still {state['status']}")


def _zip(members):
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in members.items():
            z.writestr(name, data)
    return buffer.getvalue()


def _tgz(members, links=()):
    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode="w:gz") as t:
        for name, data in members.items():
            info = tarfile.TarInfo(name)
            info.size = len(data)
            t.addfile(info, io.BytesIO(data))
        for name, target in links:
            info = tarfile.TarInfo(name)
            info.type, info.linkname = tarfile.SYMTYPE, target
            t.addfile(info)
    return buffer.getvalue()


def _examples():
    return {f"study/{p.name}": p.read_bytes() for p in example_paths()}


def _uploads(data):
    folder = data / "uploads"
    return sorted(folder.iterdir()) if folder.is_dir() else []


def test_a_zip_check_job_gives_the_clis_reports(jobs, tmp_path, capsys):
    r = jobs.client.post("/v1/jobs?kind=check&robot=xarm7", content=_zip(_examples()),
                         headers=ZIP)
    assert r.status_code == 202, r.text
    state = _wait(jobs.client, r.json()["id"])
    assert state["status"] == "done" and state["progress"]["done"] == 2
    served = {Path(r["file"]).name: r["result"] for r in
              jobs.client.get(f"/v1/jobs/{state['id']}/results").json()["results"]}
    folder = tmp_path / "study"
    folder.mkdir()
    for p in example_paths():
        (folder / p.name).write_bytes(p.read_bytes())
    assert main(["check", str(folder), "--robot", "xarm7", "--json"]) == 0
    for entry in json.loads(capsys.readouterr().out):
        name = Path(entry["source"]).name
        assert served[name] | {"source": None} == entry | {"source": None}


def test_a_tar_gz_reconstruct_job_writes_the_clis_files(jobs, data, tmp_path, capsys):
    r = jobs.client.post("/v1/jobs?kind=reconstruct&epsilon=50", content=_tgz(_examples()),
                         headers=TGZ)
    assert r.status_code == 202, r.text
    state = _wait(jobs.client, r.json()["id"])
    assert state["status"] == "done", state
    results = jobs.client.get(f"/v1/jobs/{state['id']}/results").json()["results"]
    out = tmp_path / "cli"
    assert main(["reconstruct", str(data / state["path"]), "-o", str(out),
                 "--epsilon", "50"]) == 0
    capsys.readouterr()
    assert len(results) == 2
    for entry in results:
        written = data / entry["output"]
        assert written.read_bytes() == (out / written.name).read_bytes()


@pytest.mark.parametrize("members,links,named", [
    ({"../evil.csv": b"time\n"}, (), "../evil.csv"),
    ({"/etc/evil.csv": b"time\n"}, (), "/etc/evil.csv"),
    ({"study/a.csv": b"time\n"}, (("study/link.csv", "/etc/passwd"),), "study/link.csv"),
])
def test_a_member_climbing_out_or_a_link_is_refused_naming_it(jobs, data, members, links,
                                                             named):
    before = _uploads(data)
    body, headers = (_tgz(members, links), TGZ) if links else (_zip(members), ZIP)
    r = jobs.client.post("/v1/jobs?kind=check&robot=xarm7", content=body, headers=headers)
    assert r.status_code == 422, r.text
    assert repr(named) in r.json()["detail"]
    assert _uploads(data) == before  # nothing of it kept
    assert not (data.parent / "evil.csv").exists()
    assert jobs.client.get("/healthz").status_code == 200


def test_a_zip_symlink_is_refused_naming_it(jobs):
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as z:
        info = zipfile.ZipInfo("study/up")
        info.external_attr = (0o120777 << 16)
        z.writestr(info, "../../..")
    r = jobs.client.post("/v1/jobs?kind=check&robot=xarm7", content=buffer.getvalue(),
                         headers=ZIP)
    assert r.status_code == 422 and "'study/up'" in r.json()["detail"]
    assert "symbolic link" in r.json()["detail"]


@pytest.fixture(scope="module")
def small(data):
    """A server whose archives may hold 1 MB extracted and 5 members."""
    server = Server("--data-dir", str(data), "--max-extract-mb", "1", "--max-members", "5")
    yield server
    server.stop()


def test_a_bomb_is_refused_with_413_naming_the_member(small, data):
    before = _uploads(data)
    bomb = _zip({"study/a.csv": b"0" * 1000, "study/zeros.csv": b"0" * (8 << 20)})
    assert len(bomb) < 20_000  # 8 MB of zeros deflate to a few kB
    r = small.client.post("/v1/jobs?kind=check&robot=xarm7", content=bomb, headers=ZIP)
    assert r.status_code == 413, r.text
    assert "'study/zeros.csv'" in r.json()["detail"] and "--max-extract-mb" in r.json()["detail"]
    assert _uploads(data) == before


def test_too_many_members_are_refused_with_413(small):
    many = _zip({f"study/{k}.csv": b"" for k in range(6)})
    r = small.client.post("/v1/jobs?kind=check&robot=xarm7", content=many, headers=ZIP)
    assert r.status_code == 413 and "6 members" in r.json()["detail"]


def test_not_an_archive_and_bad_options_are_422(jobs):
    r = jobs.client.post("/v1/jobs?kind=check&robot=xarm7", content=b"not a zip", headers=ZIP)
    assert r.status_code == 422 and "not a zip" in r.json()["detail"]
    r = jobs.client.post("/v1/jobs?kind=check", content=_zip(_examples()), headers=ZIP)
    assert r.status_code == 422 and "robot" in r.json()["detail"]
    r = jobs.client.post("/v1/jobs?kind=check&robot=xarm7&colour=red",
                         content=_zip(_examples()), headers=ZIP)
    assert r.status_code == 422 and "'colour'" in r.json()["detail"]


@pytest.mark.parametrize("members", [
    {"study/" + "x" * 300 + ".csv": b"time\n"},  # longer than a file name may be
    {"study/" + "x" * 300 + "/": b""},  # a folder of such a name
    {"study/a.csv": b"time\n", "study/a.csv/b.csv": b"time\n"},  # a file where a folder goes
])
def test_a_member_that_cannot_be_written_is_422_naming_it_not_the_servers_folder(jobs, data,
                                                                                 members):
    before = _uploads(data)
    r = jobs.client.post("/v1/jobs?kind=check&robot=xarm7", content=_zip(members), headers=ZIP)
    assert r.status_code == 422, r.text
    assert "cannot be extracted" in r.json()["detail"]
    assert str(data) not in r.json()["detail"]
    assert _uploads(data) == before


def test_an_archive_over_the_time_limit_is_504_and_nothing_of_it_is_kept(jobs, data):
    # 10,000 members take 2.0 s to extract here, over the server's 1 s limit: the worker is
    # killed mid-way (it cannot clean up after itself) and the server removes the folder
    many = _zip({f"study/d{k // 100}/f{k}.csv": b"time\n" for k in range(10_000)})
    before = _uploads(data)
    r = jobs.client.post("/v1/jobs?kind=check&robot=xarm7&topics=%7B%7D", content=many,
                         headers=ZIP)
    # a machine that extracts it within 1 s refuses it after: no bag in it for 'topics'
    assert r.status_code in (504, 422), r.text
    assert "time limit" in r.json()["detail"] or "no ROS bag" in r.json()["detail"]
    assert _uploads(data) == before
    assert jobs.client.get("/healthz").status_code == 200

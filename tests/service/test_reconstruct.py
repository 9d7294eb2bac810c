"""POST /v1/reconstruct and file uploads, on a real uvicorn: the library's results, bit for bit."""

import pytest

from ifrecon.cli import main
from ifrecon.examples import example_paths
from ifrecon.io import load
from ifrecon.lift.reconstruction import reconstruct
from ifrecon.service.work import demonstration, demonstration_json
from tests.service.serving import home_demo

httpx = pytest.importorskip("httpx")


@pytest.fixture(scope="module")
def source():
    return example_paths()[0]  # sip/puff pick-and-place, 2164 samples


def test_a_json_demonstration_is_lifted_as_the_library_lifts_it(server, source):
    demo = load(source)
    r = server.post("/v1/reconstruct", json={"demonstration": demonstration_json(demo),
                                             "params": {"epsilon": 50, "delta": 0.01}})
    assert r.status_code == 200, r.text
    body = r.json()
    rec = reconstruct(demo, epsilon=50, delta=0.01)
    assert demonstration(body["demonstration"]).equals(rec.demo)
    assert body["reconstruction"] == rec.to_dict() | {"source": "request"}
    assert body["feasibility"] is None
    assert set(body["demonstration"]) == set(demonstration_json(rec.demo))


def test_an_uploaded_csv_is_lifted_as_the_library_lifts_the_file(server, source):
    r = server.post("/v1/reconstruct", params={"epsilon": "50", "name": "demo.csv"},
                    content=source.read_bytes(), headers={"content-type": "text/csv"})
    assert r.status_code == 200, r.text
    rec = reconstruct(load(source), epsilon=50)
    assert demonstration(r.json()["demonstration"]).equals(rec.demo)
    assert r.json()["reconstruction"] == rec.to_dict() | {"source": "demo.csv"}


def test_format_csv_is_the_file_the_command_line_writes(server, source, tmp_path):
    out = tmp_path / "lifted.csv"
    assert main(["reconstruct", str(source), "-o", str(out), "--epsilon", "50"]) == 0
    r = server.post("/v1/reconstruct", params={"format": "csv", "epsilon": "50"},
                    content=source.read_bytes(), headers={"content-type": "text/csv"})
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/csv")
    assert r.content == out.read_bytes()
    as_json = server.post("/v1/reconstruct?format=csv", json={
        "demonstration": demonstration_json(load(source)), "params": {"epsilon": 50}})
    assert as_json.content == out.read_bytes()


def test_an_uploaded_npz_is_read_by_the_npz_reader(server, source, tmp_path):
    from ifrecon.io import save

    path = save(load(source), tmp_path / "demo.npz")
    r = server.post("/v1/reconstruct", content=path.read_bytes(),
                    headers={"content-type": "application/octet-stream"})
    assert r.status_code == 200, r.text
    assert demonstration(r.json()["demonstration"]).equals(reconstruct(load(source)).demo)


def test_a_malformed_upload_is_422_with_the_clis_message_and_the_server_stays_up(
        server, tmp_path, monkeypatch, capsys, xarm):
    bad = "time,x,y,z,qx,qy,qz,qw\n0,0.3,0,0.3,1,0,0,0\n0.01,0.3,0,zz,1,0,0,0\n"
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.csv").write_text(bad)
    assert main(["check", "bad.csv", "--robot", "xarm7"]) == 2
    cli = capsys.readouterr().err.strip().removeprefix("ifrecon: error: ")
    assert "'z'" in cli and "row 1" in cli
    r = server.post("/v1/check", params={"robot": "xarm7", "name": "bad.csv"},
                    content=bad.encode(), headers={"content-type": "text/csv"})
    assert r.status_code == 422 and r.json()["detail"] == cli
    garbage = server.post("/v1/check", params={"robot": "xarm7"}, content=b"PK\x03\x04junk",
                          headers={"content-type": "application/octet-stream"})
    assert garbage.status_code == 422 and "upload.npz" in garbage.json()["detail"]
    assert "/tmp" not in garbage.json()["detail"]  # the server's own paths stay its own
    assert server.post("/v1/check", params={"robot": "xarm7", "table": "high"}, content=b"",
                       headers={"content-type": "text/csv"}).status_code == 422
    assert server.post("/v1/check", content=b"x", headers={
        "content-type": "image/png"}).status_code == 415
    r = server.post("/v1/reconstruct", json={"demonstration": {"time": [0, 1]}})
    assert r.status_code == 422 and "'position'" in r.json()["detail"]
    r = server.post("/v1/reconstruct", json={"demonstration": demonstration_json(
        load(example_paths()[0])), "params": {"epsilon": -1}})
    assert r.status_code == 422 and "epsilon" in r.json()["detail"]
    r = server.post("/v1/reconstruct?format=xml", json={"demonstration": {}})
    assert r.status_code == 422 and "'format'" in r.json()["detail"]
    ok = server.post("/v1/check", json={"demonstration": home_demo(xarm), "robot": "xarm7"})
    assert ok.status_code == 200


def test_a_kinematic_lift_answers_the_lifted_check_as_check_json_gives_it(server, source, xarm):
    r = server.post("/v1/reconstruct", params={"robot": "xarm7"},
                    content=source.read_bytes(), headers={"content-type": "text/csv"})
    assert r.status_code == 200, r.text
    body = r.json()
    lifted = demonstration(body["demonstration"])
    assert lifted.joints is not None and lifted.robot == "xarm7"
    rec = reconstruct(load(source), robot=xarm)
    assert lifted.equals(rec.demo)
    assert body["feasibility"] == rec.feasibility.to_dict() | {"source": "upload.csv"}

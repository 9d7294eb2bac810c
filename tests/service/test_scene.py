"""Scenes in requests, on a real uvicorn: an inline scene (the scene format's JSON form) is
checked against as `check --scene` does; an inline mesh is refused (a server reads no file a
request names); a job's scene file in its archive is used."""

import io
import json
import time
import zipfile

import numpy as np

from ifrecon.cli import main
from ifrecon.io import save
from tests.service.serving import home_demo

BOX = {"obstacles": [{"name": "block", "type": "box", "size": [0.1, 0.1, 0.1],
                      "xyz": [0.0, 0.0, 0.0]}]}


def _box_at_the_tool(xarm):
    p, _ = xarm.fk(xarm.home)
    above = [float(v) for v in p + np.array([0.0, 0.0, 0.02])]
    return {"obstacles": [BOX["obstacles"][0] | {"xyz": above}]}


def test_an_inline_scene_is_checked_as_check_scene_checks_it(server, xarm, tmp_path, capsys):
    demo = home_demo(xarm)
    scene = _box_at_the_tool(xarm)
    r = server.post("/v1/check", json={"demonstration": demo, "robot": "xarm7",
                                       "scene": scene})
    assert r.status_code == 200, r.text
    served = r.json()
    assert not served["feasible"]
    from ifrecon.core.trajectory import PoseTrajectory

    path = tmp_path / "demo.npz"
    save(PoseTrajectory(time=np.array(demo["time"]), position=np.array(demo["position"]),
                        orientation=np.array(demo["orientation"])), path)
    (tmp_path / "scene.json").write_text(json.dumps(scene))
    assert main(["check", str(path), "--robot", "xarm7", "--scene",
                 str(tmp_path / "scene.json"), "--json"]) == 3
    cli = json.loads(capsys.readouterr().out)
    assert served | {"source": None} == cli | {"source": None}
    clear = server.post("/v1/check", json={"demonstration": demo, "robot": "xarm7",
                                           "scene": BOX | {"obstacles": [BOX["obstacles"][0]
                                                           | {"xyz": [2.0, 2.0, 2.0]}]}})
    assert clear.json()["feasible"]


def test_an_inline_mesh_and_a_bad_scene_are_422_naming_the_field(server, xarm):
    demo = home_demo(xarm)
    mesh = {"obstacles": [{"type": "mesh", "file": "/etc/passwd"}]}
    r = server.post("/v1/check", json={"demonstration": demo, "robot": "xarm7", "scene": mesh})
    assert r.status_code == 422 and "mesh" in r.json()["detail"]
    bad = {"obstacles": [{"type": "box", "size": [-1, 1, 1]}]}
    r = server.post("/v1/check", json={"demonstration": demo, "robot": "xarm7", "scene": bad})
    assert r.status_code == 422 and "'scene'" in r.json()["detail"]
    assert "size" in r.json()["detail"]


def test_a_job_uses_the_scene_file_in_its_archive(jobs, xarm, tmp_path):
    from ifrecon.core.trajectory import PoseTrajectory

    demo = home_demo(xarm)
    save(PoseTrajectory(time=np.array(demo["time"]), position=np.array(demo["position"]),
                        orientation=np.array(demo["orientation"])), tmp_path / "d.csv")
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as z:
        z.writestr("d.csv", (tmp_path / "d.csv").read_bytes())
        z.writestr("obstacles.json", json.dumps(_box_at_the_tool(xarm)))
    verdicts = []
    for query in ("", "&scene=obstacles.json"):
        r = jobs.client.post(f"/v1/jobs?kind=check&robot=xarm7{query}",
                             content=buffer.getvalue(),
                             headers={"content-type": "application/zip"})
        assert r.status_code == 202, r.text
        job = r.json()["id"]
        for _ in range(1200):
            if jobs.client.get(f"/v1/jobs/{job}").json()["status"] == "done":
                break
            time.sleep(0.05)
        (result,) = jobs.client.get(f"/v1/jobs/{job}/results").json()["results"]
        verdicts.append(result["result"]["feasible"])
    assert verdicts == [True, False]
    r = jobs.client.post("/v1/jobs?kind=check&robot=xarm7&scene=../../../etc/passwd",
                         content=buffer.getvalue(), headers={"content-type": "application/zip"})
    assert r.status_code == 422 and "inside the job's folder" in r.json()["detail"]

"""GET /v1/results/{id}/view on a real uvicorn: a job's result as the page `ifrecon view
--html` makes of it (a lift with its raw demonstration as the ghost), made once."""

import time
from pathlib import Path

import pytest

from tests.service.serving import Server


@pytest.fixture(scope="module")
def viewer(data):
    server = Server("--data-dir", str(data))
    yield server
    server.stop()


def _done(client, job):
    for _ in range(2400):
        state = client.get(f"/v1/jobs/{job}").json()
        if state["status"] in ("done", "failed"):
            return state
        time.sleep(0.05)
    raise AssertionError(state)


def test_a_lifts_view_is_the_page_view_html_makes_of_it(viewer, data, xarm):
    from ifrecon.io import load_trajectory
    from ifrecon.viz.show import show

    job = viewer.client.post("/v1/jobs", json={"kind": "reconstruct", "path": "demos",
                                               "params": {"epsilon": 50}}).json()["id"]
    assert _done(viewer.client, job)["status"] == "done"
    results = viewer.client.get(f"/v1/jobs/{job}/results").json()["results"]
    first = next(r for r in results if r["status"] == "done")
    r = viewer.client.get(f"/v1/results/{first['id']}/view?robot=xarm7")
    assert r.status_code == 200, r.text
    assert r.headers["content-type"].startswith("text/html")
    lifted, raw = data / first["output"], data / first["file"]
    page = show(load_trajectory(lifted), xarm, compare=load_trajectory(raw)).html(
        f"ifrecon: {first['file']}")
    # meshcat names each object with a fresh uuid: two makings of a page differ only there
    assert f"<title>ifrecon: {first['file']}</title>" in r.text
    assert abs(len(r.text) - len(page)) < 0.01 * len(page)
    again = viewer.client.get(f"/v1/results/{first['id']}/view?robot=xarm7")
    assert again.text == r.text  # the page kept, not made again
    assert len(list((data / "jobs" / job / "views").iterdir())) == 1


def test_a_view_needs_a_done_result_and_a_robot(viewer):
    job = viewer.client.post("/v1/jobs", json={"kind": "reconstruct", "path": "demos",
                                               "params": {"epsilon": 50}}).json()["id"]
    _done(viewer.client, job)
    results = viewer.client.get(f"/v1/jobs/{job}/results").json()["results"]
    failed = next(r for r in results if r["status"] == "failed")
    r = viewer.client.get(f"/v1/results/{failed['id']}/view?robot=xarm7")
    assert r.status_code == 409 and "failed" in r.json()["detail"]
    done = next(r for r in results if r["status"] == "done")
    r = viewer.client.get(f"/v1/results/{done['id']}/view")
    assert r.status_code == 422 and "?robot=" in r.json()["detail"]
    assert viewer.client.get(f"/v1/results/{job}-99/view").status_code == 404
    assert viewer.client.get("/v1/results/nope/view").status_code == 404
    assert Path(done["output"]).parent.name == job

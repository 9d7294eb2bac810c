"""ifrecon serve --time-limit: a request over it is 504, its worker is replaced, the pool serves.

On the jobs' server (conftest.py: --time-limit 1), after the jobs' tests.
"""

import time

import pytest

from ifrecon.io import save
from tests.service.serving import children, home_demo, sway

httpx = pytest.importorskip("httpx")


@pytest.fixture(scope="module")
def long(tmp_path_factory, xarm):
    """83 min at 100 Hz (32 MB): 2.7 s of tracking in-process here (load 2.4), against a 1 s
    limit; the short check below takes ~20 ms."""
    return save(sway(xarm, 500_000), tmp_path_factory.mktemp("long") / "long.npz")


def test_a_request_over_the_time_limit_is_504_and_the_next_one_succeeds(jobs, long, xarm):
    path = long
    before = children(jobs.proc.pid)
    replaced = jobs.client.get("/readyz").json()["replaced"]
    r = jobs.client.post("/v1/check", params={"robot": "xarm7", "search": "false"},
                         content=path.read_bytes(),
                         headers={"content-type": "application/octet-stream"})
    assert r.status_code == 504, r.text
    assert "time limit of 1 s" in r.json()["detail"]
    ok = jobs.client.post("/v1/check", json={"demonstration": home_demo(xarm),
                                             "robot": "xarm7"})
    assert ok.status_code == 200 and ok.json()["verdict"] == "feasible"
    ready = jobs.client.get("/readyz").json()
    assert ready["status"] == "ready" and ready["workers"] == 1
    assert ready["replaced"] == replaced | {"time_limit": replaced["time_limit"] + 1}
    after = children(jobs.proc.pid)
    if before is not None:  # the overrun worker is gone, a new one serves in its place
        assert len(after) == len(before) and before - after


def test_a_client_that_goes_away_has_its_work_stopped(jobs, long, xarm):
    path = long
    replaced = jobs.client.get("/readyz").json()["replaced"]
    with pytest.raises(httpx.ReadTimeout):  # it gives up after 0.3 s and hangs up
        jobs.client.post("/v1/check", params={"robot": "xarm7", "search": "false"},
                         content=path.read_bytes(), timeout=0.3,
                         headers={"content-type": "application/octet-stream"})
    for _ in range(200):  # the worker it had is replaced: cancelled, not at the 1 s limit
        now = jobs.client.get("/readyz").json()["replaced"]
        if now != replaced:
            break
        time.sleep(0.05)
    assert now == replaced | {"cancelled": replaced["cancelled"] + 1}
    jobs.wait_ready()
    ok = jobs.client.post("/v1/check", json={"demonstration": home_demo(xarm),
                                             "robot": "xarm7"})
    assert ok.status_code == 200


def test_a_time_limit_must_be_a_positive_duration(capsys):
    from ifrecon.cli import main

    with pytest.raises(SystemExit) as stop:
        main(["serve", "--time-limit", "0"])
    assert stop.value.code == 2 and "positive finite duration" in capsys.readouterr().err

"""Jobs over a folder under --data-dir, on a real uvicorn: the CLI's results, kept in SQLite."""

import json
import time
from pathlib import Path

import pytest

from ifrecon.cli import main
from ifrecon.examples import example_paths
from ifrecon.service.jobs import JobStore

httpx = pytest.importorskip("httpx")

def _wait(client, job, until=("done", "failed", "cancelled", "interrupted"), seconds=60):
    for _ in range(int(seconds / 0.02)):
        state = client.get(f"/v1/jobs/{job}").json()
        if state["status"] in until:
            return state
        time.sleep(0.02)
    raise AssertionError(f"job {job} still {state['status']}")


def test_a_reconstruct_job_gives_the_clis_files_and_summaries_and_reports_the_bad_file(
        jobs, data, tmp_path, capsys):
    r = jobs.client.post("/v1/jobs", json={"kind": "reconstruct", "path": "demos",
                                           "params": {"epsilon": 50}})
    assert r.status_code == 202, r.text
    job = r.json()["id"]
    state = _wait(jobs.client, job)
    assert state["status"] == "done"
    assert state["progress"] == {"done": 2, "failed": 1, "total": 3}
    results = {Path(r["file"]).name: r for r in
               jobs.client.get(f"/v1/jobs/{job}/results").json()["results"]}

    out = tmp_path / "cli"
    assert main(["reconstruct", str(data / "demos"), "-o", str(out), "--json",
                 "--epsilon", "50"]) == 2  # some file was bad
    cli = {Path(e["input"]).name: e for e in json.loads(capsys.readouterr().out)}
    assert set(results) == set(cli) == {p.name for p in example_paths()} | {"zz_malformed.csv"}
    for name, entry in cli.items():
        served = results[name]
        if "error" in entry:
            assert served["status"] == "failed" and served["error"] == entry["error"]
            continue
        assert served["status"] == "done"
        written = data / served["output"]
        assert written.parent == data / "jobs" / job
        assert written.read_bytes() == (out / name).read_bytes()
        assert served["result"] == entry | {"output": str(written)}


def test_a_path_outside_the_data_folder_is_refused(jobs, data, tmp_path):
    for path in ("..", "/etc", "demos/../../"):
        r = jobs.client.post("/v1/jobs", json={"kind": "check", "path": path, "robot": "xarm7"})
        assert r.status_code == 403 and "outside" in r.json()["detail"]
    (tmp_path / "secret.csv").write_text("time,x\n0,1\n")
    linked = data / "linked"
    linked.mkdir()
    (linked / "secret.csv").symlink_to(tmp_path / "secret.csv")
    r = jobs.client.post("/v1/jobs", json={"kind": "check", "path": "linked", "robot": "xarm7"})
    assert r.status_code == 403 and "links outside" in r.json()["detail"]
    assert jobs.client.post("/v1/jobs", json={"kind": "check", "path": "nope",
                                              "robot": "xarm7"}).status_code == 404
    r = jobs.client.post("/v1/jobs", json={"kind": "lift", "path": "demos"})
    assert r.status_code == 422 and "'kind'" in r.json()["detail"]
    r = jobs.client.post("/v1/jobs", json={"kind": "check", "path": "demos"})
    assert r.status_code == 422 and "robot" in r.json()["detail"]
    r = jobs.client.post("/v1/jobs", json={"kind": "reconstruct", "path": "demos",
                                           "params": {"epsilon": 0}})
    assert r.status_code == 422 and "epsilon" in r.json()["detail"]
    assert jobs.client.get("/v1/jobs/0123").status_code == 404
    for path in ("x" * 5000, "a\x00b", 7):  # too long for the file system, NUL, no text
        assert jobs.client.post("/v1/jobs", json={"kind": "check", "path": path,
                                                  "robot": "xarm7"}).status_code == 422
    deep = b"[" * 100_000 + b"]" * 100_000
    assert jobs.client.post("/v1/jobs", content=deep, headers={
        "content-type": "application/json"}).status_code == 422


def test_without_a_data_dir_jobs_say_to_start_with_one(server):
    r = server.post("/v1/jobs", json={"kind": "check", "path": ".", "robot": "xarm7"})
    assert r.status_code == 409 and "--data-dir" in r.json()["detail"]


def test_the_client_runs_a_check_job_whose_reports_are_the_clis(jobs, data, capsys):
    from ifrecon.client import Client
    from tests.service.serving import TOKEN

    with Client(jobs.url, token=TOKEN) as client:
        job = client.submit_job("check", "demos", robot="xarm7")
        state = client.wait(job, timeout=60)
        results = {Path(r["file"]).name: r for r in client.results(job)}
        assert client.jobs()[0] == state  # the newest first
    assert state["status"] == "done" and state["progress"]["failed"] == 1
    assert main(["check", str(data / "demos"), "--robot", "xarm7", "--json"]) == 2
    cli = {Path(e.get("input") or e["source"]).name: e
           for e in json.loads(capsys.readouterr().out)}
    assert set(cli) == set(results)
    for name, entry in cli.items():
        if "error" in entry:
            assert results[name]["error"] == entry["error"]
        else:
            assert results[name]["result"] == entry and results[name]["output"] is None


def test_a_cancelled_job_stops_and_its_files_not_run_say_so(jobs):
    job = jobs.client.post("/v1/jobs", json={"kind": "check", "path": "long",
                                             "robot": "xarm7", "search": False}).json()["id"]
    r = jobs.client.delete(f"/v1/jobs/{job}")
    assert r.status_code == 200 and r.json()["status"] == "cancelled"
    results = jobs.client.get(f"/v1/jobs/{job}/results").json()["results"]
    assert {r["status"] for r in results} == {"cancelled"}
    assert jobs.client.delete(f"/v1/jobs/{job}").status_code == 409


def test_a_job_running_when_the_server_stops_is_interrupted_after_a_restart(jobs, data):
    job = jobs.client.post("/v1/jobs", json={"kind": "check", "path": "long",
                                             "robot": "xarm7", "search": False}).json()["id"]
    assert _wait(jobs.client, job, until=("running",))["status"] == "running"
    jobs.restart()
    state = jobs.client.get(f"/v1/jobs/{job}").json()
    assert state["status"] == "interrupted" and "stopped" in state["message"]
    assert state["progress"]["done"] < 3
    statuses = [r["status"] for r in
                jobs.client.get(f"/v1/jobs/{job}/results").json()["results"]]
    assert "interrupted" in statuses


def test_a_job_left_running_by_a_killed_server_is_interrupted_when_the_store_opens(tmp_path):
    store = JobStore(tmp_path)
    job = store.create("check", "demos", {"robot": "xarm7"}, ["demos/a.csv", "demos/b.csv"])
    store.status(job, "running")
    store.finished(job, "demos/a.csv", {"verdict": "feasible"}, None, None)
    store.close()  # as a SIGKILL leaves it: nothing more written
    again = JobStore(tmp_path)
    state = again.get(job)
    assert state["status"] == "interrupted"
    assert state["progress"] == {"done": 1, "failed": 0, "total": 2}
    assert [r["status"] for r in again.results(job)] == ["done", "interrupted"]
    again.close()

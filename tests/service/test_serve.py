"""`ifrecon serve`: a real uvicorn on loopback, a real HTTP client."""

import pytest

from tests.service.serving import free_port, home_demo

httpx = pytest.importorskip("httpx")


def _home_demo(xarm, n=50):
    return home_demo(xarm, n)


def test_health_robots_and_a_check_answer(server, xarm):
    assert server.get("/healthz").json() == {"status": "ok"}
    assert "xarm7" in server.get("/v1/robots").json()["robots"]
    facts = server.get("/v1/robots/xarm7").json()
    assert facts["joints"] == list(xarm.joint_names) and facts["acceleration"][0] == 20.0
    assert "sip-puff" in server.get("/v1/interfaces").json()["interfaces"]
    r = server.post("/v1/check", json={"demonstration": _home_demo(xarm), "robot": "xarm7"})
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["verdict"] == "feasible" and body["samples"] == 50
    assert "/v1/check" in server.get("/openapi.json").json()["paths"]


def test_a_null_option_is_its_default(server, xarm):
    r = server.post("/v1/check", json={"demonstration": _home_demo(xarm), "robot": "xarm7",
                                       "solver": None, "search": None, "frame": None})
    assert r.status_code == 200 and r.json()["verdict"] == "feasible", r.text
    r = server.post("/v1/check", json={"demonstration": _home_demo(xarm), "robot": "xarm7",
                                       "search": "yes"})
    assert r.status_code == 422 and "'search'" in r.json()["detail"]


def test_bad_input_is_422_with_the_clis_message_and_the_server_stays_up(server, xarm):
    demo = _home_demo(xarm)
    demo["time"][10] = demo["time"][9]  # not increasing
    r = server.post("/v1/check", json={"demonstration": demo, "robot": "xarm7"})
    assert r.status_code == 422 and "time" in r.json()["detail"]
    r = server.post("/v1/check", json={"demonstration": _home_demo(xarm),
                                       "robot": "/etc/passwd"})
    assert r.status_code == 422 and "not served" in r.json()["detail"]
    assert server.post("/v1/check", content=b"{not json",
                       headers={"content-type": "application/json"}).status_code == 422
    deep = b"[" * 100_000 + b"]" * 100_000  # JSON's parser gives up: RecursionError
    r = server.post("/v1/check", content=deep, headers={"content-type": "application/json"})
    assert r.status_code == 422 and "not JSON" in r.json()["detail"]
    assert server.get("/v1/robots/nope").status_code == 404
    assert server.post("/v1/check", content=b"x" * (2 * 1024 * 1024)).status_code == 413
    assert server.get("/healthz").status_code == 200


def test_a_token_is_needed_for_all_but_health(server):
    url = str(server.base_url)
    with httpx.Client(base_url=url, timeout=10) as anonymous:
        assert anonymous.get("/healthz").status_code == 200
        assert anonymous.get("/v1/robots").status_code == 401
        wrong = {"Authorization": "Bearer nope"}
        assert anonymous.get("/v1/robots", headers=wrong).status_code == 401


def test_beyond_loopback_without_a_token_it_refuses_to_start(capsys):
    from ifrecon.cli import main

    assert main(["serve", "--host", "0.0.0.0", "--port", str(free_port())]) == 2
    assert "needs a token" in capsys.readouterr().err


def test_a_data_dir_that_is_not_a_folder_is_refused_before_serving(tmp_path, capsys):
    from ifrecon.cli import main

    assert main(["serve", "--port", str(free_port()), "--data-dir",
                 str(tmp_path / "nope")]) == 2
    assert "--data-dir" in capsys.readouterr().err

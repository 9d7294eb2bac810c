"""ifrecon.client against a real server: library objects back, the server's errors as ours."""

import json

import pytest

from ifrecon.cli import main
from ifrecon.examples import example_paths
from ifrecon.exceptions import BadInput, RequestRefused, ServiceError
from ifrecon.io import load, load_trajectory
from ifrecon.lift.reconstruction import reconstruct
from tests.service.serving import TOKEN, free_port

httpx = pytest.importorskip("httpx")
from ifrecon.client import Client, Reconstructed  # noqa: E402 - needs httpx


@pytest.fixture(scope="module")
def client(served):
    with Client(served.url, token=TOKEN, timeout=60) as c:
        yield c


def test_check_gives_the_report_check_json_prints(client, capsys):
    source = example_paths()[0]
    assert main(["check", str(source), "--robot", "xarm7", "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    assert client.check(source, robot="xarm7") == cli | {"source": source.name}
    as_json = client.check(load_trajectory(source), robot="xarm7")
    assert as_json == cli | {"source": "request"}
    assert client.check(load(source), robot="xarm7", table=None)["verdict"] == cli["verdict"]


def test_reconstruct_gives_a_demonstration_equal_to_the_librarys(client):
    source = example_paths()[1]  # joystick
    got = client.reconstruct(load(source), epsilon=40)
    assert isinstance(got, Reconstructed) and got.feasibility is None
    rec = reconstruct(load(source), epsilon=40)
    assert got.demo.equals(rec.demo)
    assert got.reconstruction["merges"] == rec.to_dict()["merges"]
    assert client.reconstruct(source, epsilon=40).demo.equals(rec.demo)
    assert client.reconstruct_csv(source, epsilon=40).startswith(b"# generator: ifrecon")


def test_the_servers_errors_are_ifrecon_errors_with_its_message(client, served):
    with pytest.raises(RequestRefused) as bad:
        client.check(example_paths()[0], robot="r2d2")
    assert isinstance(bad.value, BadInput) and bad.value.status == 422
    assert "not served" in str(bad.value)
    with pytest.raises(RequestRefused, match="--data-dir"):
        client.submit_job("check", "demos", robot="xarm7")
    with Client(served.url, token="wrong") as stranger, \
            pytest.raises(RequestRefused, match="bearer token"):
        stranger.robots()
    with Client(f"http://127.0.0.1:{free_port()}") as nobody, \
            pytest.raises(ServiceError, match="cannot reach"):
        nobody.robots()


def test_check_server_prints_the_servers_report(served, capsys):
    source = example_paths()[0]
    assert main(["check", str(source), "--robot", "xarm7", "--server", served.url,
                 "--token", TOKEN]) == 0
    on_server = json.loads(capsys.readouterr().out)
    assert main(["check", str(source), "--robot", "xarm7", "--json"]) == 0
    assert on_server == json.loads(capsys.readouterr().out) | {"source": source.name}
    assert main(["check", str(source), "--robot", "xarm7", "--server",
                 f"http://127.0.0.1:{free_port()}"]) == 2
    assert "cannot reach" in capsys.readouterr().err

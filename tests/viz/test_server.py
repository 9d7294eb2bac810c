"""ifrecon.viz.server: meshcat's server as a child process that logs to a file and stops.

The start-up logic is tested with stand-in children (a Python one-liner) in place of the
server; the last test runs the real one.
"""

import socket
import subprocess
import sys

import pytest

pytest.importorskip("meshcat", reason="the viz extra (meshcat) is not installed")

import ifrecon.viz.server as server_module
from ifrecon.exceptions import IfreconError
from ifrecon.viz.server import MeshcatServer, ServerError, free_port


@pytest.fixture
def child(monkeypatch):
    """Run ``code`` (a Python one-liner) instead of the meshcat server; keeps the processes."""
    started = []
    real = subprocess.Popen

    def use(code):
        def popen(cmd, **kw):
            started.append(real([sys.executable, "-c", code], **kw))
            return started[-1]

        monkeypatch.setattr(server_module.subprocess, "Popen", popen)
        return started

    return use


URL = "http://127.0.0.1:7001/static/"
SERVES = f"print('web_url={URL}', flush=True); import time; time.sleep(60)"


def test_free_port_is_bindable_now():
    port = free_port()
    assert 1024 <= port <= 65535
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", port))


def test_the_web_url_is_read_from_the_servers_log(child, tmp_path):
    child(SERVES)
    with MeshcatServer(log=tmp_path / "server.log") as server:
        assert server.web_url == URL
        assert server.zmq_url.startswith("tcp://127.0.0.1:")
        assert URL in (tmp_path / "server.log").read_text()


def test_leaving_the_context_stops_the_server(child, tmp_path):
    started = child(SERVES)
    with MeshcatServer(log=tmp_path / "server.log"):
        assert started[0].poll() is None
    assert started[0].poll() is not None


def test_close_is_idempotent(child, tmp_path):
    started = child(SERVES)
    server = MeshcatServer(log=tmp_path / "server.log")
    server.close()
    server.close()
    assert started[0].poll() is not None


def test_a_server_that_exits_raises_server_error_naming_its_log(child, tmp_path):
    child("raise SystemExit(3)")
    log = tmp_path / "server.log"
    with pytest.raises(ServerError, match=rf"meshcat server exited \(3\); see {log}"):
        MeshcatServer(log=log)


def test_a_server_that_gives_no_url_in_time_is_stopped_and_raises(child, tmp_path):
    started = child("import time; time.sleep(60)")
    with pytest.raises(ServerError, match=r"gave no URL within 0.3 s"):
        MeshcatServer(log=tmp_path / "server.log", timeout=0.3)
    assert started[0].poll() is not None


def test_server_error_is_an_ifrecon_error_but_not_bad_input():
    from ifrecon.exceptions import BadInput

    assert issubclass(ServerError, IfreconError) and not issubclass(ServerError, BadInput)


def test_server_runs_apart_logs_to_a_file_and_survives_disconnects():
    with MeshcatServer() as server:
        assert server.web_url.startswith("http://127.0.0.1:")
        port = int(server.web_url.split(":")[2].split("/")[0])
        for _ in range(30):  # clients that connect to the websocket and vanish
            with socket.create_connection(("127.0.0.1", port), timeout=5) as s:
                s.sendall(b"GET /websocket HTTP/1.1\r\nHost: x\r\nUpgrade: websocket\r\n"
                          b"Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZQ==\r\n"
                          b"Sec-WebSocket-Version: 13\r\n\r\n")
        import meshcat
        import meshcat.geometry as g
        from meshcat.visualizer import ViewerWindow

        vis = meshcat.Visualizer(window=ViewerWindow(zmq_url=server.zmq_url,
                                                     start_server=False, server_args=[]))
        vis["box"].set_object(g.Box([0.1, 0.1, 0.1]))  # still answers
        assert "<html" in vis.static_html().lower()
        assert server.log.is_file()
    assert server.proc.poll() is not None  # stopped

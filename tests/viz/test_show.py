"""meshcat visual inspection (issue 6): scene, static page, server, and a real browser."""

import shutil
import socket
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")
pytest.importorskip("meshcat", reason="the viz extra (meshcat) is not installed")

from ifrecon import reconstruct, save
from ifrecon.cli import main
from ifrecon.robot.model import load_robot
from ifrecon.sim.simulate import simulate
from ifrecon.viz import show
from ifrecon.viz.server import MeshcatServer

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def reconstruction():
    robot = load_robot("xarm7")
    demo, _, _ = simulate("stir", "sip-puff", robot, np.random.default_rng(0))
    return reconstruct(demo, robot=robot)


@pytest.fixture(scope="module")
def page(reconstruction, tmp_path_factory):
    path = tmp_path_factory.mktemp("view") / "view.html"
    show(reconstruction, "xarm7").save_html(path)
    return path


def test_static_page_is_self_contained(page):
    text = page.read_text()
    assert "MeshCat.Viewer" in text
    assert "src=\"http" not in text and "src='http" not in text  # no network needed
    assert text.count("data:application/octet-binary;base64") == 1  # one decoder, many blobs


def test_scene_has_both_arms_paths_boundaries_and_animation(reconstruction):
    import umsgpack

    view = show(reconstruction, "xarm7")
    cmds = [umsgpack.unpackb(c) for c in view.window.commands]
    paths = {c.get("path", "") for c in cmds}
    assert any(p.startswith("/meshcat/robot/") for p in paths)
    assert any(p.startswith("/meshcat/ghost/") for p in paths)
    assert {"/meshcat/paths/raw", "/meshcat/paths/smoothed",
            "/meshcat/paths/reconstructed"} <= paths
    assert any(p.startswith("/meshcat/boundaries/") for p in paths)
    anim = [c for c in cmds if c["type"] == "set_animation"]
    assert len(anim) == 1 and anim[0]["options"]["play"]
    colours = {c["object"]["materials"][0]["color"] for c in cmds
               if c["type"] == "set_object" and c["path"].startswith("/meshcat/paths/")}
    assert {0x000000, 0x2ca02c, 0xd62ad6} <= colours  # Figure 6's black, green, magenta


def test_infeasible_samples_are_marked(tmp_path):
    import umsgpack

    from ifrecon.feasibility.check import check_feasibility
    from tests.kinematics_helpers import demo_from_joints

    robot = load_robot("xarm7")
    path = np.tile(robot.home, (200, 1))
    path[:, 3] = np.radians(np.linspace(60, -20, 200))
    demo = demo_from_joints(robot, path)
    report = check_feasibility(demo, robot)
    view = show(report, robot, compare=demo)
    assert any(umsgpack.unpackb(c).get("path") == "/meshcat/infeasible"
               for c in view.window.commands)


def test_server_runs_apart_logs_to_a_file_and_survives_disconnects(reconstruction):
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


def test_view_cli_html_and_bad_input(tmp_path, reconstruction, capsys):
    raw, lifted = tmp_path / "raw.csv", tmp_path / "lifted.csv"
    save(reconstruction.raw, raw)
    save(reconstruction.demo, lifted)
    out = tmp_path / "v.html"
    assert main(["view", str(lifted), "--compare", str(raw), "--robot", "xarm7",
                 "--html", str(out)]) == 0
    assert out.stat().st_size > 100_000
    assert main(["view", str(tmp_path / "none.csv"), "--robot", "xarm7", "--html",
                 str(out)]) == 2


def _screenshot(page: Path, budget_ms: int, out: Path) -> np.ndarray:
    from PIL import Image  # matplotlib brings pillow

    hung = 0
    for _ in range(3):  # headless Chromium's virtual-time budget now and then never expires
        with tempfile.TemporaryDirectory() as profile:
            try:
                subprocess.run(
                    [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                     "--disable-background-networking", "--disable-component-update",
                     "--disable-sync", f"--user-data-dir={profile}", "--window-size=800,600",
                     f"--virtual-time-budget={budget_ms}", f"--screenshot={out}",
                     page.as_uri()], capture_output=True, timeout=60, check=False)
            except subprocess.TimeoutExpired:
                hung += 1
                continue
        if out.is_file():
            break
    if hung == 3:
        # a browser that never finishes says nothing about the page; one that renders it
        # wrong still fails the pixel checks below
        pytest.skip("headless Chromium hung three times (its virtual-time budget never "
                    "expired); the page was not judged")
    assert out.is_file(), "Chromium wrote no screenshot"
    return np.asarray(Image.open(out).convert("RGB"), dtype=float)


def _foreground(img: np.ndarray) -> np.ndarray:
    """Pixels that differ from their row's background (the sky is a vertical gradient)."""
    background = np.median(img, axis=1, keepdims=True)
    return np.abs(img - background).sum(axis=2) > 60


@pytest.mark.skipif(CHROMIUM is None, reason="Chromium is not installed (apt-get install "
                    "chromium); CI installs it")
@pytest.mark.slow
def test_real_browser_renders_the_robot_and_the_animation_moves(page, tmp_path):
    pytest.importorskip("PIL")
    early = _screenshot(page, 1500, tmp_path / "early.png")
    late = _screenshot(page, 9000, tmp_path / "late.png")
    h, w = early.shape[:2]
    centre = (slice(h // 4, 3 * h // 4), slice(w // 4, 3 * w // 4))
    fg = _foreground(early)[centre]
    assert fg.mean() > 0.02, f"only {fg.mean():.3%} non-background pixels where the arm stands"
    moved = (np.abs(early - late).sum(axis=2) > 30)[centre]
    assert moved.mean() > 0.002, "the two animation times look the same"

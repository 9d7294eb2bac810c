"""ifrecon.viz.show: the scene of a reconstruction or report, its page, and a real browser."""

import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")
pytest.importorskip("meshcat", reason="the viz extra (meshcat) is not installed")

from ifrecon import reconstruct
from ifrecon.robot.model import load_robot
from ifrecon.sim.simulate import simulate
from ifrecon.viz import show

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


@pytest.fixture(scope="module")
def swept():
    """A feasible 50-sample joint-0 sweep of the xArm7 that carries its joints."""
    from tests.kinematics_helpers import demo_from_joints

    robot = load_robot("xarm7")
    path = np.tile(robot.home, (50, 1))
    path[:, 0] = np.linspace(0, 0.2, 50)
    return demo_from_joints(robot, path, with_joints=True)


@pytest.fixture(scope="module")
def alone(swept):
    """The sweep shown alone, with three boundaries, as unpacked commands."""
    import umsgpack

    view = show(swept, "xarm7", boundaries=[(0, ("task: gripper",)), (5, ("environment: x",)),
                                            (9, ())])
    return [umsgpack.unpackb(c) for c in view.window.commands]


def test_a_demonstration_alone_is_one_black_path_and_no_ghost(alone):
    paths = {c.get("path", "") for c in alone}
    assert not any(p.startswith("/meshcat/ghost/") for p in paths)
    lines = {c["path"]: c["object"]["materials"][0]["color"] for c in alone
             if c["type"] == "set_object" and c["path"].startswith("/meshcat/paths/")}
    assert lines == {"/meshcat/paths/demonstration": 0x000000}


def test_boundaries_are_coloured_by_their_first_reason(alone):
    colours = {c["path"]: c["object"]["materials"][0]["color"] for c in alone
               if c["type"] == "set_object" and c["path"].startswith("/meshcat/boundaries/")}
    assert colours == {"/meshcat/boundaries/0": 0x1f77b4, "/meshcat/boundaries/1": 0xff7f0e,
                       "/meshcat/boundaries/2": 0x888888}  # task, environment, short


def test_boundaries_sit_at_their_samples(alone, swept):
    import numpy.testing as npt

    placed = {c["path"]: c["matrix"] for c in alone
              if c["type"] == "set_transform" and c["path"].startswith("/meshcat/boundaries/")}
    npt.assert_allclose(np.asarray(placed["/meshcat/boundaries/1"]).reshape(4, 4).T[:3, 3],
                        swept.position[5], atol=1e-6)


def test_recorded_joints_are_shown_without_tracking(swept, monkeypatch):
    import importlib

    module = importlib.import_module("ifrecon.viz.show")  # ifrecon.viz.show is the function

    def no_tracking(*args):
        raise AssertionError("tracked although the demonstration has its joints")

    monkeypatch.setattr(module, "_joints_for", no_tracking)
    assert show(swept, "xarm7").window.commands


def test_an_object_it_cannot_show_is_refused():
    from ifrecon.exceptions import BadInput

    with pytest.raises(BadInput, match="cannot show a int; give a Demonstration"):
        show(5, "xarm7")


def test_a_feasibility_report_needs_its_demonstration(swept):
    from ifrecon.exceptions import BadInput
    from ifrecon.feasibility.check import check_feasibility

    report = check_feasibility(swept, load_robot("xarm7"))
    with pytest.raises(BadInput, match="needs its demonstration as compare="):
        show(report, "xarm7")


ATTEMPTS = 5


def _screenshot(page: Path, budget_ms: int, out: Path) -> np.ndarray:
    from PIL import Image  # matplotlib brings pillow

    hung = 0
    # headless Chromium's virtual-time budget now and then never expires (about 1 run in 8
    # here); a run that renders takes 2.5-4.5 s, so one that takes 15 s is given up on
    for _ in range(ATTEMPTS):
        # a browser killed on timeout leaves helpers writing to its profile for a moment:
        # removing it may find a file still being written (CI saw "Directory not empty")
        with tempfile.TemporaryDirectory(ignore_cleanup_errors=True) as profile:
            try:
                subprocess.run(
                    [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                     "--disable-background-networking", "--disable-component-update",
                     "--disable-sync", f"--user-data-dir={profile}", "--window-size=800,600",
                     f"--virtual-time-budget={budget_ms}", f"--screenshot={out}",
                     page.as_uri()], capture_output=True, timeout=15, check=False)
            except subprocess.TimeoutExpired:
                hung += 1
                continue
        if out.is_file():
            break
    if hung == ATTEMPTS:
        # a browser that never finishes says nothing about the page; one that renders it
        # wrong still fails the pixel checks below
        pytest.skip(f"headless Chromium hung {ATTEMPTS} times (its virtual-time budget never "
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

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
from ifrecon.viz import show
from tests.helpers import simulated

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def reconstruction(lifted_stir):
    return lifted_stir


@pytest.fixture(scope="module")
def page(reconstruction, tmp_path_factory):
    path = tmp_path_factory.mktemp("view") / "view.html"
    show(reconstruction, "xarm7").save_html(path)
    return path


def test_static_page_is_self_contained_and_light(page):
    text = page.read_text()
    assert "MeshCat.Viewer" in text
    assert "src=\"http" not in text and "src='http" not in text  # no network needed
    assert page.stat().st_size <= 2_000_000  # a 24 s lifted stir demo with its raw ghost


def test_scene_has_both_arms_paths_boundaries_and_animation(reconstruction):
    import umsgpack

    view = show(reconstruction, "xarm7")
    cmds = [umsgpack.unpackb(c) for c in view.window.commands]
    paths = {c.get("path", "") for c in cmds}
    assert any(p.startswith("/meshcat/robot/") for p in paths)
    assert any(p.startswith("/meshcat/demos/raw/arm/") for p in paths)
    assert {"/meshcat/demos/raw/path", "/meshcat/demos/smoothed/path"} <= paths
    assert any(p.startswith("/meshcat/demos/reconstructed/path/") for p in paths)
    assert any(p.startswith("/meshcat/boundaries/") for p in paths)
    anim = [c for c in cmds if c["type"] == "set_animation"]
    assert len(anim) == 1 and anim[0]["options"]["play"]
    colours = {c["object"]["materials"][0]["color"] for c in cmds
               if c["type"] == "set_object" and c["path"].startswith("/meshcat/demos/")
               and "/path" in c["path"]}
    assert {0x000000, 0x2ca02c} <= colours  # Figure 6's black and green


def test_the_lifted_path_is_coloured_by_the_lifts_decision_on_each_segment(reconstruction):
    import umsgpack

    from ifrecon.viz.colours import DECISION_COLOURS
    from ifrecon.viz.verdict import segment_decisions

    view = show(reconstruction, "xarm7")
    drawn = {c["path"].rsplit("/", 1)[1]: c["object"]["materials"][0]["color"]
             for c in map(umsgpack.unpackb, view.window.commands)
             if c["type"] == "set_object"
             and c["path"].startswith("/meshcat/demos/reconstructed/path/")}
    decisions = segment_decisions(reconstruction)
    assert len(decisions) == len(reconstruction.segments)
    assert reconstruction.count("accepted") and "accepted" in decisions
    for name, colour in drawn.items():
        k, decision = name.split("_", 1)
        assert decisions[int(k)] == decision and colour == DECISION_COLOURS[decision]
    assert "merge accepted" in view.panel  # the legend


def test_arms_share_their_meshes_in_the_page(reconstruction):
    view = show(reconstruction, "xarm7")
    from ifrecon.viz.meshes import link_meshes

    mesh = link_meshes(load_robot("xarm7"))[3]
    assert view.window.page.blob.count(mesh.vertices.tobytes()) == 1
    assert sum(c.count(mesh.vertices.tobytes()) for c in view.window.commands) == 2


@pytest.fixture(scope="module")
def bent():
    """An infeasible demo: joint 4 driven from 60° to -20°, the tool into the table."""
    from ifrecon.feasibility.check import check_feasibility
    from tests.kinematics_helpers import demo_from_joints

    robot = load_robot("xarm7")
    path = np.tile(robot.home, (200, 1))
    path[:, 3] = np.radians(np.linspace(60, -20, 200))
    demo = demo_from_joints(robot, path)
    return demo, check_feasibility(demo, robot)


def test_an_infeasible_demo_marks_its_first_failure_on_the_path_and_on_the_arm(bent):
    import umsgpack

    demo, report = bent
    assert not report.feasible
    view = show(report, "xarm7", compare=demo)
    cmds = [umsgpack.unpackb(c) for c in view.window.commands]
    placed = {c["path"]: c for c in cmds}
    assert "/meshcat/verdict/infeasible" in placed and "/meshcat/verdict/label" in placed
    at = np.asarray(placed["/meshcat/verdict/failure"]["matrix"]).reshape(4, 4).T[:3, 3]
    np.testing.assert_allclose(at, demo.position[report.first_failure], atol=1e-6)
    red = {c["path"].rsplit("/", 1)[1] for c in cmds if c["type"] == "set_object"
           and c["path"].startswith("/meshcat/verdict/arm/")
           and c["object"]["materials"][0]["color"] == 0xe00000}
    assert "touches tool" in report.failure.reason
    assert red == {"link7_0"}  # the tool hangs on the flange's link
    assert report.failure.reason in view.panel


def test_a_feasible_demo_marks_its_nearest_approach_to_a_limit_and_no_failure(swept):
    import umsgpack

    view = show(swept, "xarm7")
    paths = {umsgpack.unpackb(c).get("path") for c in view.window.commands}
    assert {"/meshcat/verdict/nearest-limit", "/meshcat/verdict/least-singular"} <= paths
    assert not any(p and p.startswith(("/meshcat/verdict/failure", "/meshcat/verdict/arm"))
                   for p in paths)
    assert view.marks.feasible and view.marks.joint in load_robot("xarm7").joint_names


def test_more_demos_compare_in_one_view_each_with_its_colour_and_toggle(reconstruction):
    import umsgpack

    view = show(reconstruction, "xarm7", others=[("paper lift", reconstruction.raw)])
    cmds = [umsgpack.unpackb(c) for c in view.window.commands]
    lines = {c["path"]: c["object"]["materials"][0]["color"] for c in cmds
             if c["type"] == "set_object" and c["path"].endswith("/path")}
    assert lines["/meshcat/demos/compare_0/path"] not in (0x000000, 0x2ca02c)
    assert any(c["path"].startswith("/meshcat/demos/compare_0/arm/") for c in cmds)
    assert view.demos == ["reconstructed", "raw", "smoothed", "compare_0"]
    for key in view.demos:
        assert f'data-path="/meshcat/demos/{key}"' in view.panel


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
    assert not any("/arm/" in p and p.startswith("/meshcat/demos/") for p in paths)
    lines = {c["path"]: c["object"]["materials"][0]["color"] for c in alone
             if c["type"] == "set_object" and c["path"].startswith("/meshcat/demos/")}
    assert lines == {"/meshcat/demos/demonstration/path": 0x000000}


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


def test_recorded_joints_are_shown_as_recorded(swept, monkeypatch):
    import importlib

    module = importlib.import_module("ifrecon.viz.show")  # ifrecon.viz.show is the function
    reports = []
    real = module._report_for

    def judged(*args):
        reports.append(real(*args))
        return reports[-1]

    monkeypatch.setattr(module, "_report_for", judged)
    assert show(swept, "xarm7").window.commands
    np.testing.assert_array_equal(reports[0].joints, swept.joints)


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


def _screenshot(page: Path, budget_ms: int, out: Path, size: str = "800,600") -> np.ndarray:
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
                     "--disable-sync", f"--user-data-dir={profile}", f"--window-size={size}",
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


def _pane(img: np.ndarray) -> np.ndarray:
    """The 3-D view: left of the panel (PANEL_WIDTH px on the right)."""
    from ifrecon.viz.show import PANEL_WIDTH

    return img[:, : img.shape[1] - PANEL_WIDTH]


def _share(mask: np.ndarray) -> float:
    return float(mask.mean())


def _red(img: np.ndarray) -> np.ndarray:
    """The failure's red (0xe00000, lit): strong red, little green and blue."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (r > 150) & (g < 70) & (b < 70)


def _brown(img: np.ndarray) -> np.ndarray:
    """The obstacles' brown (0x8c6d46, lit, over the sky): red > green > blue, muted."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (r > g + 8) & (g > b + 8) & (r - b > 30) & (r < 235) & (g > 40)


@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    """Two pages of a simulated stir demo lifted on the xArm7, rendered at 1280×800.

    Judged with the task's scene and a 4 cm block put on its path, the lifted demo is
    infeasible (the tool inside the block); without them, feasible. (The task's own scene
    alone is no collision since its bowl was made to fit the whisk.)
    """
    if CHROMIUM is None:
        pytest.skip("Chromium is not installed (apt-get install chromium); CI installs it")
    pytest.importorskip("PIL")
    from ifrecon.sim.simulate import scene_of

    robot = load_robot("xarm7")
    demo = simulated("stir", "sip-puff", "xarm7", 0)[0]
    from ifrecon.robot.scene import Obstacle, Scene

    task = scene_of("stir", robot)
    on_path = tuple(float(v) for v in demo.position[len(demo) * 3 // 5])
    scene = Scene((*task.obstacles, Obstacle("block", "box", (0.04, 0.04, 0.04), on_path)),
                  task.source)
    out = tmp_path_factory.mktemp("pixels")
    shots = {}
    for name, kw in (("infeasible", {"scene": scene}), ("feasible", {})):
        rec = reconstruct(demo, robot=robot, **kw)
        assert rec.feasibility.feasible == (name == "feasible")
        page = show(rec, robot, **kw).save_html(out / f"{name}.html")
        shots[name] = _screenshot(page, 2500, out / f"{name}.png", size="1280,800")
    shots["late"] = _screenshot(out / "feasible.html", 9000, out / "late.png", size="1280,800")
    return shots


@pytest.mark.slow
def test_the_arm_and_paths_fill_a_good_share_of_the_frame(pages):
    fg = _foreground(_pane(pages["feasible"]))
    assert _share(fg) > 0.06, f"only {_share(fg):.1%} of the 3-D view is not background"


@pytest.mark.slow
def test_the_scenes_obstacles_render(pages):
    with_scene, without = _share(_brown(_pane(pages["infeasible"]))), \
        _share(_brown(_pane(pages["feasible"])))
    assert with_scene > 0.10 and without < 0.02, (with_scene, without)


@pytest.mark.slow
def test_the_failure_marker_shows_for_an_infeasible_demo_only(pages):
    bad, good = _share(_red(_pane(pages["infeasible"]))), _share(_red(_pane(pages["feasible"])))
    assert bad > 0.002 and good < 0.0002, (bad, good)


@pytest.mark.slow
def test_the_plots_render_and_their_cursor_follows_the_animation(pages):
    from ifrecon.viz.show import PANEL_WIDTH

    panel = pages["feasible"][:, -PANEL_WIDTH:]
    r, g, b = panel[..., 0], panel[..., 1], panel[..., 2]
    coloured = (np.abs(r - g) + np.abs(g - b) + np.abs(r - b)) > 120  # the series' lines
    assert _share(coloured) > 0.003, f"{_share(coloured):.2%} coloured pixels in the panel"
    moved = np.abs(pages["late"][:, -PANEL_WIDTH:] - panel).sum(axis=2) > 100
    assert moved.sum() > 50, "the plots' cursor did not move with the animation"

"""ifrecon.cli.view: ``ifrecon view IN --robot R`` as a page or served for a while.

The scene itself is tested in tests/viz/test_show.py; here a fake ``show`` stands in where the
command's own logic is tested (serving, closing, which boundaries it asks for).
"""

import importlib

import pytest

from ifrecon import reconstruct, save
from ifrecon.cli import main
from tests.conftest import simple_demo

viz_show = importlib.import_module("ifrecon.viz.show")  # ifrecon.viz.show is also the function


@pytest.fixture(scope="module")
def reconstruction(lifted_stir):
    pytest.importorskip("meshcat", reason="the viz extra (meshcat) is not installed")
    return lifted_stir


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


class FakeView:
    def __init__(self):
        self.url = "http://127.0.0.1:7000/static/"
        self.closed = 0

    def close(self):
        self.closed += 1


@pytest.fixture
def shown(monkeypatch):
    """Replaces show(); records its arguments and the view it returned."""
    calls = []

    def fake(demo, robot, **kw):
        calls.append((demo, robot, kw, FakeView()))
        return calls[-1][3]

    monkeypatch.setattr(viz_show, "show", fake)
    return calls


@pytest.fixture
def demo_file(tmp_path):
    f = tmp_path / "d.csv"
    save(simple_demo(300), f)
    return f


def test_serving_prints_the_url_and_closes_the_view_after_the_seconds(demo_file, shown,
                                                                      capsys):
    assert main(["view", str(demo_file), "--robot", "xarm7", "--seconds", "0.05"]) == 0
    assert capsys.readouterr().out == "meshcat: http://127.0.0.1:7000/static/  (Ctrl-C to stop)\n"
    (_, robot, kw, view), = shown
    assert robot == "xarm7" and kw["serve"] is True and view.closed == 1


def test_ctrl_c_while_serving_stops_and_closes_the_view(demo_file, shown, monkeypatch, capsys):
    import ifrecon.cli.view as cmd

    def interrupt(seconds):
        raise KeyboardInterrupt

    monkeypatch.setattr(cmd.time, "sleep", interrupt)
    assert main(["view", str(demo_file), "--robot", "xarm7"]) == 0
    assert "stopped" in capsys.readouterr().err
    assert shown[0][3].closed == 1


def test_no_boundaries_are_drawn_without_a_raw_demonstration(demo_file, shown, capsys):
    main(["view", str(demo_file), "--robot", "xarm7", "--seconds", "0.01"])
    assert shown[0][2]["boundaries"] is None and shown[0][2]["compare"] is None


def test_with_compare_the_boundaries_of_the_lifted_demo_are_drawn(tmp_path, pick_place, shown,
                                                                   capsys):
    raw, lifted = tmp_path / "raw.csv", tmp_path / "lifted.csv"
    save(pick_place, raw)
    save(reconstruct(pick_place).demo, lifted)
    assert main(["view", str(lifted), "--compare", str(raw), "--robot", "xarm7",
                 "--seconds", "0.01"]) == 0
    kw = shown[0][2]
    assert kw["compare"].source == str(raw)
    assert kw["boundaries"] and all(0 <= s < len(shown[0][0]) for s, _ in kw["boundaries"])


@pytest.mark.parametrize("value", ["0", "-1", "never"])
def test_seconds_must_be_a_positive_duration(demo_file, shown, value, capsys):
    with pytest.raises(SystemExit) as stop:
        main(["view", str(demo_file), "--robot", "xarm7", "--seconds", value])
    assert stop.value.code == 2 and shown == []


@pytest.fixture
def with_scene(tmp_path):
    """A demo file whose metadata names a scene file beside it."""
    from dataclasses import replace

    from ifrecon.robot.scene import format_scene
    from ifrecon.sim.simulate import scene_of

    (tmp_path / "scene.toml").write_text(format_scene(scene_of("stir", "xarm7")))
    f = tmp_path / "d.csv"
    save(replace(simple_demo(300), scene="scene.toml"), f)
    return f


def test_the_scene_a_demo_records_is_drawn_and_scene_overrides_it(with_scene, tmp_path, shown,
                                                                  capsys):
    main(["view", str(with_scene), "--robot", "xarm7", "--seconds", "0.01"])
    assert str(shown[-1][2]["scene"]) == str(tmp_path / "scene.toml")
    other = tmp_path / "other.toml"
    other.write_text('[[obstacle]]\ntype = "sphere"\nradius = 0.1\n')
    main(["view", str(with_scene), "--robot", "xarm7", "--seconds", "0.01", "--scene",
          str(other)])
    assert shown[-1][2]["scene"] == str(other)


def test_camera_and_further_demos_reach_show(tmp_path, pick_place, shown, capsys):
    files = []
    for name, demo in (("lifted", reconstruct(pick_place).demo), ("raw", pick_place),
                       ("other", pick_place)):
        files.append(tmp_path / f"{name}.csv")
        save(demo, files[-1])
    assert main(["view", str(files[0]), "--compare", str(files[1]), "--compare",
                 str(files[2]), "--robot", "xarm7", "--camera", "top",
                 "--seconds", "0.01"]) == 0
    kw = shown[0][2]
    assert kw["camera"] == "top" and kw["compare"].source == str(files[1])
    assert [name for name, _ in kw["others"]] == [str(files[2])]


def test_an_unknown_camera_is_exit_2(demo_file, shown, capsys):
    with pytest.raises(SystemExit) as stop:
        main(["view", str(demo_file), "--robot", "xarm7", "--camera", "below"])
    assert stop.value.code == 2 and shown == []

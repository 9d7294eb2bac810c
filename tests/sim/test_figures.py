"""The paper's Figures 4–6 written from an evaluation's results."""

import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")
pytest.importorskip("matplotlib", reason="the plots extra (matplotlib) is not installed")

from ifrecon.sim.figures import figure4, figure5, figure6, write_figures
from tests.sim.results import pair

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("draw", [figure5, figure6])
def test_a_single_demo_figure_is_a_png_at_the_path(tmp_path, results, draw):
    path = draw(results[0], tmp_path / "f.png")
    assert path == tmp_path / "f.png"
    assert path.read_bytes().startswith(PNG) and path.stat().st_size > 5_000


def test_figure4_draws_every_task_and_interface(tmp_path, results):
    path = figure4(results, tmp_path / "f4.png")
    assert path.read_bytes().startswith(PNG) and path.stat().st_size > 10_000


def test_write_figures_writes_the_three_into_a_new_folder(tmp_path, results):
    out = tmp_path / "new" / "figures"
    paths = write_figures(results, str(out))
    assert [p.name for p in paths] == ["figure4_heatmaps.png",
                                       "figure5_dimensions_over_time.png", "figure6_paths.png"]
    assert all(p.parent == out and p.read_bytes().startswith(PNG) for p in paths)


def test_write_figures_draws_figure5_from_pick_and_place_under_the_joystick_and_figure6_from_the_largest_change(  # noqa: E501
        tmp_path, monkeypatch):
    results = [pair(t, i) for t in ("peg-in-hole", "pick-and-place")
               for i in ("joystick", "sip-puff")]
    for r, change in zip(results, (0.05, 0.31, 0.0, 0.2)):  # peg-in-hole / sip-puff changed most
        r.figure["path_change"] = change
    drawn = {}

    def record(name):
        def draw(result, path):
            drawn[name] = (result.task, result.interface)
            return path
        return draw

    import ifrecon.sim.figures as figures

    monkeypatch.setattr(figures, "figure4", lambda rs, p: p)
    monkeypatch.setattr(figures, "figure5", record("5"))
    monkeypatch.setattr(figures, "figure6", record("6"))
    write_figures(results, str(tmp_path))
    assert drawn == {"5": ("pick-and-place", "joystick"), "6": ("peg-in-hole", "sip-puff")}


def test_write_figures_falls_back_to_the_first_result(tmp_path, monkeypatch):
    results = [pair("stir", "joystick"), pair("stir", "sip-puff")]
    drawn = []
    import ifrecon.sim.figures as figures

    monkeypatch.setattr(figures, "figure4", lambda rs, p: p)
    monkeypatch.setattr(figures, "figure5", lambda r, p: drawn.append(r) or p)
    monkeypatch.setattr(figures, "figure6", lambda r, p: drawn.append(r) or p)
    write_figures(results, str(tmp_path))
    assert drawn == [results[0], results[0]]

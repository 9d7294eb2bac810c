"""Scenes of obstacles: the file format, and clearance between a scene and the arm."""

import json
import math

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from ifrecon.exceptions import BadInput
from ifrecon.robot.scene import (
    BadScene,
    ClearanceModel,
    Obstacle,
    Scene,
    format_scene,
    load_scene,
    parse_scene,
)

THREE = {"obstacle": [
    {"name": "table", "type": "box", "size": [1.2, 0.8, 0.04], "xyz": [0.5, 0.0, -0.02]},
    {"type": "sphere", "radius": 0.05, "xyz": [0.3, -0.2, 0.1]},
    {"type": "cylinder", "radius": 0.04, "length": 0.12, "xyz": [0.4, 0.2, 0.06],
     "rpy": [0.0, 0.0, 1.0]},
]}


def test_box_sphere_and_cylinder_parse_to_their_sizes():
    box, sphere, cylinder = parse_scene(THREE, "scene.toml").obstacles
    assert box == Obstacle("table", "box", (1.2, 0.8, 0.04), (0.5, 0.0, -0.02))
    assert sphere == Obstacle("sphere1", "sphere", (0.05,), (0.3, -0.2, 0.1))
    assert cylinder.kind == "cylinder" and cylinder.size == (0.04, 0.12)
    assert cylinder.rpy == (0.0, 0.0, 1.0) and box.rpy == (0.0, 0.0, 0.0)


def test_a_toml_scene_file_loads_and_records_its_source(tmp_path):
    f = tmp_path / "scene.toml"
    f.write_text('[[obstacle]]\ntype = "sphere"\nradius = 0.05\nxyz = [0.3, -0.2, 0.1]\n')
    scene = load_scene(f)
    assert scene.source == str(f)
    assert scene.obstacles == (Obstacle("sphere0", "sphere", (0.05,), (0.3, -0.2, 0.1)),)


def test_a_json_scene_file_lists_its_obstacles_under_obstacles(tmp_path):
    f = tmp_path / "scene.json"
    f.write_text(json.dumps({"obstacles": THREE["obstacle"]}))
    assert load_scene(f).obstacles == parse_scene(THREE, "x").obstacles


def test_a_scene_object_is_returned_as_is():
    scene = Scene(())
    assert load_scene(scene) is scene


@pytest.mark.parametrize(("data", "message"), [
    ({"obstacle": [{"type": "sphere", "radius": 0.05, "size": [1, 1, 1]}]},
     "obstacle 'sphere0': unknown key 'size' for a sphere"),
    ({"obstacle": [{"type": "cone"}]}, "type: found 'cone'"),
    ({"obstacle": [{"type": "box"}]}, "missing key 'size'"),
    ({"obstacle": [{"type": "sphere", "radius": 0.0}]}, "positive number"),
    ({"obstacle": [{"type": "sphere", "radius": True}]}, "positive number"),
    ({"obstacle": [{"type": "box", "size": [1, 1]}]}, "list of 3 positive numbers"),
    ({"obstacle": [{"type": "sphere", "radius": 1, "xyz": [0, math.nan, 0]}]}, "xyz"),
    ({"obstacles": [], "obstacle": []}, "both 'obstacle' and 'obstacles'"),
    ({"walls": []}, "unknown key 'walls'"),
    ({"obstacle": {"type": "box"}}, "expected a list"),
])
def test_a_bad_scene_is_refused_naming_the_file_and_the_problem(data, message):
    with pytest.raises(BadScene, match=message) as err:
        parse_scene(data, "my_scene.toml")
    assert "my_scene.toml" in str(err.value)


def test_a_missing_mesh_file_is_refused_with_the_scene(tmp_path):
    scene = tmp_path / "scene.toml"
    scene.write_text('[[obstacle]]\nname = "shelf"\ntype = "mesh"\nfile = "shelf.stl"\n')
    with pytest.raises(BadScene, match=r"obstacle 'shelf'.*shelf.stl: not found") as err:
        load_scene(scene)
    assert str(scene) in str(err.value)


def test_an_unreadable_scene_file_is_refused(tmp_path):
    with pytest.raises(BadScene, match="cannot read scene"):
        load_scene(tmp_path / "none.toml")


def test_a_scene_must_be_a_scene_or_a_path():
    with pytest.raises(BadInput, match="expected a Scene or the path"):
        load_scene(42)


@pytest.mark.parametrize(("kind", "size", "message"), [
    ("cone", (1.0,), "kind: found 'cone'"),
    ("sphere", (-0.1,), "size"),
    ("box", (0.1, 0.1), "expected 3 finite positive numbers"),
])
def test_an_obstacle_built_in_code_is_checked(kind, size, message):
    with pytest.raises(BadInput, match=message):
        Obstacle("o", kind, size)


def test_an_obstacle_is_placed_at_its_centre_turned_by_its_rpy():
    T = Obstacle("o", "box", (0.1, 0.2, 0.3), (0.4, 0.5, 0.6), (0.0, 0.0, math.pi / 2)
                 ).placement()
    np.testing.assert_allclose(T.translation, [0.4, 0.5, 0.6])
    np.testing.assert_allclose(T.rotation @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-15)


# ---------------------------------------------------------------- clearance
def _box_under_the_tool(xarm, gap):
    """A 10 cm thick box whose top is ``gap`` below the tool capsule's lowest point (the TCP)."""
    p, _ = xarm.fk(xarm.home)  # at home the xArm7's tool points straight down
    top = p[2] - gap  # the capsule ends at the tool centre point
    return Obstacle("block", "box", (0.2, 0.2, 0.1), (p[0], p[1], top - 0.05))


@pytest.mark.parametrize("gap", [0.05, 0.2])
def test_clearance_to_a_box_below_the_tool_is_the_gap(xarm, gap):
    cm = ClearanceModel(xarm, Scene((_box_under_the_tool(xarm, gap),)))
    distance, part, obstacle = cm.at(xarm.home)
    assert distance == pytest.approx(gap, abs=1e-9)
    assert (part, obstacle) == ("tool", "block")


def test_clearance_is_negative_inside_an_obstacle(xarm):
    cm = ClearanceModel(xarm, Scene((_box_under_the_tool(xarm, -0.01),)))
    assert cm.at(xarm.home)[0] < 0


def test_an_obstacle_above_the_arm_is_nearest_a_moving_link(xarm):
    lamp = Obstacle("lamp", "sphere", (0.05,), (0.0, 0.0, 0.7))
    cm = ClearanceModel(xarm, Scene((lamp,)))
    distance, part, _ = cm.at(xarm.home)
    assert part.startswith("link") and 0 < distance < 0.5
    # the base and the first link stand still relative to the table and are left out
    assert "link_base" not in cm.names and "link1" not in cm.names


def test_clearance_along_a_path_is_the_clearance_at_each_row(xarm):
    cm = ClearanceModel(xarm, Scene((_box_under_the_tool(xarm, 0.05),)))
    path = np.tile(xarm.home, (3, 1))
    path[:, 0] += [0.0, 0.2, 0.4]
    dist, pairs = cm.along(path)
    for k, row in enumerate(path):
        d, part, obstacle = cm.at(row)
        assert dist[k] == d and pairs[k] == (part, obstacle)
    assert dist[0] == pytest.approx(0.05, abs=1e-9) and dist[2] > dist[0]


def test_clearance_refuses_angles_of_the_wrong_length(xarm):
    cm = ClearanceModel(xarm, Scene(()))
    with pytest.raises(BadInput, match="ClearanceModel.at"):
        cm.at(np.zeros(6))


def test_an_empty_scene_has_infinite_clearance(xarm):
    assert ClearanceModel(xarm, Scene(())).at(xarm.home) == (math.inf, "", "")


def test_the_clearance_model_needs_a_scene_object(xarm):
    with pytest.raises(BadInput, match="expected a Scene"):
        ClearanceModel(xarm, "scene.toml")


def test_an_empty_scene_is_written_as_one_that_loads(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text(format_scene(Scene(())))
    assert load_scene(path).obstacles == ()

"""The paper's six ADL tasks as table-top scenes with ordered sub-goals."""

import math

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from ifrecon.exceptions import BadParameter
from ifrecon.robot.model import pin
from ifrecon.sim.geometry import point_clearance
from ifrecon.sim.paper import TASK_ORDER
from ifrecon.sim.tasks import (
    BOWL_R,
    FLIP,
    SIDE,
    STIR_C,
    STIR_R,
    STIR_TURNS,
    STIR_Z,
    TASKS,
    rotation_matrix,
    task,
)


def test_the_six_tasks_are_the_papers():
    assert set(TASKS) == set(TASK_ORDER) and len(TASKS) == 6


def test_a_task_is_found_by_name_and_an_unknown_one_lists_the_six():
    assert task("stir") is TASKS["stir"]
    with pytest.raises(BadParameter, match="pick-and-place, pour, peg-in-hole"):
        task("knit")


def test_rotations_apply_the_first_rotation_vector_first():
    a, b = (0.3, 0.0, 0.0), (0.0, 0.5, 0.0)
    expected = pin.exp3(np.array(b)) @ pin.exp3(np.array(a))
    np.testing.assert_allclose(rotation_matrix((a, b)), expected, atol=1e-15)
    np.testing.assert_array_equal(rotation_matrix(()), np.eye(3))


def test_side_turns_the_downward_tool_to_point_forward():
    np.testing.assert_allclose(rotation_matrix((SIDE,)) @ [0.0, 0.0, -1.0], [1.0, 0.0, 0.0],
                               atol=1e-15)


def test_flip_turns_the_forward_tool_upside_down_about_its_axis():
    # after SIDE the gripper points forward; the flip's half turn about x keeps it so
    R = rotation_matrix(FLIP)
    np.testing.assert_allclose(R @ [0.0, 0.0, -1.0], [1.0, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(R @ [0.0, 1.0, 0.0], [0.0, -1.0, 0.0], atol=1e-15)


def test_labels_are_the_reported_sub_goals_in_order():
    assert TASKS["pick-and-place"].labels == ["Cup picked up?", "Cup flipped?",
                                              "Cup placed down?"]
    assert TASKS["peg-in-hole"].labels == ["Peg inserted in hole?"]


def test_every_task_reports_a_sub_goal_and_no_drawn_mistake():
    for t in TASKS.values():
        assert t.labels, t.name
        assert not hasattr(t, "difficulty")  # failures emerge from the operator (issue 20)


@pytest.mark.parametrize("interface", ["sip-puff", "joystick"])
def test_the_stir_goes_round_its_turns_and_ends_where_it_began(interface):
    t = task("stir", interface)
    waypoints = {w.name: w for w in t.waypoints}
    turns = STIR_TURNS[interface]
    circle = [waypoints[f"stir {k}"].position for k in range(6 * turns)]
    assert circle[-1] == pytest.approx(waypoints["in the bowl"].position)
    cx, cy = STIR_C
    for p in circle:  # 5 cm from the bowl's centre, 6.5 cm inside its wall, 1 cm below its rim
        assert math.hypot(p[0] - cx, p[1] - cy) == pytest.approx(STIR_R) and STIR_R == 0.05
        assert p[2] == STIR_Z == 0.07 and BOWL_R - STIR_R == pytest.approx(0.065)
    # the paper's joystick users stirred further than its sip/puff users (Tables 2-3)
    assert STIR_TURNS["joystick"] > STIR_TURNS["sip-puff"]
    assert task("stir") is TASKS["stir"] and task("stir", "sip-puff") is TASKS["stir"]


def test_the_bowl_walls_stand_at_its_inner_radius():
    walls = [o.obstacle for o in TASKS["stir"].objects if "wall" in o.obstacle.name]
    assert len(walls) == 12
    # from the bowl's centre, at wall height, the nearest wall face is 11.5 cm away
    d = point_clearance(walls, np.array([[*STIR_C, 0.04]]))
    assert d[0] == pytest.approx(BOWL_R, abs=1e-12) and BOWL_R == 0.115


def test_the_brush_strokes_follow_the_head_at_ten_centimetres():
    head = next(o.obstacle for o in TASKS["brush-hair"].objects if o.obstacle.name == "head")
    strokes = [w for w in TASKS["brush-hair"].waypoints if w.name.startswith("stroke")]
    assert [w.name for w in strokes] == ["stroke 30°", "stroke 60°"]
    for w in strokes:
        assert math.dist(w.position, head.xyz) == pytest.approx(0.10)


def test_the_cup_stands_until_it_is_grasped():
    cup = next(o for o in TASKS["pick-and-place"].objects if o.obstacle.name == "cup")
    waypoints = TASKS["pick-and-place"].waypoints
    assert waypoints[cup.until - 1].name == "grasp" and cup.since == 0


def test_held_tools_start_with_the_gripper_closed():
    assert {t.name for t in TASKS.values() if t.gripper == 1.0} == {
        "peg-in-hole", "stir", "cut-food", "brush-hair"}

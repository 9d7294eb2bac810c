"""Scripted staircase demonstrations: what a limited interface records, made in code."""

import numpy as np
import pytest

from ifrecon.core import quaternion as quat
from ifrecon.core.interface import Interface
from ifrecon.exceptions import BadParameter
from ifrecon.sim.synthetic import (
    PICK_AND_PLACE,
    PICK_AND_PLACE_JOYSTICK,
    Sphere,
    staircase,
)


def test_a_move_runs_at_constant_speed_and_ends_exactly_at_its_distance():
    d = staircase([{"vx": 0.1}])  # 0.8 mm a sample at 0.08 m/s, 100 Hz: 125 samples
    assert len(d) == 1 + 125 + 20  # start, the move, the pause after it
    np.testing.assert_allclose(np.diff(d.position[:126, 0]), 0.0008, atol=1e-15)
    np.testing.assert_allclose(d.position[-1], [0.5, 0.0, 0.3], atol=1e-15)
    np.testing.assert_array_equal(d.time, np.arange(len(d)) * 0.01)


def test_a_last_partial_step_lands_on_the_distance():
    d = staircase([{"vx": -0.001}], speed=0.08)  # less than one 0.8 mm step
    assert len(d) == 1 + 2 + 20
    np.testing.assert_allclose(d.position[1:3, 0], [0.3992, 0.399], atol=1e-15)


def test_sip_puff_records_one_sample_of_each_mode_cycled_through():
    d = staircase([{"vx": 0.01}, {"vz": 0.01}])  # mode 1 → 3 passes mode 2
    first = 1 + 13 + 20  # start, 13 steps of vx (0.01 / 0.0008 = 12.5), pause
    assert d.mode[first] == 2 and d.mode[first + 1] == 3
    assert (d.mode[first + 1:first + 21] == 3).all()  # the pause after the switch
    np.testing.assert_array_equal(d.position[first], d.position[first - 1])


def test_a_direct_selection_interface_records_no_transients():
    direct = Interface("direct", (("vx",), ("vy",), ("vz",), ("g",)), cycles=False)
    d = staircase([{"vx": 0.01}, {"vz": 0.01}], direct)
    assert 2 not in d.mode.tolist()


def test_the_joystick_moves_two_dimensions_of_one_mode_at_once():
    d = staircase([{"vx": 0.04, "vy": -0.02}], "joystick")
    step = np.diff(d.position, axis=0)[0]
    np.testing.assert_allclose(step[:2], [0.0008, -0.0008], atol=1e-15)
    np.testing.assert_allclose(d.position[-1], [0.44, -0.02, 0.3], atol=1e-15)


def test_a_move_whose_dimensions_no_one_mode_reaches_is_refused():
    with pytest.raises(BadParameter, match="one mode of sip-puff"):
        staircase([{"vx": 0.1, "vy": 0.1}])


def test_the_gripper_ramps_linearly_to_its_target():
    d = staircase([{"g": 1.0}])
    assert d.mode[1:6].tolist() == [2, 3, 4, 5, 6]  # the script cycles up to mode 7
    moving = np.flatnonzero(np.diff(d.gripper) != 0)
    assert len(moving) == 100  # 1 s at the default 1/s
    np.testing.assert_allclose(np.diff(d.gripper)[moving], 0.01, atol=1e-12)
    assert d.gripper[-1] == 1.0 and (d.mode[moving + 1] == 7).all()


def test_rotations_turn_about_the_base_or_the_tool_axes():
    q0 = quat.exp(np.array([np.pi / 2, 0.0, 0.0]))  # tool turned a quarter about x
    tool = Interface("sp-tool", (("vx",), ("vy",), ("vz",), ("wx",), ("wy",), ("wz",),
                                 ("g",)), frame="tool")
    turn = [{"wz": 0.4}]
    base_end = staircase(turn, start_orientation=q0).orientation[-1]
    tool_end = staircase(turn, tool, start_orientation=q0).orientation[-1]
    dq = quat.exp(np.array([0.0, 0.0, 0.4]))
    assert quat.angle_between(base_end, quat.multiply(dq, q0)) < 1e-12
    assert quat.angle_between(tool_end, quat.multiply(q0, dq)) < 1e-12
    assert quat.angle_between(base_end, tool_end) > 0.1


def test_clearance_is_the_distance_to_the_nearest_sphere_surface():
    ahead, above = Sphere((0.5, 0.0, 0.3), 0.02), Sphere((0.4, 0.0, 0.35), 0.01)
    d = staircase([{"vx": 0.05}], obstacles=[ahead, above])  # from x = 0.40 to 0.45
    assert d.clearance[0] == pytest.approx(0.04)  # above: 5 cm to its centre, radius 1 cm
    assert d.clearance[-1] == pytest.approx(0.03)  # ahead: 5 cm to its centre, radius 2 cm
    assert staircase([{"vx": 0.05}]).clearance is None


def test_the_recording_names_its_robot_and_source():
    d = staircase([{"vx": 0.01}], robot="xarm7")
    assert d.robot == "xarm7" and d.source == "synthetic"


@pytest.mark.parametrize(("script", "interface"), [(PICK_AND_PLACE, "sip-puff"),
                                                   (PICK_AND_PLACE_JOYSTICK, "joystick")])
def test_the_shipped_pick_and_place_closes_and_reopens_the_gripper(script, interface):
    d = staircase(script, interface)
    changes = np.flatnonzero(np.abs(np.diff(d.gripper)) > 0)
    assert d.gripper[0] == 0.0 and d.gripper.max() == 1.0 and d.gripper[-1] == 0.0
    assert len(changes) == 200  # closed over 1 s, opened over 1 s

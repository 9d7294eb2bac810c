"""The simulated user: mode switches, sip/puff and joystick commands, choice of dimension."""

import numpy as np
import pytest

from ifrecon.core.interface import load_interface
from ifrecon.sim.operator import Operator, OperatorModel

# no randomness where it is not the point: fixed pauses and reactions, no long dwells, no tremor
STEADY = OperatorModel(pause=(0.1, 0.1), reaction=(0.2, 0.2), long_dwell=0.0, tremor=0.0)
TOL = np.full(6, 0.008)


def _operator(interface="sip-puff", model=STEADY, seed=0):
    return Operator(load_interface(interface), np.random.default_rng(seed), model)


def test_sip_puff_cycles_through_the_modes_between_then_pauses():
    op = _operator()
    out = op.switch_to(3)
    assert [m for m, _, _ in out] == [2] + [3] * 10  # one transient, then 0.1 s in mode 3
    assert op.mode == 3
    assert all(not twist.any() and rate == 0.0 for _, twist, rate in out)


def test_sip_puff_cycles_the_shorter_way_round():
    op = _operator()
    assert [m for m, _, _ in op.switch_to(6)] == [7] + [6] * 10  # 1 → 7 → 6, down


def test_the_joystick_button_cycles_forward_only():
    op = _operator("joystick")
    op.mode = 3
    assert [m for m, _, _ in op.switch_to(2)] == [4, 1] + [2] * 10


def test_switching_to_the_current_mode_records_nothing():
    assert _operator().switch_to(1) == []


def test_long_dwells_show_a_passed_mode_for_two_or_three_samples():
    op = _operator(model=OperatorModel(pause=(0.1, 0.1), long_dwell=1.0))
    modes = [m for m, _, _ in op.switch_to(3)]
    assert modes.count(2) in (2, 3) and modes[-10:] == [3] * 10


def test_the_gripper_moves_at_its_rate_until_it_reaches_the_goal():
    op = _operator()
    out = op.gripper(0.0, 1.0)
    rates = [rate for _, _, rate in out]
    # switch to mode 7 (one step down, no transient), pause, 100 samples at 1/s, pause
    assert rates == [0.0] * 10 + [1.0] * 100 + [0.0] * 10
    assert {m for m, _, _ in out} == {7}
    assert [rate for _, _, rate in _operator().gripper(1.0, 0.5)][10:60] == [-1.0] * 50


def test_choose_picks_the_largest_error_relative_to_its_tolerance():
    op = _operator()
    tolerance = np.array([0.01, 0.01, 0.01, 0.1, 0.1, 0.1])
    error = np.array([0.03, 0.0, 0.0, 0.2, 0.0, 0.0])  # 3 tolerances in x, 2 in wx
    assert op.choose(error, tolerance) == 0


def test_choose_gives_none_within_tolerance():
    assert _operator().choose(np.full(6, 0.008), TOL) is None


def test_choose_tries_another_dimension_while_one_is_stuck():
    op = _operator()
    error = np.array([0.05, 0.03, 0.0, 0.0, 0.0, 0.0])
    op.stuck.add(0)
    assert op.choose(error, TOL) == 1
    op.stuck.add(1)  # every dimension stuck: forget, and try the largest again
    assert op.choose(error, TOL) == 0 and not op.stuck


def test_the_joystick_finishes_its_modes_dimensions_before_switching():
    op = _operator("joystick")
    error = np.array([0.01, 0.0, 0.05, 0.0, 0.0, 0.0])  # z is larger but needs mode 2
    assert op.choose(error, TOL) == 0


def test_a_dimension_that_did_not_move_is_marked_stuck():
    op = _operator()
    op.last_dim = 2
    op.progress(np.array([0, 0, 0.1, 0, 0, 0]), np.array([0, 0, 0.0995, 0, 0, 0]))
    assert op.stuck == {2}
    op.progress(np.array([0, 0, 0.1, 0, 0, 0]), np.array([0, 0, 0.05, 0, 0, 0]))
    assert op.stuck == set()


def test_a_long_puff_overshoots_by_up_to_a_reaction_time():
    op = _operator()
    out = op.sip_puff(np.array([0.1, 0, 0, 0, 0, 0]), TOL, 0)  # 0.1 m at 5 cm/s: 200 samples
    moving = [twist for _, twist, _ in out if twist.any()]
    assert all(twist.tolist() == [0.05, 0, 0, 0, 0, 0] for twist in moving)
    # let go between half a reaction early and a whole reaction (20 samples) late
    assert 190 <= len(moving) <= 220
    assert not out[-1][1].any()  # then it stops


def test_a_small_error_is_fixed_with_a_short_tap_in_the_right_direction():
    op = _operator()
    out = op.sip_puff(np.array([0, -0.001, 0, 0, 0, 0]), TOL, 1)  # 2 samples' worth
    moving = [twist for _, twist, _ in out if twist.any()]
    assert op.mode == 2 and 1 <= len(moving) <= 3
    assert all(twist[1] == -0.05 for twist in moving)


def test_joystick_deflection_ramps_up_with_its_time_constant():
    op = _operator("joystick")
    out = op.joystick_chunk(np.array([0.1, 0, 0, 0, 0, 0]), TOL, 0, habit=False)
    assert len(out) == 30
    vx = np.array([twist[0] for _, twist, _ in out])
    # first order with α = dt / ramp = 0.1 toward full deflection (the error saturates it)
    expected = 0.05 * (1 - 0.9 ** np.arange(1, 31))
    np.testing.assert_allclose(vx, expected, atol=1e-15)


def test_joystick_deflection_is_proportional_below_saturation():
    op = _operator("joystick", OperatorModel(tremor=0.0, ramp=0.01))  # α = 1: no ramp
    error = np.array([0.005, -0.006, 0, 0, 0, 0])
    out = op.joystick_chunk(error, TOL, 0, habit=False)
    # deflection = error / (speed · gain): 0.005 / (0.05 · 0.35) of full speed
    np.testing.assert_allclose(out[-1][1][:2], [0.005 / 0.35, -0.006 / 0.35], atol=1e-15)


def test_the_joystick_leaves_an_axis_within_half_its_tolerance_alone():
    op = _operator("joystick", OperatorModel(tremor=0.0, ramp=0.01))
    out = op.joystick_chunk(np.array([0.005, -0.0035, 0, 0, 0, 0]), TOL, 0, habit=False)
    assert out[-1][1][0] > 0 and out[-1][1][1] == 0.0  # 3.5 mm < 4 mm: no deflection


def test_the_one_axis_habit_drives_only_the_chosen_dimension():
    op = _operator("joystick")
    out = op.joystick_chunk(np.array([0.1, 0.1, 0, 0, 0, 0]), TOL, 0, habit=True)
    assert all(twist[1] == 0.0 and twist[0] > 0 for _, twist, _ in out)


def test_drive_returns_nothing_once_the_waypoint_is_reached():
    op = _operator("joystick")
    op._u[:] = 0.4
    assert op.drive(np.zeros(6), TOL, habit=False) == []
    assert op.last_dim is None and not op._u.any()


@pytest.mark.parametrize("interface", ["sip-puff", "joystick"])
def test_every_command_is_in_the_mode_it_is_recorded_in(interface):
    op = _operator(interface, OperatorModel(), seed=3)
    error = np.array([0.04, -0.03, 0.02, 0.3, 0.0, -0.2])
    iface = load_interface(interface)
    for _ in range(6):
        for mode, twist, _ in op.drive(error, TOL, habit=False):
            allowed = [k for k, d in enumerate(("vx", "vy", "vz", "wx", "wy", "wz"))
                       if d in iface.modes[mode - 1]]
            assert not np.delete(twist, allowed).any()
        error = error * 0.5

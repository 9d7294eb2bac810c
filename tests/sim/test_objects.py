"""Where a simulated task's objects are (sim/objects.py): the environment state."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from ifrecon import load, save
from ifrecon.core import quaternion as quat
from ifrecon.exceptions import BadParameter
from ifrecon.lift.reconstruction import reconstruct
from ifrecon.robot.model import load_robot, pin
from ifrecon.robot.scene import Obstacle
from ifrecon.sim.geometry import TaskFrame
from ifrecon.sim.objects import environment_state, lowest_point, objects_of, released_heights
from ifrecon.sim.simulate import simulate
from ifrecon.sim.tasks import CUP_HEIGHT, CUP_Y, TASKS

XARM = load_robot("xarm7")


@pytest.fixture(scope="module")
def pick():
    demo, made, _ = simulate("pick-and-place", "sip-puff", XARM, np.random.default_rng(0))
    assert made == "" and demo.task == "pick-and-place"
    return demo


def test_every_task_lists_its_objects_without_the_table_or_a_bowls_walls():
    assert objects_of(TASKS["pick-and-place"]) == ("cup",)
    assert objects_of(TASKS["pour"]) == ("shelf", "cereal box", "bowl")
    assert objects_of(TASKS["stir"]) == ("bowl base",)
    assert all("table" not in objects_of(t) and objects_of(t) for t in TASKS.values())


def test_the_cup_stands_until_grasped_moves_with_the_tool_and_stays_where_let_go(pick):
    env = environment_state(pick)
    assert env.objects == ("cup",) and env.values.shape == (len(pick), 7)
    cup, q = env.values[:, :3], env.values[:, 3:]
    tf = TaskFrame(XARM)
    np.testing.assert_allclose(cup[0], tf.point(np.array([0.120, CUP_Y, CUP_HEIGHT / 2])),
                               atol=1e-12)
    closed = pick.gripper > 0.5
    grasp = int(np.flatnonzero(closed)[0])
    release = grasp + int(np.flatnonzero(~closed[grasp:])[0])
    assert (cup[:grasp] == cup[0]).all()  # standing
    # held: the cup keeps its place in the tool's frame while the tool carries and flips it
    R = Rotation.from_quat(pick.orientation[grasp:release]).as_matrix()
    local = np.einsum("kji,kj->ki", R, cup[grasp:release] - pick.position[grasp:release])
    assert np.abs(local - local[0]).max() < 1e-9
    assert np.linalg.norm(cup[release - 1] - cup[0]) > 0.15  # it was carried
    assert (cup[release:] == cup[release - 1]).all()  # let go: it stays
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
    assert (np.sum(q[1:] * q[:-1], axis=1) > 0).all()  # one hemisphere
    turned = quat.angle_between(q[release - 1], q[0])
    assert turned > 2.5  # flipped upside down with the tool


def test_a_lifted_demonstration_carries_the_cup_with_its_own_tool(pick):
    lifted = reconstruct(pick).demo
    assert lifted.task == "pick-and-place" and len(lifted) < len(pick)
    raw, env = environment_state(pick), environment_state(lifted)
    # the gripper's changes stay in place, so the cup ends where the raw demo leaves it
    np.testing.assert_allclose(env.values[-1, :3], raw.values[-1, :3], atol=1e-6)
    np.testing.assert_array_equal(env.values[0], raw.values[0])


def test_the_task_is_recorded_in_csv_and_npz_files(pick, tmp_path):
    for name in ("d.csv", "d.npz"):
        save(pick, tmp_path / name)
        back = load(tmp_path / name)
        assert back.task == "pick-and-place" and back.equals(pick)
    with pytest.raises(BadParameter, match="one of the simulator's tasks"):
        environment_state(pick.with_(task=None))


def test_the_lowest_point_of_a_shape_is_exact_for_small_cases():
    up = np.eye(3)
    cup = Obstacle("cup", "cylinder", (0.035, 0.16))
    assert lowest_point(cup, up, np.array([0.0, 0.0, 0.08])) == pytest.approx(0.0, abs=1e-15)
    # on its side: the radius below the axis; tilted 90° about x either way alike
    side = pin.exp3(np.array([np.pi / 2, 0.0, 0.0]))
    assert lowest_point(cup, side, np.array([0.0, 0.0, 0.1])) == pytest.approx(0.065)
    # tilted by a: half the length times cos a plus the radius times sin a
    a = 0.3
    tilt = pin.exp3(np.array([0.0, a, 0.0]))
    assert lowest_point(cup, tilt, np.zeros(3)) == pytest.approx(
        -(0.08 * np.cos(a) + 0.035 * np.sin(a)), abs=1e-15)
    box = Obstacle("box", "box", (0.2, 0.1, 0.04))
    assert lowest_point(box, up, np.array([0.0, 0.0, 0.5])) == pytest.approx(0.48)
    turned = pin.exp3(np.array([0.0, np.pi / 2, 0.0]))  # stood on its 0.1 x 0.04 end
    assert lowest_point(box, turned, np.array([0.0, 0.0, 0.5])) == pytest.approx(0.4)
    ball = Obstacle("ball", "sphere", (0.09,))
    assert lowest_point(ball, tilt, np.array([1.0, 2.0, 0.3])) == pytest.approx(0.21)
    with pytest.raises(BadParameter, match="box, sphere or cylinder"):
        lowest_point(Obstacle("m", "mesh", (1.0, 1.0, 1.0), file="x.stl"), up, np.zeros(3))


def test_the_height_a_released_cup_is_let_go_at_is_its_rims_above_the_table(pick):
    closed = pick.gripper > 0.5
    grasp = int(np.flatnonzero(closed)[0])
    release = grasp + int(np.flatnonzero(~closed[grasp:])[0])
    assert released_heights(pick, XARM, release - 1) == {}  # still held: nothing let go
    heights = released_heights(pick, XARM, release)
    assert heights == released_heights(pick, XARM, len(pick) - 1)  # let go, it stays
    # upside down the cup's rim is its lowest point: below the cup's centre by half its height
    # and, as the cup's axis tilts by th from the vertical, by cos th and the radius's sin th
    env = environment_state(pick)
    axis = Rotation.from_quat(env.values[release, 3:]).as_matrix()[:, 2]
    th = np.arccos(abs(axis[2]))
    assert 0.01 < th < 0.1  # held turned a little (measured 2°): the rim's edge is lower
    rim = env.values[release, 2] - CUP_HEIGHT / 2 * np.cos(th) - 0.035 * np.sin(th)
    assert heights["cup"] == pytest.approx(rim, abs=1e-12)
    assert 0.0 < heights["cup"] <= 0.01  # set down on the table

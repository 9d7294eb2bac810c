"""Where a simulated task's objects are (sim/objects.py): the environment state."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from ifrecon import load, save
from ifrecon.core import quaternion as quat
from ifrecon.exceptions import BadParameter
from ifrecon.lift.reconstruction import reconstruct
from ifrecon.robot.model import load_robot
from ifrecon.sim.geometry import TaskFrame
from ifrecon.sim.objects import environment_state, objects_of
from ifrecon.sim.simulate import simulate
from ifrecon.sim.tasks import CUP_Y, TASKS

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
    np.testing.assert_allclose(cup[0], tf.point(np.array([0.120, CUP_Y, 0.05])), atol=1e-12)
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

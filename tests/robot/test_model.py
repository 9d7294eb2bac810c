import math

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from ifrecon.exceptions import FrameNotFound, RobotNotFound
from ifrecon.robot.model import load_robot, shipped_robots


def _mdh_xarm7(th):
    """Forward kinematics of the flange from UFACTORY's official modified DH table."""
    d = np.array([267, 0, 293, 0, 342.5, 0, 97]) / 1000
    a = np.array([0, 0, 0, 52.5, 77.5, 0, 76]) / 1000
    al = np.array([0, -1, 1, 1, 1, 1, -1]) * np.pi / 2
    T = np.eye(4)
    for i in range(7):
        ca, sa, ct, st = np.cos(al[i]), np.sin(al[i]), np.cos(th[i]), np.sin(th[i])
        T = T @ np.array([[ct, -st, 0, a[i]], [st * ca, ct * ca, -sa, -sa * d[i]],
                          [st * sa, ct * sa, ca, ca * d[i]], [0, 0, 0, 1]])
    return T


def test_shipped_robots():
    assert {"xarm7", "jaco2"} <= set(shipped_robots())


def test_xarm7_flange_matches_the_official_modified_dh(xarm):
    rng = np.random.default_rng(0)
    for _ in range(50):
        th = rng.uniform(xarm.lower, xarm.upper)
        T = xarm.placement(th, "link_eef")
        ref = _mdh_xarm7(th)
        assert np.abs(T.translation - ref[:3, 3]).max() <= 1e-4
        assert np.abs(T.rotation - ref[:3, :3]).max() <= 1e-4


def test_xarm7_limits_are_the_manuals(xarm):
    assert np.degrees(xarm.lower).round(6).tolist() == [-360, -117, -360, -6, -360, -97, -360]
    assert np.degrees(xarm.upper).round(6).tolist() == [360, 116, 360, 225, 360, 180, 360]
    assert "stricter than the URDF" in xarm.config.limits_source
    # the URDF's own limits are wider: the configuration, not the URDF, bounds motion
    assert xarm.model.lowerPositionLimit[1] < xarm.lower[1]


def test_xarm7_tool_frame_is_172_mm_beyond_the_flange(xarm):
    flange = xarm.placement(xarm.home, "link_eef")
    tcp = xarm.placement(xarm.home, "tcp")
    np.testing.assert_allclose((flange.inverse() * tcp).translation, [0, 0, 0.172], atol=1e-12)


def test_jaco2_is_seven_dof_with_four_continuous_joints(jaco):
    assert (jaco.nq, jaco.nv) == (11, 7)
    assert jaco.continuous.tolist() == [True, False, True, False, True, False, True]
    assert np.degrees(jaco.lower[[1, 3, 5]]).round(6).tolist() == [47, 30, 65]
    assert jaco.velocity.tolist() == [0.628] * 4 + [0.838] * 3
    # straight up (every joint at 180°) the arm is its full length, 1.26 m, above the base
    p, _ = jaco.fk(np.full(7, math.pi))
    np.testing.assert_allclose(p, [0, -0.0130, 1.2603], atol=1e-3)


@pytest.mark.parametrize("name", ["xarm7", "jaco2", "ur5"])
def test_jacobian_matches_finite_differences(name):
    robot = load_robot(name)
    rng = np.random.default_rng(1)
    lo = np.where(robot.continuous, -np.pi, robot.lower)
    hi = np.where(robot.continuous, np.pi, robot.upper)
    for _ in range(10):
        th = rng.uniform(lo, hi)
        J = robot.jacobian(th)
        T0 = robot.placement(th)
        num = np.zeros_like(J)
        h = 1e-6
        for k in range(robot.nv):
            d = th.copy()
            d[k] += h
            T1 = robot.placement(d)
            num[:3, k] = (T1.translation - T0.translation) / h
            dR = T1.rotation @ T0.rotation.T
            num[3:, k] = np.array([dR[2, 1] - dR[1, 2], dR[0, 2] - dR[2, 0],
                                   dR[1, 0] - dR[0, 1]]) / (2 * h)
        np.testing.assert_allclose(J, num, atol=1e-5)


def test_continuous_joints_convert_and_wrap(jaco):
    th = np.array([3.3, 3.0, -3.5, 2.0, 7.0, 2.0, 0.1])
    q = jaco.q_of(th)
    assert q.shape == (11,)
    back = jaco.angles_of(q)
    wrapped = (th[jaco.continuous] + np.pi) % (2 * np.pi) - np.pi
    np.testing.assert_allclose(back[jaco.continuous], wrapped, atol=1e-12)
    np.testing.assert_allclose(back[~jaco.continuous], th[~jaco.continuous])
    path = np.linspace(3.0, 3.3, 20)
    raw = np.stack([jaco.angles_of(jaco.q_of(np.r_[a, th[1:]])) for a in path])
    unwrapped = jaco.unwrap(raw, jaco.continuous)
    np.testing.assert_allclose(unwrapped[:, 0], path, atol=1e-12)


def test_unknown_robot_lists_the_available_ones():
    with pytest.raises(RobotNotFound, match="xarm7.*jaco2|jaco2.*xarm7") as err:
        load_robot("xarm6")
    assert "panda" in str(err.value)


def test_unknown_frame_lists_the_frames(xarm):
    with pytest.raises(FrameNotFound, match="Available frames: .*link_eef"):
        xarm.frame_id("gripper_tip")


def test_any_example_robot_data_arm_by_name():
    panda = load_robot("panda")
    assert panda.nv == 7  # the two finger joints are locked
    assert panda.tool_frame == "panda_hand_tcp"


def test_users_own_urdf_and_toml(tmp_path):
    joints = "\n".join(
        f'[[joints]]\nname = "panda_joint{i}"\nlower_deg = -160\nupper_deg = 160\n'
        f"velocity = 2.0\nhome_deg = {h}\n"
        for i, h in zip(range(1, 8), [0, -30, 0, -120, 0, 90, 45]))
    joints = joints.replace('panda_joint4"\nlower_deg = -160', 'panda_joint4"\nlower_deg = -170')
    joints = joints.replace('panda_joint6"\nlower_deg = -160', 'panda_joint6"\nlower_deg = -5')
    toml = tmp_path / "my_panda.toml"
    toml.write_text(
        'name = "my-panda"\nurdf = "example-robot-data:panda_description/urdf/panda.urdf"\n'
        'base_frame = "panda_link0"\nflange_frame = "panda_link8"\ntool_frame = "pen"\n'
        '[tool]\nname = "pen"\nparent = "panda_hand"\nxyz = [0, 0, 0.2]\nrpy = [0, 0, 0]\n'
        + joints)
    robot = load_robot(str(toml))
    assert robot.name == "my-panda" and robot.nv == 7
    hand = robot.placement(robot.home, "panda_hand")
    pen = robot.placement(robot.home, "pen")
    np.testing.assert_allclose((hand.inverse() * pen).translation, [0, 0, 0.2], atol=1e-12)

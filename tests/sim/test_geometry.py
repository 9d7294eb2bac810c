"""Task frames, and exact point-to-obstacle distances for the simulator's clearance."""

import math

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from ifrecon.exceptions import BadInput, BadParameter
from ifrecon.robot.scene import Obstacle
from ifrecon.sim.geometry import TaskFrame, point_clearance

BOX = Obstacle("box", "box", (0.2, 0.4, 0.1), (1.0, 0.0, 0.0))


def test_distance_to_a_sphere_is_from_its_surface():
    ball = Obstacle("ball", "sphere", (0.1,), (0.0, 0.0, 1.0))
    d = point_clearance([ball], np.array([[0.0, 0.3, 1.0], [0.0, 0.0, 1.05]]))
    np.testing.assert_allclose(d, [0.2, -0.05], atol=1e-15)


def test_distance_to_a_box_is_to_its_nearest_face_edge_or_corner():
    points = np.array([
        [1.4, 0.0, 0.0],    # 0.3 beyond the +x face (half extent 0.1)
        [1.4, 0.6, 0.0],    # beyond the x-y edge by (0.3, 0.4): 0.5
        [1.0, 0.0, 0.02],   # inside, 0.03 below the top face
    ])
    np.testing.assert_allclose(point_clearance([BOX], points), [0.3, 0.5, -0.03], atol=1e-15)


def test_a_box_turned_by_its_rpy_is_measured_in_its_own_axes():
    turned = Obstacle("box", "box", (0.2, 0.4, 0.1), (1.0, 0.0, 0.0), (0.0, 0.0, math.pi / 2))
    # turned a quarter about z, its 0.4 m side now lies along x
    d = point_clearance([turned], np.array([[1.4, 0.0, 0.0], [1.0, 0.4, 0.0]]))
    np.testing.assert_allclose(d, [0.2, 0.3], atol=1e-12)


def test_distance_to_a_cylinder_is_radial_beside_it_and_axial_above_it():
    can = Obstacle("can", "cylinder", (0.05, 0.2), (0.0, 0.0, 0.1))
    points = np.array([[0.15, 0.0, 0.1], [0.0, 0.0, 0.5], [0.0, 0.0, 0.15]])
    np.testing.assert_allclose(point_clearance([can], points), [0.1, 0.3, -0.05], atol=1e-15)


def test_the_nearest_of_several_obstacles_counts():
    ball = Obstacle("ball", "sphere", (0.1,), (2.0, 0.0, 0.0))
    d = point_clearance([BOX, ball], np.array([[1.5, 0.0, 0.0], [1.85, 0.0, 0.0]]))
    np.testing.assert_allclose(d, [0.4, 0.05], atol=1e-15)


def test_no_obstacles_is_infinitely_clear():
    assert point_clearance([], np.zeros((2, 3))).tolist() == [math.inf, math.inf]


def test_a_mesh_is_refused_with_what_to_use_instead():
    mesh = Obstacle("shelf", "mesh", (1.0, 1.0, 1.0), file="shelf.stl")
    with pytest.raises(BadInput, match="ClearanceModel"):
        point_clearance([mesh], np.zeros((1, 3)))


@pytest.mark.parametrize("points", [np.zeros(3), np.zeros((2, 2)), [[0.0, math.nan, 0.0]],
                                    "here"])
def test_points_must_be_n_by_three_finite_numbers(points):
    with pytest.raises(BadParameter, match="points"):
        point_clearance([BOX], points)


# ---------------------------------------------------------------- the task frame
def test_the_task_frame_sits_on_the_table_below_the_home_tool(jaco):
    tf = TaskFrame(jaco)
    p, _ = jaco.fk(jaco.home)
    np.testing.assert_allclose(tf.origin, [p[0], p[1], 0.0], atol=1e-15)
    # x points horizontally from the base toward the home tool (Kinova's -y), z up
    np.testing.assert_allclose(tf.R[:, 0], np.array([p[0], p[1], 0.0]) / np.hypot(*p[:2]),
                               atol=1e-15)
    np.testing.assert_allclose(tf.R[:, 2], [0.0, 0.0, 1.0])
    np.testing.assert_allclose(tf.R.T @ tf.R, np.eye(3), atol=1e-15)


def test_task_points_map_into_the_base_frame_and_back(jaco):
    tf = TaskFrame(jaco)
    xyz = np.array([[0.1, 0.0, 0.05], [0.0, 0.2, 0.0]])
    base = tf.point(xyz)
    np.testing.assert_allclose(base[0], tf.origin + 0.1 * tf.R[:, 0] + [0, 0, 0.05], atol=1e-15)
    np.testing.assert_allclose(tf.to_task(base), xyz, atol=1e-15)


def test_a_zero_task_rotation_keeps_the_home_orientation(xarm):
    tf = TaskFrame(xarm)
    np.testing.assert_allclose(tf.rotation(np.zeros(3)), tf.home_rotation, atol=1e-15)
    # a quarter turn about the task's z turns the tool's x axis by a quarter about z
    turned = tf.rotation(np.array([0.0, 0.0, math.pi / 2]))
    np.testing.assert_allclose(turned @ tf.home_rotation.T @ tf.R[:, 0], tf.R[:, 1], atol=1e-12)


def test_a_task_obstacle_is_placed_and_turned_with_the_frame(jaco):
    tf = TaskFrame(jaco)
    o = tf.obstacle(Obstacle("cup", "cylinder", (0.03, 0.1), (0.1, 0.0, 0.05), (0.0, 0.0, 0.2)))
    np.testing.assert_allclose(o.xyz, tf.point(np.array([0.1, 0.0, 0.05])), atol=1e-15)
    yaw = math.atan2(tf.R[1, 0], tf.R[0, 0])
    assert o.rpy == pytest.approx((0.0, 0.0, 0.2 + yaw))
    assert (o.name, o.kind, o.size) == ("cup", "cylinder", (0.03, 0.1))


class _UprightArm:
    """An arm whose home tool is straight above its base."""

    name = "upright"
    home = np.zeros(1)

    def fk(self, angles):
        return np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, 0.0, 1.0])


def test_a_home_straight_above_the_base_has_no_task_frame():
    with pytest.raises(BadInput, match="straight above the base"):
        TaskFrame(_UprightArm())

"""ifrecon.viz.camera: the camera frames the paths from the view asked for."""

import math

import numpy as np
import pytest

from ifrecon.exceptions import BadParameter
from ifrecon.viz.camera import FOV_DEG, VIEWS, frame_camera

POINTS = np.random.default_rng(0).uniform([0.4, -0.2, 0.0], [0.7, 0.3, 0.25], (500, 3))


@pytest.mark.parametrize("view", list(VIEWS))
def test_every_point_is_inside_the_field_of_view(view):
    cam = frame_camera(POINTS, view)
    axis = (cam.target - cam.eye) / np.linalg.norm(cam.target - cam.eye)
    rays = POINTS - cam.eye
    angles = np.degrees(np.arccos(rays @ axis / np.linalg.norm(rays, axis=1)))
    assert angles.max() < FOV_DEG / 2


def test_the_target_is_the_bounding_boxs_centre_and_the_view_sets_the_direction():
    cam = frame_camera(POINTS, "top")
    np.testing.assert_allclose(cam.target, (POINTS.min(0) + POINTS.max(0)) / 2)
    d = cam.eye - cam.target
    assert math.degrees(math.atan2(math.hypot(d[0], d[1]), d[2])) < 5  # from above


def test_a_bigger_path_moves_the_camera_back():
    near = frame_camera(POINTS * 0.5, "front")
    far = frame_camera(POINTS * 2.0, "front")
    assert np.linalg.norm(far.eye - far.target) > 2 * np.linalg.norm(near.eye - near.target)


def test_an_unknown_view_or_no_points_is_refused():
    with pytest.raises(BadParameter, match="camera.*one of three-quarter, front, side, top"):
        frame_camera(POINTS, "below")
    with pytest.raises(BadParameter, match="no finite points"):
        frame_camera(np.full((3, 3), np.nan))

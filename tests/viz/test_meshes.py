"""ifrecon.viz.meshes: the robot's meshes, decimated where a user would not see it."""

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from ifrecon.robot.model import load_robot
from ifrecon.robot.scene import robot_geometry
from ifrecon.viz.meshes import CELL, decimate, link_meshes


@pytest.fixture(scope="module")
def xarm7():
    return load_robot("xarm7")


def test_every_link_is_kept_with_fewer_faces_and_the_same_extent(xarm7):
    full = {o.name: o.geometry for o in robot_geometry(xarm7, ("visual", "collision"))}
    meshes = link_meshes(xarm7)
    assert [m.name for m in meshes] == list(full)
    for m in meshes:
        v = np.asarray(full[m.name].vertices())
        assert len(m.faces) < full[m.name].num_tris
        np.testing.assert_allclose(m.vertices.min(0), v.min(0), atol=CELL)
        np.testing.assert_allclose(m.vertices.max(0), v.max(0), atol=CELL)
        assert m.faces.max() < len(m.vertices)


def test_a_mesh_coarser_than_the_grid_is_left_as_it_is():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
    f = np.array([[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]])
    out_v, out_f = decimate(v, f)
    assert len(out_v) == 4 and len(out_f) == 4


def test_vertices_in_one_cell_merge_and_their_collapsed_faces_vanish():
    v = np.array([[0, 0, 0], [0.0001, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=float)
    f = np.array([[0, 1, 2], [0, 2, 3], [1, 2, 3]])
    out_v, out_f = decimate(v, f)
    assert len(out_v) == 3 and len(out_f) == 1  # [1,2,3] became [0,2,3]: the same face

"""The robot's link meshes as light, indexed triangle meshes for the viewer.

The URDF's visual meshes (STL or COLLADA files, 2 MB for the xArm7) are read as the
triangles Pinocchio loaded (coal's BVH models, scale applied), merged by vertex clustering on
a grid of :data:`CELL` and sent as indexed vertex and face arrays: about a fifth of the bytes
of the STL files, and the same shape at the size a link takes on screen. Each link's arrays
are built once per robot and shared by every arm drawn (the animated one, ghosts), so a page
stores them once (:mod:`ifrecon.viz.window` deduplicates identical payloads).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]

CELL = 0.002
"""Edge [m] of the grid cells whose vertices merge: 2 mm, a pixel of a 1.5 m wide view in an
800 px frame."""


@dataclass(frozen=True)
class LinkMesh:
    """One geometry part of the robot, ready to draw.

    Attributes:
        name: The geometry object's name (``link3_0``).
        link: The link it belongs to (``link3``).
        joint: Index of its parent joint in the robot's model.
        placement: Its pose relative to that joint, 4×4 (mesh frame; a cylinder's along z).
        vertices: Mesh vertices [m] (V, 3) float32, or None for a primitive.
        faces: Vertex indices (F, 3) uint32, or None for a primitive.
        primitive: For a primitive: ``("cylinder", length, radius)``, ``("box", x, y, z)``
            or ``("sphere", radius)`` [m]; empty for a mesh.
    """

    name: str
    link: str
    joint: int
    placement: F64
    vertices: NDArray[np.float32] | None
    faces: NDArray[np.uint32] | None
    primitive: tuple[Any, ...] = ()


def decimate(vertices: F64, faces: NDArray[np.int64], cell: float = CELL
             ) -> tuple[NDArray[np.float32], NDArray[np.uint32]]:
    """Merge the vertices that share a grid cell of edge ``cell`` [m]; drop collapsed faces.

    Each cell's vertices become their mean; faces with two corners in one cell vanish, as do
    faces repeated after the merge.
    """
    v = np.asarray(vertices, dtype=float)
    f = np.asarray(faces, dtype=np.int64)
    keys = np.floor(v / cell).astype(np.int64)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    counts = np.bincount(inverse)
    merged = np.zeros((len(first), 3))
    np.add.at(merged, inverse, v)
    merged /= counts[:, None]
    g = inverse[f]
    keep = (g[:, 0] != g[:, 1]) & (g[:, 1] != g[:, 2]) & (g[:, 0] != g[:, 2])
    g = g[keep]
    # the same triangle twice (both windings kept: a thin wall has two sides)
    _, unique = np.unique(g, axis=0, return_index=True)
    g = g[np.sort(unique)]
    used = np.unique(g)
    remap = np.full(len(merged), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    return merged[used].astype(np.float32), remap[g].astype(np.uint32)


def _triangles(geometry: Any) -> tuple[F64, NDArray[np.int64]]:
    """Vertices [m] and faces of a coal BVH model."""
    v = np.asarray(geometry.vertices(), dtype=float)
    f = np.array([[t[0], t[1], t[2]] for t in
                  (geometry.tri_indices(i) for i in range(geometry.num_tris))],
                 dtype=np.int64).reshape(-1, 3)
    return v, f


def _primitive(geometry: Any) -> tuple[Any, ...]:
    kind = type(geometry).__name__
    if kind == "Cylinder":
        return ("cylinder", 2 * geometry.halfLength, geometry.radius)
    if kind == "Capsule":
        return ("cylinder", 2 * geometry.halfLength + 2 * geometry.radius, geometry.radius)
    if kind == "Box":
        return ("box", *(2 * np.asarray(geometry.halfSide, dtype=float)))
    if kind == "Sphere":
        return ("sphere", geometry.radius)
    return ()


_CACHE: dict[tuple[str, tuple[str, ...]], tuple[LinkMesh, ...]] = {}


def _build(robot: Any) -> tuple[LinkMesh, ...]:
    from ifrecon.robot.scene import robot_geometry

    out = []
    for obj in robot_geometry(robot, ("visual", "collision")):
        link = obj.name.rsplit("_", 1)[0]
        placement = obj.placement.homogeneous.copy()
        if hasattr(obj.geometry, "num_tris"):  # a mesh: coal has it, scaled
            vertices, faces = decimate(*_triangles(obj.geometry))
            out.append(LinkMesh(obj.name, link, int(obj.parentJoint), placement, vertices,
                                faces))
            continue
        shape = _primitive(obj.geometry)
        if shape:
            out.append(LinkMesh(obj.name, link, int(obj.parentJoint), placement, None, None,
                                shape))
    return tuple(out)


def link_meshes(robot: Any) -> tuple[LinkMesh, ...]:
    """The robot's visual geometry (collision where it has none) as :class:`LinkMesh` es.

    Built once per robot (URDF and joints) in a process.
    """
    key = (str(robot.urdf_path), tuple(robot.joint_names))
    if key not in _CACHE:
        _CACHE[key] = _build(robot)
    return _CACHE[key]

"""Scenes of obstacles, and the clearance between them and a robot along a joint path.

A scene file (TOML, or JSON with the same structure) lists obstacles in the robot's base
frame::

    [[obstacle]]
    name = "table"                 # optional; used in messages
    type = "box"                   # box | sphere | cylinder | mesh
    size = [1.2, 0.8, 0.04]        # box: full extents [m]
    xyz = [0.5, 0.0, -0.02]        # [m], the obstacle's centre
    rpy = [0.0, 0.0, 0.0]          # [rad]

    [[obstacle]]
    type = "cylinder"              # axis along the obstacle's z
    radius = 0.04                  # [m]
    length = 0.12                  # [m]
    xyz = [0.4, 0.2, 0.06]

    [[obstacle]]
    type = "sphere"
    radius = 0.05
    xyz = [0.3, -0.2, 0.1]

    [[obstacle]]
    type = "mesh"
    file = "shelf.stl"             # relative to the scene file
    scale = [1.0, 1.0, 1.0]

Clearance is the smallest distance [m] from the obstacles to the robot's **tool** (a capsule
from the flange to the tool frame, radius ``tool_radius`` of the robot configuration) and to
its **moving links** (collision geometry of every link beyond the first joint, as convex
hulls); links that do not move relative to the base are left out, since they stand on the
table. Distances come from coal (Pinocchio's collision library); negative means penetration.
"""

from __future__ import annotations

import json
import math
import tomllib
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ifrecon.exceptions import BadInput
from ifrecon.kinematics.robot import Robot, pin

F64 = NDArray[np.float64]
KINDS = ("box", "sphere", "cylinder", "mesh")


class BadScene(BadInput):
    """A scene file that cannot be read or does not follow the documented format."""

    def __init__(self, path: str, problem: str) -> None:
        super().__init__(f"{path}: {problem}")


@dataclass(frozen=True)
class Obstacle:
    """One obstacle.

    Attributes:
        name: Label for messages.
        kind: ``box``, ``sphere``, ``cylinder`` or ``mesh``.
        size: Box extents [m] (3,); (radius,) for a sphere; (radius, length) for a cylinder;
            the scale (3,) for a mesh.
        xyz: Position of its centre in the base frame [m].
        rpy: Orientation, roll-pitch-yaw [rad].
        file: Mesh file, for meshes.
    """

    name: str
    kind: str
    size: tuple[float, ...]
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    file: str = ""

    def geometry(self) -> Any:
        """The coal collision geometry."""
        import coal

        if self.kind == "box":
            return coal.Box(*self.size)
        if self.kind == "sphere":
            return coal.Sphere(self.size[0])
        if self.kind == "cylinder":
            return coal.Cylinder(self.size[0], self.size[1])
        loader = coal.MeshLoader()
        return loader.load(self.file, np.array(self.size))

    def placement(self) -> Any:
        """Pose in the base frame as a ``pinocchio.SE3``."""
        return pin.SE3(pin.rpy.rpyToMatrix(*self.rpy), np.array(self.xyz))


@dataclass(frozen=True)
class Scene:
    """Obstacles in the robot's base frame."""

    obstacles: tuple[Obstacle, ...]
    source: str = ""


def _floats(path: str, where: str, value: Any, n: int | None = None) -> tuple[float, ...]:
    vals = value if isinstance(value, list) else [value]
    if (n is not None and len(vals) != n) or not all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            for v in vals):
        want = f"{n} numbers" if n else "a number"
        raise BadScene(path, f"{where}: found {value!r}; expected {want}")
    return tuple(float(v) for v in vals)


def parse_scene(data: dict[str, Any], path: str) -> Scene:
    """Validate a scene document (format in the module docstring)."""
    items = data.get("obstacle", data.get("obstacles"))
    if not isinstance(items, list):
        raise BadScene(path, "expected a list of [[obstacle]] tables")
    out = []
    for k, o in enumerate(items):
        where = f"obstacle {k}"
        if not isinstance(o, dict) or o.get("type") not in KINDS:
            raise BadScene(path, f"{where}: type must be one of {', '.join(KINDS)}")
        kind = o["type"]
        name = str(o.get("name", f"{kind}{k}"))
        where = f"obstacle {name!r}"
        file = ""
        if kind == "box":
            size = _floats(path, f"{where}.size", o.get("size"), 3)
        elif kind == "sphere":
            size = _floats(path, f"{where}.radius", o.get("radius"), 1)
        elif kind == "cylinder":
            size = (_floats(path, f"{where}.radius", o.get("radius"), 1)[0],
                    _floats(path, f"{where}.length", o.get("length"), 1)[0])
        else:
            mesh = Path(path).parent / str(o.get("file", ""))
            if not mesh.is_file():
                raise BadScene(path, f"{where}: mesh file {mesh} not found")
            file = str(mesh)
            size = _floats(path, f"{where}.scale", o.get("scale", [1.0, 1.0, 1.0]), 3)
        if kind != "mesh" and min(size) <= 0:
            raise BadScene(path, f"{where}: sizes must be positive [m]")
        xyz = _floats(path, f"{where}.xyz", o.get("xyz", [0.0, 0.0, 0.0]), 3)
        rpy = _floats(path, f"{where}.rpy", o.get("rpy", [0.0, 0.0, 0.0]), 3)
        out.append(Obstacle(name, kind, size, xyz, rpy, file))  # type: ignore[arg-type]
    return Scene(tuple(out), path)


def load_scene(path: str | Path | Scene) -> Scene:
    """Read a scene from a ``.toml`` or ``.json`` file."""
    if isinstance(path, Scene):
        return path
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
        data = json.loads(text) if p.suffix.lower() == ".json" else tomllib.loads(text)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, tomllib.TOMLDecodeError) as err:
        raise BadScene(str(p), f"cannot read scene: {err}") from err
    if not isinstance(data, dict):
        raise BadScene(str(p), "expected a table of obstacles")
    return parse_scene(data, str(p))


def robot_geometry(robot: Robot, prefer: tuple[str, ...] = ("collision", "visual")
                   ) -> list[Any]:
    """The robot's geometry objects (Pinocchio ``GeometryObject`` s) on its reduced model.

    Takes the first kind in ``prefer`` that the URDF has (``"collision"`` or ``"visual"``).
    Placements are relative to the parent joints of :attr:`Robot.model`.
    """
    if not robot.urdf_path.is_file():
        return []
    full = pin.buildModelFromUrdf(str(robot.urdf_path))
    lock = [i for i in range(1, full.njoints) if full.names[i] not in robot.joint_names]
    kinds = {"collision": pin.GeometryType.COLLISION, "visual": pin.GeometryType.VISUAL}
    for name in prefer:
        with warnings.catch_warnings():  # Pinocchio warns about its own defaults here
            warnings.simplefilter("ignore", UserWarning)
            geom = pin.buildGeomFromUrdf(full, str(robot.urdf_path), kinds[name],
                                         robot.package_dirs)
        if geom.ngeoms:
            if lock:
                _, geom = pin.buildReducedModel(full, geom, lock, pin.neutral(full))
            return list(geom.geometryObjects)
    return []


class ClearanceModel:
    """Distances between a scene and a robot's tool and moving links.

    Args:
        robot: The robot (its URDF's collision geometry, or visual where it has none).
        scene: The obstacles.
        frame: The tool frame (default: the robot's); the tool capsule spans flange → frame.
    """

    def __init__(self, robot: Robot, scene: Scene, frame: str | None = None) -> None:
        import coal

        self.robot, self.scene = robot, scene
        self._coal = coal
        self._req = coal.DistanceRequest()
        self._res = coal.DistanceResult()
        self.names: list[str] = []
        self._geoms: list[Any] = []
        self._joint: list[int] = []
        self._local: list[Any] = []
        model = robot.model
        for obj in self._robot_geometry():
            if obj.parentJoint < 2:  # the base and first link stand still relative to the table
                continue
            g = obj.geometry
            if hasattr(g, "buildConvexRepresentation"):
                g.buildConvexRepresentation(False)
                g = g.convex
            self.names.append(obj.name.rsplit("_", 1)[0])
            self._geoms.append(g)
            self._joint.append(int(obj.parentJoint))
            self._local.append(obj.placement)
        self._tool_frame = robot.frame_id(frame)
        self._flange = robot.frame_id(robot.flange_frame)
        self._radius = robot.config.tool_radius
        world = robot.to_world(pin.SE3.Identity())
        self._obst = [(o.name, o.geometry(), self._tf(world * o.placement()))
                      for o in scene.obstacles]
        self._data = model.createData()

    def _robot_geometry(self) -> list[Any]:
        return robot_geometry(self.robot, ("collision", "visual"))

    def _tf(self, T: Any) -> Any:
        return self._coal.Transform3s(T.rotation, T.translation)

    def _distance(self, g1: Any, T1: Any, g2: Any, T2: Any) -> float:
        self._res.clear()
        return float(self._coal.distance(g1, T1, g2, T2, self._req, self._res))

    def at(self, angles: F64) -> tuple[float, str, str]:
        """Smallest distance [m] at one configuration, the robot part and the obstacle."""
        r = self.robot
        model, data = r.model, self._data
        q = r.q_of(angles)
        pin.framesForwardKinematics(model, data, q)
        best = (math.inf, "", "")
        parts: list[tuple[str, Any, Any]] = []
        for name, g, j, local in zip(self.names, self._geoms, self._joint, self._local):
            parts.append((name, g, self._tf(data.oMi[j] * local)))
        if self._radius > 0:
            a = data.oMf[self._flange].translation
            b = data.oMf[self._tool_frame].translation
            axis = b - a
            length = float(np.linalg.norm(axis))
            if length > 1e-9:
                z = axis / length
                x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
                x /= np.linalg.norm(x)
                R = np.column_stack((x, np.cross(z, x), z))
                cap = self._coal.Capsule(self._radius, length)
                parts.append(("tool", cap, self._coal.Transform3s(R, 0.5 * (a + b))))
        for oname, og, oT in self._obst:
            for name, g, T in parts:
                d = self._distance(g, T, og, oT)
                if d < best[0]:
                    best = (d, name, oname)
        return best

    def along(self, joints: F64) -> tuple[F64, list[tuple[str, str]]]:
        """Clearance [m] at every row of a joint path (N, nv), and the closest pair per row."""
        out = np.empty(len(joints))
        pairs = []
        for k, th in enumerate(joints):
            d, part, obst = self.at(th)
            out[k] = d
            pairs.append((part, obst))
        return out, pairs

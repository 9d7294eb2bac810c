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
    scale = [1.0, 1.0, 1.0]        # optional, positive

Every obstacle takes ``name``, ``type``, ``xyz`` and ``rpy``, plus the keys of its type shown
above (box: ``size``; sphere: ``radius``; cylinder: ``radius``, ``length``; mesh: ``file``,
``scale``); any other key is refused, as is a top-level key other than ``obstacle`` (or, in
JSON, ``obstacles``). Sizes and radii are finite and positive [m]. A mesh file must exist and
be readable by coal; that is checked when the scene is loaded.

Clearance is the smallest distance [m] from the obstacles to the robot's **tool** (a capsule
filling the span from the flange to the tool frame, its rounded ends inside it, radius
``tool_radius`` of the robot configuration) and to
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
from numbers import Real
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ifrecon.core.untrusted import READ_ERRORS
from ifrecon.exceptions import BadInput, BadRobotConfig, plain
from ifrecon.robot.model import Robot, pin

F64 = NDArray[np.float64]
KINDS = ("box", "sphere", "cylinder", "mesh")
COMMON_KEYS = ("name", "type", "xyz", "rpy")
KIND_KEYS = {"box": ("size",), "sphere": ("radius",), "cylinder": ("radius", "length"),
             "mesh": ("file", "scale")}
"""Keys an obstacle of each type takes besides :data:`COMMON_KEYS`."""
TOP_KEYS = ("obstacle", "obstacles")
SIZES = {"box": 3, "sphere": 1, "cylinder": 2, "mesh": 3}
"""Length of :attr:`Obstacle.size` for each type."""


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

    def __post_init__(self) -> None:
        # Obstacles are also built in code (the simulator's tasks), not only by parse_scene:
        # a bad one is refused here rather than by coal, or by a NaN clearance later.
        where = f"obstacle {self.name!r}"
        if self.kind not in KINDS:
            raise BadInput(f"{where}: kind: found {plain(self.kind)}; expected one of "
                           f"{', '.join(KINDS)}")
        for field, n in (("size", SIZES[self.kind]), ("xyz", 3), ("rpy", 3)):
            value = getattr(self, field)
            if not _finite_numbers(value, n) or (field == "size" and min(value) <= 0):
                want = "positive " if field == "size" else ""
                raise BadInput(f"{where}: {field}: found {plain(value)}; expected {n} finite "
                               f"{want}number{'s' if n > 1 else ''}")
        if self.kind == "mesh" and not self.file:
            raise BadInput(f"{where}: a mesh obstacle needs its file")

    def geometry(self) -> Any:
        """The coal collision geometry.

        Raises:
            BadInput: a mesh file coal cannot read (missing, empty, not a mesh).
        """
        import coal

        if self.kind == "box":
            return coal.Box(*self.size)
        if self.kind == "sphere":
            return coal.Sphere(self.size[0])
        if self.kind == "cylinder":
            return coal.Cylinder(self.size[0], self.size[1])
        try:
            return _load_mesh(self.file, self.size)
        except BadInput as err:
            raise BadInput(f"obstacle {self.name!r}: {err}") from None

    def placement(self) -> Any:
        """Pose in the base frame as a ``pinocchio.SE3``."""
        return pin.SE3(pin.rpy.rpyToMatrix(*self.rpy), np.array(self.xyz))


@dataclass(frozen=True)
class Scene:
    """Obstacles in the robot's base frame."""

    obstacles: tuple[Obstacle, ...]
    source: str = ""


def _finite_numbers(value: Any, n: int) -> bool:
    """True for a tuple, list or 1-D array of ``n`` finite numbers (bools excluded)."""
    return isinstance(value, tuple | list | np.ndarray) and np.ndim(value) == 1 \
        and len(value) == n and all(
            isinstance(v, Real) and not isinstance(v, bool | np.bool_) and math.isfinite(v)
            for v in value)


def _floats(path: str, where: str, value: Any, n: int, positive: bool = False
            ) -> tuple[float, ...]:
    vals = value if isinstance(value, list) else [value]
    if not _finite_numbers(vals, n) or (positive and min(vals) <= 0):
        want = ("a number" if n == 1 else f"a list of {n} numbers") if not positive else \
            ("a positive number [m]" if n == 1 else f"a list of {n} positive numbers")
        raise BadScene(path, f"{where}: found {plain(value)}; expected {want} (finite)")
    return tuple(float(v) for v in vals)


def _required(path: str, where: str, o: dict[str, Any], key: str) -> Any:
    if key not in o:
        raise BadScene(path, f"{where}: missing key {key!r}; a {o['type']} takes "
                       f"{', '.join(KIND_KEYS[o['type']])}")
    return o[key]


def _load_mesh(file: str, scale: tuple[float, ...]) -> Any:
    """The coal geometry of a mesh file, or BadInput naming the file and the problem."""
    import coal

    problem = _mesh_problem(file)
    if problem is None:
        try:
            return coal.MeshLoader().load(file, np.array(scale))
        except (ValueError, RuntimeError) as err:  # coal reports bad files as ValueError
            problem = _coal_message(err)
    raise BadInput(f"mesh file {file}: {problem}")


def _mesh_problem(file: str) -> str | None:
    """Why coal could not read ``file``, found without calling it; None if it may."""
    mesh = Path(file)
    if not mesh.exists():
        return "not found"
    if not mesh.is_file():
        return "not a file"
    try:
        with mesh.open("rb") as f:
            if not f.read(1):
                return "the file is empty"
    except OSError as err:
        return f"cannot be read ({err.strerror or err})"
    return None


def _coal_message(err: Exception) -> str:
    """The useful lines of a coal loader error, without its C++ file, function and hint."""
    lines = [ln.strip() for ln in str(err).splitlines() if ln.strip()]
    kept = [ln.removeprefix("message:").strip() for ln in lines
            if not ln.startswith(("From file:", "in function:", "at line:", "Hint:"))]
    kept = [ln for ln in kept if not ln.startswith("Could not load resource")]
    return f"not a mesh coal can read ({'; '.join(kept) or 'no reason given'})"


def parse_scene(data: dict[str, Any], path: str) -> Scene:
    """Validate a scene document (format in the module docstring).

    Mesh files resolve relative to the folder of ``path`` and are loaded once here, so that
    a bad one is reported with the scene file that names it.

    Raises:
        BadScene: unknown keys, missing or non-numeric values, sizes that are not positive,
            or a mesh file that is missing or unreadable; the message names the scene file,
            the obstacle and the key.
    """
    if not isinstance(data, dict):
        raise BadScene(path, f"found {type(data).__name__}; expected a table of obstacles")
    unknown = sorted(set(data) - set(TOP_KEYS))
    if unknown:
        raise BadScene(path, f"unknown key {unknown[0]!r}; a scene holds only [[obstacle]] "
                       "tables (key obstacle, or obstacles in JSON)")
    if all(k in data for k in TOP_KEYS):
        raise BadScene(path, "both 'obstacle' and 'obstacles'; give one list of obstacles")
    items = data.get("obstacle", data.get("obstacles"))
    if not isinstance(items, list):
        raise BadScene(path, f"found {plain(items)}; expected a list of [[obstacle]] tables")
    out = []
    for k, o in enumerate(items):
        where = f"obstacle {k}"
        if not isinstance(o, dict):
            raise BadScene(path, f"{where}: found {plain(o)}; expected a table")
        if o.get("type") not in KINDS:
            raise BadScene(path, f"{where}: type: found {plain(o.get('type'))}; expected one "
                           f"of {', '.join(KINDS)}")
        kind = o["type"]
        name = o.get("name", f"{kind}{k}")
        if not isinstance(name, str):
            raise BadScene(path, f"{where}: name: found {plain(name)}; expected a string")
        where = f"obstacle {name!r}"
        allowed = COMMON_KEYS + KIND_KEYS[kind]
        extra = [key for key in o if key not in allowed]
        if extra:
            raise BadScene(path, f"{where}: unknown key {extra[0]!r} for a {kind}; allowed "
                           f"keys: {', '.join(allowed)}")
        file = ""
        if kind == "box":
            size = _floats(path, f"{where}.size", _required(path, where, o, "size"), 3, True)
        elif kind == "sphere":
            size = _floats(path, f"{where}.radius", _required(path, where, o, "radius"), 1,
                           True)
        elif kind == "cylinder":
            size = (_floats(path, f"{where}.radius", _required(path, where, o, "radius"), 1,
                            True)[0],
                    _floats(path, f"{where}.length", _required(path, where, o, "length"), 1,
                            True)[0])
        else:
            spec = _required(path, where, o, "file")
            if not isinstance(spec, str) or not spec:
                raise BadScene(path, f"{where}.file: found {plain(spec)}; expected the path of "
                               "a mesh file, relative to the scene file")
            file = str(Path(path).parent / spec)
            size = _floats(path, f"{where}.scale", o.get("scale", [1.0, 1.0, 1.0]), 3, True)
        xyz = _floats(path, f"{where}.xyz", o.get("xyz", [0.0, 0.0, 0.0]), 3)
        rpy = _floats(path, f"{where}.rpy", o.get("rpy", [0.0, 0.0, 0.0]), 3)
        if kind == "mesh":
            # Loaded now rather than when the clearance model is built, so that the message
            # names this scene file, and coal never sees a file that is not there.
            try:
                _load_mesh(file, size)
            except BadInput as err:
                raise BadScene(path, f"{where}: {err}") from None
        out.append(Obstacle(name, kind, size, xyz, rpy, file))  # type: ignore[arg-type]
    return Scene(tuple(out), path)


def recorded_scene(demo: Any) -> Path | None:
    """The scene file a demonstration's metadata names (``# scene:``), or None if none.

    A relative path is relative to the folder of the demonstration's file (its ``source``).

    Raises:
        BadInput: the file it names does not exist (the message names the demonstration,
            the metadata field and the file, and how to give another).
    """
    value = getattr(demo, "scene", None)
    if not value:
        return None
    source = getattr(demo, "source", None) or ""
    path = Path(value)
    if not path.is_absolute() and source:
        path = Path(source).parent / path
    if not path.is_file():
        raise BadInput(f"{source or 'demonstration'}: metadata scene: {value} names {path}, "
                       "which is not a file; give the scene with --scene FILE")
    return path


def rebased_scene(value: str | None, source: str | Path | None, target: str | Path
                  ) -> str | None:
    """A ``# scene:`` value of a file at ``source`` as a file at ``target`` must record it."""
    if not value or Path(value).is_absolute() or not source:
        return value
    import os

    where = Path(source).parent / value
    return os.path.relpath(where.resolve(), Path(target).resolve().parent)


def format_scene(scene: Scene, title: str = "") -> str:
    """``scene`` as a scene file's TOML (the format in the module docstring).

    Numbers are written in the shortest form that reads back as the same float, so
    ``load_scene`` of the text gives the same obstacles. A mesh's file is written as given
    (relative to the scene file, for it to load).
    """
    def num(v: float) -> str:
        return repr(float(v))

    def vec(v: tuple[float, ...]) -> str:
        return "[" + ", ".join(num(x) for x in v) + "]"

    out = [f"# {line}\n" for line in title.splitlines()] + (["\n"] if title else [])
    if not scene.obstacles:  # said outright: a file with no obstacle table is refused
        out.append("obstacle = []\n")
    for o in scene.obstacles:
        out.append("[[obstacle]]\n")
        out.append(f"name = {json.dumps(o.name)}\n")
        out.append(f'type = "{o.kind}"\n')
        if o.kind == "box":
            out.append(f"size = {vec(o.size)}\n")
        elif o.kind == "sphere":
            out.append(f"radius = {num(o.size[0])}\n")
        elif o.kind == "cylinder":
            out.append(f"radius = {num(o.size[0])}\nlength = {num(o.size[1])}\n")
        else:
            out.append(f"file = {json.dumps(o.file)}\nscale = {vec(o.size)}\n")
        out.append(f"xyz = {vec(o.xyz)}\nrpy = {vec(o.rpy)}\n\n")
    return "".join(out)


def load_scene(path: str | Path | Scene) -> Scene:
    """Read a scene from a ``.toml`` or ``.json`` file.

    Raises:
        BadScene: the file cannot be read or does not follow the format (module docstring).
    """
    if isinstance(path, Scene):
        return path
    if not isinstance(path, str | Path):
        raise BadInput(f"scene: found {type(path).__name__} {plain(path)}; expected a Scene or "
                       "the path of a scene file (.toml or .json)")
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
        data = json.loads(text) if p.suffix.lower() == ".json" else tomllib.loads(text)
    except READ_ERRORS as err:
        raise BadScene(str(p), f"cannot read scene: {str(err)[:200]}") from err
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
    import coal

    for name in prefer:
        with warnings.catch_warnings():  # Pinocchio warns about its own defaults here
            warnings.simplefilter("ignore", UserWarning)
            # a plain loader, not the default caching one: its cache would hold every mesh
            # for the process's life (27 MB for the xArm7), after the hulls are built
            geom = pin.buildGeomFromUrdf(full, str(robot.urdf_path), kinds[name], None,
                                         robot.package_dirs, coal.MeshLoader())
        if geom.ngeoms:
            if lock:
                _, geom = pin.buildReducedModel(full, geom, lock, pin.neutral(full))
            return list(geom.geometryObjects)
    return []


def _frame_along(z: F64) -> F64:
    """A rotation whose third column is the unit vector ``z`` (the tool capsule's axis).

    Its first column is z × x̂ (z × ŷ where z is near x̂), normalised: written out, as
    ``np.cross`` costs ~25 µs a call (measured), and the clearance is measured every sample.
    """
    e = (1.0, 0.0, 0.0) if abs(z[0]) < 0.9 else (0.0, 1.0, 0.0)
    x = np.array([z[1] * e[2] - z[2] * e[1], z[2] * e[0] - z[0] * e[2],
                  z[0] * e[1] - z[1] * e[0]])
    x /= math.sqrt(x @ x)
    y = np.array([z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2],
                  z[0] * x[1] - z[1] * x[0]])
    return np.column_stack((x, y, z))


class ClearanceModel:
    """Distances between a scene and a robot's tool and moving links.

    Args:
        robot: The robot (its URDF's collision geometry, or visual where it has none).
        scene: The obstacles.
        frame: The tool frame (default: the robot's); the tool capsule spans flange → frame.
        tool: Include the tool capsule; False measures the moving links only (obstacles the
            tool is meant to touch, as a simulated task's objects it works on).
        hand: Include the bodies on the flange's joint (the last link and what moves rigidly
            with it: the hand that holds the tool); False leaves them out with the tool.

    Raises:
        BadInput: ``scene`` is not a :class:`Scene`.
        BadRobotConfig: the robot's ``tool_radius`` is negative or not finite.
    """

    def __init__(self, robot: Robot, scene: Scene, frame: str | None = None,
                 tool: bool = True, hand: bool = True) -> None:
        import coal

        if not isinstance(scene, Scene):
            raise BadInput(f"scene: found {type(scene).__name__}; expected a Scene "
                           "(load_scene(path) reads one)")
        radius = robot.config.tool_radius
        # parse_config accepts any finite number, and a RobotConfig can be built in code; a
        # negative capsule radius would make coal fail, or silently drop the tool.
        if isinstance(radius, bool) or not isinstance(radius, int | float) \
                or not math.isfinite(radius) or radius < 0:
            raise BadRobotConfig(robot.config.path or robot.name,
                                 f"tool_radius: found {plain(radius)}; expected a finite "
                                 "radius ≥ 0 [m] (0: no tool capsule)")
        self.robot, self.scene = robot, scene
        self._coal = coal
        self._req = coal.DistanceRequest()
        self._res = coal.DistanceResult()
        self.names: list[str] = []
        self._geoms: list[Any] = []
        self._joint: list[int] = []
        self._local: list[Any] = []
        model = robot.model
        last = model.frames[robot.frame_id(robot.flange_frame)].parentJoint
        for obj in self._robot_geometry():
            if obj.parentJoint < 2:  # the base and first link stand still relative to the table
                continue
            if not hand and obj.parentJoint == last:
                continue
            g = obj.geometry
            if hasattr(g, "buildConvexRepresentation"):
                g.buildConvexRepresentation(False)
                g = g.convex
            self.names.append(obj.name.rsplit("_", 1)[0])
            g.computeLocalAABB()
            self._geoms.append(g)
            self._joint.append(int(obj.parentJoint))
            self._local.append(obj.placement)
        self._tool_frame = robot.frame_id(frame)
        self._flange = robot.frame_id(robot.flange_frame)
        self._radius = robot.config.tool_radius if tool else 0.0
        world = robot.to_world(pin.SE3.Identity())
        self._obst = [(o.name, o.geometry(), self._tf(world * o.placement()))
                      for o in scene.obstacles]
        # bounding spheres, to compute only the pairs that may be the nearest (broad phase)
        self._part_c = np.array([np.asarray(g.aabb_center, dtype=float) for g in self._geoms]
                                ).reshape(-1, 3)  # in the geometry's own frame
        self._part_r = np.array([float(g.aabb_radius) for g in self._geoms])
        boxes = []  # each obstacle's axis-aligned bounding box in the base frame
        for _, og, oT in self._obst:
            og.computeLocalAABB()
            box = og.aabb_local
            corners = np.array([[x, y, z] for x in (box.min_[0], box.max_[0])
                                for y in (box.min_[1], box.max_[1])
                                for z in (box.min_[2], box.max_[2])])
            world_corners = corners @ oT.getRotation().T + oT.getTranslation()
            boxes.append((world_corners.min(axis=0), world_corners.max(axis=0)))
        self._obst_lo = np.array([b[0] for b in boxes]).reshape(-1, 3)
        self._obst_hi = np.array([b[1] for b in boxes]).reshape(-1, 3)
        self._data = model.createData()

    def _robot_geometry(self) -> list[Any]:
        return robot_geometry(self.robot, ("collision", "visual"))

    def _tf(self, T: Any) -> Any:
        return self._coal.Transform3s(T.rotation, T.translation)

    def _distance(self, g1: Any, T1: Any, g2: Any, T2: Any) -> float:
        self._res.clear()
        return float(self._coal.distance(g1, T1, g2, T2, self._req, self._res))

    def at(self, angles: F64) -> tuple[float, str, str]:
        """Smallest distance [m] at joint angles (nv,) [rad], the robot part and the obstacle.

        Raises:
            BadInput: ``angles`` are not nv finite numbers.
        """
        return self._at(self.robot.check_joints(angles, "ClearanceModel.at"))

    def _at(self, angles: F64) -> tuple[float, str, str]:
        r = self.robot
        model, data = r.model, self._data
        q = np.zeros(r.nq)
        r.q_into(angles, q)
        pin.framesForwardKinematics(model, data, q)
        best = (math.inf, "", "")
        parts: list[tuple[str, Any, Any]] = []  # name, geometry, pose (pin.SE3)
        centres = []
        radii = list(self._part_r)
        for name, g, j, local, c in zip(self.names, self._geoms, self._joint, self._local,
                                        self._part_c):
            T = data.oMi[j] * local
            parts.append((name, g, T))
            centres.append(T.rotation @ c + T.translation)
        if self._radius > 0:
            a = data.oMf[self._flange].translation
            b = data.oMf[self._tool_frame].translation
            axis = b - a
            length = float(np.linalg.norm(axis))
            if length > 1e-9:
                R = _frame_along(axis / length)
                # its rounded ends inside flange..tool frame, as the self-collision model's
                # (ifrecon.robot.self_collision): not past the tool centre point
                span = max(length - 2 * self._radius, 0.0)
                cap = self._coal.Capsule(self._radius, span)
                parts.append(("tool", cap, pin.SE3(R, 0.5 * (a + b))))
                centres.append(0.5 * (a + b))
                radii.append(self._radius + 0.5 * span)
        if not parts or not self._obst:
            return best
        # a part and an obstacle are no nearer than the part's bounding sphere and the
        # obstacle's bounding box; the pairs are measured nearest bound first, until the next
        # bound is no nearer than the nearest pair measured. Where the sphere and the box
        # overlap the pair is always measured (its depth has no bound): the result is the
        # all-pairs minimum, at a fraction of the pairs (one bowl of 13 bodies)
        c = np.array(centres)[:, None, :]
        outside = np.maximum(np.maximum(self._obst_lo[None] - c, c - self._obst_hi[None]), 0.0)
        bound = np.linalg.norm(outside, axis=2) - np.array(radii)[:, None]
        bound[bound <= 0.0] = -math.inf
        order = np.argsort(bound, axis=None, kind="stable")
        n_obst = len(self._obst)
        for k in order.tolist():
            i, o = divmod(k, n_obst)
            if bound[i, o] >= best[0]:
                break
            name, g, T = parts[i]
            oname, og, oT = self._obst[o]
            d = self._distance(g, self._tf(T), og, oT)
            if d < best[0]:
                best = (d, name, oname)
        return best

    def along(self, joints: F64) -> tuple[F64, list[tuple[str, str]]]:
        """Clearance [m] at every row of a joint path (N, nv) [rad], and the closest pairs.

        Raises:
            BadInput: ``joints`` is not a path of nv finite joint angles per row.
        """
        path = self.robot.check_joints(joints, "ClearanceModel.along", path=True)
        if path.ndim != 2:
            raise BadInput(f"ClearanceModel.along(joints): found shape {path.shape}; expected "
                           f"a path of joint angles [rad] of shape (N, {self.robot.nv})")
        out = np.empty(len(path))
        pairs = []
        for k, th in enumerate(path):  # checked once above, not per row
            d, part, obst = self._at(th)
            out[k] = d
            pairs.append((part, obst))
        return out, pairs

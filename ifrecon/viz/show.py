"""Build the meshcat scene of a demonstration, a reconstruction or a feasibility report.

What it shows: the arm animating through the tracked joints; a translucent ghost arm for the
raw demonstration beside it; tool paths as lines, in the paper's Figure 6 colours (raw black,
smoothed green, reconstructed magenta); segment boundaries as small spheres coloured by their
reason (task blue, environment orange, short grey, interface-preserved purple); infeasible
samples in red; the scene's obstacles; playback through time (meshcat's animation controls).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ifrecon.core.demonstration import Demonstration
from ifrecon.core.trajectory import PoseTrajectory
from ifrecon.exceptions import BadInput, MissingDependency
from ifrecon.lift.reconstruction import Reconstruction

F64 = NDArray[np.float64]
COLOURS = {"raw": 0x000000, "smoothed": 0x2ca02c, "reconstructed": 0xd62ad6,
           "task": 0x1f77b4, "environment": 0xff7f0e, "short": 0x888888,
           "interface-preserved": 0x9467bd, "infeasible": 0xe00000, "obstacle": 0x8c6d46,
           "arm": 0xd8d8d8, "ghost": 0x6a8cff}
FPS = 25


def _meshcat() -> Any:
    try:
        import meshcat
        import meshcat.geometry as g
        import meshcat.transformations as tf
        from meshcat.animation import Animation
    except ImportError as err:
        raise MissingDependency("the viewer", "viz") from err
    return meshcat, g, tf, Animation


@dataclass
class View:
    """A built scene.

    Attributes:
        visualizer: The meshcat ``Visualizer``.
        window: The recording window (:class:`~ifrecon.viz.window.RecordingWindow`).
        url: The live page, when served.
    """

    visualizer: Any
    window: Any
    url: str | None = None
    server: Any = None

    def close(self) -> None:
        """Stop the server, if one was started."""
        if self.server is not None:
            self.server.close()

    def html(self, title: str = "ifrecon") -> str:
        """The scene as a self-contained HTML page."""
        out: str = self.window.html(title)
        return out

    def save_html(self, path: str | Path, title: str = "ifrecon", *, overwrite: bool = False,
                  inputs: tuple[str | Path, ...] = ()) -> Path:
        """Write the page atomically.

        An existing ``path`` is replaced only with ``overwrite=True`` and only when it is a
        page ifrecon wrote; never an input.
        """
        from ifrecon.io.atomic import atomic_write
        from ifrecon.io.ownership import claim_output

        claim_output(path, inputs=inputs, overwrite=overwrite, flag="overwrite=True",
                     kind=".html")
        with atomic_write(path) as f:
            f.write(self.html(title))
        return Path(path)


def _geometry(obj: Any, g: Any) -> Any:
    """Meshcat geometry of a Pinocchio geometry object (mesh file or primitive)."""
    path = getattr(obj, "meshPath", "")
    if path and Path(path).is_file():
        ext = Path(path).suffix.lower()
        if ext == ".stl":
            return g.StlMeshGeometry.from_file(path)
        if ext == ".dae":
            return g.DaeMeshGeometry.from_file(path)
        if ext == ".obj":
            return g.ObjMeshGeometry.from_file(path)
    shape = obj.geometry
    kind = type(shape).__name__
    if kind == "Cylinder":
        return g.Cylinder(2 * shape.halfLength, shape.radius)
    if kind == "Box":
        return g.Box(list(2 * np.asarray(shape.halfSide)))
    if kind == "Sphere":
        return g.Sphere(shape.radius)
    if kind == "Capsule":
        return g.Cylinder(2 * shape.halfLength + 2 * shape.radius, shape.radius)
    return None


# meshcat's (three.js) cylinders run along y; URDF and coal cylinders along z
_Y_TO_Z = np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]], dtype=float)


def _arm(vis: Any, robot: Any, name: str, colour: int, opacity: float, g: Any) -> list[Any]:
    from ifrecon.robot.scene import robot_geometry

    objects = robot_geometry(robot, ("visual", "collision"))
    material = g.MeshLambertMaterial(color=colour, opacity=opacity, transparent=opacity < 1)
    kept = []
    for k, obj in enumerate(objects):
        geom = _geometry(obj, g)
        if geom is None:
            continue
        scale = np.asarray(getattr(obj, "meshScale", np.ones(3)), dtype=float)
        node = vis[name][f"{k}_{obj.name}"]
        node.set_object(geom, material)
        kept.append((node, obj, scale, type(obj.geometry).__name__ in ("Cylinder", "Capsule")
                     and not getattr(obj, "meshPath", "")))
    return kept


def _pose_matrices(robot: Any, parts: list[Any], joints: F64) -> list[list[F64]]:
    """Per frame, the 4×4 placement of each geometry part."""
    import pinocchio as pin

    model, data = robot.model, robot.model.createData()
    out = []
    for th in joints:
        pin.forwardKinematics(model, data, robot.q_of(th))
        frame = []
        for _node, obj, scale, along_y in parts:
            M = (data.oMi[obj.parentJoint] * obj.placement).homogeneous.copy()
            M[:3, :3] = M[:3, :3] * scale[None, :]
            frame.append(M @ _Y_TO_Z if along_y else M)
        out.append(frame)
    return out


def _line(vis: Any, name: str, points: F64, colour: int, g: Any) -> None:
    vis["paths"][name].set_object(
        g.Line(g.PointsGeometry(np.asarray(points, dtype=np.float32).T),
               g.LineBasicMaterial(color=colour, linewidth=2)))


def _joints_for(demo: Demonstration | PoseTrajectory, robot: Any, frame: str | None
                ) -> tuple[F64, Any]:
    from ifrecon.feasibility.check import check_feasibility

    report = check_feasibility(demo, robot, frame=frame)
    return report.joints, report


def show(obj: Demonstration | Reconstruction | Any, robot: Any, *,
         compare: Demonstration | PoseTrajectory | None = None, scene: Any = None,
         frame: str | None = None,
         smoothed: bool = True, serve: bool = False,
         boundaries: list[tuple[int, tuple[str, ...]]] | None = None) -> View:
    """Build (and optionally serve) the view of ``obj`` on ``robot``.

    Args:
        obj: A :class:`Demonstration` or any pose trajectory (its joints, or tracked ones), a
            :class:`Reconstruction` (the lifted demo, and its raw demo as the ghost) or a
            :class:`~ifrecon.feasibility.check.FeasibilityReport` together with
            ``compare`` holding its demonstration.
        robot: Robot name, TOML path or :class:`~ifrecon.Robot`.
        compare: The raw demonstration for the ghost arm (a Reconstruction brings its own).
        scene: Obstacles (a scene file or :class:`~ifrecon.robot.scene.Scene`).
        frame: Frame the demonstration's poses are of.
        smoothed: Also draw the Butterworth-smoothed raw path (green).
        serve: Start a meshcat server and stream the scene to it (``View.url``).
        boundaries: Segment boundaries to mark, ``(lifted sample, reasons)``; a
            Reconstruction brings its own.
    """
    meshcat, g, tf, Animation = _meshcat()
    from ifrecon.compare.baselines import butterworth
    from ifrecon.feasibility.check import FeasibilityReport
    from ifrecon.robot.model import load_robot
    from ifrecon.robot.scene import load_scene
    from ifrecon.viz.window import RecordingWindow

    arm = load_robot(robot)
    boundaries = list(boundaries or [])
    report = None
    lifted: Demonstration | PoseTrajectory
    raw: Demonstration | PoseTrajectory | None
    if isinstance(obj, Reconstruction):
        lifted, raw = obj.demo, obj.raw
        boundaries = [(b.sample, b.reasons) for b in obj.boundaries]
        report = obj.feasibility
    elif isinstance(obj, FeasibilityReport):
        if compare is None:
            raise BadInput("showing a FeasibilityReport needs its demonstration as compare=")
        lifted, raw, report = compare, None, obj
    elif isinstance(obj, Demonstration | PoseTrajectory):
        lifted, raw = obj, compare
    else:
        raise BadInput(f"cannot show a {type(obj).__name__}; give a Demonstration, a "
                       "Reconstruction or a FeasibilityReport")
    if report is not None and len(report.joints) == len(lifted):
        joints = report.joints
    elif lifted.joints is not None and lifted.joints.shape[1] == arm.nv:
        joints = lifted.joints
        report = None
    else:
        joints, report = _joints_for(lifted, arm, frame)
    live = None
    url = None
    server = None
    if serve:
        from meshcat.visualizer import ViewerWindow

        from ifrecon.viz.server import MeshcatServer

        server = MeshcatServer()
        live = ViewerWindow(zmq_url=server.zmq_url, start_server=False, server_args=[])
        url = server.web_url
    window = RecordingWindow(live)
    vis = meshcat.Visualizer(window=window)
    vis.delete()
    # look at the workspace from the front-left, 1.6 m away (three.js camera: y up)
    centre = np.asarray(lifted.position).mean(axis=0)
    eye = centre + np.array([1.1, -1.0, 0.6])
    vis["/Cameras/default"].set_transform(tf.translation_matrix(centre))
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(eye[0] - centre[0]), float(eye[2] - centre[2]),
                     float(-(eye[1] - centre[1]))])

    parts = _arm(vis, arm, "robot", COLOURS["arm"], 1.0, g)
    clips = [(parts, _pose_matrices(arm, parts, joints), lifted.time)]
    if raw is not None:
        raw_joints = raw.joints if raw.joints is not None and raw.joints.shape[1] == arm.nv \
            else _joints_for(raw, arm, frame)[0]
        ghost = _arm(vis, arm, "ghost", COLOURS["ghost"], 0.3, g)
        clips.append((ghost, _pose_matrices(arm, ghost, raw_joints), raw.time))
        _line(vis, "raw", raw.position, COLOURS["raw"], g)
        if smoothed and isinstance(raw, Demonstration) and len(raw) > 30:
            _line(vis, "smoothed", butterworth(raw).position, COLOURS["smoothed"], g)
    _line(vis, "reconstructed" if raw is not None else "demonstration", lifted.position,
          COLOURS["reconstructed"] if raw is not None else COLOURS["raw"], g)
    for k, (sample, reasons) in enumerate(boundaries):
        kind = next((r.split(":")[0] for r in reasons), "short")
        colour = COLOURS.get(kind, COLOURS["short"])
        node = vis["boundaries"][str(k)]
        node.set_object(g.Sphere(0.008), g.MeshLambertMaterial(color=colour))
        node.set_transform(tf.translation_matrix(lifted.position[sample]))
    if report is not None and not report.feasible:
        bad = (report.position_error > report.tolerances.position) | \
            (report.orientation_error > report.tolerances.orientation)
        rows = np.flatnonzero(bad)
        if report.first_failure is not None:
            rows = np.union1d(rows, [report.first_failure])
        pts = np.asarray(lifted.position[rows], dtype=np.float32).T
        vis["infeasible"].set_object(g.Points(
            g.PointsGeometry(pts), g.PointsMaterial(size=0.012, color=COLOURS["infeasible"])))
    if scene is not None:
        for k, o in enumerate(load_scene(scene).obstacles):
            if o.kind == "box":
                geom, fix = g.Box(list(o.size)), np.eye(4)
            elif o.kind == "sphere":
                geom, fix = g.Sphere(o.size[0]), np.eye(4)
            elif o.kind == "cylinder":
                geom, fix = g.Cylinder(o.size[1], o.size[0]), _Y_TO_Z
            else:
                geom, fix = g.StlMeshGeometry.from_file(o.file), np.diag([*o.size, 1.0])
            node = vis["obstacles"][f"{k}_{o.name}"]
            node.set_object(geom, g.MeshLambertMaterial(color=COLOURS["obstacle"],
                                                        opacity=0.6, transparent=True))
            node.set_transform(o.placement().homogeneous @ fix)
    # first frame as the still pose, then the animation over a common clock
    anim = Animation(default_framerate=FPS)
    duration = max(float(t[-1] - t[0]) for _, _, t in clips)
    n_frames = max(2, math.ceil(duration * FPS) + 1)
    for parts_k, mats, times in clips:
        rel = times - times[0]
        idx = np.minimum(np.searchsorted(rel, np.arange(n_frames) / FPS), len(rel) - 1)
        for j, (node, *_rest) in enumerate(parts_k):
            node.set_transform(mats[0][j])
        for f, i in enumerate(idx):
            with anim.at_frame(vis, f) as frame_vis:
                for j, (node, *_rest) in enumerate(parts_k):
                    frame_vis[node.path.lower().split("/", 2)[2]].set_transform(mats[i][j])
    vis.set_animation(anim, play=True, repetitions=1)
    return View(vis, window, url, server)

"""Build the meshcat scene of a demonstration, a reconstruction or a feasibility report.

What it shows, framed on the paths (:mod:`ifrecon.viz.camera`):

* the arm animating through the shown demonstration's joints (``/meshcat/robot``), and a
  translucent ghost arm for each demonstration compared with it (the raw one blue);
* the tool paths (``/meshcat/demos/NAME/path``), in the paper's Figure 6 colours (raw black,
  smoothed green, reconstructed magenta) and, for a reconstruction, each final segment
  coloured by the lift's decision (accepted, split, rejected, kept for a constraint);
* segment boundaries as small spheres coloured by their reason (task blue, environment
  orange, short grey, interface-preserved purple);
* the verdict (:mod:`ifrecon.viz.verdict`): for an infeasible demo, the first failing row as
  a red sphere, the arm in that configuration (a ghost, the failing link in red) and the
  reason as a label, and every infeasible sample as a red point; for a feasible one, the row
  where a joint comes nearest its limit (amber) and the least singular moment (purple);
* the scene's obstacles, and meshcat's playback controls.

The page (:meth:`View.html`) adds a panel beside the 3-D view: the verdict, a legend with a
toggle for each demonstration, and plots over time of the joints' margins, the singularity
measure and the clearance, with a cursor that follows the animation.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ifrecon.core.demonstration import Demonstration
from ifrecon.core.trajectory import PoseTrajectory
from ifrecon.exceptions import BadInput, MissingDependency
from ifrecon.lift.reconstruction import Reconstruction
from ifrecon.viz.colours import COLOURS, COMPARE_COLOURS, DECISION_COLOURS
from ifrecon.viz.panel import panel

F64 = NDArray[np.float64]
FPS = 25
PANEL_WIDTH = 340
"""Width [px] of the page's panel beside the 3-D view."""


def _meshcat() -> Any:
    try:
        import meshcat
        import meshcat.geometry as g
        import meshcat.transformations as tf
        from meshcat.animation import Animation
    except ImportError as err:
        raise MissingDependency("the viewer", "viz") from err
    return meshcat, g, tf, Animation


def _css(colour: int) -> str:
    return f"#{colour:06x}"


@dataclass
class View:
    """A built scene.

    Attributes:
        visualizer: The meshcat ``Visualizer``.
        window: The recording window (:class:`~ifrecon.viz.window.RecordingWindow`).
        url: The live page, when served.
        server: The meshcat server, when served.
        panel: The page's panel beside the 3-D view (HTML).
        marks: What the view marks (:class:`~ifrecon.viz.verdict.Marks`), when judged.
    """

    visualizer: Any
    window: Any
    url: str | None = None
    server: Any = None
    panel: str = ""
    marks: Any = None
    demos: list[str] = field(default_factory=list)

    def close(self) -> None:
        """Stop the server, if one was started."""
        if self.server is not None:
            self.server.close()

    def html(self, title: str = "ifrecon") -> str:
        """The scene as a self-contained HTML page, with its panel beside the 3-D view."""
        out: str = self.window.html(title, self.panel, PANEL_WIDTH if self.panel else 0)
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


# meshcat's (three.js) cylinders run along y; URDF and coal cylinders along z
_Y_TO_Z = np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]], dtype=float)


def _part_geometry(part: Any, g: Any) -> tuple[Any, F64]:
    """Meshcat geometry of a :class:`~ifrecon.viz.meshes.LinkMesh` and its frame fix."""
    if part.vertices is not None:
        return g.TriangularMeshGeometry(part.vertices, part.faces), np.eye(4)
    kind, *size = part.primitive
    if kind == "cylinder":
        return g.Cylinder(size[0], size[1]), _Y_TO_Z
    if kind == "box":
        return g.Box(list(size)), np.eye(4)
    return g.Sphere(size[0]), np.eye(4)


def _arm(vis: Any, parts: Sequence[Any], colour: int, opacity: float, g: Any,
         highlight: tuple[str, ...] = ()) -> list[tuple[Any, Any, F64]]:
    """Draw the arm's parts under ``vis``; the ``highlight`` ed links red and opaque."""
    material = g.MeshLambertMaterial(color=colour, opacity=opacity, transparent=opacity < 1)
    red = g.MeshLambertMaterial(color=COLOURS["infeasible"])
    kept = []
    for part in parts:
        geom, fix = _part_geometry(part, g)
        node = vis[part.name]
        node.set_object(geom, red if part.link in highlight else material)
        kept.append((node, part, fix))
    return kept


def _pose_matrices(robot: Any, parts: list[Any], joints: F64) -> list[list[F64]]:
    """Per frame, the 4×4 placement of each drawn part (base frame)."""
    import pinocchio as pin

    model, data = robot.model, robot.model.createData()
    base = robot.to_world(pin.SE3.Identity()).inverse()
    out = []
    for th in joints:
        pin.forwardKinematics(model, data, robot.q_of(th))
        out.append([(base * data.oMi[part.joint]).homogeneous @ part.placement @ fix
                    for _node, part, fix in parts])
    return out


def _line(node: Any, points: F64, colour: int, g: Any) -> None:
    node.set_object(g.Line(g.PointsGeometry(np.asarray(points, dtype=np.float32).T),
                           g.LineBasicMaterial(color=colour, linewidth=2)))


def _report_for(demo: Demonstration | PoseTrajectory, robot: Any, frame: str | None,
                scene: Any) -> Any:
    """The feasibility report of ``demo`` (its recorded joints judged as recorded)."""
    from ifrecon.feasibility.check import check_feasibility

    return check_feasibility(demo, robot, frame=frame, scene=scene)


def _label(vis: Any, text: str, at: F64, towards: F64, g: Any, tf: Any) -> None:
    """A text label at ``at`` [m] facing the point ``towards`` [m] (meshcat's text texture)."""
    texture = g.GenericTexture({"type": "_text", "text": text, "font_size": 28,
                                "font_face": "sans-serif"})
    material = g.MeshBasicMaterial(map=texture, transparent=True, side=0)  # front side only
    normal = np.asarray(towards, dtype=float) - at
    normal[2] = 0.0
    yaw = math.atan2(normal[1], normal[0]) + math.pi / 2
    vis.set_object(g.Box([0.24, 0.0005, 0.24]), material)
    vis.set_transform(tf.translation_matrix(at) @ tf.rotation_matrix(yaw, [0, 0, 1]))


def _positions(d: Demonstration | PoseTrajectory) -> F64:
    return np.asarray(d.position, dtype=float)


def show(obj: Demonstration | Reconstruction | Any, robot: Any, *,
         compare: Demonstration | PoseTrajectory | None = None, scene: Any = None,
         frame: str | None = None, smoothed: bool = True, serve: bool = False,
         boundaries: list[tuple[int, tuple[str, ...]]] | None = None,
         camera: str = "three-quarter",
         others: Sequence[tuple[str, Demonstration | PoseTrajectory]] = ()) -> View:
    """Build (and optionally serve) the view of ``obj`` on ``robot``.

    Args:
        obj: A :class:`Demonstration` or any pose trajectory (its joints, or tracked ones), a
            :class:`Reconstruction` (the lifted demo, and its raw demo as the ghost) or a
            :class:`~ifrecon.feasibility.check.FeasibilityReport` together with
            ``compare`` holding its demonstration.
        robot: Robot name, TOML path or :class:`~ifrecon.Robot`.
        compare: The raw demonstration for the ghost arm (a Reconstruction brings its own).
        scene: Obstacles (a scene file or :class:`~ifrecon.robot.scene.Scene`), drawn and
            used for the clearance.
        frame: Frame the demonstration's poses are of.
        smoothed: Also draw the Butterworth-smoothed raw path (green).
        serve: Start a meshcat server and stream the scene to it (``View.url``).
        boundaries: Segment boundaries to mark, ``(lifted sample, reasons)``; a
            Reconstruction brings its own.
        camera: The view: ``three-quarter``, ``front``, ``side`` or ``top``
            (:data:`~ifrecon.viz.camera.VIEWS`).
        others: Further demonstrations to compare, ``(name, demo)``: each its own colour,
            path, ghost arm and toggle.
    """
    meshcat, g, tf, Animation = _meshcat()
    from ifrecon.compare.baselines import butterworth
    from ifrecon.feasibility.check import FeasibilityReport
    from ifrecon.robot.model import load_robot
    from ifrecon.robot.scene import load_scene
    from ifrecon.viz.camera import frame_camera
    from ifrecon.viz.meshes import link_meshes
    from ifrecon.viz.verdict import marks as marks_of
    from ifrecon.viz.verdict import segment_decisions
    from ifrecon.viz.window import RecordingWindow

    arm = load_robot(robot)
    boundaries = list(boundaries or [])
    report = None
    decisions: list[str] = []
    segments: list[tuple[int, int]] = []
    lifted: Demonstration | PoseTrajectory
    raw: Demonstration | PoseTrajectory | None
    if isinstance(obj, Reconstruction):
        lifted, raw = obj.demo, obj.raw
        boundaries = [(b.sample, b.reasons) for b in obj.boundaries]
        report = obj.feasibility
        decisions = segment_decisions(obj)
        segments = [(s.start, s.stop) for s in obj.segments]
    elif isinstance(obj, FeasibilityReport):
        if compare is None:
            raise BadInput("showing a FeasibilityReport needs its demonstration as compare=")
        lifted, raw, report = compare, None, obj
    elif isinstance(obj, Demonstration | PoseTrajectory):
        lifted, raw = obj, compare
    else:
        raise BadInput(f"cannot show a {type(obj).__name__}; give a Demonstration, a "
                       "Reconstruction or a FeasibilityReport")
    obstacles = load_scene(scene) if scene is not None else None
    if report is None or len(report.joints) != len(lifted):
        report = _report_for(lifted, arm, frame, obstacles)
    joints = report.joints
    parts = link_meshes(arm)
    verdict = marks_of(report, arm, tuple(p.link for p in parts))

    live = url = server = None
    if serve:
        from meshcat.visualizer import ViewerWindow

        from ifrecon.viz.server import MeshcatServer

        server = MeshcatServer()
        live = ViewerWindow(zmq_url=server.zmq_url, start_server=False, server_args=[])
        url = server.web_url
    window = RecordingWindow(live)
    vis = meshcat.Visualizer(window=window)
    vis.delete()
    vis["/Axes"].set_property("visible", False)  # its red x axis would read as a failure

    # the camera first, then the paths: a live page shows them before the arms arrive
    framed = [_positions(lifted)] + ([_positions(raw)] if raw is not None else []) + \
        [_positions(d) for _, d in others]
    cam = frame_camera(np.vstack(framed), camera, margin=0.18)
    offset = cam.eye - cam.target
    # meshcat's orbit controls look at the world's origin and this viewer cannot move their
    # target: the scene (and the table's grid) is moved instead, its target to the origin
    vis["/meshcat"].set_transform(tf.translation_matrix(-cam.target))
    vis["/Grid"].set_transform(tf.translation_matrix(-cam.target))
    # three.js camera: y up
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(offset[0]), float(offset[2]), float(-offset[1])])

    demos: list[tuple[str, str, int]] = []  # (key, label, colour) for the legend
    main_key = "reconstructed" if raw is not None else "demonstration"
    main_colour = COLOURS["reconstructed"] if raw is not None else COLOURS["raw"]
    group = vis["demos"]
    if decisions:
        for k, ((a, b), decision) in enumerate(zip(segments, decisions)):
            stop = min(b + 1, len(lifted))
            if stop - a >= 2:
                _line(group[main_key]["path"][f"{k}_{decision}"], lifted.position[a:stop],
                      DECISION_COLOURS[decision], g)
    else:
        _line(group[main_key]["path"], lifted.position, main_colour, g)
    demos.append((main_key, "reconstructed (lifted)" if raw is not None else "demonstration",
                  main_colour))
    if raw is not None:
        _line(group["raw"]["path"], raw.position, COLOURS["raw"], g)
        demos.append(("raw", "raw", COLOURS["raw"]))
        if smoothed and isinstance(raw, Demonstration) and len(raw) > 30:
            _line(group["smoothed"]["path"], butterworth(raw).position, COLOURS["smoothed"], g)
            demos.append(("smoothed", "smoothed (Butterworth)", COLOURS["smoothed"]))
    extra = []
    for k, (name, d) in enumerate(others):
        key = f"compare_{k}"
        colour = COMPARE_COLOURS[k % len(COMPARE_COLOURS)]
        _line(group[key]["path"], d.position, colour, g)
        demos.append((key, name, colour))
        extra.append((key, d, colour))

    for k, (sample, reasons) in enumerate(boundaries):
        kind = next((r.split(":")[0] for r in reasons), "short")
        colour = COLOURS.get(kind, COLOURS["short"])
        node = vis["boundaries"][str(k)]
        node.set_object(g.Sphere(0.008), g.MeshLambertMaterial(color=colour))
        node.set_transform(tf.translation_matrix(lifted.position[sample]))

    if obstacles is not None:
        for k, o in enumerate(obstacles.obstacles):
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

    # the verdict on the path and on the arm
    marked = vis["verdict"]
    if not verdict.feasible and verdict.row is not None:
        bad = (report.position_error > report.tolerances.position) | \
            (report.orientation_error > report.tolerances.orientation)
        rows = np.union1d(np.flatnonzero(bad), [verdict.row])
        marked["infeasible"].set_object(g.Points(
            g.PointsGeometry(np.asarray(lifted.position[rows], dtype=np.float32).T),
            g.PointsMaterial(size=0.012, color=COLOURS["infeasible"])))
        at = np.asarray(lifted.position[verdict.row], dtype=float)
        marked["failure"].set_object(g.Sphere(0.015),
                                     g.MeshLambertMaterial(color=COLOURS["infeasible"]))
        marked["failure"].set_transform(tf.translation_matrix(at))
        still = _arm(marked["arm"], parts, COLOURS["failing-arm"], 0.35, g, verdict.links)
        for (node, _p, _f), M in zip(still, _pose_matrices(arm, still,
                                                           joints[verdict.row:verdict.row + 1])[0]):
            node.set_transform(M)
        short = f"row {verdict.row}: " + (report.failure.kind if report.failure else "fails")
        if verdict.joint:
            short += f" {verdict.joint}"
        _label(marked["label"], short, at + np.array([0.0, 0.0, 0.12]), cam.eye, g, tf)
    elif verdict.feasible:
        if verdict.row is not None:
            marked["nearest-limit"].set_object(
                g.Sphere(0.011), g.MeshLambertMaterial(color=COLOURS["nearest-limit"]))
            marked["nearest-limit"].set_transform(
                tf.translation_matrix(lifted.position[verdict.row]))
        if verdict.singular_row is not None:
            marked["least-singular"].set_object(
                g.Sphere(0.011), g.MeshLambertMaterial(color=COLOURS["least-singular"]))
            marked["least-singular"].set_transform(
                tf.translation_matrix(lifted.position[verdict.singular_row]))

    # the arms, then their animation over a common clock
    robot_parts = _arm(vis["robot"], parts, COLOURS["arm"], 1.0, g)
    clips = [(robot_parts, _pose_matrices(arm, robot_parts, joints), lifted.time)]
    if raw is not None:
        raw_joints = raw.joints if raw.joints is not None and raw.joints.shape[1] == arm.nv \
            else _report_for(raw, arm, frame, None).joints
        ghost = _arm(group["raw"]["arm"], parts, COLOURS["ghost"], 0.3, g)
        clips.append((ghost, _pose_matrices(arm, ghost, raw_joints), raw.time))
    for key, d, colour in extra:
        d_joints = d.joints if d.joints is not None and d.joints.shape[1] == arm.nv \
            else _report_for(d, arm, frame, None).joints
        ghost = _arm(group[key]["arm"], parts, colour, 0.3, g)
        clips.append((ghost, _pose_matrices(arm, ghost, d_joints), d.time))
    anim = Animation(default_framerate=FPS)
    duration = max(float(t[-1] - t[0]) for _, _, t in clips)
    n_frames = max(2, math.ceil(duration * FPS) + 1)
    for parts_k, mats, times in clips:
        rel = times - times[0]
        idx = np.minimum(np.searchsorted(rel, np.arange(n_frames) / FPS), len(rel) - 1)
        for j, (node, *_rest) in enumerate(parts_k):
            node.set_transform(mats[0][j])
        moving = [j for j, (_node, part, _fix) in enumerate(parts_k) if part.joint > 0]
        for f, i in enumerate(idx):
            with anim.at_frame(vis, f) as frame_vis:
                for j in moving:
                    node = parts_k[j][0]
                    frame_vis[node.path.lower().split("/", 2)[2]].set_transform(mats[i][j])
    vis.set_animation(anim, play=True, repetitions=1)
    page = panel(report, verdict, lifted, demos, decisions, boundaries,
                 lifted.clearance if report.clearance is None else report.clearance)
    return View(vis, window, url, server, page, verdict, [k for k, _, _ in demos])

"""The service's work, run in its worker processes: each keeps the robot models it has built.

A worker process builds a robot (Pinocchio model, collision model) once, on the first request
that names it, and answers every later request for it from memory. Functions here take and
return plain JSON-ready values (or bytes), so that they cross the process boundary cheaply;
bad input comes back as :class:`~ifrecon.exceptions.BadInput`, which the app turns into 422.

A request's demonstration is either a JSON object (``demonstration``: the fields of
:class:`~ifrecon.core.demonstration.Demonstration` by name, positions [m], times [s]) or an
uploaded ``.csv`` / ``.npz`` file (``upload``: its bytes), read by the library's own readers.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from ifrecon.core.demonstration import Demonstration
from ifrecon.core.interface import BUILTIN, Interface, interface_from_dict
from ifrecon.core.params import ReconstructionParams
from ifrecon.core.trajectory import PoseTrajectory
from ifrecon.core.untrusted import PARSE_ERRORS
from ifrecon.exceptions import BadInput

_ROBOTS: dict[str, Any] = {}


def robot(name: str) -> Any:
    """The named robot, built once per worker process.

    Only the robots ifrecon ships: a request never makes the server read a file it names.

    Raises:
        BadInput: another name.
    """
    from ifrecon.robot.model import load_robot, shipped_robots

    if name not in shipped_robots():
        raise BadInput(f"request: robot {name!r} is not served; expected one of "
                       f"{', '.join(shipped_robots())}")
    if name not in _ROBOTS:
        _ROBOTS[name] = load_robot(name)
    return _ROBOTS[name]


def warm(names: list[str]) -> None:
    """Build the robots (and their collision models) before the first request needs them."""
    from ifrecon.feasibility.check import self_model

    for name in names:
        self_model(robot(name), True, 0.0)


def trajectory(data: Any) -> PoseTrajectory:
    """A pose trajectory from a request's ``demonstration`` object, or BadInput naming the field."""
    if not isinstance(data, dict):
        raise BadInput(f"request: 'demonstration' is {type(data).__name__}; expected an object "
                       "with 'time', 'position' and 'orientation'")
    missing = [k for k in ("time", "position", "orientation") if k not in data]
    if missing:
        raise BadInput(f"request: 'demonstration' has no {missing[0]!r}; expected 'time' [s], "
                       "'position' [[x, y, z], …] [m] and 'orientation' [[qx, qy, qz, qw], …]")
    arrays = {}
    for key in ("time", "position", "orientation"):
        try:
            arrays[key] = np.asarray(data[key], dtype=float)
        except (TypeError, ValueError):
            raise BadInput(f"request: 'demonstration.{key}' is not an array of numbers") from None
    return PoseTrajectory(time=arrays["time"], position=arrays["position"],
                          orientation=arrays["orientation"], source="request")


def served_interface(value: Any, where: str) -> Interface | None:
    """A request's interface: a built-in name or an inline definition, never a file's path.

    Raises:
        BadInput: anything else, naming ``where`` (the field or query parameter).
    """
    if value is None or isinstance(value, Interface):
        return value
    if isinstance(value, str) and value in BUILTIN:
        return BUILTIN[value]
    if isinstance(value, dict):
        return interface_from_dict(value, f"request: {where!r}")
    raise BadInput(f"request: {where!r} is {str(value)[:80]!r}; expected one of "
                   f"{', '.join(sorted(BUILTIN))} or an inline definition {{\"name\": …, "
                   "\"modes\": [[…], …]}} (a server reads no interface file)")


def served_scene(value: Any, where: str = "scene", root: str | None = None) -> Any:
    """A request's scene: an inline one (the scene format's JSON form), or a job's scene file.

    Args:
        value: ``{"obstacles": [{"type": "box", "size": [...], "xyz": [...]}, ...]}`` (the
            format of :mod:`ifrecon.robot.scene`; sizes and positions [m], angles [rad]), or
            with ``root`` a scene file's path relative to it; None for none.
        where: The field or query parameter, in messages.
        root: The folder a job reads (under the server's data folder), or None.

    Returns:
        The :class:`~ifrecon.robot.scene.Scene`, or None.

    Raises:
        BadInput: not a scene; an inline mesh (a server reads no file a request names); a
            file outside ``root`` or a mesh file of it outside ``root``.
    """
    from ifrecon.robot.scene import load_scene, parse_scene

    if value is None:
        return None
    if isinstance(value, dict):
        items = value.get("obstacles", value.get("obstacle"))
        for k, o in enumerate(items if isinstance(items, list) else []):
            if isinstance(o, dict) and o.get("type") == "mesh":
                raise BadInput(f"request: {where!r} obstacle {k}: a mesh; a server reads no "
                               "file a request names: give boxes, spheres and cylinders (or "
                               "a scene file in a job's folder)")
        return parse_scene(value, f"request: {where!r}")
    if isinstance(value, str) and value and root is not None:
        base = Path(root).resolve()
        path = _file_in(base, value, f"{where!r} {value[:200]!r} names no file inside the "
                        "job's folder; give a scene file there, or an inline scene")
        scene = load_scene(path)
        for o in scene.obstacles:
            if o.kind == "mesh" and not Path(o.file).resolve().is_relative_to(base):
                raise BadInput(f"{value[:200]}: obstacle {o.name!r}: mesh file {o.file!r} "
                               "lies outside the job's folder")
        return scene
    raise BadInput(f"request: {where!r} is {str(value)[:80]!r}; expected a scene object "
                   "{\"obstacles\": [{\"type\": \"box\", \"size\": [...], \"xyz\": [...]}]}"
                   + (" or a scene file in the job's folder" if root is not None else ""))


def _file_in(base: Path, name: str, refused: str) -> Path:
    """The file ``name`` in the folder ``base`` (resolved).

    Raises:
        BadInput: ``refused``, when it is no file or lies outside ``base`` (a request never
            names a file elsewhere).
    """
    try:
        path = (base / name).resolve()
        inside = path.is_relative_to(base) and path.is_file()
    except (OSError, ValueError, RuntimeError):
        inside = False
    if not inside:
        raise BadInput(f"request: {refused}")
    return path


def unpack(data: bytes, kind: str, folder: str, size: int, members: int) -> list[str]:
    """``POST /v1/jobs`` with an archive: it extracted into ``folder`` (:mod:`.archive`).

    Args:
        data: The archive's bytes.
        kind: ``"zip"`` or ``"tar"``.
        folder: The new folder, under the server's data folder.
        size: The most bytes the members may hold once extracted.
        members: The most members.
    """
    from ifrecon.service.archive import Limits, extract

    return extract(data, kind, Path(folder), Limits(size, members))


def demonstration(data: Any, source: str = "request") -> Demonstration:
    """A demonstration from a request's ``demonstration`` object, or BadInput naming the field.

    The keys are :class:`~ifrecon.core.demonstration.Demonstration`'s fields: ``time`` [s],
    ``position`` [m], ``orientation`` (x, y, z, w), ``gripper`` in [0, 1], ``mode`` (1-based),
    ``interface`` (a built-in name or an inline definition), and optionally ``mask``,
    ``clearance`` [m], ``joints`` [rad], ``robot``; what :func:`demonstration_json` gives.
    ``source`` names it in messages.
    """
    if not isinstance(data, dict):
        raise BadInput(f"request: 'demonstration' is {type(data).__name__}; expected an object "
                       "with 'time', 'position', 'orientation', 'gripper', 'mode', 'interface'")
    needed = ("time", "position", "orientation", "gripper", "mode", "interface")
    missing = [k for k in needed if k not in data]
    if missing:
        raise BadInput(f"request: 'demonstration' has no {missing[0]!r}; a lift needs "
                       f"{', '.join(repr(k) for k in needed)}")
    optional = ("mask", "clearance", "joints", "robot")
    unknown = sorted(set(data) - set(needed) - set(optional) - {"source"})
    if unknown:
        raise BadInput(f"request: 'demonstration' has an unknown key {unknown[0][:80]!r}; "
                       f"expected {', '.join(needed + optional)}")
    fields = {k: data[k] for k in needed[:5] + optional if data.get(k) is not None}
    for key in ("time", "position", "orientation", "gripper", "mode", "mask", "clearance",
                "joints"):
        if key in fields and not isinstance(fields[key], list):
            raise BadInput(f"request: 'demonstration.{key}' is "
                           f"{type(fields[key]).__name__}; expected an array")
    iface = served_interface(data["interface"], "demonstration.interface")
    if iface is None:
        raise BadInput("request: 'demonstration.interface' is null; expected one of "
                       f"{', '.join(sorted(BUILTIN))} or an inline definition")
    return Demonstration(**fields, interface=iface, source=source)


def demonstration_json(demo: Demonstration) -> dict[str, Any]:
    """``demo`` as the JSON object :func:`demonstration` reads back (the same numbers).

    The mask is given when the modes do not imply it (a lifted demonstration), as the CSV
    writer does; clearance, joints and robot when the demonstration has them.
    """
    iface = demo.interface
    out: dict[str, Any] = {
        "time": demo.time.tolist(), "position": demo.position.tolist(),
        "orientation": demo.orientation.tolist(), "gripper": demo.gripper.tolist(),
        "mode": demo.mode.tolist(),
        "interface": iface.name if iface.is_builtin else iface.to_dict()}
    if demo.is_lifted or not np.array_equal(iface.mask(demo.mode), demo.mask):
        out["mask"] = demo.mask.astype(int).tolist()
    for key in ("clearance", "joints"):
        value = getattr(demo, key)
        if value is not None:
            out[key] = value.tolist()
    if demo.robot:
        out["robot"] = demo.robot
    return out


def read_upload(data: bytes, suffix: str, name: str, interface: Any = None, *,
                lift: bool = False) -> Demonstration | PoseTrajectory:
    """An uploaded ``.csv`` or ``.npz`` file, read by the library's readers.

    The readers take paths, so the bytes go to a private temporary folder (0700) that is
    removed after reading; messages name the file ``name`` instead of that folder.

    Args:
        data: The file's bytes.
        suffix: ``".csv"`` or ``".npz"``.
        name: The file's name in messages and in the demonstration's ``source``.
        interface: The interface (a built-in name or inline definition) of a file that does
            not record one.
        lift: Read a full demonstration (gripper and modes), as a lift needs; else any
            pose trajectory, as a check needs.
    """
    from ifrecon.io import load, load_trajectory

    iface = served_interface(interface, "interface")
    folder = Path(tempfile.mkdtemp(prefix="ifrecon-upload-"))
    path = folder / f"upload{suffix}"
    try:
        with open(path, "wb") as f:
            f.write(data)
        try:
            demo = load(path, iface) if lift else load_trajectory(path, iface)
        except BadInput as err:
            message = str(err)
            for spelled in {str(path), str(path.resolve()), os.fspath(path.resolve())}:
                message = message.replace(spelled, name)
            message = message.replace(str(folder), "")
            raise BadInput(message) from None
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return demo.with_(source=name)


def _robot_name(payload: dict[str, Any], required: bool) -> str | None:
    name = payload.get("robot")
    if name is None and not required:
        return None
    if not isinstance(name, str) or not name:
        raise BadInput(f"request: 'robot' is {name!r}; expected a robot name, e.g. 'xarm7'")
    return name


def _option(payload: dict[str, Any], key: str, kind: type, default: Any) -> Any:
    """A request's option ``key`` of type ``kind``, or BadInput naming it.

    A null is the default, but for ``table``, where it means no table.
    """
    value = payload.get(key, default)
    if value is None:
        return None if key == "table" else default
    if kind is bool and isinstance(value, bool):
        return value
    if isinstance(value, bool):  # a bool is an int to Python, not a number to a user
        pass
    elif isinstance(value, kind):
        return value
    elif kind is float and isinstance(value, int):
        return float(value)
    raise BadInput(f"request: {key!r} is {str(value)[:80]!r}; expected "
                   f"{'true or false' if kind is bool else kind.__name__}")


def _given(payload: dict[str, Any], lift: bool) -> Demonstration | PoseTrajectory:
    upload = payload.get("upload")
    if upload is not None:
        data, suffix, name = upload
        return read_upload(data, suffix, name, payload.get("interface"), lift=lift)
    if lift:
        return demonstration(payload.get("demonstration"))
    return trajectory(payload.get("demonstration"))


def served(kind: str, payload: dict[str, Any]) -> tuple[str, bytes]:
    """``POST /v1/check`` or ``/v1/reconstruct``: the answer's media type and body.

    A JSON request comes as its bytes (``payload["json"]``) and the answer leaves encoded:
    both are this worker's work, not the event loop's that every request shares (the server
    process took 9.7 ms of CPU a 10 s check with them, 3.0 ms without: 320 requests, 2
    workers, ``/proc`` CPU times).
    """
    if "json" in payload:
        options = dict(payload)
        try:
            decoded = json.loads(options.pop("json"))
        except PARSE_ERRORS:  # not JSON, or nested too deep to parse
            raise BadInput("request: the body is not JSON; expected an object with "
                           "'demonstration' and its options") from None
        if not isinstance(decoded, dict):
            raise BadInput("request: the body is not a JSON object")
        decoded.pop("upload", None)  # only an uploaded file sets it
        payload = decoded | options
    out = check(payload) if kind == "check" else reconstruct(payload)
    if isinstance(out, bytes):
        return "text/csv", out
    return "application/json", json.dumps(out, allow_nan=False).encode()


def check(payload: dict[str, Any]) -> dict[str, Any]:
    """``POST /v1/check``: the report as ``ifrecon check --json`` prints it."""
    return _check(payload, _given(payload, lift=False))


def _check(payload: dict[str, Any], demo: Demonstration | PoseTrajectory,
           root: str | None = None) -> dict[str, Any]:
    from ifrecon.feasibility.check import check_feasibility

    name = _robot_name(payload, required=True)
    table = _option(payload, "table", float, 0.0)
    frame = _option(payload, "frame", str, None)
    arm = robot(str(name))
    scene = served_scene(_scene_value(payload), "scene", root)
    if scene is not None:
        from ifrecon.robot.scene import ClearanceModel

        scene = ClearanceModel(arm, scene, frame)
    report = check_feasibility(demo, arm, frame=frame, scene=scene,
                               solver=_option(payload, "solver", str, "active-set"),
                               search_paths=_option(payload, "search", bool, True),
                               self_collision=_option(payload, "self_collision", bool, True),
                               table=table)
    out: dict[str, Any] = report.to_dict()
    return out


def _scene_value(payload: dict[str, Any]) -> Any:
    """The request's ``scene``: a JSON body's object, or an upload's query text (JSON)."""
    value = payload.get("scene")
    if isinstance(value, str) and "upload" in payload:
        try:
            value = json.loads(value)
        except PARSE_ERRORS:
            raise BadInput("request: query parameter 'scene' is not JSON; expected a scene "
                           "object {\"obstacles\": [...]}") from None
    return value


def params(value: Any) -> ReconstructionParams:
    """The lift's parameters from a request's ``params`` object (``epsilon``, ``delta`` …)."""
    if value is None:
        return ReconstructionParams()
    if not isinstance(value, dict):
        raise BadInput(f"request: 'params' is {type(value).__name__}; expected an object such "
                       "as {\"epsilon\": 100, \"delta\": 0.02}")
    return ReconstructionParams().updated(**value)


def reconstruct(payload: dict[str, Any]) -> dict[str, Any] | bytes:
    """``POST /v1/reconstruct``: the lifted demonstration, its decision log, its check.

    Returns:
        With ``format`` ``"csv"``: the lifted demonstration's CSV, the bytes ``ifrecon
        reconstruct`` writes. Else ``demonstration`` (as the request's), ``reconstruction``
        (what ``ifrecon reconstruct --json`` prints: segments, boundaries, the merge log)
        and, with a robot, ``feasibility`` (the lifted demonstration's report, as ``ifrecon
        check --json`` prints it).
    """
    from ifrecon.io.csv_format import csv_bytes
    from ifrecon.lift.reconstruction import reconstruct as lift

    fmt = payload.get("format", "json")
    if fmt not in ("json", "csv"):
        raise BadInput(f"request: 'format' is {str(fmt)[:80]!r}; expected json or csv")
    name = _robot_name(payload, required=False)
    chosen = params(payload.get("params"))
    frame = _option(payload, "frame", str, None)
    if frame is not None and name is None:
        raise BadInput("request: 'frame' needs 'robot'")
    demo = _given(payload, lift=True)
    if not isinstance(demo, Demonstration):  # a reader returns one when lift=True
        raise BadInput(f"{demo.source}: no gripper and mode; a lift needs them")
    scene = served_scene(_scene_value(payload))
    if scene is not None and name is None:
        raise BadInput("request: 'scene' needs 'robot' (the lift keeps the arm clear of it)")
    rec = lift(demo, params=chosen, robot=None if name is None else robot(name), frame=frame,
               scene=scene, solver=_option(payload, "solver", str, "active-set"))
    if payload.get("format") == "csv":
        return csv_bytes(rec.demo)
    return {"demonstration": demonstration_json(rec.demo), "reconstruction": rec.to_dict(),
            "feasibility": None if rec.feasibility is None else rec.feasibility.to_dict()}


def job_file(shared: None, kind: str, path: str, options: dict[str, Any], target: str | None,
             root: str) -> dict[str, Any]:
    """One file of a job: what ``ifrecon check --json`` / ``reconstruct --json`` print of it.

    Args:
        shared: :func:`ifrecon.batch.map`'s shared object: none, as the worker keeps the
            robots it has built (:func:`robot`).
        kind: ``"check"``, ``"reconstruct"`` or ``"export"``.
        path: The file, under the server's data folder.
        options: The job's options (those of :func:`check` / :func:`reconstruct`; for
            export ``lift`` and ``task``).
        target: For reconstruct, where the lifted file goes (it must not exist yet).
        root: The job's folder: a scene file it names, and the scene a demonstration's
            ``# scene:`` names (for reconstruct, as the command line uses it), must lie in it.

    Returns:
        The file's summary; for export also ``"episode"``, the
        :class:`~ifrecon.core.dataset.Episode` the job's dataset is built of (not JSON: the
        job takes it out before recording the summary).
    """
    from ifrecon.io import load, load_trajectory

    iface = served_interface(options.get("interface"), "interface")
    if kind == "check":
        return job_demo(None, kind, load_trajectory(path, iface), options, target, root)
    return job_demo(None, kind, load(path, iface), options, target, root)


def job_demo(shared: None, kind: str, demo: Demonstration | PoseTrajectory,
             options: dict[str, Any], target: str | None, root: str) -> dict[str, Any]:
    """One demonstration of a job (a file's, or an episode of a recording): as :func:`job_file`."""
    from dataclasses import replace

    from ifrecon.io import save
    from ifrecon.robot.scene import rebased_scene, recorded_scene

    payload = dict(options)
    if kind == "check":
        return _check(payload, demo, root)
    if not isinstance(demo, Demonstration):
        raise BadInput(f"{demo.source}: no control mode and gripper read; a lift needs them")
    name = _robot_name(payload, required=False)
    if kind == "export":
        return _export_episode(demo, payload, name)
    from ifrecon.lift.reconstruction import reconstruct as lift

    scene = served_scene(payload.get("scene"), "scene", root)
    if name is not None and scene is None and demo.scene:
        recorded = recorded_scene(demo)  # as ifrecon reconstruct --robot uses it
        if recorded is not None:
            inside = os.path.relpath(recorded.resolve(), Path(root).resolve())
            scene = served_scene(inside, f"{Path(str(demo.source)).name}: metadata scene",
                                 root)
    rec = lift(demo, params=params(payload.get("params")),
               robot=None if name is None else robot(name), scene=scene,
               frame=_option(payload, "frame", str, None),
               solver=_option(payload, "solver", str, "active-set"))
    out = rec.demo
    value = rebased_scene(out.scene, out.source, str(target))
    save(out if value == out.scene else replace(out, scene=value), str(target))
    summary: dict[str, Any] = {"input": demo.source} | rec.to_dict() | {"output": target}
    return summary


def export_lift(options: dict[str, Any]) -> str:
    """An export job's lift: its ``lift`` option, else kinematic with a robot, else paper."""
    lift = options.get("lift") or ("kinematic" if options.get("robot") else "paper")
    if lift not in ("raw", "paper", "kinematic"):
        raise BadInput(f"request: 'lift' is {str(lift)[:80]!r}; expected raw, paper or "
                       "kinematic")
    if lift == "kinematic" and not options.get("robot"):
        raise BadInput("request: 'lift' kinematic needs 'robot'")
    return str(lift)


def _export_episode(demo: Demonstration, payload: dict[str, Any], name: str | None
                    ) -> dict[str, Any]:
    """One demonstration of an export job: lifted as ``ifrecon export`` lifts it."""
    episode = _exported(demo, payload, name)
    return {"input": demo.source, "samples": len(episode.demo), "feasible": episode.feasible,
            "reason": episode.reason, "episode": episode}


def _exported(demo: Demonstration, payload: dict[str, Any], name: str | None) -> Any:
    """The :class:`~ifrecon.core.dataset.Episode` an export job makes of ``demo``."""
    from ifrecon.learn.dataset import prepare_dataset

    (episode,) = prepare_dataset([demo], robot=None if name is None else robot(name),
                                 lift=export_lift(payload),  # type: ignore[arg-type]
                                 task=_option(payload, "task", str, ""),
                                 params=params(payload.get("params"))).episodes
    return episode


def export_dataset(episodes: list[Any], options: dict[str, Any], target: str
                   ) -> dict[str, Any]:
    """An export job's dataset of its episodes, written at ``target`` as ``ifrecon export``.

    Args:
        episodes: The episodes of the files that did not fail, in the job's file order.
        options: The job's options (``format``, ``lift``, ``robot``).
        target: The dataset's place (a new folder or file under the job's folder).

    Returns:
        What ``ifrecon export --json`` prints (``output``, ``format``, ``lift``, ``episodes``,
        ``frames``, ``feasible``).
    """
    from ifrecon.core.dataset import build
    from ifrecon.io.exports import EXPORTERS

    lift = export_lift(options)
    ds = build(episodes, lift)
    name = options.get("robot")
    names = [] if name is None else list(robot(str(name)).joint_names)
    out = EXPORTERS[options["format"]].write(ds, target, overwrite=False, inputs=[],
                                             robot_type=name or "", joint_names=names)
    feasible = sum(1 for e in ds.episodes if e.feasible)
    return {"output": str(out), "format": options["format"], "lift": lift,
            "episodes": len(ds.episodes), "frames": len(ds.states),
            "feasible": feasible if name else None}


def recording(path: str, options: dict[str, Any]) -> list[Demonstration | PoseTrajectory]:
    """The episodes of a recording under the server's data folder, read by its inline map.

    A bag through ``topics`` (a topic map, the TOML file's tables as JSON), a LeRobot
    dataset through ``features`` (a feature map). With ``robot``, a map's joints are that
    arm's (and a pose is its forward kinematics when the map gives joints and no pose), as
    ``--robot`` does on the command line. A map's ``interface`` is a built-in name (the
    server reads no interface file; the job's ``interface`` may be an inline definition).

    Raises:
        BadInput: the map or the recording, named (the map as the request's field).
    """
    iface = served_interface(options.get("interface"), "interface")
    name = _robot_name(options, required=False)
    arm = None if name is None else robot(name)
    frame = _option(options, "frame", str, None)
    forward = None if arm is None else (lambda q: arm.poses(q, frame))
    if options.get("features") is not None:
        from ifrecon.io.feature_map import feature_map
        from ifrecon.io.lerobot_dataset import read_lerobot

        features = feature_map(_map(options, "features"), "request: 'features'")
        _map_interface(features.interface, "features", iface)
        return list(read_lerobot(path, features, interface=iface, forward=forward,
                                 robot=name))
    from ifrecon.io.bag_format import read_bag
    from ifrecon.io.topic_map import topic_map

    topics = topic_map(_map(options, "topics"), "request: 'topics'")
    _map_interface(topics.interface, "topics", iface)
    return list(read_bag(path, topics, interface=iface,
                         joint_names=None if arm is None else list(arm.joint_names),
                         forward=forward, robot=name))


def _map_interface(value: str | None, key: str, given: Interface | None) -> None:
    """A map's interface: a built-in name, unless the job gives its own (which wins)."""
    if given is None and value is not None and value not in BUILTIN:
        raise BadInput(f"request: {key!r} 'interface' is {value[:80]!r}; expected one of "
                       f"{', '.join(sorted(BUILTIN))} (a server reads no interface file: give "
                       "an inline definition as the job's 'interface')")


def _map(options: dict[str, Any], key: str) -> dict[str, Any]:
    value = options.get(key)
    if not isinstance(value, dict):
        raise BadInput(f"request: {key!r} is {str(value)[:80]!r}; expected the map's object "
                       "(the TOML file's tables as JSON)")
    return value


def map_file(name: str, key: str, root: str) -> dict[str, Any]:
    """A topic or feature map sent as a TOML file in a job's archive: its tables.

    Args:
        name: The file's name, relative to ``root``.
        key: ``"topics"`` or ``"features"``, in messages.
        root: The job's folder: the archive's top, or its one folder.

    Raises:
        BadInput: no such file inside ``root``, or not TOML (naming the file).
    """
    import tomllib

    path = _file_in(Path(root).resolve(), name, f"{key!r} {name[:200]!r} names no file in "
                    "the archive; give the map's TOML file in it, or the map inline as JSON "
                    "text")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as err:
        raise BadInput(f"{name[:200]}: not a TOML {'topic' if key == 'topics' else 'feature'} "
                       f"map ({str(err)[:200]})") from None
    return data


def recordings_in(folder: Path, key: str) -> list[Path]:
    """The recordings a job over ``folder`` reads with its ``topics`` or ``features`` map.

    ``folder`` itself when it is a recording (a bag file or ROS 2 bag folder; a LeRobot
    dataset folder) or a file, else the recordings directly in it (not hidden ones, not
    recursively, as a job's demonstration files), sorted by name.

    Raises:
        BadInput: a folder holding none, saying what was looked for.
    """
    from ifrecon.io.bag_format import is_bag
    from ifrecon.io.lerobot_dataset import is_lerobot_dataset

    one = is_bag if key == "topics" else is_lerobot_dataset
    if one(folder) or not folder.is_dir():
        return [folder]
    found = sorted(p for p in folder.iterdir() if not p.name.startswith(".") and one(p))
    if not found:
        what = ("no ROS bag (a .bag, .db3 or .mcap file, or a ROS 2 bag folder with its "
                "metadata.yaml)" if key == "topics" else
                "no LeRobot dataset (a folder with meta/info.json)")
        raise BadInput(f"{folder}: is no recording and holds {what} to read with {key!r}")
    return found


def recorded_episode(source: str, options: dict[str, Any]) -> Demonstration | PoseTrajectory:
    """One episode of a recording, read again by the job's map: the one named ``source``.

    Args:
        source: The episode's name, ``RECORDING#episodeK`` (a bag of one episode: the
            recording itself), as a job's entry names it, under the server's data folder.
        options: The job's options (its map, interface, robot, frame).

    Raises:
        BadInput: the recording no longer holds that episode (it lists those it holds).
    """
    path, sep, tail = source.rpartition("#")
    if not (sep and tail.startswith("episode") and tail[7:].isdigit()):  # run#2.mcap's own
        path = source
    episodes = recording(path, options)
    for demo in episodes:
        if str(demo.source) == source:
            return demo
    held = ", ".join(Path(str(d.source)).name for d in episodes[:5])
    raise BadInput(f"{source}: the recording holds no such episode now (it holds {held}"
                   f"{' …' if len(episodes) > 5 else ''}); was it changed since the job ran?")


def view_page(kind: str, source: str, output: str | None, options: dict[str, Any],
              arm: str, root: str, target: str, title: str) -> None:
    """``GET /v1/results/{id}/view``: the page ``ifrecon view --html`` writes, at ``target``.

    What is shown on the arm: a check's input (a file, or an episode of a recording, read
    again with the job's map); a reconstruct's lifted file with its raw input as the ghost;
    an export's episode as the dataset holds it (lifted again here, as the job lifted it,
    with its raw as the ghost; a ``raw`` export's alone).

    Args:
        kind: The job's kind: ``"check"``, ``"reconstruct"`` or ``"export"``.
        source: The result's input: a demonstration file, or a recording's episode
            (``bag.mcap#episode3``) when ``options`` has a map.
        output: A reconstruct's lifted file; else None.
        options: The job's options (robot, frame, scene, interface, map, lift, params).
        arm: The robot it is shown on: the job's, or the one asked for when it named none.
        root: The job's folder (its scene file, and the ``# scene:`` a file records, lie in it).
        target: Where the page goes (written atomically; it must not exist yet).
        title: The page's title.
    """
    from ifrecon.io import load, load_trajectory
    from ifrecon.robot.scene import recorded_scene
    from ifrecon.viz.show import show

    iface = served_interface(options.get("interface"), "interface")
    recorded = "topics" in options or "features" in options
    raw: Demonstration | PoseTrajectory
    if recorded:
        raw = recorded_episode(source, options)
    else:
        raw = load(source, iface) if kind == "export" else load_trajectory(source, iface)
    shown: Demonstration | PoseTrajectory = raw
    compare: Demonstration | PoseTrajectory | None = None
    if kind == "reconstruct" and output is not None:
        shown, compare = load_trajectory(output, iface), raw
    elif kind == "export":
        if not isinstance(raw, Demonstration):
            raise BadInput(f"{raw.source}: no control mode and gripper read; a lift needs them")
        episode = _exported(raw, options, _robot_name(options, required=False))
        if export_lift(options) != "raw":
            shown, compare = episode.demo, raw
    scene = served_scene(options.get("scene"), "scene", root)
    if scene is None:
        found = recorded_scene(compare if compare is not None else shown)
        if found is not None:
            scene = served_scene(os.path.relpath(found.resolve(), Path(root).resolve()),
                                 "metadata scene", root)
    view = show(shown, robot(arm), compare=compare, scene=scene,
                frame=_option(options, "frame", str, None))
    view.save_html(target, title=title)


def robot_facts(name: str) -> dict[str, Any]:
    """``GET /v1/robots/{name}``: joints, limits [rad, rad/s, rad/s²], home, frames."""
    r = robot(name)

    def listed(values: Any) -> list[float | None]:
        return [float(v) if np.isfinite(v) else None for v in np.asarray(values, dtype=float)]
    return {"name": r.name, "joints": list(r.joint_names), "lower": listed(r.lower),
            "upper": listed(r.upper), "velocity": listed(r.velocity),
            "acceleration": listed(r.acceleration), "home": listed(r.home),
            "tool_frame": r.tool_frame}

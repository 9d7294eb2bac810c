"""LeRobot v3 datasets in: each episode as a demonstration, through a feature map.

A dataset is a folder with ``meta/info.json`` (``codebase_version`` v3.x, ``fps``, the
``features`` with their dtype, shape and element names) and its frames in
``data/chunk-*/file-*.parquet`` (a row per frame: a column per feature, ``episode_index``,
``frame_index``, ``timestamp``). Which features hold the pose, gripper, mode and joints is
the feature map's (:mod:`ifrecon.io.feature_map`).

* Frames are grouped by ``episode_index`` and put in ``frame_index`` order; an episode's
  time is ``frame_index / fps`` [s] — exact, where the float32 ``timestamp`` column rounds —
  and a ``timestamp`` more than half a frame from it is refused (dropped or repeated frames).
* Orientations are read as the map states: quaternions (x, y, z, w), rotation vectors [rad]
  or roll, pitch, yaw [rad] about the fixed x, y, z axes; they become unit quaternions made
  continuous from frame to frame.
* Features are float32 in most datasets: a pose read from one is as precise as float32
  (about 1e-7 relative; 0.1 µm at 1 m).
* With ``joints`` and no pose, the caller's forward kinematics gives the pose, and the joints
  become the demonstration's joint columns.

Bad datasets — no or bad ``meta/info.json``, a feature or element name the map asks for that
the dataset lacks (those it has are listed), a frame that is not finite, a timestamp off its
frame — raise :class:`~ifrecon.exceptions.BadInput` naming the file, feature and frame.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ifrecon.core import quaternion as quat
from ifrecon.core.demonstration import Demonstration
from ifrecon.core.interface import Interface
from ifrecon.core.trajectory import PoseTrajectory
from ifrecon.core.untrusted import PATH_ERRORS, READ_ERRORS
from ifrecon.exceptions import BadInput, MissingDependency
from ifrecon.io.feature_map import Elements, FeatureMap
from ifrecon.io.recording import Forward, recording_interface

F64 = NDArray[np.float64]


def is_lerobot_dataset(path: str | Path) -> bool:
    """Whether ``path`` is a folder with a ``meta/info.json`` (a LeRobot dataset's layout)."""
    try:
        return Path(path).is_dir() and (Path(path) / "meta" / "info.json").is_file()
    except PATH_ERRORS:
        return False


def _info(root: Path) -> dict[str, Any]:
    f = root / "meta" / "info.json"
    try:
        info = json.loads(f.read_text(encoding="utf-8"))
    except UnicodeDecodeError as err:
        raise BadInput(f"{f}: not UTF-8 text ({err}); expected a LeRobot dataset's "
                       "meta/info.json") from None
    except READ_ERRORS as err:  # the file, or its JSON
        raise BadInput(f"{f}: cannot be read as JSON ({type(err).__name__}: {err}); expected "
                       "a LeRobot dataset's meta/info.json") from None
    if not isinstance(info, dict):
        raise BadInput(f"{f}: holds {type(info).__name__}; expected a JSON object")
    version = info.get("codebase_version")
    if not isinstance(version, str) or not version.startswith("v3"):
        raise BadInput(f"{f}: codebase_version {version!r}; expected a LeRobot v3 dataset "
                       "('v3.0')")
    fps = info.get("fps")
    if isinstance(fps, bool) or not isinstance(fps, (int, float)) or not math.isfinite(fps) \
            or fps <= 0:
        raise BadInput(f"{f}: fps {fps!r}; expected a positive frame rate [Hz]")
    if not isinstance(info.get("features"), dict):
        raise BadInput(f"{f}: no 'features' object; expected the dataset's features")
    return info


def _columns(info: dict[str, Any], source: Path, elements: Elements, what: str
             ) -> list[int]:
    """The element indices of a feature that a map entry takes."""
    feature = info["features"].get(elements.feature)
    f = source / "meta" / "info.json"
    if not isinstance(feature, dict):
        have = ", ".join(sorted(info["features"])) or "none"
        raise BadInput(f"{f}: no feature {elements.feature!r} ({what}); the dataset's "
                       f"features: {have}")
    shape = feature.get("shape")
    width = int(np.prod(shape)) if isinstance(shape, list) and shape else 1
    names = feature.get("names")
    if isinstance(names, dict):  # some datasets write {"motors": [...]}
        names = next(iter(names.values()), None)
    if elements.names is not None:
        if not isinstance(names, list):
            raise BadInput(f"{f}: feature {elements.feature!r} ({what}) has no element "
                           "names; give 'index' in the feature map instead")
        missing = [n for n in elements.names if n not in names]
        if missing:
            raise BadInput(f"{f}: feature {elements.feature!r} ({what}) has no element "
                           f"{missing[0]!r}; its elements: {', '.join(map(str, names))}")
        return [names.index(n) for n in elements.names]
    if elements.index is not None:
        bad = [i for i in elements.index if i >= width]
        if bad:
            raise BadInput(f"{f}: feature {elements.feature!r} ({what}) has {width} "
                           f"elements; index {bad[0]} is beyond them")
        return list(elements.index)
    return list(range(width))


def _frames(root: Path, features: list[str]) -> dict[str, NDArray[Any]]:
    """Every frame's ``features`` and its episode and frame index, from all data files."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError as err:
        raise MissingDependency("reading LeRobot datasets", "learn") from err
    files = sorted((root / "data").glob("chunk-*/file-*.parquet"))
    if not files:
        raise BadInput(f"{root / 'data'}: no chunk-*/file-*.parquet; expected the dataset's "
                       "frames")
    wanted = [*dict.fromkeys(features), "episode_index", "frame_index", "timestamp"]
    parts: dict[str, list[NDArray[Any]]] = {k: [] for k in wanted}
    for f in files:
        try:
            table = pq.read_table(f)
        except (pa.ArrowException, OSError) as err:
            raise BadInput(f"{f}: not a readable Parquet file ({err})") from None
        for k in wanted:
            if k not in table.column_names:
                raise BadInput(f"{f}: no column {k!r}; its columns: "
                               f"{', '.join(table.column_names)}")
            col = table.column(k).combine_chunks()
            if pa.types.is_fixed_size_list(col.type) or pa.types.is_list(col.type):
                values = np.asarray(col.flatten().to_numpy(zero_copy_only=False),
                                    dtype=np.float64).reshape(len(col), -1)
            else:
                values = col.to_numpy(zero_copy_only=False)
            parts[k].append(values)
    return {k: np.concatenate(v) for k, v in parts.items()}


def _orientation(values: F64, rotation: str) -> F64:
    if rotation == "quaternion":
        q = values
    elif rotation == "rotvec":
        q = quat.exp(values)
    else:  # roll, pitch, yaw about the fixed x, y, z axes: R = Rz(yaw) Ry(pitch) Rx(roll)
        r, p, y = (values[:, k] / 2 for k in range(3))
        cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), \
            np.sin(y)
        q = np.stack([sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
                      cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy], axis=1)
    out: F64 = quat.continuous(quat.normalize(q))
    return out


def read_lerobot(path: str | Path, features: FeatureMap, *,
                 interface: str | Interface | None = None, forward: Forward | None = None,
                 robot: str | None = None) -> list[Demonstration | PoseTrajectory]:
    """Read a LeRobot v3 dataset's episodes (module docstring), in episode order.

    Args:
        path: The dataset folder.
        features: Which features hold which fields.
        interface: Overrides the feature map's interface.
        forward: The robot's forward kinematics (needed when the map has joints, no pose).
        robot: The robot's name, recorded in the demonstrations.

    Raises:
        BadInput: the dataset or the map does not give what is needed.
    """
    root = Path(path)
    if not is_lerobot_dataset(root):
        raise BadInput(f"{root}: no meta/info.json; expected a LeRobot v3 dataset folder")
    info = _info(root)
    fps = float(info["fps"])
    lifts = features.mode is not None and features.gripper is not None
    loaded = recording_interface(str(root), "feature map", features.source,
                                 pose=features.position is not None, forward=forward,
                                 lifts=lifts, interface=interface,
                                 map_interface=features.interface)
    entries = {k: getattr(features, k) for k in ("position", "orientation", "gripper", "mode",
                                                 "joints") if getattr(features, k) is not None}
    cols = {k: _columns(info, root, e, k) for k, e in entries.items()}
    frames = _frames(root, [e.feature for e in entries.values()])
    values = {k: frames[e.feature][:, cols[k]] for k, e in entries.items()}
    for k, v in values.items():
        bad = np.flatnonzero(~np.isfinite(v).all(axis=1))
        if len(bad):
            i = int(bad[0])
            raise BadInput(f"{root}: feature {entries[k].feature!r} ({k}) of episode "
                           f"{int(frames['episode_index'][i])}, frame "
                           f"{int(frames['frame_index'][i])}: {v[i].tolist()}; expected "
                           "finite numbers")
    episode, frame = frames["episode_index"].astype(np.int64), frames["frame_index"]
    order = np.lexsort((frame, episode))
    out: list[Demonstration | PoseTrajectory] = []
    for e in np.unique(episode):
        rows = order[episode[order] == e]
        f = frame[rows].astype(np.int64)
        time = (f - f[0]) / fps
        stamp = frames["timestamp"][rows].astype(np.float64)
        off = np.flatnonzero(np.abs((stamp - stamp[0]) - time) > 0.5 / fps)
        if len(off):
            j = int(off[0])
            raise BadInput(f"{root}: episode {int(e)}, frame {int(f[j])}: timestamp "
                           f"{stamp[j]:.6g} s is not its frame's {f[j] / fps:.6g} s at "
                           f"{fps:g} fps; expected one frame every 1/fps")
        if len(rows) < 2 or (np.diff(f) <= 0).any():
            raise BadInput(f"{root}: episode {int(e)} has {len(rows)} frames with repeated "
                           "frame indices or fewer than two; expected increasing frames")
        joints = values["joints"][rows] if "joints" in values else None
        if "position" in values:
            assert features.orientation is not None and features.orientation.rotation
            position = values["position"][rows]
            orientation = _orientation(values["orientation"][rows],
                                       features.orientation.rotation)
        else:
            assert forward is not None and joints is not None
            position, orientation = forward(joints)
        name = f"{root}#episode{int(e)}"
        fields: dict[str, Any] = {"time": time, "position": position,
                                  "orientation": orientation, "joints": joints,
                                  "robot": robot or info.get("robot_type") or None,
                                  "source": name}
        if loaded is None:
            out.append(PoseTrajectory(**fields))
            continue
        out.append(Demonstration(gripper=values["gripper"][rows, 0],
                                 mode=values["mode"][rows, 0], interface=loaded, **fields))
    return out


__all__ = ["is_lerobot_dataset", "read_lerobot"]

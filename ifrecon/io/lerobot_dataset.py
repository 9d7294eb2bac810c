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
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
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


def dataset_info(root: Path) -> dict[str, Any]:
    """``meta/info.json`` of the dataset at ``root``, checked (v3, a frame rate [Hz], features).

    Raises:
        BadInput: no such file, not JSON, not a v3 dataset's.
    """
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


MAX_ELEMENTS = 4096
"""The most elements a feature read here may have (images are videos, not read)."""


def feature_width(info: dict[str, Any], source: Path, name: str) -> int:
    """How many elements feature ``name`` of ``info`` has (its shape's product).

    Raises:
        BadInput: a shape that is not a list of positive whole numbers of at most
            :data:`MAX_ELEMENTS` elements in all.
    """
    shape = info["features"][name].get("shape", [1])
    if not isinstance(shape, list) or not shape or not all(
            isinstance(d, int) and not isinstance(d, bool) and d > 0 for d in shape):
        raise BadInput(f"{source / 'meta' / 'info.json'}: feature {name!r} has shape "
                       f"{shape!r}; expected a list of positive whole numbers")
    width = math.prod(shape)
    if width > MAX_ELEMENTS:
        raise BadInput(f"{source / 'meta' / 'info.json'}: feature {name!r} has shape {shape} "
                       f"({width} elements); expected at most {MAX_ELEMENTS}")
    return width


def element_columns(info: dict[str, Any], source: Path, elements: Elements, what: str
             ) -> list[int]:
    """The element indices of a feature that a map entry takes."""
    feature = info["features"].get(elements.feature)
    f = source / "meta" / "info.json"
    if not isinstance(feature, dict):
        have = ", ".join(sorted(info["features"])) or "none"
        raise BadInput(f"{f}: no feature {elements.feature!r} ({what}); the dataset's "
                       f"features: {have}")
    width = feature_width(info, source, elements.feature)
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
        index = [names.index(n) for n in elements.names]
        if max(index) >= width:
            raise BadInput(f"{f}: feature {elements.feature!r} ({what}) names "
                           f"{len(names)} elements but has shape {width}; expected one name "
                           "an element")
        return index
    if elements.index is not None:
        bad = [i for i in elements.index if i >= width]
        if bad:
            raise BadInput(f"{f}: feature {elements.feature!r} ({what}) has {width} "
                           f"elements; index {bad[0]} is beyond them")
        return list(elements.index)
    return list(range(width))


def numeric_column(pa: Any, f: Path, name: str, col: Any,
                   rows: NDArray[np.intp] | None = None) -> NDArray[Any]:
    """One column as numbers (rows, width): a plain column is one element wide.

    ``rows``: the file's row of each of the column's (messages name them), when the column
    is some of a file's rows.

    Raises:
        BadInput: nulls, lists of differing lengths, or values that are not numbers.
    """
    if col.null_count:
        row = int(np.flatnonzero(np.asarray(col.is_null().to_numpy(zero_copy_only=False)))[0])
        raise BadInput(f"{f}: column {name!r} row {_row(row, rows)} is null; expected a value "
                       "in every frame")
    typ = col.type
    if pa.types.is_fixed_size_list(typ) or pa.types.is_list(typ) or \
            pa.types.is_large_list(typ):
        item = typ.value_type
        lengths = np.asarray(col.value_lengths().to_numpy(zero_copy_only=False)) \
            if not pa.types.is_fixed_size_list(typ) else np.full(len(col), typ.list_size)
        if len(lengths) and (lengths != lengths[0]).any():
            row = int(np.flatnonzero(lengths != lengths[0])[0])
            raise BadInput(f"{f}: column {name!r} row {_row(row, rows)} holds "
                           f"{int(lengths[row])} elements, row {_row(0, rows)} "
                           f"{int(lengths[0])}; expected the same in every "
                           "frame")
        if not (pa.types.is_integer(item) or pa.types.is_floating(item) or
                pa.types.is_boolean(item)) or col.flatten().null_count:
            raise BadInput(f"{f}: column {name!r} holds lists of {item}; expected numbers")
        width = int(lengths[0]) if len(lengths) else 0
        flat = np.asarray(col.flatten().to_numpy(zero_copy_only=False))
        return flat.reshape(len(col), width)
    if not (pa.types.is_integer(typ) or pa.types.is_floating(typ) or pa.types.is_boolean(typ)):
        raise BadInput(f"{f}: column {name!r} holds {typ}; expected numbers")
    return np.asarray(col.to_numpy(zero_copy_only=False)).reshape(len(col), 1)


def _row(k: int, rows: NDArray[np.intp] | None) -> int:
    """The file's row of a column's ``k``-th."""
    return k if rows is None else int(rows[k])


def data_files(root: Path) -> list[Path]:
    """The dataset's data files, ``data/chunk-*/file-*.parquet``, in name order.

    Raises:
        BadInput: there are none.
    """
    files = sorted(f for f in (root / "data").glob("chunk-*/file-*.parquet") if f.is_file())
    if not files:
        raise BadInput(f"{root / 'data'}: no chunk-*/file-*.parquet file; expected the "
                       "dataset's frames")
    return files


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


def _pyarrow() -> tuple[Any, Any]:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError as err:
        raise MissingDependency("reading LeRobot datasets", "learn") from err
    return pa, pq


INDEX_COLUMNS = ("episode_index", "frame_index", "timestamp")
"""The columns that say which frame a row is: all that is read of a dataset to list it."""


def _index(root: Path, features: list[str]
           ) -> tuple[list[Path], list[int], dict[str, NDArray[Any]]]:
    """The data files, their rows, and every row's episode, frame index and timestamp.

    Only those three columns are read (a column of a million frames is 8 MB); the other
    columns are only looked for in each file's schema.
    """
    pa, pq = _pyarrow()
    files = data_files(root)
    wanted = [*dict.fromkeys(features), *INDEX_COLUMNS]
    parts: dict[str, list[NDArray[Any]]] = {k: [] for k in INDEX_COLUMNS}
    sizes = []
    for f in files:
        try:
            names = pq.read_schema(f).names
            table = pq.read_table(f, columns=[k for k in INDEX_COLUMNS if k in names])
        except (pa.ArrowException, OSError, ValueError) as err:
            raise BadInput(f"{f}: not a readable Parquet file ({err})") from None
        for k in wanted:
            if k not in names:
                raise BadInput(f"{f}: no column {k!r}; its columns: "
                               f"{', '.join(names) or 'none'}")
        for k in INDEX_COLUMNS:
            parts[k].append(numeric_column(pa, f, k, table.column(k).combine_chunks()))
        sizes.append(table.num_rows)
    out = {k: np.concatenate(v) for k, v in parts.items()}
    if not len(out["frame_index"]):
        raise BadInput(f"{root / 'data'}: no frames; expected at least one episode")
    for k in INDEX_COLUMNS:
        if out[k].shape[1] != 1:
            raise BadInput(f"{files[0]}: column {k!r} holds {out[k].shape[1]} elements a "
                           "frame; expected one number")
    for k in ("episode_index", "frame_index"):
        v = out[k][:, 0]
        bad = np.flatnonzero(~np.isfinite(v.astype(float)) | (v.astype(float) != np.round(
            v.astype(float))) | (v.astype(float) < 0))
        if len(bad):
            raise BadInput(f"{root}: {k} of row {int(bad[0])} is {float(v[bad[0]]):g}; "
                           "expected a whole number ≥ 0")
    ts = out["timestamp"][:, 0].astype(float)
    bad = np.flatnonzero(~np.isfinite(ts))
    if len(bad):
        raise BadInput(f"{root}: timestamp of row {int(bad[0])} is {ts[bad[0]]}; expected a "
                       "finite time [s]")
    return files, sizes, out


@dataclass(frozen=True)
class DatasetEpisode:
    """One episode of a LeRobot dataset, not read yet: what reading it alone needs.

    :func:`lerobot_episodes` makes them from the dataset's index columns; :meth:`read` reads
    the episode's own rows (the Parquet row groups that hold them: lerobot writes a row group
    an episode) and gives what :func:`read_lerobot` gives of it, so that a worker reads its
    own episode and the process that lists the episodes holds none of them. Picklable.

    Attributes:
        source: The episode's name (``DATASET#episode3``).
        root: The dataset folder.
        episode: Its ``episode_index``.
        features: The feature map.
        interface: The interface of its demonstrations, or None for pose trajectories.
        robot: The robot's name, recorded in the demonstration (or the dataset's
            ``robot_type``).
        fps: The dataset's frame rate [Hz].
        rows: Its rows in frame order: a data file and the rows in it, for each file that
            holds some (in file order).
    """

    source: str
    root: str
    episode: int
    features: FeatureMap
    interface: Interface | None
    robot: str | None
    fps: float
    rows: tuple[tuple[str, NDArray[np.intp]], ...]

    def __len__(self) -> int:
        """Its frames (as the demonstration read will have)."""
        return sum(len(r) for _, r in self.rows)

    @property
    def lifts(self) -> bool:
        """Whether it reads as a :class:`Demonstration` (mode, gripper and an interface)."""
        return self.interface is not None

    def read(self, forward: Forward | None = None) -> Demonstration | PoseTrajectory:
        """The episode, as :func:`read_lerobot` reads it.

        Args:
            forward: The robot's forward kinematics (needed when the map has joints, no pose).

        Raises:
            BadInput: a value of the episode that is missing or bad (names the file, the
                feature, the episode and the frame).
        """
        root, features = Path(self.root), self.features
        if features.position is None and forward is None:
            raise BadInput(f"{root}: the feature map gives joints but no pose; the pose is "
                           "the robot's forward kinematics of the joints: give the robot "
                           "(--robot)")
        info = dataset_info(root)
        entries = _entries(features)
        cols = {k: element_columns(info, root, e, k) for k, e in entries.items()}
        names = list(dict.fromkeys(e.feature for e in entries.values()))
        frames = _episode_frames(root, self.rows, [*names, "frame_index"])
        # rows come file by file; an episode whose frames alternate between files is put back
        # in frame order
        order = np.argsort(frames["frame_index"][:, 0], kind="stable")
        frames = {k: v[order] for k, v in frames.items()}
        for e in entries.values():
            width = feature_width(info, root, e.feature)
            if frames[e.feature].shape[1] != width:
                raise BadInput(f"{root / 'data'}: column {e.feature!r} holds "
                               f"{frames[e.feature].shape[1]} elements a frame; "
                               f"meta/info.json gives it shape {width}")
        frame = frames["frame_index"][:, 0].astype(np.int64)
        episode = np.full(len(frame), self.episode, dtype=np.int64)
        values = {k: frames[e.feature][:, cols[k]].astype(np.float64)
                  for k, e in entries.items()}
        for k, v in values.items():
            bad = np.flatnonzero(~np.isfinite(v).all(axis=1))
            if len(bad):
                i = int(bad[0])
                raise BadInput(f"{root}: feature {entries[k].feature!r} ({k}) of episode "
                               f"{self.episode}, frame {int(frame[i])}: {v[i].tolist()}; "
                               "expected finite numbers")
        _check_values(root, values, entries, episode, frame, self.interface)
        time = (frame - frame[0]) / self.fps
        joints = values.get("joints")
        if "position" in values:
            assert features.orientation is not None and features.orientation.rotation
            position = values["position"]
            orientation = _orientation(values["orientation"], features.orientation.rotation)
        else:
            assert forward is not None and joints is not None
            position, orientation = forward(joints)
        fields: dict[str, Any] = {"time": time, "position": position,
                                  "orientation": orientation, "joints": joints,
                                  "robot": self.robot, "source": self.source}
        if self.interface is None:
            return PoseTrajectory(**fields)
        if "mask" in values:  # a lifted dataset's: modes may be 0
            fields["mask"] = values["mask"].astype(bool)
        return Demonstration(gripper=values["gripper"][:, 0],
                             mode=values["mode"][:, 0].astype(np.int64),
                             interface=self.interface, **fields)


def _entries(features: FeatureMap) -> dict[str, Elements]:
    return {k: getattr(features, k) for k in ("position", "orientation", "gripper", "mode",
                                              "joints", "mask")
            if getattr(features, k) is not None}


_GROUPS: dict[tuple[Any, ...], Any] = {}
"""The row groups read last (one entry): the next episode of a worker is most often in them."""


def _episode_frames(root: Path, rows: Sequence[tuple[str, NDArray[np.intp]]],
                    columns: list[str]) -> dict[str, NDArray[Any]]:
    """``columns`` (rows, width) of an episode's rows, read from the row groups holding them.

    Only those rows are checked (numbers, one width a column); messages name the file's row.
    """
    pa, pq = _pyarrow()
    parts: dict[str, list[NDArray[Any]]] = {k: [] for k in columns}
    for name, local in rows:
        f = Path(name)
        try:
            meta = pq.ParquetFile(f).metadata
            ends = np.cumsum([meta.row_group(i).num_rows for i in range(meta.num_row_groups)])
            first = int(np.searchsorted(ends, int(local.min()), side="right"))
            last = int(np.searchsorted(ends, int(local.max()), side="right"))
            groups = list(range(first, last + 1))
            key = (name, f.stat().st_mtime_ns, tuple(groups), tuple(columns))
            table = _GROUPS.get(key)
            if table is None:
                _GROUPS.clear()
                table = _GROUPS[key] = pq.ParquetFile(f).read_row_groups(groups,
                                                                         columns=columns)
        except (pa.ArrowException, OSError, ValueError) as err:
            raise BadInput(f"{f}: not a readable Parquet file ({err})") from None
        offset = int(ends[first - 1]) if first else 0
        taken = table.take(pa.array(local - offset))
        for k in columns:
            values = numeric_column(pa, f, k, taken.column(k).combine_chunks(), rows=local)
            if parts[k] and values.shape[1] != parts[k][0].shape[1]:
                raise BadInput(f"{f}: column {k!r} holds {values.shape[1]} elements a frame, "
                               f"{rows[0][0]} {parts[k][0].shape[1]}; expected the same")
            parts[k].append(values)
    return {k: np.concatenate(v) for k, v in parts.items()}


def lerobot_episodes(path: str | Path, features: FeatureMap, *,
                     interface: str | Interface | None = None, forward: Forward | None = None,
                     robot: str | None = None) -> list[DatasetEpisode]:
    """A LeRobot v3 dataset's episodes, each to be read on its own (:class:`DatasetEpisode`).

    Reads the dataset's index columns (episode, frame index, timestamp) and checks what they
    decide (the columns are there, each frame once, timestamps on their frames); each
    episode's features are read and checked by :meth:`DatasetEpisode.read`. Arguments as
    :func:`read_lerobot` (``forward`` is only checked for here).

    Raises:
        BadInput: the dataset or the map does not give what is needed.
    """
    root = Path(path)
    if not is_lerobot_dataset(root):
        raise BadInput(f"{root}: no meta/info.json; expected a LeRobot v3 dataset folder")
    info = dataset_info(root)
    fps = float(info["fps"])
    lifts = features.mode is not None and features.gripper is not None
    loaded = recording_interface(str(root), "feature map", features.source,
                                 pose=features.position is not None, forward=forward,
                                 lifts=lifts, interface=interface,
                                 map_interface=features.interface)
    entries = _entries(features)
    for what, wanted in entries.items():
        element_columns(info, root, wanted, what)
    files, sizes, frames = _index(root, [w.feature for w in entries.values()])
    episode = frames["episode_index"][:, 0].astype(np.int64)
    frame = frames["frame_index"][:, 0].astype(np.int64)
    starts = np.r_[0, np.cumsum(sizes)]
    out: list[DatasetEpisode] = []
    for e, rows in episode_rows(root, episode, frame):
        f = frame[rows]
        if len(rows) < 2:
            warnings.warn(f"{root}: episode {int(e)} has one frame; it is skipped (a "
                          "trajectory needs two)", DatasetWarning, stacklevel=2)
            continue
        time = (f - f[0]) / fps
        stamp = frames["timestamp"][rows, 0].astype(np.float64)
        off = np.flatnonzero(np.abs((stamp - stamp[0]) - time) > 0.5 / fps)
        if len(off):
            j = int(off[0])
            raise BadInput(f"{root}: episode {int(e)}, frame {int(f[j])}: timestamp "
                           f"{stamp[j]:.6g} s is not its frame's {f[j] / fps:.6g} s at "
                           f"{fps:g} fps; expected one frame every 1/fps")
        where = np.searchsorted(starts, rows, side="right") - 1
        parts = []
        for i in dict.fromkeys(where.tolist()):
            inside = rows[where == i]
            parts.append((str(files[i]), (inside - starts[i]).astype(np.intp)))
        out.append(DatasetEpisode(f"{root}#episode{int(e)}", str(root), int(e), features,
                                  loaded, robot or info.get("robot_type") or None, fps,
                                  tuple(parts)))
    if not out:
        raise BadInput(f"{root}: no episode has two frames; expected at least one")
    return out


def iter_lerobot(path: str | Path, features: FeatureMap, *,
                 interface: str | Interface | None = None, forward: Forward | None = None,
                 robot: str | None = None) -> Iterator[Demonstration | PoseTrajectory]:
    """A dataset's episodes, read one at a time as they are asked for (as :func:`read_lerobot`).

    The memory it needs is the index columns (:func:`lerobot_episodes`) and one episode's
    row groups.
    """
    for episode in lerobot_episodes(path, features, interface=interface, forward=forward,
                                    robot=robot):
        yield episode.read(forward)


def read_lerobot(path: str | Path, features: FeatureMap, *,
                 interface: str | Interface | None = None, forward: Forward | None = None,
                 robot: str | None = None) -> list[Demonstration | PoseTrajectory]:
    """Read a LeRobot v3 dataset's episodes (module docstring), in episode order, all at once.

    Args:
        path: The dataset folder.
        features: Which features hold which fields.
        interface: Overrides the feature map's interface.
        forward: The robot's forward kinematics (needed when the map has joints, no pose).
        robot: The robot's name, recorded in the demonstrations.

    Raises:
        BadInput: the dataset or the map does not give what is needed.
    """
    return list(iter_lerobot(path, features, interface=interface, forward=forward,
                             robot=robot))


def episode_rows(root: Path, episode: NDArray[np.int64], frame: NDArray[np.int64]
                 ) -> list[tuple[int, NDArray[np.intp]]]:
    """Each episode's index and rows (of all data files, in file order) in frame order.

    Episodes in index order, one-frame ones too (the reader skips those).

    Raises:
        BadInput: an episode that has a frame index twice.
    """
    order = np.lexsort((frame, episode))
    out = []
    for e in np.unique(episode):
        rows = order[episode[order] == e]
        f = frame[rows]
        if (np.diff(f) <= 0).any():
            j = int(np.flatnonzero(np.diff(f) <= 0)[0])
            raise BadInput(f"{root}: episode {int(e)} has frame {int(f[j])} twice; expected "
                           "each frame index once")
        out.append((int(e), rows))
    return out


class DatasetWarning(UserWarning):
    """A part of a dataset that was skipped (an episode of one frame)."""


def _check_values(root: Path, values: dict[str, F64], entries: dict[str, Elements],
                  episode: NDArray[np.int64], frame: NDArray[np.int64],
                  interface: Interface | None) -> None:
    """Gripper in [0, 1], modes whole numbers of the interface, orientations not zero."""
    def bad(k: str, rows: NDArray[np.intp], expected: str) -> None:
        if len(rows):
            i = int(rows[0])
            raise BadInput(f"{root}: feature {entries[k].feature!r} ({k}) of episode "
                           f"{int(episode[i])}, frame {int(frame[i])}: "
                           f"{values[k][i].tolist()}; expected {expected}")
    if "gripper" in values:
        g = values["gripper"][:, 0]
        bad("gripper", np.flatnonzero((g < -1e-9) | (g > 1 + 1e-9)), "a gripper in [0, 1]")
    if "mask" in values:
        k = values["mask"]
        if k.shape[1] != 7:
            raise BadInput(f"{root}: feature {entries['mask'].feature!r} (mask) has "
                           f"{k.shape[1]} elements; expected 7 (x, y, z, roll, pitch, yaw, "
                           "gripper)")
        bad("mask", np.flatnonzero(((k != 0) & (k != 1)).any(axis=1)), "booleans (0 or 1)")
    if "mode" in values and interface is not None:
        m = values["mode"][:, 0]
        lo = 0 if "mask" in values else 1  # 0: a lifted sample, its mask says what it moves
        bad("mode", np.flatnonzero((m != np.round(m)) | (m < lo) | (m > interface.n_modes)),
            f"a mode of interface '{interface.name}' in {lo} … {interface.n_modes}"
            + ("" if lo == 0 else " (0, a lifted sample, only with a 'mask' in the map)"))
    if "orientation" in values:
        o = values["orientation"]
        if entries["orientation"].rotation == "quaternion":
            bad("orientation", np.flatnonzero(np.linalg.norm(o, axis=1) < 1e-6),
                "a quaternion of non-zero length")


__all__ = ["DatasetEpisode", "DatasetWarning", "data_files", "dataset_info", "element_columns",
           "episode_rows", "feature_width", "is_lerobot_dataset", "iter_lerobot",
           "lerobot_episodes", "numeric_column", "read_lerobot"]

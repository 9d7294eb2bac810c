"""A LeRobot v3 dataset's episodes written back lifted: the input's features, the poses lifted.

``ifrecon reconstruct DATASET -o OUT --features MAP`` reads a dataset's episodes through a
feature map (:mod:`ifrecon.io.lerobot_dataset`), lifts them, and writes them here as a
dataset with the input's own features — the same names, dtypes, shapes and element names,
the data files' Arrow types and ``huggingface`` metadata — and two more:
``observation.commanded`` (float32 × 7, 1.0 or 0.0: the lift's mask, x, y, z, roll, pitch,
yaw, gripper; not bool, which lerobot's normaliser refuses:
:data:`~ifrecon.io.lerobot.COMMANDED_DTYPE`)
(in the map's ``mask`` feature when it has one: a lifted dataset lifted again) and, when the
lift knows them (``--robot``), the joint angles [rad] that execute it, in the map's
``joints`` feature or else in ``observation.joints`` (float32 × nv). Read back through the
same map with ``mask = { feature = "observation.commanded" }`` added, the output gives the
lifted demonstrations (their modes 0 where lifted, their masks).

Which raw frame a lifted frame comes from (each episode on its own):

* The lift gives every lifted sample its raw sample
  (:attr:`~ifrecon.lift.reconstruction.Reconstruction.source_rows`): itself where the lift
  kept it; in a merged segment the sample of the longer part at the same step of Algorithm 4's
  time warp, the one whose time the lifted sample carries.
* The output's frames are on the input's ``fps`` grid, t = frame_index / fps [s] from the
  episode's start, as lerobot wants them. An episode already on it (within lerobot's 1e-4 s)
  keeps its samples one a frame; one off it — the lift drops cycling samples and motionless
  stretches, so its times jump — is resampled: a frame comes from the lifted sample at or
  before its time (the mode and mask held from it, as the LeRobot export holds the mask), its
  pose interpolated to the frame's time (positions, gripper and joints linearly, orientations
  by SLERP).
* Every other feature of a frame (``action``, images, ``task_index``, …, and the elements of a
  mapped feature that the map does not name) is the value of that raw frame, carried as
  stored. So is a mapped element whose lifted value is the raw frame's own (a frame the lift
  left as it was keeps its stored bits: no float32 → float64 → float32 round trip, no
  re-encoded rotation).

The mapped features carry the lifted values in the map's encoding and the feature's dtype:
positions [m], orientations as the map states them (a quaternion in the hemisphere of the
raw frame's, a rotation vector [rad] or roll, pitch, yaw [rad] the equivalent nearest the raw
frame's, so they stay free of 2π jumps where the input is), the gripper, and the mode (0 at a
lifted sample, ifrecon's mark for a merged mode: the mask is in ``observation.commanded``).
``frame_index``, ``timestamp``, ``index`` and ``episode_index`` are the output's own
(episodes renumbered 0, 1, … in input order; one-frame episodes, which the reader skips, are
left out). ``meta/tasks.parquet`` is the input's, and the episodes' ``stats/…`` columns are
recomputed for every numeric feature, and ``meta/stats.json`` aggregated from them as
lerobot aggregates them (:func:`aggregate_stats`: exact but for the quantiles, the
count-weighted mean of the episodes'); an image feature's are the input's
(``meta/stats.json``, its source episode's ``stats/…``: its frames are among the input's),
where it has them.

The episodes are written as they are lifted: each (in its worker) as a part of the output's
stage (:func:`write_lifted_part`), merged in output order into the data file at the end
(:func:`finish_lifted_dataset`), so that no process holds more than one episode's frames;
the stage is a folder built beside the output, or at an fsspec URL
(:func:`~ifrecon.io.remote.output_directory`), moved into place when complete.

A dataset whose features include videos (``dtype: video``, frames stored outside the data
files) is refused: its frames cannot be carried without re-encoding them.
"""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ifrecon.core import quaternion as quat
from ifrecon.core.demonstration import Demonstration
from ifrecon.exceptions import BadInput, MissingDependency
from ifrecon.io.feature_map import FeatureMap
from ifrecon.io.lerobot import (
    CODEBASE_VERSION,
    COMMANDED_DTYPE,
    COMMANDED_MEANING,
    COMMANDED_NAMES,
    TIMESTAMP_TOLERANCE_S,
    feature_stats,
    huggingface_metadata,
)
from ifrecon.io.lerobot_dataset import (
    DatasetEpisode,
    data_files,
    dataset_info,
    element_columns,
    numeric_column,
)
from ifrecon.io.remote import (
    claim_target,
    join,
    open_input,
    open_output,
    output_directory,
    remove_output,
)
from ifrecon.version import GENERATOR

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]


class LiftedEpisode(NamedTuple):
    """One episode of the input, lifted.

    Attributes:
        raw: The episode as :func:`~ifrecon.io.lerobot_dataset.read_lerobot` read it.
        lifted: Its lifted demonstration (joints [rad] when the lift knows them).
        source_rows: The raw sample (index into ``raw``) of every lifted sample (N_lifted,).
        feasible: With a robot, whether the arm executes the lifted episode; else None.
    """

    raw: Demonstration
    lifted: Demonstration
    source_rows: I64
    feasible: bool | None = None


class Frames(NamedTuple):
    """An episode's output frames on the fps grid, and where each comes from.

    Attributes:
        held: The lifted sample each frame comes from: at or before its time (M,).
        source: The raw sample each frame comes from, ``source_rows[held]`` (M,).
        position: Lifted positions [m] at the frames (M, 3).
        orientation: Lifted orientations, quaternions (x, y, z, w) (M, 4).
        gripper: Lifted gripper commands (M,).
        mode: Lifted modes, held (M,).
        mask: Lifted mask, held (M, 7).
        joints: Lifted joint angles [rad] (M, nv), or None.
    """

    held: I64
    source: I64
    position: F64
    orientation: F64
    gripper: F64
    mode: I64
    mask: NDArray[np.bool_]
    joints: F64 | None


def on_grid(episode: LiftedEpisode, fps: float) -> Frames:
    """The episode's frames at t = k / fps [s] from its first sample (module docstring)."""
    d = episode.lifted
    t = np.asarray(d.time, dtype=float) - float(d.time[0])
    n = int(np.floor(t[-1] * fps + 1e-6)) + 1
    grid = np.arange(n) / fps
    joints = None if d.joints is None else np.asarray(d.joints, dtype=float)
    if len(t) == n and np.abs(t - grid).max() <= TIMESTAMP_TOLERANCE_S:
        held = np.arange(n, dtype=np.int64)
        return Frames(held, np.asarray(episode.source_rows)[held], np.asarray(d.position),
                      np.asarray(d.orientation), np.asarray(d.gripper),
                      np.asarray(d.mode, dtype=np.int64), np.asarray(d.mask, dtype=bool),
                      joints)
    held = np.clip(np.searchsorted(t, grid + 1e-9, side="right") - 1, 0, len(t) - 1)
    after = np.minimum(held + 1, len(t) - 1)
    span = t[after] - t[held]
    f = np.clip(np.where(span > 0, (grid - t[held]) / np.where(span > 0, span, 1.0), 0.0),
                0.0, 1.0)

    def linear(v: F64) -> F64:
        w = f.reshape(-1, *(1,) * (v.ndim - 1))
        out: F64 = np.where(w == 0.0, v[held], v[held] * (1.0 - w) + v[after] * w)
        return out
    q0, q1 = d.orientation[held], d.orientation[after]
    orientation = np.where((f == 0.0)[:, None], q0, quat.slerp(q0, q1, f))
    return Frames(held.astype(np.int64), np.asarray(episode.source_rows)[held],
                  linear(np.asarray(d.position)), orientation,
                  linear(np.asarray(d.gripper, dtype=float)),
                  np.asarray(d.mode, dtype=np.int64)[held],
                  np.asarray(d.mask, dtype=bool)[held],
                  None if joints is None else linear(joints))


def roll_pitch_yaw(q: F64, near: F64) -> F64:
    """Roll, pitch, yaw [rad] about the fixed x, y, z axes (R = Rz(yaw) Ry(pitch) Rx(roll)).

    Each angle is the one of its 2π-equivalents nearest ``near`` [rad] (the reader's
    convention, :mod:`ifrecon.io.feature_map`).
    """
    x, y, z, w = (q[:, k] for k in range(4))
    angles = np.stack([np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)),
                       np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0)),
                       np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))], axis=1)
    out: F64 = angles + 2 * math.pi * np.round((near - angles) / (2 * math.pi))
    return out


def _encode_orientation(q: F64, stored: F64, rotation: str) -> F64:
    """Quaternions ``q`` in the map's encoding, nearest the raw frames' ``stored`` values."""
    if rotation == "quaternion":
        sign = np.where(np.sum(q * stored, axis=1) < 0, -1.0, 1.0)
        out: F64 = q * sign[:, None]
        return out
    if rotation == "rotvec":
        return quat.log_near(q, stored)
    return roll_pitch_yaw(q, stored)


def _rebuild(pa: Any, typ: Any, values: NDArray[Any]) -> Any:
    """An Arrow array of type ``typ`` holding ``values`` (rows, width)."""
    rows, width = values.shape
    if pa.types.is_fixed_size_list(typ):
        return pa.FixedSizeListArray.from_arrays(
            pa.array(values.reshape(-1), type=typ.value_type), typ.list_size)
    if pa.types.is_list(typ) or pa.types.is_large_list(typ):
        kind = pa.LargeListArray if pa.types.is_large_list(typ) else pa.ListArray
        offsets = pa.array(np.arange(rows + 1) * width,
                           pa.int64() if pa.types.is_large_list(typ) else pa.int32())
        return kind.from_arrays(offsets, pa.array(values.reshape(-1), type=typ.value_type))
    return pa.array(values[:, 0], type=typ)


def _stored(values: NDArray[Any], dtype: Any) -> NDArray[Any]:
    """Lifted values as a feature of ``dtype`` stores them (whole numbers rounded)."""
    if np.issubdtype(dtype, np.integer):
        return np.round(values).astype(dtype)
    return np.asarray(values).astype(dtype)


def _listed(pa: Any, typ: Any) -> bool:
    return bool(pa.types.is_fixed_size_list(typ) or pa.types.is_list(typ)
                or pa.types.is_large_list(typ))


def _numeric(pa: Any, typ: Any) -> bool:
    if _listed(pa, typ):
        typ = typ.value_type
    return bool(pa.types.is_integer(typ) or pa.types.is_floating(typ)
                or pa.types.is_boolean(typ))


def check_liftable(source: str | Path, features: FeatureMap, joints: bool,
                   info: dict[str, Any] | None = None) -> None:
    """Refuse, before any lifting, a dataset whose lifted episodes could not be written.

    Args:
        source: The dataset folder.
        features: The feature map it is read through.
        joints: Whether the lift will know joint angles [rad] (a robot-aware lift).
        info: Its ``meta/info.json``, if already read.

    Raises:
        BadInput: a video feature (frames outside the data files); the map's ``joints``
            without a lift that knows joints; a feature named as one the output adds
            (``observation.commanded``; with joints and no ``joints`` in the map,
            ``observation.joints``).
    """
    root = Path(source)
    info = info if info is not None else dataset_info(root)
    f_info = root / "meta" / "info.json"
    videos = [n for n, f in info["features"].items()
              if isinstance(f, dict) and f.get("dtype") == "video"]
    if videos:
        raise BadInput(f"{f_info}: feature {videos[0]!r} is a video (its frames are stored "
                       "outside the data files); expected features in the data files only: "
                       "a lifted dataset cannot carry video frames without re-encoding them")
    if features.joints is not None and not joints:
        raise BadInput(f"{f_info}: feature {features.joints.feature!r} holds the joints "
                       "(the feature map's 'joints'); the lift knows no joint angles for "
                       "the lifted poses: give --robot")
    added = (["observation.commanded"] if features.mask is None else []) + (
        ["observation.joints"] if joints and features.joints is None else [])
    for name in added:
        if name in info["features"]:
            hint = " (map it as '" + ("joints" if name == "observation.joints" else "mask") \
                + "' in the feature map)"
            raise BadInput(f"{f_info}: has a feature {name!r}; expected none of that name: "
                           f"the lifted dataset writes the lift's own there{hint}")
    pa, pq = _pyarrow()
    columns = _first_schema(pa, pq, root).names
    for name in _added_names(features):
        if name in columns and name not in info["features"]:
            raise BadInput(f"{data_files(root)[0]}: has a column {name!r} that meta/info.json "
                           "does not list; expected none of that name: the lifted dataset "
                           "writes the lift's own there")


def write_lifted_lerobot(source: str | Path, features: FeatureMap,
                         episodes: Sequence[LiftedEpisode], out: str | Path, *,
                         lift: str = "paper", overwrite: bool = False,
                         inputs: Iterable[str | Path] = ()) -> str | Path:
    """Write the lifted episodes of dataset ``source`` as a LeRobot v3 dataset (module doc).

    The episodes are written one at a time (:func:`write_lifted_part`) and merged
    (:func:`finish_lifted_dataset`), as ``reconstruct``'s workers do.

    Args:
        source: The input dataset folder the episodes were read from.
        features: The feature map they were read through.
        episodes: Every episode the reader gave, lifted, in its order.
        out: The folder to write: a path or an fsspec URL (:mod:`ifrecon.io.remote`).
        lift: ``"paper"`` or ``"kinematic"`` (recorded in ``meta/info.json``).
        overwrite: Replace ``out`` if it is a folder ifrecon wrote.
        inputs: Further inputs ``out`` must not be, hold or lie in (``source`` always).

    Returns:
        ``out`` (a :class:`~pathlib.Path` for a path, the URL as given).

    Raises:
        BadInput: the dataset has video features, a feature the output adds under its own
            name, or frames that are not the episodes given; the map's joints without
            lifted joints to put in them.
        OutputRefused: ``out`` is an input, lies in one, or is not ifrecon's to replace.
    """
    from ifrecon.io.lerobot_dataset import lerobot_episodes

    root = Path(source)
    out = claim_target(out, inputs=[root, *inputs], read_folders=[root], folder=True,
                       overwrite=overwrite, flag="--force")
    joints = bool(episodes) and all(ep.lifted.joints is not None for ep in episodes)
    check_liftable(root, features, joints)
    listed = lerobot_episodes(root, features, interface=episodes[0].raw.interface
                              if episodes else None)
    if len(listed) != len(episodes) or any(
            len(d) != len(ep.raw) for d, ep in zip(listed, episodes)):
        raise BadInput(f"{root}: holds {len(listed)} episodes of "
                       f"{[len(d) for d in listed]} frames; expected the "
                       f"{len(episodes)} episodes read from it")
    with output_directory(out, "lifted lerobot dataset", overwrite=overwrite) as stage:
        parts = [write_lifted_part(d, ep, k, part_path(stage, k), joints)
                 for k, (d, ep) in enumerate(zip(listed, episodes))]
        finish_lifted_dataset(root, features, parts, stage, lift)
    return out


PARTS = ".parts"
"""The folder of a lifted dataset's stage that holds its episodes' parts until they merge."""


def part_path(stage: str, k: int) -> str:
    """Where output episode ``k``'s part is written in the stage (a path or a URL)."""
    return join(join(stage, PARTS), f"episode_{k:06d}.parquet")


class LiftedPart(NamedTuple):
    """What is kept of one lifted episode written as a part (a worker gives it back).

    Attributes:
        target: Its Parquet file in the stage (path or URL): the output's frames of it,
            ``index`` counted from 0 in it.
        length: Its frames.
        stats: Each numeric column's statistics of its frames (``index``'s from 0).
        tasks: Its task strings, in the order its frames have them.
        feasible: With a robot, whether the arm executes the lifted episode; else None.
        source: The input episode's name (``DATASET#episode3``).
        episode: The input episode's ``episode_index``.
        added: The features the output adds (``observation.commanded``, the joints).
    """

    target: str
    length: int
    stats: dict[str, dict[str, list[Any]]]
    tasks: list[str]
    feasible: bool | None
    source: str
    episode: int
    added: dict[str, dict[str, Any]]


def _pyarrow() -> tuple[Any, Any]:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError as err:
        raise MissingDependency("LeRobot export", "learn") from err
    return pa, pq


def _episode_table(pa: Any, pq: Any, episode: DatasetEpisode) -> Any:
    """Every column of an input episode's rows, in frame order (from its row groups alone)."""
    parts = []
    schema = None
    for name, local in episode.rows:
        f = Path(name)
        try:
            pf = pq.ParquetFile(f)
            ends = np.cumsum([pf.metadata.row_group(i).num_rows
                              for i in range(pf.metadata.num_row_groups)])
            first = int(np.searchsorted(ends, int(local.min()), side="right"))
            last = int(np.searchsorted(ends, int(local.max()), side="right"))
            t = pf.read_row_groups(list(range(first, last + 1)))
        except (pa.ArrowException, OSError, ValueError) as err:
            raise BadInput(f"{f}: not a readable Parquet file ({err})") from None
        offset = int(ends[first - 1]) if first else 0
        t = t.take(pa.array(local - offset)).replace_schema_metadata(None)
        if schema is not None and t.schema != schema:
            raise BadInput(f"{f}: columns {t.schema.names} of types differing from "
                           f"{episode.rows[0][0]}'s; expected one schema in every data file")
        schema = t.schema
        parts.append(t)
    table = pa.concat_tables(parts)
    frame = numeric_column(pa, Path(episode.rows[0][0]), "frame_index",
                           table.column("frame_index").combine_chunks())[:, 0]
    return table.take(pa.array(np.argsort(frame, kind="stable")))


def write_lifted_part(episode: DatasetEpisode, lifted: LiftedEpisode, k: int, target: str,
                      joints: bool) -> LiftedPart:
    """Write output episode ``k`` of a lifted dataset as a part at ``target``.

    Reads the input episode's rows (all their features: images too), puts the lifted
    values in (module docstring) and writes them with the output's own ``frame_index``,
    ``timestamp``, ``episode_index`` (``k``) and ``index`` (from 0: set when the parts are
    merged). Runs in a worker; the memory it needs is the episode's.

    Args:
        episode: The input episode (:func:`~ifrecon.io.lerobot_dataset.lerobot_episodes`).
        lifted: It, lifted.
        k: Its index in the output.
        target: Its part file (:func:`part_path`).
        joints: Whether the output carries joint angles [rad] (a robot-aware lift): then
            ``lifted`` must have them.
    """
    pa, pq = _pyarrow()
    root, features = Path(episode.root), episode.features
    info = dataset_info(root)
    table = _episode_table(pa, pq, episode)
    if table.num_rows != len(lifted.raw):
        raise BadInput(f"{episode.source}: {table.num_rows} frames; expected the "
                       f"{len(lifted.raw)} of the episode lifted")
    if joints and lifted.lifted.joints is None:
        raise BadInput(f"{episode.source}: the lift gave no joint angles; expected them of "
                       "every episode of a robot-aware lift")
    fps = float(info["fps"])
    grid = on_grid(lifted, fps)
    outt = table.take(pa.array(grid.source))
    columns: dict[str, Any] = {name: outt.column(name).combine_chunks()
                               for name in outt.column_names}
    _lift_features(pa, root, info, features, [lifted], [grid], columns, joints)
    m = len(grid.held)
    frame_index = np.arange(m, dtype=np.int64)
    own = {"frame_index": frame_index, "timestamp": frame_index / fps,
           "episode_index": np.full(m, k, dtype=np.int64), "index": frame_index}
    for name, v in own.items():
        if name not in columns:  # "index" is lerobot's; a dataset without it gets none
            continue
        columns[name] = _rebuild(pa, columns[name].type,
                                 v.astype(_item(pa, columns[name].type)).reshape(-1, 1))
    mask_feature, joints_feature = _added_names(features)
    added: dict[str, dict[str, Any]] = {}
    if features.mask is None:  # else the map's mask feature has the lifted mask
        added[mask_feature] = {"dtype": COMMANDED_DTYPE, "shape": [7],
                               "names": list(COMMANDED_NAMES)}
        mask = grid.mask.astype(COMMANDED_DTYPE)
        columns[mask_feature] = _rebuild(pa, pa.list_(pa.from_numpy_dtype(mask.dtype), 7),
                                         mask)
    if joints and features.joints is None and grid.joints is not None:
        nv = grid.joints.shape[1]
        added[joints_feature] = {"dtype": "float32", "shape": [nv],
                                 "names": [f"joint{j + 1}" for j in range(nv)]}
        columns[joints_feature] = _rebuild(pa, pa.list_(pa.float32(), nv),
                                           grid.joints.astype(np.float32))
    numbers = {name: numeric_column(pa, root, name, col) for name, col in columns.items()
               if _numeric(pa, col.type)}
    tasks = _tasks(pa, pq, root)
    used = numbers["task_index"][:, 0].tolist() if "task_index" in numbers else []
    with open_output(target) as handle:
        pq.write_table(pa.table(columns), handle)
    return LiftedPart(target, m, {name: feature_stats(v) for name, v in numbers.items()},
                      [tasks.get(int(t), str(int(t))) for t in dict.fromkeys(used)],
                      lifted.feasible, episode.source, episode.episode, added)


def _item(pa: Any, typ: Any) -> Any:
    """The NumPy dtype of a column type's values (of its lists' items)."""
    return (typ.value_type if _listed(pa, typ) else typ).to_pandas_dtype()


def _added_names(features: FeatureMap) -> tuple[str, str]:
    """The features the lifted mask and joints go in: the map's, else the output's own."""
    return (features.mask.feature if features.mask is not None else "observation.commanded",
            features.joints.feature if features.joints is not None else "observation.joints")


def finish_lifted_dataset(source: str | Path, features: FeatureMap,
                          parts: Sequence[LiftedPart], stage: str, lift: str) -> None:
    """Merge the parts into the stage's data file and write ``meta/`` (module docstring).

    The parts are read one at a time, in output order, each written as the row groups of
    ``data/chunk-000/file-000.parquet`` (``index`` counted on from the episodes before it)
    and removed; the memory this needs is one episode's. The dataset's statistics are
    aggregated from the episodes' as lerobot aggregates them (``aggregate_stats``: counts
    summed, min and max of the episodes', mean weighted by count, the variance pooled, each
    quantile the count-weighted mean of the episodes'), so that no feature's values need be
    held whole. ``stage`` is :func:`~ifrecon.io.remote.output_directory`'s (a path or a
    URL), moved into place when its block ends.

    Raises:
        BadInput: no episode; parts whose columns differ (data files of differing schemas).
    """
    pa, pq = _pyarrow()
    root = Path(source)
    if not parts:
        raise BadInput(f"{root}: no episode was lifted; nothing to write")
    info = dataset_info(root)
    metadata = _first_schema(pa, pq, root).metadata
    feats = copy.deepcopy(info["features"]) | parts[0].added
    hf = _huggingface(metadata, feats, parts[0].added)
    meta = {k: v for k, v in (metadata or {}).items() if k != b"huggingface"} | \
        {b"huggingface": hf}
    writer = None
    first = 0
    starts = []
    try:
        with open_output(join(stage, "data/chunk-000/file-000.parquet")) as handle:
            for part in parts:
                with open_input(part.target) as f:
                    t = pq.read_table(f)
                if "index" in t.column_names:
                    col = t.column("index").combine_chunks()
                    shifted = numeric_column(pa, root, "index", col) + first
                    t = t.set_column(t.column_names.index("index"), "index",
                                     _rebuild(pa, col.type, shifted.astype(
                                         _item(pa, col.type))))
                t = t.replace_schema_metadata(meta)
                if writer is None:
                    writer = pq.ParquetWriter(handle, t.schema)
                elif t.schema != writer.schema:
                    raise BadInput(f"{part.source}: columns {t.schema.names} of types "
                                   "differing from the first episode's; expected one schema "
                                   "in every data file")
                writer.write_table(t)
                del t
                remove_output(part.target)
                starts.append(first)
                first += part.length
            if writer is not None:
                writer.close()
                writer = None
    finally:
        if writer is not None:
            writer.close()
    remove_output(join(stage, PARTS))
    with open(root / "meta" / "tasks.parquet", "rb") as f, \
            open_output(join(stage, "meta/tasks.parquet")) as handle:
        handle.write(f.read())
    _write_meta(pa, pq, stage, info, feats, parts, np.asarray(starts, dtype=np.int64), root,
                lift, features)


def _first_schema(pa: Any, pq: Any, root: Path) -> Any:
    """The first data file's schema (its columns, its ``huggingface`` metadata)."""
    f = data_files(root)[0]
    try:
        return pq.read_schema(f)
    except (pa.ArrowException, OSError, ValueError) as err:
        raise BadInput(f"{f}: not a readable Parquet file ({err})") from None


def _shifted(stats: dict[str, list[Any]], offset: int) -> dict[str, list[Any]]:
    """``index``'s statistics of a part, its values counted on from ``offset``."""
    return {k: v if k in ("std", "count") else [x + offset for x in v]
            for k, v in stats.items()}


def aggregate_stats(per: Sequence[dict[str, list[Any]]]) -> dict[str, list[Any]]:
    """A feature's statistics over episodes from theirs, as lerobot's ``aggregate_stats``.

    Counts summed; min and max the episodes' least and greatest; the mean weighted by the
    counts; the variance pooled (each episode's variance plus its mean's squared distance
    from the whole's, weighted by count); each quantile (``q01`` …) the count-weighted mean of
    the episodes' (lerobot's approximation: exact quantiles need every value at once).
    """
    counts = np.array([p["count"][0] for p in per], dtype=np.float64)
    total = counts.sum()
    w = counts[:, None] / total
    mean = (np.array([p["mean"] for p in per], dtype=np.float64) * w).sum(axis=0)
    var = ((np.array([p["std"] for p in per], dtype=np.float64) ** 2
            + (np.array([p["mean"] for p in per], dtype=np.float64) - mean) ** 2) * w
           ).sum(axis=0)
    out: dict[str, list[Any]] = {}
    for key in per[0]:
        if key == "count":
            out[key] = [int(total)]
        elif key == "min":
            out[key] = [min(v) for v in zip(*(p["min"] for p in per))]
        elif key == "max":
            out[key] = [max(v) for v in zip(*(p["max"] for p in per))]
        elif key == "mean":
            out[key] = mean.tolist()
        elif key == "std":
            out[key] = np.sqrt(var).tolist()
        else:
            out[key] = (np.array([p[key] for p in per], dtype=np.float64) * w).sum(
                axis=0).tolist()
    return out


def _lift_features(pa: Any, root: Path, info: dict[str, Any], features: FeatureMap,
                   episodes: Sequence[LiftedEpisode], grids: list[Frames],
                   columns: dict[str, Any], with_joints: bool) -> None:
    """Put the lifted values into the mapped features' columns (module docstring)."""
    entries = {k: getattr(features, k) for k in ("position", "orientation", "gripper", "mode",
                                                 "joints", "mask")
               if getattr(features, k) is not None}
    if not with_joints:
        entries.pop("joints", None)
    values: dict[str, NDArray[Any]] = {}
    for name in dict.fromkeys(e.feature for e in entries.values()):
        if name not in columns:
            raise BadInput(f"{root / 'data'}: no column {name!r}; meta/info.json and the "
                           "feature map name it")
        values[name] = np.array(numeric_column(pa, root / "data", name, columns[name]))
    src = [g.source for g in grids]

    def raw(field: str) -> F64:
        parts = [np.asarray(getattr(ep.raw, field))[s] for ep, s in zip(episodes, src)]
        return np.concatenate(parts).reshape(sum(len(s) for s in src), -1).astype(float)

    def lifted(field: str) -> F64:
        return np.concatenate([np.asarray(getattr(g, field), dtype=float) for g in grids]
                              ).reshape(sum(len(s) for s in src), -1)
    for k, e in entries.items():
        cols = element_columns(info, root, e, k)
        v = values[e.feature]
        new = lifted(k)
        same = (new == raw(k)).all(axis=1)  # the raw frame's own value: kept as stored
        if k == "orientation":  # the map gives every orientation its rotation
            new = _encode_orientation(new, v[:, cols].astype(float), str(e.rotation))
        change = np.flatnonzero(~same)
        v[np.ix_(change, np.asarray(cols, dtype=np.int64))] = _stored(new[change], v.dtype)
    for name, v in values.items():
        columns[name] = _rebuild(pa, columns[name].type, v)


def _huggingface(metadata: dict[bytes, bytes] | None, feats: dict[str, Any],
                 new: dict[str, dict[str, Any]]) -> bytes:
    """The input's ``huggingface`` metadata with the new features (made anew if it had none)."""
    made = json.loads(huggingface_metadata(new))["info"]["features"]
    try:
        hf = json.loads((metadata or {})[b"huggingface"])
        hf["info"]["features"] |= made
        hf.pop("fingerprint", None)  # the datasets cache's key of the input's content
        return json.dumps(hf).encode()
    except (KeyError, TypeError, ValueError, AttributeError):
        numeric = {k: f for k, f in feats.items() if isinstance(f, dict) and f.get("dtype")
                   in ("float32", "float64", "int64", "int32", "bool", "int8", "int16")}
        return huggingface_metadata({k: f | {"names": f.get("names")} for k, f in
                                     numeric.items()})


def _tasks(pa: Any, pq: Any, root: Path) -> dict[int, str]:
    """The input's task strings by task index (``meta/tasks.parquet``)."""
    f = root / "meta" / "tasks.parquet"
    try:
        t = pq.read_table(f)
    except (pa.ArrowException, OSError, ValueError) as err:
        raise BadInput(f"{f}: not a readable Parquet file ({err}); expected the dataset's "
                       "tasks") from None
    strings = [c for c in t.column_names if pa.types.is_string(t.schema.field(c).type)
               or pa.types.is_large_string(t.schema.field(c).type)]
    if "task_index" not in t.column_names or not strings:
        raise BadInput(f"{f}: columns {', '.join(t.column_names)}; expected 'task_index' and "
                       "the task strings")
    d = t.to_pydict()
    return {int(i): str(s) for i, s in zip(d["task_index"], d[strings[0]])}


ENCODINGS = {
    "quaternion": "unit quaternion (x, y, z, w), in the hemisphere of the raw frame's",
    "rotvec": "rotation vector [rad] (axis × angle), the 2π-equivalent nearest the raw frame's",
    "rpy": "roll, pitch, yaw [rad] about the fixed x, y, z axes (R = Rz(yaw) Ry(pitch) "
           "Rx(roll)), each the 2π-equivalent nearest the raw frame's"}
"""How the lifted orientations are written, by the feature map's ``rotation``."""


def _rotation_convention(features: FeatureMap) -> dict[str, Any] | None:
    """Where the lifted orientations are and how they are written (None without a pose)."""
    e = features.orientation
    if e is None:
        return None
    return {"feature": e.feature, "elements": list(e.names or e.index or []) or "all",
            "encoding": e.rotation, "meaning": ENCODINGS.get(str(e.rotation), "")}


def _input_stats(root: Path) -> dict[str, Any]:
    """The input's ``meta/stats.json`` (empty when it has none or it is not a JSON object)."""
    try:
        stats = json.loads((root / "meta" / "stats.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return stats if isinstance(stats, dict) else {}


def _input_episode_stats(pa: Any, pq: Any, root: Path, names: list[str]
                         ) -> dict[str, tuple[Any, dict[int, Any]]]:
    """The input's per-episode ``stats/<name>/…`` columns of ``names``: type, value by episode.

    From ``meta/episodes/chunk-*/file-*.parquet``; empty where there are none.
    """
    out: dict[str, tuple[Any, dict[int, Any]]] = {}
    if not names:
        return out
    prefixes = tuple(f"stats/{k}/" for k in names)
    for f in sorted((root / "meta" / "episodes").glob("chunk-*/file-*.parquet")):
        try:
            t = pq.read_table(f)
        except (pa.ArrowException, OSError, ValueError) as err:
            raise BadInput(f"{f}: not a readable Parquet file ({err})") from None
        if "episode_index" not in t.column_names:
            continue
        index = [int(e) for e in t.column("episode_index").to_pylist()]
        for c in t.column_names:
            if c.startswith(prefixes):
                values = out.setdefault(c, (t.schema.field(c).type, {}))[1]
                values.update(zip(index, t.column(c).to_pylist()))
    return out


def _write_meta(pa: Any, pq: Any, stage: str, info: dict[str, Any], feats: dict[str, Any],
                parts: Sequence[LiftedPart], starts: I64, root: Path, lift: str,
                features: FeatureMap) -> None:
    """``meta/``: info.json, stats.json and the episodes table (as :mod:`ifrecon.io.lerobot`)."""
    lengths = np.array([p.length for p in parts], dtype=np.int64)
    n_ep, n = len(lengths), int(lengths.sum())
    zeros = np.zeros(n_ep, dtype=np.int64)
    table: dict[str, Any] = {
        "episode_index": pa.array(np.arange(n_ep, dtype=np.int64)),
        "tasks": pa.array([p.tasks for p in parts], pa.list_(pa.string())),
        "length": pa.array(lengths),
        "data/chunk_index": pa.array(zeros), "data/file_index": pa.array(zeros),
        "dataset_from_index": pa.array(starts),
        "dataset_to_index": pa.array(starts + lengths),
    }
    numbers = parts[0].stats
    stat_names = [k for k in feats if k in numbers] + [k for k in numbers if k not in feats]
    per = [{k: _shifted(p.stats[k], int(a)) if k == "index" else p.stats[k]
            for k in stat_names} for p, a in zip(parts, starts.tolist())]
    for k in stat_names:
        for stat in per[0][k]:
            whole = all(isinstance(x, int) for x in per[0][k][stat])
            typ = pa.int64() if stat == "count" or (stat in ("min", "max") and whole) \
                else pa.float64()
            table[f"stats/{k}/{stat}"] = pa.array([p[k][stat] for p in per], pa.list_(typ))
    carried = [k for k in feats if k not in numbers]  # images: the input's stats, if any
    given = _input_episode_stats(pa, pq, root, carried)
    for column, (typ, by_episode) in given.items():
        if all(p.episode in by_episode for p in parts):
            table[column] = pa.array([by_episode[p.episode] for p in parts], typ)
    table |= {"meta/episodes/chunk_index": pa.array(zeros),
              "meta/episodes/file_index": pa.array(zeros),
              "feasible": pa.array([p.feasible for p in parts], pa.bool_()),
              "source": pa.array([p.source for p in parts]),
              "source_episode_index": pa.array([p.episode for p in parts], pa.int64())}
    with open_output(join(stage, "meta/episodes/chunk-000/file-000.parquet")) as handle:
        pq.write_table(pa.table(table), handle)
    stats = {k: aggregate_stats([p[k] for p in per]) for k in stat_names} if n else {}
    stats |= {k: v for k, v in _input_stats(root).items() if k in carried}
    _write_json(join(stage, "meta/stats.json"), stats)
    written = copy.deepcopy(info)
    written.pop("ifrecon", None)
    written |= {
        "codebase_version": CODEBASE_VERSION,
        "total_episodes": n_ep, "total_frames": n,
        "splits": {"train": f"0:{n_ep}"},
        "data_path": "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet",
        "video_path": None,
        "features": feats,
        "ifrecon": {
            "generator": GENERATOR, "lift": lift, "source": str(root),
            "lifted": "the feature map's features carry the lifted poses (the rotation in "
                      "the map's encoding; mode 0 at a lifted sample); every other feature "
                      "of a frame is the value of the raw frame it comes from",
            "frames": "on the fps grid from each episode's start; a frame comes from the "
                      "lifted sample at or before its time (pose interpolated to it), and "
                      "that from its raw sample: itself where kept, in a merged segment the "
                      "longer part's sample at the same step of the time warp",
            "rotation": _rotation_convention(features),
            "observation.commanded": COMMANDED_MEANING}}
    _write_json(join(stage, "meta/info.json"), written)


def _write_json(target: str, value: Any) -> None:
    with open_output(target) as handle:
        handle.write(json.dumps(value, indent=4).encode("utf-8"))


__all__ = ["PARTS", "Frames", "LiftedEpisode", "LiftedPart", "aggregate_stats",
           "check_liftable", "finish_lifted_dataset", "on_grid", "part_path", "roll_pitch_yaw",
           "write_lifted_lerobot", "write_lifted_part"]

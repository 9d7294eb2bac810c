"""LeRobot v3 export of a training dataset (:class:`~ifrecon.core.dataset.Dataset`).

The layout and schemas are those lerobot 0.4.4 itself writes (``tests/io/data/
lerobot-v3-reference``, made with ``LeRobotDataset.create`` … ``finalize()``):

* ``data/chunk-000/file-000.parquet``: a row per frame — ``observation.state`` (float32 ×
  8), ``observation.joints`` (float32 × nv, when every episode has joints: the kinematics-aware
  lift's), ``observation.environment_state`` (float32 × 7 an object, when every episode is
  of one simulated task: each of its objects' position [m] and quaternion (x, y, z, w), base
  frame; :mod:`ifrecon.sim.objects`), ``observation.commanded`` (bool × 7: which of the seven
  control dimensions x, y, z, roll, pitch, yaw, gripper the person's interface commanded at
  the sample, the lift's mask),
  ``action`` (float32 × 7), ``timestamp``, ``frame_index``, ``episode_index``, ``index``,
  ``task_index``; with the ``huggingface`` schema metadata lerobot's loader reads the
  features from;
* ``meta/info.json``: codebase version, integer ``fps``, totals, ``chunks_size``,
  ``data_files_size_in_mb``, ``video_files_size_in_mb``, the path templates, the features
  (dtype, shape, names), and an ``ifrecon`` object stating what the state and action mean
  (the rotation convention among them);
* ``meta/tasks.parquet``: ``task_index`` with the task strings as the (pandas) index;
* ``meta/stats.json``: per feature min, max, mean, std, count and the 1, 10, 50, 90, 99 %
  quantiles (NumPy's, exact: lerobot's own are approximate);
* ``meta/episodes/chunk-000/file-000.parquet``: per episode its index, tasks, length, data
  chunk and file, first and last frame, per-feature ``stats/…`` and where its metadata lies.

Every episode is on the fixed-rate grid ``fps`` (a whole number of hertz, as lerobot wants
it): an episode off it — the paper's lift drops samples where it removes cycles and
motionless stretches — is resampled onto it (states, actions and joints linearly, the mask
held), so that each timestamp is frame_index / fps, which lerobot checks to 1e-4 s. Written in
a temporary folder and swapped into place; an existing output is replaced only with
``overwrite=True`` and only when ifrecon wrote it, never onto an input.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ifrecon.core.dataset import ACTION_NAMES, ROTATION, STATE_NAMES, Dataset, Episode
from ifrecon.core.environment_state import OBJECT_POSE
from ifrecon.exceptions import BadInput, MissingDependency
from ifrecon.io.remote import claim_target, local_folder
from ifrecon.version import GENERATOR

F64 = NDArray[np.float64]

CODEBASE_VERSION = "v3.0"


def episode_sources(ds: Dataset) -> list[str]:
    """The files the dataset's episodes were read from (an export may not land on them)."""
    return [str(e.source) for e in ds.episodes if e.source and Path(str(e.source)).exists()]


def to_lerobot(ds: Dataset, out: str | Path, robot_type: str = "", *, overwrite: bool = False,
               inputs: Iterable[str | Path] = ()) -> Path:
    """Write a LeRobot v3-layout dataset folder (see the module docstring).

    Args:
        ds: The dataset.
        out: The folder to write: a path, or an fsspec URL (:mod:`ifrecon.io.remote`;
            returned as given).
        robot_type: LeRobot's ``robot_type``.
        overwrite: Replace ``out`` if it is a folder ifrecon wrote.
        inputs: Further inputs ``out`` must not be, hold or lie in (the episodes' source
            files always count).
    """
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError as err:
        raise MissingDependency("LeRobot export", "learn") from err
    out = claim_target(out, inputs=[*episode_sources(ds), *inputs], folder=True,
                       overwrite=overwrite, flag="overwrite=True")
    with local_folder(out, "lerobot dataset", overwrite=overwrite) as tmp:
        _write_lerobot(ds, tmp, robot_type, pa, pq)
    return out  # type: ignore[return-value]


QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)
"""The quantiles lerobot's stats carry (``q01`` … ``q99``)."""
TIMESTAMP_TOLERANCE_S = 1e-4
"""lerobot's default tolerance between a timestamp and frame_index / fps [s]."""
COMMANDED_NAMES = ("x", "y", "z", "roll", "pitch", "yaw", "gripper")
COMMANDED_MEANING = ("1.0 where the person's interface commanded the dimension at the sample "
                     "(the lift's mask); 0.0 where the lift inferred it")
COMMANDED_DTYPE = "float32"
"""The dtype of ``observation.commanded``: 1.0 where commanded, 0.0 where inferred.

Not ``bool``: lerobot takes every ``observation.*`` feature as a state that its normaliser
(``NormalizerProcessorStep``, used by every policy's pre-processor) shifts by its mean, and
torch refuses to subtract bool tensors — a bool mask made ACT's forward pass fail (lerobot
0.4.4, ``tools/check_exports_with_lerobot.py``).
"""


def task_label(episode: Episode) -> str:
    """The episode's task string: its label, else the task its demonstration records.

    A simulated demonstration records its task (``# task:`` in a CSV); an export given no
    ``--task`` labels it with that rather than with "" (lerobot's ``ds[i]["task"]``, the
    prompt of a language-conditioned policy).
    """
    return episode.task or (episode.demo.task or "")


def environment_objects(ds: Dataset) -> tuple[str, ...]:
    """The objects of every episode's environment state, when all have the same (else ())."""
    found = {None if e.environment is None else e.environment.objects for e in ds.episodes}
    if len(found) != 1 or None in found:
        return ()
    objects = found.pop()
    return objects if objects else ()


def _fps(ds: Dataset) -> int:
    """The dataset's frame rate as lerobot wants it: a whole number [Hz].

    Raises:
        BadInput: a rate below 1 Hz.
    """
    fps = round(ds.fps)
    if fps < 1:
        raise BadInput(f"LeRobot export: the dataset's rate is {ds.fps:g} Hz; lerobot needs at "
                       "least one frame a second")
    return fps


class _Frames(NamedTuple):
    """An episode's columns on the fps grid (see :func:`_on_grid`)."""

    states: F64
    actions: F64
    mask: NDArray[np.bool_]
    joints: F64 | None
    environment: F64 | None


def _on_grid(time: F64, states: F64, actions: F64, mask: NDArray[np.bool_],
             joints: F64 | None, fps: int, environment: F64 | None = None) -> _Frames:
    """An episode's frames at t = k / fps [s] from its first sample.

    Episodes already there (within lerobot's 1e-4 s) are kept as they are. Others — the
    paper's lift drops samples where it removes cycles and motionless stretches, and a rate
    may be off a whole number — are resampled: states, actions, joints and the environment
    state linearly (the rotation vectors are continuous along an episode; the objects'
    quaternions, one hemisphere from sample to sample, are normalised again), the mask held
    from the sample at or before each frame.
    """
    t = time - time[0]
    n = int(np.floor(t[-1] * fps + 1e-6)) + 1
    grid = np.arange(n) / fps
    if len(t) == n and np.abs(t - grid).max() <= TIMESTAMP_TOLERANCE_S:
        return _Frames(states, actions, mask, joints, environment)

    def linear(v: F64) -> F64:
        return np.column_stack([np.interp(grid, t, v[:, j]) for j in range(v.shape[1])])
    held = np.clip(np.searchsorted(t, grid + 1e-9, side="right") - 1, 0, len(t) - 1)
    env = None
    if environment is not None:
        poses = linear(environment).reshape(n, -1, len(OBJECT_POSE))
        poses[:, :, 3:] /= np.linalg.norm(poses[:, :, 3:], axis=2, keepdims=True)
        env = poses.reshape(n, -1)
    return _Frames(linear(states), linear(actions), mask[held],
                   None if joints is None else linear(joints), env)


def feature_stats(values: NDArray[Any]) -> dict[str, list[Any]]:
    """Lerobot's per-feature statistics of ``values`` (N, d) or (N,), element by element."""
    v = np.asarray(values)
    v = v.reshape(len(v), -1)
    x = v.astype(np.float64)
    out: dict[str, list[Any]] = {
        "min": x.min(axis=0).tolist(), "max": x.max(axis=0).tolist(),
        "mean": x.mean(axis=0).tolist(), "std": x.std(axis=0).tolist(),
        "count": [len(v)]}
    if v.dtype.kind in "iu":
        out["min"], out["max"] = v.min(axis=0).tolist(), v.max(axis=0).tolist()
    for q in QUANTILES:
        out[f"q{round(q * 100):02d}"] = np.quantile(x, q, axis=0).tolist()
    return out


def huggingface_metadata(features: dict[str, dict[str, Any]]) -> bytes:
    """The data files' ``huggingface`` schema metadata (the features lerobot's loader reads)."""
    hf: dict[str, Any] = {}
    for name, f in features.items():
        value = {"dtype": f["dtype"], "_type": "Value"}
        hf[name] = value if f["shape"] == [1] and f["names"] is None else {
            "feature": value, "length": f["shape"][0], "_type": "List"}
    return json.dumps({"info": {"features": hf}}).encode()


def _write_lerobot(ds: Dataset, tmp: Path, robot_type: str, pa: Any, pq: Any) -> None:
    fps = _fps(ds)
    labels = [task_label(e) for e in ds.episodes]
    tasks = sorted(set(labels))
    with_joints = bool(ds.episodes) and all(e.demo.joints is not None for e in ds.episodes)
    objects = environment_objects(ds)
    per: list[_Frames] = []
    for k, e in enumerate(ds.episodes):
        states, actions = ds.episode(k)
        m = len(states)
        joints_k = np.asarray(e.demo.joints, dtype=float)[:m] if with_joints else None
        env_k = e.environment.values[:m] if objects and e.environment is not None else None
        per.append(_on_grid(e.demo.time[:m], states, actions,
                            np.asarray(e.demo.mask[:m], dtype=bool), joints_k, fps, env_k))
    lengths = np.array([len(p.states) for p in per], dtype=np.int64)
    n = int(lengths.sum())
    episode_index = np.repeat(np.arange(len(per), dtype=np.int64), lengths)
    frame_index = np.concatenate([np.arange(m, dtype=np.int64) for m in lengths]) if n else \
        np.zeros(0, dtype=np.int64)
    task_index = np.repeat(np.array([tasks.index(t) for t in labels],
                                    dtype=np.int64), lengths)
    nv = per[0].joints.shape[1] if with_joints and per[0].joints is not None else 0
    timestamps = (frame_index / fps).astype(np.float32)
    columns: dict[str, NDArray[Any]] = {
        "observation.state": np.concatenate([p.states for p in per]).astype(np.float32)}
    if with_joints:
        columns["observation.joints"] = np.concatenate(
            [p.joints for p in per if p.joints is not None]).astype(np.float32)
    if objects:
        columns["observation.environment_state"] = np.concatenate(
            [p.environment for p in per if p.environment is not None]).astype(np.float32)
    columns |= {"observation.commanded": np.concatenate([p.mask for p in per]).astype(
                    COMMANDED_DTYPE),
                "action": np.concatenate([p.actions for p in per]).astype(np.float32),
                "timestamp": timestamps, "frame_index": frame_index,
                "episode_index": episode_index,
                "index": np.arange(n, dtype=np.int64), "task_index": task_index}
    names = {"observation.state": list(STATE_NAMES), "action": list(ACTION_NAMES),
             "observation.commanded": list(COMMANDED_NAMES),
             "observation.joints": [f"joint{j + 1}" for j in range(nv)],
             "observation.environment_state": [f"{o}.{c}" for o in objects
                                               for c in OBJECT_POSE]}
    features: dict[str, dict[str, Any]] = {}
    arrays = {}
    for name, v in columns.items():
        dtype = {"f": "float32", "i": "int64", "b": "bool"}[v.dtype.kind]
        if v.ndim == 2:
            features[name] = {"dtype": dtype, "shape": [v.shape[1]], "names": names[name]}
            arrays[name] = pa.FixedSizeListArray.from_arrays(
                pa.array(v.reshape(-1)), v.shape[1])
        else:
            features[name] = {"dtype": dtype, "shape": [1], "names": None}
            arrays[name] = pa.array(v)
    table = pa.table(arrays).replace_schema_metadata(
        {b"huggingface": huggingface_metadata(features)})
    (tmp / "data" / "chunk-000").mkdir(parents=True)
    pq.write_table(table, tmp / "data" / "chunk-000" / "file-000.parquet")
    (tmp / "meta" / "episodes" / "chunk-000").mkdir(parents=True)
    starts = np.concatenate(([0], np.cumsum(lengths)[:-1])).astype(np.int64)
    zeros = np.zeros(len(ds.episodes), dtype=np.int64)
    episodes: dict[str, Any] = {
        "episode_index": pa.array(np.arange(len(ds.episodes), dtype=np.int64)),
        "tasks": pa.array([[t] for t in labels], pa.list_(pa.string())),
        "length": pa.array(lengths.astype(np.int64)),
        "data/chunk_index": pa.array(zeros), "data/file_index": pa.array(zeros),
        "dataset_from_index": pa.array(starts.astype(np.int64)),
        "dataset_to_index": pa.array((starts + lengths).astype(np.int64)),
    }
    per_episode = [{name: feature_stats(v[a:a + m]) for name, v in columns.items()}
                   for a, m in zip(starts.tolist(), lengths.tolist(), strict=True)]
    for name in columns:
        for stat in per_episode[0][name] if per_episode else ():
            typ = pa.int64() if stat == "count" or (
                stat in ("min", "max") and columns[name].dtype.kind in "iu") else pa.float64()
            episodes[f"stats/{name}/{stat}"] = pa.array(
                [p[name][stat] for p in per_episode], pa.list_(typ))
    episodes |= {"meta/episodes/chunk_index": pa.array(zeros),
                 "meta/episodes/file_index": pa.array(zeros),
                 "feasible": pa.array([e.feasible for e in ds.episodes], pa.bool_()),
                 "source": pa.array([str(e.source or "") for e in ds.episodes])}
    pq.write_table(pa.table(episodes), tmp / "meta" / "episodes" / "chunk-000" /
                   "file-000.parquet")
    # the tasks as the index, as pandas (lerobot's writer) stores it
    index_meta: dict[str, Any] = {"index_columns": ["__index_level_0__"], "column_indexes": [
        {"name": None, "field_name": None, "pandas_type": "unicode", "numpy_type": "str",
         "metadata": {"encoding": "UTF-8"}}], "columns": [
        {"name": "task_index", "field_name": "task_index", "pandas_type": "int64",
         "numpy_type": "int64", "metadata": None},
        {"name": None, "field_name": "__index_level_0__", "pandas_type": "object",
         "numpy_type": "str", "metadata": None}], "attributes": {},
        "creator": {"library": "pyarrow", "version": pa.__version__}}
    tasks_table = pa.table({"task_index": pa.array(np.arange(len(tasks), dtype=np.int64)),
                            "__index_level_0__": pa.array(tasks, pa.large_string())})
    pq.write_table(tasks_table.replace_schema_metadata(
        {b"pandas": json.dumps(index_meta).encode()}), tmp / "meta" / "tasks.parquet")
    stats = {name: feature_stats(v) for name, v in columns.items()} if n else {}
    (tmp / "meta" / "stats.json").write_text(json.dumps(stats, indent=4), encoding="utf-8")
    info = {
        "codebase_version": CODEBASE_VERSION,
        "robot_type": robot_type,
        "total_episodes": len(ds.episodes),
        "total_frames": n,
        "total_tasks": len(tasks),
        "chunks_size": 1000,
        "data_files_size_in_mb": 100,
        "video_files_size_in_mb": 200,
        "fps": fps,
        "splits": {"train": f"0:{len(ds.episodes)}"},
        "data_path": "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet",
        "video_path": None,
        "features": features,
        "ifrecon": {"generator": GENERATOR, "lift": ds.lift, "horizon": ds.horizon,
                    "rotation": ROTATION,
                    "state": "tool position [m] (base frame), rotation vector [rad] of the "
                    "rotation from the episode's first orientation (base frame, kept free of "
                    "2π jumps), gripper command in [0, 1] (1 closed), phase in [0, 1]",
                    "action": f"delta, base frame: the pose change [m; rotation vector, rad] "
                    f"to the sample {ds.horizon} ahead, and the absolute gripper command there",
                    "observation.commanded": COMMANDED_MEANING,
                    "observation.joints": "joint angles [rad] that execute the sample on the "
                    "robot (the kinematics-aware lift's)" if with_joints else None,
                    "observation.environment_state": {
                        "objects": list(objects), "task": ds.episodes[0].environment.task
                        if objects and ds.episodes[0].environment is not None else "",
                        "layout": "for each object in order: position [m] (x, y, z) then "
                        "orientation as a unit quaternion (x, y, z, w), in the robot's base "
                        "frame; from the simulator's scene: an object stands where the task "
                        "puts it, one picked up moves with the gripper while it holds it and "
                        "stays where it is let go"} if objects else None},
    }
    (tmp / "meta" / "info.json").write_text(json.dumps(info, indent=4), encoding="utf-8")


__all__ = ["CODEBASE_VERSION", "COMMANDED_DTYPE", "COMMANDED_MEANING", "COMMANDED_NAMES",
           "environment_objects", "episode_sources", "feature_stats", "huggingface_metadata",
           "task_label", "to_lerobot"]

"""LeRobot v3-layout export of a training dataset (:class:`~ifrecon.core.dataset.Dataset`).

``data/chunk-000/file-000.parquet`` (one row per frame: ``observation.state``, ``action``,
``timestamp``, ``frame_index``, ``episode_index``, ``index``, ``task_index``),
``meta/info.json`` (codebase version, fps, features with dtype, shape and names, totals,
splits, path templates), ``meta/episodes/chunk-000/file-000.parquet`` (per episode: index,
length, tasks, first and last frame index) and ``meta/tasks.parquet``. Written in a
temporary folder and swapped into place; an existing output is replaced only with
``overwrite=True`` and only when ifrecon wrote it, never onto an input.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from ifrecon.core.dataset import ACTION_NAMES, STATE_NAMES, Dataset
from ifrecon.exceptions import MissingDependency
from ifrecon.io.atomic import atomic_directory
from ifrecon.io.ownership import claim_output
from ifrecon.version import GENERATOR

CODEBASE_VERSION = "v3.0"


def episode_sources(ds: Dataset) -> list[str]:
    """The files the dataset's episodes were read from (an export may not land on them)."""
    return [str(e.source) for e in ds.episodes if e.source and Path(str(e.source)).exists()]


def to_lerobot(ds: Dataset, out: str | Path, robot_type: str = "", *, overwrite: bool = False,
               inputs: Iterable[str | Path] = ()) -> Path:
    """Write a LeRobot v3-layout dataset folder (see the module docstring).

    Args:
        ds: The dataset.
        out: The folder to write.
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
    out = claim_output(out, inputs=[*episode_sources(ds), *inputs], folder=True,
                       overwrite=overwrite, flag="overwrite=True")
    with atomic_directory(out, "lerobot dataset", overwrite=overwrite) as tmp:
        _write_lerobot(ds, tmp, robot_type, pa, pq)
    return out


def _write_lerobot(ds: Dataset, tmp: Path, robot_type: str, pa: Any, pq: Any) -> None:
    n = len(ds.states)
    frame_index = np.zeros(n, dtype=np.int64)
    timestamps = np.zeros(n)
    tasks = sorted({e.task for e in ds.episodes})
    task_index = np.zeros(n, dtype=np.int64)
    for k, e in enumerate(ds.episodes):
        rows = np.flatnonzero(ds.episode_index == k)
        frame_index[rows] = np.arange(len(rows))
        timestamps[rows] = e.demo.time - e.demo.time[0]
        task_index[rows] = tasks.index(e.task)
    table = pa.table({
        "observation.state": pa.array(ds.states.astype(np.float32).tolist(),
                                      pa.list_(pa.float32(), len(STATE_NAMES))),
        "action": pa.array(ds.actions.astype(np.float32).tolist(),
                           pa.list_(pa.float32(), len(ACTION_NAMES))),
        "timestamp": pa.array(timestamps.astype(np.float32)),
        "frame_index": pa.array(frame_index),
        "episode_index": pa.array(ds.episode_index),
        "index": pa.array(np.arange(n, dtype=np.int64)),
        "task_index": pa.array(task_index),
    })
    (tmp / "data" / "chunk-000").mkdir(parents=True)
    pq.write_table(table, tmp / "data" / "chunk-000" / "file-000.parquet")
    (tmp / "meta" / "episodes" / "chunk-000").mkdir(parents=True)
    lengths = np.bincount(ds.episode_index, minlength=len(ds.episodes))
    starts = np.concatenate(([0], np.cumsum(lengths)[:-1]))
    pq.write_table(pa.table({
        "episode_index": pa.array(np.arange(len(ds.episodes), dtype=np.int64)),
        "length": pa.array(lengths.astype(np.int64)),
        "tasks": pa.array([[e.task] for e in ds.episodes], pa.list_(pa.string())),
        "dataset_from_index": pa.array(starts.astype(np.int64)),
        "dataset_to_index": pa.array((starts + lengths).astype(np.int64)),
        "feasible": pa.array([e.feasible for e in ds.episodes], pa.bool_()),
        "source": pa.array([str(e.source or "") for e in ds.episodes]),
    }), tmp / "meta" / "episodes" / "chunk-000" / "file-000.parquet")
    pq.write_table(pa.table({"task_index": pa.array(np.arange(len(tasks), dtype=np.int64)),
                             "task": pa.array(tasks)}), tmp / "meta" / "tasks.parquet")

    def feature(dtype: str, names: tuple[str, ...] | None) -> dict[str, object]:
        return {"dtype": dtype, "shape": [len(names) if names else 1], "names": list(names)
                if names else None}

    info = {
        "codebase_version": CODEBASE_VERSION,
        "robot_type": robot_type,
        "fps": ds.fps,
        "total_episodes": len(ds.episodes),
        "total_frames": n,
        "total_tasks": len(tasks),
        "chunks_size": 1000,
        "data_path": "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet",
        "splits": {"train": f"0:{len(ds.episodes)}"},
        "features": {
            "observation.state": feature("float32", STATE_NAMES),
            "action": feature("float32", ACTION_NAMES),
            "timestamp": feature("float32", None),
            "frame_index": feature("int64", None),
            "episode_index": feature("int64", None),
            "index": feature("int64", None),
            "task_index": feature("int64", None),
        },
        "ifrecon": {"generator": GENERATOR, "lift": ds.lift, "horizon": ds.horizon,
                    "state": "tool position [m] (base frame), rotation vector [rad] from the "
                    "episode's first orientation, gripper command, phase",
                    "action": f"pose change [m, rad] to the sample {ds.horizon} ahead and "
                    "the gripper command there"},
    }
    (tmp / "meta" / "info.json").write_text(json.dumps(info, indent=2), encoding="utf-8")

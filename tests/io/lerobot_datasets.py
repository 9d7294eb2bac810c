"""LeRobot v3 datasets written in tests with pyarrow, in the layout lerobot 0.4.4 writes.

The schema follows ``tests/io/data/lerobot-v3-reference`` (its ``meta/tasks.parquet`` is
copied): ``observation.state`` float32 × 8 (x, y, z, rx, ry, rz, gripper, phase: the pose as
position [m] and rotation vector [rad]), ``observation.mode`` (int64, the control mode),
``action`` float32 × 7 (random), ``observation.frame_id`` (int64, the input row: which raw
frame an output frame carries), ``observation.image`` (``dtype: image``, PNG-like bytes a
frame), and lerobot's own ``timestamp``, ``frame_index``, ``episode_index``, ``index`` and
``task_index``.
"""

import json
import shutil
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ifrecon.core import quaternion as quat
from ifrecon.io.lerobot import huggingface_metadata

REFERENCE = Path(__file__).parent / "data" / "lerobot-v3-reference"
STATE = ["x", "y", "z", "rx", "ry", "rz", "gripper", "phase"]
MAP = ("position = { feature = 'observation.state', names = ['x', 'y', 'z'] }\n"
       "orientation = { feature = 'observation.state', names = ['rx', 'ry', 'rz'], "
       "rotation = 'rotvec' }\n"
       "gripper = { feature = 'observation.state', names = ['gripper'] }\n"
       "mode = { feature = 'observation.mode' }\n")


def write_dataset(root: Path, demos, fps: int = 100) -> Path:
    """A dataset of ``demos`` (one episode each, task 0 then 1 …) at ``root``."""
    rng = np.random.default_rng(7)
    lengths = [len(d) for d in demos]
    n = sum(lengths)
    state = np.concatenate([np.column_stack([
        d.position, quat.log_unwrapped(quat.continuous(d.orientation)), d.gripper,
        np.linspace(0.0, 1.0, len(d))]) for d in demos]).astype(np.float32)
    frame_index = np.concatenate([np.arange(m) for m in lengths]).astype(np.int64)
    episode = np.repeat(np.arange(len(demos)), lengths).astype(np.int64)
    columns = {
        "observation.state": state,
        "observation.mode": np.concatenate([d.mode for d in demos]).astype(np.int64),
        "action": rng.normal(size=(n, 7)).astype(np.float32),
        "observation.frame_id": np.arange(n, dtype=np.int64),
        "timestamp": (frame_index / fps).astype(np.float32),
        "frame_index": frame_index,
        "episode_index": episode,
        "index": np.arange(n, dtype=np.int64),
        "task_index": episode % 2,
    }
    features = {}
    arrays = {}
    for name, v in columns.items():
        dtype = {"f": "float32", "i": "int64"}[v.dtype.kind]
        if v.ndim == 2:
            names = STATE if name == "observation.state" else [f"a{j}" for j in range(7)]
            features[name] = {"dtype": dtype, "shape": [v.shape[1]], "names": names}
            arrays[name] = pa.FixedSizeListArray.from_arrays(pa.array(v.reshape(-1)),
                                                             v.shape[1])
        else:
            features[name] = {"dtype": dtype, "shape": [1], "names": None}
            arrays[name] = pa.array(v)
    hf = json.loads(huggingface_metadata(features))
    features["observation.image"] = {"dtype": "image", "shape": [2, 2, 3],
                                     "names": ["height", "width", "channel"]}
    hf["info"]["features"]["observation.image"] = {"_type": "Image"}
    arrays["observation.image"] = pa.array(
        [{"bytes": b"\x89PNG" + int(i).to_bytes(4, "little"), "path": None} for i in range(n)],
        pa.struct([("bytes", pa.binary()), ("path", pa.string())]))
    table = pa.table(arrays).replace_schema_metadata({b"huggingface": json.dumps(hf).encode()})
    (root / "data" / "chunk-000").mkdir(parents=True)
    pq.write_table(table, root / "data" / "chunk-000" / "file-000.parquet")
    (root / "meta").mkdir()
    shutil.copyfile(REFERENCE / "meta" / "tasks.parquet", root / "meta" / "tasks.parquet")
    # an image's stats as lerobot writes them (per channel, shape (3, 1, 1)); per episode too
    (root / "meta" / "stats.json").write_text(json.dumps({"observation.image": image_stats(-1)}))
    (root / "meta" / "episodes" / "chunk-000").mkdir(parents=True)
    per = [image_stats(k) for k in range(len(demos))]
    pq.write_table(pa.table({"episode_index": pa.array(np.arange(len(demos)), pa.int64())} | {
        f"stats/observation.image/{k}": pa.array([p[k] for p in per]) for k in per[0]}),
        root / "meta" / "episodes" / "chunk-000" / "file-000.parquet")
    info = json.loads((REFERENCE / "meta" / "info.json").read_text())
    info |= {"total_episodes": len(demos), "total_frames": n, "fps": fps,
             "splits": {"train": f"0:{len(demos)}"}, "features": features}
    (root / "meta" / "info.json").write_text(json.dumps(info, indent=4))
    return root


def image_stats(k: int) -> dict[str, list]:
    """Made-up image statistics, distinct for each episode ``k`` (-1: the dataset's)."""
    channel = [[[0.1 * (k + 2) + c / 100]] for c in range(3)]
    return {"min": channel, "max": channel, "mean": channel, "std": channel, "count": [k + 10]}


def read_frames(root: Path) -> dict[str, np.ndarray]:
    """Every column of a dataset's one data file, as arrays (the image as its bytes)."""
    table = pq.read_table(root / "data" / "chunk-000" / "file-000.parquet").to_pydict()
    out = {}
    for k, v in table.items():
        out[k] = np.array([x["bytes"] for x in v], dtype=object) if k == "observation.image" \
            else np.array(v)
    return out

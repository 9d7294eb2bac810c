"""robomimic HDF5 export of a training dataset (:class:`~ifrecon.core.dataset.Dataset`).

``data/demo_<i>/obs/{eef_pos, eef_rotvec, gripper, phase}``, ``data/demo_<i>/actions``,
attribute ``num_samples`` per demo, ``total`` and ``env_args`` (JSON) on ``data``, and a
``mask/all`` list of demo names. Written atomically; an existing file is replaced only with
``overwrite=True`` and only when ifrecon wrote it, never onto an input.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from ifrecon.core.dataset import Dataset
from ifrecon.exceptions import MissingDependency
from ifrecon.io.atomic import atomic_write
from ifrecon.io.lerobot import episode_sources
from ifrecon.io.ownership import claim_output
from ifrecon.version import GENERATOR


def to_robomimic(ds: Dataset, out: str | Path, env_name: str = "ifrecon", *,
                 overwrite: bool = False, inputs: Iterable[str | Path] = ()) -> Path:
    """Write a robomimic-style HDF5 file (see the module docstring).

    Args:
        ds: The dataset.
        out: The file to write.
        env_name: robomimic's ``env_name``.
        overwrite: Replace ``out`` if it is a file ifrecon wrote.
        inputs: Further inputs ``out`` must not be (the episodes' sources always count).
    """
    try:
        import h5py
    except ImportError as err:
        raise MissingDependency("robomimic export", "learn") from err
    out = claim_output(out, inputs=[*episode_sources(ds), *inputs], overwrite=overwrite,
                       flag="overwrite=True", kind=".hdf5")
    with atomic_write(out, "wb") as handle, h5py.File(handle, "w") as f:
        f.attrs["generator"] = GENERATOR
        data = f.create_group("data")
        names = []
        for k in range(len(ds.episodes)):
            s, a = ds.episode(k)
            g = data.create_group(f"demo_{k}")
            obs = g.create_group("obs")
            obs["eef_pos"] = s[:, 0:3]
            obs["eef_rotvec"] = s[:, 3:6]
            obs["gripper"] = s[:, 6:7]
            obs["phase"] = s[:, 7:8]
            g["actions"] = a
            g.attrs["num_samples"] = len(a)
            g.attrs["source"] = str(ds.episodes[k].source or "")
            feas = ds.episodes[k].feasible
            g.attrs["feasible"] = -1 if feas is None else int(feas)
            names.append(f"demo_{k}")
        data.attrs["total"] = len(ds.states)
        data.attrs["env_args"] = json.dumps({"env_name": env_name, "type": 0,
                                             "env_kwargs": {"lift": ds.lift, "fps": ds.fps,
                                                            "horizon": ds.horizon}})
        f.create_group("mask")["all"] = np.array(names, dtype="S")
    return out

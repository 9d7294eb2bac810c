"""robomimic HDF5 export of a training dataset (:class:`~ifrecon.core.dataset.Dataset`).

The layout of robomimic's datasets (its "Dataset structure" documentation, robomimic 0.3):

* ``data/demo_<i>/obs/{eef_pos, eef_rotvec, gripper, phase, commanded}`` and, after the
  kinematics-aware lift, ``joints`` [rad]; ``next_obs/`` the same one sample later (the last
  sample repeated); ``actions`` (N, 7); ``rewards`` (N,) — 1 at the final step, 0 before:
  every exported demonstration is taken as a success (the simulator's protocol keeps
  successful attempts; recordings are demonstrations of a task); ``dones`` (N,) — 1 at the
  final step; ``states`` (N, 8) — the low-dimensional state (pose, gripper, phase), and for
  a simulated task the simulator's state after it: each object's pose in the base frame,
  (N, 8 + 7 × objects), the same as ``obs/environment_state`` (x, y, z [m], qx, qy, qz, qw a
  unit quaternion, per object in the order of the demo's ``objects`` attribute; what the
  LeRobot export writes as ``observation.environment_state``). Attributes ``num_samples``,
  ``task`` (the episode's label, else the task its demonstration records),
  ``source`` and ``feasible`` (1, 0, or -1 when not checked).
* ``data`` attributes ``total`` and ``env_args`` (JSON): ``env_name`` (default ``"ifrecon"``),
  ``type`` 2 (robomimic's ``EnvType.GYM_TYPE``: a gym-style environment; robomimic cannot
  create it — rollouts run in ifrecon, :mod:`ifrecon.learn.rollout`), and ``env_kwargs``
  with the lift, rate, horizon and the conventions; ``tasks`` (JSON): the task labels.
* ``mask/all``, ``mask/train`` and ``mask/valid`` — filter keys: every tenth demonstration
  (the 10th, 20th, …; the last when there are fewer than ten, with at least two) is
  ``valid``, the others ``train``.

Written atomically; an existing file is replaced only with ``overwrite=True`` and only when
ifrecon wrote it, never onto an input.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from ifrecon.core.dataset import ROTATION, Dataset
from ifrecon.exceptions import MissingDependency
from ifrecon.io.lerobot import episode_sources, task_label
from ifrecon.io.remote import claim_target, local_file
from ifrecon.version import GENERATOR


def to_robomimic(ds: Dataset, out: str | Path, env_name: str = "ifrecon", *,
                 overwrite: bool = False, inputs: Iterable[str | Path] = ()) -> Path:
    """Write a robomimic-style HDF5 file (see the module docstring).

    Args:
        ds: The dataset.
        out: The file to write: a path, or an fsspec URL (:mod:`ifrecon.io.remote`; returned
            as given).
        env_name: robomimic's ``env_name``.
        overwrite: Replace ``out`` if it is a file ifrecon wrote.
        inputs: Further inputs ``out`` must not be (the episodes' sources always count).
    """
    try:
        import h5py
    except ImportError as err:
        raise MissingDependency("robomimic export", "learn") from err
    out = claim_target(out, inputs=[*episode_sources(ds), *inputs], overwrite=overwrite,
                       flag="overwrite=True", kind=".hdf5")
    with local_file(out, overwrite=overwrite, kind=".hdf5") as handle, \
            h5py.File(handle, "w") as f:
        f.attrs["generator"] = GENERATOR
        data = f.create_group("data")
        names = []
        for k, e in enumerate(ds.episodes):
            s, a = ds.episode(k)
            n = len(a)
            g = data.create_group(f"demo_{k}")
            obs = {"eef_pos": s[:, 0:3], "eef_rotvec": s[:, 3:6], "gripper": s[:, 6:7],
                   "phase": s[:, 7:8], "commanded": np.asarray(e.demo.mask[:n], dtype=bool)}
            if e.demo.joints is not None:
                obs["joints"] = np.asarray(e.demo.joints[:n], dtype=float)
            states = s
            if e.environment is not None:  # the simulator's state: its objects' poses
                env = np.asarray(e.environment.values[:n], dtype=float)
                obs["environment_state"] = env
                states = np.concatenate([s, env], axis=1)
            after = np.minimum(np.arange(n) + 1, n - 1)
            for group, rows in (("obs", slice(None)), ("next_obs", after)):
                h = g.create_group(group)
                for key, value in obs.items():
                    h[key] = value[rows]
            g["actions"] = a
            last = np.zeros(n)
            last[-1] = 1.0
            g["rewards"] = last
            g["dones"] = last.astype(np.int64)
            g["states"] = states
            if e.environment is not None:
                g.attrs["objects"] = json.dumps(list(e.environment.objects))
            g.attrs["num_samples"] = n
            g.attrs["task"] = task_label(e)
            g.attrs["source"] = str(e.source or "")
            g.attrs["feasible"] = -1 if e.feasible is None else int(e.feasible)
            names.append(f"demo_{k}")
        data.attrs["total"] = len(ds.states)
        data.attrs["env_args"] = json.dumps({
            "env_name": env_name, "type": GYM_TYPE,
            "env_kwargs": {"lift": ds.lift, "fps": ds.fps, "horizon": ds.horizon,
                           "rotation": ROTATION,
                           "state": "eef_pos [m], eef_rotvec [rad] from the episode's first "
                           "orientation (base frame), gripper [0, 1], phase [0, 1]; then, "
                           "for a simulated task, each object's pose (x, y, z [m], qx, qy, "
                           "qz, qw) in the base frame, in the demo's 'objects' order",
                           "actions": "delta (base frame): position [m] and rotation "
                           f"vector [rad] to the sample {ds.horizon} ahead, absolute "
                           "gripper command"}})
        data.attrs["tasks"] = json.dumps(sorted({task_label(e) for e in ds.episodes}))
        mask = f.create_group("mask")
        valid = _valid(len(names))
        mask["all"] = np.array(names, dtype="S")
        mask["train"] = np.array([m for k, m in enumerate(names) if k not in valid], dtype="S")
        mask["valid"] = np.array([names[k] for k in sorted(valid)], dtype="S")
    return out  # type: ignore[return-value]


GYM_TYPE = 2
"""robomimic's ``EnvType.GYM_TYPE`` (robomimic/envs/env_base.py)."""


def _valid(n: int) -> set[int]:
    """The demonstrations held out for validation (module docstring)."""
    if n < 2:
        return set()
    every = set(range(9, n, 10))
    return every or {n - 1}


__all__ = ["GYM_TYPE", "to_robomimic"]

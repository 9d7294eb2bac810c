"""Check ifrecon's exports with the real lerobot and robomimic packages.

lerobot pins ``torch<2.11`` and so cannot share the project's environment: run this with the
python of a separate virtual environment (the README's "Checked with the real lerobot and
robomimic" says how to make it), on folders and files that the project's own ``ifrecon``
wrote::

    /tmp/lerobot-venv/bin/python tools/check_exports_with_lerobot.py \
        --lerobot out/lerobot --lerobot out/lifted-dataset --robomimic out/demos.hdf5

``--lerobot DIR``: a dataset of ``ifrecon export --format lerobot`` or of ``ifrecon
reconstruct DATASET -o DIR --features MAP``. Checked through lerobot's own API: it loads
(``LeRobotDataset(repo_id, root=DIR)``, nothing fetched: ``HF_HUB_OFFLINE=1``), its length
and episode count are info.json's, ``ds[i]["task"]`` is the episode's task string, every
feature has info.json's shape and dtype, lerobot's normaliser reads ``meta/stats.json`` and
normalises a batch as the file says, a ``torch.utils.data.DataLoader`` batches it,
``delete_episodes`` and ``split_dataset`` (what ``lerobot-edit-dataset`` runs) give datasets
that load, and a stock ACT policy (small dimensions, on the CPU) is built from the dataset's
metadata, as ``lerobot-train`` builds it, and runs a forward pass on a batch.

``--robomimic FILE``: an ``ifrecon export --format robomimic`` file. Checked with robomimic:
``env_args`` names a robomimic ``EnvType``, its ``get_dataset_info`` script reads the file,
``SequenceDataset`` without caching and with low-dimensional caching gives sequences with
``actions``, ``rewards``, ``dones`` and ``next_obs`` for every filter key (``train``,
``valid``), and each demonstration has what ``playback_dataset`` reads (``states`` and
``actions`` of one length, the first state a reset point).

One line a check, ``ok`` or ``FAILED`` with the library's message; the exit status is 1 when
any check failed, 2 for bad arguments. Not part of ``make test``: the project's test suite
never imports this file (it cannot import lerobot).
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import json
import math
import os
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

TORCH_DTYPES = {"float32": "float32", "float64": "float64", "int64": "int64", "int32": "int32",
                "bool": "bool"}
"""info.json dtypes and the torch dtype (its name) lerobot gives a frame's value."""
STATS = ("min", "max", "mean", "std", "count")
"""What lerobot's normaliser and its ``aggregate_stats`` read of a feature's stats."""


class Report:
    """The checks' outcomes, one printed line each."""

    def __init__(self) -> None:
        self.failed = 0
        self.passed = 0
        self.skipped = 0

    def check(self, subject: str, name: str, fn: Callable[[], str | None]) -> bool:
        """Run ``fn`` and print ``ok`` (with what it returned) or ``FAILED`` and its message.

        What the libraries print to stdout while ``fn`` runs goes to stderr, so stdout holds
        the report's lines alone.
        """
        try:
            with contextlib.redirect_stdout(sys.stderr):
                note = fn()
        except Skipped as why:
            self.skipped += 1
            print(f"skip   {subject}: {name}: {why}", flush=True)
            return False
        except Exception as err:  # the library's refusal is the result being reported
            self.failed += 1
            message = " ".join(f"{type(err).__name__}: {err}".split())
            print(f"FAILED {subject}: {name}: {message[:600]}", flush=True)
            return False
        self.passed += 1
        print(f"ok     {subject}: {name}" + (f" ({note})" if note else ""), flush=True)
        return True


class Skipped(Exception):
    """A check that does not apply to this input (the message says why)."""


class CheckFailed(Exception):
    """A property the library's output does not have (the message says which)."""


def _expect(ok: bool, message: str) -> None:
    if not ok:
        raise CheckFailed(message)


# --------------------------------------------------------------------------------- lerobot


def check_lerobot(root: Path, report: Report, scratch: Path) -> None:
    """All the LeRobot checks of the dataset folder ``root`` (module docstring)."""
    import torch
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    subject = f"lerobot {root}"
    info = json.loads((root / "meta" / "info.json").read_text(encoding="utf-8"))
    repo_id = f"ifrecon/{root.name}"
    loaded: dict[str, Any] = {}

    def load() -> str:
        loaded["ds"] = LeRobotDataset(repo_id, root=root)
        return f"lerobot {_version('lerobot')}"
    if not report.check(subject, "LeRobotDataset(repo_id, root=...) loads", load):
        return
    ds = loaded["ds"]

    def length() -> str:
        _expect(len(ds) == info["total_frames"],
                f"len(ds) is {len(ds)}, info.json's total_frames {info['total_frames']}")
        _expect(ds.num_episodes == info["total_episodes"],
                f"ds.num_episodes is {ds.num_episodes}, info.json's total_episodes "
                f"{info['total_episodes']}")
        _expect(ds.fps == info["fps"] and isinstance(ds.fps, int),
                f"ds.fps is {ds.fps!r}, info.json's fps {info['fps']!r}")
        return f"{len(ds)} frames, {ds.num_episodes} episodes, {ds.fps} fps"
    report.check(subject, "len and episodes as info.json says", length)

    def task() -> str:
        seen = []
        for k in sorted({0, ds.num_episodes - 1}):
            start = int(ds.meta.episodes["dataset_from_index"][k])
            stop = int(ds.meta.episodes["dataset_to_index"][k])
            expected = list(ds.meta.episodes["tasks"][k])
            for i in (start, stop - 1):
                got = ds[i]["task"]
                _expect(isinstance(got, str), f"ds[{i}]['task'] is {got!r}, not a string")
                _expect(got in expected, f"ds[{i}]['task'] is {got!r}; episode {k}'s tasks "
                        f"are {expected!r}")
                seen.append(got)
        return "tasks " + ", ".join(repr(t) for t in dict.fromkeys(seen))
    report.check(subject, "ds[i]['task'] is the episode's task string", task)

    def features() -> str:
        checked = []
        for i in (0, len(ds) - 1):
            item = ds[i]
            for name, f in info["features"].items():
                _expect(name in item, f"ds[{i}] has no {name!r}; it has {sorted(item)}")
                value = item[name]
                if f["dtype"] in ("image", "video"):
                    _expect(value.ndim == 3 and value.numel() == math.prod(f["shape"]),
                            f"{name}: shape {tuple(value.shape)}, info.json {f['shape']}")
                    continue
                _expect(isinstance(value, torch.Tensor), f"{name}: {type(value).__name__}")
                want = TORCH_DTYPES.get(f["dtype"], f["dtype"])
                _expect(str(value.dtype) == f"torch.{want}",
                        f"{name}: dtype {value.dtype}, info.json {f['dtype']}")
                shape = list(value.shape) or [1]
                _expect(shape == list(f["shape"]),
                        f"{name}: shape {list(value.shape)}, info.json {f['shape']}")
                checked.append(name)
        return f"{len(set(checked))} features"
    report.check(subject, "every feature's shape and dtype as info.json says", features)

    def batch() -> str:
        loader = torch.utils.data.DataLoader(ds, batch_size=4, shuffle=True, num_workers=0,
                                             generator=torch.Generator().manual_seed(0))
        b = next(iter(loader))
        for name, f in info["features"].items():
            if f["dtype"] in ("image", "video"):
                continue
            want = [4] if f["shape"] == [1] else [4, *f["shape"]]
            _expect(list(b[name].shape) == want,
                    f"{name}: batch shape {list(b[name].shape)}, expected {want}")
        _expect(len(b["task"]) == 4 and all(isinstance(t, str) for t in b["task"]),
                f"batch['task'] is {b['task']!r}")
        return "batch of 4"
    report.check(subject, "torch DataLoader batch", batch)

    report.check(subject, "meta/stats.json read by lerobot's normaliser",
                 lambda: _normaliser(ds, info, root))
    report.check(subject, "delete_episodes (lerobot-edit-dataset)",
                 lambda: _delete(ds, repo_id, scratch / f"{root.name}-deleted"))
    report.check(subject, "split_dataset (lerobot-edit-dataset)",
                 lambda: _split(ds, scratch / f"{root.name}-split"))
    for kind, label in (("act", "ACT"), ("diffusion", "Diffusion")):
        report.check(subject, f"{label} policy built from the metadata, forward pass (CPU)",
                     functools.partial(_policy, kind, repo_id, root, ds))


def _normaliser(ds: Any, info: dict[str, Any], root: Path) -> str:
    """Lerobot's normaliser, from ``ds.meta.stats``, normalises a batch as stats.json says."""
    import torch
    from lerobot.configs.types import FeatureType, NormalizationMode
    from lerobot.datasets.utils import dataset_to_policy_features
    from lerobot.processor.converters import batch_to_transition, transition_to_batch
    from lerobot.processor.normalize_processor import NormalizerProcessorStep

    _expect(ds.meta.stats is not None, "ds.meta.stats is None: lerobot found no stats.json")
    written = json.loads((root / "meta" / "stats.json").read_text(encoding="utf-8"))
    numeric = [k for k, f in info["features"].items() if f["dtype"] not in ("image", "video",
                                                                             "string")]
    for name in numeric:
        _expect(name in ds.meta.stats, f"no stats for {name!r}; stats has {sorted(ds.meta.stats)}")
        for stat in STATS:
            _expect(stat in ds.meta.stats[name], f"stats[{name!r}] has no {stat!r}")
        size = math.prod(info["features"][name]["shape"])
        for stat in ("min", "max", "mean", "std"):
            _expect(ds.meta.stats[name][stat].size == size,
                    f"stats[{name!r}][{stat!r}] has {ds.meta.stats[name][stat].size} values, "
                    f"the feature {size}")
    features = dataset_to_policy_features(info["features"])
    norm_map = {FeatureType.STATE: NormalizationMode.MEAN_STD,
                FeatureType.ENV: NormalizationMode.MEAN_STD,
                FeatureType.ACTION: NormalizationMode.MEAN_STD}
    step = NormalizerProcessorStep(features=features, norm_map=norm_map, stats=ds.meta.stats)
    loader = torch.utils.data.DataLoader(ds, batch_size=8, shuffle=False, num_workers=0)
    raw = next(iter(loader))
    out = transition_to_batch(step(batch_to_transition(dict(raw))))
    checked = []
    for name, pf in features.items():
        if pf.type not in norm_map or name not in out:
            continue
        if not raw[name].is_floating_point():  # lerobot keeps an integer tensor's dtype
            _expect(bool(torch.isfinite(out[name].double()).all()), f"{name}: not finite")
            continue
        x = raw[name].double()
        mean = torch.tensor(written[name]["mean"], dtype=torch.float64)
        std = torch.tensor(written[name]["std"], dtype=torch.float64)
        expected = (x - mean) / (std + 1e-8)
        got = out[name].double()
        _expect(bool(torch.isfinite(got).all()), f"{name}: normalised values not finite")
        _expect(bool(torch.allclose(got, expected, rtol=1e-4, atol=1e-3)),
                f"{name}: normalised as {got[0].tolist()}, stats.json gives "
                f"{expected[0].tolist()}")
        checked.append(name)
    _expect(bool(checked), "the normaliser touched no feature")
    return "mean/std of " + ", ".join(checked)


def _delete(ds: Any, repo_id: str, out: Path) -> str:
    from lerobot.datasets.dataset_tools import delete_episodes
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    _expect(ds.num_episodes >= 2, f"{ds.num_episodes} episode(s): need two to delete one")
    first = int(ds.meta.episodes["length"][0])
    task_after = list(ds.meta.episodes["tasks"][1])
    delete_episodes(ds, [0], output_dir=out, repo_id=f"{repo_id}_deleted")
    new = LeRobotDataset(f"{repo_id}_deleted", root=out)
    _expect(len(new) == len(ds) - first,
            f"{len(new)} frames after deleting episode 0, expected {len(ds) - first}")
    _expect(new.num_episodes == ds.num_episodes - 1, f"{new.num_episodes} episodes left")
    _expect(new[0]["task"] in task_after, f"new[0]['task'] is {new[0]['task']!r}")
    _expect(int(new[0]["episode_index"]) == 0, "episodes not renumbered")
    return f"{new.num_episodes} episodes, {len(new)} frames left"


def _split(ds: Any, out: Path) -> str:
    from lerobot.datasets.dataset_tools import split_dataset

    n = ds.num_episodes
    _expect(n >= 2, f"{n} episode(s): need two to split")
    parts = split_dataset(ds, {"train": list(range(n - 1)), "val": [n - 1]}, output_dir=out)
    total = sum(len(p) for p in parts.values())
    _expect(total == len(ds), f"the splits hold {total} frames, the dataset {len(ds)}")
    for name, p in parts.items():
        _expect(isinstance(p[len(p) - 1]["task"], str), f"split {name}: task not a string")
    return ", ".join(f"{k} {len(p)} frames" for k, p in parts.items())


def _policy(kind: str, repo_id: str, root: Path, ds: Any) -> str:
    """Build a stock policy from the metadata (as ``lerobot-train``), one forward pass (CPU).

    ``kind`` is ``act`` or ``diffusion``; dimensions are small, the loss must be finite. The
    frames come from a dataset loaded with the policy's ``delta_timestamps``, so lerobot's
    own timestamp checks and padding at episode ends run too.
    """
    import torch
    from lerobot.datasets.factory import resolve_delta_timestamps
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from lerobot.policies.factory import make_policy, make_pre_post_processors

    if not ds.meta.camera_keys and "observation.environment_state" not in ds.meta.features:
        raise Skipped("ACT and Diffusion need an image or observation.environment_state; "
                      "the dataset has neither")
    cfg: Any
    if kind == "act":
        from lerobot.policies.act.configuration_act import ACTConfig

        cfg = ACTConfig(device="cpu", chunk_size=10, n_action_steps=10, dim_model=32,
                        n_heads=2, dim_feedforward=64, n_encoder_layers=1, n_decoder_layers=1,
                        n_vae_encoder_layers=1, latent_dim=8, pretrained_backbone_weights=None,
                        push_to_hub=False)
    else:
        from lerobot.policies.diffusion.configuration_diffusion import DiffusionConfig

        cfg = DiffusionConfig(device="cpu", n_obs_steps=2, horizon=16, n_action_steps=8,
                              down_dims=(16, 32), diffusion_step_embed_dim=16,
                              num_train_timesteps=10, push_to_hub=False)
    policy = make_policy(cfg, ds_meta=ds.meta)
    pre, _ = make_pre_post_processors(cfg, dataset_stats=ds.meta.stats)
    chunks = LeRobotDataset(repo_id, root=root,
                            delta_timestamps=resolve_delta_timestamps(cfg, ds.meta))
    loader = torch.utils.data.DataLoader(chunks, batch_size=2, shuffle=True, num_workers=0,
                                         generator=torch.Generator().manual_seed(0))
    batch = pre(next(iter(loader)))
    policy.train()
    loss, _ = policy.forward(batch)
    _expect(bool(torch.isfinite(loss)), f"loss {loss}")
    return f"loss {float(loss):.3g}; inputs {', '.join(sorted(cfg.input_features))}"


# ------------------------------------------------------------------------------- robomimic


def check_robomimic(path: Path, report: Report) -> None:
    """All the robomimic checks of the HDF5 file ``path`` (module docstring)."""
    subject = f"robomimic {path}"
    try:
        import h5py
        import numpy as np
        import robomimic  # noqa: F401
    except ImportError as err:
        missing = err
        report.check(subject, "import robomimic", lambda: _raise(missing))
        return

    def env_type() -> str:
        import robomimic.utils.file_utils as file_utils
        from robomimic.envs.env_base import EnvType

        meta = file_utils.get_env_metadata_from_dataset(dataset_path=str(path))
        types = {v: k for k, v in vars(EnvType).items() if k.endswith("_TYPE")}
        _expect(meta["type"] in types, f"env_args type {meta['type']!r} is none of "
                f"robomimic's EnvType values {types}")
        return f"{types[meta['type']]}, env_name {meta['env_name']!r}"
    report.check(subject, "env_args type is a robomimic EnvType", env_type)

    def info() -> str:
        run = subprocess.run([sys.executable, "-m", "robomimic.scripts.get_dataset_info",
                              "--dataset", str(path)], capture_output=True, text=True,
                             check=False, timeout=300)
        _expect(run.returncode == 0, (run.stderr or run.stdout).strip().splitlines()[-1]
                if (run.stderr or run.stdout).strip() else f"exit {run.returncode}")
        return " ".join(run.stdout.split("\n")[0:1])[:120]
    report.check(subject, "robomimic.scripts.get_dataset_info reads it", info)

    with h5py.File(path, "r") as f:
        demos = sorted(f["data"].keys(), key=lambda d: int(d.split("_")[-1]))
        obs_keys = sorted(f["data"][demos[0]]["obs"].keys()) if demos else []
        filters = sorted(f["mask"].keys()) if "mask" in f else []

    def sequences(cache: str | None, filter_key: str | None,
                  normalise: bool = False) -> Callable[[], str]:
        # robomimic 0.3.0 normalises only single-step items (its stats are (1, d))
        length = 1 if normalise else 10

        def run() -> str:
            import robomimic.utils.obs_utils as obs_utils
            import torch
            from robomimic.utils.dataset import SequenceDataset

            obs_utils.initialize_obs_utils_with_obs_specs(
                {"obs": {"low_dim": obs_keys, "rgb": []}})
            ds = SequenceDataset(hdf5_path=str(path), obs_keys=obs_keys,
                                 dataset_keys=("actions", "rewards", "dones"),
                                 load_next_obs=True, frame_stack=1, seq_length=length,
                                 pad_frame_stack=True, pad_seq_length=True,
                                 get_pad_mask=False, goal_mode=None, hdf5_cache_mode=cache,
                                 hdf5_use_swmr=True, hdf5_normalize_obs=normalise,
                                 filter_by_attribute=filter_key)
            item = ds[0]
            for key in ("actions", "rewards", "dones", "obs", "next_obs"):
                _expect(key in item, f"item has no {key!r}: {sorted(item)}")
            for key in obs_keys:
                _expect(key in item["obs"] and key in item["next_obs"], f"obs {key!r} missing")
            _expect(item["actions"].shape[0] == length, f"actions {item['actions'].shape}")
            b = next(iter(torch.utils.data.DataLoader(ds, batch_size=4, shuffle=True)))
            _expect(tuple(b["actions"].shape[:2]) == (4, length), f"batch {b['actions'].shape}")
            if normalise:
                for key in obs_keys:
                    _expect(bool(torch.isfinite(b["obs"][key]).all()), f"obs {key!r} not finite")
            return f"{len(ds)} sequences of {ds.n_demos} demos"
        return run
    for cache in (None, "low_dim"):
        for key in [None, *[k for k in filters if k != "all"]]:
            report.check(subject, f"SequenceDataset (cache {cache}, filter {key})",
                         sequences(cache, key))
    report.check(subject, "SequenceDataset normalising the observations (seq_length 1)",
                 sequences("low_dim", None, normalise=True))

    def playback() -> str:
        # what robomimic/scripts/playback_dataset.py reads of the file; it then creates the
        # environment from env_args, which robomimic cannot for ifrecon's (rollouts run in
        # ifrecon), so that step is not run
        import robomimic.utils.env_utils as env_utils
        import robomimic.utils.file_utils as file_utils
        from robomimic.scripts.playback_dataset import DEFAULT_CAMERAS

        meta = file_utils.get_env_metadata_from_dataset(dataset_path=str(path))
        cameras = DEFAULT_CAMERAS[env_utils.get_env_type(env_meta=meta)]
        with h5py.File(path, "r") as f:
            for key in [None, *filters]:
                names = [e.decode("utf-8") for e in np.array(f[f"mask/{key}"])] if key else \
                    list(f["data"].keys())
                names = [names[i] for i in np.argsort([int(e[5:]) for e in names])]
                for d in names:
                    states = f[f"data/{d}/states"][()]
                    actions = f[f"data/{d}/actions"][()]
                    _expect(states.ndim == 2 and states.shape[0] == actions.shape[0],
                            f"{d}: states {states.shape}, actions {actions.shape}")
                    _ = dict(states=states[0])
        _ = cameras  # GYM_TYPE: robomimic names no camera
        return f"{len(demos)} demos, filter keys {filters}"
    report.check(subject, "playback_dataset-style reading (states, actions)", playback)


def make_input(demos: Path, out: Path) -> None:
    """Write ``ifrecon simulate``'s CSVs in ``demos`` as a LeRobot dataset, with lerobot itself.

    The input for ``ifrecon reconstruct OUT-INPUT -o DIR --features MAP`` (:data:`INPUT_MAP`):
    ``observation.state`` float32 × 8 (x, y, z [m], quaternion qx, qy, qz, qw, gripper),
    ``observation.mode`` int64 (the control mode), ``observation.image`` (3 × 16 × 16, a
    picture of the gripper's opening, so image features go through the lift and ACT and
    Diffusion accept the dataset), ``action`` float32 × 8 (the next sample's state), the task
    the CSV records; written by ``LeRobotDataset.create`` … ``finalize()``, 100 fps.
    """
    import numpy as np
    import pandas as pd
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    names = ["x", "y", "z", "qx", "qy", "qz", "qw", "gripper"]
    features = {
        "observation.state": {"dtype": "float32", "shape": (8,), "names": names},
        "observation.mode": {"dtype": "int64", "shape": (1,), "names": None},
        "observation.image": {"dtype": "image", "shape": (16, 16, 3),
                              "names": ["height", "width", "channels"]},
        "action": {"dtype": "float32", "shape": (8,), "names": names},
    }
    files = sorted(demos.glob("demo_*.csv"))
    if not files:
        raise SystemExit(f"{demos}: no demo_*.csv (ifrecon simulate's output)")
    ds = LeRobotDataset.create("ifrecon/input", fps=100, root=out, robot_type="xarm7",
                               features=features, use_videos=False, image_writer_threads=0)
    for csv in files:
        task = next((line.split(":", 1)[1].strip() for line in
                     csv.read_text(encoding="utf-8").splitlines()
                     if line.startswith("# task:")), "")
        table = pd.read_csv(csv, comment="#")
        state = table[names].to_numpy(dtype=np.float32)
        after = np.vstack([state[1:], state[-1:]])
        for k in range(len(table)):
            shade = np.uint8(255 * float(np.clip(state[k, 7], 0.0, 1.0)))
            ds.add_frame({"observation.state": state[k],
                          "observation.mode": np.array([table["mode"].iloc[k]], dtype=np.int64),
                          "observation.image": np.full((16, 16, 3), shade, dtype=np.uint8),
                          "action": after[k], "task": task})
        ds.save_episode()
    ds.finalize()


INPUT_MAP = """\
position = { feature = "observation.state", names = ["x", "y", "z"] }
orientation = { feature = "observation.state", names = ["qx", "qy", "qz", "qw"], \
rotation = "quaternion" }
gripper = { feature = "observation.state", names = ["gripper"] }
mode = { feature = "observation.mode" }
interface = "sip-puff"
"""
"""The feature map of :func:`make_input`'s dataset (written beside it as ``features.toml``)."""


def _raise(err: BaseException) -> str:
    raise err


def _version(package: str) -> str:
    from importlib.metadata import version

    return version(package)


def main(argv: list[str] | None = None) -> int:
    """Run the checks; 0 when all pass, 1 when one failed, 2 for bad arguments."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--lerobot", action="append", default=[], type=Path, metavar="DIR",
                        help="a LeRobot dataset folder ifrecon wrote (repeatable)")
    parser.add_argument("--robomimic", action="append", default=[], type=Path, metavar="FILE",
                        help="a robomimic HDF5 file ifrecon wrote (repeatable)")
    parser.add_argument("--make-input", nargs=2, type=Path, metavar=("DEMOS", "OUT"),
                        help="write ifrecon simulate's CSVs in DEMOS as a LeRobot dataset OUT "
                        "with lerobot itself (the input of 'ifrecon reconstruct OUT -o DIR "
                        "--features OUT/features.toml'), then stop")
    args = parser.parse_args(argv)
    if args.make_input:
        demos, out = args.make_input
        if out.exists():
            print(f"{out}: exists; give a new folder", file=sys.stderr)
            return 2
        os.environ.setdefault("HF_HUB_OFFLINE", "1")
        make_input(demos, out)
        (out / "features.toml").write_text(INPUT_MAP, encoding="utf-8")
        print(f"wrote {out} and {out / 'features.toml'}")
        return 0
    if not args.lerobot and not args.robomimic:
        parser.error("nothing to check: give --lerobot DIR or --robomimic FILE")
    for root in args.lerobot:
        if not (root / "meta" / "info.json").is_file():
            print(f"{root}: no meta/info.json: not a LeRobot dataset folder", file=sys.stderr)
            return 2
    for path in args.robomimic:
        if not path.is_file():
            print(f"{path}: no such file", file=sys.stderr)
            return 2
    os.environ.setdefault("HF_HUB_OFFLINE", "1")  # nothing may download: datasets are local
    os.environ.setdefault("HF_DATASETS_OFFLINE", "1")
    report = Report()
    with tempfile.TemporaryDirectory(prefix="ifrecon-check-") as scratch:
        for root in args.lerobot:
            check_lerobot(root.resolve(), report, Path(scratch))
        for path in args.robomimic:
            check_robomimic(path.resolve(), report)
    print(f"{report.passed} passed, {report.failed} failed, {report.skipped} skipped")
    return 1 if report.failed else 0


if __name__ == "__main__":
    sys.exit(main())

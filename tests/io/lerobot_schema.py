"""The comparison of a LeRobot dataset ifrecon wrote with the one lerobot 0.4.4 wrote.

``tests/io/data/lerobot-v3-reference`` is the ground truth (its README says how it was made).
Shared by the export's and the lifted dataset's tests.
"""

import json
from pathlib import Path

import pyarrow.parquet as pq

REFERENCE = Path(__file__).parent / "data" / "lerobot-v3-reference"
DATA = Path("data") / "chunk-000" / "file-000.parquet"
EPISODES = Path("meta") / "episodes" / "chunk-000" / "file-000.parquet"
ONLY_REFERENCE = "observation.joints"
"""The reference's feature that a dataset under test need not have."""


def schema(path):
    """A parquet file's columns and their Arrow types."""
    return {f.name: str(f.type) for f in pq.read_schema(path)}


def assert_reference_schema(out, same_features, carried_stats=()):
    """``out`` has the reference's on-disk schema.

    Args:
        out: The dataset folder under test.
        same_features: Features whose info.json entry must equal the reference's.
        carried_stats: Features whose stats are carried from an input (images), not
            recomputed, so not of the reference's statistics.
    """
    ref_info = json.loads((REFERENCE / "meta" / "info.json").read_text())
    info = json.loads((out / "meta" / "info.json").read_text())
    for key, value in ref_info.items():  # every key lerobot writes, of its type
        assert key in info and type(info[key]) is type(value), key
    for name in same_features:
        assert info["features"][name] == ref_info["features"][name], name
    # the tasks: the same columns, types and pandas index metadata
    assert schema(out / "meta" / "tasks.parquet") == schema(REFERENCE / "meta" /
                                                            "tasks.parquet")
    pandas = [json.loads(pq.read_schema(d / "meta" / "tasks.parquet").metadata[b"pandas"])
              for d in (out, REFERENCE)]
    assert pandas[0]["index_columns"] == pandas[1]["index_columns"]
    # the episodes: every column lerobot writes for the features both have, same types
    ref_eps = schema(REFERENCE / EPISODES)
    eps = schema(out / EPISODES)
    shared = [c for c in ref_eps if not c.startswith(f"stats/{ONLY_REFERENCE}")]
    assert {c: eps.get(c) for c in shared} == {c: ref_eps[c] for c in shared}
    # the frames: the same column types, and the huggingface features lerobot's loader reads
    ref_data = schema(REFERENCE / DATA)
    assert {c: t for c, t in schema(out / DATA).items() if c in ref_data} == {
        c: t for c, t in ref_data.items() if c != ONLY_REFERENCE}
    hf = json.loads(pq.read_schema(out / DATA).metadata[b"huggingface"])["info"]["features"]
    ref_hf = json.loads(pq.read_schema(REFERENCE / DATA).metadata[b"huggingface"])["info"][
        "features"]
    assert {k: hf[k] for k in ref_hf if k != ONLY_REFERENCE} == {
        k: v for k, v in ref_hf.items() if k != ONLY_REFERENCE}
    assert set(hf) == set(info["features"])
    # stats for every feature, with every statistic lerobot writes
    ref_stats = json.loads((REFERENCE / "meta" / "stats.json").read_text())
    stats = json.loads((out / "meta" / "stats.json").read_text())
    assert set(stats) == set(info["features"])
    for name, s in stats.items():
        if name not in carried_stats:
            assert set(s) == set(ref_stats["timestamp"]), name
            width = info["features"][name]["shape"][0]
            assert all(len(s[k]) == width for k in s if k != "count"), name
    return info, stats


def assert_no_bool_observation(out):
    """No ``observation.*`` feature is bool: lerobot's normaliser subtracts every state's mean.

    lerobot 0.4.4 takes each ``observation.*`` feature as a state (``dataset_to_policy_features``)
    and its ``NormalizerProcessorStep`` subtracts the mean, which torch refuses for bool tensors:
    ACT's and Diffusion's forward passes failed on a bool ``observation.commanded``
    (``tools/check_exports_with_lerobot.py``).
    """
    info = json.loads((out / "meta" / "info.json").read_text())
    bools = [k for k, f in info["features"].items()
             if k.startswith("observation.") and f["dtype"] == "bool"]
    assert bools == []
    types = schema(out / DATA)
    assert not [k for k, t in types.items() if k.startswith("observation.") and "bool" in t]

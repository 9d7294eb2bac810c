"""NPZ demonstration files: one array per field, metadata as a JSON string.

Keys: ``time`` (N,) [s], ``position`` (N, 3) [m], ``orientation`` (N, 4) quaternion
(x, y, z, w), ``gripper`` (N,), ``mode`` (N,) int, ``mask`` (N, 7) bool; optional
``clearance`` (N,) [m] and ``joints`` (N, n) [rad]; ``meta``, a JSON object with
``interface`` and optionally ``robot``. Loaded with ``allow_pickle=False``; exact round trip.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np

from ifrecon.demonstration import Demonstration
from ifrecon.exceptions import BadDemonstration
from ifrecon.interface import Interface, load_interface
from ifrecon.io.atomic import atomic_write

REQUIRED = ("time", "position", "orientation", "gripper", "mode", "mask", "meta")


def read_npz(path: str | Path, interface: str | Interface | None = None) -> Demonstration:
    """Read a demonstration written by :func:`write_npz` (or laid out the same way).

    Args:
        path: The file.
        interface: Overrides the interface recorded in ``meta``.
    """
    source = str(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except (OSError, ValueError, zipfile.BadZipFile) as err:
        raise BadDemonstration("file", None, f"unreadable NPZ ({err})", "an NPZ archive",
                               source) from err
    missing = [k for k in REQUIRED if k not in arrays]
    if missing:
        raise BadDemonstration(missing[0], None, f"no array '{missing[0]}'",
                               f"the arrays {', '.join(REQUIRED)}", source)
    try:
        meta = json.loads(str(arrays["meta"]))
    except json.JSONDecodeError as err:
        raise BadDemonstration("meta", None, f"invalid JSON ({err})", "a JSON object",
                               source) from err
    spec = interface if interface is not None else meta.get("interface")
    if spec is None:
        raise BadDemonstration("interface", None, "no interface in meta and none given",
                               "an interface", source)
    return Demonstration(
        time=arrays["time"],
        position=arrays["position"],
        orientation=arrays["orientation"],
        gripper=arrays["gripper"],
        mode=arrays["mode"],
        interface=load_interface(spec),
        mask=arrays["mask"],
        clearance=arrays.get("clearance"),
        joints=arrays.get("joints"),
        robot=meta.get("robot"),
        source=source,
    )


def write_npz(demo: Demonstration, path: str | Path) -> None:
    """Write ``demo`` to ``path`` atomically (uncompressed NPZ)."""
    arrays = {
        "time": demo.time,
        "position": demo.position,
        "orientation": demo.orientation,
        "gripper": demo.gripper,
        "mode": demo.mode,
        "mask": demo.mask,
        "meta": np.array(json.dumps({"interface": demo.interface.name, "robot": demo.robot})),
    }
    if demo.clearance is not None:
        arrays["clearance"] = demo.clearance
    if demo.joints is not None:
        arrays["joints"] = demo.joints
    with atomic_write(path, "wb") as handle:
        np.savez(handle, **arrays)  # type: ignore[arg-type]

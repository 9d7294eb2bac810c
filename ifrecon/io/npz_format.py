"""NPZ demonstration files: one array per field, metadata as a JSON string.

Keys: ``time`` (N,) [s], ``position`` (N, 3) [m], ``orientation`` (N, 4) quaternion
(x, y, z, w), ``gripper`` (N,), ``mode`` (N,) int, ``mask`` (N, 7) bool; optional
``clearance`` (N,) [m] and ``joints`` (N, n) [rad]; ``meta``, a JSON object with
``interface`` (a built-in name, a TOML file relative to the NPZ's folder, or the definition
inline as an object), optionally ``robot``, ``task`` (the simulated task a
demonstration records) and ``scene`` (its scene file, relative to the NPZ's folder), and
``generator``. Exact round trip.

Reading never trusts the archive: each member's header is read first and its shape, dtype
and size checked against what the member holds before any data is loaded; object, complex,
structured, string (except ``meta``) and datetime arrays are refused, so a hostile file can
neither run code nor make ifrecon allocate more than the file holds.
"""

from __future__ import annotations

import json
import lzma
import math
import warnings
import zipfile
import zlib
from pathlib import Path
from typing import IO, Any

import numpy as np
from numpy.typing import NDArray

from ifrecon.core.demonstration import Demonstration
from ifrecon.core.interface import (
    Interface,
    interface_from_dict,
    interface_from_metadata,
    load_interface,
)
from ifrecon.core.trajectory import PoseTrajectory
from ifrecon.core.untrusted import PARSE_ERRORS
from ifrecon.exceptions import BadDemonstration, BadInput, BadInterfaceFile, UnknownInterface
from ifrecon.io.atomic import atomic_write
from ifrecon.io.csv_format import IgnoredColumnsWarning, MetadataWarning, interface_metadata
from ifrecon.version import GENERATOR

POSE = ("time", "position", "orientation")
REQUIRED = (*POSE, "gripper", "mode", "mask", "meta")
OPTIONAL = ("clearance", "joints")
META_KEYS = ("interface", "robot", "generator", "source", "task", "scene")
_NUMERIC_KINDS = "biuf"
_META_LIMIT = 1 << 20  # [characters]: a metadata string longer than this is not ours
_NPY_MAGIC = b"\x93NUMPY"


def _bad(source: str, field: str, found: str, expected: str) -> BadDemonstration:
    return BadDemonstration(field, None, found, expected, source)


def _read_member(z: zipfile.ZipFile, info: zipfile.ZipInfo, key: str, source: str,
                 budget: list[int]) -> NDArray[Any]:
    with z.open(info) as f:
        try:
            version = np.lib.format.read_magic(f)
            if version == (1, 0):
                shape, fortran, dtype = np.lib.format.read_array_header_1_0(f)
            else:
                shape, fortran, dtype = np.lib.format.read_array_header_2_0(f)
        except ValueError as err:
            raise _bad(source, key, f"a member that is not a .npy array ({err})",
                       "numpy arrays") from None
        offset = f.tell()
        is_meta = key == "meta"
        if dtype.hasobject or dtype.names is not None or dtype.subdtype is not None:
            raise _bad(source, key, f"an array of dtype {dtype}", "plain numbers")
        if is_meta:
            if dtype.kind != "U" or shape != () or dtype.itemsize > 4 * _META_LIMIT:
                raise _bad(source, key, f"dtype {dtype}, shape {shape}",
                           "a JSON string (a 0-d unicode array)")
        elif dtype.kind not in _NUMERIC_KINDS:
            raise _bad(source, key, f"an array of dtype {dtype}",
                       "booleans, integers or floating-point numbers")
        if any(d < 0 for d in shape):
            raise _bad(source, key, f"a header declaring shape {shape}",
                       "dimensions ≥ 0")
        count = math.prod(shape)  # Python integers: a lying header cannot overflow them
        need = count * dtype.itemsize
        if need > budget[0]:
            raise _bad(source, key, f"a header declaring shape {shape} of {dtype} ({need} "
                       f"bytes), more than {_MAX_EXPANSION}× the archive's size in all",
                       "an archive whose data is not a decompression bomb")
        have = info.file_size - offset
        if need != have:
            raise _bad(source, key, f"a header declaring shape {shape} of {dtype} "
                       f"({need} bytes) over {have} bytes of data",
                       "an array whose data fills its member exactly")
        budget[0] -= need
        raw = _read_exactly(f, need, source, key)
    arr = np.frombuffer(raw, dtype=dtype, count=count)
    return arr.reshape(shape, order="F" if fortran else "C")


_MAX_DEFLATE_RATIO = 1100  # deflate cannot expand data more than ~1032 times
# A recording's poses and times barely compress, so a real archive holds a few times its size
# on disk; more than this in all is refused before it is allocated.
_MAX_EXPANSION = 64
_SMALL = 16 << 20  # [bytes] always allowed, for tiny archives of constant arrays


def _check_sizes(info: zipfile.ZipInfo, source: str, key: str) -> None:
    """Refuse a member whose declared size its compressed bytes cannot hold (a zip bomb)."""
    stored = info.compress_type == zipfile.ZIP_STORED
    limit = info.compress_size if stored else _MAX_DEFLATE_RATIO * info.compress_size + 1024
    if info.file_size > limit:
        raise _bad(source, key, f"a member declaring {info.file_size} bytes in "
                   f"{info.compress_size} stored bytes", "a member that holds its data")


def _read_exactly(f: IO[bytes], n: int, source: str, key: str) -> bytes:
    raw = f.read(n)
    if len(raw) != n:
        raise _bad(source, key, f"{len(raw)} bytes of data", f"{n} bytes")
    return raw


def read_arrays(path: str | Path, only: tuple[str, ...] | None = None
                ) -> dict[str, NDArray[Any]]:
    """The arrays of an NPZ archive, each checked before it is loaded (module docstring).

    Args:
        path: The archive.
        only: Read just these names (default: every array).

    Raises:
        BadDemonstration: not an NPZ archive (naming an empty file or a bare ``.npy``), a
            member that is not a plain numeric array, or a header that claims more data than
            the member holds.
    """
    source = str(path)
    try:
        with open(path, "rb") as f:
            head = f.read(len(_NPY_MAGIC))
    except OSError as err:
        raise _bad(source, "file", f"unreadable file ({err.strerror or err})",
                   "an NPZ archive") from err
    if not head:
        raise _bad(source, "file", "an empty file", "an NPZ archive")
    if head == _NPY_MAGIC:
        raise _bad(source, "file", "a single .npy array", "an NPZ archive of named arrays "
                   "(numpy.savez), as ifrecon.save writes")
    arrays: dict[str, NDArray[Any]] = {}
    budget = [_MAX_EXPANSION * Path(path).stat().st_size + _SMALL]  # [bytes] left to load
    try:
        with zipfile.ZipFile(path) as z:
            for info in z.infolist():
                if not info.filename.endswith(".npy") or info.is_dir():
                    continue
                key = info.filename[:-4]
                if only is not None and key not in only:
                    continue
                _check_sizes(info, source, key)
                if key in arrays:
                    raise _bad(source, key, "the array twice", "one array per name")
                arrays[key] = _read_member(z, info, key, source, budget)
    except (zipfile.BadZipFile, zipfile.LargeZipFile, EOFError, OSError, NotImplementedError,
            UnicodeDecodeError, zlib.error, lzma.LZMAError) as err:
        raise _bad(source, "file", f"a damaged or foreign archive ({err})",
                   "an NPZ archive") from err
    except RuntimeError as err:  # an encrypted member
        raise _bad(source, "file", f"an archive ifrecon cannot read ({err})",
                   "an unencrypted NPZ archive") from err
    return arrays


def read_meta(arrays: dict[str, NDArray[Any]], source: str) -> dict[str, Any]:
    """The ``meta`` JSON object of an archive's arrays."""
    if "meta" not in arrays:
        return {}
    try:
        meta = json.loads(str(arrays["meta"][()]))
    except PARSE_ERRORS as err:
        raise _bad(source, "meta", f"invalid JSON ({str(err)[:200]})", "a JSON object") from err
    if not isinstance(meta, dict):
        raise _bad(source, "meta", f"JSON {type(meta).__name__}", "a JSON object")
    unknown = sorted(set(meta) - set(META_KEYS))
    if unknown:
        warnings.warn(f"{source}: ignoring unknown meta keys {unknown}; known are "
                      f"{', '.join(META_KEYS)}", MetadataWarning, stacklevel=3)
    return meta


def meta_interface(meta: dict[str, Any], source: str, interface: str | Interface | None
                   ) -> Interface:
    """The interface: the caller's, else what ``meta`` records (as data, not a path)."""
    if interface is not None:
        return load_interface(interface)
    spec = meta.get("interface")
    if spec is None:
        raise _bad(source, "interface", "no interface in meta and none given",
                   "an interface (pass interface= or --interface)")
    try:
        if isinstance(spec, dict):
            return interface_from_dict(spec, f"{source} (meta interface)")
        if isinstance(spec, str):
            return interface_from_metadata(spec, source)
    except (UnknownInterface, BadInterfaceFile) as err:
        raise BadInput(f"{source}: meta 'interface': {err}") from None
    raise _bad(source, "meta", f"interface {type(spec).__name__}",
               "an interface name or definition")


def read_npz(path: str | Path, interface: str | Interface | None = None) -> Demonstration:
    """Read a demonstration written by :func:`write_npz` (or laid out the same way).

    Args:
        path: The file.
        interface: Overrides the interface recorded in ``meta``.
    """
    source = str(path)
    arrays = read_arrays(path)
    _warn_unknown(arrays, source)
    return _demonstration(arrays, read_meta(arrays, source), source, interface)


def _pose_fields(arrays: dict[str, NDArray[Any]], meta: dict[str, Any], source: str
                 ) -> dict[str, Any]:
    """The fields a :class:`PoseTrajectory` and a :class:`Demonstration` share."""
    robot = meta.get("robot")
    return {"time": arrays["time"], "position": arrays["position"],
            "orientation": arrays["orientation"], "clearance": arrays.get("clearance"),
            "joints": arrays.get("joints"),
            "robot": robot if isinstance(robot, str) and robot else None, "source": source}


def _demonstration(arrays: dict[str, NDArray[Any]], meta: dict[str, Any], source: str,
                   interface: str | Interface | None) -> Demonstration:
    missing = [k for k in REQUIRED if k not in arrays]
    if missing:
        raise _bad(source, missing[0], f"no array '{missing[0]}'",
                   f"the arrays {', '.join(REQUIRED)}")
    task, scene = meta.get("task"), meta.get("scene")
    return Demonstration(gripper=arrays["gripper"], mode=arrays["mode"],
                         interface=meta_interface(meta, source, interface), mask=arrays["mask"],
                         task=task if isinstance(task, str) and task else None,
                         scene=scene if isinstance(scene, str) and scene else None,
                         **_pose_fields(arrays, meta, source))


def read_npz_trajectory(path: str | Path, interface: str | Interface | None = None,
                        keep_all: bool = False) -> Demonstration | PoseTrajectory:
    """Read any pose trajectory: a demonstration when the archive has one, else its poses.

    Args:
        path: The archive; the arrays ``time``, ``position``, ``orientation`` are enough.
        interface: Overrides the interface recorded in ``meta``.
        keep_all: Refuse (rather than drop) gripper and mode arrays that come without an
            interface, for a caller that writes the trajectory back.
    """
    source = str(path)
    arrays = read_arrays(path)
    missing = [k for k in POSE if k not in arrays]
    if missing:
        raise _bad(source, missing[0], f"no array '{missing[0]}'",
                   f"at least the arrays {', '.join(POSE)}")
    meta = read_meta(arrays, source)
    _warn_unknown(arrays, source)
    lifts = all(k in arrays for k in ("gripper", "mode", "mask"))
    if lifts and (interface is not None or "interface" in meta or keep_all):
        return _demonstration(arrays, meta, source, interface)
    return PoseTrajectory(**_pose_fields(arrays, meta, source))


def _warn_unknown(arrays: dict[str, NDArray[Any]], source: str) -> None:
    unknown = sorted(set(arrays) - set(REQUIRED) - set(OPTIONAL))
    if unknown:
        warnings.warn(f"{source}: ignoring unknown arrays {unknown[:8]}"
                      + (f" … and {len(unknown) - 8} more" if len(unknown) > 8 else ""),
                      IgnoredColumnsWarning, stacklevel=3)


def write_npz(demo: Demonstration | PoseTrajectory, path: str | Path) -> None:
    """Write ``demo`` to ``path`` atomically (uncompressed NPZ).

    A pose trajectory is written as its pose arrays (and clearance and joints).
    """
    meta: dict[str, Any] = {"robot": demo.robot, "generator": GENERATOR}
    arrays = {"time": demo.time, "position": demo.position, "orientation": demo.orientation}
    if isinstance(demo, Demonstration):
        meta["interface"] = (interface_metadata(demo.interface) if demo.interface.is_builtin
                             else demo.interface.to_dict())
        arrays |= {"gripper": demo.gripper, "mode": demo.mode, "mask": demo.mask}
        if demo.task:
            meta["task"] = demo.task
        if demo.scene:
            meta["scene"] = demo.scene
    arrays["meta"] = np.array(json.dumps(meta))
    if demo.clearance is not None:
        arrays["clearance"] = demo.clearance
    if demo.joints is not None:
        arrays["joints"] = demo.joints
    with atomic_write(path, "wb") as handle:
        np.savez(handle, **arrays)  # type: ignore[arg-type]

"""Reading and writing demonstrations; the format follows the file's extension."""

from __future__ import annotations

from pathlib import Path

from ifrecon.core.demonstration import Demonstration
from ifrecon.core.interface import Interface
from ifrecon.core.trajectory import PoseTrajectory
from ifrecon.core.untrusted import PATH_ERRORS
from ifrecon.exceptions import BadInput
from ifrecon.io.csv_format import (
    IgnoredColumnsWarning,
    MetadataWarning,
    read_csv,
    read_csv_trajectory,
    write_csv,
)
from ifrecon.io.npz_format import read_npz, read_npz_trajectory, write_npz
from ifrecon.io.ownership import claim_output, written_by_ifrecon

FORMATS = {".csv": (read_csv, write_csv), ".npz": (read_npz, write_npz)}
TRAJECTORY_READERS = {".csv": read_csv_trajectory, ".npz": read_npz_trajectory}

__all__ = ["IgnoredColumnsWarning", "MetadataWarning", "claim_output", "demo_files",
           "file_format", "load", "load_trajectory", "save", "written_by_ifrecon"]


def _require_file(path: Path) -> None:
    """A regular file to read, or a message that says what the path is instead."""
    try:
        _what_is(path)
    except PATH_ERRORS as err:
        raise BadInput(f"{str(path)[:200]}: cannot be read ({err})") from err


def _needs_map(path: Path) -> None:
    """BadInput for a recording that is read through a map (a bag, a LeRobot dataset)."""
    from ifrecon.io.formats import reader_of

    reader = reader_of(path)
    if reader is not None and reader.option is not None:
        raise BadInput(f"{path}: is {reader.description}; give {reader.option} MAP.toml to "
                       "read it (README: 'ROS bags', 'LeRobot datasets')")


def _what_is(path: Path) -> None:
    if path.is_file():
        return
    _needs_map(path)
    if path.exists():
        what = "a folder" if path.is_dir() else "not a regular file (a FIFO, socket or device)"
        raise BadInput(f"{path}: is {what}; expected a .csv or .npz demonstration file")
    raise BadInput(f"{path}: no such file")


def file_format(path: str | Path) -> str:
    """The demonstration format a path's extension names (``.csv`` or ``.npz``)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        _needs_map(path)
        raise BadInput(f"{path}: unknown file type {suffix!r}; expected .csv or .npz")
    return suffix


def load(path: str | Path, interface: str | Interface | None = None) -> Demonstration:
    """Read a demonstration from a ``.csv`` or ``.npz`` file.

    Args:
        path: The file.
        interface: Interface name, TOML path or object; overrides the one the file records.
    """
    path = Path(path)
    _require_file(path)
    return FORMATS[file_format(path)][0](path, interface)


def load_trajectory(path: str | Path, interface: str | Interface | None = None, *,
                    keep_all: bool = False) -> Demonstration | PoseTrajectory:
    """Read any pose trajectory from a ``.csv`` or ``.npz`` file, for checking or viewing.

    ``time, x, y, z, qx, qy, qz, qw`` (NPZ: ``time``, ``position``, ``orientation``) are
    enough; a file that also has gripper, modes and an interface (its own or ``interface``)
    is read as a :class:`Demonstration`.

    Args:
        path: The file.
        interface: Interface name, TOML path or object; overrides the one the file records.
        keep_all: Refuse a file whose gripper and mode would be dropped for want of an
            interface (for a caller that writes the trajectory back).
    """
    path = Path(path)
    _require_file(path)
    return TRAJECTORY_READERS[file_format(path)](path, interface, keep_all)


def save(demo: Demonstration | PoseTrajectory, path: str | Path, *,
         overwrite: bool = False) -> Path:
    """Write a demonstration atomically as ``.csv`` or ``.npz`` (by the path's extension).

    Args:
        demo: The demonstration.
        path: The output file.
        overwrite: Replace ``path`` if it exists; only a file ifrecon wrote is ever replaced,
            and never the file ``demo`` was read from.

    Returns:
        ``path``.

    Raises:
        OutputRefused: ``path`` exists (without ``overwrite``), was not written by ifrecon,
            is a folder, or is ``demo``'s own source file.
        OutputFailed: the place cannot take the file (permissions, read-only, full disk).
    """
    path = Path(path)
    fmt = file_format(path)
    inputs = [demo.source] if demo.source and Path(demo.source).exists() else []
    claim_output(path, inputs=inputs, overwrite=overwrite, flag="overwrite=True")
    FORMATS[fmt][1](demo, path)
    return path


def demo_files(path: str | Path) -> list[Path]:
    """The demonstration files a command-line argument names: the file, or a directory's files.

    A directory contributes its ``.csv`` and ``.npz`` files (not recursively), sorted by name;
    hidden files (``.name``: editors' and file systems' droppings) are skipped.
    """
    try:
        return _demo_files(Path(path))
    except PATH_ERRORS as err:  # a name too long, a NUL byte, a folder we may not list
        raise BadInput(f"{str(path)[:200]}: cannot be read ({err})") from err


def _demo_files(path: Path) -> list[Path]:
    if path.is_dir():
        _needs_map(path)  # a bag or dataset folder is one recording, not a folder of files
        found = sorted(p for p in path.iterdir() if p.suffix.lower() in FORMATS
                       and not p.name.startswith(".") and p.is_file())
        if not found:
            raise BadInput(f"{path}: directory holds no .csv or .npz demonstrations")
        return found
    if not path.exists():
        raise BadInput(f"{path}: no such file or directory")
    file_format(path)
    return [path]

"""Reading and writing demonstrations; the format follows the file's extension."""

from __future__ import annotations

from pathlib import Path

from ifrecon.demonstration import Demonstration
from ifrecon.exceptions import BadInput
from ifrecon.interface import Interface
from ifrecon.io.csv_format import IgnoredColumnsWarning, read_csv, write_csv
from ifrecon.io.npz_format import read_npz, write_npz

FORMATS = {".csv": (read_csv, write_csv), ".npz": (read_npz, write_npz)}

__all__ = ["IgnoredColumnsWarning", "demo_files", "load", "save"]


def _format(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise BadInput(f"{path}: unknown file type {suffix!r}; expected .csv or .npz")
    return suffix


def load(path: str | Path, interface: str | Interface | None = None) -> Demonstration:
    """Read a demonstration from a ``.csv`` or ``.npz`` file.

    Args:
        path: The file.
        interface: Interface name, TOML path or object; overrides the one the file records.
    """
    path = Path(path)
    if not path.is_file():
        raise BadInput(f"{path}: no such file")
    return FORMATS[_format(path)][0](path, interface)


def save(demo: Demonstration, path: str | Path) -> None:
    """Write a demonstration atomically as ``.csv`` or ``.npz`` (by the path's extension)."""
    path = Path(path)
    FORMATS[_format(path)][1](demo, path)


def demo_files(path: str | Path) -> list[Path]:
    """The demonstration files a command-line argument names: the file, or a directory's files.

    A directory contributes its ``.csv`` and ``.npz`` files (not recursively), sorted by name.
    """
    path = Path(path)
    if path.is_dir():
        found = sorted(p for p in path.iterdir() if p.suffix.lower() in FORMATS and p.is_file())
        if not found:
            raise BadInput(f"{path}: directory holds no .csv or .npz demonstrations")
        return found
    if not path.exists():
        raise BadInput(f"{path}: no such file or directory")
    _format(path)
    return [path]

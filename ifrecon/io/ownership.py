"""What an output may replace: never an input, never something ifrecon did not write.

The rules, checked by :func:`claim_output` before any work starts:

* An output never resolves to an input file or folder, never lies inside an input folder
  being read, and (a folder output) never holds an input.
* An output that does not exist, or an empty folder where a folder is wanted, is free.
* An existing output is replaced only with ``overwrite=True`` (``--force`` on the command
  line), and only when ifrecon wrote it: a folder carrying the marker
  (:data:`~ifrecon.io.atomic.MARKER`) whose manifest lists every file in it as ifrecon wrote
  it (no file added, none edited since), or a file whose own header names ifrecon as its
  generator (CSV ``# generator:`` line, NPZ ``meta``, HTML ``<meta name="generator">``, JSON
  ``"generator"`` key, HDF5 ``generator`` attribute, policy ``meta``).
"""

from __future__ import annotations

import contextlib
import json
import os
import warnings
from collections.abc import Iterable
from pathlib import Path

from ifrecon.exceptions import OutputFailed, OutputRefused
from ifrecon.io.atomic import MARKER, foreign_entries, has_marker, remove_stale

GENERATOR_PREFIX = "ifrecon"
_HEAD = 4096


def _named_ifrecon(value: object) -> bool:
    if isinstance(value, bytes):
        value = value.decode("utf-8", "replace")
    return isinstance(value, str) and value.split(" ")[0] == GENERATOR_PREFIX


def _head(path: Path) -> str:
    with open(path, "rb") as f:
        return f.read(_HEAD).decode("utf-8", "replace")


def _csv_is_ours(path: Path) -> bool:
    for line in _head(path).lstrip("\ufeff").splitlines()[:-1] or [""]:
        if not line.startswith("#"):
            return False
        key, _, value = line.lstrip("#").partition(":")
        if key.strip() == "generator" and _named_ifrecon(value.strip()):
            return True
    return False


def _npz_is_ours(path: Path) -> bool:
    from ifrecon.io.npz_format import read_arrays, read_meta

    meta = read_meta(read_arrays(path, only=("meta",)), str(path))
    return _named_ifrecon(meta.get("generator"))


def _html_is_ours(path: Path) -> bool:
    return '<meta name="generator" content="ifrecon' in _head(path)


def _json_is_ours(path: Path) -> bool:
    with open(path, encoding="utf-8") as f:
        data = json.load(f)
    return isinstance(data, dict) and _named_ifrecon(data.get("generator"))


def _hdf5_is_ours(path: Path) -> bool:
    import h5py

    with h5py.File(path, "r") as f:
        return _named_ifrecon(f.attrs.get("generator"))


def _policy_is_ours(path: Path) -> bool:
    import torch

    payload = torch.load(path, map_location="cpu", weights_only=True)
    return isinstance(payload, dict) and _named_ifrecon(payload.get("generator"))


_SNIFFERS = {".csv": _csv_is_ours, ".npz": _npz_is_ours, ".html": _html_is_ours,
             ".htm": _html_is_ours, ".json": _json_is_ours, ".hdf5": _hdf5_is_ours,
             ".h5": _hdf5_is_ours, ".pt": _policy_is_ours}


def written_by_ifrecon(path: str | Path, kind: str | None = None) -> bool:
    """True when ``path`` is a folder or file that ifrecon wrote (see the module docstring).

    Args:
        path: The folder or file.
        kind: The format the file must be ifrecon's of (``".json"``, ``".hdf5"``, …; default
            the one its extension names): a CSV of ifrecon's is not an earlier JSON output.

    A file that cannot be read or parsed counts as not ifrecon's.
    """
    path = Path(path)
    if path.is_symlink():
        return False
    if path.is_dir():
        return has_marker(path) and not foreign_entries(path)
    sniff = _SNIFFERS.get((kind or path.suffix).lower())
    if sniff is None or not path.is_file():
        return False
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return bool(sniff(path))
    except Exception:  # any unreadable or foreign file is simply not ours
        return False


def _real(path: Path) -> Path:
    return Path(os.path.realpath(path))


def _inside(child: Path, parent: Path) -> bool:
    """``child`` is ``parent`` or below it.

    By path, or by the identity of a folder on the way (a bind mount, a second name).
    """
    if child == parent or parent in child.parents:
        return True
    try:
        target = parent.stat()
    except OSError:
        return False
    for up in (child, *child.parents):
        with contextlib.suppress(OSError):
            st = up.stat()
            if (st.st_dev, st.st_ino) == (target.st_dev, target.st_ino):
                return True
    return False


def claim_output(
    path: str | Path,
    *,
    inputs: Iterable[str | Path] = (),
    read_folders: Iterable[str | Path] = (),
    folder: bool = False,
    overwrite: bool = False,
    flag: str = "--force",
    kind: str | None = None,
) -> Path:
    """Check that ``path`` may be written now (the rules in the module docstring).

    Args:
        path: The output file or folder.
        inputs: Every input file or folder the command reads.
        read_folders: Input folders whose files are read (an output may not lie inside them).
        folder: True when the output is a folder.
        overwrite: Whether an existing output of ifrecon's may be replaced.
        flag: How the caller spells ``overwrite`` (``--force``, ``overwrite=True``), for the
            message.
        kind: The format the output is written in (``".json"``, ``".hdf5"``, ``".html"``,
            ``".pt"``; default the one ``path``'s extension names): an existing file is
            replaced only when it is an ifrecon output of that format.

    Returns:
        ``path`` as a :class:`~pathlib.Path`.

    Raises:
        OutputRefused: naming the path, what it collides with and how to proceed.
    """
    path = Path(path)
    try:
        return _claim(path, inputs, read_folders, folder, overwrite, flag, kind)
    except (OSError, ValueError) as err:  # a name too long, a NUL byte
        if isinstance(err, OutputRefused | OutputFailed):
            raise
        raise OutputFailed(path, str(err)[:200]) from err


def _claim(path: Path, inputs: Iterable[str | Path], read_folders: Iterable[str | Path],
           folder: bool, overwrite: bool, flag: str, kind: str | None) -> Path:
    remove_stale(path)  # an interrupted swap is undone first, so the rules below see it
    real = _real(path)
    for src in inputs:
        src_real = _real(Path(src))
        if real == src_real or (Path(src).exists() and path.exists()
                                and _samefile(path, Path(src))):
            raise OutputRefused(path, f"is the input {src}; write the output elsewhere "
                                "(inputs are never modified)")
        if folder and _inside(src_real, real):
            raise OutputRefused(path, f"holds the input {src}; writing this folder would "
                                "replace it: choose an output folder outside the inputs")
    for src in read_folders:
        if _inside(real, _real(Path(src))):
            raise OutputRefused(path, f"lies inside the input folder {src}; choose an output "
                                "outside it")
    if not path.exists() and not path.is_symlink():
        _check_writable(path)
        return path
    if folder and not path.is_dir():
        raise OutputRefused(path, "is an existing file; expected a folder path")
    if not folder and path.is_dir():
        raise OutputRefused(path, "is an existing folder; expected a file path")
    if folder and not path.is_symlink() and not any(path.iterdir()):
        return path
    if path.is_dir() and has_marker(path) and (foreign := foreign_entries(path)):
        shown = ", ".join(foreign[:5]) + (f" … and {len(foreign) - 5} more" if len(foreign) > 5
                                           else "")
        raise OutputRefused(path, f"is an earlier ifrecon output that now holds what ifrecon "
                            f"did not write ({shown}); replacing it would destroy them: move "
                            "them out or choose another path")
    if not written_by_ifrecon(path, kind):
        what = (f"has no {MARKER} marker" if path.is_dir()
                else f"not an ifrecon {(kind or path.suffix or 'output').lstrip('.')} file")
        raise OutputRefused(path, f"exists and was not written by ifrecon ({what}); refusing "
                            "to replace it: choose another path or remove it yourself")
    if not overwrite:
        raise OutputRefused(path, f"exists (an earlier ifrecon output); pass {flag} to "
                            "replace it")
    return path


def _check_writable(path: Path) -> None:
    """Refuse, before any work, an output whose place cannot take it (read-only, no access).

    The nearest existing ancestor must be a folder this process may write in; missing
    folders below it are created when the output is written.
    """
    place = path.parent
    while not place.exists() and place != place.parent:
        place = place.parent
    if not place.is_dir():
        raise OutputFailed(path, f"{place} is not a folder")
    if not os.access(place, os.W_OK | os.X_OK):
        raise OutputFailed(path, f"no permission to write in {place}")
    with contextlib.suppress(OSError):
        if os.statvfs(place).f_flag & os.ST_RDONLY:
            raise OutputFailed(path, f"{place} is on a read-only file system")


def _samefile(a: Path, b: Path) -> bool:
    with contextlib.suppress(OSError):
        return os.path.samefile(a, b)
    return False

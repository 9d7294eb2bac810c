"""Atomic output: files and folders are built beside their target, then renamed into place.

A reader never sees a half-written output, and on any error (or SIGTERM/SIGINT, which the
command line turns into exceptions) the temporary is removed and the target is left as it
was. Temporaries are named ``.<target name>.ifrecon-<host>-<pid>-<random>.tmp`` (files) or
``….tmpdir`` (folders); a temporary whose process is gone (killed with SIGKILL, say) is
removed by the next write to the same target. Nothing else is ever removed: a folder is
replaced only when it carries ifrecon's marker (:data:`MARKER`), and the rules of what may be
replaced at all live in :mod:`ifrecon.io.ownership`.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import json
import os
import re
import shutil
import signal
import socket
import stat
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from ifrecon.exceptions import OutputFailed, OutputRefused
from ifrecon.version import GENERATOR

MARKER = ".ifrecon-output"
"""File inside every folder ifrecon writes: JSON with the writer and what it wrote."""

STALE_FOREIGN_AGE = 24 * 3600.0
"""A temporary of another host (a shared file system) counts as stale after this long [s]."""

# Failures of the place an output goes (the user's to fix), not of ifrecon.
_PLACE_ERRORS = {errno.EACCES, errno.EPERM, errno.EROFS, errno.ENOSPC, errno.EDQUOT,
                 errno.EISDIR, errno.ENOTDIR, errno.ENAMETOOLONG, errno.EEXIST, errno.ENOENT,
                 errno.EINVAL, errno.EXDEV, errno.ENOTEMPTY, errno.EBUSY, errno.ELOOP}


def host_tag() -> str:
    """This host's short tag in temporaries' names (of its name's hash)."""
    return hashlib.sha1(socket.gethostname().encode()).hexdigest()[:8]


def _temp_prefix(target: Path) -> str:
    return f".{target.name}.ifrecon-{host_tag()}-{os.getpid()}-"


_TEMP = re.compile(r"\.(?P<name>.+)\.ifrecon-(?P<host>[0-9a-f]{8})-(?P<pid>\d+)-"
                   r"(?P<old>old-)?[^.]*\.(?P<kind>tmp|tmpdir)$")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, ValueError):  # alive, or no pid at all: leave it
        return True
    return True


def remove_stale(target: Path) -> list[Path]:
    """Remove temporaries of ``target`` left by ifrecon processes that no longer run.

    Only names of ifrecon's own pattern for this very target are considered; a folder is
    removed only when it carries the marker. An interrupted folder replacement (the old
    output set aside, the new one not yet in place) is undone rather than removed.

    Returns:
        The paths removed (or restored).
    """
    done: list[Path] = []
    parent = target.parent
    if not parent.is_dir():
        return done
    with contextlib.suppress(OSError):
        for entry in parent.iterdir():
            m = _TEMP.match(entry.name)
            if not m or m.group("name") != target.name:
                continue
            pid = int(m.group("pid"))
            if m.group("host") == host_tag():
                if pid == os.getpid() or _alive(pid):
                    continue
            else:
                with contextlib.suppress(OSError):
                    if time.time() - entry.lstat().st_mtime < STALE_FOREIGN_AGE:
                        continue
            with contextlib.suppress(OSError):
                if m.group("kind") == "tmp" and entry.is_file() and not entry.is_symlink():
                    entry.unlink()
                elif m.group("kind") == "tmpdir" and (entry / MARKER).is_file():
                    if m.group("old") and not target.exists():
                        entry.rename(target)  # the swap was cut short: put the old one back
                    else:
                        _remove_marked(entry)
                else:
                    continue
                done.append(entry)
    return done


def _failed(path: Path, err: OSError) -> OutputFailed:
    return OutputFailed(path, err.strerror or str(err))


@contextlib.contextmanager
def _place_errors(path: Path) -> Iterator[None]:
    """Report the output place's own failures (read-only, full, not a folder) as bad input."""
    try:
        yield
    except OSError as err:
        code = err.errno
        if code is None:  # pyarrow's errors carry the errno in their message only
            m = re.search(r"\[Errno (\d+)\]", str(err))
            code = int(m.group(1)) if m else None
        if code in _PLACE_ERRORS:
            raise _failed(path, err) from err
        raise


def _mode_of(path: Path, default: int) -> int:
    """The permission bits (setgid included) of ``path`` if it exists, else ``default``."""
    try:
        return stat.S_IMODE(path.stat().st_mode)
    except OSError:
        return default


def _keep_owner(src: Path, dst: Path) -> None:
    """Give ``dst`` the group of the ``src`` it replaces, where allowed (shared folders)."""
    with contextlib.suppress(OSError):
        os.chown(dst, -1, src.stat().st_gid)


def _umask() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return umask


@contextlib.contextmanager
def atomic_write(path: str | Path, mode: str = "w") -> Iterator[IO[Any]]:
    """Open a temporary file for writing; on success it replaces ``path`` in one rename.

    This is the low-level primitive: it does not decide whether ``path`` may be replaced
    (see :func:`ifrecon.io.ownership.claim_output`), but it never replaces a folder.

    Raises:
        OutputFailed: the place cannot take the file (permissions, read-only, full disk).
    """
    path = Path(path)
    if path.is_dir():
        raise OutputRefused(path, "is a folder; expected a file path")
    with _place_errors(path):
        path.parent.mkdir(parents=True, exist_ok=True)
        remove_stale(path)
        fd, tmp = tempfile.mkstemp(prefix=_temp_prefix(path), suffix=".tmp", dir=path.parent)
    try:
        with _place_errors(path):
            # mkstemp makes the file private (0600); give it the file's own permissions when
            # it replaces one (a private recording stays private), else what open() would.
            os.chmod(tmp, _mode_of(path, 0o666 & ~_umask()))
            handle: IO[Any] = (
                os.fdopen(fd, mode) if "b" in mode
                else os.fdopen(fd, mode, encoding="utf-8", newline="")
            )
            with handle:
                yield handle
                handle.flush()
                os.fsync(handle.fileno())
            os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def _listing(folder: Path) -> dict[str, list[int]]:
    """Every file under ``folder`` but the marker: relative path → [size [bytes], mtime [ns]]."""
    out: dict[str, list[int]] = {}
    for p in sorted(folder.rglob("*")):
        if p.is_file() and not p.is_symlink() and p.name != MARKER:
            st = p.stat()
            out[p.relative_to(folder).as_posix()] = [st.st_size, st.st_mtime_ns]
    return out


def write_marker(folder: Path, what: str, files: dict[str, list[int]] | None = None) -> None:
    """Mark ``folder`` as ifrecon's output (``what``: e.g. ``"lerobot dataset"``).

    ``files`` is the manifest of what ifrecon wrote there (size and modification time of
    each), so that a later replacement can tell a user's own file or edit from its own.
    """
    data = {"generator": GENERATOR, "content": what, "files": files or {}}
    (folder / MARKER).write_text(json.dumps(data) + "\n", encoding="utf-8")


def has_marker(folder: Path) -> bool:
    """True when ``folder`` holds ifrecon's marker file."""
    return (folder / MARKER).is_file() and not (folder / MARKER).is_symlink()


def foreign_entries(folder: Path) -> list[str]:
    """What in ifrecon's output ``folder`` ifrecon did not write as it is now.

    Files the manifest does not list (a user's own, added later), files changed since
    (another size or modification time: a user's edit), and everything when there is no
    readable marker. Replacing the folder would destroy these.
    """
    try:
        manifest = json.loads((folder / MARKER).read_text(encoding="utf-8"))["files"]
    except (OSError, ValueError, KeyError, TypeError):
        return ["(no readable ifrecon marker)"]
    if not isinstance(manifest, dict):
        return ["(no readable ifrecon marker)"]
    now = _listing(folder)
    out = [name for name, stat in now.items() if manifest.get(name) != stat]
    # anything else — a symlink, a FIFO, a folder holding none of ifrecon's files — is foreign
    parents = {parent.as_posix() for name in manifest for parent in Path(name).parents}
    for p in folder.rglob("*"):
        name = p.relative_to(folder).as_posix()
        if p.is_symlink() or not (p.is_file() or p.is_dir()):
            out.append(name)
        elif p.is_dir() and name not in parents:
            out.append(name + "/")
    return sorted(set(out))


@contextlib.contextmanager
def atomic_directory(path: str | Path, what: str, *, overwrite: bool = False
                     ) -> Iterator[Path]:
    """Build a folder in a temporary beside ``path``; on success it takes ``path``'s place.

    ``path`` may not exist, be an empty folder, or — with ``overwrite`` — be a folder ifrecon
    wrote whose manifest still holds; anything else is refused (the caller has checked this
    before doing any work; this is the last line of defence, also against another run that
    wrote the same path meanwhile). The new folder carries the marker and the permissions and
    group of the folder it replaces.

    Yields:
        The temporary folder to fill.
    """
    path = Path(path)
    with _place_errors(path):
        path.parent.mkdir(parents=True, exist_ok=True)
        remove_stale(path)
        stage = Path(tempfile.mkdtemp(prefix=_temp_prefix(path), suffix=".tmpdir",
                                      dir=path.parent))
    try:
        with _place_errors(path):
            os.chmod(stage, _mode_of(path, 0o777 & ~_umask()))
            _keep_owner(path, stage)
            write_marker(stage, what)
        try:
            with _place_errors(path):
                yield stage
        except OutputFailed as err:  # name the output, not its hidden temporary
            raise OutputFailed(path, err.reason) from err
        with _place_errors(path), deferred_signals():
            write_marker(stage, what, _listing(stage))
            _swap(stage, path, overwrite)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise


def _swap(stage: Path, path: Path, overwrite: bool) -> None:
    if not path.exists() and not path.is_symlink():
        os.rename(stage, path)
        return
    if path.is_symlink() or not path.is_dir():
        raise OutputRefused(path, "exists and is not a folder; refusing to replace it")
    if not any(path.iterdir()):
        os.rmdir(path)  # only ever succeeds on an empty folder
        os.rename(stage, path)
        return
    if not overwrite:
        raise OutputRefused(path, "appeared while this output was being made (another run?); "
                            "pass --force to replace it")
    foreign = foreign_entries(path) if has_marker(path) else ["(no ifrecon marker)"]
    if foreign:
        raise OutputRefused(path, f"holds what ifrecon did not write ({', '.join(foreign[:5])}"
                            f"{' …' if len(foreign) > 5 else ''}); refusing to replace it")
    old = Path(tempfile.mkdtemp(prefix=_temp_prefix(path) + "old-", suffix=".tmpdir",
                                dir=path.parent))
    os.rmdir(old)
    os.rename(path, old)
    try:
        os.rename(stage, path)
    except BaseException:
        os.rename(old, path)  # put the earlier output back
        raise
    _remove_marked(old)


def _remove_marked(folder: Path) -> None:
    """Remove an ifrecon folder, its marker last.

    Until the end it is recognisably ifrecon's, so a removal cut short is finished by the
    next write's :func:`remove_stale`.
    """
    for entry in folder.iterdir():
        if entry.name == MARKER:
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry, ignore_errors=True)
        else:
            with contextlib.suppress(FileNotFoundError):
                entry.unlink()
    with contextlib.suppress(FileNotFoundError):
        (folder / MARKER).unlink()
    with contextlib.suppress(OSError):
        folder.rmdir()


@contextlib.contextmanager
def deferred_signals() -> Iterator[None]:
    """Hold SIGINT, SIGTERM and SIGHUP while a folder is swapped into place.

    The swap and the old folder's removal then finish once started, and the signal takes
    effect right after (an interrupted removal would otherwise leave a hidden folder behind).
    The Python handlers are swapped for one that only notes the signal — blocking it in this
    thread would not do: a signal to the process may land in any thread (numpy's are always
    there), and Python runs its handler in the main thread regardless.
    """
    if threading.current_thread() is not threading.main_thread():
        yield  # only the main thread runs (and may change) signal handlers
        return
    caught: list[int] = []

    def note(signum: int, frame: object) -> None:
        caught.append(signum)

    previous = {s: signal.signal(s, note) for s in (signal.SIGINT, signal.SIGTERM,
                                                    signal.SIGHUP)}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        if caught:
            os.kill(os.getpid(), caught[0])  # delivered again, now to the usual handler

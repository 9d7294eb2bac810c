"""Outputs at an fsspec URL (``s3://``, ``gs://``, ``memory://``, ``file://`` …), atomically.

The rules are those of local outputs (:mod:`ifrecon.io.atomic`, :mod:`ifrecon.io.ownership`):
a file is uploaded under a temporary name in its destination folder and then moved onto its
name; a folder is built under a temporary name beside its target, with ifrecon's marker and
manifest, and moved into place when complete; an existing output is replaced only with
``overwrite`` and only when ifrecon wrote it (a folder whose marker's manifest lists every
file in it at its size; a file whose header names ifrecon, read back to check). A ``file://``
URL is checked by the local rules in full (it may name an input).

What "moved into place" gives depends on the filesystem, and fsspec cannot make it more:

* **Local disks** (``file://``; also NFS): the local rules in full (a ``file://`` URL is
  written as its path is): a rename. A reader sees the old output or the new
  one, never a part of either.
* **Object stores** (S3, GCS, Azure): there are no folders and no rename. Each object is
  written whole or not at all (a reader never sees half a file), and a move is a copy then a
  delete, one object at a time: while a folder is moved, a reader listing it can see some of
  the new files and not yet the others. The marker is moved last, so an output without its
  marker is one still being moved (or cut short: a temporary left by a process that died is
  not removed automatically there — its name says whose it was).
* **memory://** (tests): like an object store, in this process.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import secrets
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path, PurePosixPath
from typing import IO, Any

from ifrecon.exceptions import BadInput, MissingDependency, OutputFailed, OutputRefused
from ifrecon.io.atomic import MARKER, atomic_directory, host_tag
from ifrecon.version import GENERATOR

_URL = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*://")


def is_url(target: str | Path | None) -> bool:
    """Whether ``target`` is a URL (``scheme://…``) rather than a local path."""
    return isinstance(target, str) and bool(_URL.match(target))


def filesystem(url: str) -> tuple[Any, str]:
    """The fsspec filesystem of ``url`` and the path in it.

    Raises:
        MissingDependency: fsspec, or the filesystem's own package (s3fs, gcsfs), is not
            installed.
        BadInput: a scheme fsspec does not know.
    """
    try:
        import fsspec
    except ImportError as err:
        raise MissingDependency(f"writing to {url}", "remote") from err
    try:
        fs, path = fsspec.core.url_to_fs(url)
    except ImportError as err:  # the protocol's package: s3fs, gcsfs, adlfs
        raise BadInput(f"{url}: {err}") from None
    except ValueError as err:
        raise BadInput(f"{url}: not a URL fsspec can write to ({err})") from None
    return fs, str(path)


def _local(fs: Any) -> bool:
    protocol = fs.protocol if isinstance(fs.protocol, str) else fs.protocol[0]
    return bool(protocol in ("file", "local"))


def join(folder: str | Path, name: str) -> str:
    """``folder/name`` for a URL or a local path."""
    if is_url(folder):
        return f"{str(folder).rstrip('/')}/{name}"
    return str(Path(folder) / name)


def name_of(target: str | Path) -> str:
    """The last part of a URL or a path (``"out.csv"``)."""
    return PurePosixPath(str(target).split("://", 1)[-1]).name


def save_output(demo: Any, target: str | Path, *, overwrite: bool = False) -> str:
    """Write a demonstration to a local path or a URL (:func:`save_url`)."""
    if is_url(target):
        return save_url(demo, str(target), overwrite=overwrite)
    from ifrecon.io import save

    return str(save(demo, target, overwrite=overwrite))


@contextlib.contextmanager
def output_directory(target: str | Path, what: str, *, overwrite: bool = False
                     ) -> Iterator[str]:
    """:func:`url_directory` for a URL, else :func:`~ifrecon.io.atomic.atomic_directory`."""
    if is_url(target):
        with url_directory(str(target), what, overwrite=overwrite) as stage:
            yield stage
    else:
        with atomic_directory(target, what, overwrite=overwrite) as local:
            yield str(local)


def _temp(path: str, kind: str) -> str:
    parent, _, name = path.rstrip("/").rpartition("/")
    return (f"{parent}/.{name}.ifrecon-{host_tag()}-{os.getpid()}-{secrets.token_hex(4)}"
            f".{kind}")


def _manifest(fs: Any, root: str) -> dict[str, list[int]]:
    """Every file under ``root`` but the marker: relative path → [size [bytes]]."""
    out = {}
    for p, info in fs.find(root, detail=True).items():
        rel = p[len(root.rstrip("/")) + 1:]
        if info.get("type") == "file" and rel != MARKER:
            out[rel] = [int(info.get("size") or 0)]
    return out


def _foreign(fs: Any, root: str) -> list[str]:
    """What in the folder ``root`` ifrecon did not write as it is now.

    As :func:`ifrecon.io.atomic.foreign_entries`, by size: object stores keep no
    modification time one may set.
    """
    try:
        listed = json.loads(fs.cat_file(f"{root}/{MARKER}"))["files"]
    except (OSError, ValueError, KeyError, TypeError):
        return ["(no readable ifrecon marker)"]
    if not isinstance(listed, dict):
        return ["(no readable ifrecon marker)"]
    return sorted(n for n, size in _manifest(fs, root).items()
                  if not isinstance(listed.get(n), list) or listed[n][:1] != size)


def _file_is_ours(fs: Any, path: str, kind: str | None) -> bool:
    """Whether the file at ``path`` is an ifrecon output (its copy checked locally)."""
    from ifrecon.io.ownership import written_by_ifrecon

    with tempfile.TemporaryDirectory() as scratch:
        local = Path(scratch) / PurePosixPath(path).name
        try:
            fs.get_file(path, str(local))
        except OSError:
            return False
        return written_by_ifrecon(local, kind)


def claim_url(url: str, *, folder: bool = False, overwrite: bool = False,
              inputs: Iterable[str | Path] = (), kind: str | None = None,
              read_folders: Iterable[str | Path] = (), flag: str = "--force") -> str:
    """Check before any work that ``url`` may be written (the module's rules).

    Args:
        url: The output.
        folder: The output is a folder.
        overwrite: Whether an earlier output of ifrecon's may be replaced.
        inputs: The command's inputs (a ``file://`` output may name one).
        kind: The format the output is written in (as
            :func:`~ifrecon.io.ownership.claim_output`).
        read_folders: Input folders whose files are read (a ``file://`` output may not lie
            in them).
        flag: How the caller spells ``overwrite``, for the message.

    Raises:
        OutputRefused: naming the URL, what is there and how to proceed.
    """
    fs, path = filesystem(url)
    if _local(fs):
        from ifrecon.io.ownership import claim_output

        claim_output(path, inputs=inputs, read_folders=read_folders, folder=folder,
                     overwrite=overwrite, kind=kind, flag=flag)
        return url
    try:
        if not fs.exists(path):
            return url
        there = fs.isdir(path)
        if folder and not there:
            raise OutputRefused(url, "is an existing file; expected a folder path")
        if not folder and there:
            raise OutputRefused(url, "is an existing folder; expected a file path")
        if folder and not fs.find(path):
            return url
        if folder and (foreign := _foreign(fs, path)):
            raise OutputRefused(url, f"holds what ifrecon did not write "
                                f"({', '.join(foreign[:5])}); refusing to replace it")
        if not folder and not _file_is_ours(fs, path, kind):
            raise OutputRefused(url, "exists and was not written by ifrecon; refusing to "
                                "replace it: choose another path or remove it yourself")
    except OSError as err:
        raise OutputFailed(url, str(err)[:200]) from err
    if not overwrite:
        raise OutputRefused(url, f"exists (an earlier ifrecon output); pass {flag} to "
                            "replace it")
    return url


def claim_target(target: str | Path, *, inputs: Iterable[str | Path] = (),
                 read_folders: Iterable[str | Path] = (), folder: bool = False,
                 overwrite: bool = False, flag: str = "--force", kind: str | None = None
                 ) -> str | Path:
    """Check before any work that ``target`` (a path or a URL) may be written.

    :func:`claim_url` for a URL (returned as given), else
    :func:`~ifrecon.io.ownership.claim_output` (a :class:`~pathlib.Path`).
    """
    if is_url(target):
        return claim_url(str(target), folder=folder, overwrite=overwrite, inputs=inputs,
                         kind=kind, read_folders=read_folders, flag=flag)
    from ifrecon.io.ownership import claim_output

    return claim_output(target, inputs=inputs, read_folders=read_folders, folder=folder,
                        overwrite=overwrite, flag=flag, kind=kind)


@contextlib.contextmanager
def open_output(target: str | Path, mode: str = "wb") -> Iterator[IO[Any]]:
    """A file inside a folder being built (a stage of :func:`output_directory`), opened.

    Not atomic on its own: the folder is (its stage is moved into place whole). Its parent
    folders are made. ``target`` is a local path or a URL.
    """
    try:
        if is_url(target):
            fs, path = filesystem(str(target))
            parent = path.rstrip("/").rpartition("/")[0]
            if parent:
                fs.makedirs(parent, exist_ok=True)
            with fs.open(path, mode) as handle:
                yield handle
        else:
            Path(target).parent.mkdir(parents=True, exist_ok=True)
            with open(target, mode) as handle:
                yield handle
    except OSError as err:
        raise OutputFailed(str(target), str(err)[:200]) from err


def open_input(target: str | Path) -> Any:
    """A file of a folder being built, opened to read back (bytes), local or at a URL."""
    if is_url(target):
        fs, path = filesystem(str(target))
        return fs.open(path, "rb")
    return open(target, "rb")


def remove_output(target: str | Path) -> None:
    """Remove a file or folder this process made inside a stage (a part merged since)."""
    with contextlib.suppress(OSError, FileNotFoundError):
        if is_url(target):
            fs, path = filesystem(str(target))
            fs.rm(path, recursive=True)
        elif Path(target).is_dir():
            import shutil

            shutil.rmtree(target)
        else:
            Path(target).unlink()


@contextlib.contextmanager
def local_folder(target: str | Path, what: str, *, overwrite: bool = False
                 ) -> Iterator[Path]:
    """A local folder to build the folder output ``target`` in, put in place when it is done.

    A local path or a ``file://`` URL: :func:`~ifrecon.io.atomic.atomic_directory` itself.
    Another URL: a scratch folder of this machine, uploaded file by file into the stage of
    :func:`url_directory` when the block ends without error (the stage is then moved into
    place as that says). For writers that build a whole folder in one process (the
    exports); workers writing into one output write into :func:`output_directory`'s stage.
    """
    if not is_url(target):
        with atomic_directory(target, what, overwrite=overwrite) as local:
            yield local
        return
    fs, path = filesystem(str(target))
    if _local(fs):
        with atomic_directory(path, what, overwrite=overwrite) as local:
            yield local
        return
    with url_directory(str(target), what, overwrite=overwrite) as stage, \
            tempfile.TemporaryDirectory(prefix="ifrecon-") as scratch:
        yield Path(scratch)
        _, stage_path = filesystem(stage)
        try:
            for f in sorted(Path(scratch).rglob("*")):
                if f.is_file():
                    dest = f"{stage_path}/{f.relative_to(scratch).as_posix()}"
                    fs.makedirs(dest.rpartition("/")[0], exist_ok=True)
                    fs.put_file(str(f), dest)
        except OSError as err:
            raise OutputFailed(str(target), str(err)[:200]) from err


@contextlib.contextmanager
def local_file(target: str | Path, *, overwrite: bool = False, kind: str | None = None
               ) -> Iterator[IO[bytes]]:
    """A binary file to write the file output ``target`` through, put in place when done.

    A local path or a ``file://`` URL: :func:`~ifrecon.io.atomic.atomic_write` itself.
    Another URL: a scratch file of this machine, uploaded by :func:`put_file` (under a
    temporary name there, then moved) when the block ends without error.
    """
    from ifrecon.io.atomic import atomic_write

    if is_url(target):
        fs, path = filesystem(str(target))
        if not _local(fs):
            with tempfile.TemporaryDirectory(prefix="ifrecon-") as scratch:
                local = Path(scratch) / name_of(target)
                with open(local, "wb") as handle:
                    yield handle
                put_file(local, str(target), overwrite=overwrite, kind=kind)
            return
        target = path
    with atomic_write(target, "wb") as handle:
        yield handle


def put_file(local: Path, url: str, *, overwrite: bool = False, kind: str | None = None
             ) -> str:
    """Upload the file ``local`` to ``url``: under a temporary name there, then moved.

    An existing file at ``url`` is replaced only with ``overwrite`` and when ifrecon wrote it
    (checked again now: another run may have written it since the claim).
    """
    fs, path = filesystem(url)
    tmp = _temp(path, "tmp")
    try:
        parent = path.rstrip("/").rpartition("/")[0]
        if parent:
            fs.makedirs(parent, exist_ok=True)
        fs.put_file(str(local), tmp)
        try:
            if fs.exists(path):
                if not overwrite:
                    raise OutputRefused(url, "exists; pass --force to replace it")
                if fs.isdir(path) or not _file_is_ours(fs, path, kind):
                    raise OutputRefused(url, "exists and was not written by ifrecon; "
                                        "refusing to replace it")
            fs.mv(tmp, path)
        except BaseException:
            with contextlib.suppress(OSError, FileNotFoundError):
                fs.rm(tmp)
            raise
    except OSError as err:
        raise OutputFailed(url, str(err)[:200]) from err
    return url


def save_url(demo: Any, url: str, *, overwrite: bool = False) -> str:
    """Write a demonstration to ``url`` (``.csv`` or ``.npz``), as :func:`ifrecon.io.save`.

    It is written to a local temporary file first, then uploaded (:func:`put_file`).
    """
    from ifrecon.io import save

    fs, path = filesystem(url)
    if _local(fs):  # a local disk: the local rules, in full
        save(demo, path, overwrite=overwrite)
        return url
    with tempfile.TemporaryDirectory() as scratch:
        local = Path(scratch) / name_of(url)
        save(demo, local)
        return put_file(local, url, overwrite=overwrite)


@contextlib.contextmanager
def url_directory(url: str, what: str, *, overwrite: bool = False) -> Iterator[str]:
    """Build a folder under a temporary name beside ``url``; when done, move it there.

    As :func:`ifrecon.io.atomic.atomic_directory`, on an fsspec filesystem (what the move
    gives: the module docstring). The marker, with the manifest of what was written, is
    moved last.

    Yields:
        The temporary folder's URL, to fill (``join(stage, name)``: a file in it).
    """
    fs, path = filesystem(url)
    if _local(fs):  # a local disk: the local rules, in full (a rename)
        with atomic_directory(path, what, overwrite=overwrite) as local:
            yield fs.unstrip_protocol(str(local))
        return
    stage = _temp(path, "tmpdir")
    marker: dict[str, Any] = {"generator": GENERATOR, "content": what, "files": {}}
    try:
        fs.makedirs(stage, exist_ok=True)
        fs.pipe_file(f"{stage}/{MARKER}", (json.dumps(marker) + "\n").encode())
    except OSError as err:
        raise OutputFailed(url, str(err)[:200]) from err
    try:
        yield fs.unstrip_protocol(stage)
        try:
            marker["files"] = _manifest(fs, stage)
            fs.pipe_file(f"{stage}/{MARKER}", (json.dumps(marker) + "\n").encode())
            _swap(fs, stage, path, url, overwrite)
        except OSError as err:
            raise OutputFailed(url, str(err)[:200]) from err
    except BaseException:
        with contextlib.suppress(OSError, FileNotFoundError):
            fs.rm(stage, recursive=True)
        raise


def _move_folder(fs: Any, src: str, dst: str) -> None:
    """``src`` to ``dst``: one rename on a local disk; else file by file, the marker last."""
    if _local(fs):
        fs.mv(src, dst, recursive=True)
        return
    files = sorted(_manifest(fs, src))
    for rel in [*files, MARKER]:
        fs.mv(f"{src}/{rel}", f"{dst}/{rel}")
    with contextlib.suppress(OSError, FileNotFoundError):
        fs.rm(src, recursive=True)


def _swap(fs: Any, stage: str, path: str, url: str, overwrite: bool) -> None:
    if fs.exists(path) and fs.find(path):
        if not overwrite:
            raise OutputRefused(url, "appeared while this output was being made (another "
                                "run?); pass --force to replace it")
        foreign = ["(a file)"] if not fs.isdir(path) else _foreign(fs, path)
        if foreign:
            raise OutputRefused(url, f"holds what ifrecon did not write "
                                f"({', '.join(foreign[:5])}); refusing to replace it")
        old = _temp(path, "old.tmpdir")
        _move_folder(fs, path, old)
        try:
            _move_folder(fs, stage, path)
        except BaseException:
            _move_folder(fs, old, path)  # put the earlier output back
            raise
        fs.rm(old, recursive=True)
        return
    if fs.exists(path):  # an empty folder (a local one: an object store has none)
        fs.rmdir(path)
    _move_folder(fs, stage, path)


__all__ = ["claim_target", "claim_url", "filesystem", "is_url", "join", "local_file",
           "local_folder", "name_of", "open_input", "open_output", "output_directory",
           "put_file", "remove_output", "save_output", "save_url", "url_directory"]

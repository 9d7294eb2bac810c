"""An uploaded dataset archive (zip or tar, compressed or not), extracted safely.

Only regular files and folders are extracted, under one new folder: a member whose name is
absolute or climbs out (``..``), a link (symbolic or hard, which could point out of the
folder), a device or a pipe, or a second member of the same name is refused with its name,
and nothing of the archive is kept. The members' count and their total size once extracted
are bounded before anything is written (their declared sizes) and while writing (the bytes
really written: a zip's declared sizes are the sender's word), so that a small archive that
inflates to gigabytes (a "zip bomb") stops at the limit.
"""

from __future__ import annotations

import io
import os
import shutil
import stat
import tarfile
import zipfile
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import IO

from ifrecon.exceptions import BadInput

ARCHIVES = {"application/zip": "zip", "application/x-zip-compressed": "zip",
            "application/x-tar": "tar", "application/gzip": "tar", "application/x-gzip": "tar",
            "application/x-gtar": "tar", "application/x-bzip2": "tar",
            "application/x-xz": "tar"}
"""Content types of an uploaded archive, and how each is read (a tar may be compressed)."""

_CHUNK = 1 << 20


class BadArchive(BadInput):
    """An archive refused, naming the member; ``too_large`` when over a limit (413)."""

    def __init__(self, message: str, too_large: bool = False) -> None:
        self.too_large = too_large
        super().__init__(message)

    def __reduce__(self) -> tuple[type[BadArchive], tuple[str, bool]]:
        """Pickled whole, from the worker that extracts to the server."""
        return (BadArchive, (str(self), self.too_large))


@dataclass(frozen=True)
class Limits:
    """What an archive may hold.

    Attributes:
        size: Bytes of all members once extracted, at most.
        members: Members (files and folders), at most.
    """

    size: int
    members: int


@dataclass(frozen=True)
class _Member:
    name: str
    folder: bool
    size: int
    open: object  # the reader's handle of it


def _safe_name(name: str) -> PurePosixPath:
    """A member's name as a relative path inside the folder, or BadArchive naming it."""
    shown = name[:200]
    if not name or "\x00" in name:
        raise BadArchive(f"archive member {shown!r}: an empty name or a NUL in it")
    path = PurePosixPath(name.replace("\\", "/"))
    if path.is_absolute() or (path.parts and path.parts[0].endswith(":")):
        raise BadArchive(f"archive member {shown!r}: an absolute path; expected a path "
                         "relative to the archive's top")
    if ".." in path.parts:
        raise BadArchive(f"archive member {shown!r}: climbs out of the archive ('..'); "
                         "expected a path inside it")
    parts = [p for p in path.parts if p not in ("", ".")]
    if not parts:
        raise BadArchive(f"archive member {shown!r}: names no file")
    return PurePosixPath(*parts)


def _zip_members(z: zipfile.ZipFile) -> Iterator[_Member]:
    for info in z.infolist():
        mode = info.external_attr >> 16
        if stat.S_ISLNK(mode):
            raise BadArchive(f"archive member {info.filename[:200]!r}: a symbolic link; an "
                             "archive may hold only files and folders")
        yield _Member(info.filename, info.is_dir(), info.file_size, info)


def _tar_members(t: tarfile.TarFile) -> Iterator[_Member]:
    for info in t:
        if info.issym() or info.islnk():
            kind = "symbolic" if info.issym() else "hard"
            raise BadArchive(f"archive member {info.name[:200]!r}: a {kind} link (to "
                             f"{info.linkname[:200]!r}); an archive may hold only files and "
                             "folders")
        if not (info.isfile() or info.isdir()):
            raise BadArchive(f"archive member {info.name[:200]!r}: a device, pipe or other "
                             "special file; an archive may hold only files and folders")
        yield _Member(info.name, info.isdir(), info.size, info)


def extract(data: bytes, kind: str, folder: Path, limits: Limits) -> list[str]:
    """Extract the archive ``data`` (``"zip"`` or ``"tar"``) into the new folder ``folder``.

    Returns:
        The files extracted, relative to ``folder``.

    Raises:
        BadArchive: not an archive of that kind, or a member refused (module docstring):
            the message names the member, what it is and what is expected; ``too_large``
            for the limits. ``folder`` is then removed.
    """
    folder.mkdir(parents=True, exist_ok=False)
    try:
        return _extract(data, kind, folder, limits)
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise


def _extract(data: bytes, kind: str, folder: Path, limits: Limits) -> list[str]:
    buffer = io.BytesIO(data)
    try:
        archive: zipfile.ZipFile | tarfile.TarFile = (
            zipfile.ZipFile(buffer) if kind == "zip" else tarfile.open(fileobj=buffer,
                                                                        mode="r:*"))
    except (zipfile.BadZipFile, tarfile.TarError, OSError, EOFError) as err:
        raise BadArchive(f"archive: not a {kind} file ({str(err)[:200]}); expected a zip, "
                         "or a tar (gzip, bzip2 or xz compressed or not)") from None
    with archive:
        try:
            members = list(_zip_members(archive) if isinstance(archive, zipfile.ZipFile)
                           else _tar_members(archive))
        except (tarfile.TarError, OSError, EOFError, zipfile.BadZipFile) as err:
            raise BadArchive(f"archive: cannot be read ({str(err)[:200]})") from None
        if len(members) > limits.members:
            raise BadArchive(f"archive: {len(members)} members; at most {limits.members} are "
                             "accepted (ifrecon serve --max-members)", too_large=True)
        declared = 0
        names: dict[PurePosixPath, str] = {}
        for m in members:
            inner = _safe_name(m.name)
            if inner in names and not m.folder:
                raise BadArchive(f"archive member {m.name[:200]!r}: a second member of that "
                                 f"name (after {names[inner][:200]!r})")
            names[inner] = m.name
            declared += max(m.size, 0)
            if declared > limits.size:
                raise BadArchive(f"archive member {m.name[:200]!r}: the members up to it hold "
                                 f"{declared} bytes extracted; at most {limits.size} are "
                                 "accepted (ifrecon serve --max-extract-mb)", too_large=True)
        written = 0
        files = []
        for m in members:
            path = folder / _safe_name(m.name)
            try:
                if m.folder:
                    path.mkdir(parents=True, exist_ok=True)
                    continue
                path.parent.mkdir(parents=True, exist_ok=True)
                with _open(archive, m) as src, open(path, "xb") as dst:
                    while chunk := src.read(_CHUNK):
                        written += len(chunk)
                        if written > limits.size:  # more than its declared size: a bomb
                            raise BadArchive(
                                f"archive member {m.name[:200]!r}: inflates past "
                                f"{limits.size} bytes in all (it declared {m.size}); at most "
                                f"{limits.size} are accepted (ifrecon serve --max-extract-mb)",
                                too_large=True)
                        dst.write(chunk)
            except (OSError, EOFError, zlib.error, zipfile.BadZipFile, tarfile.TarError) as err:
                # an OSError's text names the server's folder: its reason alone is said
                why = err.strerror if isinstance(err, OSError) and err.strerror else str(err)
                raise BadArchive(f"archive member {m.name[:200]!r}: cannot be extracted "
                                 f"({why[:200]})") from None
            os.chmod(path, 0o644)
            files.append(str(path.relative_to(folder)))
    return sorted(files)


def _open(archive: zipfile.ZipFile | tarfile.TarFile, m: _Member) -> IO[bytes]:
    try:
        if isinstance(archive, zipfile.ZipFile):
            return archive.open(m.open)  # type: ignore[arg-type]
        f = archive.extractfile(m.open)  # type: ignore[arg-type]
    except (zipfile.BadZipFile, tarfile.TarError, OSError, NotImplementedError) as err:
        raise BadArchive(f"archive member {m.name[:200]!r}: cannot be read "
                         f"({str(err)[:200]})") from None
    if f is None:
        raise BadArchive(f"archive member {m.name[:200]!r}: cannot be read")
    return f


__all__ = ["ARCHIVES", "BadArchive", "Limits", "extract"]

"""CSV demonstration files.

Layout: optional metadata comment lines ``# key: value`` (keys ``interface``, ``robot``,
``source``, ``generator``, ``task``: the simulated task a demonstration records, ``scene``:
the scene file of its obstacles, relative to the CSV's folder), then a
header row, then one row per sample. Column order is free.
A UTF-8 byte-order mark is accepted. Other ``#`` lines are comments.

=================  ========  ==========================================================
column             unit      meaning
=================  ========  ==========================================================
time               s         sample time, strictly increasing (required)
x, y, z            m         tool position in the robot base frame (required)
qx, qy, qz, qw     —         tool orientation, unit quaternion, scalar last (required)
gripper            —         gripper command in [0, 1], 0 open (required to lift)
mode               —         1-based control mode; 0 in a lifted sample (required to lift)
clearance          m         distance to the nearest obstacle (optional)
joint_1 … joint_n  rad       joint angles, numbered from 1 without gaps (optional)
mask_vx … mask_g   0/1       control-mode mask, all seven or none (optional; required
                             where mode is 0, i.e. in a lifted demonstration)
=================  ========  ==========================================================

``# interface:`` is data, not a path to anywhere: a built-in name, an inline JSON definition
(what ifrecon writes for a custom interface, so the file reads back anywhere), or a TOML
file relative to the CSV's own folder (see
:func:`~ifrecon.core.interface.interface_from_metadata`).

Unknown columns are ignored with an :class:`IgnoredColumnsWarning` naming them; they are not
written back.

Numbers are written in the shortest form that reads back as the same float64 (Arrow's CSV
writer, double-conversion's shortest form: ``1e-05`` is written ``0.00001``, ``1e+21`` stays
``1e+21``, ``-0.0`` is ``-0``, ``1.0`` is ``1``, ``inf`` is ``inf``), integer columns (mode,
masks) as integers, no quotes, a newline after each row. ``save`` then ``load`` returns
bit-identical arrays, and Python's ``float()`` and ``numpy.loadtxt`` read every number back
exactly. Rows are formatted a block at a time, as many blocks at once as Arrow has threads,
and written in order as they are done: memory stays bounded for any length. A block is 8192
rows of up to 10 columns, fewer rows of more (about 80 000 values): formatting holds a few
times a block's text per thread, so an hour's lifted demonstration with joints and masks (24
columns) wrote with 29 MB more at 8192 rows a block and 17 MB at 3413, as fast (2-core
machine, 7 saves each way).

Reading parses the rows after the header with Arrow's multithreaded CSV reader, every field
as a correctly rounded float64: decimal numbers with an optional sign and exponent, spaces
or tabs around them, and ``inf`` or ``infinity`` in any case, signed or not. A file that reader
refuses goes to a row-by-row parser: a non-number anywhere (an unknown column of text, a
comment line or a quote among the rows, an empty field), a row with another number of
fields, a line of blanks, a NaN. That parser reads what it can (comment and blank lines,
quoted numbers, unknown columns of text) and names the file, column, row and line of what it
cannot; both give the same float64 for the same text.

An hour at 100 Hz (360 000 rows) on a 2-core machine, each in a fresh process
(``tools/bench_io.py``): 10 columns (60 MB) load at 1.8 M samples/s and save at 1.1 M/s; 18
columns (117 MB) at 0.9 and 0.6 M/s. The load's peak is its numbers as float64 about three
times over (what the reader returns, the demonstration's copy, Arrow's blocks), plus about
40 MB that pyarrow's libraries and its allocator's thread caches take on first use: for the
18 columns, 169 MB more than before the load, 1.5× the file's size.
"""

from __future__ import annotations

import codecs
import csv
import io
import itertools
import json
import re
import warnings
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ifrecon.core.demonstration import Demonstration
from ifrecon.core.interface import DIMENSIONS, Interface, interface_from_metadata, load_interface
from ifrecon.core.trajectory import PoseTrajectory
from ifrecon.exceptions import (
    BadDemonstration,
    BadInput,
    BadInterfaceFile,
    UnknownInterface,
    plain,
)
from ifrecon.io.atomic import atomic_write
from ifrecon.version import GENERATOR

POSE = ("time", "x", "y", "z", "qx", "qy", "qz", "qw")
REQUIRED = (*POSE, "gripper", "mode")
MASK_COLUMNS = tuple(f"mask_{d}" for d in DIMENSIONS)
META_KEYS = ("interface", "robot", "source", "generator", "task", "scene")
_META_LINE = re.compile(r"#\s*(?P<key>[A-Za-z][A-Za-z0-9_-]*)\s*:(?P<value>.*)$")
_JOINT = re.compile(r"joint_([1-9]\d*)$")
_JOINT_LIKE = re.compile(r"joint_\d+$")  # joint_0, joint_01: meant as joints, misnumbered
_LIST_AT_MOST = 8
_READ_BLOCK = 1 << 20  # [bytes] of text per block of Arrow's reader
_WRITE_CHUNK = 8192  # [rows] per formatted block, at most
_WRITE_VALUES = 8192 * 10  # values (rows × columns) per formatted block, at most
_WRITE_THREADS_AT_MOST = 8  # blocks formatted at once (each ~3 MB of text for 18 columns)


class IgnoredColumnsWarning(UserWarning):
    """A CSV file had columns that ifrecon does not know; they were ignored."""


class MetadataWarning(UserWarning):
    """A data file's metadata had a key ifrecon does not know, or the same key twice."""


def _listed(names: list[str]) -> str:
    shown = ", ".join(names[:_LIST_AT_MOST])
    more = len(names) - _LIST_AT_MOST
    return f"{shown} … and {more} more" if more > 0 else shown


@dataclass(frozen=True)
class CsvTable:
    """A CSV file's metadata and numeric columns, before they become a demonstration.

    Attributes:
        source: The file.
        meta: Metadata values by key.
        meta_lines: 1-based line of each metadata key.
        header: Column names in file order.
        header_line: 1-based line of the header row.
        columns: Each known column as float64 (N,): a view of its block.
        blocks: The known columns as float64 (N, k) arrays, by group: ``position`` (x, y, z),
            ``orientation`` (qx … qw), ``joints`` (joint_1 … joint_n), ``mask`` (mask_vx …
            mask_g), and every other column alone, by its name. A demonstration takes its
            fields from them without stacking columns again.
    """

    source: str
    meta: dict[str, str]
    meta_lines: dict[str, int]
    header: list[str]
    header_line: int
    columns: dict[str, NDArray[np.float64]]
    blocks: dict[str, NDArray[np.float64]]

    def line_of(self, row: int) -> int | None:
        """1-based line of data row ``row``, blank and comment lines skipped as the parser does.

        Only computed on error paths, by reading the file again.
        """
        with _open(self.source) as f:
            for lineno, text in enumerate(f, start=1):
                if lineno <= self.header_line or not text.strip() or \
                        text.lstrip().startswith("#"):
                    continue
                if row == 0:
                    return lineno
                row -= 1
        return None

    def error(self, name: str, row: int | None, found: str, expected: str) -> BadDemonstration:
        """A located :class:`BadDemonstration` for ``name`` at data row ``row``."""
        line = self.line_of(row) if row is not None else self.header_line
        return BadDemonstration(name, row, found, expected, self.source, line)


def _open(path: str | Path) -> IO[str]:
    return open(path, encoding="utf-8-sig", newline="")


class _Preamble(NamedTuple):
    """What precedes a CSV file's rows.

    Attributes:
        meta: Metadata values by key.
        meta_lines: 1-based line of each metadata key.
        header: Column names in file order.
        header_line: 1-based line of the header row.
        rows_at: Offset of the first row after the header in the decoded text's UTF-8 bytes
            [bytes], a byte-order mark not counted.
    """

    meta: dict[str, str]
    meta_lines: dict[str, int]
    header: list[str]
    header_line: int
    rows_at: int


def _read_preamble(f: IO[str], source: str) -> _Preamble:
    meta: dict[str, str] = {}
    meta_lines: dict[str, int] = {}
    unknown: list[str] = []
    duplicate: list[str] = []
    lineno = 0
    rows_at = 0
    for lineno, text in enumerate(iter(f.readline, ""), start=1):
        rows_at += len(text.encode("utf-8"))  # newline="" keeps each line's own ending
        stripped = text.strip()
        if not stripped:
            continue
        if not stripped.startswith("#"):
            break
        m = _META_LINE.match(stripped)
        if m is None:
            continue
        key = m.group("key")
        if key not in META_KEYS:
            unknown.append(key)
            continue
        if key in meta:
            duplicate.append(key)
        meta[key] = m.group("value").strip()
        meta_lines[key] = lineno
    else:
        raise BadDemonstration("header", None, "no header row", "a header row naming the "
                               f"columns {', '.join(REQUIRED)}", source)
    if unknown:
        warnings.warn(f"{source}: ignoring unknown metadata keys {_listed(unknown)}; known are "
                      f"{', '.join(META_KEYS)}", MetadataWarning, stacklevel=4)
    if duplicate:
        warnings.warn(f"{source}: metadata keys given more than once {_listed(duplicate)}; the "
                      "last one counts", MetadataWarning, stacklevel=4)
    header = [h.strip() for h in next(csv.reader([text]))]
    return _Preamble(meta, meta_lines, header, lineno, rows_at)


def _check_header(header: list[str], source: str, line: int, required: tuple[str, ...]
                  ) -> tuple[list[int], bool]:
    if len(set(header)) != len(header):
        dup = sorted({h for h in header if header.count(h) > 1})
        raise BadDemonstration("header", None, f"duplicate columns {_listed(dup)}",
                               "unique names", source, line)
    missing = [c for c in required if c not in header]
    if missing:
        raise BadDemonstration(
            missing[0], None, f"no column '{missing[0]}' (missing: {', '.join(missing)})",
            f"the columns {', '.join(required)}", source, line,
        )
    misnumbered = [h for h in header if _JOINT_LIKE.match(h) and not _JOINT.match(h)]
    if misnumbered:
        raise BadDemonstration(
            misnumbered[0], None, f"the column {misnumbered[0]!r}",
            "joint columns joint_1 … joint_n, numbered from 1 without leading zeros", source,
            line)
    joint_ids = sorted(int(m.group(1)) for h in header if (m := _JOINT.match(h)))
    if joint_ids and joint_ids != list(range(1, len(joint_ids) + 1)):
        raise BadDemonstration(
            "joint columns", None, f"joint_{_listed([str(i) for i in joint_ids])}",
            "joint_1 … joint_n without gaps", source, line,
        )
    mask_present = [c for c in MASK_COLUMNS if c in header]
    if mask_present and len(mask_present) != len(MASK_COLUMNS):
        absent = [c for c in MASK_COLUMNS if c not in header]
        raise BadDemonstration(
            absent[0], None, f"only some mask columns (missing {', '.join(absent)})",
            "all of mask_vx … mask_g or none", source, line,
        )
    return joint_ids, bool(mask_present)


def _known_columns(header: list[str], joint_ids: list[int]) -> set[str]:
    known = set(REQUIRED) | {"clearance"} | set(MASK_COLUMNS)
    return known | {f"joint_{i}" for i in joint_ids}


def _groups(header: list[str], known: set[str], joint_ids: list[int]) -> dict[str, list[int]]:
    """The header indices of each block of :attr:`CsvTable.blocks`, in file order."""
    sets = {"position": ("x", "y", "z"), "orientation": ("qx", "qy", "qz", "qw"),
            "joints": tuple(f"joint_{i}" for i in joint_ids), "mask": MASK_COLUMNS}
    groups = {name: [header.index(c) for c in cols] for name, cols in sets.items()
              if cols and all(c in header for c in cols)}
    grouped = {j for idx in groups.values() for j in idx}
    singles = {h: [j] for j, h in enumerate(header) if h in known and j not in grouped}
    return singles | groups


def _parse_arrow(path: str, rows_at: int, n_fields: int, groups: dict[str, list[int]]
                 ) -> dict[str, NDArray[np.float64]] | None:
    r"""The blocks of the rows from ``rows_at`` on, through Arrow's CSV reader.

    ``groups`` gives the header indices of each block's columns (see :func:`_groups`).

    Every field must be a number: no quotes (a quote is text), no nulls, no comments, each
    row ``n_fields`` long; lines end in ``\n``, ``\r\n`` or ``\r`` as for Python, empty
    lines are skipped. Returns None when Arrow refuses the file or a known column holds a
    NaN (Arrow also reads ``nan(…)``, which ``float()`` refuses): the row-by-row parser then
    reads it or names what is wrong. What Arrow accepts, ``float()`` reads as the same
    float64 (both round correctly; tests/io/test_csv_format.py compares them).
    """
    import pyarrow as pa
    import pyarrow.csv as pacsv

    names = [str(j) for j in range(n_fields)]
    try:
        with pa.OSFile(path) as src:
            if src.read(len(codecs.BOM_UTF8)) == codecs.BOM_UTF8:  # utf-8-sig dropped it
                rows_at += len(codecs.BOM_UTF8)
            if rows_at >= src.size():
                return None  # Arrow calls an empty input an error; the slow path is quick
            src.seek(rows_at)
            table = pacsv.read_csv(
                src,
                read_options=pacsv.ReadOptions(column_names=names, block_size=_READ_BLOCK),
                parse_options=pacsv.ParseOptions(delimiter=",", quote_char=False,
                                                 escape_char=False, ignore_empty_lines=True),
                convert_options=pacsv.ConvertOptions(
                    column_types=dict.fromkeys(names, pa.float64()), null_values=[],
                    strings_can_be_null=False, quoted_strings_can_be_null=False),
            )
    except (pa.ArrowException, OSError):
        return None
    n = table.num_rows
    chunked = table.columns
    del table
    out = {}
    # Arrow's allocator keeps what it frees, where numpy's allocations (the next block, the
    # demonstration's copies) cannot reuse it: each block's columns are handed back to the
    # system as soon as they are copied. This lowers the peak of an hour's load of 18 columns
    # from 208 to 131 MB (pyarrow's own libraries aside) and costs a few µs each.
    for name, idx in groups.items():
        block = np.empty((n, len(idx)), dtype=np.float64)  # numpy's own, writeable
        for k, j in enumerate(idx):
            at = 0
            for chunk in chunked[j].chunks:
                block[at:at + len(chunk), k] = chunk.to_numpy(zero_copy_only=True)
                at += len(chunk)
            chunked[j] = None
        pa.default_memory_pool().release_unused()
        if np.isnan(block).any():
            return None
        out[name] = block
    return out


def _parse_slow(path: str, header: list[str], header_line: int, wanted: list[int]
                ) -> list[NDArray[np.float64]]:
    """The ``wanted`` columns, row by row, for files Arrow's reader refused.

    Non-numeric text in ignored columns is allowed; a wrong number of fields or a non-number
    in a used column is named.
    """
    import array

    out = [array.array("d") for _ in wanted]
    row = 0
    with _open(path) as f:
        lines = itertools.islice(f, header_line, None)
        numbered = ((header_line + 1 + k, text) for k, text in enumerate(lines))
        data = ((n, t) for n, t in numbered if t.strip() and not t.lstrip().startswith("#"))
        for lineno, text in data:
            fields = next(csv.reader([text]))
            if len(fields) != len(header):
                raise BadDemonstration("row", row, f"{len(fields)} fields",
                                       f"{len(header)} fields as in the header", path, lineno)
            for arr, j in zip(out, wanted):
                try:
                    if "_" in fields[j]:  # Python's float() takes 1_000; a CSV number does not
                        raise ValueError(fields[j])
                    arr.append(float(fields[j]))
                except ValueError:
                    raise BadDemonstration(header[j], row, repr(fields[j]), "a number", path,
                                           lineno) from None
            row += 1
    return [np.frombuffer(a, dtype=np.float64) for a in out]


def read_table(path: str | Path, required: tuple[str, ...] = REQUIRED) -> CsvTable:
    """Read a CSV file's metadata and known numeric columns (format in the module docstring).

    Args:
        path: The file.
        required: Columns that must be present (the pose columns suffice for a feasibility
            check; lifting needs gripper and mode too).

    Raises:
        BadDemonstration: unreadable file, missing header or column, a row with another
            number of fields, a non-number; naming the file, column, row and line.
    """
    source = str(path)
    try:
        with _open(path) as f:
            meta, meta_lines, header, header_line, rows_at = _read_preamble(f, source)
        joint_ids, _ = _check_header(header, source, header_line, required)
    except (OSError, UnicodeDecodeError) as err:
        raise BadDemonstration("file", None, f"unreadable file ({err})", "a UTF-8 CSV file",
                               source) from err
    except csv.Error as err:
        raise BadDemonstration("file", None, f"malformed CSV ({err})", "a CSV file",
                               source) from err
    known = _known_columns(header, joint_ids)
    ignored = [h for h in header if h not in known]
    if ignored:
        names = [h if h.strip() and h == h.strip() else repr(h) for h in ignored]
        warnings.warn(f"{source}: ignoring unknown columns {_listed(names)}",
                      IgnoredColumnsWarning, stacklevel=3)
    wanted = [j for j, h in enumerate(header) if h in known]
    groups = _groups(header, known, joint_ids)
    blocks = _parse_arrow(source, rows_at, len(header), groups)
    if blocks is None:
        try:
            data = _parse_slow(source, header, header_line, wanted)
        except (OSError, UnicodeDecodeError, csv.Error) as err:
            raise BadDemonstration("file", None, f"unreadable file ({err})", "a UTF-8 CSV file",
                                   source) from err
        by_index = dict(zip(wanted, data))
        blocks = {name: np.stack([by_index[j] for j in idx], axis=1)
                  for name, idx in groups.items()}
        del data, by_index
    at = {j: (name, k) for name, idx in groups.items() for k, j in enumerate(idx)}
    columns = {header[j]: blocks[at[j][0]][:, at[j][1]] for j in wanted}  # views
    table = CsvTable(source, meta, meta_lines, header, header_line, columns, blocks)
    for name, values in columns.items():
        # Clearance may be +inf (no obstacle in range); every other column must be finite.
        bad = np.isnan(values) if name == "clearance" else ~np.isfinite(values)
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            raise table.error(name, row, plain(values[row]), "a finite number"
                              if name != "clearance" else "a distance [m] or inf")
    for block in blocks.values():  # read-only: the demonstration takes them without a copy
        block.flags.writeable = False
    return table


def table_interface(table: CsvTable, interface: str | Interface | None) -> Interface:
    """The interface: the caller's, else the file's ``# interface:`` line (as data)."""
    if interface is not None:
        return load_interface(interface)
    value = table.meta.get("interface")
    if value is None:
        raise BadDemonstration(
            "interface", None, "no '# interface:' line and no interface given",
            "an interface (pass interface= or --interface)", table.source,
        )
    try:
        return interface_from_metadata(value, table.source)
    except (UnknownInterface, BadInterfaceFile) as err:
        raise BadInput(f"{table.source}: line {table.meta_lines['interface']}: "
                       f"'# interface: {_clip(value)}': {err}") from None


def _clip(text: str, at: int = 80) -> str:
    return text if len(text) <= at else text[:at] + "…"


def read_csv(path: str | Path, interface: str | Interface | None = None) -> Demonstration:
    """Read a demonstration CSV file (format in this module's docstring).

    Args:
        path: The file.
        interface: Interface the demonstration was recorded with; overrides the file's
            ``# interface:`` line. Required when the file has none.

    Raises:
        BadDemonstration: a column is missing or a value is invalid; the message names the
            file, the column and the first bad row and line.
    """
    demo = _demonstration(read_table(path), interface)
    _release_freed()
    return demo


def read_csv_trajectory(path: str | Path, interface: str | Interface | None = None,
                        keep_all: bool = False) -> Demonstration | PoseTrajectory:
    """Read any pose trajectory: a demonstration when the file has one, else its poses.

    Args:
        path: The file; the columns ``time, x, y, z, qx, qy, qz, qw`` are enough.
        interface: Overrides the file's ``# interface:`` line.
        keep_all: Refuse (rather than drop) gripper and mode columns that come without an
            interface, for a caller that writes the trajectory back.
    """
    trajectory = _trajectory(read_table(path, POSE), interface, keep_all)
    _release_freed()
    return trajectory


def _trajectory(table: CsvTable, interface: str | Interface | None, keep_all: bool
                ) -> Demonstration | PoseTrajectory:
    """:func:`read_csv_trajectory` of a table read."""
    lifts = "gripper" in table.columns and "mode" in table.columns
    if lifts and (interface is not None or "interface" in table.meta or keep_all):
        return _demonstration(table, interface)
    try:
        return PoseTrajectory(**_pose_fields(table))
    except BadDemonstration as err:
        raise table.error(err.field, err.row, err.found, err.expected) from None


def _release_freed() -> None:
    """Hand what a read freed back to the system, once the table it read is gone.

    Arrow's reader threads free their text blocks into their own allocator arenas, and the
    trajectory's copies free the table's single columns; glibc keeps those pages for the
    process unless asked to return them, which Arrow's system pool does on ``release_unused``
    (``malloc_trim`` where the C library is glibc). An hour's load then holds 5-6 MB less
    (eight fresh processes each way), and never the 11 MB more that one in eight kept without
    it: a floor under every command that reads a CSV, ``check`` and ``reconstruct`` alike.
    """
    import pyarrow as pa

    pa.system_memory_pool().release_unused()


def _pose_fields(table: CsvTable) -> dict[str, Any]:
    """The fields a :class:`PoseTrajectory` and a :class:`Demonstration` share."""
    cols = table.columns
    return {
        "time": cols["time"],
        "position": table.blocks["position"],
        "orientation": table.blocks["orientation"],
        "clearance": cols.get("clearance"),
        "joints": table.blocks.get("joints"),
        "robot": table.meta.get("robot") or None,
        "source": table.source,
    }


def _demonstration(table: CsvTable, interface: str | Interface | None) -> Demonstration:
    missing = [c for c in REQUIRED if c not in table.columns]
    if missing:
        raise BadDemonstration(
            missing[0], None, f"no column '{missing[0]}' (missing: {', '.join(missing)})",
            f"the columns {', '.join(REQUIRED)}", table.source, table.header_line,
        )
    iface = table_interface(table, interface)
    cols = table.columns
    try:
        mask = table.blocks.get("mask")
        return Demonstration(gripper=cols["gripper"], mode=cols["mode"], interface=iface,
                             mask=mask,  # type: ignore[arg-type]
                             task=table.meta.get("task") or None,
                             scene=table.meta.get("scene") or None, **_pose_fields(table))
    except BadDemonstration as err:
        raise table.error(err.field, err.row, err.found, err.expected) from None


def interface_metadata(interface: Interface) -> str:
    """How an interface is recorded in a file.

    Its name when built in, else its definition inline, so the file reads back where the
    interface's TOML file is not.
    """
    if interface.is_builtin:
        return interface.name
    return json.dumps(interface.to_dict(), separators=(", ", ": "))


def _floats(block: list[NDArray[Any]]) -> Any:
    r"""One block of rows as CSV text (a ``pyarrow.Buffer``): ``block`` holds its columns.

    Each float64 in its shortest round-trip form (double-conversion's, as Arrow writes it),
    each integer column as integers; ``,`` between fields, ``\n`` after each row, no quotes.
    Arrow releases the GIL, so blocks format in parallel. (tests/test_data_safety.py replaces
    this function to stop a write halfway.)
    """
    import pyarrow as pa
    import pyarrow.csv as pacsv

    # The system allocator takes back each block's buffers as it is written, where Arrow's
    # default one keeps them: `reconstruct` of an hour of 10 columns peaks 10 MB lower.
    pool = pa.system_memory_pool()
    batch = pa.record_batch([pa.array(a, memory_pool=pool) for a in block],
                            names=[str(j) for j in range(len(block))])
    sink = pa.BufferOutputStream(memory_pool=pool)
    pacsv.write_csv(batch, sink, pacsv.WriteOptions(
        include_header=False, batch_size=len(block[0]) or 1, delimiter=",", eol="\n",
        quoting_style="none"), memory_pool=pool)
    return sink.getvalue()


def _write_rows(handle: IO[bytes], columns: list[NDArray[Any]], n: int) -> None:
    """Write rows 0 … ``n`` - 1 of ``columns`` to ``handle``, block by block, in order.

    A few blocks are formatted at once by a thread pool as large as Arrow's (its
    ``cpu_count()``), so memory stays bounded: at most one block per thread waits. A block has
    :data:`_WRITE_CHUNK` rows, or fewer so as to hold at most :data:`_WRITE_VALUES` values.
    """
    from concurrent.futures import Future, ThreadPoolExecutor

    import pyarrow as pa

    threads = max(1, min(pa.cpu_count(), _WRITE_THREADS_AT_MOST))
    rows = max(1, min(_WRITE_CHUNK, _WRITE_VALUES // max(len(columns), 1)))
    pending: deque[Future[Any]] = deque()
    pool = ThreadPoolExecutor(threads, thread_name_prefix="ifrecon-csv")
    try:
        for start in range(0, n, rows):
            block = [a[start:start + rows] for a in columns]
            pending.append(pool.submit(_floats, block))
            if len(pending) > threads:
                handle.write(pending.popleft().result())
        while pending:
            handle.write(pending.popleft().result())
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def write_csv(demo: Demonstration | PoseTrajectory, path: str | Path) -> None:
    """Write ``demo`` to ``path`` atomically; ``read_csv`` returns it bit for bit.

    Mask columns are written when the demonstration is lifted (some mode is 0) or its mask
    differs from what its modes imply; otherwise the mask follows from the modes. A
    :class:`~ifrecon.core.trajectory.PoseTrajectory` is written as its pose columns (and
    clearance and joints). Rows are formatted a block at a time (module docstring), so
    memory stays bounded for long recordings.
    """
    with atomic_write(path, "wb") as handle:
        write_csv_to(demo, handle)


def csv_bytes(demo: Demonstration | PoseTrajectory) -> bytes:
    """The bytes :func:`write_csv` writes of ``demo``, in memory (the service's answer)."""
    buffer = io.BytesIO()
    write_csv_to(demo, buffer)
    return buffer.getvalue()


def write_csv_to(demo: Demonstration | PoseTrajectory, handle: IO[bytes]) -> None:
    """Write ``demo`` as CSV to an open binary ``handle`` (what :func:`write_csv` writes)."""
    full = isinstance(demo, Demonstration)
    header = list(REQUIRED if full else POSE)
    columns: list[NDArray[Any]] = [demo.time]
    columns += [demo.position[:, i] for i in range(3)]
    columns += [demo.orientation[:, i] for i in range(4)]
    if isinstance(demo, Demonstration):
        columns += [demo.gripper, demo.mode.astype(np.int64, copy=False)]
    if demo.clearance is not None:
        header.append("clearance")
        columns.append(demo.clearance)
    if demo.joints is not None:
        for j in range(demo.joints.shape[1]):
            header.append(f"joint_{j + 1}")
            columns.append(demo.joints[:, j])
    if isinstance(demo, Demonstration) and (
            demo.is_lifted or not np.array_equal(demo.interface.mask(demo.mode), demo.mask)):
        header += MASK_COLUMNS
        columns += [demo.mask[:, i].view(np.uint8) for i in range(len(DIMENSIONS))]
    preamble = [f"# generator: {GENERATOR}\n"]
    if isinstance(demo, Demonstration):
        preamble.append(f"# interface: {interface_metadata(demo.interface)}\n")
    if demo.robot:
        preamble.append(f"# robot: {demo.robot}\n")
    if isinstance(demo, Demonstration) and demo.task:
        preamble.append(f"# task: {demo.task}\n")
    if isinstance(demo, Demonstration) and demo.scene:
        preamble.append(f"# scene: {demo.scene}\n")
    preamble.append(",".join(header) + "\n")
    handle.write("".join(preamble).encode("utf-8"))
    _write_rows(handle, columns, len(demo))

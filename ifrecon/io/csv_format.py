"""CSV demonstration files.

Layout: optional metadata comment lines ``# key: value`` (keys ``interface``, ``robot``,
``source``, ``generator``), then a header row, then one row per sample. Column order is free.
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
written back. Numbers are written with Python's shortest round-trip representation, so
``save`` then ``load`` returns bit-identical arrays. Reading streams the file through
numpy's C parser: the peak memory is about the size of the file's numbers as float64 plus
one copy, well under 3× the file's size.
"""

from __future__ import annotations

import csv
import itertools
import json
import re
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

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
META_KEYS = ("interface", "robot", "source", "generator")
_META_LINE = re.compile(r"#\s*(?P<key>[A-Za-z][A-Za-z0-9_-]*)\s*:(?P<value>.*)$")
_JOINT = re.compile(r"joint_([1-9]\d*)$")
_JOINT_LIKE = re.compile(r"joint_\d+$")  # joint_0, joint_01: meant as joints, misnumbered
_LIST_AT_MOST = 8
_WRITE_CHUNK = 8192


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
        columns: Each known column as float64 (N,).
    """

    source: str
    meta: dict[str, str]
    meta_lines: dict[str, int]
    header: list[str]
    header_line: int
    columns: dict[str, NDArray[np.float64]]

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


def _read_preamble(f: IO[str], source: str) -> tuple[dict[str, str], dict[str, int], list[str],
                                                      int]:
    meta: dict[str, str] = {}
    meta_lines: dict[str, int] = {}
    unknown: list[str] = []
    duplicate: list[str] = []
    lineno = 0
    for lineno, text in enumerate(iter(f.readline, ""), start=1):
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
    return meta, meta_lines, header, lineno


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


def _parse_fast(f: IO[str], n_fields: int) -> NDArray[np.float64] | None:
    """All columns through numpy's C parser.

    Returns None when some field is not a number or a row has another number of fields: the
    slow path then finds and names it.
    """
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # "input contained no data"
            # no comments and no quotes here: numpy would cut a row at an inline '#' and join
            # lines inside quotes, which the row-by-row reader does not; such files go there
            data = np.loadtxt(f, delimiter=",", dtype=np.float64, ndmin=2, comments=None)
    except ValueError:
        return None
    if data.shape[0] and data.shape[1] != n_fields:
        return None
    return data.reshape(-1, n_fields)


def _parse_slow(path: str, header: list[str], header_line: int, wanted: list[int]
                ) -> NDArray[np.float64]:
    """Row by row, for files the fast parser refused.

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
    return np.stack([np.frombuffer(a, dtype=np.float64) for a in out], axis=1) if out \
        else np.zeros((row, 0))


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
            meta, meta_lines, header, header_line = _read_preamble(f, source)
            joint_ids, _ = _check_header(header, source, header_line, required)
            data = _parse_fast(f, len(header))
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
    if data is None:
        try:
            data = _parse_slow(source, header, header_line, wanted)
        except (OSError, UnicodeDecodeError, csv.Error) as err:
            raise BadDemonstration("file", None, f"unreadable file ({err})", "a UTF-8 CSV file",
                                   source) from err
        wanted_pos = list(range(len(wanted)))
    else:
        wanted_pos = wanted
    columns = {header[j]: data[:, p] for j, p in zip(wanted, wanted_pos)}  # views, no copy
    del data
    table = CsvTable(source, meta, meta_lines, header, header_line, columns)
    for name, values in columns.items():
        # Clearance may be +inf (no obstacle in range); every other column must be finite.
        bad = np.isnan(values) if name == "clearance" else ~np.isfinite(values)
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            raise table.error(name, row, plain(values[row]), "a finite number"
                              if name != "clearance" else "a distance [m] or inf")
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
    return _demonstration(read_table(path), interface)


def read_csv_trajectory(path: str | Path, interface: str | Interface | None = None,
                        keep_all: bool = False) -> Demonstration | PoseTrajectory:
    """Read any pose trajectory: a demonstration when the file has one, else its poses.

    Args:
        path: The file; the columns ``time, x, y, z, qx, qy, qz, qw`` are enough.
        interface: Overrides the file's ``# interface:`` line.
        keep_all: Refuse (rather than drop) gripper and mode columns that come without an
            interface, for a caller that writes the trajectory back.
    """
    table = read_table(path, POSE)
    lifts = "gripper" in table.columns and "mode" in table.columns
    if lifts and (interface is not None or "interface" in table.meta or keep_all):
        return _demonstration(table, interface)
    try:
        return PoseTrajectory(**_pose_fields(table))
    except BadDemonstration as err:
        raise table.error(err.field, err.row, err.found, err.expected) from None


def _pose_fields(table: CsvTable) -> dict[str, Any]:
    """The fields a :class:`PoseTrajectory` and a :class:`Demonstration` share."""
    cols = table.columns
    ids = sorted(int(m.group(1)) for h in cols if (m := _JOINT.match(h)))
    return {
        "time": cols["time"],
        "position": np.stack([cols[c] for c in ("x", "y", "z")], axis=1),
        "orientation": np.stack([cols[c] for c in ("qx", "qy", "qz", "qw")], axis=1),
        "clearance": cols.get("clearance"),
        "joints": np.stack([cols[f"joint_{i}"] for i in ids], axis=1) if ids else None,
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
        mask = (np.stack([cols[c] for c in MASK_COLUMNS], axis=1)
                if MASK_COLUMNS[0] in cols else None)
        return Demonstration(gripper=cols["gripper"], mode=cols["mode"], interface=iface,
                             mask=mask, **_pose_fields(table))  # type: ignore[arg-type]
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


def _floats(a: NDArray[np.float64]) -> list[str]:
    return [repr(v) for v in a.tolist()]


def write_csv(demo: Demonstration | PoseTrajectory, path: str | Path) -> None:
    """Write ``demo`` to ``path`` atomically; ``read_csv`` returns it bit for bit.

    Mask columns are written when the demonstration is lifted (some mode is 0) or its mask
    differs from what its modes imply; otherwise the mask follows from the modes. A
    :class:`~ifrecon.core.trajectory.PoseTrajectory` is written as its pose columns (and
    clearance and joints). Rows are formatted a block at a time, so memory stays bounded for
    long recordings.
    """
    full = isinstance(demo, Demonstration)
    header = list(REQUIRED if full else POSE)
    arrays: list[tuple[NDArray[np.float64], bool]] = [(demo.time, False)]
    arrays += [(demo.position[:, i], False) for i in range(3)]
    arrays += [(demo.orientation[:, i], False) for i in range(4)]
    if isinstance(demo, Demonstration):
        arrays += [(demo.gripper, False), (demo.mode, True)]
    if demo.clearance is not None:
        header.append("clearance")
        arrays.append((demo.clearance, False))
    if demo.joints is not None:
        for j in range(demo.joints.shape[1]):
            header.append(f"joint_{j + 1}")
            arrays.append((demo.joints[:, j], False))
    if isinstance(demo, Demonstration) and (
            demo.is_lifted or not np.array_equal(demo.interface.mask(demo.mode), demo.mask)):
        header += MASK_COLUMNS
        arrays += [(demo.mask[:, i].astype(np.int64), True) for i in range(len(DIMENSIONS))]
    with atomic_write(path) as handle:
        handle.write(f"# generator: {GENERATOR}\n")
        if isinstance(demo, Demonstration):
            handle.write(f"# interface: {interface_metadata(demo.interface)}\n")
        if demo.robot:
            handle.write(f"# robot: {demo.robot}\n")
        handle.write(",".join(header) + "\n")
        for start in range(0, len(demo), _WRITE_CHUNK):
            block = slice(start, start + _WRITE_CHUNK)
            cols = [[str(v) for v in a[block].tolist()] if integer else _floats(a[block])
                    for a, integer in arrays]
            handle.writelines(",".join(row) + "\n" for row in zip(*cols))

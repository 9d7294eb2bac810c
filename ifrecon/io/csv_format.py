"""CSV demonstration files.

Layout: optional metadata comment lines ``# key: value`` (keys ``interface``, ``robot``,
``source``), then a header row, then one row per sample. Column order is free.

=================  ========  ==========================================================
column             unit      meaning
=================  ========  ==========================================================
time               s         sample time, strictly increasing (required)
x, y, z            m         tool position in the robot base frame (required)
qx, qy, qz, qw     —         tool orientation, unit quaternion, scalar last (required)
gripper            —         gripper command in [0, 1], 0 open (required)
mode               —         1-based control mode; 0 in a lifted sample (required)
clearance          m         distance to the nearest obstacle (optional)
joint_1 … joint_n  rad       joint angles, numbered from 1 without gaps (optional)
mask_vx … mask_g   0/1       control-mode mask, all seven or none (optional; required
                             where mode is 0, i.e. in a lifted demonstration)
=================  ========  ==========================================================

Unknown columns are ignored with an :class:`IgnoredColumnsWarning` naming them; they are not
written back. Numbers are written with Python's shortest round-trip representation, so
``save`` then ``load`` returns bit-identical arrays.
"""

from __future__ import annotations

import csv
import io
import re
import warnings
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ifrecon.demonstration import Demonstration
from ifrecon.exceptions import BadDemonstration
from ifrecon.interface import DIMENSIONS, Interface, load_interface
from ifrecon.io.atomic import atomic_write

REQUIRED = ("time", "x", "y", "z", "qx", "qy", "qz", "qw", "gripper", "mode")
MASK_COLUMNS = tuple(f"mask_{d}" for d in DIMENSIONS)
META_KEYS = ("interface", "robot", "source")
_JOINT = re.compile(r"joint_(\d+)$")


class IgnoredColumnsWarning(UserWarning):
    """A CSV file had columns that ifrecon does not know; they were ignored."""


def _column(
    name: str, values: list[str], source: str, first_line: int
) -> NDArray[np.float64]:
    try:
        out = np.array(values, dtype=np.float64)
    except ValueError:
        for row, text in enumerate(values):
            try:
                float(text)
            except ValueError:
                raise BadDemonstration(
                    name, row, f"{text!r}", "a number", source, first_line + row
                ) from None
        raise
    # Clearance may be +inf (no obstacle in range); every other column must be finite.
    bad = np.isnan(out) if name == "clearance" else ~np.isfinite(out)
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise BadDemonstration(name, row, values[row], "a finite number", source,
                               first_line + row)
    return out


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
    source = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise BadDemonstration("file", None, f"unreadable file ({err})", "a UTF-8 CSV file",
                               source) from err
    lines = text.splitlines()
    meta: dict[str, str] = {}
    start = 0
    while start < len(lines) and (lines[start].startswith("#") or not lines[start].strip()):
        key, sep, value = lines[start].lstrip("#").partition(":")
        if sep and key.strip() in META_KEYS:
            meta[key.strip()] = value.strip()
        start += 1
    reader = csv.reader(io.StringIO("\n".join(lines[start:])))
    try:
        header = [h.strip() for h in next(reader)]
    except StopIteration:
        raise BadDemonstration("header", None, "an empty file", "a header row", source) from None
    rows = list(reader)
    header_line = start + 1
    first_line = header_line + 1
    for k, row in enumerate(rows):
        if len(row) != len(header):
            raise BadDemonstration(
                "row", k, f"{len(row)} fields", f"{len(header)} fields as in the header",
                source, first_line + k,
            )
    if len(set(header)) != len(header):
        dup = sorted({h for h in header if header.count(h) > 1})
        raise BadDemonstration("header", None, f"duplicate columns {dup}", "unique names",
                               source, header_line)
    missing = [c for c in REQUIRED if c not in header]
    if missing:
        raise BadDemonstration(
            missing[0], None, f"no column '{missing[0]}' (missing: {', '.join(missing)})",
            f"the columns {', '.join(REQUIRED)}", source, header_line,
        )
    columns = {name: [row[i] for row in rows] for i, name in enumerate(header)}

    def col(name: str) -> NDArray[np.float64]:
        return _column(name, columns[name], source, first_line)

    joint_ids = sorted(int(m.group(1)) for h in header if (m := _JOINT.match(h)))
    if joint_ids and joint_ids != list(range(1, len(joint_ids) + 1)):
        raise BadDemonstration(
            "joint columns", None, f"joint_{joint_ids}", "joint_1 … joint_n without gaps",
            source, header_line,
        )
    mask_present = [c for c in MASK_COLUMNS if c in header]
    if mask_present and len(mask_present) != len(MASK_COLUMNS):
        absent = [c for c in MASK_COLUMNS if c not in header]
        raise BadDemonstration(
            absent[0], None, f"only some mask columns (missing {', '.join(absent)})",
            "all of mask_vx … mask_g or none", source, header_line,
        )
    known = set(REQUIRED) | {"clearance"} | set(MASK_COLUMNS)
    known |= {f"joint_{i}" for i in joint_ids}
    ignored = [h for h in header if h not in known]
    if ignored:
        warnings.warn(
            f"{source}: ignoring unknown columns {ignored}", IgnoredColumnsWarning, stacklevel=2
        )

    iface_spec = interface if interface is not None else meta.get("interface")
    if iface_spec is None:
        raise BadDemonstration(
            "interface", None, "no '# interface:' line and no interface given",
            "an interface (pass interface= or --interface)", source,
        )
    iface = load_interface(iface_spec)
    try:
        mask = (
            np.stack([col(c) for c in MASK_COLUMNS], axis=1) if mask_present else None
        )
        return Demonstration(
            time=col("time"),
            position=np.stack([col(c) for c in ("x", "y", "z")], axis=1),
            orientation=np.stack([col(c) for c in ("qx", "qy", "qz", "qw")], axis=1),
            gripper=col("gripper"),
            mode=col("mode"),
            interface=iface,
            mask=mask,  # type: ignore[arg-type]
            clearance=col("clearance") if "clearance" in header else None,
            joints=(
                np.stack([col(f"joint_{i}") for i in joint_ids], axis=1) if joint_ids else None
            ),
            robot=meta.get("robot") or None,
            source=source,
        )
    except BadDemonstration as err:
        line = first_line + err.row if err.row is not None else None
        raise err.located(source, line) from None


def write_csv(demo: Demonstration, path: str | Path) -> None:
    """Write ``demo`` to ``path`` atomically; ``read_csv`` returns it bit for bit.

    Mask columns are written when the demonstration is lifted (some mode is 0) or its mask
    differs from what its modes imply; otherwise the mask follows from the modes.
    """
    n = len(demo)
    header = list(REQUIRED)
    cols: list[list[str]] = []

    def floats(a: NDArray[np.float64]) -> list[str]:
        return [repr(v) for v in a.tolist()]

    cols.append(floats(demo.time))
    cols += [floats(demo.position[:, i]) for i in range(3)]
    cols += [floats(demo.orientation[:, i]) for i in range(4)]
    cols.append(floats(demo.gripper))
    cols.append([str(v) for v in demo.mode.tolist()])
    if demo.clearance is not None:
        header.append("clearance")
        cols.append(floats(demo.clearance))
    if demo.joints is not None:
        for j in range(demo.joints.shape[1]):
            header.append(f"joint_{j + 1}")
            cols.append(floats(demo.joints[:, j]))
    implied = demo.interface.mask(np.maximum(demo.mode, 0))
    if demo.is_lifted or not np.array_equal(implied, demo.mask):
        header += MASK_COLUMNS
        cols += [[str(int(v)) for v in demo.mask[:, i]] for i in range(len(DIMENSIONS))]
    with atomic_write(path) as handle:
        handle.write(f"# interface: {demo.interface.name}\n")
        if demo.robot:
            handle.write(f"# robot: {demo.robot}\n")
        handle.write(",".join(header) + "\n")
        for k in range(n):
            handle.write(",".join(c[k] for c in cols) + "\n")

"""Fuzz the readers through the command line (issue 12).

Hypothesis writes malformed CSV, NPZ and interface TOML files, each derived from a valid file
that ``ifrecon.save`` wrote, so that the damage reaches deep into the parsers. For every case
``ifrecon metrics`` and ``ifrecon reconstruct`` run in-process and must: exit 2 (or 0 when the
file is in fact still valid, i.e. ``ifrecon.load`` accepts it; then the output is written and
loads), never 1; print no traceback and no internal error; name the file in the message; leave
no output and no temporary after a failure; and leave every input byte for byte unchanged.

Each case carries a verdict. ``BAD``: the mutation certainly makes the input invalid (the
README's formats say so), so ``load`` must refuse it too. ``GOOD``: it certainly keeps the input
valid (a byte-order mark, unknown columns, another column order...), so ``load`` must accept
it and both commands succeed. ``MAYBE``: only ``load`` can tell (a truncation, flipped bytes).

The strategies are deliberately strict and are meant to find bugs: a failure here is a bug in
ifrecon (or in a verdict), never a reason to loosen an assertion.

Layout: ``check_case`` (the promises above); CSV cases (``CsvDoc``: cosmetic ``c_*`` mutations
that keep a file valid, semantic ``m_*`` ones, one per case, or several in the "chaos"
test); NPZ cases (``NpzDoc``: cosmetic ``n_*``, semantic ``p_*``, zip-header and byte edits);
interface TOML files for ``--interface`` (``toml_mutations``, also used for a TOML file that a
CSV's ``# interface:`` line or an NPZ's meta names); the issue's listed cases as explicit
``*_EXAMPLES`` (each checked by a ``test_listed_*`` test that reports every failing one); a
pickle that must never run; and the real console entry point in subprocesses.
"""

from __future__ import annotations

import contextlib
import functools
import io
import json
import os
import pickle
import re
import struct
import subprocess
import sys
import tempfile
import warnings
import zipfile
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from ifrecon import Demonstration, load, save
from ifrecon.cli import main
from ifrecon.core.interface import DIMENSIONS, SIP_PUFF, Interface
from ifrecon.exceptions import BadInput
from tests.conftest import simple_demo

pytestmark = pytest.mark.slow  # hundreds of generated files through the CLI

BAD, GOOD, MAYBE = "bad", "good", "maybe"
ROOT = "{ROOT}"
"""Placeholder for the case's temporary folder (absolute paths inside files and arguments)."""
DEMO_DIR = "in"
TEMPORARY = re.compile(r"\.ifrecon-.*\.(tmp|tmpdir)$")

REQUIRED = ("time", "x", "y", "z", "qx", "qy", "qz", "qw", "gripper", "mode")
MASKS = tuple(f"mask_{d}" for d in DIMENSIONS)
META_KEYS = ("interface", "robot", "source", "generator")
JOINT = re.compile(r"joint_(\d+)$")
INTERFACE_LINE = re.compile(r"#\s*interface\s*:")
NPZ_REQUIRED = ("time", "position", "orientation", "gripper", "mode", "mask", "meta")
NPZ_OPTIONAL = ("clearance", "joints")

FUZZ = settings(
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                           HealthCheck.data_too_large, HealthCheck.filter_too_much],
)


# --------------------------------------------------------------------------------------------
# Valid starting points


CUSTOM = Interface("head-array", (("vx", "vy"), ("vz",), ("wx", "wy", "wz"), ("g",)),
                   cycles=False, frame="tool")


def _rich() -> Demonstration:
    n = 12
    return simple_demo(
        n,
        mode=np.array([1, 1, 2, 2, 3, 3, 4, 5, 6, 7, 7, 1]),
        gripper=np.r_[np.zeros(9), 0.5, 1.0, 1.0],
        clearance=np.r_[0.5, np.inf, np.linspace(0.4, 0.1, n - 2)],
        joints=np.c_[np.linspace(0.0, 0.1, n), np.linspace(0.2, 0.3, n), np.full(n, -0.5)],
        robot="xarm7",
    )


def _lifted() -> Demonstration:
    mode = np.array([1, 1, 0, 0, 0, 2, 2, 3])
    mask = SIP_PUFF.mask(np.maximum(mode, 0)).copy()
    mask[mode == 0] = [True, True, False, False, False, False, False]
    return simple_demo(8, mode=mode, mask=mask)


BASES: dict[str, Callable[[], Demonstration]] = {
    "plain2": lambda: simple_demo(2),
    "plain5": lambda: simple_demo(5),
    "rich": _rich,
    "lifted": _lifted,
    "custom": lambda: simple_demo(10, interface=CUSTOM,
                                  mode=np.array([1, 1, 2, 2, 3, 3, 4, 4, 1, 1])),
}
BASE_NAMES = tuple(BASES)
INTERFACE = {"plain2": SIP_PUFF, "plain5": SIP_PUFF, "rich": SIP_PUFF, "lifted": SIP_PUFF,
             "custom": CUSTOM}
MAX_MODE = {"plain2": 1, "plain5": 1, "rich": 7, "lifted": 3, "custom": 4}


@functools.cache
def base_bytes(kind: str, ext: str) -> bytes:
    """The bytes ``ifrecon.save`` writes for base demonstration ``kind`` as ``ext``."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"demo{ext}"
        save(BASES[kind](), path)
        return path.read_bytes()


def base_arrays(kind: str) -> list[tuple[str, np.ndarray]]:
    """The arrays of the base's NPZ file, in the order ``save`` writes them (copies)."""
    with np.load(io.BytesIO(base_bytes(kind, ".npz")), allow_pickle=False) as z:
        return [(name, np.array(z[name])) for name in z.files]


# --------------------------------------------------------------------------------------------
# Cases and how they are written


def _clip(data: bytes, at: int = 700) -> str:
    return repr(data[:at]) + (f" …(+{len(data) - at} bytes)" if len(data) > at else "")


@dataclass(frozen=True)
class Insert:
    """Insert ``data`` at byte ``pos`` (modulo the length + 1)."""

    pos: int
    data: bytes

    def __call__(self, b: bytes) -> bytes:
        p = self.pos % (len(b) + 1)
        return b[:p] + self.data + b[p:]


@dataclass(frozen=True)
class Truncate:
    """Keep the first ``pos`` bytes (modulo the length, so always strictly shorter)."""

    pos: int

    def __call__(self, b: bytes) -> bytes:
        return b[: self.pos % len(b)] if b else b


@dataclass(frozen=True)
class Flip:
    """XOR the byte at ``pos`` (modulo the length) with ``mask``."""

    pos: int
    mask: int

    def __call__(self, b: bytes) -> bytes:
        if not b:
            return b
        p = self.pos % len(b)
        return b[:p] + bytes([b[p] ^ self.mask]) + b[p + 1:]


@dataclass(frozen=True)
class Replace:
    """Replace every ``old`` with ``new``."""

    old: bytes
    new: bytes

    def __call__(self, b: bytes) -> bytes:
        return b.replace(self.old, self.new)


@dataclass(frozen=True)
class StripEnd:
    """Remove the final line break(s)."""

    def __call__(self, b: bytes) -> bytes:
        return b.rstrip(b"\r\n")


@dataclass(frozen=True)
class Whole:
    """Replace the file by ``data``."""

    data: bytes

    def __call__(self, b: bytes) -> bytes:
        return self.data


@dataclass(frozen=True)
class ZipPatch:
    """Overwrite a field of the ``index``-th central-directory (or local) header of a zip.

    ``offset`` counts from the header's signature; ``fmt`` is the field's struct format.
    ``value`` None ORs ``bits`` into the field instead.
    """

    index: int
    offset: int
    fmt: str
    value: int | None = None
    bits: int = 0
    local: bool = False

    def __call__(self, b: bytes) -> bytes:
        sig = b"PK\x03\x04" if self.local else b"PK\x01\x02"
        starts = [m.start() for m in re.finditer(re.escape(sig), b)]
        if not starts:
            return b
        at = starts[self.index % len(starts)] + self.offset
        size = struct.calcsize(self.fmt)
        if at + size > len(b):
            return b
        old = struct.unpack(self.fmt, b[at:at + size])[0]
        new = old | self.bits if self.value is None else self.value
        return b[:at] + struct.pack(self.fmt, new) + b[at + size:]


@dataclass(frozen=True)
class Payload:
    """A file's bytes: ``build(root)`` then each edit in turn."""

    build: Callable[[str], bytes]
    edits: tuple[Callable[[bytes], bytes], ...] = ()

    def render(self, root: str) -> bytes:
        data = self.build(root)
        for edit in self.edits:
            data = edit(data)
        return data


def fixed(data: bytes | str) -> Payload:
    raw = data.encode("utf-8") if isinstance(data, str) else data
    return Payload(lambda root: raw.replace(ROOT.encode(), root.encode()))


DIRECTORY = Payload(lambda root: b"")
"""A folder rather than a file."""


@dataclass(frozen=True)
class Case:
    """One generated input set and what it should do.

    Attributes:
        label: What was done to the valid file.
        verdict: BAD, GOOD or MAYBE (module docstring).
        files: Relative path → contents; the demonstration is ``target``.
        target: The demonstration file the commands read.
        interface: ``--interface`` argument (``{ROOT}`` for the folder), or None.
        links: Symbolic links to make, relative path → link text.
        blame: Files of which a bad-input message must name one (default: ``target``).
    """

    label: str
    verdict: str
    files: tuple[tuple[str, Payload], ...]
    target: str
    interface: str | None = None
    links: tuple[tuple[str, str], ...] = ()
    blame: tuple[str, ...] = ()

    def __repr__(self) -> str:
        shown = ", ".join(
            f"{name!r}: " + ("<folder>" if p is DIRECTORY else _clip(p.render(ROOT)))
            for name, p in self.files)
        return (f"Case({self.label!r}, verdict={self.verdict}, target={self.target!r}, "
                f"interface={self.interface!r}, links={self.links!r}, files={{{shown}}})")

    def _repr_pretty_(self, p: Any, cycle: bool) -> None:
        p.text(repr(self))  # Hypothesis prints falsifying examples this way


def _materialise(case: Case, root: Path) -> None:
    for rel, payload in case.files:
        path = root / rel
        if payload is DIRECTORY:
            path.mkdir(parents=True, exist_ok=True)
            continue
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(payload.render(str(root)))
    for rel, dest in case.links:
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        os.symlink(dest, root / rel)


def _snapshot(root: Path, skip: Path) -> dict[str, bytes | None]:
    """Every file and folder under ``root`` outside ``skip``: its bytes (None for a folder)."""
    out: dict[str, bytes | None] = {}
    for p in sorted(root.rglob("*")):
        if p == skip or skip in p.parents:
            continue
        if p.is_symlink():
            out[str(p)] = os.readlink(p).encode()
        elif p.is_dir():
            out[str(p)] = None
        else:
            out[str(p)] = p.read_bytes()
    return out


def _run(argv: list[str]) -> tuple[int, str]:
    err, out = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        status = main(argv)
    return status, err.getvalue()


def _loads(path: Path, interface: str | None) -> tuple[bool, str]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            load(path, interface)
        except BadInput as err:
            return False, f"refused: {err}"
        except Exception as err:  # a bug of its own; the commands then exit 1 and fail below
            return False, f"crashed: {type(err).__name__}: {str(err)[:300]}"
    return True, "loads"


def check_case(case: Case) -> None:
    """Write ``case``, run both commands on it and check everything the module promises."""
    with tempfile.TemporaryDirectory(prefix="ifrecon-fuzz-") as tmp:
        root = Path(tmp)
        _materialise(case, root)
        target = root / case.target
        iface = case.interface.replace(ROOT, str(root)) if case.interface else None
        blame = [str(root / b) for b in case.blame or (case.target,)]
        outdir = root / "out"
        outdir.mkdir()
        out = outdir / ("o" + (target.suffix or ".csv"))
        before = _snapshot(root, outdir)
        valid, why = _loads(target, iface)

        def where() -> str:
            return f"\n{case!r}\nload: {why}"

        if case.verdict == BAD:
            assert not valid, f"load accepted a file that this mutation makes invalid{where()}"
        elif case.verdict == GOOD:
            assert valid, f"load refused a file that this mutation keeps valid{where()}"
        want = 0 if valid else 2
        extra = ["--interface", iface] if iface else []
        for argv in (["metrics", str(target), *extra],
                     ["reconstruct", str(target), "-o", str(out), *extra]):
            status, err = _run(argv)

            def what(argv: list[str] = argv, status: int = status, err: str = err) -> str:
                return f"`ifrecon {argv[0]}` exited {status}; stderr:\n{err[:2000]}{where()}"

            assert "Traceback" not in err, what()
            assert "internal error" not in err, what()
            if argv[0] == "metrics" and valid and status == 2 and "--baseline" in err:
                # a recording the smoothing baseline cannot filter (sampled below twice its
                # cutoff, say): a bad input for that baseline, named with the way out
                assert any(b in err for b in blame), f"the message names no input file: {what()}"
                continue
            assert status == want, what()
            if status == 2:
                assert any(b in err for b in blame), f"the message names no input file: {what()}"
            if argv[0] == "reconstruct":
                if status == 0:
                    assert out.is_file(), what()
                    ok, why_out = _loads(out, None)
                    assert ok, f"the output does not load ({why_out}): {what()}"
                else:
                    assert not out.exists(), f"output left after a failure: {what()}"
                left = [p for p in root.rglob("*") if TEMPORARY.search(p.name)]
                assert not left, f"temporaries left: {left}: {what()}"
                assert sorted(p.name for p in outdir.iterdir()) == ([out.name] if status == 0
                                                                     else []), what()
            assert _snapshot(root, outdir) == before, f"an input changed: {what()}"


# --------------------------------------------------------------------------------------------
# Text pieces


def _not_a_number(s: str) -> bool:
    if s.strip().startswith("#"):
        return False  # in the first column that would turn the row into a comment
    try:
        float(s)
    except ValueError:
        return True
    return False


FIELD_CHARS = st.characters(codec="utf-8", exclude_characters=',"\r\n')
JUNK = st.text(FIELD_CHARS, max_size=10).filter(_not_a_number)
"""Text that is not a number (and does not change the number of fields)."""
ODD_TEXT = st.sampled_from(["", " ", "\t", "--1", "1..0", "0x10", "1e", "e5", "1 2", "½", "∞",
                            "true", "None", "1e-", "- 1", "१२३x", "0.0.0", "\x00", "\ufeff1"])
NON_FINITE = st.sampled_from(["nan", "NaN", "-nan", "inf", "-inf", "+inf", "Infinity",
                              "-Infinity", "1e999", "-1e400", "1" + "0" * 400])
HUGE_INT_JSON = '{"modes": 1' + "0" * 5000 + "}"
DEEP_JSON = '{"modes": ' + "[" * 100_000 + "]" * 100_000 + "}"
NOT_UTF8 = (b"\xff", b"\xfe", b"\x80", b"\xc3\x28", b"\xed\xa0\x80", b"\xf8\x88\x80\x80\x80",
            b"\xc0\xaf", b"\xe2\x82")
BAD_INTERFACE_VALUES = (
    "", "sip_puff", "SIP-PUFF", "joystick2", "sip-puff joystick", "x.toml", "~/x.toml",
    "../x.toml", "./../x.toml", "sub/../../x.toml", f"{DEMO_DIR}/../../x.toml", f"{ROOT}/x.toml",
    f"{ROOT}/{DEMO_DIR}/iface.toml", "/etc/passwd", "link.toml", "linkdir/x.toml",
    '{"modes": 5}', "{}", '{"modes": []}', '{"modes": [[]]}', '{"modes": [["vx"]], "extra": 1}',
    '{"modes": [["up"]]}', '{"modes": [["vx", "vx"]]}', '{"modes": [["vx"], ["vx"]]}',
    '{"name": "", "modes": [["vx"]]}', '{"name": 5, "modes": [["vx"]]}',
    '{"modes": [["vx"]], "cycles": "yes"}', '{"modes": [["vx"]], "frame": "world"}',
    '{"modes": [["vx"]], "frame": 1}', "{", '{"modes": ', '{"modes": NaN}', "[1, 2]",
    '"sip-puff"', "sip-puff\x00", "a" * 5000, HUGE_INT_JSON, DEEP_JSON,
)
"""``# interface:`` / meta values that must be refused (with x.toml beside the folder)."""
JSON = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8)
    | st.sampled_from(list(DIMENSIONS)),
    lambda inner: st.lists(inner, max_size=4)
    | st.dictionaries(st.sampled_from(["name", "modes", "cycles", "frame", "x"]), inner,
                      max_size=4),
    max_leaves=12,
)


def _toml_str(s: str) -> str:
    out = []
    for ch in s:
        if ch in '"\\':
            out.append("\\" + ch)
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(v)
    if isinstance(v, str):
        return _toml_str(v)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(v)


def _toml_key(k: str) -> str:
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else _toml_str(k)


def toml_text(data: dict[str, Any]) -> str:
    return "".join(f"{_toml_key(k)} = {_toml_value(v)}\n" for k, v in data.items())


# --------------------------------------------------------------------------------------------
# Building a case


@dataclass
class Build:
    """A case under construction: what the mutations did and which files they added."""

    target: str
    verdicts: list[str] = field(default_factory=list)
    labels: list[str] = field(default_factory=list)
    files: dict[str, Payload] = field(default_factory=dict)
    links: list[tuple[str, str]] = field(default_factory=list)
    edits: list[Callable[[bytes], bytes]] = field(default_factory=list)
    interface: str | None = None
    blame: list[str] = field(default_factory=list)
    force: str | None = None

    def note(self, verdict: str, label: str) -> None:
        self.verdicts.append(verdict)
        self.labels.append(label)

    def verdict(self) -> str:
        if self.force:
            return self.force
        if MAYBE in self.verdicts:
            return MAYBE
        return BAD if BAD in self.verdicts else GOOD

    def case(self, build: Callable[[str], bytes]) -> Case:
        files = {self.target: Payload(build, tuple(self.edits)), **self.files}
        return Case("; ".join(self.labels) or "unchanged", self.verdict(), tuple(files.items()),
                    self.target, self.interface, tuple(self.links), tuple(self.blame))


def _interface_files(b: Build, iface: Interface) -> None:
    """A valid TOML of ``iface`` beside the folder (x.toml), in it (iface.toml), and links."""
    text = toml_text(iface.to_dict())
    b.files["x.toml"] = fixed(text)
    b.files[f"{DEMO_DIR}/iface.toml"] = fixed(text)
    for link in ((f"{DEMO_DIR}/link.toml", "../x.toml"), (f"{DEMO_DIR}/linkdir", ".."),
                 (f"{DEMO_DIR}/alias.toml", "iface.toml")):
        if link not in b.links:
            b.links.append(link)


GOOD_INTERFACE_PATHS = ("iface.toml", "./iface.toml", "sub/../iface.toml", "  iface.toml",
                        "alias.toml")


# --------------------------------------------------------------------------------------------
# CSV


@dataclass
class CsvDoc:
    """A CSV file as lines: metadata, header, rows; raw lines to insert before row k."""

    meta: list[str]
    header: list[str] | None
    rows: list[list[str]]
    between: dict[int, list[str]] = field(default_factory=dict)
    bom: bool = False
    newline: str = "\n"

    @classmethod
    def parse(cls, text: str) -> CsvDoc:
        lines = text.splitlines()
        k = next(i for i, line in enumerate(lines) if not line.startswith("#"))
        return cls(lines[:k], lines[k].split(","), [line.split(",") for line in lines[k + 1:]])

    def text(self) -> str:
        lines = list(self.meta)
        if self.header is not None:
            lines.append(",".join(self.header))
        for k, row in enumerate(self.rows):
            lines += self.between.get(k, [])
            lines.append(",".join(row))
        lines += self.between.get(len(self.rows), [])
        body = self.newline.join(lines) + (self.newline if lines else "")
        return ("\ufeff" if self.bom else "") + body

    @property
    def names(self) -> list[str]:
        return list(self.header or [])

    def col(self, name: str) -> int:
        return self.names.index(name)

    def cell(self, row: int, name: str) -> str:
        return self.rows[row][self.col(name)]

    def put(self, row: int, name: str, value: str) -> None:
        self.rows[row][self.col(name)] = value

    def joints(self) -> list[str]:
        return sorted((h for h in self.names if JOINT.match(h)),
                      key=lambda h: int(JOINT.match(h).group(1)))  # type: ignore[union-attr]

    def known(self) -> list[str]:
        return [h for h in self.names if h in REQUIRED or h in MASKS or h == "clearance"
                or JOINT.match(h)]

    def add_column(self, name: str, values: list[str], at: int | None = None) -> None:
        assert self.header is not None
        at = len(self.header) if at is None else at
        self.header.insert(at, name)
        for row, v in zip(self.rows, values):
            row.insert(at, v)

    def drop_column(self, name: str) -> None:
        i = self.col(name)
        assert self.header is not None
        del self.header[i]
        for row in self.rows:
            del row[i]

    def set_interface(self, value: str) -> None:
        line = f"# interface: {value}"
        if any(INTERFACE_LINE.match(m) for m in self.meta):
            self.meta = [line if INTERFACE_LINE.match(m) else m for m in self.meta]
        else:
            self.meta.append(line)

    def remove_interface(self) -> None:
        self.meta = [m for m in self.meta if not INTERFACE_LINE.match(m)]

    def mode_dims(self, iface: Interface, row: int) -> tuple[str, ...]:
        return iface.modes[int(float(self.cell(row, "mode"))) - 1]


CsvOp = Callable[[Any, Build, CsvDoc, str], None]


def _row(draw: Any, doc: CsvDoc) -> int:
    return draw(st.integers(0, len(doc.rows) - 1))


# --- cosmetic mutations that keep a file valid (applied before the semantic ones) ---


def c_reorder_columns(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    perm = draw(st.permutations(range(len(doc.names))))
    assert doc.header is not None
    doc.header = [doc.header[i] for i in perm]
    doc.rows = [[r[i] for i in perm] for r in doc.rows]
    b.note(GOOD, "columns reordered")


def c_unknown_columns(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    count = draw(st.sampled_from([1, 2, 7, 60, 3000]))
    names = [f"extra{len(doc.names) + i}" for i in range(count)]
    odd = draw(st.lists(st.text(FIELD_CHARS, min_size=1, max_size=6), max_size=2))
    taken = set(doc.names) | set(names)
    for name in odd:
        n = name.strip()
        if n and n not in taken and not n.startswith("#") and n not in MASKS \
                and n not in REQUIRED and n != "clearance" and not JOINT.match(n):
            names.append(name)
            taken.add(n)
    values = draw(st.sampled_from(["0", "junk", "mixed"]))
    for i, name in enumerate(names):
        if values == "0":
            column = ["0"] * len(doc.rows)
        elif values == "junk" or i < 3:
            column = [draw(JUNK | ODD_TEXT) if i < 3 else "x" for _ in doc.rows]
        else:
            column = [str(i)] * len(doc.rows)
        doc.add_column(name, column)
    b.note(GOOD, f"{len(names)} unknown columns ({values})")


META_KEY = st.from_regex(r"[A-Za-z][A-Za-z0-9_-]{0,10}", fullmatch=True).filter(
    lambda k: k not in META_KEYS)
META_VALUE = st.text(st.characters(codec="utf-8", exclude_characters="\r\n"), max_size=20)


def c_metadata(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    extra = draw(st.lists(st.one_of(
        st.builds(lambda k, v: f"# {k}: {v}", META_KEY, META_VALUE),
        st.builds(lambda k, v: f"#{k}:{v}", META_KEY, META_VALUE),
        st.sampled_from(["#", "# ", "", "   ", "# just a comment", "#: x", "# 1: 2",
                         "# robot: jaco2", "# robot:", "# generator: someone else",
                         "# source: /elsewhere/demo.csv", "## interface: joystick"]),
        st.sampled_from(doc.meta) if doc.meta else st.just("#"),  # the same key twice
    ), min_size=1, max_size=4))
    for line in extra:
        at = draw(st.integers(0, len(doc.meta)))
        doc.meta.insert(at, line)
    b.note(GOOD, f"metadata lines {extra!r}")


def c_clearance_inf(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    if "clearance" not in doc.names:
        b.note(GOOD, "no clearance to set to inf")
        return
    r = _row(draw, doc)
    value = draw(st.sampled_from(["inf", "Infinity", "+inf", "1e999"]))
    doc.put(r, "clearance", value)
    b.note(GOOD, f"clearance[{r}] = {value}")


def c_quaternion_drift(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    r = _row(draw, doc)
    f = draw(st.floats(1 - 5e-4, 1 + 5e-4))
    for c in ("qx", "qy", "qz", "qw"):
        doc.put(r, c, repr(float(doc.cell(r, c)) * f))
    b.note(GOOD, f"quaternion[{r}] scaled by {f!r} (renormalised)")


def c_gripper_slack(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    r = _row(draw, doc)
    g = float(doc.cell(r, "gripper"))
    if g in (0.0, 1.0):
        doc.put(r, "gripper", "-5e-10" if g == 0.0 else "1.0000000005")
    b.note(GOOD, f"gripper[{r}] within rounding of [0, 1]")


def c_drop_optional(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    choices = [h for h in ("clearance", *doc.joints()[-1:]) if h in doc.names]
    if not choices:
        b.note(GOOD, "no optional column to drop")
        return
    name = draw(st.sampled_from(choices))
    doc.drop_column(name)
    b.note(GOOD, f"optional column {name} dropped")


EQUIVALENT = {"0.0": ["0", "+0.0", "0e0", "0.000", "-0.0"], "1.0": ["1", "1e0", "+1.0", "1.000"],
              "1": ["1.0", "1e0", "+1"], "0": ["0.0", "0e5", "-0"], "0.01": ["1e-2", "1.00E-02"],
              "0.3": ["3e-1", ".3", "0.30"], "0.001": ["1e-3", ".001"]}


def c_number_formats(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    known = set(doc.known())  # once: per cell it made a 3000-column case take minutes
    columns = [c for c, name in enumerate(doc.names) if name in known]
    spots = [(r, c) for r, row in enumerate(doc.rows) for c in columns
             if c < len(row) and row[c] in EQUIVALENT]
    if not spots:
        b.note(GOOD, "no number to rewrite")
        return
    done = []
    for r, c in draw(st.lists(st.sampled_from(spots), min_size=1, max_size=6, unique=True)):
        new = draw(st.sampled_from(EQUIVALENT[doc.rows[r][c]]))
        if doc.names[c] == "time" and new.startswith("-"):
            continue
        done.append((doc.names[c], r, new))
        doc.rows[r][c] = new
    b.note(GOOD, f"numbers written differently {done}")


CSV_EARLY = (c_reorder_columns, c_unknown_columns, c_metadata, c_clearance_inf,
             c_quaternion_drift, c_gripper_slack, c_drop_optional, c_number_formats)


# --- cosmetic mutations applied after the semantic ones ---


def c_cell_format(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    style = draw(st.sampled_from(["pad", "quote", "both"]))
    lines = [doc.names, *doc.rows]
    cells = [(r, c) for r in range(-1, len(doc.rows)) for c in range(len(lines[r + 1]))]
    if not cells:
        b.note(GOOD, "no cells to format")
        return
    chosen = draw(st.lists(st.sampled_from(cells), min_size=1, max_size=8, unique=True))
    for r, c in chosen:
        line = doc.header if r < 0 else doc.rows[r]
        assert line is not None
        v = line[c]
        if style in ("pad", "both"):
            v = draw(st.sampled_from([" ", "\t", "  "])) + v + draw(st.sampled_from(["", " "]))
        if style in ("quote", "both"):
            v = f'"{v}"'
        line[c] = v
    b.note(GOOD, f"cells formatted ({style}) {chosen}")


def c_blank_and_comment_lines(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    lines = draw(st.lists(st.sampled_from(
        ["", "   ", "\t", "# a comment", "#,1,2,3", "# interface: joystick", "#"]),
        min_size=1, max_size=4))
    for line in lines:
        at = draw(st.integers(0, len(doc.rows)))
        doc.between.setdefault(at, []).append(line)
    b.note(GOOD, f"blank/comment lines among the rows {lines!r}")


def c_bom(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    doc.bom = True
    b.note(GOOD, "UTF-8 byte-order mark")


def c_crlf(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    doc.newline = "\r\n"
    b.note(GOOD, "CRLF line endings")


CSV_LATE = (c_cell_format, c_blank_and_comment_lines, c_bom, c_crlf)


# --- semantic mutations ---


def m_bad_value(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    name = draw(st.sampled_from(doc.known()))
    r = _row(draw, doc)
    if name == "clearance":
        value = draw(st.sampled_from(["nan", "NaN", "-nan"]) | JUNK | ODD_TEXT)
    elif name in MASKS:
        value = draw(st.sampled_from(["2", "0.5", "-1", "nan", "inf", "1e999"]) | JUNK
                     | ODD_TEXT)
    else:
        value = draw(NON_FINITE | JUNK | ODD_TEXT)
    doc.put(r, name, value)
    b.note(BAD, f"{name}[{r}] = {value!r}")


def m_gripper_out_of_range(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    r = _row(draw, doc)
    v = draw(st.floats(1 + 1e-6, 1e300) | st.floats(-1e300, -1e-6))
    doc.put(r, "gripper", repr(v))
    b.note(BAD, f"gripper[{r}] = {v!r}")


def m_mode_out_of_range(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    r = _row(draw, doc)
    k = INTERFACE[base].n_modes
    values = (st.integers(k + 1, 10**6).map(str) | st.integers(-(10**6), -1).map(str)
              | st.floats(0, k + 1).filter(lambda v: v != round(v)).map(repr)
              | st.floats(1e10, 1e308).map(repr) | st.sampled_from(["1.5", "-0.5", "2**3"]))
    if not any(m in doc.names for m in MASKS):
        values |= st.sampled_from(["0", "0.0", "-0"])
    value = draw(values)
    doc.put(r, "mode", value)
    b.note(BAD, f"mode[{r}] = {value!r} (interface has {k} modes)")


def m_mode_against_mask(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    iface = INTERFACE[base]
    if not all(m in doc.names for m in MASKS):
        for m, d in zip(MASKS, DIMENSIONS):
            if m not in doc.names:
                doc.add_column(m, ["1" if d in doc.mode_dims(iface, r) else "0"
                                   for r in range(len(doc.rows))])
    rows = [r for r in range(len(doc.rows)) if float(doc.cell(r, "mode")) != 0]
    r = draw(st.sampled_from(rows))
    here = int(float(doc.cell(r, "mode")))
    other = draw(st.sampled_from([k for k in range(1, iface.n_modes + 1)
                                  if set(iface.modes[k - 1]) != set(iface.modes[here - 1])]))
    doc.put(r, "mode", str(other))
    b.note(BAD, f"mode[{r}] = {other}, its mask says mode {here}")


def m_quaternion_norm(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    r = _row(draw, doc)
    kind = draw(st.sampled_from(["scale", "random", "zero"]))
    q = [float(doc.cell(r, c)) for c in ("qx", "qy", "qz", "qw")]
    if kind == "scale":
        f = draw(st.floats(0, 0.998) | st.floats(1.002, 1e6))
        q = [v * f for v in q]
    elif kind == "random":
        q = list(draw(st.tuples(*[st.floats(-2, 2)] * 4).filter(
            lambda t: abs(float(np.linalg.norm(t)) - 1) > 2e-3)))
    else:
        q = [0.0, 0.0, 0.0, 0.0]
    for c, v in zip(("qx", "qy", "qz", "qw"), q):
        doc.put(r, c, repr(v))
    b.note(BAD, f"quaternion[{r}] = {q} ({kind})")


def m_time_order(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    n = len(doc.rows)
    kind = draw(st.sampled_from(["duplicate", "swap", "shuffle", "equal", "back", "reverse"]))
    t = doc.col("time")
    if kind == "duplicate":
        i = _row(draw, doc)
        doc.rows.insert(i + 1, list(doc.rows[i]))
        label = f"row {i} twice"
    elif kind == "swap":
        i = draw(st.integers(0, n - 2))
        j = draw(st.integers(i + 1, n - 1))
        doc.rows[i], doc.rows[j] = doc.rows[j], doc.rows[i]
        label = f"rows {i} and {j} swapped"
    elif kind == "shuffle":
        perm = draw(st.permutations(range(n)).filter(lambda p: list(p) != list(range(n))))
        doc.rows = [doc.rows[i] for i in perm]
        label = f"rows shuffled {perm}"
    elif kind == "reverse":
        doc.rows.reverse()
        label = "rows reversed"
    else:
        i = draw(st.integers(1, n - 1))
        prev = doc.rows[i - 1][t]
        value = prev if kind == "equal" else repr(float(prev) - draw(st.floats(0, 1e6)))
        doc.rows[i][t] = value
        label = f"time[{i}] = {value} after {prev}"
    b.note(BAD, f"time not increasing: {label}")


def m_header_drop_name(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    assert doc.header is not None
    i = draw(st.integers(0, len(doc.header) - 1))
    name = doc.header.pop(i)
    b.note(BAD, f"header lost {name!r} (rows keep the field)")


def m_header_duplicate_name(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    assert doc.header is not None
    name = draw(st.sampled_from(doc.header))
    at = draw(st.integers(0, len(doc.header)))
    doc.header.insert(at, name)
    b.note(BAD, f"header names {name!r} twice (rows unchanged)")


def m_duplicate_column(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    name = draw(st.sampled_from(doc.names))
    values = [r[doc.col(name)] for r in doc.rows]
    doc.add_column(name, values, draw(st.integers(0, len(doc.names))))
    b.note(BAD, f"column {name!r} twice")


def m_row_field_count(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    r = _row(draw, doc)
    row = doc.rows[r]
    if draw(st.booleans()):
        del row[draw(st.integers(0, len(row) - 1))]
        b.note(BAD, f"row {r} lost a field")
    else:
        row.insert(draw(st.integers(0, len(row))), draw(st.sampled_from(["0", "", "x"])))
        b.note(BAD, f"row {r} has an extra field")


def m_drop_column(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    name = draw(st.sampled_from(doc.names))
    joints = doc.joints()
    doc.drop_column(name)
    if name in REQUIRED or name in MASKS:
        verdict = BAD
    elif name in joints:
        verdict = GOOD if name == joints[-1] else BAD
    else:
        verdict = GOOD
    b.note(verdict, f"column {name!r} dropped")


def m_rename_column(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    name = draw(st.sampled_from(doc.known()))
    joints = doc.joints()
    taken = {h.strip() for h in doc.names}
    m = JOINT.match(name)
    candidates = [name.upper(), name.capitalize(), name + "_", "_" + name, name + " x",
                  name.replace("_", "-"), "\ufeff" + name]
    if m:
        candidates.append(f"joint_0{m.group(1)}")
    new = draw(st.sampled_from([c for c in candidates if c.strip() not in taken
                                and c.strip() not in REQUIRED and c.strip() not in MASKS
                                and c.strip() != "clearance"]))
    assert doc.header is not None
    doc.header[doc.col(name)] = new
    if name in REQUIRED or name in MASKS:
        verdict = BAD
    elif name in joints:
        # The renamed column is an unknown one; the joint columns left must still be
        # joint_1 … joint_n without gaps (joint_01 is not joint_1).
        verdict = GOOD if name == joints[-1] else BAD
    else:
        verdict = GOOD
    b.note(verdict, f"column {name!r} renamed {new!r}")


def m_joint_gap(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    n = len(doc.joints())
    k = draw(st.sampled_from([n + 2, n + 1000, 0]))
    doc.add_column(f"joint_{k}", ["0.0"] * len(doc.rows),
                   draw(st.integers(0, len(doc.names))))
    b.note(BAD, f"column joint_{k} beside {n} joint columns")


def m_masks(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    iface = INTERFACE[base]
    have = [m for m in MASKS if m in doc.names]
    kind = draw(st.sampled_from(["partial", "full", "flip", "flip_lifted", "zero_lifted"]))
    if have and kind == "partial":
        drop = draw(st.lists(st.sampled_from(have), min_size=1, max_size=6, unique=True))
        for m in drop:
            doc.drop_column(m)
        b.note(BAD, f"mask columns {drop} dropped")
        return
    lifted = [r for r in range(len(doc.rows)) if float(doc.cell(r, "mode")) == 0]
    if not have:
        subset = list(MASKS)
        if kind == "partial":
            subset = draw(st.lists(st.sampled_from(MASKS), min_size=1, max_size=6, unique=True))
        for m in subset:
            d = m[len("mask_"):]
            doc.add_column(m, ["1" if d in doc.mode_dims(iface, r) else "0"
                               for r in range(len(doc.rows))], draw(st.integers(0, len(doc.names))))
        if kind == "partial":
            b.note(BAD, f"only mask columns {subset}")
            return
    if kind == "full":
        b.note(GOOD, "mask columns that agree with the modes")
        return
    if kind in ("flip_lifted", "zero_lifted") and lifted:
        r = draw(st.sampled_from(lifted))
        if kind == "zero_lifted":
            for m in MASKS:
                doc.put(r, m, "0")
            b.note(MAYBE, f"lifted row {r} moves no dimension (all-zero mask)")
        else:
            m = draw(st.sampled_from(MASKS))
            doc.put(r, m, "0" if float(doc.cell(r, m)) == 1 else "1")
            b.note(GOOD, f"lifted row {r}: {m} flipped")
        return
    rows = [r for r in range(len(doc.rows)) if r not in lifted]
    r = draw(st.sampled_from(rows))
    m = draw(st.sampled_from(MASKS))
    doc.put(r, m, "0" if float(doc.cell(r, m)) == 1 else "1")
    b.note(BAD, f"row {r} (mode {doc.cell(r, 'mode')}): {m} disagrees with the mode")


def m_interface_value(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    _interface_files(b, INTERFACE[base])
    value = draw(st.sampled_from(BAD_INTERFACE_VALUES)
                 | st.text(st.characters(codec="utf-8", exclude_characters="\r\n"), max_size=30)
                 .filter(lambda s: s.strip() not in ("sip-puff", "joystick")
                         and s.strip() not in GOOD_INTERFACE_PATHS
                         and s.strip().lstrip("./") not in ("iface.toml", "alias.toml")))
    doc.set_interface(value)
    b.note(BAD, f"'# interface: {value[:60]!r}'")


def m_interface_good(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    iface = INTERFACE[base]
    _interface_files(b, iface)
    choices = [*GOOD_INTERFACE_PATHS, json.dumps(iface.to_dict())]
    if iface.is_builtin:
        choices += [f"  {iface.name}  ", f"{iface.name}\t"]
    value = draw(st.sampled_from(choices))
    doc.set_interface(value)
    b.note(GOOD, f"'# interface: {value}'")


def m_interface_sibling_toml(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    text, verdict, label, _ = draw(toml_mutations(INTERFACE[base], MAX_MODE[base]))
    b.files[f"{DEMO_DIR}/iface.toml"] = fixed(text)
    doc.set_interface(draw(st.sampled_from(["iface.toml", "./iface.toml"])))
    b.note(verdict, f"'# interface: iface.toml', a TOML file beside it: {label}")


def m_interface_random_json(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    value = json.dumps(draw(st.dictionaries(
        st.sampled_from(["name", "modes", "cycles", "frame", "extra"]), JSON, max_size=4)))
    doc.set_interface(value)
    b.note(MAYBE, f"'# interface: {value[:80]}'")


def m_interface_missing(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    doc.remove_interface()
    if INTERFACE[base].is_builtin and draw(st.booleans()):
        b.interface = INTERFACE[base].name
        b.note(GOOD, f"no '# interface:' line, --interface {INTERFACE[base].name}")
    else:
        b.note(BAD, "no '# interface:' line")


def m_file_shape(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    kind = draw(st.sampled_from(["empty", "metadata only", "header only", "one row",
                                 "no header", "blank lines only", "comments only"]))
    if kind == "empty":
        b.edits.append(Whole(b""))
    elif kind == "metadata only":
        doc.header, doc.rows = None, []
    elif kind == "header only":
        doc.rows = []
    elif kind == "one row":
        doc.rows = doc.rows[:1]
    elif kind == "no header":
        doc.header = None
    elif kind == "blank lines only":
        b.edits.append(Whole(b"\n \n\t\n"))
    else:
        doc.meta, doc.header, doc.rows = ["# interface: sip-puff", "# just comments"], None, []
    b.note(BAD, kind)


def m_huge_finite(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    kind = draw(st.sampled_from(["cell", "time scaled", "tiny steps", "big offset"]))
    if kind == "cell":
        name = draw(st.sampled_from([h for h in doc.names if h in ("x", "y", "z", "clearance")
                                     or JOINT.match(h)]))
        r = _row(draw, doc)
        values = ["1e308", "-1.7976931348623157e308", "5e-324", "1e-300", "-0.0", "1e15"]
        if name == "clearance":
            values += ["-inf", "-1e308", "-1.0"]
        value = draw(st.sampled_from(values))
        doc.put(r, name, value)
        label = f"{name}[{r}] = {value}"
    else:
        t = doc.col("time")
        for i, row in enumerate(doc.rows):
            v = float(row[t])
            row[t] = repr({"time scaled": v * 1e300, "tiny steps": i * 5e-324,
                           "big offset": v + 1e15}[kind])
        label = kind
    b.note(MAYBE, f"extreme finite numbers: {label}")


def m_not_utf8(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    e = Insert(draw(st.integers(0, 10**6)), draw(st.sampled_from(NOT_UTF8)))
    b.edits.append(e)
    b.note(BAD, f"not UTF-8: {e}")


def m_nul(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    e = Insert(draw(st.integers(0, 10**6)), b"\x00" * draw(st.integers(1, 3)))
    b.edits.append(e)
    b.note(MAYBE, f"NUL bytes: {e}")


def m_truncate(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    e = Truncate(draw(st.integers(0, 10**6)))
    b.edits.append(e)
    b.note(MAYBE, f"truncated: {e}")


def m_flip(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    flips = draw(st.lists(st.builds(Flip, st.integers(0, 10**6), st.integers(1, 255)),
                          min_size=1, max_size=4))
    b.edits += flips
    b.note(MAYBE, f"bytes flipped {flips}")


def m_line_endings(draw: Any, b: Build, doc: CsvDoc, base: str) -> None:
    kind = draw(st.sampled_from(["cr", "bom inside", "two boms", "no final newline"]))
    if kind == "cr":
        b.edits.append(Replace(b"\n", b"\r"))
    elif kind == "bom inside":
        b.edits.append(Replace(b"\n", b"\n\xef\xbb\xbf"))
    elif kind == "two boms":
        b.edits.append(Insert(0, b"\xef\xbb\xbf\xef\xbb\xbf"))
    else:
        b.edits.append(StripEnd())
    b.note(MAYBE, f"line structure: {kind}")


CSV_SEMANTIC: tuple[CsvOp, ...] = (
    m_bad_value, m_gripper_out_of_range, m_mode_out_of_range, m_mode_against_mask,
    m_quaternion_norm, m_time_order, m_header_drop_name, m_header_duplicate_name,
    m_duplicate_column, m_row_field_count, m_drop_column, m_rename_column, m_joint_gap,
    m_masks, m_interface_value, m_interface_good, m_interface_sibling_toml,
    m_interface_random_json, m_interface_missing, m_file_shape, m_huge_finite, m_not_utf8,
    m_nul, m_truncate, m_flip, m_line_endings,
)


_SKIPPED = (ValueError, IndexError, KeyError, StopIteration, AssertionError, TypeError,
            RecursionError, OverflowError, RuntimeError)


def _apply(op: Callable[..., None], draw: Any, b: Build, doc: Any, base: str, chaos: bool
           ) -> None:
    """Run a mutation; in chaos mode one that no longer applies (its column is gone) is skipped."""
    if not chaos:
        op(draw, b, doc, base)
        return
    try:
        op(draw, b, doc, base)
    except _SKIPPED:
        b.labels.append(f"{op.__name__} did not apply")


def _csv_case(base: str, b: Build, doc: CsvDoc) -> Case:
    text = doc.text()
    return b.case(lambda root: text.replace(ROOT, root).encode("utf-8"))


@st.composite
def csv_cases(draw: Any, chaos: bool = False) -> Case:
    """A CSV case: valid base, cosmetic changes, one semantic mutation (``chaos``: several)."""
    base = draw(st.sampled_from(BASE_NAMES))
    doc = CsvDoc.parse(base_bytes(base, ".csv").decode("utf-8"))
    b = Build(target=f"{DEMO_DIR}/demo.csv")
    b.labels.append(f"base {base}")
    for op in draw(st.lists(st.sampled_from(CSV_EARLY), max_size=2)):
        op(draw, b, doc, base)
    ops = (draw(st.lists(st.sampled_from(CSV_SEMANTIC), min_size=2, max_size=4)) if chaos
           else [draw(st.sampled_from(CSV_SEMANTIC))])
    for op in ops:
        if chaos and (doc.header is None or not doc.rows):
            break
        _apply(op, draw, b, doc, base, chaos)
    for op in draw(st.lists(st.sampled_from(CSV_LATE), max_size=2, unique=True)):
        op(draw, b, doc, base)
    if chaos:
        b.force = MAYBE
    return _csv_case(base, b, doc)


def csv_example(base: str, edit: Callable[[CsvDoc], Any], verdict: str, label: str,
                edits: Iterable[Callable[[bytes], bytes]] = (), with_toml: bool = False,
                interface: str | None = None) -> Case:
    """An explicit CSV case: ``edit`` changes the base's document in place."""
    doc = CsvDoc.parse(base_bytes(base, ".csv").decode("utf-8"))
    edit(doc)
    b = Build(target=f"{DEMO_DIR}/demo.csv", edits=list(edits), interface=interface)
    if with_toml:
        _interface_files(b, INTERFACE[base])
    b.note(verdict, label)
    return _csv_case(base, b, doc)


def _set(row: int, name: str, value: str) -> Callable[[CsvDoc], None]:
    return lambda doc: doc.put(row, name, value)


def _swap01(doc: CsvDoc) -> None:
    doc.rows[0], doc.rows[1] = doc.rows[1], doc.rows[0]


def _partial_masks(doc: CsvDoc) -> None:
    for m in MASKS[:3]:
        doc.add_column(m, ["1" if m == "mask_vx" else "0"] * len(doc.rows))


def _unknown_columns(doc: CsvDoc) -> None:
    for i in range(3000):
        doc.add_column(f"extra{i}", ["0"] * len(doc.rows))


def _unknown_metadata(doc: CsvDoc) -> None:
    doc.meta += ["# operator: alice", "# robot: xarm7", "# robot: xarm7", "# Interface: x"]


CSV_EXAMPLES = [
    csv_example("plain5", _set(1, "x", "junk"), BAD, "x[1] = 'junk'"),
    csv_example("plain5", _set(2, "qw", ""), BAD, "qw[2] empty"),
    csv_example("plain5", _set(0, "time", "nan"), BAD, "time[0] = nan"),
    csv_example("rich", _set(3, "gripper", "inf"), BAD, "gripper[3] = inf"),
    csv_example("plain5", _set(4, "y", "1e999"), BAD, "y[4] = 1e999"),
    csv_example("plain5", _set(1, "z", "∞"), BAD, "z[1] = '∞'"),
    csv_example("plain5", lambda d: d.header.remove("qz"), BAD, "header lost 'qz'"),
    csv_example("plain5", lambda d: d.header.append("time"), BAD, "header names time twice"),
    csv_example("plain5", lambda d: d.rows[2].pop(), BAD, "row 2 lost a field"),
    csv_example("plain5", lambda d: d.rows[0].append("0"), BAD, "row 0 has an extra field"),
    csv_example("plain5", _swap01, BAD, "rows 0 and 1 swapped"),
    csv_example("plain5", lambda d: d.rows.insert(3, list(d.rows[2])), BAD, "row 2 twice"),
    csv_example("rich", lambda d: setattr(d, "bom", True), GOOD, "UTF-8 byte-order mark"),
    csv_example("plain5", lambda d: None, MAYBE, "truncated in the last number",
                edits=[Truncate(-3)]),
    csv_example("plain5", lambda d: d.set_interface("../x.toml"), BAD,
                "'# interface: ../x.toml' (the file exists)", with_toml=True),
    csv_example("plain5", lambda d: d.set_interface(f"{ROOT}/x.toml"), BAD,
                "'# interface:' an absolute path (the file exists)", with_toml=True),
    csv_example("plain5", lambda d: d.set_interface("link.toml"), BAD,
                "'# interface: link.toml', a link out of the folder", with_toml=True),
    csv_example("plain5", lambda d: d.set_interface('{"modes": 5}'), BAD,
                "'# interface: {\"modes\": 5}'"),
    csv_example("plain5", lambda d: d.set_interface("sip puff"), BAD, "'# interface: sip puff'"),
    csv_example("plain5", lambda d: d.set_interface("iface.toml"), GOOD,
                "'# interface: iface.toml' beside it", with_toml=True),
    csv_example("rich", _unknown_metadata, GOOD, "unknown and duplicate metadata keys"),
    csv_example("plain2", _unknown_columns, GOOD, "3000 unknown columns"),
    csv_example("plain5", lambda d: None, BAD, "a byte that is not UTF-8",
                edits=[Insert(120, b"\xff")]),
    csv_example("plain5", _partial_masks, BAD, "only mask_vx, mask_vy, mask_vz"),
    csv_example("rich", lambda d: d.drop_column("joint_2"), BAD, "joint_1, joint_3"),
    csv_example("rich", lambda d: d.header.__setitem__(d.col("joint_1"), "joint_01"), BAD,
                "joint_1 written joint_01: joint_2, joint_3 left without joint_1"),
    csv_example("plain5", lambda d: [d.put(1, c, "0.5") for c in ("qx", "qy", "qz", "qw")]
                and None, GOOD, "quaternion (0.5, 0.5, 0.5, 0.5) is a unit quaternion"),
    csv_example("plain5", _set(1, "qw", "2.0"), BAD, "quaternion of norm 2"),
    csv_example("plain5", _set(1, "gripper", "1.5"), BAD, "gripper 1.5"),
    csv_example("plain5", _set(1, "gripper", "-0.1"), BAD, "gripper -0.1"),
    csv_example("plain5", _set(1, "mode", "8"), BAD, "mode 8 of sip-puff's 7"),
    csv_example("plain5", _set(1, "mode", "0"), BAD, "mode 0 without mask columns"),
    csv_example("plain5", lambda d: d.set_interface("sip-puff\x00"), BAD,
                "'# interface:' with a NUL character"),
    csv_example("plain5", lambda d: d.set_interface("a" * 5000), BAD,
                "'# interface:' a 5000-character name"),
    csv_example("plain5", lambda d: d.set_interface(HUGE_INT_JSON), BAD,
                "'# interface:' inline JSON with a 5001-digit integer"),
    csv_example("plain5", lambda d: d.set_interface(DEEP_JSON), BAD,
                "'# interface:' inline JSON nested 100000 deep"),
    csv_example("plain5", lambda d: d.remove_interface(), GOOD,
                "no '# interface:' line, --interface sip-puff", interface="sip-puff"),
]


@settings(FUZZ, max_examples=200)
@given(case=csv_cases())
@example(case=CSV_EXAMPLES[0])  # junk text in a number column
@example(case=CSV_EXAMPLES[12])  # a byte-order mark: still valid
@example(case=CSV_EXAMPLES[13])  # truncated inside the last number
def test_malformed_csv_exits_2_and_changes_nothing(case: Case) -> None:
    check_case(case)


@settings(FUZZ, max_examples=60)
@given(case=csv_cases(chaos=True))
def test_randomly_damaged_csv_exits_2_or_0(case: Case) -> None:
    check_case(case)


def test_listed_csv_cases() -> None:
    """The issue's list of CSV damage, one explicit case each (collected, then reported)."""
    _check_all(CSV_EXAMPLES)


def _check_all(cases: list[Case]) -> None:
    failures = []
    for case in cases:
        try:
            check_case(case)
        except AssertionError as err:
            failures.append(f"--- {case.label}\n{str(err)[:1500]}")
    assert not failures, f"{len(failures)} of {len(cases)} cases failed:\n" + "\n".join(failures)


# --------------------------------------------------------------------------------------------
# NPZ


def _npy(arr: np.ndarray, version: tuple[int, int] | None = None) -> bytes:
    f = io.BytesIO()
    np.lib.format.write_array(f, arr, version=version, allow_pickle=True)
    return f.getvalue()


def _npy_raw(header: str | bytes, data: bytes, version: tuple[int, int] = (1, 0),
             magic: bytes = b"\x93NUMPY") -> bytes:
    """An .npy member with exactly this header text (padded as numpy does) and data."""
    h = header.encode("latin1") if isinstance(header, str) else header
    size = "<H" if version[0] == 1 else "<I"
    prefix = len(magic) + 2 + struct.calcsize(size)
    h += b" " * ((-(prefix + len(h) + 1)) % 64) + b"\n"
    return magic + bytes(version) + struct.pack(size, len(h) % (1 << (8 * struct.calcsize(size)))
                                               ) + h + data


def _header(descr: Any, shape: Any, fortran: Any = False) -> str:
    return f"{{'descr': {descr!r}, 'fortran_order': {fortran!r}, 'shape': {shape!r}, }}"


@dataclass
class NpzDoc:
    """An NPZ archive as its members (name → array or raw .npy bytes) and zip options."""

    members: list[tuple[str, np.ndarray | bytes]]
    compression: int = zipfile.ZIP_STORED
    version: tuple[int, int] | None = None
    zip64: bool = False
    comment: bytes = b""

    def keys(self) -> list[str]:
        return [n[:-4] for n, _ in self.members if n.endswith(".npy")]

    def index(self, key: str) -> int:
        return next(i for i, (n, _) in enumerate(self.members) if n == key + ".npy")

    def array(self, key: str) -> np.ndarray:
        value = self.members[self.index(key)][1]
        assert isinstance(value, np.ndarray)
        return value

    def put(self, key: str, value: np.ndarray | bytes) -> None:
        if key in self.keys():
            self.members[self.index(key)] = (key + ".npy", value)
        else:
            self.members.append((key + ".npy", value))

    def drop(self, key: str) -> None:
        del self.members[self.index(key)]

    def meta(self) -> dict[str, Any]:
        return json.loads(str(self.array("meta")[()]))

    def put_meta(self, meta: dict[str, Any] | str) -> None:
        self.put("meta", np.array(meta if isinstance(meta, str) else json.dumps(meta)))

    def to_bytes(self, root: str) -> bytes:
        buf = io.BytesIO()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # duplicate member names are meant
            with zipfile.ZipFile(buf, "w", self.compression) as z:
                z.comment = self.comment
                for name, value in self.members:
                    if isinstance(value, np.ndarray):
                        if value.dtype.kind == "U" and value.shape == ():
                            value = np.array(str(value[()]).replace(ROOT, root))
                        data = _npy(value, self.version)
                    else:
                        data = value
                    info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
                    info.compress_type = self.compression
                    if self.zip64:
                        with z.open(info, "w", force_zip64=True) as f:
                            f.write(data)
                    else:
                        z.writestr(info, data)
        return buf.getvalue()


def npz_doc(base: str) -> NpzDoc:
    return NpzDoc([(k + ".npy", a) for k, a in base_arrays(base)])


NpzOp = Callable[[Any, Build, NpzDoc, str], None]


def _npz_case(b: Build, doc: NpzDoc) -> Case:
    frozen = NpzDoc([(n, v.copy() if isinstance(v, np.ndarray) else v) for n, v in doc.members],
                    doc.compression, doc.version, doc.zip64, doc.comment)
    return b.case(frozen.to_bytes)


def _key(draw: Any, doc: NpzDoc, among: Iterable[str] | None = None) -> str:
    keys = [k for k in doc.keys() if among is None or k in among]
    return draw(st.sampled_from(keys))


# --- cosmetic NPZ mutations that keep an archive valid ---


def n_compression(draw: Any, b: Build, doc: NpzDoc, base: str) -> None:
    doc.compression = draw(st.sampled_from([zipfile.ZIP_DEFLATED, zipfile.ZIP_BZIP2,
                                            zipfile.ZIP_LZMA]))
    b.note(GOOD, f"compressed ({doc.compression})")


def n_member_order(draw: Any, b: Build, doc: NpzDoc, base: str) -> None:
    doc.members = list(draw(st.permutations(doc.members)))
    b.note(GOOD, f"members in order {[n for n, _ in doc.members]}")


def n_unknown_arrays(draw: Any, b: Build, doc: NpzDoc, base: str) -> None:
    names = draw(st.lists(st.text(st.characters(codec="utf-8", exclude_characters="\x00"),
                                  min_size=1, max_size=8)
                          .filter(lambda s: s not in NPZ_REQUIRED + NPZ_OPTIONAL),
                          min_size=1, max_size=3, unique=True))
    for name in names:
        doc.members.append((name + ".npy", np.arange(draw(st.integers(0, 5)), dtype=float)))
    b.note(GOOD, f"unknown arrays {names}")


def n_other_members(draw: Any, b: Build, doc: NpzDoc, base: str) -> None:
    extra = draw(st.sampled_from([("README.txt", b"hello"), ("sub/", b""),
                                  ("time.npy.bak", b"junk"), ("notes", b"\xff\xfe")]))
    doc.members.append(extra)
    b.note(GOOD, f"a member that is not an array: {extra[0]!r}")


def n_layouts(draw: Any, b: Build, doc: NpzDoc, base: str) -> None:
    kind = draw(st.sampled_from(["fortran", "big-endian", "int32 mode", "uint8 mask",
                                 "npy 2.0", "npy 3.0", "zip64", "comment", "float32 position"]))
    if kind == "fortran":
        for k in doc.keys():
            a = doc.array(k)
            if a.ndim == 2:
                doc.put(k, np.asfortranarray(a))
    elif kind == "big-endian":
        for k in doc.keys():
            a = doc.array(k)
            if a.dtype.kind in "fi":
                doc.put(k, a.astype(a.dtype.newbyteorder(">")))
    elif kind == "int32 mode":
        doc.put("mode", doc.array("mode").astype(np.int32))
    elif kind == "uint8 mask":
        doc.put("mask", doc.array("mask").astype(np.uint8))
    elif kind in ("npy 2.0", "npy 3.0"):
        doc.version = (2, 0) if kind == "npy 2.0" else (3, 0)
    elif kind == "zip64":
        doc.zip64 = True
    elif kind == "comment":
        doc.comment = draw(st.binary(max_size=40))
    else:
        doc.put("position", doc.array("position").astype(np.float32))
    b.note(GOOD, kind)


def n_meta_extras(draw: Any, b: Build, doc: NpzDoc, base: str) -> None:
    meta = doc.meta()
    kind = draw(st.sampled_from(["unknown key", "robot not text", "generator junk",
                                 "interface inline", "interface padded"]))
    if kind == "unknown key":
        meta[draw(st.text(max_size=5).filter(lambda k: k not in META_KEYS))] = draw(JSON)
    elif kind == "robot not text":
        meta["robot"] = draw(st.sampled_from([5, [], None, {"a": 1}, ""]))
    elif kind == "generator junk":
        meta["generator"] = draw(JSON)
    elif kind == "interface inline":
        meta["interface"] = INTERFACE[base].to_dict()
    elif INTERFACE[base].is_builtin:
        meta["interface"] = f" {INTERFACE[base].name}\t"
    doc.put_meta(meta)
    b.note(GOOD, f"meta {kind}: {json.dumps(meta)[:120]}")


def n_optional_values(draw: Any, b: Build, doc: NpzDoc, base: str) -> None:
    if "clearance" in doc.keys() and draw(st.booleans()):
        c = doc.array("clearance").copy()
        c[draw(st.integers(0, len(c) - 1))] = np.inf
        doc.put("clearance", c)
        b.note(GOOD, "a clearance of inf")
        return
    gone = [k for k in NPZ_OPTIONAL if k in doc.keys()]
    for k in gone:
        doc.drop(k)
    b.note(GOOD, f"optional arrays {gone} left out")


NPZ_COSMETIC = (n_compression, n_member_order, n_unknown_arrays, n_other_members, n_layouts,
                n_meta_extras, n_optional_values)


# --- semantic NPZ mutations ---


def _exotic(kind: str, like: np.ndarray, n: int) -> np.ndarray:
    shape = like.shape if like.shape else (n,)
    if kind == "object":
        out = np.empty(shape[:1], dtype=object)
        out[:] = [(None, "a", 1.5, {"x": 1})[i % 4] for i in range(shape[0])]
        return out
    if kind == "object same values":
        return like.astype(object)
    if kind == "complex":
        return like.astype(complex) if like.dtype.kind in "biuf" else np.zeros(shape, complex)
    if kind == "structured":
        return np.zeros(shape[:1], dtype=[("a", "<f8"), ("b", "<i4")])
    if kind == "string":
        return like.astype("U8") if like.shape else np.array([str(like[()])])
    if kind == "bytes":
        return (like.astype("S8") if like.shape else
                np.array(str(like[()]).encode("utf-8")))
    if kind == "datetime":
        return np.zeros(shape, dtype="M8[s]")
    if kind == "timedelta":
        return np.zeros(shape, dtype="m8[ms]")
    return np.zeros(shape, dtype="V8")


EXOTIC = ("object", "object same values", "complex", "structured", "string", "bytes",
          "datetime", "timedelta", "void")


def p_exotic_dtype(draw: Any, b: Build, doc: NpzDoc, base: str) -> None:
    key = _key(draw, doc)
    kind = draw(st.sampled_from(EXOTIC))
    like = doc.array(key)
    doc.put(key, _exotic(kind, like, len(doc.array("time"))))
    b.note(BAD, f"{key} as a {kind} array")


def p_exotic_unknown_member(draw: Any, b: Build, doc: NpzDoc, base: str) -> None:
    kind = draw(st.sampled_from(EXOTIC))
    doc.put("extra", _exotic(kind, np.arange(3.0), 3))
    b.note(BAD, f"an unknown array 'extra' of kind {kind} (every member is checked)")


def p_drop_required(draw: Any, b: Build, doc: NpzDoc, base: str) -> None:
    key = _key(draw, doc, NPZ_REQUIRED)
    doc.drop(key)
    b.note(BAD, f"no array {key!r}")


def p_lying_header(draw: Any, b: Build, doc: NpzDoc, base: str) -> None:
    key = _key(draw, doc, [k for k in (*NPZ_REQUIRED, *NPZ_OPTIONAL) if k != "meta"])
    a = np.ascontiguousarray(doc.array(key))
    data = a.tobytes()
    descr = np.lib.format.dtype_to_descr(a.dtype)
    kind = draw(st.sampled_from(["bigger", "fewer bytes", "more bytes", "shape", "huge",
                                 "header text", "magic"]))
    if kind == "bigger":
        shape = (a.shape[0] * draw(st.sampled_from([2, 1000, 10**6, 2**40])), *a.shape[1:])
        raw = _npy_raw(_header(descr, shape), data)
    elif kind == "fewer bytes":
        raw = _npy_raw(_header(descr, a.shape), data[: -draw(st.integers(1, len(data)))])
    elif kind == "more bytes":
        raw = _npy_raw(_header(descr, a.shape), data + b"\x00" * draw(st.integers(1, 64)))
    elif kind in ("shape", "huge"):
        dims = (st.integers(-3, 20) if kind == "shape" else
                st.sampled_from([-1, -(2**31), 2**31, 2**32, 2**62, 2**63, 2**64, 2**70]))
        shape = draw(st.lists(dims, max_size=3).map(tuple).filter(lambda s: s != a.shape))
        raw = _npy_raw(_header(descr, shape), data)
    elif kind == "header text":
        text = draw(st.sampled_from([
            "{'descr': '<f8', 'fortran_order': False}",
            _header(descr, a.shape)[:-2] + "'x': 1, }",
            "[1, 2]", "{'descr': 'bogus', 'fortran_order': False, 'shape': (2,), }",
            _header(descr, a.shape, "no"),
            _header(descr, tuple(float(s) for s in a.shape)),
            "__import__('os').system('true')", "{" * 200, "",
            _header(descr, a.shape) + "x" * 20000,
        ]))
        raw = _npy_raw(text, data)
    else:
        raw = _npy_raw(_header(descr, a.shape), data,
                       magic=draw(st.sampled_from([b"\x93NUMPX", b"NUMPY\x93", b""])))
    doc.put(key, raw)
    b.note(BAD, f"{key}: .npy header lies ({kind})")


def p_header_maybe(draw: Any, b: Build, doc: NpzDoc, base: str) -> None:
    key = _key(draw, doc, [k for k in (*NPZ_REQUIRED, *NPZ_OPTIONAL) if k != "meta"])
    a = np.ascontiguousarray(doc.array(key))
    data = a.tobytes()
    descr = np.lib.format.dtype_to_descr(a.dtype)
    kind = draw(st.sampled_from(["descr", "fortran flag", "version", "subarray"]))
    if kind == "descr":
        d = draw(st.sampled_from(["<f4", "<i2", "|b1", "<c16", "|O", "<U3", "|S8", "<M8[s]",
                                  ">f8", "<f16", "<f2", "<u8", "|V8", "<i8"]))
        raw = _npy_raw(_header(d, a.shape), data)
    elif kind == "fortran flag":
        raw = _npy_raw(_header(descr, a.shape, True), data)
    elif kind == "version":
        v = draw(st.sampled_from([(0, 0), (1, 1), (2, 0), (3, 0), (4, 0), (255, 255)]))
        raw = _npy_raw(_header(descr, a.shape), data, v)
    else:
        if a.ndim != 2:
            raw = _npy_raw(_header((descr, (1,)), a.shape), data)
        else:
            raw = _npy_raw(_header((descr, (a.shape[1],)), a.shape[:1]), data)
    doc.put(key, raw)
    b.note(MAYBE, f"{key}: .npy header changed ({kind})")


def p_container(draw: Any, b: Build, doc: NpzDoc, base: str) -> None:
    kind = draw(st.sampled_from(["bare npy", "empty", "random bytes", "csv text", "empty zip",
                                 "zip of a csv", "npz inside a zip"]))
    if kind == "bare npy":
        b.edits.append(Whole(_npy(doc.array("time"))))
    elif kind == "empty":
        b.edits.append(Whole(b""))
    elif kind == "random bytes":
        b.edits.append(Whole(draw(st.binary(min_size=1, max_size=300))))
    elif kind == "csv text":
        b.edits.append(Whole(base_bytes(base, ".csv")))
    elif kind == "empty zip":
        doc.members = []
    elif kind == "zip of a csv":
        doc.members = [("demo.csv", base_bytes(base, ".csv"))]
    else:
        doc.members = [("demo.npz", base_bytes(base, ".npz"))]
    b.note(BAD, kind)


def _meta_value(draw: Any, base: str) -> tuple[str, str]:
    """A meta JSON text that must be refused, and what it is."""
    kind = draw(st.sampled_from(["not json", "not an object", "interface type",
                                 "interface value", "interface dict", "no interface"]))
    if kind == "not json":
        text = draw(st.sampled_from(["", "{", "{'interface': 'sip-puff'}", "interface=sip-puff",
                                     HUGE_INT_JSON, "[" * 100_000, '{"interface": "sip-puff"'])
                    | st.text(max_size=30).filter(_not_json_object))
    elif kind == "not an object":
        text = json.dumps(draw(st.one_of(st.lists(JSON, max_size=3), st.integers(), st.floats(),
                                         st.text(max_size=10), st.none(), st.booleans())))
    elif kind == "interface type":
        text = json.dumps({"interface": draw(st.sampled_from([5, 1.5, True, [], ["sip-puff"],
                                                              None]))})
    elif kind == "interface value":
        text = json.dumps({"interface": draw(st.sampled_from(BAD_INTERFACE_VALUES))})
    elif kind == "interface dict":
        text = json.dumps({"interface": draw(st.sampled_from(
            [json.loads(v) for v in BAD_INTERFACE_VALUES
             if v.startswith("{") and _is_json(v) and v not in (HUGE_INT_JSON, DEEP_JSON)]))})
    else:
        text = json.dumps({"robot": "xarm7", "generator": "ifrecon"})
    return text, kind


def _is_json(s: str) -> bool:
    try:
        json.loads(s)
    except (ValueError, RecursionError):
        return False
    return True


def _not_json_object(s: str) -> bool:
    try:
        return not isinstance(json.loads(s), dict)
    except (ValueError, RecursionError):
        return True


def p_meta(draw: Any, b: Build, doc: NpzDoc, base: str) -> None:
    _interface_files(b, INTERFACE[base])
    if draw(st.integers(0, 4)) == 0:
        kind = draw(st.sampled_from(["bytes", "1-d", "number", "2-d"]))
        text = str(doc.array("meta")[()])
        value = {"bytes": np.array(text.encode()), "1-d": np.array([text]),
                 "number": np.array(5), "2-d": np.array([[text]])}[kind]
        doc.put("meta", value)
        b.note(BAD, f"meta as {kind}")
        return
    text, kind = _meta_value(draw, base)
    doc.put_meta(text)
    b.note(BAD, f"meta {kind}: {text[:80]!r}")


def p_meta_sibling_toml(draw: Any, b: Build, doc: NpzDoc, base: str) -> None:
    text, verdict, label, _ = draw(toml_mutations(INTERFACE[base], MAX_MODE[base]))
    b.files[f"{DEMO_DIR}/iface.toml"] = fixed(text)
    meta = doc.meta()
    meta["interface"] = "iface.toml"
    doc.put_meta(meta)
    b.note(verdict, f"meta interface 'iface.toml', a TOML file beside it: {label}")


def p_meta_good_paths(draw: Any, b: Build, doc: NpzDoc, base: str) -> None:
    _interface_files(b, INTERFACE[base])
    meta = doc.meta()
    meta["interface"] = draw(st.sampled_from(GOOD_INTERFACE_PATHS))
    doc.put_meta(meta)
    b.note(GOOD, f"meta interface {meta['interface']!r} beside it")


def p_meta_random(draw: Any, b: Build, doc: NpzDoc, base: str) -> None:
    meta = draw(st.dictionaries(st.sampled_from([*META_KEYS, "x"]), JSON, max_size=4))
    doc.put_meta(meta)
    b.note(MAYBE, f"meta {json.dumps(meta)[:100]}")


def p_wrong_shape(draw: Any, b: Build, doc: NpzDoc, base: str) -> None:
    n = len(doc.array("time"))
    options: dict[str, Callable[[np.ndarray], np.ndarray]] = {
        "position (N, 2)": lambda a: a[:, :2], "position (3, N)": lambda a: a.T,
        "orientation (N, 3)": lambda a: a[:, :3], "time (N, 1)": lambda a: a[:, None],
        "time 0-d": lambda a: a[0], "gripper (N, 2)": lambda a: np.c_[a, a],
        "mode (N, 1)": lambda a: a[:, None], "mask (N, 6)": lambda a: a[:, :6],
        "mask (N, 8)": lambda a: np.c_[a, a[:, :1]], "clearance (N, 1)": lambda a: a[:, None],
        "joints (N,)": lambda a: a[:, 0], "joints (N, 0)": lambda a: a[:, :0],
        "joints (N, 3, 1)": lambda a: a[:, :, None], "position empty": lambda a: a[:0],
        "time empty": lambda a: a[:0], "mode 0-d": lambda a: a[0],
    }
    usable = [k for k in options if k.split()[0] in doc.keys()]
    kind = draw(st.sampled_from(usable))
    key = kind.split()[0]
    doc.put(key, np.array(options[kind](doc.array(key))))
    b.note(BAD, f"{kind} (N = {n})")


def p_mismatched_length(draw: Any, b: Build, doc: NpzDoc, base: str) -> None:
    key = _key(draw, doc, ("time", "position", "orientation", "gripper", "mode", "mask",
                           *NPZ_OPTIONAL))
    a = doc.array(key)
    kind = draw(st.sampled_from(["one row short", "one row", "one row more"]))
    new = {"one row short": a[:-1], "one row": a[:1],
           "one row more": np.concatenate([a, a[-1:]])}[kind]
    if key == "time" and kind == "one row more":
        new = np.r_[a, a[-1] + 1.0]
    doc.put(key, np.array(new))
    b.note(BAD, f"{key}: {kind}")


def p_bad_values(draw: Any, b: Build, doc: NpzDoc, base: str) -> None:
    n = len(doc.array("time"))
    r = draw(st.integers(0, n - 1))
    mode = doc.array("mode")
    k = INTERFACE[base].n_modes
    kinds = ["time equal", "time nan", "time inf", "time reversed", "position nan",
             "position inf", "orientation scaled", "orientation zero", "orientation nan",
             "gripper high", "gripper low", "gripper nan", "mode high", "mode negative",
             "mode fraction", "mode against mask", "mask 2", "mask flip", "mask half",
             "mask nan"]
    kinds += [f"{key} {v}" for key in NPZ_OPTIONAL if key in doc.keys() for v in ("nan",)]
    kinds += ["joints inf"] if "joints" in doc.keys() else []
    kind = draw(st.sampled_from(kinds))
    key, what = kind.split(" ", 1)
    a = doc.array(key).copy()
    single = [i for i in range(n) if mode[i] != 0]
    if key == "time":
        if what == "equal":
            i = max(r, 1)
            a[i] = a[i - 1]
        elif what == "reversed":
            a = a[::-1].copy()
        else:
            a[r] = np.nan if what == "nan" else np.inf
    elif key in ("position", "joints"):
        a[r, draw(st.integers(0, a.shape[1] - 1))] = np.nan if what == "nan" else np.inf
    elif key == "orientation":
        a[r] = {"scaled": a[r] * draw(st.floats(1.002, 1e6) | st.floats(0, 0.998)),
                "zero": 0.0, "nan": np.nan}[what]
    elif key == "gripper":
        a[r] = {"high": draw(st.floats(1 + 1e-6, 1e300)), "low": -draw(st.floats(1e-6, 1e300)),
                "nan": np.nan}[what]
    elif key == "clearance":
        a[r] = np.nan
    elif key == "mode":
        if what == "fraction":
            a = a.astype(float)
            a[r] = 1.5
        elif what == "against mask":
            i = draw(st.sampled_from(single))
            a[i] = draw(st.sampled_from([m for m in range(1, k + 1) if m != mode[i]]))
            r = i
        else:
            a[r] = k + draw(st.integers(1, 10**6)) if what == "high" else -1
    else:  # mask
        if what == "flip":
            i = draw(st.sampled_from(single))
            a[i, draw(st.integers(0, 6))] ^= True
            r = i
        else:
            a = a.astype({"2": np.int64, "half": float, "nan": float}[what])
            a[r, draw(st.integers(0, 6))] = {"2": 2, "half": 0.5, "nan": np.nan}[what]
    doc.put(key, a)
    b.note(BAD, f"{kind} (row {r})")


def p_maybe_values(draw: Any, b: Build, doc: NpzDoc, base: str) -> None:
    kind = draw(st.sampled_from(["huge position", "time scaled", "tiny steps", "mode 0",
                                 "zero lifted mask", "clearance -inf", "gripper noise"]))
    n = len(doc.array("time"))
    r = draw(st.integers(0, n - 1))
    if kind == "huge position":
        a = doc.array("position").copy()
        a[r, draw(st.integers(0, 2))] = draw(st.sampled_from([1e308, -1.7976931348623157e308]))
        doc.put("position", a)
    elif kind in ("time scaled", "tiny steps"):
        t = doc.array("time")
        doc.put("time", t * 1e300 if kind == "time scaled" else np.arange(n) * 5e-324)
    elif kind == "mode 0":
        a = doc.array("mode").copy()
        a[r] = 0
        doc.put("mode", a)
    elif kind == "zero lifted mask":
        a = doc.array("mode").copy()
        m = doc.array("mask").copy()
        a[r], m[r] = 0, False
        doc.put("mode", a)
        doc.put("mask", m)
    elif kind == "clearance -inf":
        if "clearance" in doc.keys():
            a = doc.array("clearance").copy()
            a[r] = -np.inf
            doc.put("clearance", a)
    else:
        doc.put("gripper", np.array(draw(st.lists(st.floats(0, 1), min_size=n, max_size=n))))
    b.note(MAYBE, f"{kind} (row {r})")


def p_zip_structure(draw: Any, b: Build, doc: NpzDoc, base: str) -> None:
    kind = draw(st.sampled_from(["duplicate member", "renamed member", "member is a folder",
                                 "compression method", "encrypted flag", "utf-8 flag",
                                 "declared size", "crc", "local header offset"]))
    keys = doc.keys()
    i = draw(st.sampled_from([j for j, (n, _) in enumerate(doc.members)
                              if n[:-4] in NPZ_REQUIRED and n.endswith(".npy")]))
    if kind == "duplicate member":
        key = _key(draw, doc, NPZ_REQUIRED)
        doc.members.insert(draw(st.integers(0, len(doc.members))),
                           (key + ".npy", doc.array(key).copy()))
    elif kind in ("renamed member", "member is a folder"):
        key = _key(draw, doc, NPZ_REQUIRED)
        new = draw(st.sampled_from([f"{key.capitalize()}.npy", f"{key}.NPY", key,
                                    f"dir/{key}.npy", f"{key}.npy.npy", f"{key}.npz",
                                    f" {key}.npy"]))
        if kind == "member is a folder":
            new = f"{key}.npy/"
        doc.members[doc.index(key)] = (new, b"" if new.endswith("/") else doc.array(key))
        kind += f" {key}.npy → {new}"
    elif kind == "compression method":
        method = draw(st.sampled_from([1, 6, 8, 9, 12, 14, 93, 98, 99]))
        b.edits.append(ZipPatch(i, 10, "<H", method))
        if draw(st.booleans()):
            b.edits.append(ZipPatch(i, 8, "<H", method, local=True))
        kind += f" {method}"
    elif kind == "encrypted flag":
        b.edits.append(ZipPatch(i, 8, "<H", bits=0x1))
    elif kind == "utf-8 flag":
        b.edits.append(ZipPatch(i, 8, "<H", bits=0x800))
        b.edits.append(ZipPatch(i, 46, "<B", draw(st.sampled_from([0xFF, 0xC3, 0x80]))))
    elif kind == "declared size":
        b.edits.append(ZipPatch(i, 24, "<I", draw(st.sampled_from([0, 1, 2**31, 2**32 - 1]))))
    elif kind == "crc":
        b.edits.append(ZipPatch(i, 16, "<I", draw(st.integers(0, 2**32 - 1))))
    else:
        b.edits.append(ZipPatch(i, 42, "<I", draw(st.sampled_from([1, 2**31, 2**32 - 1]))))
    b.note(BAD, f"zip: {kind} (member {i} of {len(keys)})")


def p_bytes(draw: Any, b: Build, doc: NpzDoc, base: str) -> None:
    kind = draw(st.sampled_from(["truncate", "flip", "insert", "append", "prepend"]))
    if kind == "truncate":
        b.edits.append(Truncate(draw(st.integers(0, 10**6))))
        # A cut inside an archive comment leaves the archive whole.
        b.note(MAYBE if doc.comment else BAD, f"truncated {b.edits[-1]}")
        return
    if kind == "flip":
        edits: list[Callable[[bytes], bytes]] = draw(st.lists(
            st.builds(Flip, st.integers(0, 10**6), st.integers(1, 255)), min_size=1,
            max_size=8))
    elif kind == "insert":
        edits = [Insert(draw(st.integers(0, 10**6)), draw(st.binary(min_size=1, max_size=8)))]
    elif kind == "append":
        edits = [Insert(-1, draw(st.binary(min_size=1, max_size=100)))]
    else:
        edits = [Insert(0, draw(st.binary(min_size=1, max_size=100)))]
    b.edits += edits
    b.note(MAYBE, f"bytes: {edits}")


NPZ_SEMANTIC: tuple[NpzOp, ...] = (
    p_exotic_dtype, p_exotic_unknown_member, p_drop_required, p_lying_header, p_header_maybe,
    p_container, p_meta, p_meta_sibling_toml, p_meta_good_paths, p_meta_random, p_wrong_shape,
    p_mismatched_length, p_bad_values, p_maybe_values, p_zip_structure, p_bytes,
)


@st.composite
def npz_cases(draw: Any, chaos: bool = False) -> Case:
    """An NPZ case: valid base, cosmetic changes, one semantic mutation (``chaos``: several)."""
    base = draw(st.sampled_from(BASE_NAMES))
    doc = npz_doc(base)
    b = Build(target=f"{DEMO_DIR}/demo.npz")
    b.labels.append(f"base {base}")
    for op in draw(st.lists(st.sampled_from(NPZ_COSMETIC), max_size=2, unique=True)):
        op(draw, b, doc, base)
    ops = (draw(st.lists(st.sampled_from(NPZ_SEMANTIC), min_size=2, max_size=4)) if chaos
           else [draw(st.sampled_from(NPZ_SEMANTIC))])
    for op in ops:
        needs = {"time", "mode", "mask", "meta"}
        if chaos and not needs <= {k for k in doc.keys() if isinstance(
                doc.members[doc.index(k)][1], np.ndarray)}:
            break
        _apply(op, draw, b, doc, base, chaos)
    if chaos:
        b.force = MAYBE
    return _npz_case(b, doc)


def npz_example(base: str, edit: Callable[[NpzDoc], Any], verdict: str, label: str,
                edits: Iterable[Callable[[bytes], bytes]] = (), with_toml: bool = False,
                ) -> Case:
    doc = npz_doc(base)
    edit(doc)
    b = Build(target=f"{DEMO_DIR}/demo.npz", edits=list(edits))
    if with_toml:
        _interface_files(b, INTERFACE[base])
    b.note(verdict, label)
    return _npz_case(b, doc)


def _put(key: str, fn: Callable[[np.ndarray], Any]) -> Callable[[NpzDoc], None]:
    return lambda doc: doc.put(key, fn(doc.array(key)))


def _raw(key: str, header: Callable[[np.ndarray], str], data: Callable[[np.ndarray], bytes]
         ) -> Callable[[NpzDoc], None]:
    def edit(doc: NpzDoc) -> None:
        a = np.ascontiguousarray(doc.array(key))
        doc.put(key, _npy_raw(header(a), data(a)))
    return edit


def _meta(text: str) -> Callable[[NpzDoc], None]:
    return lambda doc: doc.put_meta(text)


NPZ_EXAMPLES = [
    npz_example("plain5", lambda d: None, BAD, "truncated by one byte", edits=[Truncate(-1)]),
    npz_example("plain5", lambda d: None, BAD, "truncated in the middle", edits=[Truncate(700)]),
    npz_example("plain5", lambda d: None, MAYBE, "one byte flipped", edits=[Flip(300, 0xFF)]),
    npz_example("plain5", _put("time", lambda a: a.astype(object)), BAD, "time as objects"),
    npz_example("plain5", _put("position", lambda a: a.astype(complex)), BAD,
                "position complex"),
    npz_example("plain5", _put("gripper", lambda a: np.zeros(len(a), "f8,i4")), BAD,
                "gripper structured"),
    npz_example("plain5", _put("mode", lambda a: a.astype("U3")), BAD, "mode as strings"),
    npz_example("plain5", _put("time", lambda a: a.astype("M8[s]")), BAD, "time datetime64"),
    npz_example("plain5", _raw("position", lambda a: _header("<f8", (10**9, 3)),
                               lambda a: a.tobytes()), BAD,
                "position's header declares (1e9, 3) over 5 rows of data"),
    npz_example("plain5", lambda d: None, BAD, "a bare .npy named .npz",
                edits=[Whole(_npy(np.arange(5.0)))]),
    npz_example("plain5", lambda d: None, BAD, "an empty file", edits=[Whole(b"")]),
    npz_example("plain5", _meta("{not json"), BAD, "meta not JSON"),
    npz_example("plain5", _meta("[1, 2]"), BAD, "meta a JSON list"),
    npz_example("plain5", _meta('{"interface": 5}'), BAD, "meta interface 5"),
    npz_example("plain5", _meta('{"interface": "../x.toml"}'), BAD,
                "meta interface '../x.toml' (the file exists)", with_toml=True),
    npz_example("plain5", lambda d: d.drop("mask"), BAD, "no mask array"),
    npz_example("plain5", _put("position", lambda a: a[:, :2]), BAD, "position (N, 2)"),
    npz_example("plain5", _put("gripper", lambda a: a[:-1]), BAD, "gripper one row short"),
    npz_example("plain5", _raw("time", lambda a: _header("<f8", (-1, -1)),
                               lambda a: a[:1].tobytes()), BAD,
                "time's header declares shape (-1, -1) over 8 bytes"),
    npz_example("plain5", _raw("time", lambda a: _header("<f8", (2**32, 2**32)),
                               lambda a: b""), BAD,
                "time's header declares (2**32, 2**32) over no data (the product wraps to 0)"),
    npz_example("plain5", _raw("time", lambda a: _header("<f8", (2**64,)),
                               lambda a: a.tobytes()), BAD,
                "time's header declares shape (2**64,)"),
    npz_example("plain5", lambda d: None, BAD, "utf-8 flag on a member name that is not UTF-8",
                edits=[ZipPatch(0, 8, "<H", bits=0x800), ZipPatch(0, 46, "<B", 0xFF)]),
    npz_example("plain5", lambda d: None, BAD, "a member's compression method set to LZMA",
                edits=[ZipPatch(0, 10, "<H", 14), ZipPatch(0, 8, "<H", 14, local=True)]),
    # Byte 38 is the first byte of time.npy's compressed data (30-byte header + its name).
    npz_example("plain5", lambda d: setattr(d, "compression", zipfile.ZIP_DEFLATED), BAD,
                "deflated, the first compressed byte flipped", edits=[Flip(38, 0x55)]),
    npz_example("plain5", lambda d: setattr(d, "compression", zipfile.ZIP_LZMA), BAD,
                "LZMA, a compressed byte flipped", edits=[Flip(42, 0x01)]),
    npz_example("plain5", lambda d: setattr(d, "compression", zipfile.ZIP_BZIP2), BAD,
                "bzip2, a compressed byte flipped", edits=[Flip(45, 0x55)]),
    npz_example("plain5", _meta('{"interface": ' + json.dumps(HUGE_INT_JSON[:-1]) + "}"), BAD,
                "meta interface: a string that is JSON with a 5001-digit integer"),
    npz_example("plain5", _meta('{"interface": 1' + "0" * 5000 + "}"), BAD,
                "meta with a 5001-digit integer"),
    npz_example("plain5", _meta("[" * 100_000), BAD, "meta nested 100000 deep"),
    npz_example("rich", lambda d: None, GOOD, "unchanged"),
]


@settings(FUZZ, max_examples=180)
@given(case=npz_cases())
@example(case=NPZ_EXAMPLES[0])  # truncated by one byte
@example(case=NPZ_EXAMPLES[3])  # an object array
@example(case=NPZ_EXAMPLES[8])  # a header declaring more data than the member holds
def test_malformed_npz_exits_2_and_changes_nothing(case: Case) -> None:
    check_case(case)


@settings(FUZZ, max_examples=60)
@given(case=npz_cases(chaos=True))
def test_randomly_damaged_npz_exits_2_or_0(case: Case) -> None:
    check_case(case)


def test_listed_npz_cases() -> None:
    """The issue's list of NPZ damage, one explicit case each (collected, then reported)."""
    _check_all(NPZ_EXAMPLES)


# --------------------------------------------------------------------------------------------
# Interface TOML files


BROKEN_TOML = (
    'modes = [["vx"]', 'modes = [["vx"]]]', "modes == 1", "= 1",
    'modes = [["vx"]]\nmodes = [["vy"]]', '[modes]\nx = 1', 'name = "a\nmodes = [["vx"]]',
    'modes = [["vx"],\n', "modes = [[vx]]", 'modes = [["vx"]] cycles = true',
    'name = """', "\x00", 'modes = [["vx"]]\n[cycles]\n', "cycles = 1" + "0" * 5000,
    "modes = " + "[" * 5000 + "]" * 5000, "modes = " + "[" * 600 + "]" * 600,
    "modes = [[" + '"vx",' * 3 + "]]",
)


@st.composite
def toml_mutations(draw: Any, iface: Interface, max_mode: int
                   ) -> tuple[str | bytes, str, str, str]:
    """A TOML interface file for a demo of ``iface`` using modes 1 … ``max_mode``.

    Returns (contents, verdict, label, culprit): culprit "toml" when the file itself is wrong,
    "demo" when the file is fine but the demonstration does not fit it.
    """
    d: dict[str, Any] = iface.to_dict()
    modes = [list(m) for m in iface.modes]
    kind = draw(st.sampled_from([
        "good", "syntax", "syntax maybe", "unknown key", "modes not lists", "unknown dimension",
        "no modes", "empty mode", "dimension twice", "dimension repeated", "frame", "cycles",
        "name", "modes missing", "too few modes", "not utf-8", "empty file", "random",
    ]))
    verdict, culprit = BAD, "toml"
    if kind == "good":
        for key in ("name", "cycles", "frame"):
            if draw(st.booleans()) and key != "name":
                d[key] = draw(st.sampled_from({"cycles": [True, False],
                                               "frame": ["base", "tool"]}[key]))
        if draw(st.booleans()):
            d["name"] = draw(st.text(st.characters(codec="ascii", categories=["L", "N"]),
                                     min_size=1, max_size=8))
        items = draw(st.permutations(list(d.items())))
        text = "# an interface\n" + toml_text(dict(items)).replace(" = ", "   =\t")
        return text, GOOD, f"valid TOML, keys {[k for k, _ in items]}", "toml"
    if kind == "syntax":
        text = draw(st.sampled_from(BROKEN_TOML))
        return text, BAD, f"broken TOML {text[:40]!r}", "toml"
    if kind == "syntax maybe":
        text = toml_text(d)
        e: Callable[[bytes], bytes] = draw(st.one_of(
            st.builds(Insert, st.integers(0, 10**4),
                      st.sampled_from([b"[", b"]", b'"', b"=", b"{", b"\n", b"#", b"\\"])),
            st.builds(Truncate, st.integers(0, 10**4))))
        return e(text.encode()), MAYBE, f"TOML edited {e}", "toml"
    if kind == "unknown key":
        key = draw(st.from_regex(r"[A-Za-z_][A-Za-z0-9_-]{0,8}", fullmatch=True)
                   .filter(lambda k: k not in ("name", "cycles", "frame", "modes")))
        d[key] = draw(st.sampled_from([1, "x", True, [["vx"]]]))
    elif kind == "modes not lists":
        d["modes"] = draw(st.sampled_from([5, "vx", [1, 2], ["vx"], [[1]], {"a": 1},
                                           [["vx"], "vy"], [[["vx"]]], True, 1.5]))
    elif kind == "unknown dimension":
        i = draw(st.integers(0, len(modes) - 1))
        modes[i][draw(st.integers(0, len(modes[i]) - 1))] = draw(
            st.sampled_from(["VX", "v_x", "", " vx", "x", "g ", "grip"])
            | st.text(max_size=5).filter(lambda s: s not in DIMENSIONS))
        d["modes"] = modes
    elif kind == "no modes":
        d["modes"] = []
    elif kind == "empty mode":
        modes.insert(draw(st.integers(0, len(modes))), [])
        d["modes"] = modes
    elif kind == "dimension twice":
        i, j = draw(st.lists(st.integers(0, len(modes) - 1), min_size=2, max_size=2,
                             unique=True)) if len(modes) > 1 else (0, 0)
        if i == j:
            modes.append([modes[0][0]])
        else:
            modes[j].append(modes[i][0])
        d["modes"] = modes
    elif kind == "dimension repeated":
        i = draw(st.integers(0, len(modes) - 1))
        modes[i].append(modes[i][0])
        d["modes"] = modes
    elif kind == "frame":
        d["frame"] = draw(st.sampled_from(["world", "Base", "TOOL", "", 1, True, []])
                          | st.text(max_size=5).filter(lambda s: s not in ("base", "tool")))
    elif kind == "cycles":
        d["cycles"] = draw(st.sampled_from(["true", "false", 1, 0, [], "yes", 1.0]))
    elif kind == "name":
        d["name"] = draw(st.sampled_from(["", "  ", "\t", 5, [], True]))
    elif kind == "modes missing":
        del d["modes"]
    elif kind == "too few modes":
        if max_mode > 1:
            d["modes"] = modes[: draw(st.integers(1, max_mode - 1))]
            culprit = "demo"
        else:
            d["modes"] = []
    elif kind == "not utf-8":
        text = toml_text(d).encode()
        at = draw(st.integers(0, len(text)))
        return text[:at] + draw(st.sampled_from(NOT_UTF8)) + text[at:], BAD, kind, "toml"
    elif kind == "empty file":
        return "", BAD, kind, "toml"
    else:
        d = draw(st.fixed_dictionaries({}, optional={
            "modes": st.lists(st.lists(st.sampled_from(DIMENSIONS), max_size=3), max_size=8),
            "cycles": st.sampled_from([True, False, 1, "x"]),
            "frame": st.sampled_from(["base", "tool", "world"]),
            "name": st.sampled_from(["a", "", "sip-puff"]),
        }))
        verdict = MAYBE
    return toml_text(d), verdict, f"{kind}: {json.dumps(d)[:100]}", culprit


@st.composite
def toml_cases(draw: Any) -> Case:
    """A valid demonstration with ``--interface FILE.toml``, the TOML file damaged."""
    base = draw(st.sampled_from(BASE_NAMES))
    ext = draw(st.sampled_from([".csv", ".npz"]))
    target = f"{DEMO_DIR}/demo{ext}"
    where = draw(st.sampled_from(["cfg/iface.toml", f"{DEMO_DIR}/iface.toml",
                                  "cfg/odd name ü.toml"]))
    files: dict[str, Payload] = {target: fixed(base_bytes(base, ext))}
    place = draw(st.sampled_from(["file"] * 8 + ["folder", "missing"]))
    if place == "file":
        text, verdict, label, culprit = draw(toml_mutations(INTERFACE[base], MAX_MODE[base]))
        files[where] = fixed(text)
    else:
        verdict, label, culprit = BAD, f"--interface names a {place} path", "toml"
        if place == "folder":
            files[where] = DIRECTORY
    # A TOML file that is itself wrong must be named; one that may be a valid interface the
    # demonstration does not fit may be reported on the demonstration.
    blame = (where,) if culprit == "toml" and verdict == BAD else (target, where)
    return Case(f"base {base}{ext}; {label}", verdict, tuple(files.items()), target,
                f"{ROOT}/{where}", (), blame)


def toml_example(text: str, label: str, verdict: str = BAD) -> Case:
    return Case(label, verdict, ((f"{DEMO_DIR}/demo.csv", fixed(base_bytes("rich", ".csv"))),
                                 ("cfg/iface.toml", fixed(text))),
                f"{DEMO_DIR}/demo.csv", f"{ROOT}/cfg/iface.toml", (), ("cfg/iface.toml",))


SIP_TOML = toml_text(SIP_PUFF.to_dict())
TOML_EXAMPLES = [
    toml_example('modes = [["vx"]', "invalid TOML"),
    toml_example(SIP_TOML + "colour = 1\n", "unknown key"),
    toml_example("modes = 5\n", "modes not a list"),
    toml_example('modes = [["vx"], ["vy"], ["vz"], ["wx"], ["wy"], ["wz"], ["grip"]]\n',
                 "unknown dimension 'grip'"),
    toml_example("modes = []\n", "no modes"),
    toml_example('modes = [["vx"], ["vy", "vx"], ["vz"], ["wx"], ["wy"], ["wz"], ["g"]]\n',
                 "vx in two modes"),
    toml_example(SIP_TOML.replace('"base"', '"world"'), "frame 'world'"),
    toml_example(SIP_TOML.replace("true", '"yes"'), "cycles 'yes'"),
    toml_example("cycles = 1" + "0" * 5000 + "\n" + SIP_TOML, "a 5001-digit integer"),
    toml_example("modes = " + "[" * 5000 + "]" * 5000 + "\n", "arrays nested 5000 deep"),
    toml_example(SIP_TOML, "valid", GOOD),
]


@settings(FUZZ, max_examples=100)
@given(case=toml_cases())
@example(case=TOML_EXAMPLES[0])  # invalid TOML
@example(case=TOML_EXAMPLES[5])  # a dimension in two modes
def test_malformed_interface_toml_exits_2_and_changes_nothing(case: Case) -> None:
    check_case(case)


def test_listed_toml_cases() -> None:
    """The issue's list of TOML damage, one explicit case each (collected, then reported)."""
    _check_all(TOML_EXAMPLES)


# --------------------------------------------------------------------------------------------
# A pickle that would run code, and the real entry point


class _Plant:
    """Unpickling this creates the file ``path``: proof that a pickle was run."""

    def __init__(self, path: str) -> None:
        self.path = path

    def __reduce__(self) -> tuple[Any, ...]:
        return (open, (self.path, "w"))


def _pickle_npz(marker: Path) -> bytes:
    arrays = dict(base_arrays("plain5"))
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for name, a in arrays.items():
            if name == "time":
                f = io.BytesIO()
                np.lib.format.write_array_header_1_0(
                    f, {"descr": "|O", "fortran_order": False, "shape": (1,)})
                z.writestr(name + ".npy", f.getvalue() + pickle.dumps(
                    np.array([_Plant(str(marker))], dtype=object), protocol=2))
            else:
                z.writestr(name + ".npy", _npy(a))
    return buf.getvalue()


def test_a_pickled_member_is_never_unpickled(tmp_path) -> None:
    marker = tmp_path / "pwned"
    f = tmp_path / "in" / "demo.npz"
    f.parent.mkdir()
    f.write_bytes(_pickle_npz(marker))
    for argv in (["metrics", str(f)], ["reconstruct", str(f), "-o", str(tmp_path / "o.npz")]):
        status, err = _run(argv)
        assert status == 2 and str(f) in err and "Traceback" not in err, err
    assert not marker.exists()
    assert not (tmp_path / "o.npz").exists()


def test_the_console_entry_point_exits_2_without_a_traceback(tmp_path) -> None:
    inp = tmp_path / "in"
    inp.mkdir()
    (tmp_path / "x.toml").write_text(SIP_TOML)
    plain = base_bytes("plain5", ".csv").decode()
    (inp / "junk.csv").write_text(plain.replace("0.002,", "zwei,", 1))
    (inp / "escape.csv").write_text(plain.replace("# interface: sip-puff",
                                                  "# interface: ../x.toml"))
    (inp / "cut.npz").write_bytes(base_bytes("plain5", ".npz")[:-40])
    marker = tmp_path / "pwned"
    (inp / "pickle.npz").write_bytes(_pickle_npz(marker))
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    out = tmp_path / "out"
    runs = [
        (inp / "junk.csv", ["metrics", str(inp / "junk.csv")]),
        (inp / "escape.csv", ["reconstruct", str(inp / "escape.csv"), "-o", str(out / "e.csv")]),
        (inp / "cut.npz", ["metrics", str(inp / "cut.npz")]),
        (inp / "pickle.npz", ["reconstruct", str(inp / "pickle.npz"), "-o",
                              str(out / "p.npz")]),
    ]
    code = "from ifrecon.cli import entry_point; entry_point()"
    procs = [(path, subprocess.Popen([sys.executable, "-c", code, *argv], cwd=tmp_path,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True))
             for path, argv in runs]
    for path, proc in procs:
        _, err = proc.communicate(timeout=120)
        assert proc.returncode == 2, (path, err)
        assert "Traceback" not in err and "internal error" not in err, err
        assert str(path) in err, err
    assert not marker.exists()
    assert not out.exists() or not any(out.iterdir())
    assert {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()} == before

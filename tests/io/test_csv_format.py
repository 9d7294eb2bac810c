"""ifrecon/io/csv_format.py: reading and writing CSV demonstrations."""

import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import ifrecon.io.csv_format as fmt
from ifrecon import BadDemonstration, Demonstration, load, save
from ifrecon.io import IgnoredColumnsWarning
from ifrecon.io.csv_format import write_csv
from ifrecon.version import GENERATOR
from tests.conftest import simple_demo


def _write_csv(path, header, rows):
    path.write_text(",".join(header) + "\n" + "\n".join(",".join(map(str, r)) for r in rows))


HEADER = ["time", "x", "y", "z", "qx", "qy", "qz", "qw", "gripper", "mode"]


def _rows(n=4):
    return [[0.01 * k, 0.001 * k, 0, 0.3, 0, 0, 0, 1, 0, 1] for k in range(n)]


def test_column_order_is_free_and_unknown_columns_warn(tmp_path):
    f = tmp_path / "d.csv"
    header = ["note", *reversed(HEADER)]
    _write_csv(f, header, [["a", *reversed(r)] for r in _rows()])
    with pytest.warns(IgnoredColumnsWarning, match="note"):
        d = load(f, "sip-puff")
    np.testing.assert_allclose(d.position[:, 0], [0, 0.001, 0.002, 0.003])


def test_missing_column_is_named(tmp_path):
    f = tmp_path / "d.csv"
    _write_csv(f, [h for h in HEADER if h != "qw"], [r[:7] + r[8:] for r in _rows()])
    with pytest.raises(BadDemonstration, match="no column 'qw'") as err:
        load(f, "sip-puff")
    assert str(f) in str(err.value)


def test_bad_number_names_column_row_and_line(tmp_path):
    f = tmp_path / "d.csv"
    rows = _rows()
    rows[2][3] = "high"
    _write_csv(f, HEADER, rows)
    with pytest.raises(BadDemonstration, match=r"field 'z' row 2 \(line 4\): found 'high'"):
        load(f, "sip-puff")


def test_non_monotonic_time_names_the_line(tmp_path):
    f = tmp_path / "d.csv"
    rows = _rows()
    rows[3][0] = 0.0
    _write_csv(f, HEADER, rows)
    with pytest.raises(BadDemonstration, match=r"'time' row 3 \(line 5\)"):
        load(f, "sip-puff")


def test_ragged_row(tmp_path):
    f = tmp_path / "d.csv"
    rows = _rows()
    rows[1] = rows[1][:-1]
    _write_csv(f, HEADER, rows)
    with pytest.raises(BadDemonstration, match=r"row 1 \(line 3\): found 9 fields"):
        load(f, "sip-puff")


def test_missing_interface_is_explained(tmp_path):
    f = tmp_path / "d.csv"
    _write_csv(f, HEADER, _rows())
    with pytest.raises(BadDemonstration, match="interface"):
        load(f)


def test_partial_mask_columns_rejected(tmp_path):
    f = tmp_path / "d.csv"
    _write_csv(f, [*HEADER, "mask_vx"], [[*r, 1] for r in _rows()])
    with pytest.raises(BadDemonstration, match="mask_vy"):
        load(f, "sip-puff")


def test_reading_does_not_warn_for_known_columns(tmp_path, pick_place):
    f = tmp_path / "d.csv"
    save(pick_place, f)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load(f)


# ------------------------------------------------------------------ exact round trip
FINITE = st.floats(allow_nan=False, allow_infinity=False)
EXTREMES = st.sampled_from([0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1e-300,
                            1e-7, 1e-5, 0.1 + 0.2, 1e21, 1.7976931348623157e308, -1e308])
SETTINGS = settings(deadline=None, max_examples=60, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])


def _bits(a):
    return None if a is None else np.ascontiguousarray(a).tobytes()


def _fields(d):
    return [_bits(getattr(d, f, None)) for f in ("time", "position", "orientation", "gripper",
                                                  "mode", "mask", "clearance", "joints")]


@st.composite
def demos(draw):
    n = draw(st.integers(2, 40))
    values = st.one_of(FINITE, EXTREMES)
    steps = draw(st.lists(st.floats(1e-9, 1e6), min_size=n, max_size=n))
    start = draw(st.floats(-1e9, 1e9))
    time = start + np.cumsum(steps)
    if not (np.diff(time) > 0).all():
        time = np.arange(n) * 0.01
    quat = np.array(draw(st.lists(st.lists(st.floats(-1, 1), min_size=4, max_size=4),
                                  min_size=n, max_size=n)))
    quat[np.linalg.norm(quat, axis=1) < 1e-3] = [0.0, 0.0, 0.0, 1.0]
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    grid = st.lists(st.lists(values, min_size=3, max_size=3), min_size=n, max_size=n)
    clearance = draw(st.lists(st.one_of(values, st.just(np.inf), st.just(-np.inf)),
                              min_size=n, max_size=n))
    joints = draw(st.lists(st.lists(values, min_size=2, max_size=2), min_size=n, max_size=n))
    mode = np.array(draw(st.lists(st.integers(0, 7), min_size=n, max_size=n)))
    mask = np.array(draw(st.lists(st.lists(st.booleans(), min_size=7, max_size=7),
                                  min_size=n, max_size=n)))
    from ifrecon.core.interface import load_interface

    mask[mode > 0] = load_interface("sip-puff").mask(mode[mode > 0])
    gripper = draw(st.lists(st.one_of(st.floats(0, 1), st.sampled_from([-0.0, 5e-324, 1.0])),
                            min_size=n, max_size=n))
    return Demonstration(time, np.array(draw(grid)), quat, gripper, mode, "sip-puff",
                         mask=mask, clearance=clearance, joints=joints)


@SETTINGS
@given(demo=demos())
def test_save_then_load_returns_every_float_bit_for_bit(demo, tmp_path):
    f = tmp_path / "d.csv"
    write_csv(demo, f)
    assert _fields(load(f)) == _fields(demo)


@SETTINGS
@given(demo=demos())
def test_every_written_number_reads_back_with_python_float(demo, tmp_path):
    f = tmp_path / "d.csv"
    write_csv(demo, f)
    lines = f.read_text(encoding="utf-8").splitlines()
    header = lines[2].split(",")
    rows = [line.split(",") for line in lines[3:]]
    for name, values in (("x", demo.position[:, 0]), ("clearance", demo.clearance),
                         ("joint_2", demo.joints[:, 1]), ("gripper", demo.gripper)):
        tokens = [r[header.index(name)] for r in rows]
        assert _bits(np.array([float(t) for t in tokens])) == _bits(values)
    if "mask_g" in header:
        assert {r[header.index("mask_g")] for r in rows} <= {"0", "1"}
    assert all(r[header.index("mode")].isdigit() for r in rows)
    table = np.loadtxt(f, delimiter=",", skiprows=3, ndmin=2)
    assert _bits(table[:, header.index("joint_1")]) == _bits(demo.joints[:, 0])


def test_how_special_floats_are_written(tmp_path):
    d = simple_demo(7, clearance=[-0.0, np.inf, 1e21, 1e-7, 0.1 + 0.2, 1e-5, 5e-324])
    f = tmp_path / "d.csv"
    write_csv(d, f)
    lines = f.read_text(encoding="utf-8").splitlines()
    assert lines[:3] == ["# generator: " + GENERATOR, "# interface: sip-puff",
                         ",".join([*HEADER, "clearance"])]
    clearance = [line.split(",")[-1] for line in lines[3:]]
    assert clearance == ["-0", "inf", "1e+21", "1e-7", "0.30000000000000004", "0.00001",
                         "5e-324"]
    assert lines[4].split(",")[HEADER.index("mode")] == "1"


def test_rows_are_written_in_order_a_block_at_a_time(tmp_path, monkeypatch):
    d = simple_demo(1000, joints=np.random.default_rng(0).uniform(-3, 3, (1000, 3)))
    whole = tmp_path / "whole.csv"
    write_csv(d, whole)
    calls = []
    real = fmt._floats
    monkeypatch.setattr(fmt, "_floats", lambda block: calls.append(len(block[0])) or real(block))
    monkeypatch.setattr(fmt, "_WRITE_CHUNK", 64)
    blocks = tmp_path / "blocks.csv"
    write_csv(d, blocks)
    assert calls == [64] * 15 + [40]
    assert blocks.read_bytes() == whole.read_bytes()


# ------------------------------------------------------------------ Arrow's reader and the fallback
def _no_slow_path(monkeypatch):
    def refuse(*args):
        raise AssertionError("the row-by-row parser was used")

    monkeypatch.setattr(fmt, "_parse_slow", refuse)


def _spy_slow_path(monkeypatch):
    used = []
    real = fmt._parse_slow
    monkeypatch.setattr(fmt, "_parse_slow", lambda *a: used.append(1) or real(*a))
    return used


def test_an_ordinary_file_is_read_by_arrow(tmp_path, monkeypatch, pick_place):
    f = tmp_path / "d.csv"
    save(pick_place, f)
    _no_slow_path(monkeypatch)
    assert _fields(load(f)) == _fields(pick_place)


@pytest.mark.parametrize("eol", ["\n", "\r\n", "\r"])
def test_arrow_finds_the_rows_after_a_bom_and_non_ascii_metadata(tmp_path, monkeypatch, eol):
    f = tmp_path / "d.csv"
    text = eol.join(["# robot: bräs-arm 機械", "# generator: ünïcode", "", ",".join(HEADER),
                     *(",".join(map(repr, r)) for r in _rows()), ""])
    f.write_bytes(b"\xef\xbb\xbf" + text.encode("utf-8"))
    _no_slow_path(monkeypatch)
    d = load(f, "sip-puff")
    assert d.robot == "bräs-arm 機械"
    np.testing.assert_array_equal(d.time, [0.0, 0.01, 0.02, 0.03])


def test_random_floats_written_with_repr_read_back_bit_for_bit(tmp_path, monkeypatch):
    rng = np.random.default_rng(7)
    values = rng.integers(0, 2**64, 200_000, dtype=np.uint64).view(np.float64)
    values = values[np.isfinite(values)]
    values[:1000] = rng.integers(0, 2**52, 1000, dtype=np.uint64).view(np.float64)  # subnormal
    rows = len(values) // 2
    v = values.tolist()  # Python floats: repr() is Python's shortest round-trip form
    f = tmp_path / "d.csv"
    body = "\n".join(f"{k},{v[2 * k]!r},{v[2 * k + 1]!r},0.3,0,0,0,1,0,1" for k in range(rows))
    f.write_text(",".join(HEADER) + "\n" + body + "\n")
    _no_slow_path(monkeypatch)
    d = load(f, "sip-puff")
    assert _bits(d.position[:, :2]) == _bits(values[:2 * rows].reshape(rows, 2))


def test_arrow_and_python_round_long_decimals_alike(tmp_path, monkeypatch):
    rng = np.random.default_rng(3)
    tokens = []
    for _ in range(20_000):
        digits = "".join(map(str, rng.integers(0, 10, rng.integers(1, 40))))
        if rng.random() < 0.3:  # halfway cases: 17 digits, a 5, zeros, maybe a last 1
            digits = digits[:17] + "5" + "0" * int(rng.integers(0, 20)) + ("1" if rng.random()
                                                                            < 0.5 else "")
        cut = int(rng.integers(0, len(digits) + 1))
        tokens.append(f"{'-' if rng.random() < 0.5 else ''}{digits[:cut]}.{digits[cut:]}0"
                      f"e{int(rng.integers(-340, 260))}")  # 40 digits e260 stays finite
    f = tmp_path / "d.csv"
    body = "\n".join(f"{k},{t},0,0.3,0,0,0,1,0,1" for k, t in enumerate(tokens))
    f.write_text(",".join(HEADER) + "\n" + body + "\n")
    _no_slow_path(monkeypatch)
    d = load(f, "sip-puff")
    assert _bits(d.position[:, 0]) == _bits(np.array([float(t) for t in tokens]))


@pytest.mark.parametrize(("label", "edit"), [
    ("a comment line between rows", lambda lines: lines.insert(3, "# paused")),
    ("a comment line of as many fields", lambda lines: lines.insert(3, "#0" + ",0" * 9)),
    ("a line of blanks", lambda lines: lines.insert(2, "   ")),
    ("a quoted number", lambda lines: lines.__setitem__(2, lines[2].replace("0.3", '"0.3"'))),
    ("numbers with underscores refused, in an unknown column accepted",
     lambda lines: [lines.__setitem__(i, line + (",note" if i == 0 else ",1_000"))
                    for i, line in enumerate(lines)]),
])
def test_what_arrow_refuses_the_row_by_row_parser_reads(tmp_path, monkeypatch, label, edit):
    lines = [",".join(HEADER), *(",".join(map(str, r)) for r in _rows())]
    edit(lines)
    f = tmp_path / "d.csv"
    f.write_text("\n".join(lines) + "\n")
    used = _spy_slow_path(monkeypatch)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IgnoredColumnsWarning)
        d = load(f, "sip-puff")
    assert used, label
    np.testing.assert_array_equal(d.time, [0.0, 0.01, 0.02, 0.03])
    np.testing.assert_array_equal(d.position[:, 2], 0.3)


@pytest.mark.parametrize(("token", "message"), [
    ("nan", r"field 'x' row 2 \(line 4\): found nan; expected a finite number"),
    ("nan(1)", r"field 'x' row 2 \(line 4\): found 'nan\(1\)'; expected a number"),
    ("1_0", r"field 'x' row 2 \(line 4\): found '1_0'; expected a number"),
    ("inf", r"field 'x' row 2 \(line 4\): found inf; expected a finite number"),
    ("", r"field 'x' row 2 \(line 4\): found ''; expected a number"),
])
def test_a_bad_value_is_named_as_by_the_row_by_row_parser(tmp_path, token, message):
    rows = _rows()
    rows[2][1] = token
    f = tmp_path / "d.csv"
    _write_csv(f, HEADER, rows)
    with pytest.raises(BadDemonstration, match=message):
        load(f, "sip-puff")


TOKENS = st.one_of(
    st.floats(allow_nan=False).map(repr),
    st.sampled_from(["0", "-0", "+1", ".5", "5.", " 2", "3 ", "\t4", "1e400", "1e-400", "inf",
                     "-Infinity", "nan", "NaN", "nan(2)", "", "x", "1_0", '"1"', "#1", "0x1",
                     "\u00a01", "1\x00", "\ufeff1"]),
)
LINES = st.sampled_from(["", "   ", "# note", "  # note, with, commas", "\t"])


@st.composite
def csv_files(draw):
    header = list(HEADER)
    if draw(st.booleans()):
        header.insert(draw(st.integers(0, len(header))), "note")
    rows = []
    for k in range(draw(st.integers(0, 6))):
        if draw(st.integers(0, 9)) == 0:
            rows.append(draw(LINES))
        fields = [repr(0.01 * k) if h == "time" else draw(TOKENS) if draw(st.integers(0, 4))
                  == 0 else repr(draw(st.floats(-1, 1))) for h in header]
        if draw(st.integers(0, 19)) == 0:
            fields.pop()
        rows.append(",".join(fields))
    eol = draw(st.sampled_from(["\n", "\r\n", "\r"]))
    text = eol.join(["# interface: sip-puff", ",".join(header), *rows]) + draw(
        st.sampled_from(["", eol]))
    return (draw(st.sampled_from(["", "\ufeff"])) + text).encode("utf-8")


def _outcome(path):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            table = fmt.read_table(path)
            result = [{k: (v.shape, _bits(v)) for k, v in part.items()}
                      for part in (table.columns, table.blocks)]
        except BadDemonstration as err:
            result = str(err)
    return result, [str(w.message) for w in caught]


@settings(SETTINGS, max_examples=300)
@given(data=csv_files())
def test_arrow_reads_what_the_row_by_row_parser_reads_and_fails_alike(data, tmp_path_factory,
                                                                      monkeypatch):
    f = tmp_path_factory.mktemp("csv") / "d.csv"
    f.write_bytes(data)
    fast = _outcome(f)
    with monkeypatch.context() as m:
        m.setattr(fmt, "_parse_arrow", lambda *a: None)
        slow = _outcome(f)
    assert fast == slow

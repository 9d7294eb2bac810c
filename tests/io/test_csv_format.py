"""ifrecon/io/csv_format.py: reading and writing CSV demonstrations."""

import warnings

import numpy as np
import pytest

from ifrecon import BadDemonstration, load, save
from ifrecon.io import IgnoredColumnsWarning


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

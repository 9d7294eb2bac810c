import warnings

import numpy as np
import pytest

from ifrecon import BadDemonstration, load, reconstruct, save
from ifrecon.exceptions import BadInput
from ifrecon.io import IgnoredColumnsWarning
from tests.conftest import simple_demo


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_raw_round_trip_is_exact(tmp_path, pick_place, suffix):
    path = tmp_path / f"demo{suffix}"
    save(pick_place, path)
    back = load(path)
    assert back.equals(pick_place)


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_lifted_round_trip_keeps_the_mask(tmp_path, pick_place, suffix):
    lifted = reconstruct(pick_place).demo
    assert lifted.is_lifted
    path = tmp_path / f"lifted{suffix}"
    save(lifted, path)
    back = load(path)
    assert back.equals(lifted)
    assert back.mask.sum(axis=1).max() > 1


def test_round_trip_with_joints(tmp_path):
    d = simple_demo(joints=np.random.default_rng(0).normal(size=(5, 7)))
    for suffix in (".csv", ".npz"):
        save(d, tmp_path / f"j{suffix}")
        assert load(tmp_path / f"j{suffix}").equals(d)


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


def test_unknown_extension_and_missing_file(tmp_path):
    with pytest.raises(BadInput, match="unknown file type"):
        save(simple_demo(), tmp_path / "d.txt")
    with pytest.raises(BadInput, match="no such file"):
        load(tmp_path / "nope.csv")


def test_atomic_write_leaves_no_temporary_and_keeps_old_file_on_error(tmp_path):
    f = tmp_path / "d.csv"
    save(simple_demo(), f)
    before = f.read_bytes()

    class Boom(Exception):
        pass

    from ifrecon.io.atomic import atomic_write

    with pytest.raises(Boom), atomic_write(f) as handle:
        handle.write("partial")
        raise Boom
    assert f.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.csv"]


def test_corrupt_npz(tmp_path):
    f = tmp_path / "d.npz"
    f.write_bytes(b"not a zip")
    with pytest.raises(BadDemonstration, match="NPZ"):
        load(f)


def test_reading_does_not_warn_for_known_columns(tmp_path, pick_place):
    f = tmp_path / "d.csv"
    save(pick_place, f)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load(f)

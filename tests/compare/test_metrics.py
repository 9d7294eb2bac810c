import json

import numpy as np
import pytest

from ifrecon import compare, demo_metrics, reconstruct
from ifrecon.compare.metrics import (
    active_dimensions,
    angular_path,
    block_dimensions,
    dimension_shares,
    mode_switches,
    path_length,
    twist,
)
from ifrecon.exceptions import BadParameter
from tests.helpers import runs


def test_exact_small_case():
    d = runs([(1, 100, {"vx": 1e-3}), (2, 1, {}), (3, 100, {"vz": 2e-3}), (6, 50, {"wz": 0.01})])
    assert path_length(d) == pytest.approx(0.1 + 0.2)
    assert angular_path(d) == pytest.approx(0.5)
    v = twist(d)
    assert v[0, 0] == pytest.approx(0.1) and v[150, 2] == pytest.approx(0.2)
    assert v[-1, 5] == pytest.approx(1.0)
    assert mode_switches(d) == 3
    shares = dimension_shares(d)
    assert shares.sum() == pytest.approx(1.0)
    assert shares[1] == pytest.approx(250 / 251) and shares[0] == pytest.approx(1 / 251)


def test_activity_thresholds():
    d = runs([(1, 100, {"vx": 1e-5})])  # 1 mm/s is below the 5 mm/s default
    assert not active_dimensions(d).any()


def test_table1_counts_dimensions_in_sequence_within_a_block():
    g = np.r_[np.zeros(301), np.ones(200)]
    d = runs([(1, 150, {"vx": 1e-3}), (2, 150, {"vy": 1e-3}), (7, 100, {}),
              (3, 100, {"vz": 1e-3})], gripper=g[:501])
    rec = reconstruct(d)
    assert block_dimensions(rec) == [2, 0, 1]
    assert demo_metrics(d, rec=rec).max_block_dimensions == 2


def test_comparison_reports_percent_change_and_serialises(pick_place):
    rec = reconstruct(pick_place)
    raw = demo_metrics(pick_place, rec=rec)
    lifted = demo_metrics(rec.demo)
    cmp = compare({"raw": [raw], "reconstructed": [lifted]})
    s = cmp.summary()
    expected = 100 * (lifted.duration_s - raw.duration_s) / raw.duration_s
    assert s["reconstructed"]["duration_s"]["change_pct"] == pytest.approx(expected)
    assert s["reconstructed"]["duration_s"]["change_pct"] < 0
    assert "Table 1" in str(cmp) and "(-" in str(cmp)
    assert json.loads(cmp.to_json())["table1"]["mean"] == raw.max_block_dimensions


def test_compare_needs_raw_and_equal_lengths(pick_place):
    m = demo_metrics(pick_place)
    with pytest.raises(BadParameter):
        compare({"smoothed": [m]})
    with pytest.raises(BadParameter):
        compare({"raw": [m], "smoothed": [m, m]})

import numpy as np
import pytest

from ifrecon import BadDemonstration, Demonstration
from ifrecon.exceptions import UnknownInterface
from tests.conftest import simple_demo


def test_valid_demo_derives_the_mask_from_mode_and_interface():
    d = simple_demo()
    assert d.mask.shape == (5, 7)
    assert d.mask[:, 0].all() and not d.mask[:, 1:].any()


def test_inputs_are_copied_not_modified_and_outputs_are_read_only():
    q = np.tile([0.0, 0.0, 0.0, 1.0001], (5, 1))
    before = q.copy()
    d = simple_demo(orientation=q)
    np.testing.assert_array_equal(q, before)
    assert abs(np.linalg.norm(d.orientation[0]) - 1.0) < 1e-15
    with pytest.raises(ValueError):
        d.position[0, 0] = 1.0


@pytest.mark.parametrize(
    ("changes", "field", "row"),
    [
        ({"time": [0.0, 0.01, 0.01, 0.03, 0.04]}, "time", 2),
        ({"time": [0.0, 0.01, float("nan"), 0.03, 0.04]}, "time", 2),
        ({"position": np.r_[np.zeros((3, 3)), [[0, np.nan, 0]], np.zeros((1, 3))]},
         "position", 3),
        ({"orientation": np.r_[np.tile([0, 0, 0, 1.0], (4, 1)), [[0, 0, 0, 0.0]]]},
         "orientation", 4),
        ({"orientation": np.r_[[[0, 0, 0, 1.5]], np.tile([0, 0, 0, 1.0], (4, 1))]},
         "orientation", 0),
        ({"gripper": [0, 0, 1.2, 0, 0]}, "gripper", 2),
        ({"mode": [1, 1, 8, 1, 1]}, "mode", 2),
        ({"mode": [1, 0, 1, 1, 1]}, "mode", 1),
        ({"mode": [1, 1, 1.5, 1, 1]}, "mode", 2),
    ],
)
def test_bad_values_name_the_field_and_first_bad_row(changes, field, row):
    with pytest.raises(BadDemonstration) as err:
        simple_demo(**changes)
    assert err.value.field == field
    assert err.value.row == row
    assert f"'{field}'" in str(err.value) and f"row {row}" in str(err.value)


def test_shape_mismatch_is_rejected():
    with pytest.raises(BadDemonstration, match="'gripper'.*4 rows"):
        simple_demo(gripper=np.zeros(4))
    with pytest.raises(BadDemonstration, match="'position'.*shape"):
        simple_demo(position=np.zeros((5, 2)))


def test_explicit_mask_must_match_single_modes_but_is_free_in_lifted_rows():
    mask = np.zeros((5, 7), dtype=bool)
    mask[:, 0] = True
    mask[2, 1] = True
    with pytest.raises(BadDemonstration, match="'mask' row 2"):
        simple_demo(mask=mask)
    d = simple_demo(mask=mask, mode=[1, 1, 0, 1, 1])
    assert d.is_lifted and d.mask[2, :2].all()


def test_unknown_interface_lists_the_builtins():
    with pytest.raises(UnknownInterface, match="sip-puff"):
        simple_demo(interface="sip_and_puff")


def test_too_few_samples():
    with pytest.raises(BadDemonstration, match="at least 2 samples"):
        simple_demo(n=1)


def test_duration_and_len():
    d = simple_demo()
    assert len(d) == 5 and d.duration == pytest.approx(0.04)


def test_clearance_nan_rejected_inf_allowed():
    with pytest.raises(BadDemonstration, match="'clearance' row 1"):
        simple_demo(clearance=[1.0, np.nan, 1, 1, 1])
    d = simple_demo(clearance=[np.inf] * 5)
    assert np.isinf(d.clearance).all()


def test_demonstration_with_joints():
    d = Demonstration(**{**simple_demo().__dict__, "joints": np.zeros((5, 7)), "mask": None})
    assert d.joints is not None and d.joints.shape == (5, 7)


def test_quaternions_within_1e_12_of_unit_norm_are_kept_bit_for_bit():
    q = np.tile([0.0, 0.0, 0.0, 1.0], (5, 1))
    q[1, 3] = 1.0 + 4e-13  # inside the rounding limit: kept as given
    q[2, 3] = 1.0 + 4e-12  # outside it: renormalised
    d = simple_demo(orientation=q)
    assert d.orientation[1, 3] == q[1, 3] and d.orientation[2, 3] == 1.0
    np.testing.assert_array_equal(d.orientation[[0, 3, 4]], q[[0, 3, 4]])


@pytest.mark.parametrize("dtype", [np.int64, np.int32, np.uint8])
@pytest.mark.parametrize(("modes", "row"), [([1, 1, 8, 1, 1], 2), ([1, 0, 1, 1, 1], 1)])
def test_integer_mode_arrays_are_checked_as_lists_are(dtype, modes, row):
    with pytest.raises(BadDemonstration) as as_list:
        simple_demo(mode=modes)
    with pytest.raises(BadDemonstration) as as_array:
        simple_demo(mode=np.array(modes, dtype=dtype))
    assert str(as_array.value) == str(as_list.value) and as_array.value.row == row


def test_integer_mode_arrays_become_int64_copies():
    mode = np.array([1, 2, 3, 2, 1], dtype=np.int32)
    d = simple_demo(mode=mode)
    assert d.mode.dtype == np.int64 and d.mode.tolist() == mode.tolist()
    mode[0] = 5
    assert d.mode[0] == 1 and not d.mode.flags.writeable


def test_with_shares_the_arrays_it_keeps_and_still_copies_a_callers():
    demo = simple_demo()
    joints = np.zeros((len(demo), 7))
    moved = demo.with_(joints=joints)
    for name in ("time", "position", "orientation", "gripper", "mode"):
        assert getattr(moved, name) is getattr(demo, name), name  # no copy of what it keeps
        assert not getattr(moved, name).flags.writeable
    assert not np.shares_memory(moved.joints, joints)  # the caller's array: copied
    assert joints.flags.writeable  # and left as it was
    view = demo.position[:, :]  # read-only, but a view: another array's memory, copied
    assert not np.shares_memory(demo.with_(position=view.copy()).position, demo.position)
    again = demo.with_(position=view)
    assert again.position is not view and np.array_equal(again.position, demo.position)

import numpy as np
import pytest

from ifrecon import JOYSTICK, SIP_PUFF, load_interface
from ifrecon.exceptions import BadInterfaceFile, UnknownInterface


def test_builtin_interfaces_match_the_papers_figure_2():
    assert SIP_PUFF.modes == (("vx",), ("vy",), ("vz",), ("wx",), ("wy",), ("wz",), ("g",))
    assert JOYSTICK.modes == (("vx", "vy"), ("vz", "wz"), ("wx", "wy"), ("g",))
    assert SIP_PUFF.max_dimensions == 1 and JOYSTICK.max_dimensions == 2
    np.testing.assert_array_equal(JOYSTICK.mask(np.array([2])), [[0, 0, 1, 0, 0, 1, 0]])


def test_toml_interface(tmp_path):
    f = tmp_path / "head.toml"
    f.write_text('cycles = false\nframe = "tool"\nmodes = [["vx", "vy", "vz"], ["g"]]\n')
    iface = load_interface(str(f))
    assert iface.name == "head" and not iface.cycles and iface.frame == "tool"
    assert iface.n_modes == 2 and iface.max_dimensions == 3


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('modes = [["vx", "vq"]]', "'vq'"),
        ('modes = "vx"', "list of lists"),
        ("modes = []", "at least one mode"),
        ('modes = [["vx", "vx"]]', "repeats"),
        ('modes = [["vx"]]\nframe = "world"', "frame"),
        ('modes = [["vx"]]\ncolour = 1', "unknown keys"),
        ("modes = [[", "cannot read TOML"),
    ],
)
def test_bad_toml_interfaces_are_explained(tmp_path, text, message):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(BadInterfaceFile, match=message) as err:
        load_interface(f)
    assert str(f) in str(err.value)


def test_unknown_name():
    with pytest.raises(UnknownInterface, match="joystick"):
        load_interface("puff")


def test_a_mode_mask_is_a_new_array():
    mask = SIP_PUFF.mask(np.array([1, 2]))
    mask[:] = True
    np.testing.assert_array_equal(SIP_PUFF.mask(np.array([1, 2])), np.eye(7, dtype=bool)[:2])

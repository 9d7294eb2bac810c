"""ifrecon/io/npz_format.py: reading and writing NPZ demonstrations."""

import io
import json
import zipfile

import numpy as np
import pytest

from ifrecon import BadDemonstration, load, save
from ifrecon.core.trajectory import PoseTrajectory
from ifrecon.io import IgnoredColumnsWarning
from ifrecon.io.npz_format import read_arrays, write_npz
from tests.conftest import simple_demo


def test_corrupt_npz(tmp_path):
    f = tmp_path / "d.npz"
    f.write_bytes(b"not a zip")
    with pytest.raises(BadDemonstration, match="NPZ"):
        load(f)


def test_read_arrays_reads_only_the_arrays_asked_for(tmp_path):
    f = tmp_path / "d.npz"
    save(simple_demo(), f)
    assert set(read_arrays(f, only=("meta", "time"))) == {"meta", "time"}


def test_a_fortran_ordered_array_reads_back_in_its_shape(tmp_path):
    joints = np.asfortranarray(np.arange(35.0).reshape(5, 7))
    f = tmp_path / "d.npz"
    np.savez(f, joints=joints)
    back = read_arrays(f)["joints"]
    np.testing.assert_array_equal(back, joints)


def test_a_member_whose_data_does_not_fill_its_header_is_refused(tmp_path):
    f = tmp_path / "d.npz"
    save(simple_demo(10), f)
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": "<f8", "fortran_order": False,
                                               "shape": (20,)})
    buf.write(b"\0" * 80)  # 10 of the 20 float64 the header declares
    with zipfile.ZipFile(f, "a") as z:
        z.writestr("clearance.npy", buf.getvalue())
    with pytest.raises(BadDemonstration, match="fills its member exactly"):
        read_arrays(f)


def test_unknown_arrays_are_ignored_with_a_warning_naming_them(tmp_path):
    f = tmp_path / "d.npz"
    save(simple_demo(), f)
    with np.load(f) as z:
        arrays = {k: z[k] for k in z.files}
    np.savez(f, **arrays, colour=np.zeros(5))
    with pytest.warns(IgnoredColumnsWarning, match="colour"):
        assert load(f).equals(simple_demo())


def test_a_pose_trajectory_is_written_without_gripper_mode_or_interface(tmp_path):
    d = simple_demo()
    f = tmp_path / "p.npz"
    write_npz(PoseTrajectory(d.time, d.position, d.orientation, robot="xarm7"), f)
    arrays = read_arrays(f)
    assert set(arrays) == {"time", "position", "orientation", "meta"}
    meta = json.loads(str(arrays["meta"][()]))
    assert "interface" not in meta and meta["robot"] == "xarm7"
    assert meta["generator"].startswith("ifrecon")

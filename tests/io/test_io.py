"""ifrecon/io/__init__.py: load, save, load_trajectory, file_format, demo_files."""

import numpy as np
import pytest

from ifrecon import BadDemonstration, load, reconstruct, save
from ifrecon.core.demonstration import Demonstration
from ifrecon.core.trajectory import PoseTrajectory
from ifrecon.exceptions import BadInput
from ifrecon.io import demo_files, file_format, load_trajectory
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


def test_unknown_extension_and_missing_file(tmp_path):
    with pytest.raises(BadInput, match="unknown file type"):
        save(simple_demo(), tmp_path / "d.txt")
    with pytest.raises(BadInput, match="no such file"):
        load(tmp_path / "nope.csv")


# ------------------------------------------------------------- file_format
@pytest.mark.parametrize("name", ["d.txt", "d", "d.csv.bak", "d.npy"])
def test_file_format_refuses_an_unknown_suffix(name):
    with pytest.raises(BadInput, match=f"{name}: unknown file type"):
        file_format(name)


def test_file_format_ignores_the_suffix_case():
    assert file_format("D.CSV") == ".csv" and file_format("d.Npz") == ".npz"


# ------------------------------------------------------------- load
def test_load_of_a_folder_says_it_is_a_folder(tmp_path):
    folder = tmp_path / "d.csv"
    folder.mkdir()
    with pytest.raises(BadInput, match="is a folder"):
        load(folder)


# ------------------------------------------------------------- demo_files
def test_demo_files_of_a_folder_are_sorted_and_skip_hidden_and_other_files(tmp_path):
    for name in ("b.csv", "a.NPZ", "c.npz", ".hidden.csv", "._b.csv", "notes.txt"):
        (tmp_path / name).write_text("")
    (tmp_path / "sub.csv").mkdir()  # a folder, whatever its name
    assert [p.name for p in demo_files(tmp_path)] == ["a.NPZ", "b.csv", "c.npz"]


def test_demo_files_does_not_descend_into_subfolders(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "deep.csv").write_text("")
    (tmp_path / "top.csv").write_text("")
    assert demo_files(tmp_path) == [tmp_path / "top.csv"]


def test_demo_files_of_a_folder_without_demonstrations_is_refused(tmp_path):
    (tmp_path / ".hidden.csv").write_text("")
    with pytest.raises(BadInput, match="holds no .csv or .npz"):
        demo_files(tmp_path)


def test_demo_files_of_a_file_is_that_file(tmp_path):
    f = tmp_path / "one.npz"
    f.write_bytes(b"")
    assert demo_files(f) == [f]


def test_demo_files_refuses_a_missing_path(tmp_path):
    with pytest.raises(BadInput, match="no such file or directory"):
        demo_files(tmp_path / "gone.csv")


def test_demo_files_refuses_a_file_of_an_unknown_type(tmp_path):
    f = tmp_path / "notes.txt"
    f.write_text("")
    with pytest.raises(BadInput, match="unknown file type"):
        demo_files(f)


# ------------------------------------------------------------- load_trajectory
POSE_CSV = "time,x,y,z,qx,qy,qz,qw\n0,0.1,0,0.3,0,0,0,1\n0.01,0.2,0,0.3,0,0,0,1\n"


def test_load_trajectory_reads_a_pose_only_csv_as_a_pose_trajectory(tmp_path):
    f = tmp_path / "poses.csv"
    f.write_text(POSE_CSV)
    t = load_trajectory(f)
    assert type(t) is PoseTrajectory
    np.testing.assert_array_equal(t.position[:, 0], [0.1, 0.2])
    assert t.source == str(f)


def test_load_trajectory_reads_a_pose_only_npz_as_a_pose_trajectory(tmp_path):
    f = tmp_path / "poses.npz"
    np.savez(f, time=np.array([0.0, 0.01]), position=np.array([[0.1, 0, 0.3], [0.2, 0, 0.3]]),
             orientation=np.tile([0.0, 0, 0, 1], (2, 1)))
    t = load_trajectory(f)
    assert type(t) is PoseTrajectory
    np.testing.assert_array_equal(t.position[:, 0], [0.1, 0.2])


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_load_trajectory_reads_a_full_demonstration_as_a_demonstration(tmp_path, suffix):
    f = tmp_path / f"d{suffix}"
    save(simple_demo(), f)
    t = load_trajectory(f)
    assert isinstance(t, Demonstration) and t.equals(simple_demo())


def test_load_trajectory_drops_gripper_and_mode_without_an_interface(tmp_path):
    f = tmp_path / "d.csv"
    f.write_text("time,x,y,z,qx,qy,qz,qw,gripper,mode\n"
                 "0,0,0,0.3,0,0,0,1,0,1\n0.01,0,0,0.3,0,0,0,1,0,1\n")
    assert type(load_trajectory(f)) is PoseTrajectory


def test_load_trajectory_keep_all_refuses_to_drop_gripper_and_mode(tmp_path):
    f = tmp_path / "d.csv"
    f.write_text("time,x,y,z,qx,qy,qz,qw,gripper,mode\n"
                 "0,0,0,0.3,0,0,0,1,0,1\n0.01,0,0,0.3,0,0,0,1,0,1\n")
    with pytest.raises(BadDemonstration, match="interface"):
        load_trajectory(f, keep_all=True)


def test_load_trajectory_with_an_interface_reads_a_demonstration(tmp_path):
    f = tmp_path / "d.csv"
    f.write_text("time,x,y,z,qx,qy,qz,qw,gripper,mode\n"
                 "0,0,0,0.3,0,0,0,1,0,1\n0.01,0,0,0.3,0,0,0,1,0,1\n")
    t = load_trajectory(f, "sip-puff")
    assert isinstance(t, Demonstration) and t.interface.name == "sip-puff"


# ------------------------------------------------------------- save
@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_save_writes_a_pose_trajectory_that_reads_back_as_one(tmp_path, suffix):
    d = simple_demo(6)
    poses = PoseTrajectory(d.time, d.position, d.orientation)
    out = save(poses, tmp_path / f"p{suffix}")
    assert out == tmp_path / f"p{suffix}"
    back = load_trajectory(out)
    assert type(back) is PoseTrajectory
    np.testing.assert_array_equal(back.position, poses.position)
    np.testing.assert_array_equal(back.time, poses.time)

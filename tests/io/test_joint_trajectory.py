"""Back to the robot (io/joint_trajectory.py): a JointTrajectory bag that rosbags reads back,
and CSV files of time and joint angles that read back bit for bit."""

import csv

import numpy as np
import pytest

from ifrecon.core.dataset import Episode, build
from ifrecon.exceptions import BadInput
from ifrecon.io.joint_trajectory import to_joint_csv, to_joint_trajectory_bag, velocities
from tests.conftest import simple_demo

NAMES = [f"joint{k}" for k in range(1, 8)]


def _dataset():
    eps = []
    for k, n in enumerate((40, 25)):
        d = simple_demo(n)
        t = d.time - d.time[0]
        joints = 0.1 * (k + 1) * np.sin(np.outer(t, np.arange(1, 8)))
        eps.append(Episode(d.with_(joints=joints), f"demo{k}.csv", True, task="t"))
    return build(eps, "kinematic")


def test_the_bag_holds_one_joint_trajectory_an_episode_that_rosbags_reads_back(tmp_path):
    pytest.importorskip("rosbags")
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    ds = _dataset()
    out = to_joint_trajectory_bag(ds, tmp_path / "traj", joint_names=NAMES)
    assert (out / "metadata.yaml").is_file()
    with AnyReader([out], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        (conn,) = reader.connections
        assert (conn.topic, conn.msgtype) == ("/joint_trajectory",
                                              "trajectory_msgs/msg/JointTrajectory")
        msgs = [reader.deserialize(raw, conn.msgtype) for _, _, raw in reader.messages()]
    assert len(msgs) == 2
    for msg, e in zip(msgs, ds.episodes, strict=True):
        assert list(msg.joint_names) == NAMES
        t = e.demo.time - e.demo.time[0]
        got_t = np.array([p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec
                          for p in msg.points])
        np.testing.assert_allclose(got_t, t, atol=1e-9)
        np.testing.assert_array_equal(np.array([p.positions for p in msg.points]),
                                      e.demo.joints)
        v = np.array([p.velocities for p in msg.points])
        np.testing.assert_allclose(v, velocities(t, e.demo.joints))
        assert not v[0].any() and not v[-1].any()  # from rest, to rest


def test_the_csv_reads_back_bit_for_bit_with_the_joint_names(tmp_path):
    ds = _dataset()
    out = to_joint_csv(ds, tmp_path / "csv", joint_names=NAMES)
    files = sorted(out.glob("*.csv"))
    assert [f.name for f in files] == ["episode_000.csv", "episode_001.csv"]
    for f, e in zip(files, ds.episodes, strict=True):
        rows = list(csv.reader(f.open()))
        assert rows[0] == ["time", *NAMES]
        values = np.array([[float(x) for x in r] for r in rows[1:]])
        np.testing.assert_array_equal(values[:, 0], e.demo.time - e.demo.time[0])
        np.testing.assert_array_equal(values[:, 1:], e.demo.joints)


def test_episodes_without_joints_or_names_are_refused_before_anything_is_written(tmp_path):
    ds = build([Episode(simple_demo(20), "a.csv", None, task="t")], "paper")
    with pytest.raises(BadInput, match=r"episode 0 \(a.csv\) has no joint angles; export "
                                       r"with --robot"):
        to_joint_csv(ds, tmp_path / "x", joint_names=NAMES)
    with pytest.raises(BadInput, match="joint names are not known; give --robot"):
        to_joint_csv(_dataset(), tmp_path / "y", joint_names=[])
    with pytest.raises(BadInput, match="has 7 joints, the robot 6"):
        to_joint_csv(_dataset(), tmp_path / "z", joint_names=NAMES[:6])
    assert not any(tmp_path.iterdir())


def test_export_cli_writes_the_kinematic_lifts_joint_trajectories(tmp_path, xarm):
    pytest.importorskip("rosbags")
    from ifrecon import save
    from ifrecon.cli import main
    from tests.lift.scripts import TILT_THEN_LOWER, from_home

    save(from_home(xarm, TILT_THEN_LOWER), tmp_path / "demo.csv")
    out = tmp_path / "csv"
    assert main(["export", str(tmp_path / "demo.csv"), "--format", "joint-csv", "--robot",
                 "xarm7", "-o", str(out)]) == 0
    rows = list(csv.reader((out / "episode_000.csv").open()))
    assert rows[0] == ["time", *xarm.joint_names]
    values = np.array([[float(x) for x in r] for r in rows[1:]])
    assert (xarm.margins(values[:, 1:]) >= 0).all()
    assert main(["export", str(tmp_path / "demo.csv"), "--format", "joint-csv", "-o",
                 str(tmp_path / "none")]) == 2  # the paper's lift has no joints

"""Feasibility-only inputs: any timed pose trajectory is enough to check or view."""

import json

import numpy as np
import pytest

from ifrecon import load, save
from ifrecon.cli import main
from ifrecon.core.trajectory import PoseTrajectory
from ifrecon.exceptions import BadDemonstration
from ifrecon.io import load_trajectory
from tests.kinematics_helpers import demo_from_joints

POSE_HEADER = "time,x,y,z,qx,qy,qz,qw"


def _poses_only(path, demo):
    rows = [POSE_HEADER] + [",".join(repr(float(v)) for v in (t, *p, *q))
                            for t, p, q in zip(demo.time, demo.position, demo.orientation)]
    path.write_text("\n".join(rows) + "\n")
    return path


@pytest.fixture
def sweep(xarm):
    path = np.tile(xarm.home, (80, 1))
    path[:, 0] = np.linspace(0, 0.3, 80)
    return demo_from_joints(xarm, path)


def test_a_pose_only_csv_is_a_pose_trajectory(tmp_path, sweep):
    f = _poses_only(tmp_path / "p.csv", sweep)
    traj = load_trajectory(f)
    assert isinstance(traj, PoseTrajectory) and len(traj) == 80
    np.testing.assert_array_equal(traj.position, sweep.position)
    with pytest.raises(BadDemonstration, match="no column 'gripper'"):
        load(f)  # lifting still needs the gripper and modes


def test_a_full_demonstration_file_reads_as_a_demonstration(tmp_path, sweep):
    f = tmp_path / "d.csv"
    save(sweep, f)
    assert load_trajectory(f).equals(sweep)


def test_check_takes_a_pose_only_file_and_writes_its_joints(tmp_path, sweep, capsys):
    f = _poses_only(tmp_path / "p.csv", sweep)
    out = tmp_path / "j.npz"
    assert main(["check", str(f), "--robot", "xarm7", "--json", "--write-joints",
                 str(out)]) == 0
    assert json.loads(capsys.readouterr().out)["feasible"] is True
    written = load_trajectory(out)
    assert isinstance(written, PoseTrajectory) and written.joints.shape == (80, 7)
    assert main(["check", str(out), "--robot", "xarm7"]) == 0


def test_check_feasibility_of_a_pose_trajectory_equals_that_of_its_demonstration(xarm, sweep):
    from ifrecon.feasibility.check import check_feasibility

    poses = PoseTrajectory.of(sweep.with_(joints=None))
    a = check_feasibility(poses, xarm)
    b = check_feasibility(sweep.with_(joints=None), xarm)
    assert a.feasible and b.feasible
    np.testing.assert_array_equal(a.joints, b.joints)


def test_view_takes_a_pose_only_file(tmp_path, sweep, capsys):
    pytest.importorskip("meshcat")
    f = _poses_only(tmp_path / "p.csv", sweep)
    out = tmp_path / "v.html"
    assert main(["view", str(f), "--robot", "xarm7", "--html", str(out)]) == 0
    assert '<meta name="generator" content="ifrecon' in out.read_text()[:2000]


def test_write_joints_refuses_to_drop_modes_it_cannot_read(tmp_path, sweep, capsys):
    f = tmp_path / "d.csv"
    save(sweep, f)
    lines = [line for line in f.read_text().splitlines() if not line.startswith("# interface")]
    f.write_text("\n".join(lines) + "\n")
    assert main(["check", str(f), "--robot", "xarm7"]) == 0  # a check needs poses only
    assert main(["check", str(f), "--robot", "xarm7", "--write-joints",
                 str(tmp_path / "o.csv")]) == 2
    assert "--interface" in capsys.readouterr().err

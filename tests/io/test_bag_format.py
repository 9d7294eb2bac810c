"""ROS bags in (io/bag_format.py): real bags written by rosbags, checked against the
trajectory that generated them, sample by sample on the resampling grid."""

import math

import numpy as np
import pytest

pytest.importorskip("rosbags", reason="the bags extra (rosbags) is not installed")

from ifrecon.core.demonstration import Demonstration
from ifrecon.core.quaternion import angle_between
from ifrecon.core.trajectory import PoseTrajectory
from ifrecon.exceptions import BadInput
from ifrecon.io.bag_format import read_bag
from ifrecon.io.topic_map import load_topic_map, topic_map
from tests.io.bags import BagWriter

LAYOUTS = ["ros1", "sqlite3", "mcap"]
AXIS = np.array([1.0, 2.0, 2.0]) / 3.0
V = np.array([0.05, -0.02, 0.03])  # [m/s]
P0 = np.array([0.3, 0.1, 0.4])  # [m]
OMEGA = 0.4  # [rad/s] about AXIS: SLERP between two samples of it is exact


def true_pose(t):
    t = np.asarray(t, dtype=float)
    p = P0 + t[..., None] * V
    half = 0.5 * OMEGA * t
    q = np.concatenate([np.sin(half)[..., None] * AXIS, np.cos(half)[..., None]], axis=-1)
    return p, q


def true_gripper(t):
    return np.clip(0.2 + 0.1 * np.asarray(t), 0.0, 1.0)


MODES = [(0.0, 1), (0.73, 2), (1.41, 3), (2.02, 1)]  # (receive time [s], mode)


def true_mode(t):
    out = np.ones(len(t), dtype=int)
    for at, m in MODES:
        out[np.asarray(t) >= at - 1e-12] = m
    return out


def write_demo_bag(path, layout, *, duration=2.5, flip_signs=True, seed=0, tf=False):
    rng = np.random.default_rng(seed)
    w = BagWriter(layout)
    for k in range(int(duration * 50) + 1):  # poses at 50 Hz, received 0-30 ms late
        t = k / 50
        p, q = true_pose(t)
        if flip_signs and k % 7 == 3:
            q = -q  # the same rotation: recorders flip hemispheres
        late = t + rng.uniform(0.0, 0.03)
        if tf:
            w.tf(late, [w.transform(t, "world", "link_base", [0, 0, 0], [0, 0, 0, 1]),
                        w.transform(t, "link_base", "link_eef", p, q)])
        else:
            w.pose_stamped(late, "/tool_pose", t, p, q)
    for k in range(int(duration * 10) + 1):  # gripper at 10 Hz (no header: receive time)
        t = k / 10
        w.number(t, "/gripper", "std_msgs/msg/Float64", float(true_gripper(t)))
    for at, m in MODES:
        w.number(at, "/control_mode", "std_msgs/msg/Int32", m)
    return w.write(path)


MAP = {"pose": "/tool_pose", "gripper": "/gripper", "mode": "/control_mode", "rate": 100,
       "interface": "sip-puff"}


@pytest.mark.parametrize("layout", LAYOUTS)
def test_a_bag_converts_to_the_trajectory_that_generated_it(tmp_path, layout):
    bag = write_demo_bag(tmp_path / ("demo.bag" if layout == "ros1" else "demo"), layout)
    if layout == "mcap":  # a ROS 2 folder; its single .mcap file reads alone too
        assert list(bag.glob("*.mcap"))
    (demo,) = read_bag(bag, topic_map(MAP))
    assert isinstance(demo, Demonstration)
    # the grid starts where every stream has a message (the first pose at t = 0) and ends
    # at the last time every interpolated stream has one (the gripper's last, t = 2.5)
    assert demo.time[0] == 0.0 and demo.time[-1] == pytest.approx(2.5)
    np.testing.assert_allclose(np.diff(demo.time), 0.01, atol=1e-9)
    p, q = true_pose(demo.time)
    assert np.abs(demo.position - p).max() <= 1e-6
    assert angle_between(demo.orientation, q).max() <= 1e-6
    assert np.abs(demo.gripper - true_gripper(demo.time)).max() <= 1e-6
    # the mode is a state: held from its message, never interpolated or taken from the
    # nearest message
    np.testing.assert_array_equal(demo.mode, true_mode(demo.time))
    assert demo.interface.name == "sip-puff"


def test_a_single_mcap_file_and_a_single_db3_file_read_like_their_folders(tmp_path):
    for layout, suffix in (("mcap", ".mcap"), ("sqlite3", ".db3")):
        folder = write_demo_bag(tmp_path / layout, layout)
        (file,) = folder.glob(f"*{suffix}")
        (a,) = read_bag(folder, topic_map(MAP))
        (b,) = read_bag(file, topic_map(MAP))
        np.testing.assert_array_equal(a.position, b.position)
        np.testing.assert_array_equal(a.mode, b.mode)


@pytest.mark.parametrize("layout", ["sqlite3", "mcap"])  # Noetic's store lacks tf2_msgs
def test_a_pose_from_tf_is_the_named_transform(tmp_path, layout):
    bag = write_demo_bag(tmp_path / "tf", layout, tf=True)
    (demo,) = read_bag(bag, topic_map(MAP | {"pose": {"tf": {"parent": "link_base",
                                                               "child": "link_eef"}}}))
    p, q = true_pose(demo.time)
    assert np.abs(demo.position - p).max() <= 1e-6
    assert angle_between(demo.orientation, q).max() <= 1e-6
    with pytest.raises(BadInput, match=r"no transform link_base → tool.*world → link_base"):
        read_bag(bag, topic_map(MAP | {"pose": {"tf": {"parent": "link_base",
                                                         "child": "tool"}}}))


def test_episodes_split_at_a_silence_and_at_an_episode_topic(tmp_path):
    w = BagWriter("sqlite3")
    for k in range(300):  # 3 s of poses, silent from 1.0 to 2.0 s
        t = k / 100
        if 1.0 <= t < 2.0:
            continue
        p, q = true_pose(t)
        w.pose_stamped(t, "/tool_pose", t, p, q)
    w.number(0.0, "/episode", "std_msgs/msg/String", "a")
    w.number(0.5, "/episode", "std_msgs/msg/String", "b")
    w.number(2.0, "/episode", "std_msgs/msg/String", "b")  # the same value: no new episode
    bag = w.write(tmp_path / "eps")
    by_gap = read_bag(bag, topic_map({"pose": "/tool_pose", "gap": 0.5}))
    assert [len(d) for d in by_gap] == [100, 100]
    assert all(isinstance(d, PoseTrajectory) for d in by_gap)  # no mode: poses only
    assert by_gap[1].source.endswith("#episode1")
    p, _ = true_pose(2.0 + by_gap[1].time)
    assert np.abs(by_gap[1].position - p).max() <= 1e-6
    by_topic = read_bag(bag, topic_map({"pose": "/tool_pose", "episode": "/episode",
                                        "gap": 10.0}))
    # "a" from 0 s, "b" from 0.5 s: the episode topic alone splits, the silence is inside "b"
    assert [len(d) for d in by_topic] == [50, 250]


def test_joints_only_give_the_pose_by_forward_kinematics_and_keep_the_joints(tmp_path, xarm):
    w = BagWriter("mcap")
    names = list(xarm.joint_names)
    ramp = np.linspace(-0.3, 0.3, xarm.nv)
    for k in range(201):  # 100 Hz, names in another order and a gripper joint among them
        t = k / 100
        q = xarm.home + ramp * t
        order = [*names[::-1], "drive_joint"]
        w.joint_state(t + 0.004, "/joint_states", t, order, [*q[::-1], 0.85 * t / 2])
    for at, m in MODES[:2]:
        w.number(at, "/control_mode", "std_msgs/msg/UInt8", m)
    bag = w.write(tmp_path / "joints")
    topics = topic_map({"joints": "/joint_states", "mode": "/control_mode",
                        "gripper": {"topic": "/joint_states", "joint": "drive_joint",
                                    "open": 0.0, "closed": 0.85},
                        "interface": "sip-puff"})
    (demo,) = read_bag(bag, topics, joint_names=names, forward=xarm.poses, robot="xarm7")
    expected = xarm.home + ramp * demo.time[:, None]
    np.testing.assert_allclose(demo.joints, expected, atol=1e-9)
    p, q = xarm.poses(expected)
    assert np.abs(demo.position - p).max() <= 1e-6
    assert angle_between(demo.orientation, q).max() <= 1e-6
    np.testing.assert_allclose(demo.gripper, demo.time / 2, atol=1e-6)
    assert demo.robot == "xarm7"
    with pytest.raises(BadInput, match=r"names joint7, .*drive_joint; missing nope "
                                       r"\(expected the joints joint1, .*nope\)"):
        read_bag(bag, topics, joint_names=[*names[:6], "nope"], forward=xarm.poses)


def test_bad_bags_and_maps_name_the_bag_the_topic_and_the_message(tmp_path):
    bag = write_demo_bag(tmp_path / "demo", "sqlite3")
    with pytest.raises(BadInput, match=r"topic /missing \(pose.*not in the bag; its topics: "
                                       r"/control_mode \(std_msgs/msg/Int32\)"):
        read_bag(bag, topic_map(MAP | {"pose": "/missing"}))
    with pytest.raises(BadInput, match=r"/gripper \(pose\) holds std_msgs/msg/Float64; "
                                       r"expected geometry_msgs/msg/PoseStamped"):
        read_bag(bag, topic_map(MAP | {"pose": "/gripper"}))
    with pytest.raises(BadInput, match="no interface"):
        read_bag(bag, topic_map({k: v for k, v in MAP.items() if k != "interface"}))
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"#ROSBAG V2.0\nnot really")
    with pytest.raises(BadInput, match=r"junk.bag: not a ROS bag that can be read"):
        read_bag(junk, topic_map(MAP))
    with pytest.raises(BadInput, match="no such file"):
        read_bag(tmp_path / "none.bag", topic_map(MAP))
    w = BagWriter("sqlite3")
    for k in range(20):
        p, q = true_pose(k / 10)
        w.pose_stamped(k / 10, "/tool_pose", k / 10, [math.nan, 0, 0] if k == 5 else p, q)
    with pytest.raises(BadInput, match=r"topic /tool_pose, message 5: pose \[nan"):
        read_bag(w.write(tmp_path / "nan"), topic_map({"pose": "/tool_pose"}))
    w = BagWriter("sqlite3")
    p, q = true_pose(0.0)
    w.pose_stamped(0.0, "/tool_pose", 0.0, p, q)
    w.pose_stamped(0.1, "/tool_pose", 0.1, p, q)
    w.number(0.0, "/control_mode", "std_msgs/msg/Int32", 0)
    w.number(0.0, "/gripper", "std_msgs/msg/Float64", 0.0)
    w.number(0.1, "/gripper", "std_msgs/msg/Float64", 0.0)
    w.number(0.1, "/control_mode", "std_msgs/msg/Int32", 2)
    mode0 = w.write(tmp_path / "mode0")
    with pytest.raises(BadInput, match=r"/control_mode, message 0: mode 0; expected a mode "
                                       r"of interface 'sip-puff' in 1 … 7"):
        read_bag(mode0, topic_map(MAP))
    # a gripper out of range, a huge UInt64 mode, a zero quaternion, a joint named twice, a
    # rate no recorder has: each named at its topic and message
    w = BagWriter("mcap")
    for k in range(20):
        t = k / 10
        p, q = true_pose(t)
        w.pose_stamped(t, "/tool_pose", t, p, q)
        w.pose_stamped(t, "/bad_pose", t, p, [0.0, 0.0, 0.0, 0.0] if k == 7 else q)
        w.number(t, "/gripper", "std_msgs/msg/Float64", 1.5 if k == 4 else 0.5)
        w.number(t, "/big_mode", "std_msgs/msg/UInt64", 2**64 - 1)
        w.number(t, "/control_mode", "std_msgs/msg/Int32", 1)
        w.joint_state(t, "/joints", t, ["a", "b", "a"], [0.0, 1.0, 3.0])
    odd = w.write(tmp_path / "odd")
    with pytest.raises(BadInput, match=r"/gripper, message 4: gripper 1.5; expected a gripper "
                                       r"in \[0, 1\]"):
        read_bag(odd, topic_map(MAP))
    with pytest.raises(BadInput, match=r"/big_mode, message 0: mode 18446744073709551615"):
        read_bag(odd, topic_map({"pose": "/tool_pose", "mode": "/big_mode"}))
    with pytest.raises(BadInput, match=r"/bad_pose, message 7: orientation \[0.0, 0.0, 0.0, "
                                       r"0.0\]; expected a quaternion of non-zero length"):
        read_bag(odd, topic_map({"pose": "/bad_pose"}))
    with pytest.raises(BadInput, match=r"/joints \(joints\): the JointState names a twice"):
        read_bag(odd, topic_map({"joints": "/joints"}), joint_names=["a", "b"],
                 forward=lambda j: (np.zeros((len(j), 3)), np.tile([0, 0, 0, 1.0],
                                                                   (len(j), 1))))
    with pytest.raises(BadInput, match=r"'rate' is 1000000000.0; expected at most 10000 Hz"):
        topic_map({"pose": "/tool_pose", "rate": 1e9})


@pytest.mark.parametrize("text, match", [
    ("pose = 3", "'pose' is 3; expected a topic name"),
    ("joints = '/j'\nspeed = 2", "unknown key 'speed'"),
    ("pose = '/p'\nrate = 0", "'rate' is 0; expected a finite number above 0"),
    ("pose = { tf = { parent = 'a' } }", r"'pose.tf.child' is None"),
    ("gripper = '/g'", "neither 'pose' nor 'joints'"),
    ("pose = '/p'\ngripper = { topic = '/j', joint = 'g', open = 1, closed = 1 }",
     "both 1"),
    ("pose = [", "not valid TOML"),
])
def test_a_bad_topic_map_names_the_key(tmp_path, text, match):
    f = tmp_path / "map.toml"
    f.write_text(text)
    with pytest.raises(BadInput, match=match) as err:
        load_topic_map(f)
    assert str(f) in str(err.value)


def test_convert_writes_each_episode_and_refuses_what_it_should(tmp_path, capsys):
    from ifrecon.cli import main
    from ifrecon.io import load

    bag = write_demo_bag(tmp_path / "demo", "mcap")
    topics = tmp_path / "map.toml"
    topics.write_text('pose = "/tool_pose"\ngripper = "/gripper"\nmode = "/control_mode"\n'
                      'interface = "sip-puff"\nrate = 50\n')
    out = tmp_path / "demo.csv"
    assert main(["convert", str(bag), "-o", str(out), "--topics", str(topics)]) == 0
    (expected,) = read_bag(bag, load_topic_map(topics))
    got = load(out)
    np.testing.assert_array_equal(got.position, expected.position)
    np.testing.assert_array_equal(got.mode, expected.mode)
    assert len(got) == 126  # 2.5 s at 50 Hz
    # what was converted is checked and lifted as any demonstration is
    assert main(["reconstruct", str(out), "-o", str(tmp_path / "lifted.csv")]) == 0
    # an output that exists is not replaced without --force; ifrecon's own is, with it
    assert main(["convert", str(bag), "-o", str(out), "--topics", str(topics)]) == 2
    assert main(["convert", str(bag), "-o", str(out), "--topics", str(topics),
                 "--force"]) == 0
    mine = tmp_path / "mine.csv"
    mine.write_text("a user's file\n")
    assert main(["convert", str(bag), "-o", str(mine), "--topics", str(topics),
                 "--force"]) == 2
    assert mine.read_text() == "a user's file\n"
    # several episodes: a folder, or a refusal naming the count
    w = BagWriter("sqlite3")
    for k in range(300):  # silent from 1 s to 2 s: two episodes
        t = k / 100
        if not 1.0 <= t < 2.0:
            w.pose_stamped(t, "/tool_pose", t, *true_pose(t))
    two = w.write(tmp_path / "two")
    topics.write_text('pose = "/tool_pose"\n')
    assert main(["convert", str(two), "-o", str(tmp_path / "eps.npz"), "--topics",
                 str(topics)]) == 2
    assert "holds 2 episodes; -o" in capsys.readouterr().err
    assert main(["convert", str(two), "-o", str(tmp_path / "eps"), "--topics", str(topics),
                 "--format", "npz"]) == 0
    assert sorted(f.name for f in (tmp_path / "eps").glob("*.npz")) == [
        "episode_000.npz", "episode_001.npz"]
    bad = tmp_path / "bad.toml"
    bad.write_text('pose = "/nothing"\n')
    assert main(["convert", str(bag), "-o", str(tmp_path / "x.csv"), "--topics",
                 str(bad)]) == 2
    err = capsys.readouterr().err
    assert "/nothing" in err and "not in the bag" in err and "Traceback" not in err
    assert not (tmp_path / "x.csv").exists()


def test_convert_a_joints_only_bag_needs_the_robot_and_writes_its_joints(tmp_path, xarm):
    from ifrecon.cli import main
    from ifrecon.io import load_trajectory

    w = BagWriter("ros1")
    for k in range(101):
        t = k / 50
        w.joint_state(t, "/joint_states", t, list(xarm.joint_names),
                      xarm.home + 0.2 * t * np.ones(xarm.nv))
    bag = w.write(tmp_path / "arm.bag")
    topics = tmp_path / "map.toml"
    topics.write_text('joints = "/joint_states"\nrate = 50\n')
    out = tmp_path / "arm.npz"
    assert main(["convert", str(bag), "-o", str(out), "--topics", str(topics)]) == 2
    assert main(["convert", str(bag), "-o", str(out), "--topics", str(topics), "--robot",
                 "xarm7"]) == 0
    traj = load_trajectory(out)  # a pose trajectory: no gripper or mode recorded
    np.testing.assert_allclose(traj.joints, xarm.home + 0.2 * traj.time[:, None] *
                               np.ones(xarm.nv), atol=1e-9)
    p, _ = xarm.poses(traj.joints)
    assert np.abs(traj.position - p).max() <= 1e-9
    assert main(["check", str(out), "--robot", "xarm7"]) == 0


def test_check_reads_a_bag_through_the_topic_map_episode_by_episode(tmp_path, xarm, capsys):
    import json

    from ifrecon.cli import main

    w = BagWriter("sqlite3")
    p0, q0 = xarm.fk(xarm.home)
    for k in range(300):  # two episodes of small moves about home, silent from 1 s to 2 s
        t = k / 100
        if not 1.0 <= t < 2.0:
            w.pose_stamped(t, "/tool_pose", t, [*p0, 0.0, 0.0, 0.02 * (t % 1.0)], q0)
    bag = w.write(tmp_path / "two")
    topics = tmp_path / "map.toml"
    topics.write_text('pose = "/tool_pose"\n')
    assert main(["check", str(bag), "--robot", "xarm7", "--topics", str(topics),
                 "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [d["verdict"] for d in data] == ["feasible", "feasible"]
    assert [d["samples"] for d in data] == [100, 100]
    assert main(["check", str(bag), "--robot", "xarm7", "--topics", str(topics),
                 "--write-joints", str(tmp_path / "o.csv")]) == 2


@pytest.mark.parametrize("layout", LAYOUTS)
def test_a_truncated_bag_is_refused_naming_it(tmp_path, layout):
    bag = write_demo_bag(tmp_path / ("demo.bag" if layout == "ros1" else "demo"), layout)
    f = bag if bag.is_file() else next(p for p in bag.iterdir() if p.suffix in (".mcap",
                                                                               ".db3"))
    cut = tmp_path / f"cut{f.suffix}"
    cut.write_bytes(f.read_bytes()[: f.stat().st_size // 2])
    with pytest.raises(BadInput, match=rf"cut{f.suffix}: not a ROS bag that can be read"):
        read_bag(cut, topic_map(MAP))


def test_reconstruct_lifts_a_bags_episodes_as_convert_then_reconstruct_does(tmp_path):
    from ifrecon.cli import main
    from ifrecon.io import load

    bag = write_demo_bag(tmp_path / "demo.bag", "ros1")
    topics = tmp_path / "map.toml"
    topics.write_text('pose = "/tool_pose"\ngripper = "/gripper"\nmode = "/control_mode"\n'
                      'interface = "sip-puff"\n')
    direct = tmp_path / "direct.csv"
    assert main(["reconstruct", str(bag), "-o", str(direct), "--topics", str(topics)]) == 0
    converted = tmp_path / "converted.csv"
    assert main(["convert", str(bag), "-o", str(converted), "--topics", str(topics)]) == 0
    via = tmp_path / "via.csv"
    assert main(["reconstruct", str(converted), "-o", str(via)]) == 0
    a, b = load(direct), load(via)
    np.testing.assert_array_equal(a.position, b.position)
    np.testing.assert_array_equal(a.mode, b.mode)
    poses = tmp_path / "poses.toml"
    poses.write_text('pose = "/tool_pose"\n')
    assert main(["reconstruct", str(bag), "-o", str(tmp_path / "x.csv"), "--topics",
                 str(poses)]) == 2
    assert not (tmp_path / "x.csv").exists()


def test_nothing_is_written_into_a_bag_read_by_its_single_file(tmp_path, capsys):
    from ifrecon.cli import main

    folder = write_demo_bag(tmp_path / "demo", "sqlite3")
    (db3,) = folder.glob("*.db3")
    topics = tmp_path / "map.toml"
    topics.write_text('pose = "/tool_pose"\n')
    before = sorted(p.name for p in folder.iterdir())
    assert main(["convert", str(db3), "-o", str(folder / "out.csv"), "--topics",
                 str(topics)]) == 2
    assert sorted(p.name for p in folder.iterdir()) == before
    with pytest.raises(SystemExit) as exit_:  # one map or the other
        main(["check", str(db3), "--robot", "xarm7", "--topics", str(topics), "--features",
              str(topics)])
    assert exit_.value.code == 2 and "not allowed with" in capsys.readouterr().err


def write_long_bag(path, layout, episodes, *, only=None):
    """``episodes`` episodes of 1 s, 1.5 s apart (a silence of 0.5 s splits them): poses at
    50 Hz received up to 30 ms late and out of stamp order, the gripper at 10 Hz, a mode
    message 0.3 s into each episode (the one before it holds into its start). ``only``: just
    that episode's messages and the mode message held into it (the episode alone)."""
    rng = np.random.default_rng(1)
    w = BagWriter(layout)
    for e in range(episodes):
        start = 1.5 * e
        keep = only is None or only == e
        for k in range(51):
            t = start + k / 50
            p, q = true_pose(t)
            late = t + rng.uniform(0.0, 0.03)
            if keep:
                w.pose_stamped(late, "/tool_pose", t, p, q)
        for k in range(11):
            t = start + k / 10
            if keep:
                w.number(t, "/gripper", "std_msgs/msg/Float64", float(true_gripper(t % 1.0)))
        if keep or only == e + 1:  # the next episode starts in this mode
            w.number(start + 0.3, "/control_mode", "std_msgs/msg/Int32", 1 + e % 3)
    return w.write(path.with_suffix(".bag") if layout == "ros1" else path)


LONG_MAP = MAP | {"gap": 0.4}


@pytest.mark.parametrize("layout", LAYOUTS)
def test_an_episode_of_a_long_bag_reads_as_the_episode_recorded_alone(tmp_path, layout):
    # each episode reads only its own messages (and the mode message held into it) by their
    # recording times, and the result is what the same messages alone give
    topics = topic_map(LONG_MAP)
    long = read_bag(write_long_bag(tmp_path / "long", layout, 5), topics)
    assert len(long) == 5
    for e in (1, 4):
        (alone,) = read_bag(write_long_bag(tmp_path / f"alone{e}", layout, 5, only=e), topics)
        for name in ("time", "position", "orientation", "gripper", "mode"):
            np.testing.assert_array_equal(getattr(long[e], name), getattr(alone, name))
    assert long[2].mode[0] == 2  # held from episode 1's mode message
    assert set(long[2].mode[30:]) == {3}


@pytest.mark.parametrize("layout", ["ros1", "mcap"])
def test_a_bags_episodes_are_read_one_at_a_time_as_they_are_taken(tmp_path, layout,
                                                                   monkeypatch):
    # the index pass decodes each message once; after it, holding episode k, nothing
    # recorded after episode k was decoded again (episode k + 1 starts at 1.5 (k + 1) s)
    from ifrecon.io import bag_format
    from ifrecon.io.bag_format import iter_bag
    from tests.io.bags import stamp_of

    bag = write_long_bag(tmp_path / "long", layout, 6)
    decoded: list[tuple[bool, int]] = []  # (an episode's read, recording time [ns])
    real = bag_format._decoded

    def spy(*args, **kwargs):
        for item in real(*args, **kwargs):
            decoded.append((kwargs.get("spans") is not None, item[2]))
            yield item
    monkeypatch.setattr(bag_format, "_decoded", spy)
    seen = []
    for k, demo in enumerate(iter_bag(bag, topic_map(LONG_MAP))):
        next_start = sum(stamp_of(1.5 * (k + 1))[i] * m for i, m in ((0, 10**9), (1, 1)))
        reread = [at for again, at in decoded if again]
        assert reread and max(reread) < next_start
        seen.append(demo)
    index = [at for again, at in decoded if not again]
    assert len(index) == 6 * (51 + 11 + 1)  # every message once, in one pass
    assert [len(d) for d in seen] == [len(d) for d in read_bag(bag, topic_map(LONG_MAP))]


def test_an_episode_is_listed_with_its_length_and_read_after_a_pickle(tmp_path):
    # what a worker gets: the episode's name, length and spans, not its samples
    import pickle

    from ifrecon.io.bag_format import bag_episodes

    bag = write_long_bag(tmp_path / "long", "mcap", 3)
    listed = bag_episodes(bag, topic_map(LONG_MAP))
    read = read_bag(bag, topic_map(LONG_MAP))
    assert [len(e) for e in listed] == [len(d) for d in read]
    assert [e.source for e in listed] == [d.source for d in read]
    again = pickle.loads(pickle.dumps(listed[2])).read()
    np.testing.assert_array_equal(again.position, read[2].position)
    assert len(pickle.dumps(listed[2])) < 4000  # bytes: no samples travel with it

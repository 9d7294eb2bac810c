"""ROS 1 and ROS 2 bags (sqlite3 or MCAP) in: demonstrations read through a topic map.

Read with ``rosbags`` (pure Python, no ROS install): a ROS 1 ``.bag`` file, a ROS 2 bag folder
(with its ``metadata.yaml``), or a single ``.db3`` or ``.mcap`` file. Which topic gives which
field is the topic map's (:mod:`ifrecon.io.topic_map`). How messages become samples:

* **Time** is each message's header stamp (PoseStamped, TransformStamped, the transforms of a
  TFMessage, JointState); messages without a header (std_msgs numbers and strings), and
  headers stamped 0, take the time the bag recorded them. Messages are put in stamp order
  whatever order the bag holds them in; of two messages on one topic with the same stamp
  the one recorded last is kept.
* **Episodes**: a new value on the ``episode`` topic starts one; else a silence longer than
  ``gap`` seconds (default 1 s) in the pose (or joints) stream does.
* **The grid**: each episode is resampled at ``rate`` Hz (default 100) from the first time
  every stream has a message to the last time every interpolated stream has one
  (:mod:`ifrecon.io.resample`): positions, joints and the gripper linearly, orientations by
  SLERP, the mode and the episode held from their last message (zero-order hold). Streams at
  differing rates are thus sampled on one grid; times in the demonstration start at 0 in each
  episode.
* **Joints without a pose**: with ``joints`` and no ``pose``, the caller's forward kinematics
  gives the pose of the resampled joints, which are kept as the demonstration's joint columns;
  JointState names are matched to the robot's joint names (extra names, e.g. the gripper's,
  are ignored; a missing one is an error that lists both sets).
* A gripper read from a joint is scaled so that ``open`` is 0 and ``closed`` 1, clipped to
  [0, 1].

Bad bags — not a bag, a topic missing or of the wrong type, a message that does not decode,
a non-finite value, a stream with no message in an episode — raise
:class:`~ifrecon.exceptions.BadInput` naming the bag, the topic and the message.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ifrecon.core.demonstration import Demonstration
from ifrecon.core.interface import Interface
from ifrecon.core.trajectory import PoseTrajectory
from ifrecon.exceptions import BadInput, MissingDependency
from ifrecon.io import resample
from ifrecon.io.recording import Forward, recording_interface
from ifrecon.io.topic_map import JointGripper, TfSource, TopicMap

F64 = NDArray[np.float64]

POSE_TYPES = ("geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/TransformStamped")
TF_TYPE = "tf2_msgs/msg/TFMessage"
JOINT_TYPE = "sensor_msgs/msg/JointState"
FLOAT_TYPES = ("std_msgs/msg/Float32", "std_msgs/msg/Float64")
INT_TYPES = tuple(f"std_msgs/msg/{t}" for t in ("Int8", "UInt8", "Int16", "UInt16", "Int32",
                                                  "UInt32", "Int64", "UInt64"))
STRING_TYPE = "std_msgs/msg/String"
BAG_SUFFIXES = (".bag", ".db3", ".mcap")
MAX_SAMPLES = 100_000_000
"""The most samples a bag's episodes may resample to in all (10 days at 100 Hz; 2.4 GB as
float64 poses)."""


class BadBag(BadInput):
    """A bag that cannot be read as the topic map says (names the bag, topic and message)."""


def is_bag(path: str | Path) -> bool:
    """Whether ``path`` looks like a bag: a ``.bag``/``.db3``/``.mcap`` file or a ROS 2 folder."""
    p = Path(path)
    try:
        return p.suffix.lower() in BAG_SUFFIXES or (p.is_dir()
                                                    and (p / "metadata.yaml").is_file())
    except (OSError, ValueError):
        return False


@dataclass
class _Stream:
    """One topic's messages: stamps [ns] and values, in the bag's order until sorted."""

    topic: str
    stamps: list[int] = field(default_factory=list)
    values: list[Any] = field(default_factory=list)
    index: list[int] = field(default_factory=list)  # the message's position on its topic

    def sorted(self) -> tuple[NDArray[np.int64], list[Any], list[int]]:
        """Stamp order (stable); of equal stamps the one recorded last."""
        t = np.asarray(self.stamps, dtype=np.int64)
        order = np.argsort(t, kind="stable")
        t = t[order]
        keep = np.r_[t[1:] != t[:-1], True] if len(t) else np.zeros(0, dtype=bool)
        idx = order[keep]
        return t[keep], [self.values[i] for i in idx], [self.index[i] for i in idx]


def _stamp(msg: Any, received: int) -> int:
    header = getattr(msg, "header", None)
    if header is None:
        return received
    s = header.stamp
    ns = int(s.sec) * 1_000_000_000 + int(s.nanosec)
    return ns if ns != 0 else received


def _pose_value(msg: Any) -> tuple[float, ...]:
    if hasattr(msg, "pose"):
        p, q = msg.pose.position, msg.pose.orientation
    else:
        p, q = msg.transform.translation, msg.transform.rotation
    return (p.x, p.y, p.z, q.x, q.y, q.z, q.w)


def _reader(path: Path) -> Any:
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError as err:
        raise MissingDependency("reading ROS bags", "bags") from err
    ros1 = path.suffix.lower() == ".bag"
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    return AnyReader([path], default_typestore=store)


def _reader_errors() -> tuple[type[Exception], ...]:
    import sqlite3
    import struct

    from rosbags.highlevel import AnyReaderError
    from rosbags.rosbag1 import ReaderError as Reader1Error
    from rosbags.rosbag2 import ReaderError as Reader2Error
    from rosbags.serde import SerdeError

    # what a damaged file makes rosbags' parsers raise, besides their own errors (seen:
    # AssertionError in a ROS 1 index, OverflowError and MemoryError from a damaged MCAP
    # record length, apsw's CorruptError from a damaged database)
    errors: tuple[type[Exception], ...] = (
        AnyReaderError, Reader1Error, Reader2Error, SerdeError, KeyError, ValueError, EOFError,
        OSError, AssertionError, OverflowError, MemoryError, IndexError, struct.error,
        sqlite3.Error, UnicodeDecodeError)
    try:  # rosbags reads sqlite3 bags with apsw when it is installed
        import apsw
    except ImportError:
        return errors
    return (*errors, apsw.Error)


@dataclass
class _Wanted:
    """The topics to read: for each, the map fields it serves and the types each accepts."""

    fields: dict[str, list[tuple[str, tuple[str, ...]]]]  # topic -> [(field, types)]


def _wanted(topics: TopicMap) -> _Wanted:
    fields: dict[str, list[tuple[str, tuple[str, ...]]]] = {}

    def want(topic: str, types: tuple[str, ...], what: str) -> None:
        fields.setdefault(topic, []).append((what, types))
    if isinstance(topics.pose, TfSource):
        want(topics.pose.topic, (TF_TYPE,), "pose")
    elif topics.pose is not None:
        want(topics.pose, POSE_TYPES, "pose")
    if isinstance(topics.gripper, JointGripper):
        want(topics.gripper.topic, (JOINT_TYPE,), "gripper")
    elif topics.gripper is not None:
        want(topics.gripper, FLOAT_TYPES, "gripper")
    if topics.mode is not None:
        want(topics.mode, INT_TYPES, "mode")
    if topics.joints is not None:
        want(topics.joints, (JOINT_TYPE,), "joints")
    if topics.episode is not None:
        want(topics.episode, (*INT_TYPES, STRING_TYPE), "episode")
    return _Wanted(fields)


def _read_streams(path: Path, topics: TopicMap, wanted: _Wanted) -> dict[str, _Stream]:
    """Every wanted topic's messages, decoded."""
    source = str(path)
    errors = _reader_errors()
    streams = {t: _Stream(t) for t in wanted.fields}
    try:
        reader = _reader(path)
        reader.open()
    except errors as err:
        raise BadBag(f"{source}: not a ROS bag that can be read ({type(err).__name__}: "
                     f"{err}); expected a ROS 1 .bag, a ROS 2 bag folder with its "
                     "metadata.yaml, or a .db3 or .mcap file") from None
    try:
        present: dict[str, str] = {}
        for c in reader.connections:
            present.setdefault(c.topic, c.msgtype)
        for topic, served in wanted.fields.items():
            if topic not in present:
                what = " and ".join(f for f, _ in served)
                listed = ", ".join(f"{t} ({m})" for t, m in sorted(present.items())) or "none"
                raise BadBag(f"{source}: topic {topic} ({what}, from {topics.source}) is not "
                             f"in the bag; its topics: {listed}")
            for what, accepted in served:
                if present[topic] not in accepted:
                    raise BadBag(f"{source}: topic {topic} ({what}) holds {present[topic]}; "
                                 f"expected {' or '.join(accepted)}")
        conns = [c for c in reader.connections if c.topic in wanted.fields]
        counts = dict.fromkeys(wanted.fields, 0)
        for conn, received, raw in reader.messages(connections=conns):
            k = counts[conn.topic]
            counts[conn.topic] += 1
            try:
                msg = reader.deserialize(raw, conn.msgtype)
            except errors as err:
                raise BadBag(f"{source}: topic {conn.topic}, message {k} (recorded at "
                             f"{received} ns) does not decode as {conn.msgtype} "
                             f"({type(err).__name__}: {err})") from None
            s = streams[conn.topic]
            s.stamps.append(_stamp(msg, received) if conn.msgtype != TF_TYPE else received)
            s.values.append(msg)
            s.index.append(k)
    except errors as err:
        raise BadBag(f"{source}: cannot be read to the end ({type(err).__name__}: {err})") \
            from None
    finally:
        try:
            reader.close()
        except errors:
            pass
    return streams


def _tf_poses(source: str, stream: _Stream, tf: TfSource) -> _Stream:
    """The parent → child transforms of a tf stream, one per matching transform."""
    out = _Stream(stream.topic)
    seen: set[tuple[str, str]] = set()
    for msg, received, k in zip(stream.values, stream.stamps, stream.index, strict=True):
        for tr in msg.transforms:
            parent = tr.header.frame_id.lstrip("/")
            child = tr.child_frame_id.lstrip("/")
            seen.add((parent, child))
            if parent == tf.parent and child == tf.child:
                out.stamps.append(_stamp(tr, received))
                out.values.append(_pose_value(tr))
                out.index.append(k)
    if not out.stamps:
        listed = ", ".join(f"{p} → {c}" for p, c in sorted(seen)) or "none"
        raise BadBag(f"{source}: topic {stream.topic} has no transform {tf.parent} → "
                     f"{tf.child} (the pose); its transforms: {listed}")
    return out


def _finite(source: str, topic: str, what: str, values: F64, index: list[int]) -> None:
    bad = np.flatnonzero(~np.isfinite(values).reshape(len(values), -1).all(axis=1))
    if len(bad):
        k = int(bad[0])
        raise BadBag(f"{source}: topic {topic}, message {index[k]}: {what} "
                     f"{values[k].tolist()}; expected finite numbers")


@dataclass
class _Series:
    """A stream in stamp order as arrays: times [ns] and values (M, …)."""

    topic: str
    stamps: NDArray[np.int64]
    values: NDArray[Any]
    index: list[int]


def _series(source: str, stream: _Stream, what: str, value: Callable[[Any], Any],
            dtype: Any = float) -> _Series:
    t, msgs, idx = stream.sorted()
    if not len(t):
        raise BadBag(f"{source}: topic {stream.topic} ({what}) has no message")
    vals = np.array([value(m) for m in msgs], dtype=dtype)
    if dtype is float:
        _finite(source, stream.topic, what, vals, idx)
    return _Series(stream.topic, t, vals, idx)


def _joint_series(source: str, stream: _Stream, names: Sequence[str], what: str
                  ) -> _Series:
    """The named joints' positions from JointState messages, in ``names``' order."""
    def value(msg: Any) -> list[float]:
        have = list(msg.name)
        where = {n: i for i, n in enumerate(have)}
        if len(where) != len(have):
            twice = next(n for n in have if have.count(n) > 1)
            raise BadBag(f"{source}: topic {stream.topic} ({what}): the JointState names "
                         f"{twice} twice; expected each joint once")
        missing = [n for n in names if n not in where]
        if missing:
            raise BadBag(f"{source}: topic {stream.topic} ({what}): the JointState names "
                         f"{', '.join(have) or 'nothing'}; missing {', '.join(missing)} "
                         f"(expected the joints {', '.join(names)})")
        pos = np.asarray(msg.position, dtype=float)
        if len(pos) != len(have):
            raise BadBag(f"{source}: topic {stream.topic} ({what}): {len(have)} names but "
                         f"{len(pos)} positions in one message; expected one position a name")
        return [float(pos[where[n]]) for n in names]
    return _series(source, stream, what, value)


MODE_LIMIT = 2**31
"""Modes at or above this are refused before they are stored (a UInt64 message may hold
2⁶⁴ − 1)."""


def _mode_value(msg: Any) -> int:
    value = int(msg.data)
    return value if 0 <= value < MODE_LIMIT else -1


def _episode_value(msg: Any) -> Any:
    return msg.data


def _split(primary: _Series, episode: _Series | None, gap: float) -> list[tuple[int, int]]:
    """Episode windows [start, stop] [ns] over the primary stream."""
    t = primary.stamps
    if episode is not None:
        vals, times = episode.values, episode.stamps
        change = np.r_[True, vals[1:] != vals[:-1]] if len(vals) else np.zeros(0, bool)
        starts = [int(x) for x in times[change]]
        bounds = [*starts[1:], int(t[-1]) + 1]
        out = []
        for a, b in zip(starts, bounds, strict=True):
            inside = t[(t >= a) & (t < b)]
            if len(inside):
                out.append((int(inside[0]), int(inside[-1])))
        return out
    breaks = np.flatnonzero(np.diff(t) > gap * 1e9)
    firsts = np.r_[0, breaks + 1]
    lasts = np.r_[breaks, len(t) - 1]
    return [(int(t[a]), int(t[b])) for a, b in zip(firsts, lasts, strict=True)]


def _window(s: _Series, a: int, b: int, hold: bool) -> _Series | None:
    """The part of a series an episode [a, b] [ns] needs.

    For a held state, its last message before ``a`` too.
    """
    lo = int(np.searchsorted(s.stamps, a, side="right")) - 1 if hold else \
        int(np.searchsorted(s.stamps, a, side="left"))
    lo = max(lo, 0)
    hi = int(np.searchsorted(s.stamps, b, side="right"))
    if hi <= lo:
        return None
    return _Series(s.topic, s.stamps[lo:hi], s.values[lo:hi], s.index[lo:hi])


def read_bag(path: str | Path, topics: TopicMap, *, interface: str | Interface | None = None,
             joint_names: Sequence[str] | None = None, forward: Forward | None = None,
             robot: str | None = None) -> list[Demonstration | PoseTrajectory]:
    """Read a bag's episodes as demonstrations (module docstring).

    Args:
        path: The bag (file or ROS 2 folder).
        topics: Where each field comes from.
        interface: Overrides the topic map's interface.
        joint_names: The robot's joint names, in its order: the joint columns (needed with a
            ``joints`` topic).
        forward: The robot's forward kinematics (needed when the map has joints and no pose).
        robot: The robot's name, recorded in the demonstrations.

    Returns:
        One :class:`Demonstration` per episode when the map gives mode and gripper (and an
        interface), else one :class:`PoseTrajectory` per episode.

    Raises:
        BadInput: the bag or the map does not give what is needed (the message names the
            bag, the topic and the message).
    """
    path = Path(path)
    source = str(path)
    try:
        exists = path.exists()
    except (OSError, ValueError):
        exists = False
    if not exists:
        raise BadBag(f"{source}: no such file or folder")
    if topics.joints is not None and not joint_names:
        raise BadBag(f"{source}: the topic map reads joints from {topics.joints}; give the "
                     "robot (--robot) whose joint names they are")
    lifts = topics.mode is not None and topics.gripper is not None
    loaded = recording_interface(source, "topic map", topics.source,
                                 pose=topics.pose is not None, forward=forward, lifts=lifts,
                                 interface=interface, map_interface=topics.interface)
    wanted = _wanted(topics)
    streams = _read_streams(path, topics, wanted)
    series: dict[str, _Series] = {}
    if isinstance(topics.pose, TfSource):
        series["pose"] = _series(source, _tf_poses(source, streams[topics.pose.topic],
                                                   topics.pose), "pose", lambda v: v)
    elif topics.pose is not None:
        series["pose"] = _series(source, streams[topics.pose], "pose", _pose_value)
    if "pose" in series:
        poses = series["pose"]
        zero = np.flatnonzero(np.linalg.norm(poses.values[:, 3:], axis=1) < 1e-6)
        if len(zero):
            k = int(zero[0])
            raise BadBag(f"{source}: topic {poses.topic}, message {poses.index[k]}: "
                         f"orientation {poses.values[k, 3:].tolist()}; expected a quaternion "
                         "of non-zero length")
    if topics.joints is not None and joint_names:
        series["joints"] = _joint_series(source, streams[topics.joints], joint_names,
                                         "joints")
    if isinstance(topics.gripper, JointGripper):
        g = topics.gripper
        raw = _joint_series(source, streams[g.topic], [g.joint], "gripper")
        scaled = np.clip((raw.values[:, 0] - g.open) / (g.closed - g.open), 0.0, 1.0)
        series["gripper"] = _Series(raw.topic, raw.stamps, scaled, raw.index)
    elif topics.gripper is not None:
        grip = series["gripper"] = _series(source, streams[topics.gripper], "gripper",
                                           lambda m: float(m.data))
        out_of = np.flatnonzero((grip.values < 0.0) | (grip.values > 1.0))
        if len(out_of):
            k = int(out_of[0])
            raise BadBag(f"{source}: topic {grip.topic}, message {grip.index[k]}: gripper "
                         f"{grip.values[k]:g}; expected a gripper in [0, 1] (0 open, 1 closed; "
                         "or read it from a joint: {{ topic, joint, open, closed }})")
    if topics.mode is not None:
        series["mode"] = _series(source, streams[topics.mode], "mode", _mode_value,
                                 dtype=np.int64)
        modes = series["mode"]
        top = loaded.n_modes if loaded is not None else MODE_LIMIT - 1
        low = np.flatnonzero((modes.values < 1) | (modes.values > top))
        if len(low):
            k = int(low[0])
            sent = streams[modes.topic]
            found = next(int(m.data) for m, i in zip(sent.values, sent.index, strict=True)
                         if i == modes.index[k])
            expected = (f"a mode of interface '{loaded.name}' in 1 … {loaded.n_modes}"
                        if loaded is not None else "a 1-based control mode (≥ 1)")
            raise BadBag(f"{source}: topic {modes.topic}, message {modes.index[k]}: mode "
                         f"{found}; expected {expected}")
    episode = None
    if topics.episode is not None:
        episode = _series(source, streams[topics.episode], "episode", _episode_value,
                          dtype=object)
    primary = series["pose"] if "pose" in series else series["joints"]
    out: list[Demonstration | PoseTrajectory] = []
    windows = _split(primary, episode, topics.gap)
    span = sum(b - a for a, b in windows) / 1e9
    if span * topics.rate > MAX_SAMPLES:
        raise BadBag(f"{source}: {span:.6g} s at {topics.rate:g} Hz would be "
                     f"{span * topics.rate:.3g} samples; expected at most {MAX_SAMPLES:.0e} "
                     f"(give a lower 'rate' in {topics.source})")
    skipped = []
    for k, (a, b) in enumerate(windows):
        name = source if len(windows) == 1 else f"{source}#episode{k}"
        demo = _episode(name, series, a, b, topics, loaded, forward, robot)
        if demo is None:
            skipped.append(k)
            continue
        out.append(demo)
    if skipped and out:
        warnings.warn(f"{source}: {len(skipped)} of {len(windows)} episodes (from episode "
                      f"{skipped[0]}) have fewer than two samples at {topics.rate:g} Hz where "
                      "every stream has messages; they are skipped", BagWarning, stacklevel=2)
    if not out:
        raise BadBag(f"{source}: no episode has two samples where every stream of the topic "
                     f"map has messages ({', '.join(s.topic for s in series.values())})")
    return out


class BagWarning(UserWarning):
    """A part of a bag that was skipped (an episode without samples)."""


def _episode(name: str, series: dict[str, _Series], a: int, b: int, topics: TopicMap,
             interface: Interface | None, forward: Forward | None, robot: str | None
             ) -> Demonstration | PoseTrajectory | None:
    held = {"mode"}
    parts = {}
    for key, s in series.items():
        w = _window(s, a, b, key in held)
        if w is None:
            return None
        parts[key] = w
    start = max(int(w.stamps[0]) for w in parts.values())
    stop = min(int(w.stamps[-1]) for k, w in parts.items() if k not in held)
    stop = min(stop, b)
    if stop <= start:
        return None
    ref = start
    grid = resample.grid(0.0, (stop - ref) / 1e9, topics.rate)
    if len(grid) < 2:
        return None

    def secs(s: _Series) -> F64:
        out: F64 = (s.stamps - ref).astype(float) / 1e9
        return out
    joints = None
    if "joints" in parts:
        j = parts["joints"]
        joints = resample.linear(secs(j), j.values, grid)
    if "pose" in parts:
        p = parts["pose"]
        position = resample.linear(secs(p), p.values[:, :3], grid)
        orientation = resample.orientations(secs(p), p.values[:, 3:], grid)
    else:
        assert forward is not None and joints is not None
        position, orientation = forward(joints)
    fields: dict[str, Any] = {"time": grid, "position": position, "orientation": orientation,
                              "joints": joints, "robot": robot, "source": name}
    if interface is None:
        return PoseTrajectory(**fields)
    g = parts["gripper"]
    m = parts["mode"]
    mode_t = secs(m)
    mode_t[0] = min(mode_t[0], 0.0)  # the message before the episode holds from its start
    return Demonstration(gripper=resample.linear(secs(g), g.values, grid),
                         mode=resample.hold(mode_t, m.values, grid), interface=interface,
                         **fields)


__all__ = ["BadBag", "BagWarning", "is_bag", "read_bag"]

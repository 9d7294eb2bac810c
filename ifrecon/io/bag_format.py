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

import contextlib
import os
import struct
import warnings
from array import array
from collections.abc import Callable, Collection, Iterator, Sequence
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


def _open(path: Path) -> tuple[Any, tuple[type[Exception], ...]]:
    """An open reader of the bag, and the errors its parsers raise."""
    errors = _reader_errors()
    try:
        reader = _reader(path)
        reader.open()
    except errors as err:
        raise BadBag(f"{path}: not a ROS bag that can be read ({type(err).__name__}: "
                     f"{err}); expected a ROS 1 .bag, a ROS 2 bag folder with its "
                     "metadata.yaml, or a .db3 or .mcap file") from None
    return reader, errors


def _check_topics(source: str, reader: Any, topics: TopicMap, wanted: _Wanted) -> None:
    """Every wanted topic is in the bag, of a type its fields accept."""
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


def _decoded(source: str, reader: Any, errors: tuple[type[Exception], ...],
             topics: Sequence[str], *, spans: dict[str, TopicSpan] | None = None,
             raw: Collection[str] = ()) -> Iterator[tuple[str, Any, int, int]]:
    """The messages of ``topics`` (each within its span, if given), decoded, in order.

    Yields each message's topic, the message, its recording time [ns] and its position on
    its topic (counted from its span's ``first``). One read covers the spans together (the
    bag's chunks hold every topic: a read a topic would go through them once a topic);
    messages outside their topic's span are skipped undecoded. Messages of the topics in
    ``raw`` come as their serialized bytes, not decoded.
    """
    conns = [c for c in reader.connections if c.topic in topics]
    counts = {t: spans[t].first if spans else 0 for t in topics}
    start = min(s.start for s in spans.values()) if spans else None
    stop = max(s.stop for s in spans.values()) if spans else None
    try:
        for conn, received, data in reader.messages(connections=conns, start=start,
                                                    stop=stop):
            if spans and not spans[conn.topic].start <= received < spans[conn.topic].stop:
                continue
            k = counts[conn.topic]
            counts[conn.topic] += 1
            if conn.topic in raw:
                yield conn.topic, data, received, k
                continue
            try:
                msg = reader.deserialize(data, conn.msgtype)
            except errors as err:
                raise BadBag(f"{source}: topic {conn.topic}, message {k} (recorded at "
                             f"{received} ns) does not decode as {conn.msgtype} "
                             f"({type(err).__name__}: {err})") from None
            yield conn.topic, msg, received, k
    except errors as err:
        raise BadBag(f"{source}: cannot be read to the end ({type(err).__name__}: {err})") \
            from None


HEADER_FIRST = (*POSE_TYPES, JOINT_TYPE)
"""Message types whose first field is a std_msgs/Header: the index reads its stamp alone."""


def _raw_stamp(data: bytes, ros1: bool, received: int) -> int:
    """The header stamp [ns] of a serialized message of :data:`HEADER_FIRST`.

    The ROS wire formats put the header first: ROS 1 (little-endian) seq, sec, nsec; ROS 2
    CDR a 4-byte encapsulation header (its second byte names the byte order), then sec,
    nanosec. Reading these 8 bytes instead of decoding the message makes the index pass about
    as fast as reading the bag. A stamp of 0 is the recording time, as :func:`_stamp` has it.
    """
    if ros1:
        sec, nsec = struct.unpack_from("<II", data, 4)
    else:
        sec, nsec = struct.unpack_from("<iI" if data[1] & 1 else ">iI", data, 4)
    ns = int(sec) * 1_000_000_000 + int(nsec)
    return ns if ns != 0 else received


def _received_stamp(msgtype: str, msg: Any, received: int) -> int:
    """A message's time on its stream [ns]: its header stamp (a tf message: its recording)."""
    return _stamp(msg, received) if msgtype != TF_TYPE else received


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


@dataclass(frozen=True)
class TopicSpan:
    """The messages of one topic that an episode needs: those recorded in [start, stop).

    Attributes:
        topic: The topic.
        start: The first such message's recording time [ns].
        stop: One past the last one's recording time [ns].
        first: The first such message's position on its topic (0-based; messages name it).
    """

    topic: str
    start: int
    stop: int
    first: int


@dataclass(frozen=True)
class BagEpisode:
    """One episode of a bag, not read yet: what reading it alone needs (picklable, small).

    :func:`bag_episodes` makes them from one pass over the bag that keeps two numbers a
    message (its stamp and its recording time); :meth:`read` reads the episode's own messages
    (rosbags' time-range reading, one topic at a time) and gives what :func:`read_bag` gives of
    it, so that a worker reads its own episode and the process that lists the episodes
    holds none of them.

    Attributes:
        source: The episode's name (``bag.mcap#episode3``; the bag's path for a bag of one).
        path: The bag.
        topics: The topic map.
        interface: The interface of its demonstrations, or None for pose trajectories.
        joint_names: The robot's joint names (with a ``joints`` topic), or None.
        robot: The robot's name, recorded in the demonstration.
        window: The episode's first and last stamp [ns] of the pose (or joints) stream.
        spans: The messages to read, a topic each.
        samples: How many samples it resamples to (its length).
    """

    source: str
    path: str
    topics: TopicMap
    interface: Interface | None
    joint_names: tuple[str, ...] | None
    robot: str | None
    window: tuple[int, int]
    spans: tuple[TopicSpan, ...]
    samples: int

    def __len__(self) -> int:
        """Its samples (as the demonstration read will have)."""
        return self.samples

    @property
    def lifts(self) -> bool:
        """Whether it reads as a :class:`Demonstration` (mode, gripper and an interface)."""
        return self.interface is not None

    def read(self, forward: Forward | None = None) -> Demonstration | PoseTrajectory:
        """The episode, as :func:`read_bag` reads it.

        Args:
            forward: The robot's forward kinematics (needed when the map has joints and no
                pose).

        Raises:
            BadInput: a message of the episode that does not decode or holds a bad value
                (names the bag, the topic and the message).
        """
        source = self.path
        if self.topics.pose is None and forward is None:
            raise BadBag(f"{source}: the topic map gives joints but no pose; the pose is the "
                         "robot's forward kinematics of the joints: give the robot (--robot)")
        reader, errors = _kept_open(Path(self.path))
        streams = {s.topic: _Stream(s.topic) for s in self.spans}
        try:
            kinds = {c.topic: c.msgtype for c in reader.connections}
            for group in _near(self.spans):
                for topic, msg, received, k in _decoded(
                        source, reader, errors, [g.topic for g in group],
                        spans={g.topic: g for g in group}):
                    s = streams[topic]
                    s.stamps.append(_received_stamp(kinds[topic], msg, received))
                    s.values.append(msg)
                    s.index.append(k)
        except BaseException:
            _forget(errors)  # a reader that failed is not reused
            raise
        series = _series_of(source, self.topics, streams, self.joint_names, self.interface)
        a, b = self.window
        demo = _episode(self.source, series, a, b, self.topics, self.interface, forward,
                        self.robot)
        if demo is None:  # the index said it has samples: the bag changed since
            raise BadBag(f"{source}: the messages of {self.source} changed since the bag "
                         "was listed; read it again")
        return demo


_OPEN: dict[tuple[int, str, int, int], tuple[Any, tuple[type[Exception], ...]]] = {}
"""The bag reader opened last (one entry, by process, path, size and modification time): the
next episode a worker reads is most often of the same bag, and opening a large MCAP file
reads its summary (0.45 s for a 186 MB file). A forked worker never uses its parent's: the
open file would be shared with it, offset and all."""


def _kept_open(path: Path) -> tuple[Any, tuple[type[Exception], ...]]:
    """An open reader of ``path``, the one opened last if it is of the same file."""
    try:
        st = path.stat()
        key = (os.getpid(), str(path.resolve()), st.st_size, st.st_mtime_ns)
    except OSError:
        key = (os.getpid(), str(path), -1, -1)
    if key not in _OPEN:
        if any(k[0] != os.getpid() for k in _OPEN):
            _OPEN.clear()  # the parent's (a fork): left to it, not closed here
        _forget(())
        _OPEN[key] = _open(path)
    return _OPEN[key]


def _forget(errors: tuple[type[Exception], ...]) -> None:
    """Close the kept reader."""
    for reader, its_errors in _OPEN.values():
        with contextlib.suppress(*(errors or its_errors)):
            reader.close()
    _OPEN.clear()


def _near(spans: Sequence[TopicSpan]) -> list[list[TopicSpan]]:
    """Spans read together: those apart by less than their own length.

    A span far before the others (the mode message held into an episode from long before)
    is read on its own, not with everything between.
    """
    groups: list[list[TopicSpan]] = []
    for span in sorted(spans, key=lambda s: s.start):
        if groups:
            lo, hi = groups[-1][0].start, max(g.stop for g in groups[-1])
            if span.start <= hi + (hi - lo):
                groups[-1].append(span)
                continue
        groups.append([span])
    return groups


def _close(reader: Any, errors: tuple[type[Exception], ...]) -> None:
    try:
        reader.close()
    except errors:
        pass


class _Entries:
    """A stream's stamps and recording times [ns], in the bag's order.

    Two numbers an entry: a message, or a matching transform of a tf message.
    """

    def __init__(self) -> None:
        self.stamps = array("q")
        self.received = array("q")

    def frozen(self) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
        """Entries in stamp order (stable): stamps, recording times; the distinct stamps."""
        t = np.frombuffer(self.stamps, dtype=np.int64)
        order = np.argsort(t, kind="stable")
        return t[order], np.frombuffer(self.received, dtype=np.int64)[order], np.unique(t)


def _index(path: Path, topics: TopicMap, wanted: _Wanted
           ) -> tuple[dict[str, _Entries], dict[str, NDArray[np.int64]], _Stream | None]:
    """One pass over the bag: each field's entries, their topics' recording times, episodes.

    What it keeps is two numbers an entry (and the episode topic's values), not the messages:
    a bag's length costs 16 bytes a message here. A topic's recording times [ns], in the
    bag's order, are those of its field's entries, but for a tf topic (an entry a matching
    transform), whose own are kept too.
    """
    source = str(path)
    reader, errors = _open(path)
    keys = _keys(topics)
    received = array("q")  # the tf topic's, if the pose is read from one
    entries = {k: _Entries() for k in keys}
    by_topic: dict[str, list[str]] = {}
    for key, t in keys.items():
        by_topic.setdefault(t, []).append(key)
    episode = _Stream(topics.episode) if topics.episode is not None else None
    tf = topics.pose if isinstance(topics.pose, TfSource) else None
    seen: set[tuple[str, str]] = set()
    kinds: dict[str, str] = {}
    ros1 = path.suffix.lower() == ".bag"
    try:
        _check_topics(source, reader, topics, wanted)
        kinds = {c.topic: c.msgtype for c in reader.connections if c.topic in wanted.fields}
        # only a stamp is needed of most messages: of the header, or the recording time;
        # their values are decoded and checked when their episode is read
        raw = {t for t, m in kinds.items() if t != topics.episode
               and not (tf is not None and t == tf.topic)}
        for topic, msg, at, k in _decoded(source, reader, errors, list(wanted.fields),
                                          raw=raw):
            if tf is not None and topic == tf.topic:
                received.append(at)
            if topic not in raw:
                stamp = _received_stamp(kinds[topic], msg, at)
            elif kinds[topic] not in HEADER_FIRST:
                stamp = at
            else:
                try:
                    stamp = _raw_stamp(msg, ros1, at)
                except (struct.error, IndexError):
                    raise BadBag(f"{source}: topic {topic}, message {k} (recorded at {at} "
                                 f"ns) is too short for a {kinds[topic]}") from None
            if episode is not None and topic == episode.topic:
                episode.stamps.append(stamp)
                episode.values.append(_episode_value(msg))
                episode.index.append(k)
            for key in by_topic.get(topic, ()):
                e = entries[key]
                if key == "pose" and tf is not None:
                    for tr in msg.transforms:
                        pair = (tr.header.frame_id.lstrip("/"), tr.child_frame_id.lstrip("/"))
                        seen.add(pair)
                        if pair == (tf.parent, tf.child):
                            e.stamps.append(_stamp(tr, at))
                            e.received.append(at)
                    continue
                e.stamps.append(stamp)
                e.received.append(at)
    finally:
        _close(reader, errors)
    for key, topic in keys.items():
        if not len(entries[key].stamps):
            if key == "pose" and tf is not None and len(received):
                listed = ", ".join(f"{p} → {c}" for p, c in sorted(seen)) or "none"
                raise BadBag(f"{source}: topic {topic} has no transform {tf.parent} → "
                             f"{tf.child} (the pose); its transforms: {listed}")
            raise BadBag(f"{source}: topic {topic} ({key}) has no message")
    if episode is not None and not episode.stamps:
        raise BadBag(f"{source}: topic {episode.topic} (episode) has no message")
    times = {t: np.frombuffer(entries[k].received, dtype=np.int64) for k, t in keys.items()}
    if tf is not None:
        times[tf.topic] = np.frombuffer(received, dtype=np.int64)
    return entries, times, episode


def _keys(topics: TopicMap) -> dict[str, str]:
    """The fields an episode is made of, and the topic each is read from."""
    pose = topics.pose.topic if isinstance(topics.pose, TfSource) else topics.pose
    gripper = topics.gripper.topic if isinstance(topics.gripper, JointGripper) else \
        topics.gripper
    given = {"pose": pose, "joints": topics.joints, "gripper": gripper, "mode": topics.mode}
    return {k: t for k, t in given.items() if t is not None}


def _series_of(source: str, topics: TopicMap, streams: dict[str, _Stream],
               joint_names: Sequence[str] | None, loaded: Interface | None
               ) -> dict[str, _Series]:
    """Each field's series of the messages read, their values checked."""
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
    return series


HELD = frozenset({"mode"})
"""Fields held from their last message before an episode (zero-order hold)."""


def _span(firsts: dict[str, int], lasts: dict[str, int], b: int) -> tuple[int, int]:
    """An episode's sampled span [ns]: where every stream has messages, within [·, ``b``]."""
    start = max(firsts.values())
    stop = min(t for k, t in lasts.items() if k not in HELD)
    return start, min(stop, b)


def _samples(start: int, stop: int, rate: float) -> int:
    """The samples of a span [ns] on the ``rate`` [Hz] grid (0 when it has none)."""
    return 0 if stop <= start else len(resample.grid(0.0, (stop - start) / 1e9, rate))


def bag_episodes(path: str | Path, topics: TopicMap, *,
                 interface: str | Interface | None = None,
                 joint_names: Sequence[str] | None = None, forward: Forward | None = None,
                 robot: str | None = None) -> list[BagEpisode]:
    """A bag's episodes, each to be read on its own (:class:`BagEpisode`).

    One pass over the bag decodes every message of the map's topics once, checks what the
    whole bag decides (topics, types, decoding, where episodes start, how long they are) and
    keeps 16 bytes a message; each episode's values are read and checked by
    :meth:`BagEpisode.read`. Arguments as :func:`read_bag` (``forward`` is only checked
    for here: the episodes take it when they are read).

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
    if not joint_names:
        joint_names = None
    wanted = _wanted(topics)
    entries, times, episode_stream = _index(path, topics, wanted)
    keys = _keys(topics)
    primary_key = "pose" if "pose" in keys else "joints"
    ps = np.unique(np.frombuffer(entries[primary_key].stamps, dtype=np.int64))
    primary = _Series(keys[primary_key], ps, ps, [])
    episode = None
    if episode_stream is not None:
        episode = _series(source, episode_stream, "episode", lambda v: v, dtype=object)
    windows = _split(primary, episode, topics.gap)
    del ps, primary
    span = sum(b - a for a, b in windows) / 1e9
    if span * topics.rate > MAX_SAMPLES:
        raise BadBag(f"{source}: {span:.6g} s at {topics.rate:g} Hz would be "
                     f"{span * topics.rate:.3g} samples; expected at most {MAX_SAMPLES:.0e} "
                     f"(give a lower 'rate' in {topics.source})")
    # each field's stamp-ordered copy in turn (not all at once): the first and last stamp
    # each episode takes of it and the recording times of the messages those need
    firsts: list[dict[str, int] | None] = [{} for _ in windows]
    lasts: list[dict[str, int]] = [{} for _ in windows]
    ranges: list[dict[str, tuple[int, int]]] = [{} for _ in windows]
    for key in keys:
        st, rc, distinct = entries[key].frozen()
        for n, (a, b) in enumerate(windows):
            got_firsts = firsts[n]
            if got_firsts is None:
                continue
            lo = int(np.searchsorted(distinct, a, side="right")) - 1 if key in HELD else \
                int(np.searchsorted(distinct, a, side="left"))
            lo = max(lo, 0)
            hi = int(np.searchsorted(distinct, b, side="right"))
            if hi <= lo:
                firsts[n] = None  # no message of this field in the episode
                continue
            got_firsts[key], lasts[n][key] = int(distinct[lo]), int(distinct[hi - 1])
            i0 = int(np.searchsorted(st, distinct[lo], side="left"))
            i1 = int(np.searchsorted(st, b, side="right"))
            r0, r1 = int(rc[i0:i1].min()), int(rc[i0:i1].max())
            t = keys[key]
            have = ranges[n].get(t)
            ranges[n][t] = (r0, r1) if have is None else (min(have[0], r0), max(have[1], r1))
        del st, rc, distinct
    out: list[BagEpisode] = []
    skipped = []
    for n, (a, b) in enumerate(windows):
        got = firsts[n]
        samples = 0 if got is None else _samples(*_span(got, lasts[n], b), topics.rate)
        if samples < 2:
            skipped.append(n)
            continue
        spans = tuple(TopicSpan(t, r0, r1 + 1, int(np.count_nonzero(times[t] < r0)))
                      for t, (r0, r1) in ranges[n].items())
        out.append(BagEpisode(
            source if len(windows) == 1 else f"{source}#episode{n}", source, topics, loaded,
            None if joint_names is None else tuple(joint_names), robot, (a, b), spans,
            samples))
    if skipped and out:
        warnings.warn(f"{source}: {len(skipped)} of {len(windows)} episodes (from episode "
                      f"{skipped[0]}) have fewer than two samples at {topics.rate:g} Hz where "
                      "every stream has messages; they are skipped", BagWarning, stacklevel=2)
    if not out:
        raise BadBag(f"{source}: no episode has two samples where every stream of the topic "
                     f"map has messages ({', '.join(dict.fromkeys(keys.values()))})")
    return out


def iter_bag(path: str | Path, topics: TopicMap, *, interface: str | Interface | None = None,
             joint_names: Sequence[str] | None = None, forward: Forward | None = None,
             robot: str | None = None) -> Iterator[Demonstration | PoseTrajectory]:
    """A bag's episodes as demonstrations, read one at a time as they are asked for.

    As :func:`read_bag`, but an episode is read only when the previous one has been taken:
    the memory it needs is the bag's index (:func:`bag_episodes`) and one episode.
    """
    for episode in bag_episodes(path, topics, interface=interface, joint_names=joint_names,
                                forward=forward, robot=robot):
        yield episode.read(forward)


def read_bag(path: str | Path, topics: TopicMap, *, interface: str | Interface | None = None,
             joint_names: Sequence[str] | None = None, forward: Forward | None = None,
             robot: str | None = None) -> list[Demonstration | PoseTrajectory]:
    """Read a bag's episodes as demonstrations (module docstring), all at once.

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
        interface), else one :class:`PoseTrajectory` per episode. (:func:`iter_bag` gives
        them one at a time; :func:`bag_episodes` as episodes a worker reads.)

    Raises:
        BadInput: the bag or the map does not give what is needed (the message names the
            bag, the topic and the message).
    """
    return list(iter_bag(path, topics, interface=interface, joint_names=joint_names,
                         forward=forward, robot=robot))


class BagWarning(UserWarning):
    """A part of a bag that was skipped (an episode without samples)."""


def _episode(name: str, series: dict[str, _Series], a: int, b: int, topics: TopicMap,
             interface: Interface | None, forward: Forward | None, robot: str | None
             ) -> Demonstration | PoseTrajectory | None:
    parts = {}
    for key, s in series.items():
        w = _window(s, a, b, key in HELD)
        if w is None:
            return None
        parts[key] = w
    start, stop = _span({k: int(w.stamps[0]) for k, w in parts.items()},
                        {k: int(w.stamps[-1]) for k, w in parts.items()}, b)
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


__all__ = ["BadBag", "BagEpisode", "BagWarning", "TopicSpan", "bag_episodes", "is_bag", "iter_bag",
           "read_bag"]

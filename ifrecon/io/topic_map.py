"""Where each field of a demonstration comes from in a ROS bag: the topic map (TOML).

.. code-block:: toml

    pose = "/tool_pose"        # geometry_msgs/PoseStamped, geometry_msgs/TransformStamped,
                               # or { tf = { parent = "link_base", child = "link_eef" } }
                               # (tf2_msgs/TFMessage on /tf, or on  topic = "/tf_other")
    gripper = "/gripper"       # std_msgs/Float32|Float64 in [0, 1] (0 open, 1 closed), or
                               # { topic = "/joint_states", joint = "drive_joint",
                               #   open = 0.0, closed = 0.85 }  (a joint's position [rad|m])
    mode = "/control_mode"     # std_msgs Int8|UInt8|Int16|UInt16|Int32|UInt32|Int64|UInt64:
                               # the 1-based control mode of the interface
    joints = "/joint_states"   # optional: sensor_msgs/JointState, names matched to the robot's
    episode = "/episode"       # optional: any std_msgs integer or String; a new value starts
                               # a new episode
    gap = 1.0                  # [s] a silence this long in the pose (or joints) starts a new
                               # episode; default 1.0
    rate = 100                 # [Hz] the grid the fields are resampled onto; default 100
    interface = "sip-puff"     # the interface name or TOML path (the CLI's --interface wins)

``pose`` or ``joints`` is required (joints alone: the pose is the robot's forward kinematics);
``mode`` and ``gripper`` make the recording a demonstration that can be lifted, and without
them it is a pose trajectory that ``check`` and ``view`` read. Units: seconds, hertz; joint
positions as the bag has them (radians for revolute joints).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ifrecon.core.untrusted import read_toml
from ifrecon.exceptions import BadInput

DEFAULT_RATE = 100.0
"""Resampling rate [Hz] when the map gives none."""
DEFAULT_GAP = 1.0
"""Silence [s] in the pose stream that starts a new episode when the map gives none."""
KEYS = ("pose", "gripper", "mode", "joints", "episode", "gap", "rate", "interface")


@dataclass(frozen=True)
class TfSource:
    """A pose read from a tf topic: the transform from ``parent`` to ``child``."""

    parent: str
    child: str
    topic: str = "/tf"


@dataclass(frozen=True)
class JointGripper:
    """A gripper read from one joint of a JointState topic, scaled to [0, 1].

    ``open`` maps to 0 and ``closed`` to 1 (positions as the joint reports them).
    """

    topic: str
    joint: str
    open: float
    closed: float


@dataclass(frozen=True)
class TopicMap:
    """Where each field comes from (see the module docstring).

    Attributes:
        pose: A topic of PoseStamped or TransformStamped, a :class:`TfSource`, or None.
        gripper: A topic of Float32/Float64, a :class:`JointGripper`, or None.
        mode: A topic of an integer message, or None.
        joints: A topic of JointState, or None.
        episode: A topic whose change of value starts an episode, or None.
        gap: Silence [s] in the pose (or joints) stream that starts an episode.
        rate: Resampling rate [Hz].
        interface: Interface name or TOML path, or None.
        source: The file the map was read from (for messages).
    """

    pose: str | TfSource | None = None
    gripper: str | JointGripper | None = None
    mode: str | None = None
    joints: str | None = None
    episode: str | None = None
    gap: float = DEFAULT_GAP
    rate: float = DEFAULT_RATE
    interface: str | None = None
    source: str = "topic map"

    def __post_init__(self) -> None:
        if self.pose is None and self.joints is None:
            raise BadInput(f"{self.source}: neither 'pose' nor 'joints' is given; expected "
                           "the topic of the tool pose, or of the joint states (with a robot)")


def _topic(source: str, key: str, value: Any) -> str:
    if not isinstance(value, str) or not value.startswith("/") or len(value) < 2:
        example = "/" + key.split(".")[0].replace("pose", "tool_pose")
        raise BadInput(f"{source}: '{key}' is {value!r}; expected a topic name such as "
                       f"'{example}'")
    return value


def _number(source: str, key: str, value: Any, lowest: float = 0.0) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(value) or value <= lowest:
        raise BadInput(f"{source}: '{key}' is {value!r}; expected a finite number above "
                       f"{lowest:g}")
    return float(value)


MAX_RATE = 10_000.0
"""The highest resampling rate [Hz] a map may ask for (a recorder's rates are below it)."""


def _rate(source: str, value: Any) -> float:
    rate = _number(source, "rate", value)
    if rate > MAX_RATE:
        raise BadInput(f"{source}: 'rate' is {value!r}; expected at most {MAX_RATE:g} Hz")
    return rate


def _table(source: str, key: str, value: dict[str, Any], known: tuple[str, ...]) -> None:
    unknown = sorted(set(value) - set(known))
    if unknown:
        raise BadInput(f"{source}: '{key}' has unknown key {unknown[0]!r}; expected "
                       f"{', '.join(repr(k) for k in known)}")


def _pose(source: str, value: Any) -> str | TfSource:
    if isinstance(value, str):
        return _topic(source, "pose", value)
    if isinstance(value, dict):
        _table(source, "pose", value, ("tf", "topic"))
        tf = value.get("tf")
        if not isinstance(tf, dict):
            raise BadInput(f"{source}: 'pose' is a table without 'tf'; expected "
                           "pose = { tf = { parent = \"link_base\", child = \"link_eef\" } }")
        _table(source, "pose.tf", tf, ("parent", "child"))
        frames = []
        for k in ("parent", "child"):
            f = tf.get(k)
            if not isinstance(f, str) or not f.strip():
                raise BadInput(f"{source}: 'pose.tf.{k}' is {f!r}; expected a frame name")
            frames.append(f.strip().lstrip("/"))
        topic = _topic(source, "pose.topic", value.get("topic", "/tf"))
        return TfSource(frames[0], frames[1], topic)
    raise BadInput(f"{source}: 'pose' is {value!r}; expected a topic name or a tf table")


def _gripper(source: str, value: Any) -> str | JointGripper:
    if isinstance(value, str):
        return _topic(source, "gripper", value)
    if isinstance(value, dict):
        _table(source, "gripper", value, ("topic", "joint", "open", "closed"))
        topic = _topic(source, "gripper.topic", value.get("topic"))
        joint = value.get("joint")
        if not isinstance(joint, str) or not joint:
            raise BadInput(f"{source}: 'gripper.joint' is {joint!r}; expected the name of "
                           "the gripper's joint in the JointState messages")
        ends = []
        for k in ("open", "closed"):
            v = value.get(k)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise BadInput(f"{source}: 'gripper.{k}' is {v!r}; expected the joint's "
                               f"position when the gripper is {k}")
            ends.append(float(v))
        if ends[0] == ends[1]:
            raise BadInput(f"{source}: 'gripper.open' and 'gripper.closed' are both "
                           f"{ends[0]:g}; expected two different positions")
        return JointGripper(topic, joint, ends[0], ends[1])
    raise BadInput(f"{source}: 'gripper' is {value!r}; expected a topic name or a table "
                   "{ topic, joint, open, closed }")


def topic_map(data: dict[str, Any], source: str = "topic map") -> TopicMap:
    """A :class:`TopicMap` from parsed TOML (or any dict), or BadInput naming the key."""
    unknown = sorted(set(data) - set(KEYS))
    if unknown:
        raise BadInput(f"{source}: unknown key {unknown[0]!r}; expected "
                       f"{', '.join(repr(k) for k in KEYS)}")
    interface = data.get("interface")
    if interface is not None and (not isinstance(interface, str) or not interface):
        raise BadInput(f"{source}: 'interface' is {interface!r}; expected an interface name "
                       "or TOML path")
    return TopicMap(
        pose=None if data.get("pose") is None else _pose(source, data["pose"]),
        gripper=None if data.get("gripper") is None else _gripper(source, data["gripper"]),
        mode=None if data.get("mode") is None else _topic(source, "mode", data["mode"]),
        joints=None if data.get("joints") is None else _topic(source, "joints",
                                                             data["joints"]),
        episode=None if data.get("episode") is None else _topic(source, "episode",
                                                               data["episode"]),
        gap=_number(source, "gap", data.get("gap", DEFAULT_GAP)),
        rate=_rate(source, data.get("rate", DEFAULT_RATE)),
        interface=interface, source=source)


def load_topic_map(path: str | Path) -> TopicMap:
    """Read a topic map from a TOML file (module docstring), or BadInput naming the problem."""
    source = str(path)
    data = read_toml(path, "a TOML topic map")
    return topic_map(data, source)


__all__ = ["DEFAULT_GAP", "DEFAULT_RATE", "JointGripper", "TfSource", "TopicMap",
           "load_topic_map", "topic_map"]

"""Real bags for the reader's tests, written with rosbags' own writers (ROS 1, ROS 2 sqlite3
and MCAP): the messages a recorder writes, with receive times that differ from their stamps
and out of stamp order."""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

T0 = 1_700_000_000  # [s] the recording's first stamp, as a wall clock gives it


def stamp_of(t: float) -> tuple[int, int]:
    ns = T0 * 1_000_000_000 + round(t * 1e9)  # exact: (T0 + t) * 1e9 rounds to 256 ns
    return ns // 1_000_000_000, ns % 1_000_000_000


class BagWriter:
    """Collects messages per topic and writes them to a bag in receive-time order."""

    def __init__(self, layout: str) -> None:
        self.layout = layout  # "ros1", "sqlite3" or "mcap"
        self.store = get_typestore(Stores.ROS1_NOETIC if layout == "ros1" else
                                   Stores.ROS2_HUMBLE)
        self.types = self.store.types
        self.messages: list[tuple[int, str, str, Any]] = []  # (receive ns, topic, type, msg)

    def _make(self, typename: str, **values: Any) -> Any:
        cls = self.types[typename]
        names = {f.name for f in fields(cls)}
        if "seq" in names and "seq" not in values:
            values["seq"] = 0
        return cls(**{k: v for k, v in values.items() if k in names})

    def header(self, t: float, frame: str = "") -> Any:
        sec, nanosec = stamp_of(t)
        time = self._make("builtin_interfaces/msg/Time", sec=sec, nanosec=nanosec)
        return self._make("std_msgs/msg/Header", stamp=time, frame_id=frame)

    def pose(self, p: Any, q: Any, t: float | None) -> tuple[Any, Any]:
        point = self._make("geometry_msgs/msg/Point", x=p[0], y=p[1], z=p[2])
        quat = self._make("geometry_msgs/msg/Quaternion", x=q[0], y=q[1], z=q[2], w=q[3])
        return point, quat

    def add(self, receive: float, topic: str, typename: str, msg: Any) -> None:
        sec, nanosec = stamp_of(receive)
        self.messages.append((sec * 1_000_000_000 + nanosec, topic, typename, msg))

    def pose_stamped(self, receive: float, topic: str, t: float, p: Any, q: Any) -> None:
        point, quat = self.pose(p, q, t)
        pose = self._make("geometry_msgs/msg/Pose", position=point, orientation=quat)
        msg = self._make("geometry_msgs/msg/PoseStamped", header=self.header(t), pose=pose)
        self.add(receive, topic, "geometry_msgs/msg/PoseStamped", msg)

    def transform(self, t: float, parent: str, child: str, p: Any, q: Any) -> Any:
        v = self._make("geometry_msgs/msg/Vector3", x=p[0], y=p[1], z=p[2])
        _, quat = self.pose(p, q, t)
        tr = self._make("geometry_msgs/msg/Transform", translation=v, rotation=quat)
        return self._make("geometry_msgs/msg/TransformStamped", header=self.header(t, parent),
                          child_frame_id=child, transform=tr)

    def tf(self, receive: float, transforms: list[Any], topic: str = "/tf") -> None:
        msg = self._make("tf2_msgs/msg/TFMessage", transforms=transforms)
        self.add(receive, topic, "tf2_msgs/msg/TFMessage", msg)

    def number(self, receive: float, topic: str, typename: str, value: Any) -> None:
        self.add(receive, topic, typename, self._make(typename, data=value))

    def joint_state(self, receive: float, topic: str, t: float, names: list[str],
                    positions: Any) -> None:
        msg = self._make("sensor_msgs/msg/JointState", header=self.header(t), name=names,
                         position=np.asarray(positions, dtype=np.float64),
                         velocity=np.zeros(0), effort=np.zeros(0))
        self.add(receive, topic, "sensor_msgs/msg/JointState", msg)

    def write(self, path: Path) -> Path:
        """Write the bag (a ROS 1 file, or a ROS 2 folder) in receive-time order."""
        self.messages.sort(key=lambda m: m[0])
        if self.layout == "ros1":
            writer: Any = Writer1(path)
            serialize = self.store.serialize_ros1
        else:
            plugin = StoragePlugin.MCAP if self.layout == "mcap" else StoragePlugin.SQLITE3
            writer = Writer2(path, version=9, storage_plugin=plugin)
            serialize = self.store.serialize_cdr
        writer.open()
        conns = {}
        for _, topic, typename, _ in self.messages:
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, typename, typestore=self.store)
        for ns, topic, typename, msg in self.messages:
            writer.write(conns[topic], ns, serialize(msg, typename))
        writer.close()
        return path

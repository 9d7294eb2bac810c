"""Which features of a LeRobot dataset hold a demonstration's fields: the feature map (TOML).

.. code-block:: toml

    position = { feature = "observation.state", names = ["x", "y", "z"] }         # [m]
    orientation = { feature = "observation.state", names = ["rx", "ry", "rz"],
                    rotation = "rotvec" }   # "quaternion" (x, y, z, w), "rotvec" [rad] or
                                            # "rpy" [rad]: roll, pitch, yaw about the fixed
                                            # x, y, z axes (ROS's convention)
    gripper = { feature = "observation.state", names = ["gripper"] }   # in [0, 1]
    mode = { feature = "observation.mode" }           # optional: the 1-based control mode
    joints = { feature = "observation.joints" }       # optional: every element, in order
    mask = { feature = "observation.commanded" }      # optional: 7 booleans, x … gripper
    interface = "sip-puff"

Each entry names a feature of the dataset's ``meta/info.json`` and the elements to take,
by the feature's ``names`` or by ``index`` (0-based); without either, all its elements in
order. ``position`` and ``orientation``, or ``joints`` alone (the pose then being the robot's
forward kinematics), are required; ``mode`` and ``gripper`` make the episodes demonstrations
that can be lifted. ``mask`` (the seven control dimensions x, y, z, roll, pitch, yaw, gripper
the interface commanded: what ``ifrecon reconstruct`` writes as ``observation.commanded``)
reads a lifted dataset back: a mode may then be 0, a lifted sample whose mask says what it
moves.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ifrecon.core.untrusted import read_toml
from ifrecon.exceptions import BadInput

ROTATIONS = {"quaternion": 4, "rotvec": 3, "rpy": 3}
"""The orientation encodings a map may state, and how many elements each takes."""
FIELDS = ("position", "orientation", "gripper", "mode", "joints", "mask")
KEYS = (*FIELDS, "interface")


@dataclass(frozen=True)
class Elements:
    """Some elements of one feature: by name, by index, or (neither) all of them."""

    feature: str
    names: tuple[str, ...] | None = None
    index: tuple[int, ...] | None = None
    rotation: str | None = None


@dataclass(frozen=True)
class FeatureMap:
    """Which features hold which fields (module docstring)."""

    position: Elements | None = None
    orientation: Elements | None = None
    gripper: Elements | None = None
    mode: Elements | None = None
    joints: Elements | None = None
    mask: Elements | None = None
    interface: str | None = None
    source: str = "feature map"


def _elements(source: str, key: str, value: Any) -> Elements:
    if not isinstance(value, dict):
        raise BadInput(f"{source}: '{key}' is {value!r}; expected a table such as "
                       f"{{ feature = \"observation.state\", names = [...] }}")
    known = ("feature", "names", "index") + (("rotation",) if key == "orientation" else ())
    unknown = sorted(set(value) - set(known))
    if unknown:
        raise BadInput(f"{source}: '{key}' has unknown key {unknown[0]!r}; expected "
                       f"{', '.join(repr(k) for k in known)}")
    feature = value.get("feature")
    if not isinstance(feature, str) or not feature:
        raise BadInput(f"{source}: '{key}.feature' is {feature!r}; expected a feature name of "
                       "the dataset's meta/info.json")
    names = value.get("names")
    index = value.get("index")
    if names is not None and index is not None:
        raise BadInput(f"{source}: '{key}' gives both 'names' and 'index'; expected one")
    if names is not None and (not isinstance(names, list) or not names or
                              not all(isinstance(n, str) for n in names)):
        raise BadInput(f"{source}: '{key}.names' is {names!r}; expected a list of element "
                       "names")
    if index is not None and (not isinstance(index, list) or not index or not all(
            isinstance(i, int) and not isinstance(i, bool) and i >= 0 for i in index)):
        raise BadInput(f"{source}: '{key}.index' is {index!r}; expected a list of 0-based "
                       "element indices")
    rotation = value.get("rotation")
    count = len(names or index or ())
    if key == "mask" and count and count != 7:
        raise BadInput(f"{source}: 'mask' takes {count} elements; expected 7 (x, y, z, roll, "
                       "pitch, yaw, gripper)")
    if key == "orientation":
        if rotation not in ROTATIONS:
            raise BadInput(f"{source}: 'orientation.rotation' is {rotation!r}; expected one "
                           f"of {', '.join(repr(r) for r in ROTATIONS)}")
        count = len(names or index or ())
        if count and count != ROTATIONS[rotation]:
            raise BadInput(f"{source}: 'orientation' takes {count} elements; a {rotation} "
                           f"has {ROTATIONS[rotation]}")
    return Elements(feature, None if names is None else tuple(names),
                    None if index is None else tuple(index), rotation)


def feature_map(data: dict[str, Any], source: str = "feature map") -> FeatureMap:
    """A :class:`FeatureMap` from parsed TOML (or any dict), or BadInput naming the key."""
    unknown = sorted(set(data) - set(KEYS))
    if unknown:
        raise BadInput(f"{source}: unknown key {unknown[0]!r}; expected "
                       f"{', '.join(repr(k) for k in KEYS)}")
    parts = {k: _elements(source, k, data[k]) for k in FIELDS if data.get(k) is not None}
    if ("position" in parts) != ("orientation" in parts):
        given, missing = ("position", "orientation") if "position" in parts else \
            ("orientation", "position")
        raise BadInput(f"{source}: '{given}' without '{missing}'; expected both (or "
                       "'joints' alone, the pose then being the robot's forward kinematics)")
    if "position" not in parts and "joints" not in parts:
        raise BadInput(f"{source}: neither 'position' and 'orientation' nor 'joints' is "
                       "given; expected where the tool pose (or the joints) is")
    interface = data.get("interface")
    if interface is not None and (not isinstance(interface, str) or not interface):
        raise BadInput(f"{source}: 'interface' is {interface!r}; expected an interface name "
                       "or TOML path")
    return FeatureMap(**parts, interface=interface, source=source)


def load_feature_map(path: str | Path) -> FeatureMap:
    """Read a feature map from a TOML file, or BadInput naming the problem."""
    source = str(path)
    data = read_toml(path, "a TOML feature map")
    return feature_map(data, source)


__all__ = ["ROTATIONS", "Elements", "FeatureMap", "feature_map", "load_feature_map"]

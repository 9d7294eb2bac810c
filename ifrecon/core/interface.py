"""Control-mode interfaces: which end-effector dimensions each mode of an interface reaches.

The robot control vector has seven dimensions, in this order (:data:`DIMENSIONS`):
``vx, vy, vz`` linear velocity [m/s], ``wx, wy, wz`` angular velocity [rad/s] and ``g`` the
gripper command. Linear velocities are expressed in the robot's **base frame**. Angular
velocities are expressed in the frame named by :attr:`Interface.frame`: ``"base"`` (the
default, as the built-in interfaces and the paper's xArm7 teleoperation) or ``"tool"`` (the
end effector's own axes). That frame decides how rotations of two segments compose when they
are merged and how angular activity is measured.

Built in (the paper's Figure 2): ``sip-puff`` — seven one-hot modes vx, vy, vz, wx, wy, wz, g,
selected by cycling; ``joystick`` — four modes (vx, vy), (vz, wz), (wx, wy), g, cycled with a
button.

A user's own interface is a TOML file::

    name = "head-array"          # optional; defaults to the file's stem
    cycles = true                # mode selection passes through intermediate modes
    frame = "base"               # "base" or "tool": frame of the angular velocities
    modes = [["vx", "vy"], ["vz"], ["wx", "wy", "wz"], ["g"]]   # mode 1, mode 2, ...
"""

from __future__ import annotations

import json
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ifrecon.core.untrusted import PARSE_ERRORS, PATH_ERRORS, READ_ERRORS, is_file
from ifrecon.exceptions import BadInterfaceFile, UnknownInterface

DIMENSIONS: tuple[str, ...] = ("vx", "vy", "vz", "wx", "wy", "wz", "g")
"""The seven control dimensions, in mask column order."""

POSE_DIMENSIONS = 6
"""The first six dimensions are the end-effector twist; the seventh is the gripper."""

FRAMES = ("base", "tool")


@dataclass(frozen=True)
class Interface:
    """A control-mode paradigm: the dimensions each 1-based mode index makes available.

    Attributes:
        name: Identifier (``"sip-puff"``, ``"joystick"`` or a user's).
        modes: ``modes[k - 1]`` is the tuple of dimension names of mode ``k``.
        cycles: True when selecting a mode passes through the modes in between, so the
            one-sample transients of Algorithm 1 are removed; False for direct selection.
        frame: Frame of the angular velocities, ``"base"`` or ``"tool"``.
    """

    name: str
    modes: tuple[tuple[str, ...], ...]
    cycles: bool = True
    frame: str = "base"
    _table: NDArray[np.bool_] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not self.modes:
            raise BadInterfaceFile(self.name, "an interface needs at least one mode")
        for k, dims in enumerate(self.modes, start=1):
            if not dims:
                raise BadInterfaceFile(self.name, f"mode {k} has no dimensions")
            for d in dims:
                if d not in DIMENSIONS:
                    raise BadInterfaceFile(
                        self.name,
                        f"mode {k} names dimension {d!r}; expected one of {', '.join(DIMENSIONS)}",
                    )
            if len(set(dims)) != len(dims):
                raise BadInterfaceFile(self.name, f"mode {k} repeats a dimension: {list(dims)}")
        owner: dict[str, int] = {}
        for k, dims in enumerate(self.modes, start=1):
            for d in dims:
                if d in owner:
                    raise BadInterfaceFile(
                        self.name, f"dimension {d!r} is in mode {owner[d]} and mode {k}; "
                        "expected each dimension in at most one mode")
                owner[d] = k
        if self.frame not in FRAMES:
            raise BadInterfaceFile(
                self.name, f"frame {self.frame!r}: expected one of {', '.join(FRAMES)}"
            )
        # Row 0 is the "lifted" pseudo-mode (no single mode); rows 1..K are the modes.
        table = np.zeros((len(self.modes) + 1, len(DIMENSIONS)), dtype=bool)
        for k, dims in enumerate(self.modes, start=1):
            for d in dims:
                table[k, DIMENSIONS.index(d)] = True
        table.flags.writeable = False
        object.__setattr__(self, "_table", table)

    @property
    def n_modes(self) -> int:
        """Number of modes; valid mode indices are 1 … n_modes."""
        return len(self.modes)

    @property
    def max_dimensions(self) -> int:
        """The interface dimensionality l: most dimensions one mode reaches at once."""
        return max(len(d) for d in self.modes)

    def mask(self, mode: NDArray[np.int64]) -> NDArray[np.bool_]:
        """Control-mode mask (N, 7), a new array, of a mode sequence (N,) of entries 1 … n_modes."""
        # np.take gathers rows several times faster than self._table[mode] (same values).
        out: NDArray[np.bool_] = np.take(self._table, mode, axis=0)
        return out

    def mode_mask(self, k: int) -> NDArray[np.bool_]:
        """Mask row (7,) of mode ``k`` (1-based)."""
        out: NDArray[np.bool_] = self._table[k]
        return out

    @property
    def is_builtin(self) -> bool:
        """True for ``sip-puff`` and ``joystick`` exactly as shipped."""
        return BUILTIN.get(self.name) == self

    def to_dict(self) -> dict[str, Any]:
        """The definition as plain data (the TOML file's keys).

        :func:`interface_from_dict` reads it back; outputs carry it inline so that they read
        back anywhere.
        """
        return {"name": self.name, "modes": [list(m) for m in self.modes],
                "cycles": self.cycles, "frame": self.frame}


SIP_PUFF = Interface(
    "sip-puff", (("vx",), ("vy",), ("vz",), ("wx",), ("wy",), ("wz",), ("g",)), cycles=True
)
JOYSTICK = Interface(
    "joystick", (("vx", "vy"), ("vz", "wz"), ("wx", "wy"), ("g",)), cycles=True
)
BUILTIN: dict[str, Interface] = {i.name: i for i in (SIP_PUFF, JOYSTICK)}


def load_interface(spec: str | Path | Interface) -> Interface:
    """Return a built-in interface by name, or read one from a TOML file.

    Args:
        spec: ``"sip-puff"``, ``"joystick"``, a path to a ``.toml`` file, or an
            :class:`Interface` (returned as is).

    Raises:
        UnknownInterface: ``spec`` is neither a built-in name nor an existing file.
        BadInterfaceFile: the file does not follow the format in this module's docstring.
    """
    if isinstance(spec, Interface):
        return spec
    name = str(spec)
    if name in BUILTIN:
        return BUILTIN[name]
    path = Path(name)
    if not is_file(path):
        raise UnknownInterface(_clip(name), sorted(BUILTIN))
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except READ_ERRORS as err:
        raise BadInterfaceFile(str(path), f"cannot read TOML: {_clip(str(err))}") from err
    return interface_from_dict(data, str(path), default_name=path.stem)


def interface_from_dict(data: Any, source: str, default_name: str = "custom") -> Interface:
    """Build an interface from its definition (a TOML file's keys, or :meth:`Interface.to_dict`).

    Args:
        data: Mapping with ``modes`` and optionally ``name``, ``cycles``, ``frame``.
        source: Where the definition came from, for messages.
        default_name: Name when ``data`` has none.

    Raises:
        BadInterfaceFile: unknown keys or a value of the wrong kind, naming ``source``.
    """
    if not isinstance(data, dict):
        raise BadInterfaceFile(source, f"found {type(data).__name__}; expected a table of "
                               "name, cycles, frame, modes")
    unknown = set(data) - {"name", "cycles", "frame", "modes"}
    if unknown:
        raise BadInterfaceFile(
            source, f"unknown keys {sorted(unknown)}; expected name, cycles, frame, modes"
        )
    modes = data.get("modes")
    if not isinstance(modes, list) or not all(
        isinstance(m, list) and all(isinstance(d, str) for d in m) for m in modes
    ):
        raise BadInterfaceFile(source, 'key "modes": expected a list of lists of dimension names')
    cycles = data.get("cycles", True)
    if not isinstance(cycles, bool):
        raise BadInterfaceFile(source, f'key "cycles": found {cycles!r}; expected true/false')
    frame = data.get("frame", "base")
    if not isinstance(frame, str):
        raise BadInterfaceFile(source, f'key "frame": found {frame!r}; expected "base" or "tool"')
    label = data.get("name", default_name)
    if not isinstance(label, str) or not label.strip():
        raise BadInterfaceFile(source, f'key "name": found {label!r}; expected a non-empty text')
    try:
        return Interface(label, tuple(tuple(m) for m in modes), cycles=cycles, frame=frame)
    except BadInterfaceFile as err:
        raise BadInterfaceFile(source, err.problem) from err


def interface_from_metadata(value: str, data_file: str | Path) -> Interface:
    """Resolve the interface a data file's metadata names, treating it as data, not a path.

    ``value`` is a built-in name, an inline JSON definition (``{"name": …, "modes": …}``, as
    ifrecon writes for a custom interface), or a TOML file **relative to the data file's own
    folder** that stays inside it. Absolute paths and paths that leave the folder are refused:
    a recording must not make ifrecon read files elsewhere (pass ``interface=`` /
    ``--interface`` for that).

    Raises:
        UnknownInterface: nothing of that name; the message says where it was looked for.
        BadInterfaceFile: an inline definition or TOML file that is malformed.
    """
    text = value.strip()
    if text in BUILTIN:
        return BUILTIN[text]
    if text.startswith("{"):
        try:
            data = json.loads(text)
        except PARSE_ERRORS as err:
            raise BadInterfaceFile(str(data_file), f"inline interface definition is not "
                                   f"valid JSON ({_clip(str(err))})") from err
        return interface_from_dict(data, f"{data_file} (inline interface)")
    folder = Path(data_file).resolve().parent
    try:
        candidate = Path(text)
        if text and not candidate.is_absolute():
            resolved = (folder / candidate).resolve()
            inside = os.path.commonpath([resolved, folder]) == str(folder)
            if inside and resolved.is_file():
                return load_interface(resolved)
    except PATH_ERRORS:
        pass  # no file can have such a name: an unknown interface
    raise UnknownInterface(
        _clip(text), sorted(BUILTIN),
        where=f"named by {data_file}; a TOML file must lie in that file's folder "
        "(relative path), or be given with interface= / --interface")


def _clip(text: str, at: int = 80) -> str:
    """``text`` cut for a message (a hostile name can be megabytes long)."""
    return text if len(text) <= at else text[:at] + f"… ({len(text)} characters)"

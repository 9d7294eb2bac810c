"""What a recording read through a map (a bag's topic map, a dataset's feature map) needs.

Both readers take the robot's kinematics as a function (the io layer knows no robot) and the
interface by name; the checks of what the map asks for are the same.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from ifrecon.core.interface import Interface, load_interface
from ifrecon.exceptions import BadInput

F64 = NDArray[np.float64]

Forward = Callable[[F64], tuple[F64, F64]]
"""Forward kinematics: joint angles (N, nv) [rad] → positions (N, 3) [m], quaternions (N, 4)."""


def recording_interface(source: str, kind: str, map_source: str, *, pose: bool,
                        forward: Forward | None, lifts: bool,
                        interface: str | Interface | None,
                        map_interface: str | None) -> Interface | None:
    """The interface the episodes are demonstrations of, or None for pose trajectories.

    Args:
        source: The recording, for messages.
        kind: ``"topic map"`` or ``"feature map"``.
        map_source: The map's file.
        pose: The map gives the pose (else the joints' forward kinematics is needed).
        forward: The robot's forward kinematics, if a robot was given.
        lifts: The map gives mode and gripper.
        interface: The caller's interface (overrides the map's).
        map_interface: The map's interface.

    Raises:
        BadInput: joints without a pose and no robot, or mode and gripper without an
            interface.
    """
    if not pose and forward is None:
        raise BadInput(f"{source}: the {kind} gives joints but no pose; the pose is the "
                       "robot's forward kinematics of the joints: give the robot (--robot)")
    chosen = interface if interface is not None else map_interface
    if not lifts:
        return None
    if chosen is None:
        raise BadInput(f"{source}: the {kind} ({map_source}) gives mode and gripper but no "
                       "interface; add interface = \"sip-puff\" (or a TOML path) or pass "
                       "--interface")
    return load_interface(chosen)


__all__ = ["Forward", "recording_interface"]

"""Scripted staircase demonstrations: what a limited interface records, made in code.

A scripted user moves through a list of *moves*; each move names a few dimensions that one
mode of the interface reaches and how far to go in each. Before a move the user switches mode
(cycling through the modes in between, one sample each where the interface cycles), pauses,
then drives every named dimension at constant speed until it has gone its distance. The
recording is what a real interface logs: pose, gripper, mode, and the clearance to spherical
obstacles. It is deterministic and exact, which makes it the ground truth of tests and the
example shipped with the package. The teleoperation simulator of ``ifrecon.sim`` adds the
human imperfections; this module deliberately does not.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ifrecon.core import quaternion as quat
from ifrecon.core.demonstration import Demonstration
from ifrecon.core.interface import DIMENSIONS, Interface, load_interface
from ifrecon.exceptions import BadParameter

Move = dict[str, float]
"""Dimension name → distance: [m] for vx/vy/vz, [rad] for wx/wy/wz, target in [0, 1] for g."""


@dataclass(frozen=True)
class Sphere:
    """A spherical obstacle: centre [m] in the base frame and radius [m]."""

    centre: tuple[float, float, float]
    radius: float


def _mode_for(interface: Interface, dims: Sequence[str]) -> int:
    for k, mode_dims in enumerate(interface.modes, start=1):
        if set(dims) <= set(mode_dims):
            return k
    raise BadParameter("move", list(dims), f"dimensions that one mode of {interface.name} reaches")


def staircase(
    moves: Sequence[Move],
    interface: str | Interface = "sip-puff",
    *,
    rate_hz: float = 100.0,
    speed: float = 0.08,
    angular_speed: float = 0.4,
    gripper_speed: float = 1.0,
    pause: int = 20,
    start_position: Sequence[float] = (0.4, 0.0, 0.3),
    start_orientation: Sequence[float] = (1.0, 0.0, 0.0, 0.0),
    obstacles: Sequence[Sphere] = (),
    robot: str | None = None,
) -> Demonstration:
    """Record a scripted demonstration (see the module docstring).

    Args:
        moves: The moves, in order; each one's dimensions must lie in one mode.
        interface: Interface name, TOML path or object.
        rate_hz: Sampling rate [Hz].
        speed: Linear speed while a linear dimension moves [m/s].
        angular_speed: Angular speed while an angular dimension moves [rad/s].
        gripper_speed: Rate of the gripper command while it moves [1/s].
        pause: Samples of stillness after each mode switch.
        start_position: Initial tool position [m].
        start_orientation: Initial tool orientation, quaternion (x, y, z, w).
        obstacles: Spheres whose distance to the tool is recorded as clearance [m].
        robot: Robot name recorded in the demonstration.
    """
    iface = load_interface(interface)
    dt = 1.0 / rate_hz
    rates = {d: speed for d in DIMENSIONS[:3]} | {d: angular_speed for d in DIMENSIONS[3:6]}
    rates["g"] = gripper_speed
    p = np.array(start_position, dtype=float)
    q = np.array(start_orientation, dtype=float)
    g = 0.0
    mode = 1
    P: list[NDArray[np.float64]] = [p.copy()]
    Q: list[NDArray[np.float64]] = [q.copy()]
    G: list[float] = [g]
    M: list[int] = [mode]

    def record(n: int, m: int) -> None:
        for _ in range(n):
            P.append(p.copy())
            Q.append(q.copy())
            G.append(g)
            M.append(m)

    for move in moves:
        target = _mode_for(iface, list(move))
        if target != mode:
            if iface.cycles:
                k = mode
                while True:
                    k = k % iface.n_modes + 1
                    if k == target:
                        break
                    record(1, k)
            mode = target
            record(pause, mode)
        if "g" in move:
            goal = float(move["g"])
            n = int(np.ceil(abs(goal - g) / (rates["g"] * dt)))
            start_g = g
            for i in range(1, n + 1):
                g = start_g + (goal - start_g) * i / n
                record(1, mode)
            continue
        left = {d: float(v) for d, v in move.items()}
        while any(abs(v) > 1e-12 for v in left.values()):
            v = np.zeros(6)
            for d, rem in left.items():
                i = DIMENSIONS.index(d)
                step = np.sign(rem) * min(abs(rem), rates[d] * dt)
                v[i] = step
                left[d] = rem - step
            p = p + v[:3]
            if np.any(v[3:]):
                dq = quat.exp(v[3:])
                q = quat.multiply(q, dq) if iface.frame == "tool" else quat.multiply(dq, q)
            record(1, mode)
        record(pause, mode)

    pos = np.array(P)
    clearance = None
    if obstacles:
        clearance = np.min([np.linalg.norm(pos - np.array(o.centre), axis=1) - o.radius
                            for o in obstacles], axis=0)
    return Demonstration(
        time=np.arange(len(P)) * dt, position=pos, orientation=quat.normalize(np.array(Q)),
        gripper=np.array(G), mode=np.array(M), interface=iface, clearance=clearance,
        robot=robot, source="synthetic",
    )


PICK_AND_PLACE: list[Move] = [
    {"vx": 0.12}, {"vy": -0.10}, {"vz": -0.12}, {"g": 1.0}, {"vz": 0.12},
    {"vx": -0.20}, {"vy": 0.25}, {"wz": 0.8}, {"vz": -0.10}, {"g": 0.0}, {"vz": 0.08},
]
"""The shipped example's script: reach, grasp, lift, carry, turn, place near an obstacle."""

PICK_AND_PLACE_JOYSTICK: list[Move] = [
    {"vx": 0.12}, {"vy": -0.10}, {"vz": -0.12}, {"g": 1.0}, {"vz": 0.12},
    {"vx": -0.20, "vy": 0.25}, {"wz": 0.8}, {"vz": -0.10}, {"g": 0.0}, {"vz": 0.08},
]
"""The same task through the joystick: x then y in mode 1 (the one-axis habit), later x+y."""

PLACE_OBSTACLE = Sphere((0.32, 0.19, 0.2), 0.03)
"""An obstacle beside the place location, so the final descent is environment-constrained."""

"""Builders of small exact demonstrations for the algorithm tests."""

from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np

from ifrecon import Demonstration
from ifrecon.core import quaternion as quat
from ifrecon.core.interface import DIMENSIONS, Interface, load_interface


def from_steps(modes: Sequence[int], steps: np.ndarray, interface: str | Interface = "sip-puff",
               gripper: Sequence[float] | None = None, clearance: Sequence[float] | None = None,
               dt: float = 0.01) -> Demonstration:
    """A demonstration whose sample k+1 moves by ``steps[k]`` (6-D twist × dt) from sample k.

    ``modes`` has one entry per sample (N); ``steps`` has N-1 rows of
    (dx, dy, dz [m], rx, ry, rz [rad], base-frame rotation vector).
    """
    iface = load_interface(interface)
    n = len(modes)
    steps = np.asarray(steps, dtype=float).reshape(n - 1, 6)
    p = np.zeros((n, 3))
    p[0] = (0.4, 0.0, 0.3)
    q = np.zeros((n, 4))
    q[0] = (1.0, 0.0, 0.0, 0.0)
    for k in range(n - 1):
        p[k + 1] = p[k] + steps[k, :3]
        dq = quat.exp(steps[k, 3:])
        q[k + 1] = quat.multiply(q[k], dq) if iface.frame == "tool" else quat.multiply(dq, q[k])
    return Demonstration(
        time=np.arange(n) * dt, position=p, orientation=quat.normalize(q),
        gripper=np.zeros(n) if gripper is None else np.asarray(gripper, dtype=float),
        mode=np.asarray(modes), interface=iface,
        clearance=None if clearance is None else np.asarray(clearance, dtype=float),
    )


def runs(spec: Sequence[tuple[int, int, dict[str, float]]], interface: str = "sip-puff",
         **kw: object) -> Demonstration:
    """Concatenate runs ``(mode, samples, {dim: step per sample})`` into a demonstration.

    The first sample is the start pose; each run contributes ``samples`` samples, each moved by
    its per-sample step from the previous one.
    """
    modes = [spec[0][0]]
    steps = []
    for mode, count, step in spec:
        row = np.zeros(6)
        for d, v in step.items():
            row[DIMENSIONS.index(d)] = v
        modes += [mode] * count
        steps += [row] * count
    modes = modes[:-1] if len(modes) > len(steps) + 1 else modes
    return from_steps(modes, np.array(steps[: len(modes) - 1]), interface, **kw)  # type: ignore[arg-type]


@functools.cache
def simulated(task: str, interface: str, robot: str, seed: int) -> tuple[Demonstration, str, bool]:
    """``simulate(task, interface, robot, np.random.default_rng(seed))``, once per test process.

    Seeded, so every test would simulate the same attempt; what it gives (a demonstration, a
    name, a flag) is immutable, so the tests that use the same attempt share it.
    """
    from ifrecon.robot.model import load_robot
    from ifrecon.sim.simulate import simulate

    return simulate(task, interface, load_robot(robot), np.random.default_rng(seed))

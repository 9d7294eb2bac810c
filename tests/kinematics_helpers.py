"""Demonstrations made from joint-space paths, for the kinematics tests."""

from __future__ import annotations

import numpy as np

from ifrecon import Demonstration
from ifrecon.robot.model import Robot


def demo_from_joints(robot: Robot, path: np.ndarray, dt: float = 0.01,
                     frame: str | None = None, with_joints: bool = False) -> Demonstration:
    """The tool poses of a joint-angle path (N, nv), as a sip/puff mode-1 demonstration."""
    poses = [robot.fk(th, frame) for th in path]
    n = len(path)
    return Demonstration(
        time=np.arange(n) * dt, position=np.array([p for p, _ in poses]),
        orientation=np.array([q for _, q in poses]), gripper=np.zeros(n),
        mode=np.ones(n, dtype=int), interface="sip-puff",
        joints=np.asarray(path) if with_joints else None, robot=robot.name,
    )

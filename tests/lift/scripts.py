"""Scripted demonstrations for the kinematics-aware lifting tests."""

import numpy as np

from ifrecon.sim.synthetic import staircase

# Found by search (tools-free, fixed here): tilt the tool about y, then lower it. Each
# one-axis move is fine on the xArm7, but doing both at once drives joint6 below its limit.
TILT_THEN_LOWER = [{"wy": -1.34}, {"vz": -0.22}]
OFFSET = np.array([-0.11, 0.02, 0.13])


def from_home(robot, moves, offset=OFFSET, **kw):
    """The same script of moves, started from the robot's home tool pose plus an offset."""
    p, q = robot.fk(robot.home)
    kw = {"speed": 0.03, "angular_speed": 0.15} | kw
    return staircase(moves, "sip-puff", start_position=p + offset, start_orientation=q, **kw)

"""Scripted demonstrations for the kinematics-aware lifting tests."""

import numpy as np
from hypothesis import strategies as st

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


DIMS = ["vx", "vy", "vz", "wx", "wy", "wz"]


@st.composite
def one_axis_scripts(draw, linear: float, angular: float, offset: float):
    """Two to four one-axis moves of up to ``linear`` [m] or ``angular`` [rad], and a start
    offset of up to ``offset`` [m] per axis."""
    moves = []
    for _ in range(draw(st.integers(2, 4))):
        dim = draw(st.sampled_from(DIMS))
        scale = linear if dim[0] == "v" else angular
        moves.append({dim: draw(st.floats(-scale, scale).filter(lambda v: abs(v) > 0.02))})
    shift = draw(st.tuples(*[st.floats(-offset, offset)] * 3))
    return moves, np.array(shift)

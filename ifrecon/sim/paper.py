"""The paper's published results (HRI 2026, xArm7), transcribed for side-by-side reports.

Values are mean and standard deviation over demonstrations (std None where the paper gives a
single demonstration); percentages are the paper's changes from raw. Tasks are named as in
:mod:`ifrecon.sim.tasks`.
"""

from __future__ import annotations

TASK_ORDER = ("pick-and-place", "pour", "peg-in-hole", "stir", "brush-hair", "cut-food")

Value = tuple[float, float | None]

# Table 1: maximum number of controllable dimensions for a composed segment.
TABLE1: dict[str, dict[str, Value]] = {
    "joystick": {"pick-and-place": (4.4, 0.8), "pour": (4.8, 1.0), "peg-in-hole": (4.0, 0.0),
                 "stir": (4.0, 0.0), "brush-hair": (4.0, 0.0), "cut-food": (4.0, 0.0)},
    "sip-puff": {"pick-and-place": (3.2, 0.7), "pour": (4.0, 0.0), "peg-in-hole": (2.5, 0.5),
                 "stir": (2.0, 0.0), "brush-hair": (2.7, 0.9), "cut-food": (3.2, 0.7)},
}

# Successful demonstrations collected (5 unless fewer).
SUCCESSES: dict[str, dict[str, int]] = {
    "joystick": dict.fromkeys(TASK_ORDER, 5),
    "sip-puff": dict.fromkeys(TASK_ORDER, 5) | {"pour": 1, "cut-food": 3},
}

# Tables 2 and 3: execution time [s] and path length [m].
RAW_TIME: dict[str, dict[str, Value]] = {
    "joystick": {"pick-and-place": (46.7, 3.5), "pour": (50.1, 9.0), "peg-in-hole": (11.3, 0.6),
                 "stir": (46.4, 6.6), "brush-hair": (17.7, 1.8), "cut-food": (21.3, 4.2)},
    "sip-puff": {"pick-and-place": (44.5, 14.0), "pour": (37.9, None),
                 "peg-in-hole": (16.8, 0.3), "stir": (24.5, 1.7), "brush-hair": (16.3, 1.8),
                 "cut-food": (18.3, 2.7)},
}
RAW_DIST: dict[str, dict[str, Value]] = {
    "joystick": {"pick-and-place": (2.1, 0.3), "pour": (2.1, 0.3), "peg-in-hole": (0.6, 0.0),
                 "stir": (2.5, 0.5), "brush-hair": (0.8, 0.0), "cut-food": (1.0, 0.2)},
    "sip-puff": {"pick-and-place": (1.8, 0.6), "pour": (2.5, None), "peg-in-hole": (0.8, 0.1),
                 "stir": (1.5, 0.1), "brush-hair": (0.9, 0.1), "cut-food": (1.2, 0.1)},
}
# % change from raw: (smoothed time, smoothed dist, reconstructed time, reconstructed dist)
CHANGE: dict[str, dict[str, tuple[float, float, float, float]]] = {
    "joystick": {"pick-and-place": (0.0, -0.4, -35.0, -16.1), "pour": (0.0, -0.4, -23.6, -9.0),
                 "peg-in-hole": (0.0, -0.3, -17.4, -13.7), "stir": (0.0, -0.4, -21.0, -7.6),
                 "brush-hair": (0.0, -0.3, -23.9, -9.1), "cut-food": (0.0, -1.1, -34.6, -13.2)},
    "sip-puff": {"pick-and-place": (0.0, -2.1, -33.2, -18.4), "pour": (0.0, -3.1, -25.7, -8.3),
                 "peg-in-hole": (0.0, -2.5, -38.3, -49.9), "stir": (0.0, -2.6, -35.3, -17.0),
                 "brush-hair": (0.0, -4.9, -28.6, -18.9), "cut-food": (0.0, -3.3, -33.1, -12.0)},
}
# Average % change over tasks: (smoothed dist, reconstructed time, reconstructed dist)
AVERAGE: dict[str, tuple[float, float, float]] = {
    "joystick": (-0.5, -25.9, -11.5),
    "sip-puff": (-3.1, -33.4, -23.6),
}


def fmt(v: Value) -> str:
    """``mean ± std`` (or the mean alone)."""
    mean, std = v
    return f"{mean:.1f}" if std is None else f"{mean:.1f} ± {std:.1f}"

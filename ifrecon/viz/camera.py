"""Where the viewer's camera looks from: framed on what the demonstration does.

The camera targets the centre of the bounding box of the paths shown (raw and lifted
together) and stands far enough to fit the box, and the arm's reach over it, in meshcat's
default 75° field of view. Views: ``three-quarter`` (front-left and above, the default),
``front`` (along the base's x axis, facing the arm), ``side`` (along y) and ``top``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ifrecon.exceptions import BadParameter

F64 = NDArray[np.float64]

VIEWS: dict[str, tuple[float, float, float]] = {
    "three-quarter": (1.0, -0.8, 0.7),
    "front": (1.0, 0.0, 0.15),
    "side": (0.0, -1.0, 0.15),
    "top": (0.05, 0.0, 1.0),
}
"""The direction [base frame] from the target to the camera, per view."""
FOV_DEG = 75.0
"""meshcat's default vertical field of view [deg]."""
FILL = 0.9
"""Share of the view's height that the framed sphere takes."""


class Camera(NamedTuple):
    """A camera placement in the robot's base frame.

    Attributes:
        target: The point looked at [m] (3,).
        eye: Where the camera stands [m] (3,).
    """

    target: F64
    eye: F64


def frame_camera(points: F64, view: str = "three-quarter", *, margin: float = 0.05) -> Camera:
    """The camera that frames ``points`` [m] (N, 3) from ``view``.

    Args:
        points: Everything to keep in the frame (the paths, the tool's reach), base frame [m].
        view: One of :data:`VIEWS`.
        margin: Added to the bounding sphere's radius [m].

    Raises:
        BadParameter: an unknown view, or no finite points.
    """
    if view not in VIEWS:
        raise BadParameter("camera", view, f"one of {', '.join(VIEWS)}")
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    p = p[np.isfinite(p).all(axis=1)]
    if not len(p):
        raise BadParameter("points", "no finite points", "positions [m] to frame")
    lo, hi = p.min(axis=0), p.max(axis=0)
    target = (lo + hi) / 2
    radius = float(np.linalg.norm(hi - lo)) / 2 + margin
    distance = radius / math.sin(math.radians(FOV_DEG) * FILL / 2)
    direction = np.asarray(VIEWS[view], dtype=float)
    return Camera(target, target + distance * direction / np.linalg.norm(direction))

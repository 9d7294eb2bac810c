"""The service's work, run in its worker processes: each keeps the robot models it has built.

A worker process builds a robot (Pinocchio model, collision model) once, on the first request
that names it, and answers every later request for it from memory. Functions here take and
return plain JSON-ready values, so that they cross the process boundary cheaply; bad input
comes back as :class:`~ifrecon.exceptions.BadInput`, which the app turns into 422.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ifrecon.core.trajectory import PoseTrajectory
from ifrecon.exceptions import BadInput

_ROBOTS: dict[str, Any] = {}


def robot(name: str) -> Any:
    """The named robot, built once per worker process.

    Only the robots ifrecon ships: a request never makes the server read a file it names.

    Raises:
        BadInput: another name.
    """
    from ifrecon.robot.model import load_robot, shipped_robots

    if name not in shipped_robots():
        raise BadInput(f"request: robot {name!r} is not served; expected one of "
                       f"{', '.join(shipped_robots())}")
    if name not in _ROBOTS:
        _ROBOTS[name] = load_robot(name)
    return _ROBOTS[name]


def warm(names: list[str]) -> None:
    """Build the robots (and their collision models) before the first request needs them."""
    from ifrecon.feasibility.check import self_model

    for name in names:
        self_model(robot(name), True, 0.0)


def trajectory(data: Any) -> PoseTrajectory:
    """A pose trajectory from a request's ``demonstration`` object, or BadInput naming the field."""
    if not isinstance(data, dict):
        raise BadInput(f"request: 'demonstration' is {type(data).__name__}; expected an object "
                       "with 'time', 'position' and 'orientation'")
    missing = [k for k in ("time", "position", "orientation") if k not in data]
    if missing:
        raise BadInput(f"request: 'demonstration' has no {missing[0]!r}; expected 'time' [s], "
                       "'position' [[x, y, z], …] [m] and 'orientation' [[qx, qy, qz, qw], …]")
    arrays = {}
    for key in ("time", "position", "orientation"):
        try:
            arrays[key] = np.asarray(data[key], dtype=float)
        except (TypeError, ValueError):
            raise BadInput(f"request: 'demonstration.{key}' is not an array of numbers") from None
    return PoseTrajectory(time=arrays["time"], position=arrays["position"],
                          orientation=arrays["orientation"], source="request")


def check(payload: dict[str, Any]) -> dict[str, Any]:
    """``POST /v1/check``: the report as ``ifrecon check --json`` prints it."""
    from ifrecon.feasibility.check import check_feasibility

    name = payload.get("robot")
    if not isinstance(name, str) or not name:
        raise BadInput(f"request: 'robot' is {name!r}; expected a robot name, e.g. 'xarm7'")
    demo = trajectory(payload.get("demonstration"))
    table = payload.get("table", 0.0)
    report = check_feasibility(demo, robot(name), frame=payload.get("frame"),
                               solver=payload.get("solver", "active-set"),
                               search_paths=bool(payload.get("search", True)),
                               self_collision=bool(payload.get("self_collision", True)),
                               table=None if table is None else float(table))
    out: dict[str, Any] = report.to_dict()
    return out


def robot_facts(name: str) -> dict[str, Any]:
    """``GET /v1/robots/{name}``: joints, limits [rad, rad/s, rad/s²], home, frames."""
    r = robot(name)

    def listed(values: Any) -> list[float | None]:
        return [float(v) if np.isfinite(v) else None for v in np.asarray(values, dtype=float)]
    return {"name": r.name, "joints": list(r.joint_names), "lower": listed(r.lower),
            "upper": listed(r.upper), "velocity": listed(r.velocity),
            "acceleration": listed(r.acceleration), "home": listed(r.home),
            "tool_frame": r.tool_frame}

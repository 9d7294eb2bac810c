"""``prepare_dataset``: lift a set of demonstrations and turn them into training pairs.

The pairs are defined in :mod:`ifrecon.core.dataset`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from ifrecon.core.dataset import HORIZON, Dataset, Episode, Lift, build, lookahead
from ifrecon.core.demonstration import Demonstration
from ifrecon.core.environment_state import EnvironmentState
from ifrecon.core.interface import Interface
from ifrecon.exceptions import BadParameter
from ifrecon.lift.reconstruction import reconstruct


def prepare_dataset(demos: Sequence[Demonstration], interface: str | Interface | None = None,
                    robot: Any = None, scene: Any = None, lift: Lift = "kinematic",
                    task: str = "", horizon: int = HORIZON,
                    progress: Callable[[int], None] | None = None, **params: Any) -> Dataset:
    """Lift demonstrations and return training pairs with per-demo feasibility verdicts.

    An episode of a simulated task (``demo.task``, as :func:`~ifrecon.sim.simulate.simulate`
    records it) carries its objects' poses along the lifted demonstration
    (:func:`~ifrecon.sim.objects.environment_state`), on the arm it ran on.

    Args:
        demos: Raw demonstrations.
        interface: Interface override (default: each demo's own).
        robot: Robot for the kinematics-aware lift and the feasibility verdicts.
        scene: Obstacles for scene-aware lifting (with ``robot``).
        lift: ``"raw"`` (no lifting), ``"paper"`` (the paper's algorithm) or ``"kinematic"``
            (merges checked on ``robot``; needs a robot).
        task: Task label stored with every episode.
        horizon: Look-ahead of the actions [samples].
        progress: Called with 1 after each demonstration (a progress bar's ``update``).
        **params: :class:`~ifrecon.ReconstructionParams` fields.
    """
    if lift not in ("raw", "paper", "kinematic"):
        raise BadParameter("lift", lift, "raw, paper or kinematic")
    if lift == "kinematic" and robot is None:
        raise BadParameter("robot", None, "a robot for lift='kinematic'")
    lookahead(2, horizon)  # validates it before any lifting
    episodes = []
    arms: dict[str, Any] = {}  # the robots simulated demonstrations ran on, loaded once
    for d in demos:
        report = None
        if lift == "raw":
            out = d
            if robot is not None:
                from ifrecon.feasibility.check import check_feasibility

                report = check_feasibility(d, robot)
        else:
            # the paper's lift is judged on the arm as lifted (repair=False: no merge checked)
            rec = reconstruct(d, interface, robot=robot,
                              scene=scene if lift == "kinematic" else None,
                              repair=lift == "kinematic", **params)
            out, report = rec.demo, rec.feasibility
        feasible, reason = (None, "") if report is None else (report.feasible, report.reason)
        episodes.append(Episode(out, d.source, feasible, reason, task,
                                _environment(out, robot, arms)))
        if progress is not None:
            progress(1)
    return build(episodes, lift, horizon)


def _environment(demo: Demonstration, robot: Any, arms: dict[str, Any]
                 ) -> EnvironmentState | None:
    """The poses of a simulated task's objects along ``demo`` (None for a recording).

    Of the task ``demo.task`` names, on the arm it ran on (``demo.robot``, else ``robot``):
    what the LeRobot export writes as ``observation.environment_state``.
    """
    from ifrecon.sim.tasks import TASKS

    name = demo.robot or (robot if isinstance(robot, str) else getattr(robot, "name", None))
    if demo.task not in TASKS or name is None:
        return None
    from ifrecon.robot.model import load_robot
    from ifrecon.sim.objects import environment_state

    if name not in arms:
        arms[name] = robot if getattr(robot, "name", None) == name else load_robot(name)
    return environment_state(demo, arms[name])

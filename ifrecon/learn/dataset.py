"""``prepare_dataset``: lift a set of demonstrations and turn them into training pairs.

The pairs are defined in :mod:`ifrecon.core.dataset`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from ifrecon.core.batch import map as batch_map
from ifrecon.core.dataset import HORIZON, Dataset, Episode, Lift, build, lookahead
from ifrecon.core.demonstration import Demonstration
from ifrecon.core.environment_state import EnvironmentState
from ifrecon.core.interface import Interface
from ifrecon.exceptions import BadInput, BadParameter, IfreconError
from ifrecon.lift.reconstruction import reconstruct


def prepare_dataset(demos: Sequence[Demonstration], interface: str | Interface | None = None,
                    robot: Any = None, scene: Any = None, lift: Lift = "kinematic",
                    task: str = "", horizon: int = HORIZON,
                    progress: Callable[[int], None] | None = None, *, jobs: int = 1,
                    executor: str = "processes", address: str | None = None,
                    **params: Any) -> Dataset:
    """Lift demonstrations and return training pairs with per-demo feasibility verdicts.

    An episode of a simulated task (``demo.task``, as :func:`~ifrecon.sim.simulate.simulate`
    records it) carries its objects' poses along the lifted demonstration
    (:func:`~ifrecon.sim.objects.environment_state`), on the arm it ran on.

    Args:
        demos: Raw demonstrations.
        interface: Interface override (default: each demo's own).
        robot: Robot (or its name) for the kinematics-aware lift and the feasibility verdicts.
        scene: Obstacles for scene-aware lifting (with ``robot``).
        lift: ``"raw"`` (no lifting), ``"paper"`` (the paper's algorithm) or ``"kinematic"``
            (merges checked on ``robot``; needs a robot).
        task: Task label stored with every episode.
        horizon: Look-ahead of the actions [samples].
        progress: Called with 1 after each demonstration (a progress bar's ``update``).
        jobs: Demonstrations lifted at once (:func:`ifrecon.core.batch.map`): worker
            processes, or a local Ray instance's CPUs; 1 (the default) lifts them here, one
            after the other. The dataset is the same for any ``jobs`` and executor.
        executor: ``"processes"`` or ``"ray"`` (:mod:`ifrecon.core.batch`).
        address: A running Ray cluster's address for ``executor="ray"``.
        **params: :class:`~ifrecon.ReconstructionParams` fields.

    Raises:
        BadInput: a demonstration could not be lifted (the first such, by its source).
    """
    if lift not in ("raw", "paper", "kinematic"):
        raise BadParameter("lift", lift, "raw, paper or kinematic")
    if lift == "kinematic" and robot is None:
        raise BadParameter("robot", None, "a robot for lift='kinematic'")
    lookahead(2, horizon)  # validates it before any lifting
    if isinstance(robot, str):  # built once here, and sent once to each worker
        from ifrecon.robot.model import load_robot

        robot = load_robot(robot)
    outcomes = batch_map(_episode, [(d, interface, lift, task, params) for d in demos],
                         shared=(robot, scene), jobs=jobs, executor=executor,
                         address=address, progress=progress)
    episodes = []
    for d, outcome in zip(demos, outcomes, strict=True):
        if not outcome.ok:
            cls = BadInput if outcome.kind == "bad" else IfreconError
            raise cls(outcome.message if d.source is None or outcome.message.startswith(
                d.source) else f"{d.source}: {outcome.message}")
        episodes.append(outcome.value)
    return build(episodes, lift, horizon)


def _episode(shared: tuple[Any, Any], d: Demonstration, interface: str | Interface | None,
             lift: Lift, task: str, params: dict[str, Any]) -> Episode:
    """One demonstration lifted (or not, ``lift="raw"``) and judged on the shared robot."""
    robot, scene = shared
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
    return Episode(out, d.source, feasible, reason, task, _environment(out, robot, _ARMS))


_ARMS: dict[str, Any] = {}
"""The robots simulated demonstrations ran on, loaded once per process."""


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

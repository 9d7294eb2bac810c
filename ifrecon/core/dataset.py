"""Training pairs: the state and action of every sample of a set of (lifted) episodes.

What the exporters write and behaviour cloning learns from; :func:`ifrecon.learn.dataset.
prepare_dataset` lifts demonstrations into one.

State (8 numbers per sample): tool position [m] (3, base frame), tool orientation as the
rotation vector [rad] (3, base frame) of its rotation from the episode's first orientation
(R_k R_0ᵀ; continuous along the episode — free of 2π jumps, past a full turn too — and free
of the ±π ambiguity a pointing-down tool's absolute rotation vector sits on), gripper
command (1, in [0, 1]) and task phase (1: time since the start over the episode's duration,
in [0, 1]).

Action (7 numbers): where the demonstration is ``horizon`` samples later (10 by default,
0.1 s at 100 Hz), from here — position change [m] (3, base frame), rotation change as a
base-frame rotation vector [rad] (3, R_{k+h} R_kᵀ) — and the gripper command there (1, in
[0, 1]). Near the end the look-ahead stops at the last sample, whose action is to stay. A
policy executes an action by moving 1/h of the way per sample and asking again (see
:func:`~ifrecon.learn.bc.step_state`): at steady speed that is exactly the demonstrated
velocity, and it carries feedback toward the demonstrated path. A look-ahead of several
samples rather than one lifts the signal above the per-sample jitter (a 100 Hz step is
under a millimetre) and makes the gripper a command to reach, not a one-sample spike.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from ifrecon.core import quaternion as quat
from ifrecon.core.demonstration import Demonstration
from ifrecon.core.environment_state import EnvironmentState
from ifrecon.exceptions import BadParameter

F64 = NDArray[np.float64]
Lift = Literal["raw", "paper", "kinematic"]
STATE_NAMES = ("x", "y", "z", "rx", "ry", "rz", "gripper", "phase")
ACTION_NAMES = ("dx", "dy", "dz", "drx", "dry", "drz", "gripper")
ROTATION = ("rotation vectors [rad] (axis × angle, base frame): the state's of R_k R_0ᵀ, "
            "continuous along an episode (free of 2π jumps, past a full turn too); the "
            "action's of R_{k+h} R_kᵀ (angle ≤ π); quaternions, where any, (x, y, z, w)")
"""How the states and actions hold rotations: what every export of them says it writes."""
HORIZON = 10  # samples of look-ahead of an action
GRIPPER_HORIZON = 50  # samples of look-ahead of its gripper command


def states_of(demo: Demonstration) -> F64:
    """The state of every sample (N, 8), as the module docstring defines it."""
    rel = quat.multiply(demo.orientation, quat.conjugate(demo.orientation[0])[None, :])
    rv = quat.log_continuous(quat.continuous(rel))
    phase = (demo.time - demo.time[0]) / max(demo.duration, 1e-9)
    return np.column_stack((demo.position, rv, demo.gripper, phase))


def lookahead(n: int, horizon: int) -> NDArray[np.int64]:
    """Index of the sample ``horizon`` ahead of each of ``n`` samples (capped at the last)."""
    if horizon < 1:
        raise BadParameter("horizon", horizon, "at least 1 sample")
    return np.minimum(np.arange(n) + horizon, n - 1)


def actions_toward(position: F64, orientation: F64, target_position: F64,
                   target_orientation: F64, target_gripper: F64) -> F64:
    """Actions (N, 7) from poses (position [m], x,y,z,w quaternions) to target poses."""
    dq = quat.multiply(target_orientation, quat.conjugate(orientation))
    return np.column_stack((target_position - position, quat.log(dq), target_gripper))


def gripper_command(gripper: F64) -> F64:
    """The binary command (0 open, 1 closed) behind a recorded gripper trajectory (N,).

    The interface moves the gripper at a limited rate, so a grasp records as a ramp: the
    command is 1 wherever the gripper rises or rests closed (≥ 0.5), 0 wherever it falls or
    rests open.
    """
    g = np.asarray(gripper, dtype=float)
    step = np.diff(g, append=g[-1:])
    out: F64 = np.where(step > 0, 1.0, np.where(step < 0, 0.0, (g >= 0.5).astype(float)))
    return out


def actions_of(demo: Demonstration, horizon: int = HORIZON,
               gripper_horizon: int = GRIPPER_HORIZON) -> F64:
    """The action at every sample (N, 7), as the module docstring defines it."""
    j = lookahead(len(demo), horizon)
    command = gripper_command(demo.gripper)[lookahead(len(demo), gripper_horizon)]
    return actions_toward(demo.position, demo.orientation, demo.position[j],
                          demo.orientation[j], command)


@dataclass
class Episode:
    """One demonstration in a dataset.

    Attributes:
        demo: The (lifted) demonstration.
        source: Where the raw demonstration came from.
        feasible: Feasibility on the robot (None without a robot).
        reason: Why it is infeasible ("" otherwise).
        task: Task label (free text).
        environment: Where the task's objects are at each sample of ``demo``, for a
            simulated task (:mod:`ifrecon.sim.objects`); else None.
    """

    demo: Demonstration
    source: str | None
    feasible: bool | None
    reason: str = ""
    task: str = ""
    environment: EnvironmentState | None = None


@dataclass
class Dataset:
    """Training pairs of a set of episodes.

    Attributes:
        episodes: The episodes, in order.
        states: (M, 8) states of every training pair.
        actions: (M, 7) actions.
        episode_index: (M,) which episode each pair comes from.
        fps: Nominal sampling rate [Hz] (the median over episodes).
        lift: How the demonstrations were lifted.
        horizon: Look-ahead of the actions [samples].
    """

    episodes: list[Episode]
    states: F64
    actions: F64
    episode_index: NDArray[np.int64]
    fps: float
    lift: str
    horizon: int = HORIZON
    meta: dict[str, Any] = field(default_factory=dict)

    def feasible_only(self) -> Dataset:
        """The dataset restricted to the episodes verdicted feasible."""
        keep = [e for e in self.episodes if e.feasible is not False]
        return build(keep, self.lift, self.horizon)

    def episode(self, k: int) -> tuple[F64, F64]:
        """States and actions of episode ``k``."""
        rows = self.episode_index == k
        return self.states[rows], self.actions[rows]


def build(episodes: list[Episode], lift: str, horizon: int = HORIZON) -> Dataset:
    """Assemble a :class:`Dataset` from episodes (every sample is a training pair)."""
    if not episodes:
        raise BadParameter("demos", [], "at least one demonstration")
    states, actions, index = [], [], []
    rates = []
    for k, e in enumerate(episodes):
        states.append(states_of(e.demo))
        actions.append(actions_of(e.demo, horizon))
        index.append(np.full(len(e.demo), k))
        rates.append(1.0 / float(np.median(np.diff(e.demo.time))))
    return Dataset(episodes, np.concatenate(states), np.concatenate(actions),
                   np.concatenate(index).astype(np.int64), float(np.median(rates)), lift,
                   horizon)

"""Noise-perturbed training pairs: states pushed off the demonstrated path, actions back to it.

A policy cloned from a handful of demonstrations sees only states on their paths; once its own
small errors take it off them, nothing it learned says how to come back, and the errors
compound (the covariate shift of behaviour cloning). Perturbing the states the way DART does
(Laskey et al. 2017) and recomputing each action as the motion from the perturbed pose to the
demonstrated pose ``horizon`` samples ahead teaches exactly that correction. Only the tool
pose is perturbed, and optionally the phase; the gripper stays as recorded.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ifrecon.core import quaternion as quat
from ifrecon.core.dataset import (
    GRIPPER_HORIZON,
    Dataset,
    actions_of,
    actions_toward,
    lookahead,
    states_of,
)
from ifrecon.exceptions import BadParameter

F64 = NDArray[np.float64]


def perturbed_pairs(ds: Dataset, copies: int, position_sigma: float = 0.005,
                    rotation_sigma: float = 0.03, phase_sigma: float = 0.0, seed: int = 0,
                    exclude: int | None = None) -> tuple[F64, F64]:
    """The dataset's pairs plus ``copies`` perturbed copies of every episode but ``exclude``.

    Args:
        ds: The dataset.
        copies: Perturbed copies per sample (0: the clean pairs only).
        position_sigma: Standard deviation [m] of the position noise, per axis.
        rotation_sigma: Standard deviation [rad] of the rotation noise, per axis (a base-frame
            rotation vector applied to the tool's orientation).
        phase_sigma: Standard deviation of the phase noise (fraction of the episode): a
            rollout that runs slower or faster than the demonstrations reaches a pose at
            another phase, and should still do what is done at that pose.
        seed: Seed of the noise.
        exclude: An episode left out (held out for testing).

    Returns:
        States (M, 8) and actions (M, 7), the clean pairs first.
    """
    if copies < 0:
        raise BadParameter("copies", copies, "≥ 0")
    if min(position_sigma, rotation_sigma, phase_sigma) < 0:
        raise BadParameter("noise", (position_sigma, rotation_sigma, phase_sigma),
                           "standard deviations ≥ 0")
    keep = ds.episode_index != exclude if exclude is not None else slice(None)
    states, actions = [ds.states[keep]], [ds.actions[keep]]
    rng = np.random.default_rng(seed)
    for k, e in enumerate(ds.episodes):
        if k == exclude:
            continue
        d = e.demo
        j = lookahead(len(d), ds.horizon)
        clean = states_of(d)
        command = actions_of(d, ds.horizon, GRIPPER_HORIZON)[:, 6]
        start = quat.conjugate(d.orientation[0])[None, :]
        for _ in range(copies):
            p = d.position + rng.normal(scale=position_sigma, size=d.position.shape)
            q = quat.multiply(quat.exp(rng.normal(scale=rotation_sigma, size=(len(d), 3))),
                              d.orientation)
            rel = quat.continuous(quat.multiply(q, start))
            s = clean.copy()
            s[:, :3] = p
            s[:, 3:6] = quat.log_continuous(rel)
            s[:, 7] = np.clip(s[:, 7] + rng.normal(scale=phase_sigma, size=len(d)), 0.0, 1.0)
            states.append(s)
            actions.append(actions_toward(p, q, d.position[j], d.orientation[j], command))
    return np.concatenate(states), np.concatenate(actions)

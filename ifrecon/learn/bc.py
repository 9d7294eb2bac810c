"""Behaviour cloning as the paper's Appendix A.2: an MLP from state to action.

Two hidden layers [128, 64] with ReLU, a linear output, mean-squared-error loss, Adam at
1e-3, batches of 64, 20–100 epochs (50 by default). States and actions are standardised with
the training set's mean and deviation. Training is deterministic under a seed (one thread,
deterministic algorithms). CPU is enough; ``device="cuda"`` uses a GPU when one is there.

Beyond the paper, :func:`train_dataset` adds noise-perturbed copies of the demonstrations
(:mod:`ifrecon.learn.augment`; 4 copies, 5 mm and 0.03 rad by default), so the policy learns
to return to the demonstrated path rather than drift from it. ``augment=0`` trains on the
demonstrations alone, as the paper did.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ifrecon.core import quaternion as quat
from ifrecon.core.dataset import Dataset
from ifrecon.exceptions import BadParameter, MissingDependency

F64 = NDArray[np.float64]


def _torch() -> Any:
    try:
        import torch
    except ImportError as err:
        raise MissingDependency("behaviour cloning", "learn") from err
    return torch


@dataclass
class Policy:
    """A trained state → action MLP with its standardisation.

    Attributes:
        model: The torch module.
        mean_s, std_s: State standardisation (8,).
        mean_a, std_a: Action standardisation (7,).
        losses: Training loss per epoch (standardised units).
        episode_length: Mean training episode length [samples] (the phase clock of rollouts).
        low, high: Per-dimension range of the training actions; predictions are clipped to
            it, so a policy never asks for more than the demonstrations did.
        horizon: Look-ahead of its actions [samples]; an action is executed 1/horizon per
            sample (see :func:`step_state`).
        meta: What it was trained on (lift, robot, task, …), kept when saved.
        inputs: The state columns it reads (None: all); mean_s and std_s are theirs.
    """

    model: Any
    mean_s: F64
    std_s: F64
    mean_a: F64
    std_a: F64
    losses: list[float]
    episode_length: float
    low: F64 | None = None
    high: F64 | None = None
    horizon: int = 1
    meta: dict[str, Any] = field(default_factory=dict)
    inputs: tuple[int, ...] | None = None

    def __call__(self, state: F64) -> F64:
        """Actions (…, 7) for states (…, 8)."""
        torch = _torch()
        if self.inputs is not None:
            state = state[..., list(self.inputs)]
        with torch.no_grad():
            x = torch.as_tensor((state - self.mean_s) / self.std_s, dtype=torch.float32)
            y = self.model(x).numpy().astype(np.float64)
        out: F64 = y * self.std_a + self.mean_a
        if self.low is not None and self.high is not None:
            out = np.clip(out, self.low, self.high)
        return out


def mlp(n_in: int, n_out: int, hidden: tuple[int, ...] = (128, 64)) -> Any:
    """The paper's network: Linear-ReLU layers, then a linear output."""
    torch = _torch()
    layers: list[Any] = []
    width = n_in
    for h in hidden:
        layers += [torch.nn.Linear(width, h), torch.nn.ReLU()]
        width = h
    layers.append(torch.nn.Linear(width, n_out))
    return torch.nn.Sequential(*layers)


def train(states: F64, actions: F64, *, epochs: int = 50, batch_size: int = 64,
          lr: float = 1e-3, seed: int = 0, device: str = "cpu",
          episode_length: float = 0.0, horizon: int = 1,
          inputs: tuple[int, ...] | None = None) -> Policy:
    """Fit the MLP to (state, action) pairs (M, 8) → (M, 7).

    Args:
        states: The training states (M, 8).
        actions: Their actions (M, 7).
        epochs: Passes over the data (the paper: 20–100).
        batch_size: Pairs per gradient step.
        lr: Adam's learning rate.
        seed: Seeds the initial weights and the batch order.
        device: Torch device to train on.
        episode_length: Mean episode length [samples], the rollouts' phase clock.
        horizon: Look-ahead of the actions [samples].
        inputs: State columns the policy reads (None: all of them).
    """
    if not 1 <= epochs <= 10_000:
        raise BadParameter("epochs", epochs, "1 … 10000 (the paper uses 20–100)")
    torch = _torch()
    torch.manual_seed(seed)
    torch.use_deterministic_algorithms(True)
    torch.set_num_threads(1)
    gen = torch.Generator().manual_seed(seed)
    # A state dimension the demonstrations barely vary (no rotation while stirring) must not
    # get a tiny deviation: at rollout, noise in it would read as hundreds of sigmas. Floors:
    # 1 mm, 0.01 rad, 0.01 of the gripper and phase ranges.
    floor_s = np.array([1e-3] * 3 + [1e-2] * 3 + [1e-2, 1e-2])[: states.shape[1]]
    if inputs is not None:
        states, floor_s = states[:, list(inputs)], floor_s[list(inputs)]
    mean_s, std_s = states.mean(0), np.maximum(states.std(0), floor_s)
    mean_a, std_a = actions.mean(0), np.maximum(actions.std(0), 1e-6)
    X = torch.as_tensor((states - mean_s) / std_s, dtype=torch.float32, device=device)
    Y = torch.as_tensor((actions - mean_a) / std_a, dtype=torch.float32, device=device)
    model = mlp(states.shape[1], actions.shape[1]).to(device)
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    loss_fn = torch.nn.MSELoss()
    losses = []
    n = len(X)
    for _ in range(epochs):
        order = torch.randperm(n, generator=gen).to(device)
        total = torch.zeros((), device=device)
        for b in range(0, n, batch_size):
            idx = order[b:b + batch_size]
            opt.zero_grad()
            loss = loss_fn(model(X[idx]), Y[idx])
            loss.backward()
            opt.step()
            total += loss.detach() * len(idx)
        losses.append(float(total) / n)
    model = model.to("cpu").eval()
    return Policy(model, mean_s, std_s, mean_a, std_a, losses, episode_length,
                  actions.min(0), actions.max(0), horizon, {}, inputs)


# What a policy reads: the tool pose and the phase. The gripper command is an output only: read
# back as an input (measured with the recorded gripper as the target), an open gripper at the
# grasp pose said "stay open" far more often than the few samples before the grasp said
# "close", and the learned gripper never closed.
POLICY_INPUTS = (0, 1, 2, 3, 4, 5, 7)


def train_dataset(ds: Dataset, exclude: int | None = None, *, augment: int = 4,
                  position_noise: float = 0.005, rotation_noise: float = 0.03,
                  phase_noise: float = 0.0, **kwargs: Any) -> Policy:
    """Train on every episode of ``ds`` but ``exclude``, with perturbed copies.

    Args:
        ds: The dataset.
        exclude: An episode to hold out.
        augment: Noise-perturbed copies of each sample (0: the paper's plain cloning).
        position_noise: Their position noise [m] (standard deviation per axis).
        rotation_noise: Their rotation noise [rad] (standard deviation per axis).
        phase_noise: Their phase noise (standard deviation, fraction of the episode).
        **kwargs: :func:`train`'s options (epochs, seed, …).
    """
    from ifrecon.learn.augment import perturbed_pairs

    states, actions = perturbed_pairs(ds, augment, position_noise, rotation_noise, phase_noise,
                                      seed=kwargs.get("seed", 0), exclude=exclude)
    lengths = [len(e.demo) for k, e in enumerate(ds.episodes) if k != exclude]
    kwargs.setdefault("inputs", POLICY_INPUTS)
    policy = train(states, actions, episode_length=float(np.mean(lengths)),
                   horizon=ds.horizon, **kwargs)
    policy.meta.update(lift=ds.lift, augment=augment, position_noise=position_noise,
                       rotation_noise=rotation_noise, phase_noise=phase_noise,
                       episodes=len(lengths))
    return policy


def step_state(state: F64, action: F64, phase_step: float, horizon: int = 1,
               gripper_step: float = 0.01) -> F64:
    """The state after executing one sample of an action.

    The tool moves 1/horizon of the action's pose change; the gripper moves by at most
    ``gripper_step`` toward the action's command (closed at ≥ 0.5), as the interface moves
    it; the phase advances by ``phase_step``.
    """
    out = state.copy()
    out[:3] += action[:3] / horizon
    # the rotation from the start composes with the base-frame step: exp(a/h) ⊗ q_rel
    # (the equivalent nearest the state's own, as along a training episode: no 2π jump)
    out[3:6] = quat.log_near(quat.multiply(quat.exp(action[3:6] / horizon),
                                           quat.exp(state[3:6]))[None], state[None, 3:6])[0]
    command = 1.0 if action[6] >= 0.5 else 0.0
    out[6] = state[6] + float(np.clip(command - state[6], -gripper_step, gripper_step))
    out[7] = min(1.0, state[7] + phase_step)
    return out


def predicted_trajectory(policy: Policy, start: F64, n: int) -> F64:
    """Open-loop rollout of ``n`` states from ``start`` in state space."""
    out = np.empty((n, len(start)))
    out[0] = start
    for k in range(1, n):
        out[k] = step_state(out[k - 1], policy(out[k - 1]), 1.0 / max(n - 1, 1),
                            policy.horizon)
    return out


def heldout_mse(policy: Policy, states: F64) -> float:
    """The paper's Table 4 measure: MSE between a held-out demo and the predicted trajectory.

    Positions in mm and rotations in rad, each dimension scaled to [0, 1] by the held-out
    trajectory's range (the paper's "unit-scaled from 0 to 1"), with floors of 10 mm and
    0.1 rad so that a dimension the demo barely moves does not magnify noise; the policy
    predicts open loop from the held-out start for as many samples as the demo has.
    """
    pred = predicted_trajectory(policy, states[0], len(states))
    truth = np.column_stack((states[:, :3] * 1e3, states[:, 3:6]))
    guess = np.column_stack((pred[:, :3] * 1e3, pred[:, 3:6]))
    span = np.maximum(truth.max(0) - truth.min(0), [10.0] * 3 + [0.1] * 3)
    lo = truth.min(0)
    return float(np.mean(((guess - lo) / span - (truth - lo) / span) ** 2))


def leave_one_out(ds: Dataset, **kwargs: Any) -> list[float]:
    """Train on all episodes but one, score on the one left out, for every episode.

    ``kwargs`` go to :func:`train_dataset`.
    """
    if len(ds.episodes) < 2:
        raise BadParameter("dataset", len(ds.episodes), "at least 2 episodes to hold one out")
    out = []
    for k in range(len(ds.episodes)):
        policy = train_dataset(ds, exclude=k, **kwargs)
        states, _ = ds.episode(k)
        out.append(heldout_mse(policy, states))
    return out

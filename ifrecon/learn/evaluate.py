"""The paper's learning evaluation (Section 4.2, Table 4 and the Appendix sub-goal tables).

For each task, interface and lift (raw, the paper's, kinematics-aware) on one arm: simulate the
protocol's demonstrations, build the dataset, and leave each demonstration out in turn: train
on the others, score the held-out one (Table 4's MSE) and roll the policy out on the simulated
arm with the sub-goal checks, so that no policy is rolled out on the task it learned the very
demonstration of (every simulated demonstration starts at the robot's home pose, as the
rollout does). A pair with a single demonstration trains on it and says so (``held_out``).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ifrecon.core.parallel import run_jobs
from ifrecon.core.table import format_table
from ifrecon.learn.bc import heldout_mse, train_dataset
from ifrecon.learn.dataset import prepare_dataset
from ifrecon.learn.rollout import rollout
from ifrecon.sim.simulate import run_protocol

LIFTS = ("raw", "paper", "kinematic")
INTERFACES = ("joystick", "sip-puff")

# The paper's Table 4 (xArm7): MSE raw joystick, raw sip/puff, reconstructed joystick, sip/puff
PAPER_MSE: dict[str, tuple[float | None, ...]] = {
    "pick-and-place": (0.002, 0.001, 0.007, 0.004), "pour": (0.002, None, 0.026, None),
    "peg-in-hole": (0.052, 3.776, 0.043, 0.661), "stir": (0.004, 9e-5, 0.002, 2e-4),
    "brush-hair": (0.006, 0.002, 0.002, 0.010), "cut-food": (0.001, 0.038, 0.005, 0.069),
}
# The paper's overall rollout success (xArm7): raw joystick, raw sip/puff, recon. joy, sip/puff
PAPER_SUCCESS: dict[str, tuple[bool, ...]] = {
    "pick-and-place": (True, True, False, False), "pour": (True, True, False, False),
    "peg-in-hole": (True, True, False, False), "stir": (True, True, True, True),
    "brush-hair": (True, True, True, True), "cut-food": (True, True, True, True),
}


@dataclass
class LearnResult:
    """One task, interface and lift."""

    task: str
    interface: str
    lift: str
    demos: int
    mse: list[float] = field(default_factory=list)
    checks: dict[str, bool] = field(default_factory=dict)
    limit_row: int | None = None
    feasible: int = 0
    rollouts: list[dict[str, bool]] = field(default_factory=list)
    held_out: bool = True

    def passed(self, question: str) -> str:
        """``"k/n"``: the held-out rollouts that passed ``question``."""
        if not self.rollouts:
            return "yes" if self.checks.get(question) else "no"
        k = sum(1 for r in self.rollouts if r.get(question))
        return f"{k}/{len(self.rollouts)}"


def _summary(rollouts: list[dict[str, bool]]) -> dict[str, bool]:
    """Each question passed by at least half of the rollouts."""
    questions = list(dict.fromkeys(q for r in rollouts for q in r))
    return {q: 2 * sum(1 for r in rollouts if r.get(q)) >= len(rollouts) for q in questions}


def evaluate_pair(task: str, interface: str, robot: str, seed: int, epochs: int
                  ) -> list[LearnResult]:
    """All three lifts of one task and interface."""
    demos = [a.demo for a in run_protocol(task, interface, robot, seed).successes]
    deepest = [float(np.min(d.clearance)) if d.clearance is not None else np.inf
               for d in demos]
    out = []
    for lift in LIFTS:
        ds = prepare_dataset(demos, robot=robot, lift=lift, task=task)  # type: ignore[arg-type]
        res = LearnResult(task, interface, lift, len(demos),
                          feasible=sum(1 for e in ds.episodes if e.feasible),
                          held_out=len(ds.episodes) >= 2)
        held = range(len(ds.episodes)) if res.held_out else [None]
        for k in held:
            policy = train_dataset(ds, exclude=k, epochs=epochs, seed=seed)
            if k is not None:
                res.mse.append(heldout_mse(policy, ds.episode(k)[0]))
            # the training demos' own deepest penetration: those the policy learned from
            seen = [c for j, c in enumerate(deepest) if j != k] or deepest
            r = rollout(policy, task, robot, min_clearance=min(seen))
            res.rollouts.append(r.checks)
            if res.limit_row is None:
                res.limit_row = r.limit_row
        res.checks = _summary(res.rollouts)
        out.append(res)
    return out


def run_all(robot: str, tasks: list[str], seed: int = 0, epochs: int = 20,
            workers: int | None = None, progress: Any = None) -> list[LearnResult]:
    """Evaluate every (task, interface) pair in ``workers`` processes."""
    jobs = [(t, i) for t in tasks for i in INTERFACES]
    workers = workers or min(len(jobs), os.cpu_count() or 1)
    results = [r for rs in run_jobs(evaluate_pair, [(t, i, robot, seed, epochs)
                                                    for t, i in jobs], workers, progress)
               for r in rs]
    order = {(t, i, lift): k for k, (t, i, lift) in enumerate(
        (t, i, lift) for t in tasks for i in INTERFACES for lift in LIFTS)}
    return sorted(results, key=lambda r: order[(r.task, r.interface, r.lift)])


def _fmt(v: float | None) -> str:
    if v is None:
        return "x"
    return f"{v:.3g}"


def report(results: list[LearnResult], robot: str) -> str:
    """Table 4 and the sub-goal tables, ours beside the paper's.

    Columns are the lifts × the interfaces present in ``results``; a rollout's sub-goal
    table appears where the results carry rollout checks.
    """
    by = {(r.task, r.interface, r.lift): r for r in results}
    tasks = list(dict.fromkeys(r.task for r in results))
    lifts = [lift for lift in LIFTS if any(r.lift == lift for r in results)]
    interfaces = list(dict.fromkeys(r.interface for r in results))
    columns = [(lift, i) for lift in lifts for i in interfaces]
    names = [f"{lift} {i[:3]}" for lift, i in columns]
    rows = []
    for t in tasks:
        cells = [t]
        for lift, i in columns:
            r = by.get((t, i, lift))
            if r is None:
                cells.append("")
                continue
            mark = "*" if r.checks.get("Overall success?") else ""
            cells.append((_fmt(float(np.mean(r.mse))) if r.mse else "x") + mark)
        p = PAPER_MSE.get(t, (None,) * 4)
        cells.append(" / ".join(_fmt(v) for v in p))
        rows.append(cells)
    head = ["task", *names, "paper raw joy/sip, recon. joy/sip"]
    text = [format_table(head, rows, title=f"Table 4 on {robot} - held-out MSE (unit-scaled; "
                                           "* = at least half of the held-out policies' "
                                           "rollouts succeeded)")]
    for t in tasks:
        questions = list(dict.fromkeys(q for r in results if r.task == t for q in r.checks))
        if not questions:
            continue
        rows = []
        for q in questions:
            cells = [q]
            for lift, i in columns:
                r = by.get((t, i, lift))
                cells.append("" if r is None else r.passed(q))
            rows.append(cells)
        ps = PAPER_SUCCESS.get(t)
        if ps:
            rows.append(["paper overall (raw joy/sip, recon joy/sip)",
                         *["yes" if v else "no" for v in ps]])
        text.append(format_table(["sub-goal", *names], rows,
                                 title=f"{t} on {robot} - policy rollouts (held-out policies "
                                       "that passed / rolled out)"))
    return "\n".join(text)

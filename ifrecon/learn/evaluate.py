"""The paper's learning evaluation (Section 4.2, Table 4 and the Appendix sub-goal tables).

For each task, interface and lift (raw, the paper's, kinematics-aware) on one arm: simulate the
protocol's demonstrations, build the dataset, and leave each demonstration out in turn: train
on the others, score the held-out one (Table 4's MSE) and roll the policy out on the simulated
arm with the sub-goal checks, so that no policy is rolled out on the task it learned the very
demonstration of (every simulated demonstration starts at the robot's home pose, as the
rollout does). A pair with a single demonstration trains on it and says so (``held_out``).

The data a policy learns from are judged by the rollout's own checks
(:func:`~ifrecon.learn.rollout.outcome`: the same sub-goals, the scene's collisions with coal,
the joint limits), so that a policy's failure can be told from its data's. The
kinematics-aware lift is given the task's scene (:func:`~ifrecon.sim.simulate.scene_of`).
"""

from __future__ import annotations

import os
import re
from collections import Counter
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from ifrecon.core.demonstration import Demonstration
from ifrecon.core.parallel import run_jobs
from ifrecon.core.table import format_table
from ifrecon.learn.bc import heldout_mse, train_dataset
from ifrecon.learn.dataset import prepare_dataset
from ifrecon.learn.rollout import outcome, rollout
from ifrecon.sim.simulate import run_protocol, scene_of
from ifrecon.sim.tasks import task as task_of

LIFTS = ("raw", "paper", "kinematic")
INTERFACES = ("joystick", "sip-puff")

# The paper's Table 4 (xArm7): MSE raw joystick, raw sip/puff, reconstructed joystick, sip/puff
PAPER_MSE: dict[str, tuple[float | None, ...]] = {
    "pick-and-place": (0.002, 0.001, 0.007, 0.004), "pour": (0.002, None, 0.026, None),
    "peg-in-hole": (0.052, 3.776, 0.043, 0.661), "stir": (0.004, 9e-5, 0.002, 2e-4),
    "brush-hair": (0.006, 0.002, 0.002, 0.010), "cut-food": (0.001, 0.038, 0.005, 0.069),
}
_Y, _N, _L = True, False, None
PAPER_APPENDIX: dict[str, dict[str, tuple[bool | None, ...]]] = {
    "pick-and-place": {"Overall success?": (_Y, _Y, _N, _N), "Collision free?": (_Y,) * 4,
                       "Within joint limits?": (_Y, _Y, _N, _N), "Cup picked up?": (_Y,) * 4,
                       "Cup flipped?": (_Y,) * 4, "Cup placed down?": (_Y, _Y, _L, _L)},
    "pour": {"Overall success?": (_Y, _Y, _N, _N), "Collision free?": (_Y,) * 4,
             "Within joint limits?": (_Y, _Y, _N, _N), "Cereal picked up?": (_Y,) * 4,
             "Cereal in bowl?": (_Y, _Y, _L, _L)},
    "peg-in-hole": {"Overall success?": (_Y, _Y, _N, _N), "Collision free?": (_Y, _Y, _N, _Y),
                    "Within joint limits?": (_Y,) * 4, "Peg inserted in hole?": (_Y, _Y, _N, _N)},
    "stir": {"Overall success?": (_Y,) * 4, "Collision free?": (_Y,) * 4,
             "Within joint limits?": (_Y,) * 4, "Robot whisked?": (_Y,) * 4},
    "brush-hair": {"Overall success?": (_Y,) * 4, "Collision free?": (_Y,) * 4,
                   "Within joint limits?": (_Y,) * 4, "Brush contacted head?": (_Y,) * 4,
                   "Hair brushed?": (_Y,) * 4},
    "cut-food": {"Overall success?": (_Y,) * 4, "Collision free?": (_Y,) * 4,
                 "Within joint limits?": (_Y,) * 4, "Food cut?": (_Y,) * 4},
}
"""The paper's Appendix tables (xArm7): per task and sub-goal, the rollout of the policy of
raw joystick, raw sip/puff, reconstructed joystick, reconstructed sip/puff data passed it
(True), failed it (False) or did not get to it because the arm exceeded a joint limit
(None, the paper's "---")."""
# The paper's overall rollout success (xArm7): raw joystick, raw sip/puff, recon. joy, sip/puff
PAPER_SUCCESS: dict[str, tuple[bool, ...]] = {
    t: tuple(bool(v) for v in qs["Overall success?"]) for t, qs in PAPER_APPENDIX.items()}
APPENDIX_MARGIN = 0.25
"""How far [share of the rollouts] our pass rate of a sub-goal may lie from the paper's (1 for
a check mark, 0 for a cross or "---") before the comparison flags it."""


@dataclass
class LearnResult:
    """One task, interface and lift.

    Attributes:
        task: Task name.
        interface: Interface name.
        lift: ``raw``, ``paper`` or ``kinematic``.
        demos: Demonstrations.
        mse: Held-out MSE of each left-out demonstration's policy.
        checks: Each question passed by at least half of the rollouts.
        limit_row: The first rollout's step whose command needed a joint beyond its limit.
        feasible: Demonstrations (as lifted) feasible on the arm.
        rollouts: Each held-out policy's rollout checks.
        held_out: Every policy was rolled out without its demonstration.
        failures: Per rollout, why each failed check failed (question → reason).
        data: Per demonstration (as lifted), the same checks as the rollouts'.
        data_failures: Per demonstration, why each failed check failed.
    """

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
    failures: list[dict[str, str]] = field(default_factory=list)
    data: list[dict[str, bool]] = field(default_factory=list)
    data_failures: list[dict[str, str]] = field(default_factory=list)

    def passed(self, question: str) -> str:
        """``"k/n"``: the held-out rollouts that passed ``question``.

        ``"k/n (not held out)"`` where the pair had a single demonstration, which its one
        policy was trained on.
        """
        if not self.rollouts:
            return "yes" if self.checks.get(question) else "no"
        k = sum(1 for r in self.rollouts if r.get(question))
        return f"{k}/{len(self.rollouts)}" + ("" if self.held_out else " (not held out)")

    def why_failed(self) -> Counter[str]:
        """Each failed rollout's first failed check and why, counted (:func:`first_failure`)."""
        return Counter(first_failure(c, w) for c, w in zip(self.rollouts, self.failures)
                       if not c.get("Overall success?"))


FIRST = ("Within joint limits?", "Collision free?")
"""The checks a failure is told by first: a stopped arm or a collision ends what follows."""


def first_failure(checks: dict[str, bool], why: dict[str, str]) -> str:
    """A failed trajectory's first failed check and its reason, without rows and depths.

    ``"Within joint limits?: needs joint2 beyond its limit"``, ``"Collision free?: link5
    inside 'table'"``, ``"Food cut?: not met"``: the limits first, then the collision, then
    the first sub-goal not met, so that failures of one cause count together.
    """
    failed = [q for q in (*FIRST, *checks) if q != "Overall success?" and not checks.get(q, True)]
    if not failed:
        return "Overall success?: not met"
    q = failed[0]
    text = why.get(q, "not met")
    text = re.sub(r"^the command at step \d+ ", "", text)
    text = re.sub(r"^collision: | at row \d+| \(-?[\d.]+ mm\)|: the controller stopped the arm"
                  r"| \(or an earlier sub-goal not\)", "", text)
    return f"{q}: {text}"


def _summary(rollouts: list[dict[str, bool]]) -> dict[str, bool]:
    """Each question passed by at least half of the rollouts."""
    questions = list(dict.fromkeys(q for r in rollouts for q in r))
    return {q: 2 * sum(1 for r in rollouts if r.get(q)) >= len(rollouts) for q in questions}


def evaluate_pair(task: str, interface: str, robot: str, seed: int, epochs: int
                  ) -> list[LearnResult]:
    """All three lifts of one task and interface."""
    from ifrecon.robot.model import load_robot

    arm = load_robot(robot)
    t = task_of(task, interface)
    demos = [a.demo for a in run_protocol(t, interface, arm, seed).successes]
    out = []
    for lift in LIFTS:
        ds = prepare_dataset(demos, robot=arm, lift=lift, task=task,  # type: ignore[arg-type]
                             scene=scene_of(t, arm))
        res = LearnResult(task, interface, lift, len(demos),
                          feasible=sum(1 for e in ds.episodes if e.feasible),
                          held_out=len(ds.episodes) >= 2)
        for e in ds.episodes:
            checks, why = _data_checks(t, arm, e.demo)
            res.data.append(checks)
            res.data_failures.append(why)
        held = range(len(ds.episodes)) if res.held_out else [None]
        for k in held:
            policy = train_dataset(ds, exclude=k, epochs=epochs, seed=seed)
            if k is not None:
                res.mse.append(heldout_mse(policy, ds.episode(k)[0]))
            r = rollout(policy, t, arm)
            res.rollouts.append(r.checks)
            res.failures.append(r.why)
            if res.limit_row is None:
                res.limit_row = r.limit_row
        res.checks = _summary(res.rollouts)
        out.append(res)
    return out


def _data_checks(t: Any, robot: Any, demo: Any) -> tuple[dict[str, bool], dict[str, str]]:
    """A demonstration's (raw or lifted) checks, as a rollout's, on the joints that execute it.

    Its own joints where it records them, else those the feasibility check tracks; a pose the
    arm cannot execute within its limits fails "Within joint limits?" with the check's reason.
    """
    from ifrecon.feasibility.check import check_feasibility

    report = check_feasibility(demo, robot)
    stopped = "" if report.feasible or report.failure is None or \
        report.failure.kind not in ("limit", "outside", "unreachable") else report.reason
    n = len(report.joints)
    tracked = demo
    if n < len(demo):  # tracked up to its failure: judged on what the arm executes
        tracked = Demonstration(
            time=demo.time[:n], position=demo.position[:n], orientation=demo.orientation[:n],
            gripper=demo.gripper[:n], mode=demo.mode[:n], interface=demo.interface,
            robot=demo.robot, source=demo.source, task=demo.task)
    return outcome(t, robot, tracked.with_(joints=report.joints), stopped)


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
    comparison = appendix_comparison(results)
    if comparison:
        text.append(format_table(
            ["task", "interface", "lift", "overall ours", "paper", "sub-goals off the paper's "
             f"by > {100 * APPENDIX_MARGIN:.0f} % (ours / paper)"], comparison,
            title=f"Against the paper's Appendix ({robot}; the paper's reconstructed column "
                  "beside both lifts; --- = not reached, a joint limit exceeded)"))
    rows = []
    for r in results:
        why = r.why_failed()
        if not why:
            continue
        data = sum(1 for c in r.data if c.get("Overall success?"))
        rows.append([r.task, r.interface, r.lift, f"{sum(why.values())}/{len(r.rollouts)}",
                     f"{data}/{len(r.data)}" if r.data else "",
                     "; ".join(f"{n}x {reason}" for reason, n in why.most_common())])
    if rows:
        text.append(format_table(
            ["task", "interface", "lift", "failed", "data passed", "why (first failed check)"],
            rows, title=f"Why policies fail on {robot} - per failed rollout, its first failed "
                        "check (the data it learned from, judged by the same checks)"))
    return "\n".join(text)


def _paper_mark(v: bool | None) -> str:
    return "yes" if v else "---" if v is None else "no"


def appendix_comparison(results: list[LearnResult]) -> list[list[str]]:
    """Per task, interface and lift with rollouts, ours beside the paper's Appendix.

    Rows of: task, interface, lift, our overall pass rate (``"k/n"``), the paper's overall
    mark, and the sub-goals whose pass rate lies more than :data:`APPENDIX_MARGIN` from the
    paper's (a mark counts 1, a cross or "---" 0): ``"Cup placed down? 1/5 / yes"``, or
    ``"-"`` where none does. The paper's reconstructed column is compared with both lifts.
    Tasks the paper has no table of are left out.
    """
    rows = []
    for r in results:
        paper = PAPER_APPENDIX.get(r.task)
        if paper is None or not r.rollouts or r.interface not in INTERFACES:
            continue
        col = INTERFACES.index(r.interface) + (0 if r.lift == "raw" else 2)
        off = []
        for q, marks in paper.items():
            if q == "Overall success?":
                continue
            share = sum(1 for c in r.rollouts if c.get(q)) / len(r.rollouts)
            if abs(share - (1.0 if marks[col] else 0.0)) > APPENDIX_MARGIN:
                off.append(f"{q} {r.passed(q)} / {_paper_mark(marks[col])}")
        rows.append([r.task, r.interface, r.lift, r.passed("Overall success?"),
                     _paper_mark(paper["Overall success?"][col]), "; ".join(off) or "-"])
    return rows


def results_from_json(data: Any, where: str) -> list[LearnResult]:
    """The results of a file ``ifrecon evaluate -o`` wrote (its ``results`` list).

    Raises:
        BadInput: ``data`` is not such a file's content (``where`` names the file).
    """
    from ifrecon.exceptions import BadInput

    names = {f.name for f in fields(LearnResult)}
    items = data.get("results") if isinstance(data, dict) else None
    if not isinstance(items, list):
        raise BadInput(f"{where}: found no 'results' list; expected a file "
                       "'ifrecon evaluate -o' wrote")
    out = []
    for k, item in enumerate(items):
        if not isinstance(item, dict) or not {"task", "interface", "lift", "demos"} <= set(item):
            raise BadInput(f"{where}: results[{k}]: found {type(item).__name__} without task, "
                           "interface, lift and demos; expected one result of "
                           "'ifrecon evaluate'")
        out.append(LearnResult(**{key: v for key, v in item.items() if key in names}))
    return out

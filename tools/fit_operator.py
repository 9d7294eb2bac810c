"""Fit the simulated operators to the paper's raw demonstrations (issue 20, point 1).

For each interface, a few of :class:`~ifrecon.sim.operator.OperatorModel`'s parameters are
fitted so that the simulated raw demonstrations of the six tasks on the xArm7 match the raw
rows of the paper's Tables 2 (joystick) and 3 (sip/puff): the objective is the sum over tasks
of (log T/T_paper)² + (log D/D_paper)², T the mean duration [s] and D the mean path length
[m] of the successful attempts among ``--attempts`` seeded attempts of each task (the same
seeds for every candidate, so the objective is deterministic). The search is a coordinate
descent in log space: each parameter in turn is multiplied and divided by a step (×1.15 at
first), a change kept when it lowers the objective, and the step halved (in log) when no
parameter moves. Only the raw demonstrations are fitted; the lifted gains are outputs.

The task geometry (:mod:`ifrecon.sim.tasks`) is laid out by hand at the paper's scale and is
not fitted here. Prints each improvement and the fitted parameters, to be copied into
:data:`ifrecon.sim.operator.OPERATORS`.

Run: ``python tools/fit_operator.py [--interface sip-puff|joystick] [--attempts 3]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time

import numpy as np

from ifrecon.core.batch import map as batch_map
from ifrecon.sim.operator import OPERATORS, OperatorModel
from ifrecon.sim.paper import RAW_DIST, RAW_TIME, TASK_ORDER

FITTED = {
    "sip-puff": ("linear_speed", "angular_speed", "pause", "slip"),
    "joystick": ("linear_speed", "angular_speed", "aim", "joystick_gain"),
}
"""The parameters fitted per interface (the rest keep their defaults)."""


def _attempt(_shared: None, model: OperatorModel, task: str, interface: str, seed: int
             ) -> tuple[float, float, bool]:
    from ifrecon.robot.model import load_robot
    from ifrecon.sim.simulate import check_success, simulate
    from ifrecon.sim.tasks import task as task_of

    robot = load_robot("xarm7")
    demo, _, _ = simulate(task, interface, robot, np.random.default_rng(seed), model=model)
    ok, _ = check_success(task_of(task, interface), robot, demo)
    path = float(np.linalg.norm(np.diff(demo.position, axis=0), axis=1).sum())
    return demo.duration, path, ok


def measure(model: OperatorModel, interface: str, attempts: int, jobs: int
            ) -> dict[str, tuple[float, float, int]]:
    """Mean duration [s], mean path [m] and successes of each task's seeded attempts."""
    tasks = [(model, t, interface, 1000 + k) for t in TASK_ORDER for k in range(attempts)]
    out = batch_map(_attempt, tasks, jobs=jobs)
    by_task: dict[str, list[tuple[float, float, bool]]] = {}
    for (_, t, _, _), o in zip(tasks, out, strict=True):
        if not o.ok:
            raise SystemExit(f"{t}: {o.message}")
        by_task.setdefault(t, []).append(o.value)
    result = {}
    for t, runs in by_task.items():
        good = [r for r in runs if r[2]] or runs
        result[t] = (float(np.mean([r[0] for r in good])), float(np.mean([r[1] for r in good])),
                     sum(r[2] for r in runs))
    return result


def objective(m: dict[str, tuple[float, float, int]], interface: str) -> float:
    """Σ (log T/T_paper)² + (log D/D_paper)² over the tasks."""
    total = 0.0
    for t, (T, D, _) in m.items():
        total += math.log(T / RAW_TIME[interface][t][0]) ** 2
        total += math.log(D / RAW_DIST[interface][t][0]) ** 2
    return total


def scaled(model: OperatorModel, name: str, factor: float) -> OperatorModel:
    """``model`` with parameter ``name`` multiplied by ``factor`` (a range: both ends)."""
    value = getattr(model, name)
    if isinstance(value, tuple):
        return dataclasses.replace(model, **{name: tuple(v * factor for v in value)})
    return dataclasses.replace(model, **{name: value * factor})


def report(m: dict[str, tuple[float, float, int]], interface: str) -> str:
    """One line a task: simulated against the paper's raw mean, as ratios."""
    rows = []
    for t, (T, D, ok) in m.items():
        rows.append(f"  {t:15s} time {T:5.1f} / {RAW_TIME[interface][t][0]:5.1f} = "
                    f"{T / RAW_TIME[interface][t][0]:4.2f}   path {D:4.2f} / "
                    f"{RAW_DIST[interface][t][0]:4.2f} = {D / RAW_DIST[interface][t][0]:4.2f}"
                    f"   successes {ok}")
    return "\n".join(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--interface", choices=tuple(FITTED), default=None,
                        help="default: both")
    parser.add_argument("--attempts", type=int, default=3)
    parser.add_argument("--rounds", type=int, default=3, help="step halvings")
    parser.add_argument("--jobs", type=int, default=None)
    args = parser.parse_args()
    for interface in [args.interface] if args.interface else list(FITTED):
        t0 = time.perf_counter()
        model = OPERATORS[interface]
        m = measure(model, interface, args.attempts, args.jobs or 2)
        best = objective(m, interface)
        print(f"{interface}: start {best:.4f}\n{report(m, interface)}", flush=True)
        step = math.log(1.15)
        for _ in range(args.rounds):
            moved = True
            while moved:
                moved = False
                for name in FITTED[interface]:
                    for sign in (1, -1):
                        candidate = scaled(model, name, math.exp(sign * step))
                        cm = measure(candidate, interface, args.attempts, args.jobs or 2)
                        score = objective(cm, interface)
                        if score < best - 1e-9:
                            model, m, best, moved = candidate, cm, score, True
                            print(f"  {name} ×{math.exp(sign * step):.3f}: {best:.4f}",
                                  flush=True)
                            break
            step /= 2
        fitted = {n: getattr(model, n) for n in FITTED[interface]}
        print(f"{interface}: fitted {best:.4f} in {time.perf_counter() - t0:.0f} s: {fitted}\n"
              f"{report(m, interface)}", flush=True)


if __name__ == "__main__":
    main()

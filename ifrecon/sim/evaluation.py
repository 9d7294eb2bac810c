"""The paper's evaluation end to end on simulated data (``ifrecon demo``).

For each task and interface: the protocol's attempts (:func:`run_protocol`), then for every
successful demonstration the Butterworth-smoothed baseline, the paper-faithful reconstruction
and the kinematics-aware one, their metrics, and the feasibility of raw, paper-lifted and
kinematics-aware-lifted demonstrations on the arm. Work is spread over processes, one
(task, interface) pair at a time.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ifrecon.compare.baselines import butterworth
from ifrecon.compare.metrics import active_dimensions, block_dimensions, demo_metrics
from ifrecon.core.parallel import run_jobs
from ifrecon.core.params import ReconstructionParams
from ifrecon.core.table import format_table
from ifrecon.io import save
from ifrecon.lift.reconstruction import reconstruct
from ifrecon.robot.model import Robot, load_robot
from ifrecon.sim import paper
from ifrecon.sim.simulate import run_protocol

INTERFACES = ("joystick", "sip-puff")
DATASETS = ("raw", "smoothed", "reconstructed", "kinematic")


@dataclass
class PairResult:
    """Everything measured for one task and interface (JSON-ready fields only).

    Attributes:
        task: Task name.
        interface: Interface name.
        attempts: Attempts made.
        successes: Successful attempts.
        fumbles: Injected mistakes, per failed attempt.
        metrics: Per dataset, one metrics dict per successful demonstration.
        table1: Table 1's value per successful demonstration.
        feasible: Per dataset (raw, reconstructed, kinematic), feasibility per demonstration.
        reasons: First failure reasons of infeasible demonstrations, per dataset.
        verdicts: The verdict class of every demonstration, per dataset (``feasible``,
            ``too fast``, ``collision``…; :attr:`FeasibilityReport.verdict`).
        decisions: Accepted / split / rejected merge counts of the kinematic reconstructions.
        figure: Arrays for the figures of the demonstration whose path lifting changed most
            (``demo``: its index among the successes; ``path_change``: |Δ path| / raw path).
    """

    task: str
    interface: str
    attempts: int
    successes: int
    fumbles: list[str]
    metrics: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    table1: list[int] = field(default_factory=list)
    feasible: dict[str, list[bool]] = field(default_factory=dict)
    reasons: dict[str, list[str]] = field(default_factory=dict)
    verdicts: dict[str, list[str]] = field(default_factory=dict)
    decisions: dict[str, int] = field(default_factory=dict)
    figure: dict[str, Any] = field(default_factory=dict)


_ROBOT: Robot | None = None


def _robot(name: str) -> Robot:
    global _ROBOT
    if _ROBOT is None or _ROBOT.name != name:
        _ROBOT = load_robot(name)
    return _ROBOT


def evaluate_pair(task: str, interface: str, robot_name: str, seed: int,
                  out: str | None = None, successes: int = 5) -> PairResult:
    """Simulate, reconstruct and check one task under one interface."""
    robot = _robot(robot_name)
    params = ReconstructionParams()
    proto = run_protocol(task, interface, robot, seed, successes=successes)
    res = PairResult(task, interface, len(proto.attempts), len(proto.successes),
                     [a.fumble or ("timed out" if a.timed_out else "missed a sub-goal")
                      for a in proto.attempts if not a.success])
    res.metrics = {d: [] for d in DATASETS}
    res.feasible = {d: [] for d in ("raw", "reconstructed", "kinematic")}
    res.reasons = {d: [] for d in res.feasible}
    res.verdicts = {d: [] for d in res.feasible}
    res.decisions = {"accepted": 0, "split": 0, "rejected": 0}
    for k, attempt in enumerate(proto.successes):
        raw = attempt.demo
        rec = reconstruct(raw, params=params)
        kin = reconstruct(raw, params=params, robot=robot)
        smooth = butterworth(raw)
        res.metrics["raw"].append(demo_metrics(raw, params, rec).to_dict())
        res.metrics["smoothed"].append(demo_metrics(smooth, params).to_dict())
        res.metrics["reconstructed"].append(demo_metrics(rec.demo, params).to_dict())
        res.metrics["kinematic"].append(demo_metrics(kin.demo, params).to_dict())
        res.table1.append(max(block_dimensions(rec, params)))
        paper_check = reconstruct(raw, robot=robot, repair=False).feasibility
        for name, rep in (("raw", kin.raw_feasibility), ("reconstructed", paper_check),
                          ("kinematic", kin.feasibility)):
            res.feasible[name].append(bool(rep.feasible))
            res.verdicts[name].append(rep.verdict)
            if not rep.feasible:
                res.reasons[name].append(f"row {rep.first_failure}: {rep.reason}")
        for d in res.decisions:
            res.decisions[d] += kin.count(d)
        if out is not None:
            folder = Path(out) / "demos" / robot.name / interface / task
            save(raw, folder / f"raw_{k}.csv")
            save(rec.demo, folder / f"reconstructed_{k}.csv")
            save(kin.demo, folder / f"kinematic_{k}.csv")
        change = abs(res.metrics["reconstructed"][-1]["path_length_m"]
                     / res.metrics["raw"][-1]["path_length_m"] - 1.0)
        if k == 0 or change > res.figure["path_change"]:  # the demo lifting changed most
            res.figure = {
                "demo": k, "path_change": change,
                "raw_active": active_dimensions(raw, params).sum(axis=1).tolist(),
                "rec_active": active_dimensions(rec.demo, params).sum(axis=1).tolist(),
                "raw_time": raw.time[1:].tolist(), "rec_time": rec.demo.time[1:].tolist(),
                "boundaries": [[rec.demo.time[b.sample], list(b.reasons)]
                               for b in rec.boundaries],
                "raw_path": raw.position.tolist(), "smooth_path": smooth.position.tolist(),
                "rec_path": rec.demo.position.tolist(),
                "kin_path": kin.demo.position.tolist(),
            }
    return res


def run_all(robot: str, tasks: list[str], seed: int, out: str | None = None,
            workers: int | None = None, progress: Any = None, successes: int = 5
            ) -> list[PairResult]:
    """Evaluate every (task, interface) pair, in ``workers`` processes."""
    jobs = [(t, i) for t in tasks for i in INTERFACES]
    workers = workers or min(len(jobs), os.cpu_count() or 1)
    return run_jobs(evaluate_pair, [(t, i, robot, seed, out, successes) for t, i in jobs],
                    workers, progress)


def _ms(values: Sequence[float]) -> str:
    if not values:
        return "-"
    a = np.asarray(values, dtype=float)
    return f"{a.mean():.1f}" if len(a) == 1 else f"{a.mean():.1f} ± {a.std():.1f}"


def _pct(values: Sequence[float], base: Sequence[float]) -> float:
    return float(100.0 * (np.mean(values) - np.mean(base)) / np.mean(base)) if base else 0.0


def report(results: list[PairResult], robot: str) -> tuple[str, dict[str, Any]]:
    """The paper's tables, ours beside the paper's published numbers, and their data."""
    by = {(r.task, r.interface): r for r in results}
    tasks = [t for t in paper.TASK_ORDER if any(r.task == t for r in results)]
    text = []
    data: dict[str, Any] = {"robot": robot, "table1": {}, "tables23": {}, "feasibility": {},
                            "protocol": {}}
    rows = []
    for i in INTERFACES:
        for t in tasks:
            r = by[(t, i)]
            rows.append([i, t, f"{r.successes}/{r.attempts}", _ms(r.table1),
                         paper.fmt(paper.TABLE1[i][t]), str(paper.SUCCESSES[i][t])])
            data["table1"][f"{i}/{t}"] = {"ours": r.table1, "paper": paper.TABLE1[i][t]}
            data["protocol"][f"{i}/{t}"] = {"attempts": r.attempts, "successes": r.successes,
                                            "failures": r.fumbles}
    text.append(format_table(
        ["interface", "task", "demos ok/tried", "Table 1 ours", "Table 1 paper",
         "paper demos"], rows,
        title="Table 1 - max dimensions per constraint-bounded block (mean ± std)"))
    text.append(_calibration(by, tasks, data))
    for i in INTERFACES:
        rows = []
        for t in tasks:
            r = by[(t, i)]
            m = r.metrics
            time = {d: [x["duration_s"] for x in m[d]] for d in DATASETS}
            dist = {d: [x["path_length_m"] for x in m[d]] for d in DATASETS}
            ch = paper.CHANGE[i][t]
            rows.append([t, "time [s]", _ms(time["raw"]),
                         f"{_ms(time['smoothed'])} ({_pct(time['smoothed'], time['raw']):+.1f}%)",
                         f"{_ms(time['reconstructed'])} "
                         f"({_pct(time['reconstructed'], time['raw']):+.1f}%)",
                         f"{_ms(time['kinematic'])} ({_pct(time['kinematic'], time['raw']):+.1f}%)",
                         f"{paper.fmt(paper.RAW_TIME[i][t])} / {ch[2]:+.1f}%"])
            rows.append(["", "dist. [m]", _ms(dist["raw"]),
                         f"{_ms(dist['smoothed'])} ({_pct(dist['smoothed'], dist['raw']):+.1f}%)",
                         f"{_ms(dist['reconstructed'])} "
                         f"({_pct(dist['reconstructed'], dist['raw']):+.1f}%)",
                         f"{_ms(dist['kinematic'])} ({_pct(dist['kinematic'], dist['raw']):+.1f}%)",
                         f"{paper.fmt(paper.RAW_DIST[i][t])} / {ch[3]:+.1f}%"])
            data["tables23"][f"{i}/{t}"] = {"time": time, "dist": dist,
                                            "paper_change": ch}
        avg_t = np.mean([_pct([x["duration_s"] for x in by[(t, i)].metrics["reconstructed"]],
                              [x["duration_s"] for x in by[(t, i)].metrics["raw"]])
                         for t in tasks])
        avg_d = np.mean([_pct([x["path_length_m"] for x in by[(t, i)].metrics["reconstructed"]],
                              [x["path_length_m"] for x in by[(t, i)].metrics["raw"]])
                         for t in tasks])
        pa = paper.AVERAGE[i]
        rows.append(["average", "", "", "", f"time {avg_t:+.1f}%, dist {avg_d:+.1f}%", "",
                     f"time {pa[1]:+.1f}%, dist {pa[2]:+.1f}%"])
        table = "Table 2" if i == "joystick" else "Table 3"
        text.append(format_table(
            ["task", "metric", "raw", "smoothed", "reconstructed", "kinematic (ours)",
             "paper: raw / recon. change"], rows,
            title=f"{table} - {i}: execution time and path length (% change from raw)"))
    rows = []
    for i in INTERFACES:
        for t in tasks:
            r = by[(t, i)]
            cells = [f"{sum(r.feasible[d])}/{len(r.feasible[d])}"
                     for d in ("raw", "reconstructed", "kinematic")]
            rows.append([i, t, *cells, f"{r.decisions['accepted']}/{r.decisions['split']}/"
                         f"{r.decisions['rejected']}", _verdicts(r.verdicts["raw"]),
                         _verdicts(r.verdicts["reconstructed"]),
                         _verdicts(r.verdicts["kinematic"])])
            data["feasibility"][f"{i}/{t}"] = {"feasible": r.feasible, "reasons": r.reasons,
                                               "verdicts": r.verdicts,
                                               "decisions": r.decisions}
    text.append(format_table(
        ["interface", "task", "raw", "paper lift", "kinematic lift",
         "merges acc/split/rej", "raw verdicts", "paper-lift verdicts",
         "kinematic verdicts"], rows,
        title=f"Feasibility on {robot} (demos executable / demos)"))
    return "\n".join(text), data


CALIBRATION_TOLERANCE = 0.25
"""How far a simulated raw mean may lie from the paper's (ratio − 1): the operators are fitted
to it (:data:`ifrecon.sim.operator.OPERATORS`, ``tools/fit_operator.py``)."""


def _calibration(by: dict[tuple[str, str], PairResult], tasks: list[str],
                 data: dict[str, Any]) -> str:
    """The simulated raw demonstrations' duration and path beside the paper's raw rows."""
    rows = []
    data["calibration"] = {}
    for i in INTERFACES:
        for t in tasks:
            m = by[(t, i)].metrics["raw"]
            entry = {}
            cells = []
            for key, name, ref in (("time", "duration_s", paper.RAW_TIME),
                                   ("dist", "path_length_m", paper.RAW_DIST)):
                ours = [x[name] for x in m]
                mean = float(np.mean(ours)) if ours else float("nan")
                ratio = mean / ref[i][t][0]
                within = bool(abs(ratio - 1.0) <= CALIBRATION_TOLERANCE)
                entry[key] = {"ours": mean, "ours_std": float(np.std(ours)) if ours else None,
                              "paper": ref[i][t][0], "paper_std": ref[i][t][1],
                              "ratio": ratio, "within": within}
                cells += [_ms(ours), paper.fmt(ref[i][t]), f"{ratio:.2f}{'' if within else ' *'}"]
            data["calibration"][f"{i}/{t}"] = entry
            rows.append([i, t, *cells])
    outside = sum(not e[k]["within"] for e in data["calibration"].values() for k in e)
    return format_table(
        ["interface", "task", "raw time ours [s]", "paper", "ratio", "raw path ours [m]",
         "paper", "ratio"], rows,
        title=f"Calibration - simulated raw demonstrations against the paper's raw rows "
              f"(* outside ±{100 * CALIBRATION_TOLERANCE:.0f} %: {outside} of {2 * len(rows)})")


def _verdicts(verdicts: list[str]) -> str:
    """Counts of each verdict class, most frequent first: ``"4 feasible, 1 collision"``."""
    counts: dict[str, int] = {}
    for v in verdicts:
        counts[v] = counts.get(v, 0) + 1
    return ", ".join(f"{n} {v}" for v, n in sorted(counts.items(), key=lambda c: -c[1])) or "-"


def write_results(out: str, data: dict[str, Any], results: list[PairResult]) -> list[Path]:
    """results.json and the CSV tables; returns the paths written."""
    from ifrecon.io.atomic import atomic_write

    folder = Path(out)
    paths = []
    with atomic_write(folder / "results.json") as f:
        json.dump(data | {"pairs": [{k: v for k, v in r.__dict__.items() if k != "figure"}
                                    for r in results]}, f, indent=2)
    paths.append(folder / "results.json")
    with atomic_write(folder / "table1.csv") as f:
        f.write("interface,task,demo,max_block_dimensions\n")
        for r in results:
            for k, v in enumerate(r.table1):
                f.write(f"{r.interface},{r.task},{k},{v}\n")
    paths.append(folder / "table1.csv")
    with atomic_write(folder / "metrics.csv") as f:
        f.write("interface,task,demo,dataset,duration_s,path_length_m,angular_path_rad,"
                "mode_switches,max_active,feasible\n")
        for r in results:
            for d in DATASETS:
                for k, m in enumerate(r.metrics[d]):
                    feas = r.feasible.get(d, r.feasible["raw"] if d == "smoothed" else [])
                    fv = feas[k] if d != "smoothed" and k < len(feas) else ""
                    f.write(f"{r.interface},{r.task},{k},{d},{m['duration_s']:.4f},"
                            f"{m['path_length_m']:.4f},{m['angular_path_rad']:.4f},"
                            f"{m['mode_switches']},{m['max_active']},{fv}\n")
    paths.append(folder / "metrics.csv")
    return paths

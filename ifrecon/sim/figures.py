"""The paper's Figures 4–6 from an evaluation (PNG files, matplotlib's Agg backend)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ifrecon.exceptions import MissingDependency
from ifrecon.sim import paper
from ifrecon.sim.evaluation import INTERFACES, PairResult

REASON_COLOURS = {"task": "tab:blue", "environment": "tab:orange", "short": "tab:gray"}


def _plt() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as err:
        raise MissingDependency("figures", "plots") from err
    return plt


def _save(fig: Any, path: Path) -> Path:
    """Write a figure atomically."""
    from ifrecon.io.atomic import atomic_write

    with atomic_write(path, "wb") as handle:
        fig.savefig(handle, format="png", dpi=110)
    _plt().close(fig)
    return path


def figure4(results: list[PairResult], path: Path) -> Path:
    """Heatmaps of the share of steps at 1–6 active dimensions (rows: tasks).

    Raw above reconstructed, joystick left, sip/puff right.
    """
    plt = _plt()
    by = {(r.task, r.interface): r for r in results}
    tasks = [t for t in paper.TASK_ORDER if any(r.task == t for r in results)]
    fig, axes = plt.subplots(2, 2, figsize=(10, 6), constrained_layout=True)
    for col, iface in enumerate(INTERFACES):
        for row, (dataset, label) in enumerate((("raw", "raw"),
                                                ("reconstructed", "reconstructed"))):
            shares = np.array([np.mean([m["shares"] for m in by[(t, iface)].metrics[dataset]],
                                       axis=0) for t in tasks])
            moving = shares[:, 1:]  # steps with at least one dimension active
            grid = np.c_[np.zeros(len(tasks)), 100 * moving / np.maximum(
                moving.sum(axis=1, keepdims=True), 1e-12)]
            ax = axes[row, col]
            im = ax.imshow(grid[:, 1:], vmin=0, vmax=100, cmap="viridis", aspect="auto")
            ax.set_xticks(range(6), [f"{k}-D" for k in range(1, 7)])
            ax.set_yticks(range(len(tasks)), tasks)
            ax.set_title(f"{iface}: {label}")
            for (i, j), v in np.ndenumerate(grid[:, 1:]):
                ax.text(j, i, f"{v:.0f}", ha="center", va="center",
                        color="w" if v < 60 else "k", fontsize=8)
    fig.colorbar(im, ax=axes, label="% of moving samples' steps")
    fig.suptitle("Figure 4 - dimensions active at once")
    return _save(fig, path)


def figure5(result: PairResult, path: Path) -> Path:
    """Active dimensions over time for one demonstration, raw and reconstructed.

    Segment boundaries of the reconstruction are marked by their reason.
    """
    plt = _plt()
    f = result.figure
    fig, (a, b) = plt.subplots(2, 1, figsize=(10, 5), sharey=True, constrained_layout=True)
    a.step(f["raw_time"], f["raw_active"], where="post", color="k", lw=0.8)
    a.set_title(f"Figure 5 - {result.task}, {result.interface}: raw")
    b.step(f["rec_time"], f["rec_active"], where="post", color="m", lw=0.8)
    b.set_title("reconstructed (boundaries: task blue, environment orange, short grey)")
    for t, reasons in f["boundaries"]:
        kind = next((r for r in reasons if r in REASON_COLOURS), "short")
        b.axvline(t, color=REASON_COLOURS[kind], lw=0.8, alpha=0.8)
    for ax in (a, b):
        ax.set_ylabel("dims active")
        ax.set_yticks(range(7))
    b.set_xlabel("time [s]")
    return _save(fig, path)


def figure6(result: PairResult, path: Path) -> Path:
    """Raw (black), smoothed (green) and reconstructed (magenta) tool paths, 3-D."""
    plt = _plt()
    f = result.figure
    fig = plt.figure(figsize=(7, 6), constrained_layout=True)
    ax = fig.add_subplot(projection="3d")
    for key, colour, label in (("raw_path", "k", "raw"), ("smooth_path", "g", "smoothed"),
                               ("rec_path", "m", "reconstructed"),
                               ("kin_path", "c", "kinematics-aware")):
        p = np.asarray(f[key])
        ax.plot(p[:, 0], p[:, 1], p[:, 2], color=colour, lw=1.2 if key != "raw_path" else 0.9,
                label=label, ls="--" if key == "kin_path" else "-")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend()
    ax.set_title(f"Figure 6 - {result.task}, {result.interface}, demo {f.get('demo', 0)}: "
                 f"lifting changed its path by {100 * f.get('path_change', 0.0):.1f} %\n"
                 "(the largest change of the run)")
    return _save(fig, path)


def write_figures(results: list[PairResult], out: str) -> list[Path]:
    """Figures 4, 5 (pick-and-place, joystick, as the paper) and 6.

    Figure 6 shows the demonstration whose path the paper's lift changed most, over every
    task and interface (a demo with no merge would show four identical paths); its title
    says which.
    """
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    by = {(r.task, r.interface): r for r in results}
    paths = [figure4(results, folder / "figure4_heatmaps.png")]
    five = by.get(("pick-and-place", "joystick")) or results[0]
    paths.append(figure5(five, folder / "figure5_dimensions_over_time.png"))
    six = max(results, key=lambda r: r.figure.get("path_change", 0.0))
    paths.append(figure6(six, folder / "figure6_paths.png"))
    return paths

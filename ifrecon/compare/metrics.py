"""The paper's evaluation metrics (Section 5) and the raw / smoothed / reconstructed comparison.

Activity: a control dimension is *active* over the step from sample k to k+1 where its speed
exceeds ``params.active_linear`` [m/s] (vx, vy, vz) or ``params.active_angular`` [rad/s]
(wx, wy, wz). Linear speeds are finite differences in the base frame; angular speeds are the
rotation between consecutive samples, in the interface's frame (``base`` or ``tool``). The
gripper is not counted: as in the paper's Figure 4, "dimensions" are the six of the twist.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ifrecon.compare.baselines import BASELINES, smooth
from ifrecon.core import quaternion as quat
from ifrecon.core.demonstration import Demonstration, require_demonstration
from ifrecon.core.interface import POSE_DIMENSIONS
from ifrecon.core.params import ReconstructionParams
from ifrecon.core.table import format_table
from ifrecon.exceptions import BadInput, BadParameter
from ifrecon.lift.reconstruction import Reconstruction, reconstruct


def _params(params: ReconstructionParams | None) -> ReconstructionParams:
    """The thresholds to use; anything but ReconstructionParams or None is refused."""
    if params is None:
        return ReconstructionParams()
    if not isinstance(params, ReconstructionParams):
        raise BadParameter("params", params, "a ReconstructionParams (or None for the defaults)")
    return params


def twist(demo: Demonstration) -> NDArray[np.float64]:
    """Finite-difference twist (N-1, 6): linear [m/s] then angular [rad/s] velocity."""
    demo = require_demonstration(demo)
    dt = np.diff(demo.time)[:, None]
    q = demo.orientation
    if demo.interface.frame == "tool":
        dq = quat.multiply(quat.conjugate(q[:-1]), q[1:])
    else:
        dq = quat.multiply(q[1:], quat.conjugate(q[:-1]))
    out = np.empty((len(demo) - 1, POSE_DIMENSIONS))
    out[:, :3] = np.diff(demo.position, axis=0) / dt
    out[:, 3:] = quat.log(dq) / dt
    return out


def active_dimensions(demo: Demonstration, params: ReconstructionParams | None = None
                      ) -> NDArray[np.bool_]:
    """Which of the six twist dimensions are active over each step, (N-1, 6) bool."""
    params = _params(params)
    limit = np.array([params.active_linear] * 3 + [params.active_angular] * 3)
    out: NDArray[np.bool_] = np.abs(twist(demo)) > limit
    return out


def dimension_shares(demo: Demonstration, params: ReconstructionParams | None = None
                     ) -> NDArray[np.float64]:
    """Share of steps with 0, 1, …, 6 dimensions active at once, (7,), summing to 1.

    The data of the paper's Figure 4 for one demonstration.
    """
    counts = active_dimensions(demo, params).sum(axis=1)
    return np.bincount(counts, minlength=POSE_DIMENSIONS + 1) / len(counts)


def path_length(demo: Demonstration) -> float:
    """Length of the tool's path [m]."""
    demo = require_demonstration(demo)
    return float(np.linalg.norm(np.diff(demo.position, axis=0), axis=1).sum())


def angular_path(demo: Demonstration) -> float:
    """Total rotation along the path [rad] (sum of angles between consecutive samples)."""
    demo = require_demonstration(demo)
    return float(quat.angle_between(demo.orientation[:-1], demo.orientation[1:]).sum())


def mode_switches(demo: Demonstration) -> int:
    """Number of samples whose control-mode mask differs from the previous sample's."""
    demo = require_demonstration(demo)
    return int((demo.mask[1:] != demo.mask[:-1]).any(axis=1).sum())


def block_dimensions(rec: Reconstruction, params: ReconstructionParams | None = None
                     ) -> list[int]:
    """Dimensions activated, in sequence, within each final segment of a reconstruction.

    A final segment is a block bounded by constraints (everything mergeable inside it was
    composed), so its count is the paper's Table 1 quantity: how many dimensions the user
    might have moved at once had the interface allowed it. Counted on the raw samples.
    """
    if not isinstance(rec, Reconstruction):
        raise BadParameter("rec", rec, "a Reconstruction, as ifrecon.reconstruct returns")
    active = active_dimensions(rec.raw, params)
    out = []
    for s in rec.segments:
        steps = np.concatenate([np.arange(max(a - 1, 0), b - 1) for a, b in s.raw_ranges])
        out.append(int(active[steps].any(axis=0).sum()) if len(steps) else 0)
    return out


@dataclass(frozen=True)
class DemoMetrics:
    """Metrics of one demonstration.

    Attributes:
        duration_s: Execution time [s].
        path_length_m: Tool path length [m].
        angular_path_rad: Total rotation [rad].
        mode_switches: Changes of the control-mode mask.
        max_active: Most dimensions active at once.
        shares: Share of steps at 0 … 6 active dimensions (Figure 4).
        max_block_dimensions: Table 1: most dimensions activated within one constraint-
            bounded block (None unless computed from a reconstruction).
    """

    duration_s: float
    path_length_m: float
    angular_path_rad: float
    mode_switches: int
    max_active: int
    shares: tuple[float, ...]
    max_block_dimensions: int | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return asdict(self)


def demo_metrics(demo: Demonstration, params: ReconstructionParams | None = None,
                 rec: Reconstruction | None = None) -> DemoMetrics:
    """Compute :class:`DemoMetrics`; pass the demo's reconstruction to fill Table 1's value."""
    demo = require_demonstration(demo)
    shares = dimension_shares(demo, params)
    return DemoMetrics(
        duration_s=demo.duration,
        path_length_m=path_length(demo),
        angular_path_rad=angular_path(demo),
        mode_switches=mode_switches(demo),
        max_active=int(np.flatnonzero(shares)[-1]),
        shares=tuple(float(s) for s in shares),
        max_block_dimensions=None if rec is None else max(block_dimensions(rec, params)),
    )


COMPARED = (
    ("duration_s", "Time (s)"),
    ("path_length_m", "Dist. (m)"),
    ("angular_path_rad", "Rot. (rad)"),
    ("mode_switches", "Mode switches"),
    ("max_active", "Max dims at once"),
)


@dataclass(frozen=True)
class Comparison:
    """Raw vs baseline vs reconstructed over a set of demonstrations (Tables 1–3 layout).

    Attributes:
        datasets: Per dataset name (``"raw"`` first), the metrics of each demonstration, in
            the same demonstration order for every dataset.
    """

    datasets: dict[str, list[DemoMetrics]]

    def summary(self) -> dict[str, dict[str, dict[str, float]]]:
        """Per dataset and metric: mean, std and % change of the mean from raw."""
        raw = self.datasets["raw"]
        out: dict[str, dict[str, dict[str, float]]] = {}
        for name, ms in self.datasets.items():
            out[name] = {}
            for key, _ in COMPARED:
                vals = np.array([getattr(m, key) for m in ms], dtype=float)
                base = np.mean([getattr(m, key) for m in raw])
                change = 100.0 * (vals.mean() - base) / base if base else 0.0
                out[name][key] = {"mean": float(vals.mean()), "std": float(vals.std()),
                                  "change_pct": float(change)}
        return out

    def table1(self) -> dict[str, float] | None:
        """Mean and std of Table 1's maximum dimensions per block, if computed."""
        vals = [m.max_block_dimensions for m in self.datasets["raw"]]
        if any(v is None for v in vals):
            return None
        arr = np.array(vals, dtype=float)
        return {"mean": float(arr.mean()), "std": float(arr.std())}

    def shares(self) -> dict[str, list[float]]:
        """Figure 4's data: mean share of steps at 0 … 6 active dimensions, per dataset."""
        return {name: np.mean([m.shares for m in ms], axis=0).tolist()
                for name, ms in self.datasets.items()}

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form: summary, Table 1, Figure 4 shares and per-demo metrics."""
        return {"summary": self.summary(), "table1": self.table1(), "shares": self.shares(),
                "demos": {k: [m.to_dict() for m in v] for k, v in self.datasets.items()}}

    def to_json(self) -> str:
        """``to_dict`` as indented JSON."""
        return json.dumps(self.to_dict(), indent=2)

    def __str__(self) -> str:
        """Tables 2–3 layout (mean ± std (% change)), then Table 1 and Figure 4 shares."""
        summary = self.summary()
        rows = []
        for name in self.datasets:
            for key, label in COMPARED:
                s = summary[name][key]
                cell = f"{s['mean']:.2f} ± {s['std']:.2f}"
                if name != "raw":
                    cell += f" ({s['change_pct']:+.1f}%)"
                rows.append([name, label, cell])
        n = len(self.datasets["raw"])
        text = format_table(["dataset", "metric", f"mean ± std over {n} demo(s)"], rows)
        t1 = self.table1()
        if t1 is not None:
            text += f"\nTable 1 — max dimensions per constraint-bounded block: " \
                    f"{t1['mean']:.1f} ± {t1['std']:.1f}\n"
        share_rows = [[name] + [f"{100 * v:.1f}" for v in vals]
                      for name, vals in self.shares().items()]
        text += "\n" + format_table(
            ["% of steps at", *(f"{k}-D" for k in range(POSE_DIMENSIONS + 1))], share_rows)
        return text


def compare(datasets: Mapping[str, Sequence[DemoMetrics]]) -> Comparison:
    """Build a :class:`Comparison`; ``datasets`` must hold ``"raw"`` and equal-length lists.

    Raises:
        BadParameter: ``datasets`` is not a mapping of lists of :class:`DemoMetrics`, has no
            ``"raw"`` entry, or its lists are empty or of different lengths.
    """
    if not isinstance(datasets, Mapping):
        raise BadParameter("datasets", datasets, "a mapping of dataset name to a list of "
                           "DemoMetrics (from demo_metrics), with a 'raw' entry")
    if "raw" not in datasets:
        raise BadParameter("datasets", sorted(map(str, datasets)),
                           "dataset names that include 'raw' (the demonstrations as recorded)")
    out: dict[str, list[DemoMetrics]] = {}
    for name, metrics in datasets.items():
        if isinstance(metrics, str | bytes) or not isinstance(metrics, Sequence):
            raise BadParameter(f"datasets[{name!r}]", metrics, "a list of DemoMetrics")
        for k, m in enumerate(metrics):
            if not isinstance(m, DemoMetrics):
                raise BadParameter(f"datasets[{name!r}][{k}]", m,
                                   "DemoMetrics, as demo_metrics() returns")
        out[name] = list(metrics)
    lengths = {k: len(v) for k, v in out.items()}
    # summary() divides by the number of demos and compares them one to one.
    if len(set(lengths.values())) != 1 or 0 in lengths.values():
        raise BadParameter("datasets", lengths, "the same, non-zero number of demonstrations "
                           "in every dataset (dataset name: demos)")
    return Comparison(out)


def compare_with_baseline(demos: list[Demonstration],
                          params: ReconstructionParams | None = None,
                          baseline: str = "butterworth") -> Comparison:
    """The paper's comparison: each demonstration raw, smoothed with ``baseline`` and lifted.

    Args:
        demos: Raw demonstrations.
        params: Reconstruction parameters (defaults).
        baseline: A smoothing baseline of :data:`~ifrecon.compare.baselines.BASELINES`.
    """
    params = params or ReconstructionParams()
    data: dict[str, list[DemoMetrics]] = {"raw": [], "smoothed": [], "reconstructed": []}
    for demo in demos:
        rec = reconstruct(demo, params=params)
        data["raw"].append(demo_metrics(demo, params, rec))
        try:
            smoothed = smooth(demo, baseline)
        except BadParameter as err:
            raise BadInput(f"{demo.source or 'a demonstration'}: the {baseline} baseline "
                           f"cannot smooth it: {err}; choose another --baseline "
                           f"({', '.join(b for b in BASELINES if b != baseline)})") from err
        data["smoothed"].append(demo_metrics(smoothed, params))
        data["reconstructed"].append(demo_metrics(rec.demo, params))
    return compare(data)

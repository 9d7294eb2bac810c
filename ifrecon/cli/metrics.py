"""``ifrecon metrics IN…``: the paper's metrics, raw vs smoothed vs reconstructed."""

from __future__ import annotations

import argparse
from typing import Any

from ifrecon.cli.batch import Batch
from ifrecon.cli.common import (
    add_fail_fast_arg,
    add_json_arg,
    add_reconstruction_args,
    input_files,
    params_from,
)
from ifrecon.compare.baselines import BASELINES, smooth
from ifrecon.compare.metrics import Comparison, DemoMetrics, compare, demo_metrics
from ifrecon.core.demonstration import Demonstration
from ifrecon.core.params import ReconstructionParams
from ifrecon.io import load
from ifrecon.lift.reconstruction import reconstruct


def add_parser(sub: Any) -> None:
    """Register the command."""
    p = sub.add_parser(
        "metrics", help="compare raw, smoothed and reconstructed demonstrations",
        description="Compute the paper's metrics (time, path length, active dimensions, "
        "Table 1's dimensions per block) for raw, smoothed and reconstructed demonstrations.",
    )
    p.add_argument("inputs", nargs="+", metavar="IN", help="demonstration files or directories")
    add_reconstruction_args(p)
    p.add_argument("--baseline", choices=sorted(BASELINES), default="butterworth",
                   help="smoothing baseline to compare against")
    add_json_arg(p, "the metrics")
    add_fail_fast_arg(p)
    p.set_defaults(run=run)


def evaluate(demos: list[Demonstration], params: ReconstructionParams,
             baseline: str = "butterworth") -> Comparison:
    """Metrics of each demonstration raw, smoothed with ``baseline`` and reconstructed."""
    data: dict[str, list[DemoMetrics]] = {"raw": [], "smoothed": [], "reconstructed": []}
    for demo in demos:
        rec = reconstruct(demo, params=params)
        data["raw"].append(demo_metrics(demo, params, rec))
        data["smoothed"].append(demo_metrics(smooth(demo, baseline), params))
        data["reconstructed"].append(demo_metrics(rec.demo, params))
    return compare(data)


def run(args: argparse.Namespace) -> int:
    """Execute the command."""
    params = params_from(args)
    files = input_files(args.inputs)
    batch = Batch(files, "load", args.fail_fast, args.debug)
    demos = batch.collect(lambda path: load(path, args.interface))
    if not demos:
        batch.report()
        return batch.status()
    result = evaluate(demos, params, args.baseline)
    if args.json:
        print(result.to_json())
    else:
        print(f"{len(demos)} demonstration(s); smoothed = {args.baseline}\n")
        print(result)
    batch.report()
    return batch.status()

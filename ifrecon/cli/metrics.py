"""``ifrecon metrics IN…``: the paper's metrics, raw vs smoothed vs reconstructed."""

from __future__ import annotations

import argparse
import json
from typing import Any

from ifrecon.cli.batch import Batch
from ifrecon.cli.common import (
    add_fail_fast_arg,
    add_json_arg,
    add_reconstruction_args,
    input_files,
    params_from,
)
from ifrecon.compare.baselines import BASELINES
from ifrecon.compare.metrics import compare_with_baseline
from ifrecon.io import load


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


def run(args: argparse.Namespace) -> int:
    """Execute the command."""
    params = params_from(args)
    files = input_files(args.inputs)
    batch = Batch(files, "load", args.fail_fast, args.debug)
    demos = batch.collect(lambda path: load(path, args.interface))
    if not demos:
        batch.report()
        return batch.status()
    result = compare_with_baseline(demos, params, args.baseline)
    if args.json:
        data = result.to_dict()
        data["inputs"] = [d.source for d in demos]  # the order of the per-demo entries
        data["errors"] = [f.to_dict() for f in batch.failures]
        print(json.dumps(data, indent=2))
    else:
        print(f"{len(demos)} demonstration(s); smoothed = {args.baseline}\n")
        print(result)
    batch.report()
    return batch.status()

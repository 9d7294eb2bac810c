"""``ifrecon demo``: the main job on the embedded example demonstrations."""

from __future__ import annotations

import argparse
from importlib import resources
from pathlib import Path
from typing import Any

from ifrecon.cli.metrics import evaluate
from ifrecon.io import load, save
from ifrecon.params import ReconstructionParams
from ifrecon.reconstruction import reconstruct

EXAMPLES = ("pick_and_place_sip_puff.csv", "pick_and_place_joystick.csv")


def example_paths() -> list[Path]:
    """The example demonstrations shipped inside the package."""
    base = resources.files("ifrecon") / "data"
    return [Path(str(base / name)) for name in EXAMPLES]


def add_parser(sub: Any) -> None:
    """Register the command."""
    p = sub.add_parser(
        "demo", help="reconstruct the shipped example demonstrations and print the metrics",
        description="Reconstruct the example pick-and-place demonstrations shipped with "
        "ifrecon (sip/puff and joystick) and print the paper's metrics tables.",
    )
    p.add_argument("--out", metavar="DIR", help="also write the lifted demonstrations here")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Execute the command."""
    params = ReconstructionParams()
    for path in example_paths():
        demo = load(path)
        rec = reconstruct(demo, params=params)
        print(rec)
        if args.out:
            target = Path(args.out) / path.name.replace(".csv", "_lifted.csv")
            save(rec.demo, target)
            print(f"wrote {target}")
        print(f"Metrics ({demo.interface.name}), smoothed = butterworth\n")
        print(evaluate([demo], params))
    return 0

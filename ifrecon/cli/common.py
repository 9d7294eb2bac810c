"""Arguments and helpers shared by the commands."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import TypeVar

from ifrecon.io import demo_files
from ifrecon.params import ReconstructionParams

T = TypeVar("T")


def add_reconstruction_args(parser: argparse.ArgumentParser) -> None:
    """``--interface``, ``--epsilon``, ``--epsilon-s`` and ``--delta``."""
    defaults = ReconstructionParams()
    parser.add_argument(
        "--interface", metavar="NAME|FILE.toml",
        help="sip-puff, joystick or an interface TOML file (default: the one the file records)",
    )
    eps = parser.add_mutually_exclusive_group()
    eps.add_argument("--epsilon", type=int, metavar="N",
                     help=f"minimum segment length [samples] (default {defaults.epsilon})")
    eps.add_argument("--epsilon-s", type=float, metavar="S",
                     help="minimum segment length [s] (instead of --epsilon)")
    parser.add_argument("--delta", type=float, metavar="M",
                        help=f"environment-constraint clearance δ [m] (default {defaults.delta})")


def params_from(args: argparse.Namespace) -> ReconstructionParams:
    """The parameters the arguments set, over the defaults."""
    return ReconstructionParams().updated(
        epsilon=args.epsilon, epsilon_s=args.epsilon_s, delta=args.delta
    )


def input_files(paths: Iterable[str]) -> list[Path]:
    """Expand file and directory arguments into demonstration files."""
    return [f for p in paths for f in demo_files(p)]


def progress(items: list[T], label: str) -> Iterator[T]:
    """Iterate with a progress bar on stderr when there are several items and a terminal."""
    if len(items) < 2 or not sys.stderr.isatty():
        yield from items
        return
    from tqdm import tqdm

    yield from tqdm(items, desc=label, unit="demo", file=sys.stderr)

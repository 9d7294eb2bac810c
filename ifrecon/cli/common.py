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


def add_force_arg(parser: argparse.ArgumentParser) -> None:
    """``--force``: replace an existing output that ifrecon wrote."""
    parser.add_argument("--force", action="store_true",
                        help="replace an existing output that ifrecon wrote (never anything "
                        "else, never an input)")


def add_fail_fast_arg(parser: argparse.ArgumentParser) -> None:
    """``--fail-fast``: stop a batch at its first bad file."""
    parser.add_argument("--fail-fast", action="store_true",
                        help="stop at the first bad file (default: process every file, "
                        "report the bad ones at the end, exit 2)")


def input_files(paths: Iterable[str]) -> list[Path]:
    """Expand file and directory arguments into demonstration files."""
    return [f for p in paths for f in demo_files(p)]


def input_folders(paths: Iterable[str]) -> list[str]:
    """The arguments that are folders (outputs may not lie inside them)."""
    return [p for p in paths if Path(p).is_dir()]


def claim(out: str | Path, args: argparse.Namespace, inputs: Iterable[str | None],
          folder: bool = False, kind: str | None = None) -> Path:
    """Check before any work that ``out`` may be written (:func:`ifrecon.io.claim_output`)."""
    from ifrecon.io.ownership import claim_output

    given = [p for p in inputs if p]
    return claim_output(out, inputs=given, read_folders=input_folders(given), folder=folder,
                        overwrite=bool(getattr(args, "force", False)), kind=kind)


def progress(items: list[T], label: str) -> Iterator[T]:
    """Iterate with a progress bar on stderr when there are several items and a terminal."""
    if len(items) < 2 or not sys.stderr.isatty():
        yield from items
        return
    from tqdm import tqdm

    yield from tqdm(items, desc=label, unit="demo", file=sys.stderr)

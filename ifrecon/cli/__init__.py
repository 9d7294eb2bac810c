"""The ``ifrecon`` command line: one module per command, no library logic here.

Exit status: 0 success, 2 bad input (the message names the file, field and row), 1 internal
error. ``check`` exits 3 when some demonstration is infeasible.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from ifrecon import __version__
from ifrecon.cli import (
    check,
    demo,
    evaluate,
    export,
    metrics,
    reconstruct,
    simulate,
    train,
    view,
)
from ifrecon.exceptions import BadInput

EXIT_OK, EXIT_INTERNAL, EXIT_BAD_INPUT = 0, 1, 2

COMMANDS = (reconstruct, metrics, check, simulate, view, export, demo, train, evaluate)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command."""
    parser = argparse.ArgumentParser(
        prog="ifrecon",
        description="Interface-aware reconstruction of assistive-robot demonstrations.",
    )
    parser.add_argument("--version", action="version", version=f"ifrecon {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        status: int = args.run(args)
        return status
    except BadInput as err:
        if args.debug:
            raise
        print(f"ifrecon: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        return 130
    except Exception as err:
        if args.debug:
            raise
        print(f"ifrecon: internal error: {type(err).__name__}: {err} "
              "(rerun with --debug for the traceback)", file=sys.stderr)
        return EXIT_INTERNAL


def entry_point() -> None:
    """Console-script entry point."""
    sys.exit(main())

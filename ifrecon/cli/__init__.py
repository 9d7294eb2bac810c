"""The ``ifrecon`` command line: one module per command, no library logic here.

Exit status: 0 success, 2 bad input (the message names the file, field and row), 1 internal
error. ``check`` exits 3 when some demonstration is infeasible. SIGTERM and SIGINT unwind
like errors, so every temporary output is removed (exit 143 and 130); a closed output pipe
(``ifrecon metrics x.csv | head -1``) ends the command quietly with 141, as for other tools.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import warnings
from collections.abc import Sequence
from types import FrameType
from typing import Any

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
EXIT_SIGINT, EXIT_SIGPIPE, EXIT_SIGTERM = 130, 141, 143


class Terminated(BaseException):
    """SIGTERM arrived: unwind (removing temporaries) and exit 143."""


def _on_sigterm(signum: int, frame: FrameType | None) -> None:
    raise Terminated


def _show_warning(message: Warning | str, category: type[Warning], filename: str, lineno: int,
                  file: Any = None, line: str | None = None) -> None:
    """Warnings read as the command's own notes, not as Python source locations."""
    print(f"ifrecon: warning: {message}", file=sys.stderr)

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
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    shown = warnings.showwarning
    warnings.showwarning = _show_warning
    try:
        status: int = args.run(args)
        sys.stdout.flush()
        return status
    except BadInput as err:
        if args.debug:
            raise
        print(f"ifrecon: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("ifrecon: interrupted; no partial output was left", file=sys.stderr)
        return EXIT_SIGINT
    except Terminated:
        return EXIT_SIGTERM
    except BrokenPipeError:
        # The reader went away (``| head``): nothing more to say. Point stdout at /dev/null
        # so the interpreter's final flush does not fail again.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
        return EXIT_SIGPIPE
    except Exception as err:
        if args.debug:
            raise
        print(f"ifrecon: internal error: {type(err).__name__}: {err} "
              "(rerun with --debug for the traceback)", file=sys.stderr)
        return EXIT_INTERNAL
    finally:
        warnings.showwarning = shown
        signal.signal(signal.SIGTERM, previous)


def entry_point() -> None:
    """Console-script entry point."""
    sys.exit(main())

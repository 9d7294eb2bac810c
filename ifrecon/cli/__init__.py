# PYTHON_ARGCOMPLETE_OK
"""The ``ifrecon`` command line: one module per command, no library logic here.

Exit status: 0 success, 2 bad input (the message names the file, field and row), 1 internal
error. ``check`` exits 3 when some demonstration is infeasible. SIGTERM, SIGHUP and SIGINT
unwind like errors, so every temporary output is removed (exit 143, 129, 130); a closed pipe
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

from ifrecon.cli import (
    check,
    convert,
    demo,
    evaluate,
    export,
    metrics,
    reconstruct,
    serve,
    simulate,
    train,
    view,
)
from ifrecon.cli.allocator import hand_back_large_blocks
from ifrecon.cli.common import set_quiet
from ifrecon.exceptions import BadInput
from ifrecon.version import __version__

EXIT_OK, EXIT_INTERNAL, EXIT_BAD_INPUT = 0, 1, 2
EXIT_SIGINT, EXIT_SIGPIPE = 130, 141


class Terminated(BaseException):
    """SIGTERM or SIGHUP arrived: unwind (removing temporaries) and exit 128 + the signal."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


def _on_signal(signum: int, frame: FrameType | None) -> None:
    raise Terminated(signum)


def _show_warning(message: Warning | str, category: type[Warning], filename: str, lineno: int,
                  file: Any = None, line: str | None = None) -> None:
    """Warnings read as the command's own notes, not as Python source locations."""
    print(f"ifrecon: warning: {message}", file=sys.stderr)


COMMANDS = (reconstruct, metrics, check, convert, simulate, view, export, demo, train,
            evaluate, serve)


class _Commands:
    """The sub-command registry: every command gets the shared options and help layout."""

    def __init__(self, sub: Any, shared: argparse.ArgumentParser) -> None:
        self._sub, self._shared = sub, shared
        self.parsers: dict[str, argparse.ArgumentParser] = {}

    def add_parser(self, name: str, **kwargs: Any) -> argparse.ArgumentParser:
        parser: argparse.ArgumentParser = self._sub.add_parser(
            name, parents=[self._shared], formatter_class=HelpFormatter, **kwargs)
        self.parsers[name] = parser
        return parser


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows each option's default, except where there is none to show."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        nothing = action.default is None or action.default is False \
            or action.default == "" or action.default == argparse.SUPPRESS
        if nothing or not action.option_strings:
            return action.help
        return super()._get_help_string(action)


def _shared_options(top: bool) -> argparse.ArgumentParser:
    """``--debug`` and ``--quiet``, accepted before and after the command's name."""
    shared = argparse.ArgumentParser(add_help=False)
    default = False if top else argparse.SUPPRESS  # the command's copy never overrides
    shared.add_argument("--debug", action="store_true", default=default,
                        help="show tracebacks of errors")
    shared.add_argument("-q", "--quiet", action="store_true", default=default,
                        help="no progress bars or notes on stderr; results and errors only")
    return shared


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command."""
    return _build()[0]


def command_parsers() -> dict[str, argparse.ArgumentParser]:
    """Each sub-command's own parser, by name (for its help and tests)."""
    return _build()[1]


def _build() -> tuple[argparse.ArgumentParser, dict[str, argparse.ArgumentParser]]:
    parser = argparse.ArgumentParser(
        prog="ifrecon", parents=[_shared_options(top=True)], formatter_class=HelpFormatter,
        description="Interface-aware reconstruction of assistive-robot demonstrations.",
    )
    parser.add_argument("--version", action="version", version=f"ifrecon {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    commands = _Commands(sub, _shared_options(top=False))
    for command in COMMANDS:
        command.add_parser(commands)
    return parser, commands.parsers


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    parser = build_parser()
    _complete(parser)
    args = parser.parse_args(argv)
    set_quiet(args.quiet)
    # SIGHUP too: an SSH session that drops must not leave a partial output behind
    previous = {s: signal.signal(s, _on_signal) for s in (signal.SIGTERM, signal.SIGHUP)}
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
    except Terminated as stop:
        return 128 + stop.signum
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
        for s, handler in previous.items():
            signal.signal(s, handler)


def _complete(parser: argparse.ArgumentParser) -> None:
    """Shell completion through argcomplete, when the shell asks for it (and it is installed).

    Enable it once with ``eval "$(register-python-argcomplete ifrecon)"`` (bash, zsh).
    """
    if "_ARGCOMPLETE" not in os.environ:
        return
    try:
        import argcomplete
    except ImportError:
        return
    argcomplete.autocomplete(parser)


def entry_point() -> None:
    """Console-script entry point.

    A command is one process, whose allocators hand large freed blocks back to the system
    (:mod:`ifrecon.cli.allocator`).
    """
    hand_back_large_blocks()
    sys.exit(main())

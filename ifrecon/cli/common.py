"""Arguments and helpers shared by the commands."""

from __future__ import annotations

import argparse
import contextlib
import sys
from collections.abc import Callable, Iterable, Iterator, Sequence, Sized
from pathlib import Path
from typing import TypeVar

from ifrecon.core.parallel import usable_cores
from ifrecon.core.params import ReconstructionParams
from ifrecon.exceptions import BadInput
from ifrecon.io import demo_files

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


def count(text: str) -> int:
    """An argparse type: an integer ≥ 0 (seeds, copies)."""
    return _integer(text, 0)


def positive(text: str) -> int:
    """An argparse type: an integer ≥ 1 (epochs, workers, demonstrations)."""
    return _integer(text, 1)


def _integer(text: str, lowest: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < lowest:
        raise argparse.ArgumentTypeError(f"{value} is below {lowest}")
    return value


def seconds(text: str) -> float:
    """An argparse type: a finite duration > 0 [s]."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"{text} is not a duration > 0 [s]")
    return value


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


def add_output_arg(parser: argparse.ArgumentParser, help: str, *, required: bool = True,
                   default: str | None = None, dest: str = "output", metavar: str = "OUT"
                   ) -> None:
    """``-o/--output`` (``--out`` too), the one spelling of every command's output."""
    parser.add_argument("-o", "--output", "--out", dest=dest, metavar=metavar, help=help,
                        required=required and default is None, default=default)


EXIT_INFEASIBLE = 3
"""Exit status when the arm cannot execute some demonstration (check, reconstruct --robot)."""

# The registry's names and default, without importing the solvers (osqp, scipy) for --help.
SOLVER_NAMES = ("active-set", "osqp", "daqp", "quadprog", "proxqp")


def add_solver_arg(parser: argparse.ArgumentParser, prefix: str = "") -> None:
    """``--solver``: the IK's QP backend, from :data:`ifrecon.ik.solvers.SOLVERS`."""
    parser.add_argument("--solver", default=SOLVER_NAMES[0], metavar="NAME",
                        help=f"{prefix}QP backend of the IK step: {', '.join(SOLVER_NAMES)}, "
                        "or any installed qpsolvers backend by name")


def add_jobs_arg(parser: argparse.ArgumentParser) -> None:
    """``--jobs N``, ``--executor``, ``--ray-address``: where a folder's files run."""
    parser.add_argument("--jobs", "-j", type=positive, default=None, metavar="N",
                        help="worker processes for a folder of files or a recording's episodes "
                        "(default: every usable "
                        f"core, {usable_cores()} here; 1: one after the other). Results and "
                        "outputs are the same as one after the other")
    parser.add_argument("--executor", choices=("processes", "ray"), default="processes",
                        help="processes: a pool on this machine (default); ray: Ray tasks "
                        "(the cluster extra), on --ray-address or on a local Ray instance of "
                        "--jobs CPUs")
    parser.add_argument("--ray-address", default=None, metavar="ADDR",
                        help="a running Ray cluster ('auto', HOST:6379 or ray://HOST:10001) "
                        "for --executor ray; the output must be on a path every node sees")


SMALL_BATCH_BYTES = 2_000_000
"""Below this much input in all [bytes], a batch runs in this process: starting workers costs
more than the work (a few seconds of demonstration)."""


def in_workers(args: argparse.Namespace, files: list[Path]) -> bool:
    """Whether the files run as worker tasks: always with Ray, else for more than one job."""
    if args.ray_address is not None and args.executor != "ray":
        raise BadInput("--ray-address needs --executor ray")
    return args.executor == "ray" or jobs_for(args, files) > 1


def jobs_for(args: argparse.Namespace, files: list[Path]) -> int:
    """How many worker processes the files run in (``--jobs``, else every usable core)."""
    def small() -> bool:
        try:
            return sum(f.stat().st_size for f in files) < SMALL_BATCH_BYTES
        except OSError:
            return False

    return _workers(args, len(files), small)


def _workers(args: argparse.Namespace, count: int, small: Callable[[], bool]) -> int:
    """How many worker processes ``count`` tasks run in.

    ``--jobs`` (at most ``count``); with Ray every usable core; else every usable core unless
    the batch is ``small()``, which runs in this process.
    """
    if args.executor == "ray":
        return int(args.jobs or usable_cores())
    if count < 2:
        return 1
    if args.jobs is not None:
        return min(int(args.jobs), count)
    if small():
        return 1
    return min(usable_cores(), count)


SMALL_BATCH_SAMPLES = 20_000
"""Below this many samples in all, a recording's episodes run in this process (≈ 3 min at
100 Hz: the size :data:`SMALL_BATCH_BYTES` is of a CSV file)."""


def episode_jobs(args: argparse.Namespace, episodes: Sequence[Sized]) -> int:
    """How many worker processes a recording's episodes run in (as :func:`jobs_for`)."""
    if args.ray_address is not None and args.executor != "ray":
        raise BadInput("--ray-address needs --executor ray")
    return _workers(args, len(episodes),
                    lambda: sum(len(e) for e in episodes) < SMALL_BATCH_SAMPLES)


def add_json_arg(parser: argparse.ArgumentParser, what: str = "the results") -> None:
    """``--json``: print the results as JSON on stdout instead of text."""
    parser.add_argument("--json", action="store_true",
                        help=f"print {what} as JSON on stdout instead of tables")


_quiet = False


def set_quiet(quiet: bool) -> None:
    """``--quiet``: no progress bars and no notes (results and errors still print)."""
    global _quiet
    _quiet = quiet


def note(message: str) -> None:
    """A note for the person at the terminal, on stderr (not with ``--quiet``)."""
    if not _quiet:
        print(message, file=sys.stderr)


@contextlib.contextmanager
def progress_bar(total: int, label: str, unit: str) -> Iterator[Callable[[int], None]]:
    """A progress bar on stderr (a terminal, not ``--quiet``); yields its ``update``."""
    if _quiet or total < 2 or not sys.stderr.isatty():
        yield lambda n: None
        return
    from tqdm import tqdm

    with tqdm(total=total, desc=label, unit=unit, file=sys.stderr) as bar:
        yield bar.update


@contextlib.contextmanager
def batch_bar(total: int, label: str, unit: str) -> Iterator[Callable[[bool], None]]:
    """A batch's progress bar: done of total, the failed beside them, rate and time left.

    Yields ``tick(failed)``, called once a task ends (``failed``: it did not succeed). Shown
    on a terminal's stderr, not with ``--quiet``.
    """
    if _quiet or total < 2 or not sys.stderr.isatty():
        yield lambda failed: None
        return
    from tqdm import tqdm

    failures = 0
    with tqdm(total=total, desc=label, unit=unit, file=sys.stderr) as bar:
        bar.set_postfix_str("0 failed", refresh=False)

        def tick(failed: bool) -> None:
            nonlocal failures
            if failed:
                failures += 1
                bar.set_postfix_str(f"{failures} failed", refresh=False)
            bar.update(1)
        yield tick


def input_files(paths: Iterable[str]) -> list[Path]:
    """Expand file and directory arguments into demonstration files."""
    return [f for p in paths for f in demo_files(p)]


def input_folders(paths: Iterable[str]) -> list[str]:
    """The arguments that are folders (outputs may not lie inside them)."""
    return [p for p in paths if Path(p).is_dir()]


def _exists(path: str | Path) -> bool:
    try:
        return Path(path).exists()
    except (OSError, ValueError):
        return False


def claim(out: str | Path, args: argparse.Namespace, inputs: Iterable[str | None],
          folder: bool = False, kind: str | None = None) -> Path:
    """Check before any work that ``out`` may be written (:func:`ifrecon.io.claim_output`).

    ``out`` may be an fsspec URL (:func:`ifrecon.io.remote.claim_url`); it is returned as it
    was given then, a :class:`~pathlib.Path` otherwise.
    """
    from ifrecon.io.ownership import claim_output
    from ifrecon.io.remote import claim_url, is_url

    given = existing(inputs)
    # a folder's files count one by one: one may be a symlink into the output
    files = [str(f) for p in input_folders(given) for f in _listed_files(p)]
    force = bool(getattr(args, "force", False))
    if is_url(out):
        claim_url(str(out), folder=folder, overwrite=force, inputs=[*given, *files], kind=kind,
                  read_folders=input_folders(given))
        return out  # type: ignore[return-value]
    return claim_output(out, inputs=[*given, *files], read_folders=input_folders(given),
                        folder=folder, overwrite=force, kind=kind)


def require_distinct_names(files: list[Path], where: str) -> None:
    """Files written into one folder under their own names must not share one."""
    seen: dict[str, Path] = {}
    for f in files:
        if f.name in seen:
            raise BadInput(f"{where}: two inputs are named {f.name} ({seen[f.name]} and {f}); "
                           "rename one or write them to separate folders")
        seen[f.name] = f


def existing(paths: Iterable[str | None]) -> list[str]:
    """The arguments that name something on disk ("sip-puff", "xarm7" name no file)."""
    return [str(p) for p in paths if p and _exists(p)]


def _listed_files(folder: str) -> list[Path]:
    try:
        return demo_files(folder)
    except BadInput:
        return []

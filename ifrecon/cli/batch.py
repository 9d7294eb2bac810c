"""A batch of input files that survives bad ones: each is tried, failures are collected.

A bad file (a :class:`~ifrecon.exceptions.BadInput`) is reported with its message and the
batch goes on; so does an internal error in one file. At the end the commands print a summary
and exit 2 if any file was bad (1 if only internal errors happened); ``--fail-fast`` stops at
the first instead.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from ifrecon.cli.common import batch_bar
from ifrecon.exceptions import BadInput, OutputFailed

EXIT_INTERNAL, EXIT_BAD_INPUT = 1, 2
T = TypeVar("T")


@dataclass(frozen=True)
class FileFailure:
    """One input that could not be processed.

    Attributes:
        input: The file.
        message: What was wrong (names the field, row and line where known).
        internal: True for an error of ifrecon's, not of the file.
    """

    input: str
    message: str
    internal: bool = False

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {"input": self.input, "error": self.message,
                "kind": "internal" if self.internal else "bad-input"}


@dataclass
class Batch:
    """The files of one command, tried one by one.

    Attributes:
        files: The input files.
        label: Progress-bar label.
        fail_fast: Re-raise the first failure instead of collecting it.
        debug: Re-raise internal errors (``--debug`` wants their traceback).
        unit: What one of ``files`` is, for the summary ("file", "episode").
        many: Whether the batch has several inputs; None: more than one of ``files``. (The
            episodes of several recordings are added to ``files`` as each is read.)
        failures: What failed so far.
    """

    files: list[Path]
    label: str
    fail_fast: bool = False
    debug: bool = False
    unit: str = "file"
    many: bool | None = None
    failures: list[FileFailure] = field(default_factory=list)

    @property
    def alone(self) -> bool:
        """One input: its failure is the command's (raised, not collected)."""
        return not self.many if self.many is not None else len(self.files) == 1

    def __iter__(self) -> Iterator[Path]:
        """The files, with a progress bar on a terminal (files done, and failed)."""
        with batch_bar(len(self.files), self.label, self.unit) as tick:
            for path in self.files:
                before = len(self.failures)
                yield path
                tick(len(self.failures) > before)

    @contextlib.contextmanager
    def each(self, path: Path) -> Iterator[None]:
        """Run one file's work; a failure is recorded (or re-raised with ``fail_fast``)."""
        try:
            yield
        except (OutputFailed, BrokenPipeError):
            raise  # the output's place or the reader of our output is gone: not this file's
        except BadInput as err:
            if self.fail_fast or self.alone:
                raise
            self.failures.append(FileFailure(str(path), str(err)))
        except Exception as err:
            if self.fail_fast or self.debug or self.alone:
                raise
            self.failures.append(FileFailure(str(path), f"{type(err).__name__}: {err}",
                                             internal=True))

    def collect(self, fn: Callable[[Path], T]) -> list[T]:
        """``fn`` of every file that does not fail (e.g. loading them all)."""
        out: list[T] = []
        for path in self:
            with self.each(path):
                out.append(fn(path))
        return out

    def require_some(self) -> None:
        """Stop before anything is written when every file failed.

        An earlier output the command would replace (``--force``) is then left as it was,
        not swapped for an empty folder.
        """
        if self.files and len(self.failures) == len(self.files):
            self.report()
            raise BadInput(f"{self.label}: none of the {len(self.files)} {self.unit}s could be "
                           "processed; nothing was written")

    @property
    def failed(self) -> set[str]:
        """The inputs that failed."""
        return {f.input for f in self.failures}

    def report(self) -> None:
        """Print the failures and a one-line summary to stderr (nothing when all went well)."""
        if not self.failures:
            return
        for f in self.failures:
            kind = "internal error" if f.internal else "error"
            print(f"ifrecon: {kind}: {f.message}" if f.message.startswith(f.input)
                  else f"ifrecon: {kind}: {f.input}: {f.message}", file=sys.stderr)
        bad = sum(not f.internal for f in self.failures)
        internal = len(self.failures) - bad
        parts = [f"{bad} bad"] if bad else []
        parts += [f"{internal} internal error(s) (rerun with --debug)"] if internal else []
        print(f"ifrecon: {self.label}: {len(self.files) - len(self.failures)} of "
              f"{len(self.files)} {self.unit}s done; {', '.join(parts)}", file=sys.stderr)

    def status(self, ok: int = 0) -> int:
        """Exit status: 2 if any file was bad, else 1 after internal errors, else ``ok``."""
        if any(not f.internal for f in self.failures):
            return EXIT_BAD_INPUT
        if self.failures:
            return EXIT_INTERNAL
        return ok

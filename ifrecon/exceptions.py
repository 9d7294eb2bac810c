"""Exceptions raised by ifrecon.

Every error the library raises on purpose derives from :class:`IfreconError`, so a caller can
catch one type. Input errors derive from :class:`BadInput`; the command line maps those to exit
status 2 and anything else to 1.
"""

from __future__ import annotations

from typing import Any


def plain(value: Any) -> str:
    """``value`` as a user reads it: numpy scalars and arrays as plain numbers and lists.

    ``repr(np.float64(1.5))`` is ``np.float64(1.5)`` under numpy 2; messages print ``1.5``.
    """
    item = getattr(value, "item", None)
    if callable(item) and getattr(value, "shape", None) == ():
        value = item()
    elif callable(getattr(value, "tolist", None)):
        value = value.tolist()
    return repr(value)


def _rebuild(cls: type[IfreconError], args: tuple[Any, ...], state: dict[str, Any]
             ) -> IfreconError:
    err = Exception.__new__(cls)
    err.args = args
    err.__dict__.update(state)
    return err


class IfreconError(Exception):
    """Root of every error raised by ifrecon."""

    def __reduce__(self) -> tuple[Any, ...]:
        # Subclasses take their data as constructor arguments but pass Exception only the
        # message, so the default pickling (cls(*args)) fails: an error raised in a worker
        # process would then break the pool instead of reaching the user as its message.
        return _rebuild, (type(self), self.args, self.__dict__)


class BadInput(IfreconError):
    """The user's input (a file, an array, a parameter) is not what ifrecon expects."""


class BadDemonstration(BadInput):
    """A demonstration field holds a value it must not.

    Attributes:
        field: Name of the offending field (``"time"``, ``"orientation"``, a CSV column...).
        row: 0-based sample index of the first bad row, or ``None`` when the whole field is bad.
        found: What was found, in words.
        expected: What was expected, in words.
        source: File (or other origin) the demonstration came from, if known.
        line: 1-based line of the file that holds ``row``, when the source is a CSV file.
    """

    def __init__(
        self,
        field: str,
        row: int | None,
        found: str,
        expected: str,
        source: str | None = None,
        line: int | None = None,
    ) -> None:
        self.field = field
        self.row = row
        self.found = found
        self.expected = expected
        self.source = source
        self.line = line
        super().__init__(self._message())

    def _message(self) -> str:
        where = f"{self.source}: " if self.source else ""
        at = ""
        if self.row is not None:
            at = f" row {self.row}"
            if self.line is not None:
                at += f" (line {self.line})"
        return f"{where}field '{self.field}'{at}: found {self.found}; expected {self.expected}"

    def located(self, source: str | None, line: int | None = None) -> BadDemonstration:
        """Return a copy of this error that names the file (and line) it came from."""
        return BadDemonstration(
            self.field, self.row, self.found, self.expected, source or self.source, line
        )


class UnknownInterface(BadInput):
    """An interface name that is neither built in nor a readable TOML file."""

    def __init__(self, name: str, available: list[str], where: str = "") -> None:
        self.name = name
        self.available = available
        self.where = where
        super().__init__(
            f"unknown interface {name!r}{f' ({where})' if where else ''}: give one of "
            f"{', '.join(available)} or the path of an interface TOML file"
        )


class BadInterfaceFile(BadInput):
    """An interface TOML file that cannot be read or does not follow the documented format."""

    def __init__(self, path: str, problem: str) -> None:
        self.path = path
        self.problem = problem
        super().__init__(f"{path}: {problem}")


class BadParameter(BadInput):
    """A reconstruction, filter or metric parameter outside its valid range."""

    def __init__(self, name: str, value: object, expected: str) -> None:
        self.name = name
        self.value = value
        self.expected = expected
        super().__init__(f"parameter {name}={plain(value)}: expected {expected}")


class RobotNotFound(BadInput):
    """A robot name that is neither shipped, nor in example-robot-data, nor a TOML file."""

    def __init__(self, name: str, available: list[str]) -> None:
        self.name = name
        self.available = available
        super().__init__(
            f"unknown robot {name!r}. Available robots: {', '.join(available)}; "
            "or give the path of a robot TOML file"
        )


class FrameNotFound(BadInput):
    """A frame name the robot model does not have."""

    def __init__(self, frame: str, robot: str, available: list[str]) -> None:
        self.frame = frame
        self.robot = robot
        self.available = available
        super().__init__(
            f"robot {robot!r} has no frame {frame!r}. Available frames: {', '.join(available)}"
        )


class BadRobotConfig(BadInput):
    """A robot TOML file that does not follow the documented format."""

    def __init__(self, path: str, problem: str) -> None:
        self.path = path
        self.problem = problem
        super().__init__(f"{path}: {problem}")


class BadPolicyFile(BadInput):
    """A file that is not a policy ``ifrecon train`` wrote (or not one this version reads)."""

    def __init__(self, path: object, found: str) -> None:
        self.path = path
        super().__init__(f"{path}: {found}; expected a policy file written by `ifrecon train` "
                         "(ifrecon.learn.policy_file.save_policy)")


class MissingDependency(IfreconError):
    """An optional dependency a feature needs is not installed."""

    def __init__(self, feature: str, extra: str) -> None:
        super().__init__(
            f"{feature} needs the optional dependencies of ifrecon[{extra}]: "
            f"install them with `pip install 'ifrecon[{extra}]'`"
        )


class OutputRefused(BadInput):
    """An output path ifrecon will not write: it would destroy or land on something.

    Raised before any work starts when the output is an input (or lies inside an input folder
    being read, or holds an input), exists without ``overwrite``/``--force``, or exists but was
    not written by ifrecon.

    Attributes:
        path: The output path.
        problem: What is wrong with it and how to proceed.
    """

    def __init__(self, path: object, problem: str) -> None:
        self.path = path
        self.problem = problem
        super().__init__(f"{path}: {problem}")


class OutputFailed(BadInput):
    """Writing an output failed for a reason of the place it goes.

    Permissions, a full disk, a read-only mount: the user's to fix, so exit 2 rather than an
    internal error.
    """

    def __init__(self, path: object, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f"{path}: cannot write here ({reason})")


class RetimingFailed(IfreconError):
    """No timing of a joint path within the arm's limits was found (or passed its checks).

    Attributes:
        source: The demonstration's source.
        reason: What failed.
    """

    def __init__(self, source: object, reason: str) -> None:
        self.source = source
        self.reason = reason
        super().__init__(f"{source or 'demonstration'}: cannot retime: {reason}")


class WorkerLost(IfreconError):
    """A worker process ended (killed from outside, out of memory) before answering its job.

    Attributes:
        job: The job's index in the batch.
        exitcode: The process's exit status (negative: the signal that ended it).
    """

    def __init__(self, job: int, exitcode: int | None) -> None:
        self.job = job
        self.exitcode = exitcode
        super().__init__(f"a worker process ended ({self.how}) while it ran job {job} of "
                         "the batch")

    @property
    def how(self) -> str:
        """How the process ended: ``"signal 9"``, ``"exit status 1"``."""
        code = self.exitcode
        return f"signal {-code}" if code is not None and code < 0 else f"exit status {code}"


class ServiceError(IfreconError):
    """An ifrecon server answered with an error, or could not be reached (the client's).

    Attributes:
        status: The HTTP status (None when the server could not be reached).
        detail: The server's message.
    """

    def __init__(self, status: int | None, detail: str) -> None:
        self.status = status
        self.detail = detail
        super().__init__(detail if status is None else f"server: {detail} (HTTP {status})")


class RequestRefused(ServiceError, BadInput):
    """The server refused the request as bad (HTTP 4xx): the input is to fix, as a 422 says."""


class ServiceTimedOut(ServiceError):
    """The server stopped the request at its time limit (HTTP 504), or a wait ran out."""

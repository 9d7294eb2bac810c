"""What reading untrusted text can raise, so every reader turns it into a bad-input message.

``json`` and ``tomllib`` raise more than their decode errors: a number of more than 4300
digits is a plain ``ValueError`` and deep nesting a ``RecursionError``; a path with a NUL
byte is a ``ValueError`` and one with a component over 255 bytes an ``OSError``, even from
``Path.is_file()``.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from ifrecon.exceptions import BadInput

PARSE_ERRORS: tuple[type[Exception], ...] = (ValueError, RecursionError)
"""Everything ``json.loads`` and ``tomllib.loads`` raise on hostile text (their decode errors
are ``ValueError`` subclasses)."""

READ_ERRORS: tuple[type[Exception], ...] = (OSError, UnicodeDecodeError, ValueError,
                                            RecursionError)
"""Everything reading and parsing an untrusted text file can raise (a missing or unreadable
file, bytes that are not UTF-8, and :data:`PARSE_ERRORS`)."""

PATH_ERRORS: tuple[type[Exception], ...] = (OSError, ValueError)
"""Everything a path operation raises on a hostile name (too long, a NUL byte)."""


def is_file(path: str | Path) -> bool:
    """True when ``path`` names a readable-looking regular file; False for any bad name."""
    try:
        return Path(path).is_file()
    except PATH_ERRORS:
        return False


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """A TOML file's table, or BadInput naming the file and what is wrong with it.

    ``what`` says what the file should be (``"a TOML topic map"``), for the message.
    """
    source = str(path)
    try:
        raw = Path(path).read_bytes()
    except PATH_ERRORS as err:
        raise BadInput(f"{source}: cannot be read ({err}); expected {what}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise BadInput(f"{source}: not UTF-8 text ({err}); expected {what}") from None
    try:
        return tomllib.loads(text)
    except PARSE_ERRORS as err:
        raise BadInput(f"{source}: not valid TOML ({type(err).__name__}: {err}); expected "
                       f"{what}") from None

"""Every format ifrecon reads, in one place: what each is, how it is recognised, what it needs.

The command line's help and its messages read :data:`READERS` (the writers are
:data:`ifrecon.io.exports.EXPORTERS` and :func:`ifrecon.io.save`): a bag or a dataset given
without its map is named as what it is, with the option it needs.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ifrecon.io.bag_format import is_bag
from ifrecon.io.lerobot_dataset import is_lerobot_dataset


@dataclass(frozen=True)
class Reader:
    """One input format.

    Attributes:
        name: Its name.
        description: What it is, for ``--help``.
        option: The option that gives its map (``--topics``, ``--features``), or None.
        module: The module that reads it.
        detect: Whether a path is of this format.
    """

    name: str
    description: str
    option: str | None
    module: str
    detect: Callable[[Path], bool]


def _suffix(*suffixes: str) -> Callable[[Path], bool]:
    return lambda p: p.suffix.lower() in suffixes


READERS: dict[str, Reader] = {
    "csv": Reader("csv", "a demonstration CSV file (.csv)", None, "ifrecon.io.csv_format",
                  _suffix(".csv")),
    "npz": Reader("npz", "a demonstration NumPy archive (.npz)", None,
                  "ifrecon.io.npz_format", _suffix(".npz")),
    "ros-bag": Reader("ros-bag", "a ROS 1 .bag, a ROS 2 bag folder (sqlite3 or MCAP) or a "
                      ".db3/.mcap file", "--topics", "ifrecon.io.bag_format", is_bag),
    "lerobot": Reader("lerobot", "a LeRobot v3 dataset folder (meta/info.json)",
                      "--features", "ifrecon.io.lerobot_dataset", is_lerobot_dataset),
}
"""The input formats, in the order they are tried."""


def reader_of(path: str | Path) -> Reader | None:
    """The format of ``path``, or None when it is none of :data:`READERS`."""
    p = Path(path)
    for reader in READERS.values():
        try:
            if reader.detect(p):
                return reader
        except (OSError, ValueError):
            continue
    return None


def inputs_help() -> str:
    """One line for ``--help``: the inputs and the option each needs."""
    return "; ".join(r.description + (f" (with {r.option} MAP.toml)" if r.option else "")
                     for r in READERS.values())


__all__ = ["READERS", "Reader", "inputs_help", "reader_of"]

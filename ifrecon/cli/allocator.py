"""How a command's process allocates: large freed blocks go back to the system at once.

A command is one process that reads a file, holds its arrays while it works and writes the
result, so its peak memory is what users see (`/usr/bin/time`, a cluster's memory limit).
Two allocators would keep freed memory for reuse instead of handing it back:

* Arrow (the CSV reader and writer) allocates from its own pool, which keeps ≈ 20 MB an hour
  of 100 Hz data cached in its worker threads (measured by ``tools/bench_io.py``): the
  process uses the system allocator instead (``ARROW_DEFAULT_MEMORY_POOL=system``).
* glibc's ``malloc`` serves blocks above its mmap threshold (128 KiB) with ``mmap`` and
  returns them on ``free``, but raises the threshold to the size of each such block freed (up
  to 32 MiB), after which blocks of that size come from the heap and stay resident when freed:
  the arrays of an hour (2.9 MB a column) land in the heap, fragment it and raise the peak.
  The threshold is fixed at 128 KiB (``mallopt(M_MMAP_THRESHOLD)``, glibc's documented
  interface, which also turns the raising off). ``ifrecon check --robot xarm7`` of an hour:
  peak 207–208 MB in three runs against 213–225 MB without (``/usr/bin/time``, busy
  machine).

A user's own ``ARROW_DEFAULT_MEMORY_POOL`` or ``MALLOC_MMAP_THRESHOLD_`` wins; on a C library
without ``mallopt`` (musl, macOS) nothing changes. Only the console script does this: a
program that imports ifrecon keeps its own allocator settings.
"""

from __future__ import annotations

import ctypes
import os
import sys

M_MMAP_THRESHOLD = -3
"""glibc's ``mallopt`` parameter number for the mmap threshold (``<malloc.h>``)."""

MMAP_THRESHOLD = 128 * 1024
"""Blocks of at least this many bytes are mmapped and returned on free [bytes]."""


def hand_back_large_blocks() -> bool:
    """Set this process's allocators to return large freed blocks; True if glibc's was set."""
    os.environ.setdefault("ARROW_DEFAULT_MEMORY_POOL", "system")
    if not sys.platform.startswith("linux") or "MALLOC_MMAP_THRESHOLD_" in os.environ:
        return False
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):  # not glibc
        return False
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    return bool(mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD))

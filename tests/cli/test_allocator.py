"""The console script's allocator settings: large freed blocks go back to the system."""

import os
import subprocess
import sys

import pytest

# frees a 3 MB array, allocates and fills another, then frees it: how much of it [kB] left
# the process's resident anonymous memory
PROGRAM = """
import sys
import numpy as np
def anon():
    for line in open("/proc/self/status"):
        if line.startswith("RssAnon:"):
            return int(line.split()[1])
if sys.argv[1] == "set":
    from ifrecon.cli.allocator import hand_back_large_blocks
    print(hand_back_large_blocks())
a = np.ones(375_000)
del a
b = np.ones(375_000)
held = anon()
del b
print(held - anon())
"""


def _returned_kb(mode, **env):
    out = subprocess.run([sys.executable, "-c", PROGRAM, mode], capture_output=True, text=True,
                         check=True, env={k: v for k, v in os.environ.items()
                                          if k != "MALLOC_MMAP_THRESHOLD_"} | env)
    return out.stdout.split()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt, /proc")
def test_a_large_block_freed_after_another_goes_back_to_the_system():
    set_, returned = _returned_kb("set")
    if set_ != "True":
        pytest.skip("the C library has no mallopt (not glibc)")
    assert int(returned) >= 2800  # the 3 MB array's pages, at once
    # glibc left alone raises its mmap threshold at the first free: the second array comes
    # from the heap and stays resident when freed (why the console script sets it)
    assert int(_returned_kb("unset")[0]) < 500


def test_a_users_own_threshold_is_left_alone():
    set_, _ = _returned_kb("set", MALLOC_MMAP_THRESHOLD_="1048576")
    assert set_ == "False"

"""A simulated pick-and-place demonstration exported through the command line."""

from pathlib import Path

import pytest


def simulated_export(tmp_path: Path, fmt: str, name: str) -> tuple[Path, Path]:
    """``ifrecon simulate`` one pick-and-place demo, then ``ifrecon export --format fmt``:
    (the simulated folder, the export at ``tmp_path / name``)."""
    pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")
    from ifrecon.cli import main

    sims, out = tmp_path / "sims", tmp_path / name
    assert main(["simulate", "--task", "pick-and-place", "-n", "1", "-o", str(sims),
                 "--json"]) == 0
    assert main(["export", str(sims), "--format", fmt, "-o", str(out)]) == 0
    return sims, out

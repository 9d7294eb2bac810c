"""A simulated pick-and-place demonstration exported through the command line."""

from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def simulated_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``ifrecon simulate`` of one pick-and-place demo, once for the session (seeded: every
    test would simulate the same files); tests read it, none writes into it."""
    pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")
    from ifrecon.cli import main

    sims = tmp_path_factory.mktemp("simulated") / "sims"
    assert main(["simulate", "--task", "pick-and-place", "-n", "1", "-o", str(sims),
                 "--json"]) == 0
    return sims


def simulated_export(sims: Path, tmp_path: Path, fmt: str, name: str) -> Path:
    """``ifrecon export --format fmt`` of the simulated folder ``sims`` to ``tmp_path / name``."""
    from ifrecon.cli import main

    out = tmp_path / name
    assert main(["export", str(sims), "--format", fmt, "-o", str(out)]) == 0
    return out

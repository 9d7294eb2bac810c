"""Fixtures shared by the command tests."""

import pytest

from ifrecon import save


@pytest.fixture
def demo_csv(tmp_path, pick_place):
    f = tmp_path / "in" / "pp.csv"
    save(pick_place, f)
    return f

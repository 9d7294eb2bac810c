"""Fixtures shared by the learn tests (and the export tests in tests/io): simulated demos."""

import pytest

from ifrecon import save


@pytest.fixture(scope="session")
def demos():
    pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")
    from ifrecon.sim.simulate import run_protocol

    return [a.demo for a in run_protocol("cut-food", "sip-puff", "xarm7", seed=2,
                                         successes=3).successes]


@pytest.fixture
def demo_folder(tmp_path, demos):
    folder = tmp_path / "in"
    for k, d in enumerate(demos):
        save(d, folder / f"d{k}.csv")
    return folder


@pytest.fixture(scope="session")
def dataset(demos):
    from ifrecon.learn.dataset import prepare_dataset

    return prepare_dataset(demos, robot="xarm7", lift="kinematic", task="cut food")

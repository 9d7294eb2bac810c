"""Shared fixtures: demonstrations built in code."""

from __future__ import annotations

import numpy as np
import pytest

from ifrecon import Demonstration
from ifrecon.sim.synthetic import PICK_AND_PLACE, PLACE_OBSTACLE, staircase


def simple_demo(n: int = 5, **changes: object) -> Demonstration:
    """A tiny valid sip/puff demonstration moving along x in mode 1."""
    fields: dict[str, object] = dict(
        time=np.arange(n) * 0.01,
        position=np.c_[np.arange(n) * 0.001, np.zeros(n), np.full(n, 0.3)],
        orientation=np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)),
        gripper=np.zeros(n),
        mode=np.ones(n, dtype=int),
        interface="sip-puff",
    )
    fields.update(changes)
    return Demonstration(**fields)  # type: ignore[arg-type]


@pytest.fixture(scope="session")
def pick_place() -> Demonstration:
    return staircase(PICK_AND_PLACE, "sip-puff", obstacles=[PLACE_OBSTACLE])


@pytest.fixture(scope="session")
def lifted_stir():
    """A simulated stir demo (sip/puff, seed 0) lifted on the xArm7, once for the session
    (needs the robots extra); tests read it."""
    pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")
    from ifrecon import reconstruct
    from ifrecon.robot.model import load_robot
    from tests.helpers import simulated

    return reconstruct(simulated("stir", "sip-puff", "xarm7", 0)[0], robot=load_robot("xarm7"))


@pytest.fixture(scope="session")
def xarm():
    """The shipped xArm7 (needs the robots extra)."""
    pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")
    from ifrecon.robot.model import load_robot

    return load_robot("xarm7")


@pytest.fixture(scope="session")
def jaco():
    """The shipped Gen2 Jaco 7-DoF (needs the robots extra)."""
    pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")
    from ifrecon.robot.model import load_robot

    return load_robot("jaco2")


@pytest.fixture(scope="session")
def ray_local():
    """A local Ray instance of 2 CPUs for the session (needs the cluster extra).

    Skipped, saying why, only when Ray is not installed or cannot start on this machine.
    """
    ray = pytest.importorskip("ray", reason="the cluster extra (ray) is not installed")
    try:
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
                 logging_level="ERROR")
    except Exception as err:  # pragma: no cover - depends on the machine
        pytest.skip(f"a local Ray instance cannot start here: {type(err).__name__}: {err}")
    yield ray
    ray.shutdown()


@pytest.fixture
def two_demos_folder(tmp_path):
    """A folder ``in/`` of two small demonstrations: a.csv (300 samples), b.csv (200)."""
    from ifrecon import save

    folder = tmp_path / "in"
    save(simple_demo(300), folder / "a.csv")
    save(simple_demo(200), folder / "b.csv")
    return folder


@pytest.fixture
def reachable(tmp_path, xarm):
    """Two feasible demonstrations, a.csv and b.csv (a joint-0 sweep and back)."""
    from ifrecon import save
    from tests.kinematics_helpers import demo_from_joints

    path = np.tile(xarm.home, (50, 1))
    path[:, 0] = np.linspace(0, 0.2, 50)
    folder = tmp_path / "in"
    save(demo_from_joints(xarm, path), folder / "a.csv")
    save(demo_from_joints(xarm, path[::-1].copy()), folder / "b.csv")
    return folder

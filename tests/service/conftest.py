"""The service's tests need its extra; one shared server for those that change nothing."""

import pytest

pytest.importorskip("httpx")
pytest.importorskip("fastapi")
pytest.importorskip("uvicorn")

from tests.service.serving import Server  # after the skips: it imports httpx


@pytest.fixture(scope="session")
def served():
    """One server for the tests that change nothing on it: a token, bodies up to 1 MB."""
    server = Server("--max-body-mb", "1")
    yield server
    server.stop()


@pytest.fixture(scope="session")
def server(served):
    return served.client


@pytest.fixture(scope="session")
def data(tmp_path_factory, xarm):
    """A --data-dir: demos/ (the two examples and a malformed file), long/ (3 x 25 min)."""
    import shutil

    from ifrecon.examples import example_paths
    from ifrecon.io import save
    from tests.service.serving import sway

    root = tmp_path_factory.mktemp("data").resolve()
    demos = root / "demos"
    demos.mkdir()
    for path in example_paths():  # sip/puff and joystick pick-and-place
        shutil.copy(path, demos / path.name)
    (demos / "zz_malformed.csv").write_text(MALFORMED)
    long = root / "long"
    long.mkdir()
    for k in range(3):  # seconds of work a file
        save(sway(xarm, 150_000), long / f"long_{k}.npz")
    return root


MALFORMED = "time,x,y,z,qx,qy,qz,qw,gripper,mode\n0,0.3,0,0.3,1,0,0,0,0,1\n0.01,0.3,0\n"


@pytest.fixture(scope="session")
def jobs(data):
    """A server with --data-dir and a time limit of 1 s (a test restarts it)."""
    server = Server("--data-dir", str(data), "--time-limit", "1", "--max-body-mb", "64")
    yield server
    server.stop()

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

"""Shared test setup: matplotlib draws off-screen (Agg), no display needed; the web app's test client."""

import matplotlib
import pytest

matplotlib.use("Agg")


@pytest.fixture(scope="module")
def client():
    """The web app behind FastAPI's TestClient, one per test module; a server exception is a 500, not a raise."""
    from fastapi.testclient import TestClient

    from swingdrive.web.app import create_app

    with TestClient(create_app(), raise_server_exceptions=False) as c:
        yield c


@pytest.fixture(scope="module")
def defaults(client):
    """The page's defaults (``GET /api/defaults``): the design, errors and tolerances as the form shows them."""
    return client.get("/api/defaults").json()

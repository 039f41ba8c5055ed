"""Fixtures for the console: a fresh data folder, its settings, a client with the lifespan run."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from server.api import create_app
from server.settings import Settings
from tests.support.postgres import PostgresServer

TERMINAL = {"finished", "aborted", "fault", "interrupted", "failed"}


@pytest.fixture(scope="session")
def postgres() -> Iterator[PostgresServer]:
    """One real PostgreSQL server for the session (a fresh database per test)."""
    server = PostgresServer().start()
    try:
        yield server
    finally:
        server.stop()


@pytest.fixture(params=["sqlite", "postgresql"])
def database_url(request: pytest.FixtureRequest, tmp_path: Path) -> str:
    """Every storage and API test runs on the embedded SQLite file and on PostgreSQL."""
    if request.param == "sqlite":
        return f"sqlite:///{tmp_path / 'data' / 'hexatest.db'}"
    server: PostgresServer = request.getfixturevalue("postgres")
    return server.database()


@pytest.fixture
def settings(tmp_path: Path, database_url: str) -> Settings:
    return Settings(
        data_dir=tmp_path / "data",
        database_url=database_url,
        default_pacing="fast",
        station="test-station",
        viser_enabled=False,  # the 3-D view has its own tests (tests/web)
    )


@pytest.fixture
def client(settings: Settings) -> Iterator[TestClient]:
    with TestClient(create_app(settings)) as c:
        yield c


def wait_for_end(client: TestClient, run_id: int, timeout_s: float = 120.0) -> dict[str, Any]:
    """Poll a run until it ends; fail the test with its last state if it does not."""
    deadline = time.monotonic() + timeout_s
    run: dict[str, Any] = {}
    while time.monotonic() < deadline:
        run = client.get(f"/api/runs/{run_id}").json()
        if run["state"] in TERMINAL:
            return run
        time.sleep(0.2)
    raise AssertionError(f"run {run_id} did not end in {timeout_s} s: {run.get('state')}")


def wait_for_state(client: TestClient, run_id: int, state: str, timeout_s: float = 60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if client.get(f"/api/runs/{run_id}").json()["state"] == state:
            return
        time.sleep(0.05)
    raise AssertionError(f"run {run_id} never reached {state}")

"""Fixtures for the console: a fresh data folder, its settings, a client with the lifespan run."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from server.api import create_app
from server.auth import Role
from server.services import users as user_service
from server.settings import Settings
from server.store import users as user_store
from tests.support.console import host_stall_tolerant_environment
from tests.support.postgres import PostgresServer

TERMINAL = {"finished", "aborted", "fault", "tripped", "interrupted", "failed"}
PASSWORD = "correct horse battery"
ROLES = ("viewer", "operator", "engineer", "admin")


@pytest.fixture(scope="session", autouse=True)
def _host_stall_tolerant_watchdog(tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    """Every console these tests start (in process or as ``hexatest serve``) runs with the
    deadline watchdog at 2 s instead of 50 ms: they watch the console over paced runs, and on
    this shared VM a 50 ms stall rightly stopped them (CI, stop 13: three live-stream runs
    tripped, the crash test's run ended before 3 s). No server test is about the watchdog; its
    reaction is tested in tests/engine with the shipped threshold."""
    with host_stall_tolerant_environment(tmp_path_factory.mktemp("limits")):
        yield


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


def add_user(app: Any, username: str, role: str, password: str = PASSWORD) -> None:
    """A user straight in the console's database (idempotent: consoles may share one)."""
    with app.state.console.sessions() as s:
        if user_store.by_name(s, username) is None:
            user_service.create_user(s, username, password, Role(role), actor="tests")
            s.commit()


def log_in(c: TestClient, username: str, password: str = PASSWORD) -> TestClient:
    """Log ``c`` in: every later request carries the token."""
    r = c.post("/api/auth/login", json={"username": username, "password": password})
    assert r.status_code == 200, r.text
    c.headers["Authorization"] = f"Bearer {r.json()['access_token']}"
    return c


@contextmanager
def admin_client(settings: Settings) -> Iterator[TestClient]:
    """A started console and a client logged in as its admin."""
    with TestClient(create_app(settings)) as c:
        add_user(c.app, "admin", "admin")
        yield log_in(c, "admin")


@pytest.fixture
def client(settings: Settings) -> Iterator[TestClient]:
    """The console, and a client logged in as admin (``as_role`` gives the other roles)."""
    with admin_client(settings) as c:
        yield c


@pytest.fixture
def as_role(client: TestClient) -> Callable[[str], TestClient]:
    """A client of the same console logged in as a user of the given role (or none: "anon")."""
    made: dict[str, TestClient] = {}

    def make(role: str) -> TestClient:
        if role not in made:
            c = TestClient(client.app)  # the lifespan already runs under ``client``
            if role != "anon":
                add_user(client.app, role, role)
                log_in(c, role)
            made[role] = c
        return made[role]

    return make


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

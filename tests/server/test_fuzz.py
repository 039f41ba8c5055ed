"""Schemathesis against the console's OpenAPI spec: no request, however odd, gets a 5xx.

Every operation (bar the live streams, which never end by design) gets generated requests —
valid ones and ones that break the schema — sent in-process to the app, logged in as admin, on
SQLite and on PostgreSQL. Bounded: a few dozen examples an operation, no shrinking past a cap.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import schemathesis
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, Phase, settings
from schemathesis.checks import not_a_server_error

from server.api import create_app
from server.settings import Settings
from server.store import users as user_store

from .conftest import admin_client

EXAMPLES = 25  # per operation and database: ~37 operations, ~1 min in all on the 2-core machine

# The spec needs no running console (the lifespan is not started here). schemathesis's
# fixture-based loader relies on a pytest internal that pytest 9 removed, hence module level.
schema = schemathesis.openapi.from_dict(
    create_app(Settings(data_dir=Path("/nonexistent"))).openapi()
).exclude(path_regex=r"^/api/live$")  # Server-Sent Events: an endless stream (auth: test_auth)


@pytest.fixture(scope="module", params=["sqlite", "postgresql"])
def fuzzed(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[TestClient]:
    """One console per database for the whole module, logged in as admin."""
    tmp = tmp_path_factory.mktemp("fuzz")
    url = (
        f"sqlite:///{tmp / 'data' / 'hexatest.db'}"
        if request.param == "sqlite"
        else request.getfixturevalue("postgres").database()
    )
    fuzz_settings = Settings(
        data_dir=tmp / "data",
        database_url=url,
        default_pacing="fast",
        station="fuzz-station",
        viser_enabled=False,
        export_rate_per_min=100_000,  # the fuzzer downloads far more than a person
    )
    with admin_client(fuzz_settings) as c:
        yield c


def _fresh_token(client: TestClient) -> str:
    """Another login token of the admin (issued directly: logins are rate-limited)."""
    with client.app.state.console.sessions() as s:
        admin = user_store.by_name(s, "admin")
        assert admin is not None
        uid = admin.id
    return client.app.state.gate.issuer.issue(user_id=uid, username="admin")[0]


def _send(client: TestClient, case: Any) -> Any:
    kw = case.as_transport_kwargs(base_url="http://testserver")
    headers = {k: v for k, v in kw.pop("headers").items() if k.lower() != "x-api-key"}
    headers["Authorization"] = client.headers["Authorization"]  # admin: past the role checks
    if kw["url"].endswith("/api/auth/logout"):  # logout revokes its token: spend a fresh one
        headers["Authorization"] = f"Bearer {_fresh_token(client)}"
    body = {}
    if "json" in kw:
        body["json"] = kw.pop("json")
    if "data" in kw:
        data = kw.pop("data")
        body["content" if isinstance(data, (bytes, str)) else "data"] = data
    return client.request(kw["method"], kw["url"], params=kw.get("params"), headers=headers, **body)


@schema.parametrize()
@settings(
    max_examples=EXAMPLES,
    deadline=None,  # a PDF report takes a while; the bound is the example count
    phases=[Phase.explicit, Phase.generate, Phase.target],
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
def test_no_server_errors(case: Any, fuzzed: TestClient) -> None:
    response = _send(fuzzed, case)
    assert response.status_code < 500, f"{case.method} {case.formatted_path}: {response.text}"
    case.validate_response(response, checks=[not_a_server_error])

"""Every operation of the OpenAPI spec, with no token and as each role, against the policy.

POLICY names the least role of every operation (or "public"); an operation missing from it
fails the test, so a new route must declare who may call it. Expected answers:
    no identity, role needed      401
    a role below the one needed   403
    the role or above             anything but 401 / 403 (2xx, or 404 / 409 / 422 for the
                                  placeholder ids and bodies used here)
"""

from __future__ import annotations

import re

import pytest
from fastapi.testclient import TestClient

from .conftest import ROLES

VIEWER, OPERATOR, ENGINEER, ADMIN = ROLES
POLICY: dict[tuple[str, str], str] = {
    # public: the console's liveness and the login itself (the page and /static too)
    ("GET", "/api/health"): "public",
    ("GET", "/api/ready"): "public",  # readiness probe (orchestrators send no token)
    ("GET", "/metrics"): "public",  # Prometheus scrapes without a token (LAN only)
    ("POST", "/api/auth/login"): "public",
    ("GET", "/api/auth/me"): VIEWER,
    ("POST", "/api/auth/logout"): VIEWER,
    # reads: at least viewer
    ("GET", "/api/machine"): VIEWER,
    ("GET", "/api/viz"): VIEWER,
    ("GET", "/api/live"): VIEWER,
    ("GET", "/api/profiles"): VIEWER,
    ("GET", "/api/profiles/schema"): VIEWER,
    ("GET", "/api/profiles/{name}"): VIEWER,
    ("GET", "/api/profiles/{name}/versions"): VIEWER,
    ("GET", "/api/profiles/{name}/versions/{version}"): VIEWER,
    ("GET", "/api/specimens"): VIEWER,
    ("GET", "/api/specimens/models"): VIEWER,
    ("GET", "/api/specimens/{specimen_id}"): VIEWER,
    ("GET", "/api/runs"): VIEWER,
    ("GET", "/api/runs/{run_id}"): VIEWER,
    ("GET", "/api/runs/{run_id}/events"): VIEWER,
    ("GET", "/api/runs/{run_id}/cycles"): VIEWER,
    ("GET", "/api/runs/{run_id}/audit"): VIEWER,
    ("GET", "/api/runs/{run_id}/data"): VIEWER,  # rate-limited per user
    ("GET", "/api/runs/{run_id}/report"): VIEWER,  # rate-limited per user
    # operator: runs and specimens; stop and abort are never rate-limited
    ("POST", "/api/runs"): OPERATOR,
    ("POST", "/api/runs/{run_id}/start"): OPERATOR,
    ("POST", "/api/runs/{run_id}/reset"): OPERATOR,  # a limit override: needs a reason
    ("POST", "/api/runs/{run_id}/recover"): OPERATOR,  # from a checkpoint: needs a reason
    ("POST", "/api/runs/{run_id}/{command}"): OPERATOR,
    ("POST", "/api/specimens"): OPERATOR,
    # engineer: profiles, run limits, API keys, the audit trail
    ("POST", "/api/profiles"): ENGINEER,
    ("PUT", "/api/profiles/{name}"): ENGINEER,
    ("DELETE", "/api/profiles/{name}"): ENGINEER,
    ("PUT", "/api/runs/{run_id}/limits"): ENGINEER,  # before the run starts; needs a reason
    ("POST", "/api/keys"): ENGINEER,
    ("GET", "/api/keys"): ENGINEER,
    ("DELETE", "/api/keys/{key_id}"): ENGINEER,
    ("GET", "/api/audit"): ENGINEER,
    # admin: users
    ("GET", "/api/users"): ADMIN,
    ("POST", "/api/users"): ADMIN,
    ("GET", "/api/users/{username}"): ADMIN,
    ("PATCH", "/api/users/{username}"): ADMIN,
}
PLACEHOLDERS = {"command": "stop", "name": "no-such-profile", "username": "no-such-user"}
QUERIES = {"/api/live": {"run_id": 424242}}  # a run that does not exist: the stream ends at once
METHODS = ("get", "post", "put", "patch", "delete")


def _operations(client: TestClient) -> list[tuple[str, str]]:
    """Every operation, logout last (it revokes the token the walk uses)."""
    spec = client.app.openapi()
    ops = [(m.upper(), p) for p, item in spec["paths"].items() for m in item if m in METHODS]
    return sorted(ops, key=lambda op: op == ("POST", "/api/auth/logout"))


def _url(path: str) -> str:
    return re.sub(r"\{(\w+)\}", lambda m: PLACEHOLDERS.get(m.group(1), "424242"), path)


def _call(c: TestClient, method: str, path: str) -> int:
    kw = {"json": {}} if method in ("POST", "PUT", "PATCH") else {}
    return c.request(method, _url(path), params=QUERIES.get(path), **kw).status_code


def test_every_operation_has_a_policy(client: TestClient) -> None:
    ops = set(_operations(client))
    assert ops - set(POLICY) == set(), "declare who may call these routes in POLICY"
    assert set(POLICY) - ops == set(), "POLICY names routes that no longer exist"


@pytest.mark.parametrize("who", ["anon", *ROLES])
def test_role_matrix(client: TestClient, as_role, who: str) -> None:
    c = as_role(who)
    wrong = []
    for method, path in _operations(client):
        needed = POLICY[(method, path)]
        code = _call(c, method, path)
        if needed == "public" or (who != "anon" and ROLES.index(who) >= ROLES.index(needed)):
            ok = code not in (401, 403) and code < 500
        else:
            ok = code == (401 if who == "anon" else 403)
        if not ok:
            wrong.append(f"{method} {path}: {code} (needs {needed})")
    assert not wrong, f"as {who}: " + "; ".join(wrong)

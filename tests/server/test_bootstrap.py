"""First start: a console without users makes an admin with a one-time password file."""

from __future__ import annotations

import stat

from fastapi.testclient import TestClient

from server.api import create_app
from server.auth_cli import bootstrap_admin
from server.settings import Settings


def test_first_start_makes_one_admin_with_a_private_password_file(settings: Settings) -> None:
    path = bootstrap_admin(settings)
    assert path is not None and path.exists()
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    password = path.read_text().strip()
    assert len(password) >= 16
    assert bootstrap_admin(settings) is None  # users exist: nothing more is made
    with TestClient(create_app(settings)) as c:
        r = c.post("/api/auth/login", json={"username": "admin", "password": password})
        assert r.status_code == 200, r.text
        assert r.json()["user"]["role"] == "admin"
        assert c.get("/api/runs").status_code == 401  # and nothing is open without a login

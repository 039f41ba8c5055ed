"""Login, tokens, API keys, roles, rate limits, WebSocket and SSE admission, the audit trail."""

from __future__ import annotations

import io
import time
from datetime import UTC, datetime, timedelta
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from server.api import create_app
from server.auth import TokenIssuer
from server.cli import main
from server.db.models import RevokedToken
from server.settings import Settings

from .conftest import PASSWORD, add_user, log_in


def _login(c: TestClient, username: str, password: str = PASSWORD, **kw):
    return c.post("/api/auth/login", json={"username": username, "password": password}, **kw)


def _audit(client: TestClient, **params) -> list[dict]:
    return client.get("/api/audit", params=params).json()["items"]


def test_login_gives_a_short_lived_token_and_me_names_the_user(client: TestClient) -> None:
    add_user(client.app, "olga", "operator")
    anon = TestClient(client.app)
    r = _login(anon, "olga")
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["token_type"] == "bearer"
    assert 900 <= body["expires_in"] <= 3600
    assert abs(body["expires_at"] - time.time() - body["expires_in"]) < 5
    assert body["user"]["role"] == "operator"
    me = anon.get("/api/auth/me", headers={"Authorization": f"Bearer {body['access_token']}"})
    assert me.json() == {
        "username": "olga",
        "role": "operator",
        "via": "token",
        "key_prefix": "",
        "expires_at": body["expires_at"],
    }
    # an HTML / OAuth2 form works too
    form = anon.post("/api/auth/login", data={"username": "olga", "password": PASSWORD})
    assert form.status_code == 200, form.text
    assert [e["actor"] for e in _audit(client, action="login.success")][:2] == ["olga", "olga"]


def test_wrong_password_unknown_user_and_disabled_user_are_401_and_audited(
    client: TestClient,
) -> None:
    add_user(client.app, "vic", "viewer")
    anon = TestClient(client.app)
    for name, pw in (("vic", "not the password"), ("nobody", PASSWORD)):
        r = _login(anon, name, pw)
        assert r.status_code == 401
        assert r.headers["www-authenticate"] == "Bearer"
        assert r.json()["detail"]["message"] == "wrong username or password"  # same for both
    assert client.patch("/api/users/vic", json={"active": False}).status_code == 200
    assert _login(anon, "vic").status_code == 401
    failures = _audit(client, action="login.failure")
    assert [(e["actor"], e["detail"]["why"]) for e in failures] == [
        ("vic", "disabled"),
        ("nobody", "unknown user"),
        ("vic", "wrong password"),
    ]
    assert anon.get("/api/runs").status_code == 401


def test_expired_forged_and_malformed_tokens_are_refused(client: TestClient) -> None:
    gate = client.app.state.gate
    anon = TestClient(client.app)
    uid = 1  # the fixture's admin
    old, exp = gate.issuer.issue(user_id=uid, username="admin", now=time.time() - 7200)
    assert exp < time.time()
    forged, _ = TokenIssuer(b"x" * 48, 1800).issue(user_id=uid, username="admin")
    for token in (old, forged, "not-a-token", old + "x"):
        r = anon.get("/api/runs", headers={"Authorization": f"Bearer {token}"})
        assert r.status_code == 401, token
    fresh, _ = gate.issuer.issue(user_id=uid, username="admin")
    assert anon.get("/api/runs", headers={"Authorization": f"Bearer {fresh}"}).status_code == 200


def test_the_signing_secret_is_generated_once_into_the_data_folder(settings: Settings) -> None:
    path = settings.data_dir / "auth-secret"
    with TestClient(create_app(settings)) as c:
        add_user(c.app, "admin", "admin")
        token = log_in(c, "admin").headers["Authorization"]
    assert path.stat().st_mode & 0o777 == 0o600
    assert len(path.read_text().strip()) >= 32
    with TestClient(create_app(settings)) as c:  # a restart keeps the key: tokens stay valid
        assert c.get("/api/auth/me", headers={"Authorization": token}).status_code == 200


def test_api_keys_authenticate_are_scoped_listed_by_prefix_and_revocable(
    client: TestClient, as_role
) -> None:
    eng = as_role("engineer")
    r = eng.post("/api/keys", json={"name": "lab script", "role": "operator"})
    assert r.status_code == 201, r.text
    made = r.json()
    key = made["key"]
    assert key.startswith("hx_") and made["prefix"] == key[:11]
    anon = TestClient(client.app)
    for headers in ({"Authorization": f"Bearer {key}"}, {"X-API-Key": key}):
        me = anon.get("/api/auth/me", headers=headers).json()
        assert (me["username"], me["role"], me["via"]) == ("engineer", "operator", "key")
    # the key's scope is operator: it may stop runs, not edit profiles
    h = {"X-API-Key": key}
    assert anon.post("/api/runs/999/stop", headers=h).status_code == 404
    assert anon.delete("/api/profiles/six-component", headers=h).status_code == 403
    listed = eng.get("/api/keys").json()
    assert [k["prefix"] for k in listed] == [made["prefix"]]
    assert "key" not in listed[0] and listed[0]["last_used_at"] is not None
    # a key never carries more than its maker's role
    assert eng.post("/api/keys", json={"name": "x", "role": "admin"}).status_code == 403
    # an engineer sees and revokes only their own keys; the admin sees all
    own = client.post("/api/keys", json={"name": "admin's"}).json()
    assert eng.delete(f"/api/keys/{own['id']}").status_code == 404
    assert {k["id"] for k in client.get("/api/keys").json()} == {own["id"], made["id"]}
    assert eng.delete(f"/api/keys/{made['id']}").status_code == 204
    assert anon.get("/api/auth/me", headers=h).status_code == 401
    assert anon.get("/api/auth/me", headers={"X-API-Key": "hx_" + "A" * 43}).status_code == 401
    actions = [e["action"] for e in _audit(client, action="key.")]
    assert actions == ["key.revoke", "key.create", "key.create"]
    assert _audit(client, action="key.revoke")[0]["actor"] == "engineer"


def test_a_users_role_comes_from_the_database_at_each_request(client: TestClient, as_role):
    op = as_role("operator")
    assert op.get("/api/keys").status_code == 403
    assert client.patch("/api/users/operator", json={"role": "engineer"}).status_code == 200
    assert op.get("/api/keys").status_code == 200  # same token, new role
    assert client.patch("/api/users/operator", json={"active": False}).status_code == 200
    assert op.get("/api/runs").status_code == 401


def test_users_admin_routes_and_the_last_admin(client: TestClient, as_role) -> None:
    r = client.post("/api/users", json={"username": "eve", "password": "short", "role": "viewer"})
    assert r.status_code == 422
    r = client.post("/api/users", json={"username": "eve", "password": PASSWORD, "role": "viewer"})
    assert r.status_code == 201 and r.json()["role"] == "viewer"
    assert "password_hash" not in r.json()
    again = client.post("/api/users", json={"username": "eve", "password": PASSWORD})
    assert again.status_code == 409
    assert client.patch("/api/users/eve", json={"password": "a new password"}).status_code == 200
    assert _login(TestClient(client.app), "eve", "a new password").status_code == 200
    r = client.patch("/api/users/admin", json={"role": "viewer"})
    assert r.status_code == 409 and "last active admin" in r.json()["detail"]["message"]
    assert as_role("engineer").get("/api/users").status_code == 403
    changes = [e["detail"] for e in _audit(client, action="user.update", target="user:eve")]
    assert changes == [{"password": "changed"}]


def test_profile_edits_need_an_engineer_and_a_reason(client: TestClient, as_role) -> None:
    doc = client.get("/api/profiles/six-component").json()["document"]
    doc["duration_s"] = 1.25
    put = {"document": doc, "reason": ""}
    assert as_role("operator").put("/api/profiles/six-component", json=put).status_code == 403
    r = as_role("engineer").put("/api/profiles/six-component", json=put)
    assert r.status_code == 422 and r.json()["detail"]["field"] == "reason"
    put["reason"] = "shorter for the demo"
    r = as_role("engineer").put("/api/profiles/six-component", json=put)
    assert r.status_code == 200 and r.json()["version"] == 2
    entry = _audit(client, action="profile.edit")[0]
    assert (entry["actor"], entry["reason"]) == ("engineer", "shorter for the demo")


def test_login_is_rate_limited_per_address_and_per_user(client: TestClient) -> None:
    anon = TestClient(client.app)
    # the fixture's login was the first of the ten a minute this address and this user may make
    codes = [_login(anon, "admin", "wrong password").status_code for _ in range(9)]
    assert codes == [401] * 9
    r = _login(anon, "admin")  # the right password does not get past the limit either
    assert r.status_code == 429
    assert 1 <= int(r.headers["retry-after"]) <= 60
    # another address is limited by the username too
    other = TestClient(client.app, client=("10.9.8.7", 1234))
    assert _login(other, "admin").status_code == 429
    assert _login(other, "someone-else", "x" * 8).status_code == 401


def test_exports_are_rate_limited_but_stop_and_abort_never(settings: Settings) -> None:
    from .conftest import admin_client

    with admin_client(settings.model_copy(update={"export_rate_per_min": 3})) as c:
        codes = [c.get("/api/runs/999/report").status_code for _ in range(5)]
        assert codes == [404, 404, 404, 429, 429]
        assert c.get("/api/runs/999/data").status_code == 429  # one bucket per user
        for _ in range(40):
            assert c.post("/api/runs/999/stop").status_code == 404
            assert c.post("/api/runs/999/abort").status_code == 404


def test_websocket_needs_a_token_and_an_allowed_origin(settings: Settings) -> None:
    from .conftest import admin_client

    allowed = settings.model_copy(update={"ws_origins": ("http://lab-pc:8000",)})
    with admin_client(allowed) as c:
        token = c.headers["Authorization"].removeprefix("Bearer ")
        anon = TestClient(c.app)
        url = "/ws/live?run_id=424242"  # no such run: the server says done at once
        with pytest.raises(WebSocketDisconnect) as err, anon.websocket_connect(url) as ws:
            ws.receive_json()
        assert err.value.code == 1008
        for origin in ("http://testserver", "http://lab-pc:8000", None):
            headers = {"origin": origin} if origin else {}
            with anon.websocket_connect(f"{url}&token={token}", headers=headers) as ws:
                assert ws.receive_json()["type"] == "done"
        with (
            pytest.raises(WebSocketDisconnect) as err,
            anon.websocket_connect(
                f"{url}&token={token}", headers={"origin": "http://evil.example"}
            ) as ws,
        ):
            ws.receive_json()
        assert err.value.code == 1008
        # the token as a subprotocol (no token in the URL)
        with anon.websocket_connect(url, subprotocols=["hexatest", f"bearer.{token}"]) as ws:
            assert ws.accepted_subprotocol == "hexatest"
            assert ws.receive_json()["type"] == "done"


def test_sse_needs_a_viewer(client: TestClient, as_role) -> None:
    anon = TestClient(client.app)
    assert anon.get("/api/live", params={"run_id": 424242}).status_code == 401
    token = as_role("viewer").headers["Authorization"].removeprefix("Bearer ")
    with anon.stream("GET", "/api/live", params={"run_id": 424242, "token": token}) as r:
        assert r.status_code == 200
        assert any("done" in line for line in r.iter_lines())


def test_logout_revokes_the_token_on_rest_sse_and_websocket(client: TestClient) -> None:
    add_user(client.app, "lou", "operator")
    anon = TestClient(client.app)
    token = log_in(TestClient(client.app), "lou").headers["Authorization"].removeprefix("Bearer ")
    other = log_in(TestClient(client.app), "lou")  # a second login of the same user
    bearer = {"Authorization": f"Bearer {token}"}
    assert anon.get("/api/auth/me", headers=bearer).status_code == 200
    assert anon.post("/api/auth/logout", headers=bearer).status_code == 204
    r = anon.get("/api/auth/me", headers=bearer)
    assert r.status_code == 401 and "revoked" in r.json()["detail"]["message"]
    assert anon.post("/api/auth/logout", headers=bearer).status_code == 401
    assert anon.get("/api/live", params={"run_id": 424242, "token": token}).status_code == 401
    with (
        pytest.raises(WebSocketDisconnect) as err,
        anon.websocket_connect(f"/ws/live?run_id=424242&token={token}") as ws,
    ):
        ws.receive_json()
    assert err.value.code == 1008
    assert other.get("/api/auth/me").status_code == 200  # only that token ended
    logouts = _audit(client, action="logout")
    assert [(e["actor"], e["detail"]["via"]) for e in logouts] == [("lou", "token")]


def test_logout_prunes_revocations_of_expired_tokens(client: TestClient) -> None:
    gone = datetime.now(UTC) - timedelta(hours=1)
    with client.app.state.console.sessions() as s:
        s.add(RevokedToken(jti="old", user_id=1, expires_at=gone))
        s.commit()
    assert client.post("/api/auth/logout").status_code == 204
    with client.app.state.console.sessions() as s:
        assert s.get(RevokedToken, "old") is None
        assert s.query(RevokedToken).count() == 1  # the admin's token, just revoked


def test_cors_lists_origins_exactly(settings: Settings) -> None:
    pre = {"Origin": "http://other:3000", "Access-Control-Request-Method": "GET"}
    with TestClient(create_app(settings)) as c:
        r = c.options("/api/runs", headers=pre)
        assert "access-control-allow-origin" not in r.headers
    with TestClient(
        create_app(settings.model_copy(update={"cors_origins": ("http://other:3000",)}))
    ) as c:
        r = c.options("/api/runs", headers=pre)
        assert r.headers["access-control-allow-origin"] == "http://other:3000"
        r = c.options("/api/runs", headers={**pre, "Origin": "http://else:3000"})
        assert "access-control-allow-origin" not in r.headers


def test_health_and_the_page_are_public(client: TestClient) -> None:
    anon = TestClient(client.app)
    assert anon.get("/api/health").status_code == 200
    assert anon.get("/").status_code == 200
    assert anon.get("/static/js/api.js").status_code == 200


def test_create_admin_command(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    data = tmp_path / "data"
    monkeypatch.setattr("sys.stdin", io.StringIO("a long password\n"))
    assert main(["create-admin", "root", "--password-stdin", "--data-dir", str(data)]) == 0
    monkeypatch.setattr("sys.stdin", io.StringIO("short\n"))
    assert main(["create-admin", "root2", "--password-stdin", "--data-dir", str(data)]) == 2
    settings = Settings(data_dir=data, viser_enabled=False)
    with TestClient(create_app(settings)) as c:
        r = _login(c, "root", "a long password")
        assert r.status_code == 200 and r.json()["user"]["role"] == "admin"
        log_in(c, "root", "a long password")
        assert [e["actor"] for e in _audit(c, action="user.create")] == ["cli"]
    # run again: the password is reset (a locked-out lab gets its admin back)
    monkeypatch.setattr("sys.stdin", io.StringIO("another password\n"))
    assert main(["create-admin", "root", "--password-stdin", "--data-dir", str(data)]) == 0
    with TestClient(create_app(settings)) as c:
        assert _login(c, "root", "another password").status_code == 200

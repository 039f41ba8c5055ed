"""Admin pages in the browser: users, API keys and the audit trail, shown to the roles that may
use them; a user made, a key made (its secret shown once) and revoked, both seen in the audit."""

from __future__ import annotations

import httpx
from playwright.sync_api import BrowserContext, Page, expect

from .conftest import LiveServer, shot

NEW_USER, NEW_PASSWORD = "tess", "tess's long password"


def _me(live_server: LiveServer, key: str) -> int:
    return httpx.get(live_server.url + "/api/auth/me", headers={"X-API-Key": key}).status_code


def _log_in_as(context: BrowserContext, live_server: LiveServer, user: str, pw: str) -> Page:
    p = context.new_page()
    p.goto(live_server.url + "/#/runs")
    p.fill('[data-testid="login-username"]', user)
    p.fill('[data-testid="login-password"]', pw)
    p.click('[data-testid="login-submit"]')
    expect(p.get_by_test_id("login-form")).to_be_hidden()
    return p


def test_users_keys_and_the_audit_trail(
    page: Page, browser_context: BrowserContext, live_server: LiveServer
) -> None:
    # users: an admin's page
    page.click('[data-testid="nav-users"]')
    expect(page.get_by_test_id("users")).to_contain_text("lab-admin")
    page.fill('[data-testid="new-user-name"]', NEW_USER)
    page.fill('[data-testid="new-user-password"]', NEW_PASSWORD)
    page.select_option('[data-testid="new-user-role"]', "engineer")
    page.click('[data-testid="create-user"]')
    row = page.get_by_test_id(f"user-{NEW_USER}")
    expect(row).to_contain_text("active")
    expect(page.get_by_test_id(f"user-role-{NEW_USER}")).to_have_value("engineer")

    # the engineer sees keys and the audit trail in the nav, not users
    other = _log_in_as(browser_context, live_server, NEW_USER, NEW_PASSWORD)
    try:
        expect(other.get_by_test_id("nav-keys")).to_be_visible()
        expect(other.get_by_test_id("nav-audit")).to_be_visible()
        expect(other.get_by_test_id("nav-users")).to_be_hidden()
    finally:
        other.close()

    # change the role, then disable
    page.select_option(f'[data-testid="user-role-{NEW_USER}"]', "operator")
    expect(page.locator("#toast")).to_contain_text("role operator")
    page.click(f'[data-testid="user-toggle-{NEW_USER}"]')
    expect(row).to_contain_text("disabled")
    shot(page, "admin-users")

    # API keys: the secret is shown once, works, and stops working once revoked
    page.click('[data-testid="nav-keys"]')
    page.fill('[data-testid="new-key-name"]', "ci-script")
    page.select_option('[data-testid="new-key-role"]', "operator")
    page.click('[data-testid="create-key"]')
    secret = page.get_by_test_id("key-value")
    expect(secret).to_be_visible()
    key = secret.input_value()
    assert key.startswith("hx_") and len(key) > 40
    assert _me(live_server, key) == 200
    key_row = page.get_by_test_id("key-ci-script")
    expect(key_row).to_contain_text(key[:11])
    assert key not in key_row.inner_text()  # the list shows the prefix only
    shot(page, "admin-keys")
    page.once("dialog", lambda d: d.accept())
    page.click('[data-testid="revoke-ci-script"]')
    expect(key_row.get_by_test_id("key-state")).to_have_text("revoked")
    assert _me(live_server, key) == 401

    # the audit trail: those actions, filtered by action and by actor
    page.click('[data-testid="nav-audit"]')
    table = page.get_by_test_id("audit")
    expect(table).to_contain_text("key.revoke")
    page.fill('[data-testid="audit-target"]', f"user:{NEW_USER}")
    rows = page.get_by_test_id("audit-row")
    expect(rows).to_have_count(4)  # created, logged in, role changed, disabled
    expect(table).to_contain_text("user.create")
    expect(table).to_contain_text("login.success")
    expect(rows.filter(has_text="user.update")).to_have_count(2)
    page.fill('[data-testid="audit-target"]', "")
    page.fill('[data-testid="audit-action"]', "key.")
    page.fill('[data-testid="audit-actor"]', "lab-admin")
    expect(table).to_contain_text("key.create")
    expect(table).to_contain_text("key.revoke")
    expect(table).not_to_contain_text("user.create")
    shot(page, "admin-audit")

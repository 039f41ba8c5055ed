"""Login in the browser: wrong password, role-aware buttons, logout, a session that ends."""

from __future__ import annotations

from playwright.sync_api import BrowserContext, Page, expect

from server.auth import Role
from server.services import users as user_service
from server.store import users as user_store

from .conftest import LiveServer

VIEWER_PASSWORD = "viewer password"


def _viewer(live_server: LiveServer) -> str:
    with live_server.console.sessions() as s:
        if user_store.by_name(s, "watcher") is None:
            user_service.create_user(s, "watcher", VIEWER_PASSWORD, Role.viewer, actor="tests")
            s.commit()
    return "watcher"


def _form(p: Page, user: str, password: str) -> None:
    p.fill('[data-testid="login-username"]', user)
    p.fill('[data-testid="login-password"]', password)
    p.click('[data-testid="login-submit"]')


def test_viewer_sees_no_controls_and_logout_asks_to_log_in_again(
    browser_context: BrowserContext, live_server: LiveServer
) -> None:
    p = browser_context.new_page()
    try:
        p.goto(live_server.url + "/#/profiles")
        expect(p.get_by_test_id("login-form")).to_be_visible()
        _form(p, _viewer(live_server), "not it")
        expect(p.get_by_test_id("login-error")).to_contain_text("Wrong user or password")
        _form(p, "watcher", VIEWER_PASSWORD)
        expect(p.get_by_test_id("login-form")).to_be_hidden()
        expect(p.get_by_test_id("user")).to_have_text("watcher (viewer)")
        # reads work; what a viewer may not do is not offered (and the server refuses it)
        expect(p.locator("table")).to_contain_text("six-component")
        expect(p.get_by_test_id("new-profile")).to_be_hidden()
        p.goto(live_server.url + "/#/setup")
        expect(p.get_by_test_id("start-run")).to_be_hidden()
        expect(p.get_by_test_id("stop")).to_be_visible()  # greyed: a viewer's Esc says why
        p.keyboard.press("Escape")
        expect(p.locator("#toast")).to_contain_text("needs an operator")
        p.click('[data-testid="logout"]')
        expect(p.get_by_test_id("login-form")).to_be_visible()
        assert p.evaluate("sessionStorage.getItem('hexatest.token')") is None
    finally:
        p.close()


def test_a_revoked_session_brings_the_login_back(page: Page, live_server: LiveServer) -> None:
    page.goto(live_server.url + "/#/runs")
    expect(page.get_by_test_id("user")).to_contain_text("(admin)")
    page.evaluate("sessionStorage.setItem('hexatest.token', 'expired.or.forged')")
    page.reload()
    expect(page.get_by_test_id("login-form")).to_be_visible()

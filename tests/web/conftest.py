"""Browser tests: a real uvicorn console on loopback and Debian's Chromium driven by Playwright.

The console runs in a thread of the test process (so a test can read its counters), on a free
port, with a fresh data folder and its viser scene on a free port of its own. Chromium must be
at /usr/bin/chromium (``make test`` installs it); without it the tests fail, they never skip.
"""

from __future__ import annotations

import logging
import shutil
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx
import pytest
import uvicorn
from playwright.sync_api import BrowserContext, Page, sync_playwright
from playwright.sync_api import TimeoutError as PlaywrightTimeout

from server.api import create_app
from server.auth import Identity, Role
from server.console import Console
from server.services import users as user_service
from server.settings import Settings
from tests.support.console import free_port, host_stall_tolerant_environment

log = logging.getLogger(__name__)

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
ARTIFACTS = Path(__file__).resolve().parents[2] / "test-artifacts"
ADMIN, PASSWORD = "lab-admin", "web test password"


@dataclass
class LiveServer:
    url: str
    app: Any
    server: uvicorn.Server
    key: str = ""  # an admin API key for the tests' own HTTP calls

    @property
    def console(self) -> Console:
        return self.app.state.console

    @property
    def headers(self) -> dict[str, str]:
        return {"Authorization": f"Bearer {self.key}"}

    def api(self, path: str) -> Any:
        r = httpx.get(self.url + path, timeout=10, headers=self.headers)
        r.raise_for_status()
        return r.json()


@pytest.fixture(scope="session")
def live_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    # the tests watch the console, not the deadline watchdog: see host_stall_tolerant_limits
    with host_stall_tolerant_environment(tmp_path_factory.mktemp("limits")):
        yield from _serve(tmp_path_factory)


def _serve(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    settings = Settings(
        data_dir=tmp_path_factory.mktemp("web") / "data",
        default_pacing="realtime",
        station="web-station",
        viser_port=0,  # real-time scheduling as in production: without it, on a loaded
    )  # machine the deadline watchdog rightly stops the run
    app = create_app(settings)
    port = free_port()
    config = uvicorn.Config(
        app, host="127.0.0.1", port=port, log_level="warning", ws="websockets-sansio"
    )
    server = uvicorn.Server(config)
    thread = threading.Thread(target=server.run, name="uvicorn", daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not server.started:
        if not thread.is_alive() or time.monotonic() > deadline:
            raise RuntimeError("the console did not start")
        time.sleep(0.05)
    yield LiveServer(f"http://127.0.0.1:{port}", app, server, key=_admin_key(app))
    server.should_exit = True
    thread.join(30)


@pytest.fixture(scope="session")
def browser_context(tmp_path_factory: pytest.TempPathFactory) -> Iterator[BrowserContext]:
    if shutil.which(CHROMIUM) is None:
        pytest.fail(
            f"Chromium is missing at {CHROMIUM}: install it with `apt-get install -y chromium` "
            "(the Makefile's test target does this)",
            pytrace=False,
        )
    with sync_playwright() as pw:
        context = pw.chromium.launch_persistent_context(
            str(tmp_path_factory.mktemp("chromium-profile")),
            executable_path=CHROMIUM,
            args=CHROMIUM_ARGS,
            headless=True,
            viewport={"width": 1600, "height": 1000},
        )
        yield context
        context.close()


def _admin_key(app: Any) -> str:
    """The console's admin (made as ``hexatest create-admin`` would) and an API key of theirs."""
    with app.state.console.sessions() as s:
        user = user_service.create_user(s, ADMIN, PASSWORD, Role.admin, actor="tests")
        who = Identity(user.id, user.username, Role.admin, "token")
        made = user_service.create_key(s, who, name="web tests", role=None, expires_in_days=None)
        s.commit()
    return made.key


def log_in(page: Page, live_server: LiveServer) -> None:
    """Log in through the page's login form (the token stays in this tab's sessionStorage)."""
    page.goto(live_server.url + "/")
    page.fill('[data-testid="login-username"]', ADMIN)
    page.fill('[data-testid="login-password"]', PASSWORD)
    page.click('[data-testid="login-submit"]')
    page.wait_for_selector("#login", state="hidden")


@pytest.fixture
def page(browser_context: BrowserContext, live_server: LiveServer) -> Iterator[Page]:
    """A new tab, logged in as the console's admin."""
    p = browser_context.new_page()
    errors: list[str] = []
    p.on("pageerror", lambda e: errors.append(str(e)))
    log_in(p, live_server)
    yield p
    p.close()
    assert not errors, f"JavaScript errors in the page: {errors}"


def shot(page: Page, name: str) -> Path | None:
    """A full-page screenshot in test-artifacts/ (gitignored); None if the page gave none in
    30 s. Screenshots are for people reading the artifacts, not a check: on a starved host
    the renderer (software WebGL in the viser iframe) once took longer, and a fatigue test
    whose checks had all passed failed on its picture."""
    ARTIFACTS.mkdir(exist_ok=True)
    path = ARTIFACTS / f"{name}.png"
    try:
        page.screenshot(path=str(path), full_page=True)
    except PlaywrightTimeout:
        log.warning("no screenshot %s: the page gave none in 30 s", name)
        return None
    return path


_TERMINAL = {"finished", "aborted", "fault", "tripped", "interrupted", "failed"}


@pytest.fixture(autouse=True)
def _no_run_left_live(request: pytest.FixtureRequest) -> Iterator[None]:
    """A test that fails while its run is live aborts that run on teardown, so the next test
    finds the station free (the session shares one console: with the host-stall tolerant
    watchdog a failed test's run would otherwise hold the machine for the rest of it)."""
    yield
    if "live_server" not in request.fixturenames:
        return
    server: LiveServer = request.getfixturevalue("live_server")
    runs = httpx.get(server.url + "/api/runs", headers=server.headers, timeout=10).json()
    for run in runs["items"]:
        if run["state"] not in _TERMINAL:
            httpx.post(
                f"{server.url}/api/runs/{run['id']}/abort", headers=server.headers, timeout=10
            )
            deadline = time.monotonic() + 30
            while time.monotonic() < deadline:
                state = server.api(f"/api/runs/{run['id']}")["state"]
                if state in _TERMINAL or state == "idle":
                    break
                time.sleep(0.2)


def program_time(live_server: LiveServer, run_id: int) -> float:
    """The run's program time (s) as the console reports it."""
    run = live_server.api(f"/api/runs/{run_id}")
    return float((run.get("progress") or {}).get("program_time_s") or 0.0)


def shown_program_time(page: Page) -> float:
    """The program time (s) of the newest frame the live page has drawn."""
    shown = page.get_by_test_id("live-program-time").get_attribute("data-program-time")
    return float(shown or 0.0)


def page_lag(page: Page, live_server: LiveServer, run_id: int) -> float:
    """Seconds of program time between the run and what its live page shows at one moment.

    The page answers once its main thread is free (headless, software WebGL in the viser iframe
    holds it 0.3-0.7 s a frame), so the read is bracketed by two reads of the run's time and
    taken at their middle: the probe's own wait is not counted as the page being behind.
    """
    before = program_time(live_server, run_id)
    shown = shown_program_time(page)
    after = program_time(live_server, run_id)
    return 0.5 * (before + after) - shown

"""The live view's stream drops while the run is live: the page says so, reconnects by itself and
follows the run again; when the run then ends, the page shows it."""

from __future__ import annotations

import time

import httpx
from playwright.sync_api import Page, expect

from .conftest import LiveServer, page_lag, shown_program_time
from .test_console import soak_profile

# Keeps the page's live sockets, so the test can drop one as a network blip would.
KEEP_SOCKETS = """
(() => {
  const Native = window.WebSocket;
  window.__live = [];
  window.WebSocket = class extends Native {
    constructor(url, protocols) {
      super(url, protocols);
      if (String(url).includes("/ws/live")) window.__live.push(this);
    }
  };
})();
"""


def _settles(page: Page, live_server: LiveServer, run_id: int, timeout_s: float) -> list[float]:
    """Wait for the page to be < 2 s of program time behind the run; the lags seen."""
    lags = [page_lag(page, live_server, run_id)]
    deadline = time.monotonic() + timeout_s
    while lags[-1] >= 2.0:
        assert time.monotonic() < deadline, f"the page stayed behind the run: {lags} s"
        time.sleep(0.5)
        lags.append(page_lag(page, live_server, run_id))
    return lags


def _advances(page: Page, timeout_s: float = 30.0) -> float:
    """Wait for the shown program time to move by > 1 s; return where it got to."""
    t0 = shown_program_time(page)
    deadline = time.monotonic() + timeout_s
    while (t := shown_program_time(page)) < t0 + 1.0:
        assert time.monotonic() < deadline, f"the shown program time stayed at {t} s"
        time.sleep(0.25)
    return t


def test_live_view_reconnects_after_its_stream_drops(page: Page, live_server: LiveServer) -> None:
    post = lambda path, body: httpx.post(  # noqa: E731
        live_server.url + path, json=body, headers=live_server.headers, timeout=30
    )
    r = post("/api/profiles", {"document": soak_profile("browser-reconnect", 120.0)})
    assert r.status_code == 201, r.text
    r = post("/api/runs", {"profile": "browser-reconnect", "pacing": "realtime", "start": True})
    assert r.status_code == 201, r.text
    run_id = r.json()["id"]
    try:
        page.add_init_script(KEEP_SOCKETS)
        page.goto(live_server.url + f"/#/live/{run_id}")
        if page.evaluate("window.__live === undefined"):  # a same-document (hash) navigation
            page.reload()  # the socket keeper goes in before the app's modules
        expect(page.get_by_test_id("live-state")).to_have_text("running", timeout=30_000)
        stream = page.get_by_test_id("live-stream")
        expect(stream).to_have_attribute("data-stream", "open", timeout=30_000)
        before = _advances(page)
        # after the 3-D client's start-up (software WebGL shares the page's renderer)
        _settles(page, live_server, run_id, 45.0)

        page.evaluate("window.__live[window.__live.length - 1].close()")  # the blip
        expect(stream).to_have_attribute("data-stream", "reconnecting", timeout=10_000)
        expect(stream).to_contain_text("reconnecting")
        expect(stream).to_have_attribute("data-stream", "open", timeout=30_000)
        assert page.evaluate("window.__live.length") == 2  # one new socket, no storm
        after = _advances(page)
        assert after > before + 1.0
        # the page follows the run again: its shown program time is close to the server's
        _settles(page, live_server, run_id, 15.0)

        assert post(f"/api/runs/{run_id}/stop", {}).status_code == 200
        expect(page.get_by_test_id("live-state")).to_have_text("finished", timeout=60_000)
        expect(page.get_by_test_id("live-banner")).to_contain_text("finished")
        expect(stream).to_have_attribute("data-stream", "done")
    finally:
        post(f"/api/runs/{run_id}/abort", {})

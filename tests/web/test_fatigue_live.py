"""The live view of a fatigue run: the cycle count against the runout, and the per-cycle trends."""

from __future__ import annotations

import time
from pathlib import Path

import httpx
import yaml
from playwright.sync_api import Page, expect

from .conftest import LiveServer, shot

PROFILES = Path(__file__).resolve().parents[2] / "profiles"
RUNOUT = 2000  # 100 s at 20 Hz: it runs through the test and is stopped


def test_fatigue_live_view_shows_cycles_and_trends(page: Page, live_server: LiveServer) -> None:
    doc = yaml.safe_load((PROFILES / "hcf.yaml").read_text())
    doc.update(name="browser-hcf", duration_s=250.0)
    doc["fatigue"]["runout_cycles"] = RUNOUT
    post = lambda path, body: httpx.post(  # noqa: E731
        live_server.url + path, json=body, headers=live_server.headers, timeout=30
    )
    r = post("/api/profiles", {"document": doc})
    assert r.status_code == 201, r.text
    r = post(
        "/api/runs",
        {
            "profile": "browser-hcf",
            "variant": "sine",
            "controller": {"kind": "pid"},
            "pacing": "realtime",
            "start": True,
        },
    )
    assert r.status_code == 201, r.text
    run_id = r.json()["id"]
    try:
        page.goto(live_server.url + f"/#/live/{run_id}")
        expect(page.get_by_test_id("live-state")).to_have_text("running", timeout=30_000)
        expect(page.get_by_test_id("live-cycles")).to_contain_text(
            f"runout {RUNOUT:,}", timeout=15_000
        )
        trends = page.get_by_test_id("live-trends")
        expect(trends).to_be_visible(timeout=15_000)
        # the trend charts are refreshed every 2 s from the log-spaced cycle summaries
        deadline = time.monotonic() + 30
        seen = 0
        while time.monotonic() < deadline and seen < 40:
            seen = int(trends.get_attribute("data-cycles") or 0)
            time.sleep(0.5)
        assert seen >= 40, seen
        # the live count runs ahead of the stored summaries; its display is refreshed by the
        # status poll, so give it a few polls to pass the count the trends showed
        deadline = time.monotonic() + 5
        count = 0
        while time.monotonic() < deadline and count < seen - 1:
            count = int(page.get_by_test_id("live-cycles").inner_text().split()[0].replace(",", ""))
            time.sleep(0.2)
        assert count >= seen - 1, (count, seen)
        assert trends.locator("canvas").count() >= 2
        shot(page, "fatigue-live")
    finally:
        post(f"/api/runs/{run_id}/stop", {})
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            run = live_server.api(f"/api/runs/{run_id}")
            if run["state"] not in ("running", "stopping", "starting", "unloading"):
                break
            time.sleep(0.5)

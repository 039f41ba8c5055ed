"""The operator's day in a real browser: profile, validation, run, live view, stop, report, 3-D."""

from __future__ import annotations

import re
import statistics
import time

import httpx
import pytest
from playwright.sync_api import Page, expect

from .conftest import LiveServer, page_lag, shot

FREQ = "variants.sine.channels.Fz.0.frequency_hz"


def soak_profile(name: str, duration_s: float) -> dict:
    return {
        "name": name,
        "title": "Axial sine for the browser tests",
        "duration_s": duration_s,
        "specimen": "paper-steel",
        "default_variant": "sine",
        "variants": {
            "sine": {
                "channels": {
                    "Fz": [{"waveform": "sine", "amplitude": 15000.0, "frequency_hz": 1.0}],
                    "Mz": [{"waveform": "sine", "amplitude": 80.0, "frequency_hz": 1.0}],
                }
            }
        },
    }


@pytest.fixture(scope="module")
def long_profile(live_server: LiveServer) -> str:
    r = httpx.post(
        live_server.url + "/api/profiles",
        json={"document": soak_profile("browser-soak", 120.0)},
        headers=live_server.headers,
        timeout=30,
    )
    assert r.status_code == 201, r.text
    return "browser-soak"


def test_create_profile_with_inline_validation_error(page: Page, live_server: LiveServer) -> None:
    page.goto(live_server.url + "/#/profiles/new")
    page.fill('[data-path="name"]', "ui-created")
    page.fill('[data-path="title"]', "Made in the browser")
    page.fill('[data-path="duration_s"]', "30")
    page.fill(f'[data-path="{FREQ}"]', "500")  # above the 100 Hz typo guard
    page.click('[data-testid="save-profile"]')

    error = page.locator(f'.field-error[data-error-for="{FREQ}"]')
    expect(error).to_contain_text("less than or equal to 100")
    expect(page.locator(f'[data-path="{FREQ}"]')).to_have_class(re.compile("invalid"))
    expect(page.get_by_test_id("form-message")).to_contain_text("Not saved")
    shot(page, "profile-validation-error")

    page.fill(f'[data-path="{FREQ}"]', "1.5")
    page.fill('[data-testid="reason"]', "first version")
    page.click('[data-testid="save-profile"]')
    expect(page).to_have_url(re.compile(r"#/profiles/ui-created$"))
    expect(page.get_by_test_id("versions")).to_contain_text("first version")
    doc = live_server.api("/api/profiles/ui-created")["document"]
    assert doc["duration_s"] == 30.0
    assert doc["variants"]["sine"]["channels"]["Fz"][0]["frequency_hz"] == 1.5


def test_setup_offers_the_profiles_controller_first(page: Page, live_server: LiveServer) -> None:
    page.goto(live_server.url + "/#/setup?profile=hcf")
    choice = page.get_by_test_id("setup-controller")
    first = choice.locator("option").first
    expect(first).to_have_text("profile's: PID (fixed nominal stiffness)")
    expect(choice).to_have_value("")  # selected: the request then names no controller
    page.select_option('[data-testid="setup-profile"]', "six-component")
    expect(first).to_have_text("profile's: adaptive PID (estimated stiffness)")
    # the profile's page shows its controller with the rest of its document
    page.goto(live_server.url + "/#/profiles/hcf")
    expect(page.locator('[data-path="controller.kind"]')).to_have_value("pid")
    stiffness = page.locator('fieldset[data-path="controller.nominal_stiffness"] > legend')
    expect(stiffness).to_have_text("nominal_stiffness [list]")
    channel = page.locator('fieldset[data-path="variants.sine.channels.Fz"] > legend')
    expect(channel).to_have_text("Fz [segment list]")


def test_stop_without_live_run_says_so(page: Page, live_server: LiveServer) -> None:
    page.goto(live_server.url + "/#/runs")
    expect(page.get_by_test_id("statusbar")).to_contain_text("web-station")
    page.get_by_test_id("stop").click()
    expect(page.locator("#toast")).to_contain_text("no run is live")


def test_a_page_that_loads_late_never_shares_the_view(page: Page, live_server: LiveServer) -> None:
    """The hash changes again while a page is still loading (a link followed at once after the
    login): only the newest page is shown. Before, the late setup page was appended beside the
    new one, and its Start button (the first in the view) started the alphabetically first
    profile instead of the linked one."""
    versions: list[str] = []
    page.on("response", lambda r: versions.append(r.url) if r.url.endswith("/versions") else None)
    page.goto(live_server.url + "/#/runs")
    expect(page.get_by_test_id("history")).to_be_visible(timeout=30_000)
    page.evaluate(
        """() => {
          location.hash = "#/setup";  // starts loading ...
          setTimeout(() => { location.hash = "#/setup?profile=tension-bending-torsion"; }, 0);
        }"""
    )
    expect(page.get_by_test_id("setup-profile")).to_have_value("tension-bending-torsion")
    deadline = time.monotonic() + 30
    while len(versions) < 2:  # both pages have fetched what they show (their last request)
        assert time.monotonic() < deadline, versions
        page.wait_for_timeout(100)
    page.wait_for_timeout(200)  # ... and appended, had they been let
    assert page.get_by_test_id("setup-profile").count() == 1
    assert page.locator("#view > .page").count() == 1


def _text(page: Page, testid: str) -> str:
    return page.get_by_test_id(testid).inner_text()


def test_run_live_view_stop_and_report(
    page: Page, live_server: LiveServer, long_profile: str
) -> None:
    page.goto(live_server.url + f"/#/setup?profile={long_profile}")
    page.select_option('[data-testid="setup-pacing"]', "realtime")
    page.select_option('[data-testid="setup-controller"]', "adaptive-unloading")
    page.fill('[data-testid="setup-operator"]', "playwright")
    page.click('[data-testid="start-run"]')
    expect(page).to_have_url(re.compile(r"#/live/\d+$"), timeout=30_000)
    run_id = int(page.url.rsplit("/", 1)[1])
    controller = live_server.api(f"/api/runs/{run_id}")["controller"]
    assert controller["kind"] == "adaptive"
    assert controller["estimator"]["adaptation"] == "unloading"
    expect(page.get_by_test_id("live-state")).to_have_text("running", timeout=30_000)
    # the status bar polls every few seconds; in headless Chromium the page can stall for
    # several seconds while the viser iframe starts (software WebGL shares its renderer)
    expect(page.locator("#sb-state")).to_have_text("running", timeout=30_000)

    # live values change: Fz measured (kN) and the elapsed clock, at realtime pacing (the first
    # value waits for the same stalls as the status bar: session 13 saw it take > 10 s on a
    # loaded host, with a second browser test running)
    expect(page.get_by_test_id("val-meas-2")).not_to_have_text("—", timeout=30_000)
    first = _text(page, "val-meas-2")
    time.sleep(0.7)
    assert _text(page, "val-meas-2") != first
    assert float(_text(page, "live-percent").split()[0]) > 0
    # the run's limits and their state: the machine layer, none latched
    expect(page.get_by_test_id("limit-machine.wrench")).to_contain_text("ok")
    expect(page.get_by_test_id("limits-reset")).to_be_hidden()  # offered once a trip latches

    # the viser scene: pose updates live server-side, and the client has live plot data
    viz = live_server.api("/api/viz")
    deadline = time.monotonic() + 60  # the scene draws only for connected clients
    while viz["clients"] < 1 and time.monotonic() < deadline:
        time.sleep(0.5)
        viz = live_server.api("/api/viz")
    assert viz["enabled"] and viz["run_id"] == run_id and viz["clients"] >= 1, viz
    time.sleep(3.0)  # let the client's start-up (full scene replay) pass
    viz = live_server.api("/api/viz")
    t0, n0 = time.monotonic(), viz["pose_updates"]
    time.sleep(3.0)
    viz = live_server.api("/api/viz")
    rate = (viz["pose_updates"] - n0) / (time.monotonic() - t0)
    # 30 Hz by design; 18.6 Hz measured with two busy processes on this host's two cores (the
    # scene's thread shares the console's CPU): half the design rate is the floor of "live"
    assert rate >= 15.0, f"scene updated at {rate:.1f} Hz"
    assert viz["clients"] >= 1  # the iframe in the live view is connected
    frame = page.frame(url=re.compile(rf":{viz['port']}/"))
    assert frame is not None, "no viser iframe on the live page"
    lengths = frame.evaluate(
        "() => Object.values((window.__viserTestpoints || {}).uplots || {})"
        ".map(u => u.chart.data[0].length)"
    )
    assert lengths and max(lengths) > 50, f"viser uPlot point counts: {lengths}"
    shot(page, "live-view")

    # the page keeps up with the machine: it draws the newest frame, never a backlog (one grows
    # by seconds a second; before the stream's flow control a live view fell 25 s behind). What
    # it may hold is the flow-control window (~1 s of frames), the hub's queue (0.27 s) and its
    # own frame (headless, software WebGL in the viser iframe: 0.3-0.7 s, rAF at 1.6-5 Hz).
    # Quiet, it is 0.4-1.3 s behind; on a loaded CI host single reads were 1.65 and 2.39 s, and
    # with two busy processes on this host's two cores the median of five reads was 1.70 s
    # (2.82 s with a 15-message window, tried and dropped: a smaller window did not lower it).
    # So: the median of five reads over 2.5 s < 3 s (the soak's bound), no read reaches 4 s
    lags = [page_lag(page, live_server, run_id)]
    deadline = time.monotonic() + 30
    while lags[-1] >= 2.0 and time.monotonic() < deadline:
        time.sleep(0.5)
        lags.append(page_lag(page, live_server, run_id))
    settled = []
    for _ in range(5):
        time.sleep(0.5)
        settled.append(round(page_lag(page, live_server, run_id), 3))
    print("live view behind the run (s):", settled, "while settling:", lags)
    assert statistics.median(settled) < 3.0, f"page behind the run by {settled} s ({lags})"
    assert max(settled) < 4.0, f"page behind the run by {settled} s ({lags})"

    # Stop by the keyboard shortcut; the run unloads and ends with the operator's reason
    page.keyboard.press("Escape")
    banner = page.get_by_test_id("live-banner")
    expect(banner).to_contain_text("stopped by operator", timeout=30_000)
    expect(page.get_by_test_id("live-state")).to_have_text("finished")
    shot(page, "live-stopped")

    # results: detail page, plots, report download
    page.click(f'a[href="#/runs/{run_id}"]')
    expect(page.get_by_test_id("detail-state")).to_have_text("finished")
    expect(page.locator('[data-testid="detail-plots"] .uplot').first).to_be_visible(timeout=30_000)
    href = page.get_by_test_id("report-pdf").get_attribute("href")
    report = page.request.get(live_server.url + href, timeout=120_000, headers=live_server.headers)
    assert report.status == 200
    assert report.headers["content-type"].startswith("application/pdf")
    assert report.body()[:4] == b"%PDF"
    shot(page, "run-detail")
    # the report link fetches with the token and opens the document in a new tab
    with page.context.expect_page() as opened:
        page.click('[data-testid="report-html"]')
    report_tab = opened.value
    expect(report_tab.locator("body")).to_contain_text(long_profile, timeout=120_000)
    shot(report_tab, "report-html")
    report_tab.close()

    # history: the run is found by its operator
    page.goto(live_server.url + "/#/runs")
    page.fill('[data-testid="history-search"]', "playwright")
    expect(page.get_by_test_id("history")).to_contain_text(f"#{run_id}")

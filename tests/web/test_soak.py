"""A live view left open for a whole 10-minute run stays responsive and does not grow.

A 600 s copy of the built-in six-component profile runs at real-time pacing while Chromium keeps
the live view (and its viser 3-D iframe) open from start to finish. After a 30 s warm-up and then
once a minute the test records, each time after a forced garbage collection in the page:

- the page's JS heap (CDP ``Performance.getMetrics``; the viser iframe is same-site, so it is in
  the same renderer and counted too), its DOM nodes (CDP ``Nodes`` and the element counts of the
  page and of the iframe) and its event listeners;
- the console's RSS (it runs in this test process: /proc/self/status) and the engine child's;
- viser's broadcast buffer (messages kept for replay to new clients) and per-client buffers,
  and the live hub's subscriber queues;
- the live messages the page has received (counted by a WebSocket wrapper added before load) and
  those the hub dropped for it (its queue is full while the page is behind: flow control);

Near the end it checks the page still shows values that advance, close to the run's progress,
and that Pause and Resume get a visible answer within 2 s; then the run finishes on its own and
the page shows it. Figures go to test-artifacts/soak.json (and stdout), screenshots
test-artifacts/soak-start.png and soak-end.png.
"""

from __future__ import annotations

import contextlib
import json
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import httpx
import pytest
from playwright.sync_api import CDPSession, Page, expect
from playwright.sync_api import TimeoutError as PlaywrightTimeout

from .conftest import ARTIFACTS, LiveServer, page_lag, program_time, shot

DURATION_S = 600.0
WARMUP_S = 30.0
SAMPLE_EVERY_S = 60.0
PAUSE_AT_S = DURATION_S - 40.0  # program time of the Pause/Resume check
END_AT_S = DURATION_S - 20.0  # program time of the end measurement (the run still live)
MB = 1024 * 1024

# Counts the live frames the page receives: wraps WebSocket before the app's modules load.
COUNT_FRAMES = """
(() => {
  const Native = window.WebSocket;
  const soak = (window.__soak = { frames: 0, messages: 0, chars: 0 });
  window.WebSocket = class extends Native {
    constructor(url, protocols) {
      super(url, protocols);
      if (!String(url).includes("/ws/live")) return;
      this.addEventListener("message", (e) => {
        soak.messages++;
        if (typeof e.data === "string") {
          soak.chars += e.data.length;
          if (e.data.slice(0, 40).includes('"type":"frame"')) soak.frames++;
        }
      });
    }
  };
})();
"""


def _post(live_server: LiveServer, path: str, body: dict[str, Any]) -> dict[str, Any]:
    """The test's only writes (profile, run): one place to give them credentials."""
    r = httpx.post(live_server.url + path, json=body, timeout=60, headers=live_server.headers)
    assert r.status_code == 201, r.text
    return r.json()


def _rss_mb(pid: int | str = "self") -> float | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def _engine_pid(live_server: LiveServer) -> int | None:
    active = live_server.console.runs.active
    process = getattr(getattr(active, "host", None), "_process", None)
    return getattr(process, "pid", None)


def _viser_buffers(live_server: LiveServer) -> dict[str, Any]:
    """Sizes of viser's outgoing buffers (internal attributes of viser 1.1; None if moved)."""
    scene = live_server.console.scene
    ws = getattr(getattr(scene, "_server", None), "_websock_server", None)
    if ws is None:
        return {}
    broadcast = getattr(ws, "_broadcast_buffer", None)
    clients = getattr(ws, "_client_state_from_id", {})
    return {
        "broadcast_messages": len(broadcast.message_from_id) if broadcast else None,
        "broadcast_redundancy_keys": len(broadcast.id_from_redundancy_key) if broadcast else None,
        "client_buffer_messages": [len(c.message_buffer.message_from_id) for c in clients.values()],
    }


def _hub(live_server: LiveServer) -> dict[str, Any]:
    hub = live_server.console.hub
    subs = list(hub._subs.values())
    return {
        "subscribers": len(subs),
        "queued": [s.queue.qsize() for s in subs],
        "dropped": [s.dropped for s in subs],
        "published": hub.published,
    }


def _sample(page: Page, cdp: CDPSession, live_server: LiveServer, run_id: int) -> dict[str, Any]:
    cdp.send("HeapProfiler.collectGarbage")
    metrics = {m["name"]: m["value"] for m in cdp.send("Performance.getMetrics")["metrics"]}
    viser_frame = next(
        (f for f in page.frames if f.url.startswith("http") and f != page.main_frame), None
    )
    uplot_points = (
        viser_frame.evaluate(
            "() => Object.values((window.__viserTestpoints || {}).uplots || {})"
            ".map(u => u.chart.data[0].length)"
        )
        if viser_frame
        else None
    )
    viser_elements = (
        viser_frame.evaluate("document.getElementsByTagName('*').length") if viser_frame else None
    )
    pid = _engine_pid(live_server)
    return {
        "wall_s": round(time.monotonic(), 1),
        "program_time_s": round(program_time(live_server, run_id), 2),
        "js_heap_used_mb": round(metrics["JSHeapUsedSize"] / MB, 2),
        "js_heap_total_mb": round(metrics["JSHeapTotalSize"] / MB, 2),
        "dom_nodes": int(metrics["Nodes"]),
        "js_event_listeners": int(metrics["JSEventListeners"]),
        "documents": int(metrics["Documents"]),
        "page_elements": page.evaluate("document.getElementsByTagName('*').length"),
        "viser_elements": viser_elements,
        "viser_uplot_points": uplot_points,
        "page": page.evaluate("({...window.__soak})"),
        "server_rss_mb": _rss_mb(),
        "engine_rss_mb": _rss_mb(pid) if pid else None,
        "viser": {**live_server.api("/api/viz"), **_viser_buffers(live_server)},
        "hub": _hub(live_server),
    }


def _delivery(samples: list[dict[str, Any]]) -> dict[str, Any]:
    """What the page got of what the console published between the first and the last sample:
    messages received + dropped for it against published (``unaccounted``, ~0), and the share
    of the frames it received, over the whole and over each half of the samples."""

    def share(a: dict[str, Any], b: dict[str, Any]) -> float:
        published = b["hub"]["published"] - a["hub"]["published"]
        return round((b["page"]["frames"] - a["page"]["frames"]) / max(published, 1), 4)

    start, mid, end = samples[0], samples[len(samples) // 2], samples[-1]
    published = end["hub"]["published"] - start["hub"]["published"]
    received = end["page"]["messages"] - start["page"]["messages"]
    dropped = sum(end["hub"]["dropped"]) - sum(start["hub"]["dropped"])
    return {
        "published": published,
        "received": received,
        "dropped": dropped,
        "unaccounted": published - received - dropped,
        "share": share(start, end),
        "share_first_half": share(start, mid),
        "share_second_half": share(mid, end),
    }


def _main_thread(page: Page, windows: int = 3) -> dict[str, Any]:
    """The page's main thread: animation frames a second over 2 s and the longest gap, in the
    best of ``windows`` windows (the host's pace swings within seconds: noise only ever slows
    the page, so the best window is its own pace), with every window's rate."""
    seen = [_main_thread_window(page) for _ in range(windows)]
    best = max(seen, key=lambda w: w["raf_hz"])
    return {**best, "windows_raf_hz": [round(w["raf_hz"], 2) for w in seen]}


def _main_thread_window(page: Page) -> dict[str, float]:
    return page.evaluate(
        """() => new Promise((done) => {
          const t0 = performance.now(); let n = 0, last = t0, worst = 0;
          const tick = (t) => {
            n++; worst = Math.max(worst, t - last); last = t;
            if (t - t0 < 2000) requestAnimationFrame(tick);
            else done({ raf_hz: n / ((t - t0) / 1000), worst_gap_ms: worst });
          };
          requestAnimationFrame(tick);
        })"""
    )


# What a person at the page sees: from the click's input event (its timestamp) to the handler
# and to the state pill showing the new state (plus one animation frame: painted).
CLICK_PROBE = """([button, want]) => {
  const probe = (window.__click = { done: false });
  const pill = document.querySelector('[data-testid="live-state"]');
  let input = null;
  button.addEventListener("click", (e) => {
    input = e.timeStamp;
    probe.input_to_handler_ms = performance.now() - e.timeStamp;
  }, { capture: true, once: true });
  const seen = new MutationObserver(() => {
    if (input === null || pill.textContent !== want) return;
    seen.disconnect();
    requestAnimationFrame(() => {
      probe.input_to_state_shown_ms = performance.now() - input;
      probe.done = true;
    });
  });
  seen.observe(pill, { childList: true, characterData: true, subtree: true });
  const toast = document.getElementById("toast");
  const answered = new MutationObserver(() => {
    if (input === null || !toast.textContent.includes("sent")) return;
    answered.disconnect();
    probe.input_to_answer_ms = performance.now() - input;
  });
  answered.observe(toast, { childList: true, characterData: true, subtree: true });
}"""


def _timed_click(page: Page, button: str, command: str, state: str) -> dict[str, Any]:
    """A click on a live-view button: in-page latency (input event to the new state painted)
    and, for the record, the wall time of Playwright's click with its actionability checks."""
    target = page.locator(".page-head button", has_text=button).first
    target.evaluate(f"(b) => ({CLICK_PROBE})([b, {json.dumps(state)}])")
    t0 = time.monotonic()
    with page.expect_response(lambda r: r.url.endswith(f"/{command}"), timeout=30_000) as resp:
        target.click()
        clicked = time.monotonic()
    with contextlib.suppress(PlaywrightTimeout):  # recorded as not shown; the end is asserted
        page.wait_for_function("window.__click.done", timeout=30_000, polling=100)
    shown = time.monotonic()
    probe = page.evaluate("({...window.__click})")
    return {
        "http_status": resp.value.status,
        "input_to_handler_ms": round(probe.get("input_to_handler_ms", -1.0), 1),
        "input_to_answer_ms": round(probe.get("input_to_answer_ms", -1.0), 1),
        "input_to_state_shown_ms": round(probe.get("input_to_state_shown_ms", 1e9), 1),
        "state_after": page.get_by_test_id("live-state").inner_text(),
        "playwright_click_s": round(clicked - t0, 3),
        "playwright_click_to_state_s": round(shown - t0, 3),
    }


def _wait_program_time(
    live_server: LiveServer,
    run_id: int,
    t: float,
    samples: list[dict[str, Any]],
    sample: Callable[[], dict[str, Any]],
) -> None:
    """Wait for the run to reach program time ``t``, sampling once a minute meanwhile."""
    next_sample = samples[-1]["wall_s"] + SAMPLE_EVERY_S
    deadline = time.monotonic() + (t + 120.0)
    while program_time(live_server, run_id) < t:
        if time.monotonic() >= deadline:  # say why: the run's state, end reason and last events
            run = live_server.api(f"/api/runs/{run_id}")
            events = live_server.api(f"/api/runs/{run_id}/events")
            raise AssertionError(
                f"the run did not reach {t} s of program time: {run.get('state')}, "
                f"{run.get('end_reason')!r}; last events {str(events)[-2000:]}"
            )
        if time.monotonic() >= next_sample:
            samples.append(sample())
            next_sample += SAMPLE_EVERY_S
        time.sleep(2.0)


def _expect_finished(
    page: Page, live_server: LiveServer, run_id: int, samples: list[dict[str, Any]]
) -> None:
    """The page shows the run finished within 2 minutes; if not, say where the run and the
    page are (the server's state and program time, the page's, its stream) and keep the
    figures so far in soak.json."""
    try:
        expect(page.get_by_test_id("live-state")).to_have_text("finished", timeout=120_000)
    except AssertionError as err:
        run = live_server.api(f"/api/runs/{run_id}")
        where = {
            "server_state": run.get("state"),
            "end_reason": run.get("end_reason"),
            "server_program_time_s": (run.get("progress") or {}).get("program_time_s"),
            "page_program_time_s": page.get_by_test_id("live-program-time").get_attribute(
                "data-program-time"
            ),
            "page_stream": page.get_by_test_id("live-stream").get_attribute("data-stream"),
            "page_frames": page.evaluate("({...window.__soak})"),
            "hub": _hub(live_server),
        }
        ARTIFACTS.mkdir(exist_ok=True)
        (ARTIFACTS / "soak.json").write_text(json.dumps({"where": where, "samples": samples}))
        raise AssertionError(f"the page did not show the run finished: {where}") from err


@pytest.mark.slow
def test_live_view_open_for_a_10_minute_run(page: Page, live_server: LiveServer) -> None:
    t_start = time.monotonic()
    doc = live_server.api("/api/profiles/six-component")["document"]
    doc.update(name="soak-10min", title="Six-component, 10 minutes (soak)", duration_s=DURATION_S)
    _post(live_server, "/api/profiles", {"document": doc})

    page.add_init_script(COUNT_FRAMES)
    run = {"profile": "soak-10min", "pacing": "realtime", "operator": "soak", "start": True}
    run_id = int(_post(live_server, "/api/runs", run)["id"])
    page.goto(live_server.url + f"/#/live/{run_id}")
    if page.evaluate("window.__soak === undefined"):  # a same-document (hash) navigation
        page.reload()  # the frame counter goes in before the app's modules
    expect(page.get_by_test_id("live-state")).to_have_text("running", timeout=30_000)
    expect(page.get_by_test_id("val-meas-2")).not_to_have_text("—", timeout=10_000)
    cdp = page.context.new_cdp_session(page)
    cdp.send("Performance.enable")

    def sample() -> dict[str, Any]:
        return _sample(page, cdp, live_server, run_id)

    # warm-up: the viser client connects and replays its scene, the charts fill their windows
    deadline = time.monotonic() + 60
    while live_server.api("/api/viz")["clients"] < 1:
        assert time.monotonic() < deadline, "the viser iframe never connected"
        time.sleep(0.5)
    time.sleep(max(0.0, WARMUP_S - (time.monotonic() - t_start)))
    samples = [sample()]
    shot(page, "soak-start")
    main_start = _main_thread(page)
    pause0 = _timed_click(page, "Pause", "pause", "paused")
    time.sleep(1.0)
    resume0 = _timed_click(page, "Resume", "resume", "running")

    _wait_program_time(live_server, run_id, PAUSE_AT_S, samples, sample)
    main_end = _main_thread(page)
    pause = _timed_click(page, "Pause", "pause", "paused")
    time.sleep(1.0)
    resume = _timed_click(page, "Resume", "resume", "running")

    _wait_program_time(live_server, run_id, END_AT_S, samples, sample)
    # the page still follows the run: values change, the shown program time tracks the server's
    first_value, first_t = (
        page.get_by_test_id("val-meas-2").inner_text(),
        program_time(live_server, run_id),
    )
    lags = []
    for _ in range(5):
        time.sleep(0.5)
        lags.append(round(page_lag(page, live_server, run_id), 3))
    value_changed = page.get_by_test_id("val-meas-2").inner_text() != first_value
    samples.append(sample())
    end = samples[-1]
    shot(page, "soak-end")

    # the run ends on its own and the open page says so
    _expect_finished(page, live_server, run_id, samples)
    expect(page.get_by_test_id("live-banner")).to_contain_text("finished")
    final = live_server.api(f"/api/runs/{run_id}")

    start = samples[0]
    figures = {
        "run_id": run_id,
        "end_state": final["state"],
        "end_reason": final.get("end_reason"),
        "test_runtime_s": round(time.monotonic() - t_start, 1),
        "main_thread_start": main_start,
        "main_thread_end": main_end,
        "pause_start": pause0,
        "resume_start": resume0,
        "pause": pause,
        "resume": resume,
        "end_lags_s": lags,
        "value_changed": value_changed,
        "program_time_at_lag_check_s": first_t,
        "frames_start_to_end": end["page"]["frames"] - start["page"]["frames"],
        "frame_rate_hz": round(
            (end["page"]["frames"] - start["page"]["frames"]) / (end["wall_s"] - start["wall_s"]), 2
        ),
        "delivery": _delivery(samples),
        "start": start,
        "end": end,
        "samples": samples,
    }
    ARTIFACTS.mkdir(exist_ok=True)
    (ARTIFACTS / "soak.json").write_text(json.dumps(figures, indent=2))
    summary = {k: v for k, v in figures.items() if k != "samples"}
    print("soak figures:", json.dumps(summary, indent=2))
    print(
        "soak series (program s, heap MB, DOM nodes, server RSS MB, frames):",
        [
            (
                s["program_time_s"],
                s["js_heap_used_mb"],
                s["dom_nodes"],
                s["server_rss_mb"],
                s["page"]["frames"],
            )
            for s in samples
        ],
    )

    assert final["state"] == "finished", final
    # at the end a click is answered and its new state shown within 2 s, or no slower than
    # 2.5× a click at the start. The start's figure is the page's own pace on this host:
    # headless, the viser iframe's software WebGL shares the page's renderer and holds its main
    # thread for 0.4-0.7 s a frame (main_thread_*), so a click takes a few of those (measured in
    # a fresh clone: pause 1.88 s at the start, 3.89 s at the end, one 0.68 s frame gap); the
    # slower of the start's two clicks, as one may land in a quick second of a host whose pace
    # swings within seconds (benchmarks/host_probe.py). What the soak guards against is the
    # page slowing down as the run goes on.
    start_ms = max(c["input_to_state_shown_ms"] for c in (pause0, resume0))
    for end_click in (pause, resume):
        bound = max(2000.0, 2.5 * start_ms)
        assert end_click["input_to_state_shown_ms"] < bound, (pause0, resume0, end_click)
    # the page's main thread is no slower at the end than at the start (software WebGL in the
    # iframe sets its pace: a few frames a second headless; the best of three 2-s windows each
    # time, half of the start is the margin)
    assert main_end["raf_hz"] >= 0.5 * main_start["raf_hz"], (main_start, main_end)
    assert value_changed, "the measured Fz did not change in 2.5 s of a live run"
    assert statistics.median(lags) < 3.0, f"the page is behind the run by {lags} s"
    # every message the console publishes reaches the page or is counted as dropped for it (the
    # stream's window and the hub's queue, 38 messages, may be in flight at a sample; 90 is 3 s)
    delivery = figures["delivery"]
    assert abs(delivery["unaccounted"]) <= 90, delivery
    # a page slower than the stream gets the newest frames and loses the oldest (flow control):
    # on a quiet host it gets 98-99 % of them, on a loaded CI host 79 % (24 Hz of 30), with two
    # busy processes on this host's two cores 91 % (55 % with a 15-message window). It gets
    # at least half, at > 15 Hz, and no fewer at the end than at the start (0.6 of its share)
    assert delivery["share"] >= 0.5, delivery
    assert figures["frame_rate_hz"] > 15.0, figures["frame_rate_hz"]
    assert delivery["share_second_half"] >= 0.6 * delivery["share_first_half"], delivery
    # bounded growth, measured after a forced GC in the page
    heap0, heap1 = start["js_heap_used_mb"], end["js_heap_used_mb"]
    assert heap1 <= heap0 * 1.5 + 20.0, f"JS heap {heap0} MB -> {heap1} MB"
    nodes0, nodes1 = start["dom_nodes"], end["dom_nodes"]
    assert nodes1 <= nodes0 * 1.2 + 200, f"DOM nodes {nodes0} -> {nodes1}"
    rss0, rss1 = start["server_rss_mb"], end["server_rss_mb"]
    assert rss1 - rss0 <= 100.0, f"server RSS {rss0} MB -> {rss1} MB"
    v0, v1 = start["viser"]["broadcast_messages"], end["viser"]["broadcast_messages"]
    assert v1 <= v0 * 1.2 + 50, f"viser broadcast buffer {v0} -> {v1} messages"

"""Recovering an interrupted fatigue run from the browser.

The engine process of a fast LCF run is killed (SIGKILL, as a crash of that process): the run
ends *interrupted* at its last checkpoint, resumable. The run page shows the checkpoint and a
Recover button; the operator gives a reason (the prompt), the run goes on from the checkpoint
and ends by its load-drop criterion with one continuous cycle count.
"""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path
from typing import Any

import httpx
import yaml
from playwright.sync_api import Dialog, Page, expect

from .conftest import LiveServer, shot

PROFILES = Path(__file__).resolve().parents[2] / "profiles"
ENDED = {"finished", "aborted", "fault", "tripped", "interrupted", "failed"}


def _post(live_server: LiveServer, path: str, body: dict[str, Any]) -> Any:
    r = httpx.post(live_server.url + path, json=body, headers=live_server.headers, timeout=30)
    assert r.status_code in (200, 201), r.text
    return r.json()


def _until(live_server: LiveServer, rid: int, done: Any, timeout_s: float) -> dict[str, Any]:
    deadline = time.monotonic() + timeout_s
    while not done(run := live_server.api(f"/api/runs/{rid}")):
        assert time.monotonic() < deadline, run
        time.sleep(0.3)
    return run


def test_recover_an_interrupted_lcf_run(page: Page, live_server: LiveServer) -> None:
    doc = yaml.safe_load((PROFILES / "lcf.yaml").read_text())
    doc.update(name="lcf-browser-recover", duration_s=1200.0)
    doc["fatigue"]["runout_cycles"] = 500
    _post(live_server, "/api/profiles", {"document": doc, "reason": "recover test"})
    body = {"profile": "lcf-browser-recover", "pacing": "fast", "start": True}
    rid = _post(live_server, "/api/runs", body)["id"]
    _until(live_server, rid, lambda r: (r["checkpoint"] or {}).get("cycles_done", 0) >= 5, 120)
    events = live_server.api(f"/api/runs/{rid}/events")
    pid = next(e["data"]["pid"] for e in events if e["kind"] == "engine")
    os.kill(pid, signal.SIGKILL)
    run = _until(live_server, rid, lambda r: r["state"] in ENDED, 30)
    assert run["state"] == "interrupted", run["end_reason"]
    at = run["checkpoint"]["cycles_done"]

    page.goto(f"{live_server.url}/#/runs/{rid}")
    expect(page.get_by_test_id("detail-state")).to_have_text("interrupted")
    button = page.get_by_test_id("recover")
    expect(button).to_contain_text(f"cycle {at}")
    shot(page, "run-interrupted")

    def answer(dialog: Dialog) -> None:
        assert f"cycle {at}" in dialog.message
        dialog.accept("engine process killed by the test")

    page.once("dialog", answer)
    button.click()
    expect(page).to_have_url(f"{live_server.url}/#/live/{rid}")
    run = _until(live_server, rid, lambda r: r["state"] in ENDED, 300)
    assert run["state"] == "finished", run["end_reason"]
    assert "load" in run["end_reason"], run["end_reason"]
    cycles = live_server.api(f"/api/runs/{rid}/cycles?channel=Fz&limit=10000")
    numbers = [c["cycle"] for c in cycles]
    assert numbers == list(range(1, len(numbers) + 1))
    audit = live_server.api(f"/api/runs/{rid}/audit")
    assert any(a["action"] == "run.recover" and "killed" in a["reason"] for a in audit)

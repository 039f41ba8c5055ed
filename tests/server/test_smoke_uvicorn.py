"""Smoke test: the real console (``hexatest serve`` under uvicorn) on loopback, driven over HTTP.

Runs the README's automation script and ``hexatest run`` against it, stops the server with
SIGINT (graceful shutdown) and starts it again: every finished run is still there.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from tests.support import console
from tests.support.console import REPO
from tests.support.records import TICKS_2_1_S, rows_of

SCRIPT = REPO / "docs" / "examples" / "automate.py"
PASSWORD = "smoke test password"


def _admin(url: str) -> dict[str, str]:
    return console.login(url, PASSWORD)


def _serve(data: Path, port: int, log: Path) -> subprocess.Popen[bytes]:
    env = console.environment(default_pacing="fast")
    console.create_admin(data, PASSWORD, env)
    return console.start(data, port, log, env)


@pytest.fixture
def server(tmp_path: Path) -> Iterator[tuple[str, Path, int]]:
    port = console.free_port()
    proc = _serve(tmp_path / "data", port, tmp_path / "console.log")
    try:
        yield f"http://127.0.0.1:{port}", tmp_path, port
    finally:
        if proc.poll() is None:
            console.stop(proc)


def test_readme_script_and_cli_against_real_uvicorn(server: tuple[str, Path, int]) -> None:
    url, tmp, _port = server
    admin = _admin(url)
    made = httpx.post(f"{url}/api/keys", json={"name": "smoke", "role": "engineer"}, headers=admin)
    assert made.status_code == 201, made.text
    env = {**os.environ, "HEXATEST_API_KEY": made.json()["key"]}
    out = subprocess.run(
        [sys.executable, str(SCRIPT), url],
        check=False,
        env=env,
        cwd=tmp,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr
    assert "finished: program completed" in out.stdout
    reports = list(tmp.glob("run-*-report.pdf"))
    assert len(reports) == 1 and reports[0].read_bytes().startswith(b"%PDF")
    assert list(tmp.glob("run-*.parquet"))

    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "server.cli",
            "run",
            "six-component",
            "--server",
            url,
            "--variant",
            "sine",
            "--out",
            str(tmp / "cli"),
            "--data",
            "csv",
        ],
        check=False,
        env=env,
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert list((tmp / "cli").glob("run-*-report.pdf"))
    csv = next((tmp / "cli").glob("run-*.csv")).read_text().splitlines()
    assert csv[0].startswith("t,cmd_Fx") and len(csv) == 1 + rows_of(TICKS_2_1_S)  # + header

    runs = httpx.get(f"{url}/api/runs", headers=admin).json()
    assert runs["total"] == 2
    assert {r["state"] for r in runs["items"]} == {"finished"}
    spec = httpx.get(f"{url}/openapi.json").json()
    assert {"/api/runs", "/api/runs/{run_id}/data", "/api/live"} <= set(spec["paths"])


def test_restart_keeps_finished_runs(tmp_path: Path) -> None:
    port, log = console.free_port(), tmp_path / "console.log"
    proc = _serve(tmp_path / "data", port, log)
    url = f"http://127.0.0.1:{port}"
    body = {"profile": "tension-bending-torsion", "variant": "triangle", "start": True}
    h = _admin(url)
    rid = httpx.post(f"{url}/api/runs", json=body, timeout=60, headers=h).json()["id"]
    deadline = time.monotonic() + 120
    while httpx.get(f"{url}/api/runs/{rid}", headers=h).json()["state"] != "finished":
        assert time.monotonic() < deadline
        time.sleep(0.2)
    before = httpx.get(f"{url}/api/runs/{rid}", headers=h).json()
    console.stop(proc)
    proc = _serve(tmp_path / "data", port, log)
    try:
        # the signing key is kept in the data folder: the token from before the restart works
        after = httpx.get(f"{url}/api/runs/{rid}", headers=h).json()
        rows = rows_of(TICKS_2_1_S)
        assert after["state"] == "finished" and after["rows"] == before["rows"] == rows
        data = httpx.get(f"{url}/api/runs/{rid}/data", params={"channels": "t"}, headers=h).text
        assert len(data.splitlines()) == 1 + rows
    finally:
        console.stop(proc)

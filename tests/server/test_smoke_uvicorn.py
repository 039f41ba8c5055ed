"""Smoke test: the real console (``hexatest serve`` under uvicorn) on loopback, driven over HTTP.

Runs the README's automation script and ``hexatest run`` against it, stops the server with
SIGINT (graceful shutdown) and starts it again: every finished run is still there.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

REPO = Path(__file__).resolve().parents[2]
SCRIPT = REPO / "docs" / "examples" / "automate.py"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _serve(data: Path, port: int) -> subprocess.Popen[bytes]:
    env = {**os.environ, "HEXATEST_DEFAULT_PACING": "fast", "HEXATEST_VISER_ENABLED": "false"}
    cmd = [
        sys.executable,
        "-m",
        "server.cli",
        "serve",
        "--port",
        str(port),
        "--data-dir",
        str(data),
    ]
    proc = subprocess.Popen(
        cmd, cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        try:
            if httpx.get(f"http://127.0.0.1:{port}/api/health", timeout=1).status_code == 200:
                return proc
        except httpx.TransportError:
            pass
        if proc.poll() is not None:
            raise AssertionError(proc.stdout.read().decode() if proc.stdout else "server died")
        time.sleep(0.2)
    proc.kill()
    raise AssertionError("the console did not answer /api/health within 60 s")


def _stop(proc: subprocess.Popen[bytes]) -> str:
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=60)
    return out.decode()


@pytest.fixture
def server(tmp_path: Path) -> Iterator[tuple[str, Path, int]]:
    port = _free_port()
    proc = _serve(tmp_path / "data", port)
    try:
        yield f"http://127.0.0.1:{port}", tmp_path, port
    finally:
        if proc.poll() is None:
            _stop(proc)


def test_readme_script_and_cli_against_real_uvicorn(server: tuple[str, Path, int]) -> None:
    url, tmp, _port = server
    out = subprocess.run(
        [sys.executable, str(SCRIPT), url],
        check=False,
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
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert list((tmp / "cli").glob("run-*-report.pdf"))
    csv = next((tmp / "cli").glob("run-*.csv")).read_text().splitlines()
    assert csv[0].startswith("t,cmd_Fx") and len(csv) == 2102  # header + 2.1 s at 1 kHz

    runs = httpx.get(f"{url}/api/runs").json()
    assert runs["total"] == 2
    assert {r["state"] for r in runs["items"]} == {"finished"}
    spec = httpx.get(f"{url}/openapi.json").json()
    assert {"/api/runs", "/api/runs/{run_id}/data", "/api/live"} <= set(spec["paths"])


def test_restart_keeps_finished_runs(tmp_path: Path) -> None:
    port = _free_port()
    proc = _serve(tmp_path / "data", port)
    url = f"http://127.0.0.1:{port}"
    body = {"profile": "tension-bending-torsion", "variant": "triangle", "start": True}
    rid = httpx.post(f"{url}/api/runs", json=body, timeout=60).json()["id"]
    deadline = time.monotonic() + 120
    while httpx.get(f"{url}/api/runs/{rid}").json()["state"] != "finished":
        assert time.monotonic() < deadline
        time.sleep(0.2)
    before = httpx.get(f"{url}/api/runs/{rid}").json()
    _stop(proc)
    proc = _serve(tmp_path / "data", port)
    try:
        after = httpx.get(f"{url}/api/runs/{rid}").json()
        assert after["state"] == "finished" and after["rows"] == before["rows"] == 2101
        data = httpx.get(f"{url}/api/runs/{rid}/data", params={"channels": "t"}).text
        assert len(data.splitlines()) == 2102
    finally:
        _stop(proc)

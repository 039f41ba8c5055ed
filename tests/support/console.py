"""The real console in a subprocess (``hexatest serve`` under uvicorn), for smoke and crash tests.

Its output goes to a log file (a pipe nobody reads would block it once full); ``start`` waits for
``/api/health``; ``create_admin`` is ``hexatest create-admin`` as an operator runs it.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx

REPO = Path(__file__).resolve().parents[2]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def environment(**settings: str) -> dict[str, str]:
    """This environment plus ``HEXATEST_<NAME>`` settings; the 3-D view off (its own tests)."""
    env = {**os.environ, "HEXATEST_VISER_ENABLED": "false"}
    env.update({f"HEXATEST_{k.upper()}": v for k, v in settings.items()})
    return env


def create_admin(data: Path, password: str, env: dict[str, str] | None = None) -> None:
    cmd = [sys.executable, "-m", "server.cli", "create-admin", "admin", "--password-stdin",
           "--data-dir", str(data)]  # fmt: skip
    made = subprocess.run(cmd, input=password + "\n", text=True, cwd=REPO, env=env,
                          capture_output=True, timeout=120, check=False)  # fmt: skip
    assert made.returncode == 0, made.stdout + made.stderr


def start(data: Path, port: int, log: Path, env: dict[str, str]) -> subprocess.Popen[bytes]:
    """``hexatest serve`` on 127.0.0.1:``port``, once it answers /api/health."""
    cmd = [sys.executable, "-m", "server.cli", "serve", "--port", str(port), "--data-dir",
           str(data)]  # fmt: skip
    with log.open("ab") as out:  # the child keeps its own descriptor
        proc = subprocess.Popen(cmd, cwd=REPO, env=env, stdout=out, stderr=subprocess.STDOUT)
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:
        try:
            if httpx.get(f"http://127.0.0.1:{port}/api/health", timeout=1).status_code == 200:
                return proc
        except httpx.TransportError:
            pass
        if proc.poll() is not None:
            raise AssertionError(log.read_text())
        time.sleep(0.2)
    proc.kill()
    proc.wait(10)  # reaped: a live Popen left to the collector fails the next test
    raise AssertionError("the console did not answer /api/health within 90 s")


def stop(proc: subprocess.Popen[bytes]) -> None:
    """SIGINT, as Ctrl-C: the console stops its run under control and shuts down."""
    proc.send_signal(signal.SIGINT)
    proc.wait(60)


def login(url: str, password: str) -> dict[str, str]:
    """The admin's Authorization header."""
    r = httpx.post(f"{url}/api/auth/login", json={"username": "admin", "password": password})
    r.raise_for_status()
    return {"Authorization": f"Bearer {r.json()['access_token']}"}


def client(url: str, password: str) -> httpx.Client:
    """An HTTP client logged in as the admin."""
    return httpx.Client(base_url=url, timeout=30, headers=login(url, password))


def alive(pid: int) -> bool:
    """Whether a process (e.g. an engine process left behind by a killed console) still runs."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def host_stall_tolerant_limits(folder: Path) -> Path:
    """The shipped machine limits with the deadline watchdog at 2 s of missed deadlines in a row
    instead of 50 ms, written to ``folder``; for ``HEXATEST_LIMITS_FILE``.

    For tests that watch the console over a paced run (the live view, a 10-minute soak, the
    load test), not the watchdog: this shared 2-vCPU VM is at times descheduled for 50 ms and
    more (measured, session 6: SCHED_FIFO sleeps overshoot p99 1.5 ms, stalls up to 50 ms with
    the garbage collector off, on the old tree and the new alike), and the watchdog then rightly
    stops the run the test is watching. The watchdog's own reaction is tested in
    tests/engine/test_limits.py and tests/engine/test_runloop.py with the shipped threshold.
    """
    from importlib import resources

    import yaml

    doc = yaml.safe_load(resources.files("engine.data").joinpath("limits-default.yaml").read_text())
    doc["limits"]["watchdog"]["deadlines"]["count"] = 2000
    path = folder / "limits-host-stall-tolerant.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


@contextmanager
def host_stall_tolerant_environment(folder: Path) -> Iterator[Path]:
    """``HEXATEST_LIMITS_FILE`` set to :func:`host_stall_tolerant_limits` while inside (for a
    console in this process and every console or engine process it starts); restored after."""
    from engine.limits.config import LIMITS_FILE_ENV

    limits = host_stall_tolerant_limits(folder)
    saved = os.environ.get(LIMITS_FILE_ENV)
    os.environ[LIMITS_FILE_ENV] = str(limits)
    try:
        yield limits
    finally:
        if saved is None:
            os.environ.pop(LIMITS_FILE_ENV, None)
        else:
            os.environ[LIMITS_FILE_ENV] = saved

"""The Dockerfile: base image, user, ports, volume, health check, and what the image needs.

Without a Docker engine the image is not built here; these checks read the Dockerfile and test
its parts against the project: the default command parses with server/cli.py, the health check
one-liner really tells a healthy console from a failing one, the build context keeps what the
console needs at run time, and the system libraries the wheels link are the ones installed.
"""

from __future__ import annotations

import argparse
import fnmatch
import http.server
import os
import re
import subprocess
import sys
import sysconfig
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from server.api import create_app
from server.settings import Settings

from .deployfiles import (
    DOCKERIGNORE,
    REPO,
    Instruction,
    check_hexatest,
    command_form,
    compose_command,
    healthcheck_form,
)

# What the console reads from the source tree at run time (server/paths.py, server/db/migrate.py,
# server/api/routes/ui.py) and what `pip install -e .` needs.
RUNTIME = (
    "engine",
    "server",
    "profiles",
    "migrations",
    "alembic.ini",
    "web",
    "pyproject.toml",
    "README.md",
)
NEVER_IN_CONTEXT = (".venv", ".git", ".env", "data", "engine/__pycache__", "hexatest.egg-info")


def _only(dockerfile: list[Instruction], keyword: str) -> Instruction:
    found = [i for i in dockerfile if i.keyword == keyword]
    assert len(found) == 1, f"one {keyword} expected, found {len(found)}"
    return found[0]


def _env(dockerfile: list[Instruction]) -> dict[str, str]:
    env: dict[str, str] = {}
    for ins in dockerfile:
        if ins.keyword == "ENV":
            env.update(re.findall(r"([A-Za-z_][A-Za-z0-9_]*)=(\S+)", ins.args))
    return env


def test_base_image_user_ports_and_volume(dockerfile: list[Instruction]) -> None:
    assert _only(dockerfile, "FROM").args == "python:3.11-slim-bookworm"
    users = [i for i in dockerfile if i.keyword == "USER"]
    assert users, "the console must not run as root"
    assert users[-1].args.split(":")[0] not in {"root", "0"}
    assert users[-1].line < _only(dockerfile, "CMD").line
    assert set(_only(dockerfile, "EXPOSE").args.split()) == {"8000", "8080"}
    assert command_form(_only(dockerfile, "VOLUME").args) == ["/data"]
    env = _env(dockerfile)
    assert env["HEXATEST_DATA_DIR"] == "/data"
    assert env["HEXATEST_VISER_HOST"] == "0.0.0.0", "the 3-D view must be reachable"
    assert not [k for k in env if re.search("PASSWORD|SECRET|TOKEN", k)]


def test_default_command_serves_on_all_interfaces(
    dockerfile: list[Instruction], cli: argparse.ArgumentParser
) -> None:
    argv = command_form(_only(dockerfile, "CMD").args)
    assert argv == ["hexatest", "serve", "--host", "0.0.0.0"]
    assert check_hexatest(cli, argv, "Dockerfile CMD") is None
    assert not [i for i in dockerfile if i.keyword == "ENTRYPOINT"]


def test_health_check_is_the_compose_one_and_a_real_route(
    dockerfile: list[Instruction], compose: dict[str, Any], tmp_path: Path
) -> None:
    options, argv = healthcheck_form(_only(dockerfile, "HEALTHCHECK").args)
    assert argv is not None
    assert set(options) >= {"interval", "timeout", "start-period", "retries"}
    compose_argv = compose_command(compose["services"]["console"]["healthcheck"]["test"])
    assert argv == compose_argv, "Dockerfile and docker-compose.yml check health alike"
    path = re.search(r"/api/[a-z]+", argv[2])
    assert path is not None
    paths = create_app(Settings(data_dir=tmp_path)).openapi()["paths"]
    assert "get" in paths[path.group(0)]


class _Health(http.server.BaseHTTPRequestHandler):
    status = 200

    def do_GET(self) -> None:
        code = self.status if self.path == "/api/health" else 404
        self.send_response(code)
        self.send_header("Content-Type", "application/json")
        self.end_headers()
        self.wfile.write(b'{"status":"ok"}')

    def log_message(self, format: str, *args: Any) -> None:
        pass


@pytest.fixture
def health_server() -> Iterator[http.server.HTTPServer]:
    server = http.server.HTTPServer(("127.0.0.1", 0), _Health)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield server
    finally:
        server.shutdown()
        server.server_close()
        thread.join(timeout=5)


@pytest.mark.parametrize(("status", "healthy"), [(200, True), (503, False)])
def test_health_check_command_tells_healthy_from_failing(
    dockerfile: list[Instruction],
    health_server: http.server.HTTPServer,
    status: int,
    healthy: bool,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The one-liner as the image runs it, against a stand-in console on loopback."""
    _, argv = healthcheck_form(_only(dockerfile, "HEALTHCHECK").args)
    assert argv is not None and argv[0] == "python"
    monkeypatch.setattr(_Health, "status", status)
    env = {**os.environ, "HEXATEST_PORT": str(health_server.server_address[1])}
    done = subprocess.run(
        [sys.executable, *argv[1:]], env=env, capture_output=True, timeout=30, check=False
    )
    assert (done.returncode == 0) is healthy, done.stderr.decode()


def test_health_check_fails_when_nothing_listens(dockerfile: list[Instruction]) -> None:
    _, argv = healthcheck_form(_only(dockerfile, "HEALTHCHECK").args)
    assert argv is not None
    with http.server.HTTPServer(("127.0.0.1", 0), _Health) as s:
        port = s.server_address[1]  # bound and closed again: nothing listens there now
    env = {**os.environ, "HEXATEST_PORT": str(port)}
    done = subprocess.run(
        [sys.executable, *argv[1:]], env=env, capture_output=True, timeout=30, check=False
    )
    assert done.returncode != 0


# --- the build context ------------------------------------------------------------------------


def _ignored(path: str, patterns: list[str]) -> bool:
    """Docker's .dockerignore rule, as far as this file uses it: the last matching pattern wins,
    ``**/`` matches at any depth, a match on a parent folder excludes what is inside."""
    parts = path.split("/")
    result = False
    for raw in patterns:
        negate = raw.startswith("!")
        pattern = raw[1:] if negate else raw
        pattern = pattern.strip("/")
        candidates = ["/".join(parts[:i]) for i in range(1, len(parts) + 1)]
        if pattern.startswith("**/"):
            tail = pattern[3:]
            hit = any(fnmatch.fnmatchcase(c.split("/")[-1], tail) for c in candidates)
        else:
            hit = any(fnmatch.fnmatchcase(c, pattern) for c in candidates)
        if hit:
            result = not negate
    return result


def _dockerignore() -> list[str]:
    lines = DOCKERIGNORE.read_text(encoding="utf-8").splitlines()
    return [ln.strip() for ln in lines if ln.strip() and not ln.startswith("#")]


def test_build_context_keeps_the_runtime_tree_and_drops_local_state() -> None:
    patterns = _dockerignore()
    kept = [p for p in RUNTIME if _ignored(p, patterns)]
    assert kept == [], f".dockerignore drops files the console needs: {kept}"
    assert [p for p in NEVER_IN_CONTEXT if not _ignored(p, patterns)] == []
    assert _ignored("server/api/__pycache__", patterns)
    for p in RUNTIME:
        assert (REPO / p).exists(), p


def test_copied_files_exist(dockerfile: list[Instruction]) -> None:
    for ins in (i for i in dockerfile if i.keyword == "COPY"):
        *sources, _dest = ins.args.split()
        for src in sources:
            assert src == "." or (REPO / src).exists(), f"Dockerfile:{ins.line} copies {src}"


# --- system libraries -------------------------------------------------------------------------

# What python:3.11-slim-bookworm has (glibc, the C++ runtime, zlib, and what CPython links).
BASE_LIBS = re.compile(
    r"^(ld-linux.*|linux-vdso.*|libc|libm|libdl|libpthread|librt|libutil|libresolv|libstdc\+\+"
    r"|libgcc_s|libz|libexpat|libffi|libssl|libcrypto|libsqlite3|libbz2|liblzma|libuuid)\.so"
)
# Debian bookworm packages of the other shared libraries the wheels are allowed to link.
DEBIAN_PACKAGE = {"libgomp.so.1": "libgomp1", "libquadmath.so.0": "libquadmath0"}


def _system_libraries(folder: Path) -> dict[str, str]:
    """Shared libraries outside the virtual environment that the extensions in ``folder`` link,
    as {soname: first file linking it}."""
    found: dict[str, str] = {}
    for so in sorted(folder.rglob("*.so*")):
        if not so.is_file() or so.is_symlink():
            continue
        out = subprocess.run(["ldd", str(so)], capture_output=True, text=True, check=False)
        for line in out.stdout.splitlines():
            name, _, target = line.strip().partition(" => ")
            target = target.split(" (")[0]
            if target and not target.startswith(sys.prefix) and not BASE_LIBS.match(name):
                found.setdefault(name, str(so.relative_to(folder)))
    return found


def test_dockerfile_installs_the_system_libraries_pinocchio_links(
    dockerfile: list[Instruction],
) -> None:
    """The ``pin`` wheel bundles Boost, Eigen, coal and urdfdom; the OpenMP runtime and
    libquadmath it leaves to the system, so the Dockerfile installs their Debian packages."""
    site = Path(sysconfig.get_paths()["purelib"])
    libs = _system_libraries(site / "cmeel.prefix")
    assert "libgomp.so.1" in libs, "the pin wheel no longer links libgomp: update the Dockerfile"
    installed = " ".join(i.args for i in dockerfile if i.keyword == "RUN" and "apt-get" in i.args)
    for name, where in libs.items():
        package = DEBIAN_PACKAGE.get(name)
        assert package is not None, f"{where} links {name}: which Debian package provides it?"
        assert re.search(rf"\b{re.escape(package)}\b", installed), f"apt-get install {package}"

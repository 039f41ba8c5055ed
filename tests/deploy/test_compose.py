"""docker-compose.yml: valid against the Compose Specification, and sound for hexatest.

No Docker engine is needed: the file is checked against the specification's JSON schema
(tests/deploy/compose-spec.json, see README.md there), then read the way Compose reads it
(interpolated from a given environment) to check what the schema cannot know: secrets, start
order, volumes, health checks, the console's settings and the ``hexatest`` commands it runs.
"""

from __future__ import annotations

import argparse
import copy
import hashlib
import os
import re
from typing import Any

import jsonschema
import psycopg
import pytest
from sqlalchemy import inspect
from sqlalchemy.engine import make_url

from server.cli import main as hexatest_main
from server.db import make_engine
from server.settings import Settings, load_settings
from tests.support.postgres import PostgresServer

from .deployfiles import (
    COMPOSE_FILE,
    REPO,
    SCHEMA_FILE,
    Instruction,
    MissingVariable,
    bare_references,
    check_hexatest,
    command_form,
    compose_command,
    hexatest_invocations,
    interpolate,
    load_yaml,
    references,
)

# The schema as committed (README.md beside it says where it came from); a changed file fails.
SCHEMA_SHA256 = "46b7d35f19dd93a05f8fea530291bf84d881c1791ec167ecf0e6fb94e639d496"
LAB = ("postgres", "migrate", "console")
CONSOLES = ("console", "console-sqlite")
ENV = {"POSTGRES_PASSWORD": "s3cret-Pw"}
SECRET_KEY = re.compile(r"PASSWORD|PASSWD|SECRET|TOKEN|API_?KEY", re.IGNORECASE)
REQUIRED_REF = re.compile(r"\$\{[A-Za-z_][A-Za-z0-9_]*:\?[^}]*\}")
URL_CREDENTIALS = re.compile(r"://(?P<user>[^:/@\s]+):(?P<password>[^@\s]+)@")


def _errors(document: Any, schema: dict[str, Any]) -> list[str]:
    # The schema names draft 07 as "https://json-schema.org/draft-07/schema", a spelling that
    # jsonschema's registry does not know: name the draft here.
    validator = jsonschema.Draft7Validator(schema)
    return [
        f"{'/'.join(map(str, e.absolute_path)) or '<root>'}: {e.message}"
        for e in sorted(validator.iter_errors(document), key=lambda e: list(e.absolute_path))
    ]


def _env(service: dict[str, Any]) -> dict[str, str]:
    env = service.get("environment", {})
    if isinstance(env, list):
        env = dict(item.split("=", 1) for item in env)
    return {k: str(v) for k, v in env.items()}


def _image_command(dockerfile: list[Instruction]) -> list[str]:
    """What a container of the image runs without a ``command``: ENTRYPOINT + CMD."""
    entry = [i for i in dockerfile if i.keyword == "ENTRYPOINT"]
    cmd = [i for i in dockerfile if i.keyword == "CMD"]
    argv = command_form(entry[-1].args) if entry else []
    return argv + (command_form(cmd[-1].args) if cmd else [])


# --- the schema -------------------------------------------------------------------------------


def test_schema_file_is_the_compose_specification(compose_schema: dict[str, Any]) -> None:
    digest = hashlib.sha256(SCHEMA_FILE.read_bytes()).hexdigest()
    assert digest == SCHEMA_SHA256, "compose-spec.json changed: update README.md and the digest"
    assert compose_schema["title"] == "Compose Specification"
    assert "draft-07" in compose_schema["$schema"]
    jsonschema.Draft7Validator.check_schema(compose_schema)


def test_compose_file_validates_against_the_specification(
    compose: dict[str, Any], compose_schema: dict[str, Any]
) -> None:
    assert _errors(compose, compose_schema) == []
    assert "version" not in compose, "the Compose Specification has no top-level version"


@pytest.mark.parametrize(
    ("path", "key", "value"),
    [
        (("services", "console"), "helthcheck", {"test": ["CMD", "true"]}),
        (("services", "console", "depends_on", "migrate"), "condition", "service_completed"),
        (("services", "console"), "ports", "8000:8000"),
        ((), "volume", {"x": {}}),
    ],
)
def test_schema_catches_mistakes(
    compose: dict[str, Any],
    compose_schema: dict[str, Any],
    path: tuple[str, ...],
    key: str,
    value: Any,
) -> None:
    """The validation bites: a typo or a wrong value in the file is reported."""
    broken = copy.deepcopy(compose)
    node = broken
    for p in path:
        node = node[p]
    node[key] = value
    assert _errors(broken, compose_schema)


def test_yaml_loader_refuses_duplicate_keys() -> None:
    with pytest.raises(Exception, match="duplicate keys"):
        load_yaml("services:\n  a:\n    image: x\n    image: y\n")


# --- secrets ----------------------------------------------------------------------------------


def test_no_literal_secrets(compose: dict[str, Any]) -> None:
    """Passwords appear only as required ``${VAR:?...}`` references, never as values."""
    problems = []
    for name, service in compose["services"].items():
        for key, value in _env(service).items():
            if SECRET_KEY.search(key) and not REQUIRED_REF.fullmatch(value):
                problems.append(f"{name}: {key}={value!r} is not a required ${{VAR:?...}}")
    text = COMPOSE_FILE.read_text(encoding="utf-8")
    for m in URL_CREDENTIALS.finditer(text):
        if not REQUIRED_REF.fullmatch(m.group("password")):
            problems.append(f"URL password {m.group('password')!r} is not a ${{VAR:?...}}")
    for m in references(compose):
        if SECRET_KEY.search(m.group("name")) and (m.group("op") or "").endswith("-"):
            problems.append(f"{m.group(0)} gives a secret a default value")
    assert problems == []
    assert "s3cret" not in text


def test_the_password_is_required(compose: dict[str, Any]) -> None:
    with pytest.raises(MissingVariable, match="POSTGRES_PASSWORD"):
        interpolate(compose, {})
    with pytest.raises(MissingVariable, match="POSTGRES_PASSWORD"):
        interpolate(compose, {"POSTGRES_PASSWORD": ""})


def test_variables_are_braced(compose: dict[str, Any]) -> None:
    """``$VAR`` without braces is easy to get wrong; ``$$`` is the only other ``$`` allowed."""

    def strings(v: Any) -> list[str]:
        if isinstance(v, dict):
            return [s for x in v.values() for s in strings(x)]
        if isinstance(v, list):
            return [s for x in v for s in strings(x)]
        return [v] if isinstance(v, str) else []

    assert [b for s in strings(compose) for b in bare_references(s)] == []


# --- services, start order, volumes -----------------------------------------------------------


def test_lab_services_start_by_default_and_the_single_variant_by_profile(
    compose: dict[str, Any],
) -> None:
    services = compose["services"]
    assert set(services) == {*LAB, "console-sqlite"}
    for name in LAB:
        assert "profiles" not in services[name], f"`docker compose up` must start {name}"
    single = services["console-sqlite"]
    assert single["profiles"] == ["single"]
    assert "depends_on" not in single, "the single-PC console needs no other service"
    assert "HEXATEST_DATABASE_URL" not in _env(single), "the single-PC console uses SQLite"
    assert services["postgres"]["image"].split(":")[0] == "postgres"
    assert services["postgres"]["image"].split(":")[1].startswith("16")


def test_migrate_is_one_shot_and_the_console_waits_for_it(compose: dict[str, Any]) -> None:
    services = compose["services"]
    migrate = services["migrate"]
    assert compose_command(migrate["command"]) == ["hexatest", "migrate"]
    assert migrate["restart"] == "no"
    assert "ports" not in migrate
    assert migrate["depends_on"]["postgres"]["condition"] == "service_healthy"
    console = services["console"]
    assert console["depends_on"]["migrate"]["condition"] == "service_completed_successfully"
    assert console["depends_on"]["postgres"]["condition"] == "service_healthy"


def test_every_service_has_a_healthcheck_or_is_one_shot(compose: dict[str, Any]) -> None:
    services = compose["services"]
    awaited = {
        dep
        for s in services.values()
        for dep, cond in (s.get("depends_on") or {}).items()
        if cond.get("condition") == "service_completed_successfully"
    }
    for name, service in services.items():
        one_shot = service.get("restart", "no") == "no" and name in awaited
        check = service.get("healthcheck", {})
        if one_shot:
            continue
        assert check.get("test") and not check.get("disable"), f"{name} has no health check"
        assert service.get("restart") == "unless-stopped", f"{name} is not restarted"


def test_console_health_check_asks_the_health_endpoint(compose: dict[str, Any]) -> None:
    for name in CONSOLES:
        argv = compose_command(compose["services"][name]["healthcheck"]["test"])
        assert argv[:2] == ["python", "-c"]
        assert "/api/health" in argv[2]
        compile(argv[2], f"{name} healthcheck", "exec")


def test_named_volumes_are_declared_and_hold_the_data(compose: dict[str, Any]) -> None:
    declared = set(compose.get("volumes") or {})
    mounts: dict[str, dict[str, str]] = {}
    for name, service in compose["services"].items():
        for v in service.get("volumes", []):
            source, target = (v["source"], v["target"]) if isinstance(v, dict) else v.split(":")[:2]
            assert not source.startswith((".", "/", "~")), f"{name}: {v} is a bind mount"
            assert source in declared, f"{name}: volume {source} is not declared"
            mounts.setdefault(name, {})[target] = source
    assert mounts["postgres"]["/var/lib/postgresql/data"] in declared
    assert mounts["console"]["/data"] != mounts["console-sqlite"]["/data"]
    used = {s for m in mounts.values() for s in m.values()}
    assert declared == used, f"declared but unused: {declared - used}"


def test_consoles_may_use_real_time_scheduling(compose: dict[str, Any]) -> None:
    """SYS_NICE for root; for the image's non-root user the rtprio and nice limits.

    The engine asks for SCHED_FIFO at HEXATEST_ENGINE_RT_PRIORITY, else nice -10
    (server/host/child.py); RLIMIT_NICE n allows nice values down to 20 - n.
    """
    for name in CONSOLES:
        service = interpolate(compose["services"][name], ENV)
        assert "SYS_NICE" in service["cap_add"]
        priority = int(_env(service)["HEXATEST_ENGINE_RT_PRIORITY"])
        assert int(service["ulimits"]["rtprio"]) >= priority > 0
        assert 20 - int(service["ulimits"]["nice"]) <= -10


# --- the console's settings -------------------------------------------------------------------


def _settings_from(env: dict[str, str], monkeypatch: pytest.MonkeyPatch) -> Settings:
    for key in [k for k in os.environ if k.startswith("HEXATEST_")]:
        monkeypatch.delenv(key)
    for key, value in env.items():
        monkeypatch.setenv(key, value)
    return load_settings()


@pytest.mark.parametrize("name", [*CONSOLES, "migrate"])
def test_service_environment_is_console_settings(
    compose: dict[str, Any], name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Every HEXATEST_* variable is a Settings field, and together they make valid settings."""
    env = _env(interpolate(compose["services"][name], ENV))
    unknown = {k for k in env if k.removeprefix("HEXATEST_").lower() not in Settings.model_fields}
    assert unknown == set(), "not settings of server/settings.py"
    settings = _settings_from(env, monkeypatch)
    if name == "console-sqlite":
        assert settings.database_url == "sqlite:////data/hexatest.db"
    else:
        url = make_url(settings.database_url)
        assert (url.drivername, url.host, url.port) == ("postgresql+psycopg", "postgres", 5432)
        assert (url.username, url.password, url.database) == ("hexatest", "s3cret-Pw", "hexatest")
    if name != "migrate":
        assert (settings.host, settings.viser_host) == ("0.0.0.0", "0.0.0.0")
        assert settings.data_dir.as_posix() == "/data"
        assert settings.station == "station-1"


def test_migrate_and_console_share_one_database(compose: dict[str, Any]) -> None:
    services = interpolate(compose["services"], ENV)
    urls = {_env(services[n])["HEXATEST_DATABASE_URL"] for n in ("migrate", "console")}
    assert len(urls) == 1


def test_station_and_ports_come_from_the_environment(compose: dict[str, Any]) -> None:
    """A second station on one host: STATION, CONSOLE_PORT and VIEW_PORT; the 3-D view's port is
    published unchanged because the page opens it at the port the scene reports."""
    env = {**ENV, "STATION": "station-2", "CONSOLE_PORT": "8001", "VIEW_PORT": "8081"}
    for name in CONSOLES:
        service = interpolate(compose["services"][name], env)
        settings = _env(service)
        assert settings["HEXATEST_STATION"] == "station-2"
        assert settings["HEXATEST_VISER_PORT"] == "8081"
        assert service["ports"] == [f"8001:{settings['HEXATEST_PORT']}", "8081:8081"]


# --- the commands it runs ---------------------------------------------------------------------


def test_every_hexatest_command_is_a_real_subcommand(
    compose: dict[str, Any], dockerfile: list[Instruction], cli: argparse.ArgumentParser
) -> None:
    """Each ``hexatest ...`` in the compose file and the Dockerfile parses with server/cli.py."""
    found: list[tuple[str, list[str]]] = []
    for name, service in compose["services"].items():
        for key in ("entrypoint", "command"):
            if key in service:
                argv = compose_command(service[key])
                found += [(f"{name}.{key}", a) for a in hexatest_invocations(argv)]
        if "test" in service.get("healthcheck", {}):
            argv = compose_command(service["healthcheck"]["test"])
            found += [(f"{name}.healthcheck", a) for a in hexatest_invocations(argv)]
        if "build" in service and "command" not in service:
            argv = _image_command(dockerfile)
            found += [(f"{name} (Dockerfile CMD)", a) for a in hexatest_invocations(argv)]
    for ins in dockerfile:
        if ins.keyword in {"CMD", "ENTRYPOINT", "RUN"}:
            argv = command_form(ins.args)
            found += [
                (f"Dockerfile:{ins.line} {ins.keyword}", a) for a in hexatest_invocations(argv)
            ]
    assert {argv[1] for _, argv in found} >= {"serve", "migrate"}
    problems = [p for where, argv in found if (p := check_hexatest(cli, argv, where))]
    assert not problems, "\n".join(problems)


def test_check_hexatest_reports_what_is_wrong(cli: argparse.ArgumentParser) -> None:
    assert check_hexatest(cli, ["hexatest", "serve", "--host", "0.0.0.0"], "x") is None
    assert "no `migrat` subcommand" in str(check_hexatest(cli, ["hexatest", "migrat"], "x"))
    assert "no option --hots" in str(check_hexatest(cli, ["hexatest", "serve", "--hots"], "x"))
    assert "does not parse" in str(check_hexatest(cli, ["hexatest", "serve", "--port", "x"], "x"))


@pytest.fixture
def postgres_server() -> Any:
    server = PostgresServer().start()
    try:
        yield server
    finally:
        server.stop()


def test_migrate_service_migrates_a_real_postgresql(
    compose: dict[str, Any],
    postgres_server: PostgresServer,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """The migrate service's command and environment, pointed at a loopback PostgreSQL."""
    db = f"hexatest_compose_{os.getpid()}"
    with psycopg.connect(postgres_server.admin_dsn, autocommit=True) as conn:
        conn.execute("CREATE ROLE hexatest LOGIN PASSWORD 's3cret-Pw'")
        conn.execute(f"CREATE DATABASE {db} OWNER hexatest")
    service = interpolate(compose["services"]["migrate"], {**ENV, "POSTGRES_DB": db})
    env = _env(service)
    url = make_url(env["HEXATEST_DATABASE_URL"]).set(host="127.0.0.1", port=postgres_server.port)
    env["HEXATEST_DATABASE_URL"] = url.render_as_string(hide_password=False)
    _settings_from(env, monkeypatch)
    argv = compose_command(service["command"])
    assert hexatest_main(argv[1:]) == 0
    assert "at revision" in capsys.readouterr().out
    engine = make_engine(env["HEXATEST_DATABASE_URL"])
    try:
        tables = set(inspect(engine).get_table_names())
    finally:
        engine.dispose()
    assert {"alembic_version", "runs"} <= tables


# --- the deployment guide ---------------------------------------------------------------------


def _doc_yaml_blocks() -> list[str]:
    text = (REPO / "docs" / "deployment.md").read_text(encoding="utf-8")
    return re.findall(r"```yaml\n(.*?)```", text, flags=re.DOTALL)


def test_compose_snippets_in_the_guide_validate(
    compose: dict[str, Any], compose_schema: dict[str, Any], cli: argparse.ArgumentParser
) -> None:
    """The guide's override file for a second station is a valid Compose file that adds a
    console with its own station, ports and volume, running real ``hexatest`` commands."""
    blocks = [load_yaml(b) for b in _doc_yaml_blocks()]
    assert blocks, "docs/deployment.md shows the override file for a second station"
    for block in blocks:
        assert _errors(block, compose_schema) == []
        merged_volumes = {**compose["volumes"], **(block.get("volumes") or {})}
        for name, service in block.get("services", {}).items():
            env = _env(interpolate(service, ENV))
            for key in env:
                assert key.removeprefix("HEXATEST_").lower() in Settings.model_fields, key
            for dep in service.get("depends_on", {}):
                assert dep in compose["services"], f"{name} depends on unknown {dep}"
            for v in service.get("volumes", []):
                assert v.split(":")[0] in merged_volumes, f"{name}: {v} not declared"
            if "command" in service:
                for argv in hexatest_invocations(compose_command(service["command"])):
                    assert check_hexatest(cli, argv, f"docs {name}") is None


def test_guide_names_real_settings_and_every_compose_variable(compose: dict[str, Any]) -> None:
    text = (REPO / "docs" / "deployment.md").read_text(encoding="utf-8")
    named = set(re.findall(r"`HEXATEST_([A-Z_]+)`", text))
    assert named, "the guide has a settings table"
    unknown = {n for n in named if n.lower() not in Settings.model_fields}
    assert unknown == set(), "the guide names settings that server/settings.py does not have"
    used = {m.group("name") for m in references(compose)}
    undocumented = {v for v in used if f"`{v}`" not in text}
    assert undocumented == set(), "compose variables missing from the guide's table"

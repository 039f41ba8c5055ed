"""HEXATEST_LIMITS_FILE / Settings.limits_file: a site's machine limits for the console and the
engine processes of its runs."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from engine.errors import ConfigError
from engine.limits import load_limits
from engine.limits.config import LIMITS_FILE_ENV
from server.api import create_app
from server.settings import Settings


def _console(settings: Settings, limits: Path) -> TestClient:
    return TestClient(create_app(settings.model_copy(update={"limits_file": limits})))


@pytest.fixture(autouse=True)
def _no_site_limits(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """The console writes the variable itself (its runs' processes inherit it): clear it
    before and after, so no other test loads this file."""
    monkeypatch.delenv(LIMITS_FILE_ENV, raising=False)
    yield
    os.environ.pop(LIMITS_FILE_ENV, None)


def test_the_consoles_limits_file_reaches_every_load(settings: Settings, tmp_path: Path) -> None:
    site = tmp_path / "site-limits.yaml"
    site.write_text("limits:\n  watchdog:\n    deadlines: {enabled: true, count: 300}\n")
    with _console(settings, site):
        # the engine processes inherit the environment and load the same file
        assert Path(os.environ[LIMITS_FILE_ENV]) == site
        assert load_limits().watchdog.deadlines.count == 300


def test_a_bad_limits_file_stops_the_console_naming_the_field(
    settings: Settings, tmp_path: Path
) -> None:
    bad = tmp_path / "bad-limits.yaml"
    bad.write_text("limits: {watchdog: {deadlines: {count: 0}}}\n")
    with pytest.raises(ConfigError, match="count"), _console(settings, bad):
        pass

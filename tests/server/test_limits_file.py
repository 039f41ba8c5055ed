"""HEXATEST_LIMITS_FILE / Settings.limits_file: a site's machine limits for the console and the
engine processes of its runs."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from engine.errors import ConfigError
from engine.limits import load_limits
from engine.limits.config import LIMITS_FILE_ENV
from server.api import create_app
from server.settings import Settings


def test_the_consoles_limits_file_reaches_every_load(
    settings: Settings, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv(LIMITS_FILE_ENV, raising=False)
    site = tmp_path / "site-limits.yaml"
    site.write_text("limits:\n  watchdog:\n    deadlines: {enabled: true, count: 300}\n")
    with TestClient(create_app(settings.model_copy(update={"limits_file": site}))):
        # the engine processes inherit the environment and load the same file
        assert Path(os.environ[LIMITS_FILE_ENV]) == site
        assert load_limits().watchdog.deadlines.count == 300
    monkeypatch.delenv(LIMITS_FILE_ENV, raising=False)


def test_a_bad_limits_file_stops_the_console_naming_the_field(
    settings: Settings, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv(LIMITS_FILE_ENV, raising=False)
    bad = tmp_path / "bad-limits.yaml"
    bad.write_text("limits: {watchdog: {deadlines: {count: 0}}}\n")
    with (
        pytest.raises(ConfigError, match="count"),
        TestClient(create_app(settings.model_copy(update={"limits_file": bad}))),
    ):
        pass
    monkeypatch.delenv(LIMITS_FILE_ENV, raising=False)

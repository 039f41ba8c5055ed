"""Alembic: models and migrations agree; upgrade/downgrade on a database that holds data."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from alembic import command
from sqlalchemy import Engine, inspect, text
from sqlalchemy.exc import DatabaseError, IntegrityError

from server.db import make_engine, upgrade_to_head
from server.db.migrate import alembic_config


@pytest.fixture
def engine(database_url: str) -> Iterator[Engine]:
    e = make_engine(database_url)
    try:
        yield e
    finally:
        e.dispose()


def _engine(tmp_path: Path):
    return make_engine(f"sqlite:///{tmp_path / 'm.db'}")


def test_models_match_migrations(engine: Engine) -> None:
    upgrade_to_head(engine)
    cfg = alembic_config(engine.url.render_as_string(hide_password=False))
    command.check(cfg)  # raises if autogenerate would emit any operation


def test_upgrade_downgrade_with_data(engine: Engine) -> None:
    upgrade_to_head(engine)
    with engine.begin() as c:
        c.execute(
            text(
                "INSERT INTO profiles (name, builtin, archived, created_at) "
                "VALUES ('p', false, false, '2026-01-01')"
            )
        )
        c.execute(
            text(
                "INSERT INTO audit_log (at, actor, action, target, reason, detail) "
                "VALUES ('2026-01-01', 'a', 'x', '', '', '{}')"
            )
        )
    cfg = alembic_config(engine.url.render_as_string(hide_password=False))
    command.downgrade(cfg, "base")
    assert "profiles" not in inspect(engine).get_table_names()
    upgrade_to_head(engine)
    assert {"runs", "sample_blocks", "events", "audit_log", "cycles"} <= set(
        inspect(engine).get_table_names()
    )
    upgrade_to_head(engine)  # idempotent


def test_sqlite_pragmas(tmp_path: Path) -> None:
    engine = _engine(tmp_path)
    upgrade_to_head(engine)
    with engine.connect() as c:
        assert c.execute(text("PRAGMA journal_mode")).scalar() == "wal"
        assert c.execute(text("PRAGMA synchronous")).scalar() == 2  # FULL
        assert c.execute(text("PRAGMA foreign_keys")).scalar() == 1
    engine.dispose()


def _refuses_edits(engine) -> None:
    for stmt in ("UPDATE audit_log SET actor='b'", "DELETE FROM audit_log"):
        with pytest.raises(DatabaseError, match="append-only"), engine.begin() as c:
            c.execute(text(stmt))


def test_audit_log_is_append_only(engine: Engine) -> None:
    upgrade_to_head(engine)
    with engine.begin() as c:
        c.execute(
            text(
                "INSERT INTO audit_log (at, actor, action, target, reason, detail) "
                "VALUES ('2026-01-01', 'a', 'x', '', '', '{}')"
            )
        )
    _refuses_edits(engine)


def test_one_holding_run_per_station_is_a_database_constraint(engine: Engine) -> None:
    """Two consoles on one database: the database, not a process lock, refuses a second
    live run on a station."""
    upgrade_to_head(engine)
    cols = (
        "station, machine_kind, machine_name, control_rate_hz, profile_version_id, variant, "
        "specimen_model, controller, pacing, seed, operator, state, created_at, end_reason, "
        "duration_s, program_duration_s, cycles_target, cycles_done, rows, ticks, "
        "dropped_blocks, missed_deadlines, channels, summary"
    )

    def insert(c, station: str, state: str) -> None:
        c.execute(
            text(
                f"INSERT INTO runs ({cols}) VALUES (:st, 'sim', 'm', 1000, 1, 'v', '{{}}', '{{}}', "
                f"'fast', 0, '', :state, '2026-01-01', '', 0, 0, 0, 0, 0, 0, 0, 0, '[]', '{{}}')"
            ),
            {"st": station, "state": state},
        )

    with engine.begin() as c:
        c.execute(
            text(
                "INSERT INTO profiles (id, name, builtin, archived, created_at) "
                "VALUES (1, 'p', false, false, '2026-01-01')"
            )
        )
        c.execute(
            text(
                "INSERT INTO profile_versions (id, profile_id, version, document, "
                "content_hash, reason, author, created_at) "
                "VALUES (1, 1, 1, '{}', 'h', '', '', '2026-01-01')"
            )
        )
        insert(c, "a", "running")
        insert(c, "a", "finished")
        insert(c, "a", "created")
        insert(c, "b", "running")
    with pytest.raises(IntegrityError), engine.begin() as c:
        insert(c, "a", "starting")
